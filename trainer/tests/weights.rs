//! The torchvision-name safetensors loader, on a generated file with ResNet-18's 122 state-dict
//! entries (names and shapes as `torchvision.models.resnet18().state_dict()` lists them).

use burn::tensor::Device;
use corridor_trainer::model::Resnet18;
use corridor_trainer::weights::load_torchvision_resnet18;
use std::path::Path;

/// torchvision's names, written out independently of the loader's own list.
fn torchvision_state_dict() -> Vec<(String, Vec<usize>, &'static str)> {
    let mut v: Vec<(String, Vec<usize>, &'static str)> = vec![("conv1.weight".into(), vec![64, 3, 7, 7], "F32")];
    let bn = |v: &mut Vec<(String, Vec<usize>, &'static str)>, p: String, c: usize| {
        for s in ["weight", "bias", "running_mean", "running_var"] {
            v.push((format!("{p}.{s}"), vec![c], "F32"));
        }
        v.push((format!("{p}.num_batches_tracked"), vec![], "I64"));
    };
    bn(&mut v, "bn1".into(), 64);
    let widths = [64usize, 128, 256, 512];
    for l in 0..4 {
        let w = widths[l];
        let c_in = if l == 0 { 64 } else { widths[l - 1] };
        for b in 0..2 {
            let p = format!("layer{}.{b}", l + 1);
            let cin = if b == 0 { c_in } else { w };
            v.push((format!("{p}.conv1.weight"), vec![w, cin, 3, 3], "F32"));
            bn(&mut v, format!("{p}.bn1"), w);
            v.push((format!("{p}.conv2.weight"), vec![w, w, 3, 3], "F32"));
            bn(&mut v, format!("{p}.bn2"), w);
            if l > 0 && b == 0 {
                v.push((format!("{p}.downsample.0.weight"), vec![w, cin, 1, 1], "F32"));
                bn(&mut v, format!("{p}.downsample.1"), w);
            }
        }
    }
    v.push(("fc.weight".into(), vec![1000, 512], "F32"));
    v.push(("fc.bias".into(), vec![1000], "F32"));
    v
}

/// The value every element of tensor number `i` holds: a different one per tensor.
fn marker(i: usize) -> f32 {
    0.5 + i as f32 / 1000.0
}

/// Write a safetensors file by hand (8-byte little-endian header length, JSON header, data).
fn write_safetensors(path: &Path, tensors: &[(String, Vec<usize>, &'static str)]) {
    let mut header = serde_json::Map::new();
    let mut data = Vec::new();
    for (i, (name, shape, dtype)) in tensors.iter().enumerate() {
        let n: usize = shape.iter().product();
        let start = data.len();
        if *dtype == "I64" {
            data.extend(7i64.to_le_bytes());
        } else {
            for _ in 0..n {
                data.extend(marker(i).to_le_bytes());
            }
        }
        header.insert(
            name.clone(),
            serde_json::json!({"dtype": dtype, "shape": shape, "data_offsets": [start, data.len()]}),
        );
    }
    let mut h = serde_json::to_vec(&serde_json::Value::Object(header)).unwrap();
    while !h.len().is_multiple_of(8) {
        h.push(b' ');
    }
    let mut bytes = (h.len() as u64).to_le_bytes().to_vec();
    bytes.extend(h);
    bytes.extend(data);
    std::fs::write(path, bytes).unwrap();
}

fn first(t: Vec<f32>) -> f32 {
    t[0]
}

#[test]
fn every_torchvision_tensor_lands_in_its_layer() {
    let sd = torchvision_state_dict();
    assert_eq!(sd.len(), 122, "torchvision's resnet18 state_dict has 122 entries");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("r18.safetensors");
    write_safetensors(&path, &sd);

    let device = Device::flex();
    let mut net = Resnet18::new(0, &device);
    let fc_before = net.fc.weight.val().into_data().try_to_vec::<f32>().unwrap();
    let used = load_torchvision_resnet18(&mut net, &path, &device).unwrap();
    // 122 − 20 num_batches_tracked − 2 fc.
    assert_eq!(used, 100);

    let idx = |name: &str| sd.iter().position(|(n, ..)| n == name).unwrap();
    let v4 = |t: burn::tensor::Tensor<4>| first(t.into_data().try_to_vec::<f32>().unwrap());
    let v1 = |t: burn::tensor::Tensor<1>| first(t.into_data().try_to_vec::<f32>().unwrap());
    assert_eq!(v4(net.conv1.weight.val()), marker(idx("conv1.weight")));
    assert_eq!(v1(net.bn1.running_mean.value()), marker(idx("bn1.running_mean")));
    assert_eq!(v1(net.bn1.gamma.val()), marker(idx("bn1.weight")));
    assert_eq!(v1(net.bn1.beta.val()), marker(idx("bn1.bias")));
    assert_eq!(v4(net.layer1[0].conv1.weight.val()), marker(idx("layer1.0.conv1.weight")));
    assert_eq!(v1(net.layer3[1].bn2.running_var.value()), marker(idx("layer3.1.bn2.running_var")));
    let ds = net.layer2[0].downsample.as_ref().unwrap();
    assert_eq!(v4(ds.conv.weight.val()), marker(idx("layer2.0.downsample.0.weight")));
    assert_eq!(v1(ds.bn.beta.val()), marker(idx("layer2.0.downsample.1.bias")));
    assert_eq!(v4(net.layer4[1].conv2.weight.val()), marker(idx("layer4.1.conv2.weight")));
    // fc is replaced, not loaded.
    assert_eq!(net.fc.weight.val().into_data().try_to_vec::<f32>().unwrap(), fc_before);
}

#[test]
fn missing_or_misshaped_tensors_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let device = Device::flex();

    let mut sd = torchvision_state_dict();
    sd.retain(|(n, ..)| n != "layer2.0.downsample.1.running_mean");
    let path = dir.path().join("missing.safetensors");
    write_safetensors(&path, &sd);
    let err = load_torchvision_resnet18(&mut Resnet18::new(0, &device), &path, &device).unwrap_err().to_string();
    assert!(err.contains("missing.safetensors: tensor `layer2.0.downsample.1.running_mean`: missing"), "{err}");

    let mut sd = torchvision_state_dict();
    let i = sd.iter().position(|(n, ..)| n == "layer4.1.conv2.weight").unwrap();
    sd[i].1 = vec![512, 512, 3, 1];
    let path = dir.path().join("shape.safetensors");
    write_safetensors(&path, &sd);
    let err = load_torchvision_resnet18(&mut Resnet18::new(0, &device), &path, &device).unwrap_err().to_string();
    assert!(err.contains("tensor `layer4.1.conv2.weight`: has shape [512, 512, 3, 1]"), "{err}");

    let path = dir.path().join("garbage.safetensors");
    std::fs::write(&path, b"0123456789").unwrap();
    let err = load_torchvision_resnet18(&mut Resnet18::new(0, &device), &path, &device).unwrap_err().to_string();
    assert!(err.contains("garbage.safetensors"), "{err}");
}

#[test]
fn loader_list_matches_torchvision() {
    let ours: Vec<(String, Vec<usize>)> = corridor_trainer::weights::torchvision_resnet18_names();
    let theirs: Vec<(String, Vec<usize>)> = torchvision_state_dict()
        .into_iter()
        .filter(|(n, ..)| !n.starts_with("fc.") && !n.ends_with("num_batches_tracked"))
        .map(|(n, s, _)| (n, s))
        .collect();
    assert_eq!(ours, theirs);
}

#[test]
fn training_starts_from_the_file_and_records_its_checksum() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("r18.safetensors");
    let sd = torchvision_state_dict();
    write_safetensors(&path, &sd);
    let data = dir.path().join("data");
    std::fs::create_dir_all(data.join("images")).unwrap();
    let mut csv = String::from("file_name,omega,source_id,noise,noise_params,split,fold\n");
    for i in 0..6u32 {
        image::RgbImage::from_fn(32, 32, |x, _| image::Rgb([(x * 8 + i) as u8, 90, 30]))
            .save(data.join(format!("images/{i}.png")))
            .unwrap();
        let split = if i < 4 { "train" } else { "val" };
        csv.push_str(&format!("images/{i}.png,{},s{i},clean,{{}},{split},\n", f64::from(i) / 10.0));
    }
    std::fs::write(data.join("metadata.csv"), csv).unwrap();
    std::fs::write(data.join("dataset.json"), "{}\n").unwrap();
    let run = dir.path().join("run");
    let cfg = corridor_trainer::TrainConfig {
        epochs: 1,
        batch: 2,
        lr: 1e-4,
        input_size: 32,
        weights: Some(path.clone()),
        ..Default::default()
    };
    let quiet = corridor_trainer::RunControl { progress: false, ..Default::default() };
    let s = corridor_trainer::train(&data, &run, &cfg, &quiet).unwrap();
    assert!(s.pretrained);
    let config: serde_json::Value = serde_json::from_slice(&std::fs::read(run.join("config.json")).unwrap()).unwrap();
    assert_eq!(config["weights_sha256"], corridor_schema::image_io::sha256_file(&path).unwrap());

    // Two SGD steps at lr 1e-4 leave conv1 near the file's marker value.
    let bytes = std::fs::read(run.join("best.bpk")).unwrap();
    let record = burn::store::ModuleRecord::from_bytes(burn::tensor::Bytes::from_bytes_vec(bytes)).unwrap();
    use burn::module::Module;
    let m =
        corridor_trainer::Regressor::new(corridor_trainer::ModelKind::Resnet18, 1, &Device::flex()).load_record(record);
    let corridor_trainer::Regressor::Resnet18(net) = m else { panic!("not resnet18") };
    let w = net.conv1.weight.val().into_data().try_to_vec::<f32>().unwrap();
    let target = marker(0);
    assert!(w.iter().all(|v| (v - target).abs() < 0.05), "conv1 drifted from {target}: {:?}", &w[..4]);
}
