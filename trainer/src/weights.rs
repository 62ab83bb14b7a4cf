//! ImageNet-pretrained ResNet-18 from a safetensors file in torchvision's parameter names
//! (`conv1.weight`, `bn1.running_mean`, `layer1.0.conv1.weight`, …, `layer2.0.downsample.0.weight`).
//! `fc.*` is not read (the paper replaces the last layer with a fresh 512 → 1), nor are the BN
//! `num_batches_tracked` counters. Every other tensor must be present with torchvision's shape:
//! a missing or mis-shaped one is an error that names it. `scripts/export_resnet18_safetensors.py`
//! writes such a file from torchvision.

use crate::error::TrainerError;
use crate::model::{BasicBlock, Resnet18, set_running};
use burn::module::Param;
use burn::nn::BatchNorm;
use burn::nn::conv::Conv2d;
use burn::store::{ModuleStore, SafetensorsStore};
use burn::tensor::{Device, Tensor, TensorData};
use std::collections::BTreeMap;
use std::path::Path;

/// Every tensor name the loader reads, with torchvision's shape, in state-dict order.
pub fn torchvision_resnet18_names() -> Vec<(String, Vec<usize>)> {
    let mut out = Vec::new();
    let bn = |out: &mut Vec<(String, Vec<usize>)>, p: &str, c: usize| {
        for s in ["weight", "bias", "running_mean", "running_var"] {
            out.push((format!("{p}.{s}"), vec![c]));
        }
    };
    out.push(("conv1.weight".to_string(), vec![64, 3, 7, 7]));
    bn(&mut out, "bn1", 64);
    let mut c_in = 64;
    for (l, &w) in crate::model::RESNET18_WIDTHS.iter().enumerate() {
        for b in 0..2 {
            let p = format!("layer{}.{b}", l + 1);
            let cin = if b == 0 { c_in } else { w };
            out.push((format!("{p}.conv1.weight"), vec![w, cin, 3, 3]));
            bn(&mut out, &format!("{p}.bn1"), w);
            out.push((format!("{p}.conv2.weight"), vec![w, w, 3, 3]));
            bn(&mut out, &format!("{p}.bn2"), w);
            if b == 0 && l > 0 {
                out.push((format!("{p}.downsample.0.weight"), vec![w, cin, 1, 1]));
                bn(&mut out, &format!("{p}.downsample.1"), w);
            }
        }
        c_in = w;
    }
    out
}

/// The tensors of a safetensors file, by name, as f32 data with their shapes.
struct File<'a> {
    path: &'a Path,
    tensors: BTreeMap<String, TensorData>,
}

impl File<'_> {
    fn take(&mut self, name: &str, shape: &[usize], device: &Device) -> Result<Tensor<4>, TrainerError> {
        self.take_dyn(name, shape).map(|d| Tensor::from_data(d, device))
    }
    fn take1(&mut self, name: &str, shape: &[usize], device: &Device) -> Result<Tensor<1>, TrainerError> {
        self.take_dyn(name, shape).map(|d| Tensor::from_data(d, device))
    }
    fn take_dyn(&mut self, name: &str, shape: &[usize]) -> Result<TensorData, TrainerError> {
        let err =
            |m: String| TrainerError::Tensor { path: self.path.to_path_buf(), name: name.to_string(), message: m };
        let data = self.tensors.remove(name).ok_or_else(|| err("missing from the file".into()))?;
        if data.shape().as_slice() != shape {
            return Err(err(format!("has shape {:?}, torchvision's ResNet-18 has {shape:?}", data.shape().as_slice())));
        }
        Ok(data.convert::<f32>())
    }
    fn conv(&mut self, conv: &mut Conv2d, name: &str, device: &Device) -> Result<(), TrainerError> {
        let shape = conv.weight.dims();
        conv.weight = Param::from_tensor(self.take(&format!("{name}.weight"), &shape, device)?);
        Ok(())
    }
    fn bn(&mut self, bn: &mut BatchNorm, name: &str, device: &Device) -> Result<(), TrainerError> {
        let c = bn.gamma.dims();
        bn.gamma = Param::from_tensor(self.take1(&format!("{name}.weight"), &c, device)?);
        bn.beta = Param::from_tensor(self.take1(&format!("{name}.bias"), &c, device)?);
        let mean = self.take1(&format!("{name}.running_mean"), &c, device)?;
        let var = self.take1(&format!("{name}.running_var"), &c, device)?;
        set_running(bn, name, mean, var);
        Ok(())
    }
    fn block(&mut self, b: &mut BasicBlock, name: &str, device: &Device) -> Result<(), TrainerError> {
        self.conv(&mut b.conv1, &format!("{name}.conv1"), device)?;
        self.bn(&mut b.bn1, &format!("{name}.bn1"), device)?;
        self.conv(&mut b.conv2, &format!("{name}.conv2"), device)?;
        self.bn(&mut b.bn2, &format!("{name}.bn2"), device)?;
        if let Some(d) = &mut b.downsample {
            self.conv(&mut d.conv, &format!("{name}.downsample.0"), device)?;
            self.bn(&mut d.bn, &format!("{name}.downsample.1"), device)?;
        }
        Ok(())
    }
}

/// Overwrite every layer of `net` but `fc` with the file's torchvision tensors. Returns how many
/// tensors were read.
pub fn load_torchvision_resnet18(net: &mut Resnet18, path: &Path, device: &Device) -> Result<usize, TrainerError> {
    if !path.is_file() {
        return Err(TrainerError::file(path, "no such weights file"));
    }
    let mut store = SafetensorsStore::from_file(path);
    let all = store.get_all_tensors().map_err(|e| TrainerError::file(path, format!("not a safetensors file: {e}")))?;
    let mut tensors = BTreeMap::new();
    for (name, t) in all {
        if name.starts_with("fc.") || name.ends_with("num_batches_tracked") {
            continue;
        }
        let data = burn::store::bridge::to_data(t).map_err(|e| TrainerError::Tensor {
            path: path.to_path_buf(),
            name: name.clone(),
            message: format!("unreadable: {e}"),
        })?;
        tensors.insert(name.clone(), data);
    }
    let before = tensors.len();
    let mut f = File { path, tensors };
    f.conv(&mut net.conv1, "conv1", device)?;
    f.bn(&mut net.bn1, "bn1", device)?;
    for (l, layer) in [&mut net.layer1, &mut net.layer2, &mut net.layer3, &mut net.layer4].into_iter().enumerate() {
        for (b, block) in layer.iter_mut().enumerate() {
            f.block(block, &format!("layer{}.{b}", l + 1), device)?;
        }
    }
    Ok(before - f.tensors.len())
}
