//! A tiny synthetic dataset whose ω is learnable: 32×32 images, dark noisy background, one
//! bright 3-px column whose position encodes ω = (u − 15.5)/10 (u = the column's centre).

use corridor_schema::{MetadataRow, Noise, Split};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;

pub fn omega_of_column(u: u32) -> f64 {
    (f64::from(u) - 15.5) / 10.0
}

pub fn column_image(u: u32, rng: &mut ChaCha8Rng) -> image::RgbImage {
    image::RgbImage::from_fn(32, 32, |x, _y| {
        let base = if x + 1 >= u && x <= u + 1 { 230 } else { 40 };
        let n: i32 = rng.random_range(-20..=20);
        let v = (base + n).clamp(0, 255) as u8;
        image::Rgb([v, v, v])
    })
}

/// Write `n_train` + `n_val` images, metadata.csv and a dataset.json into `dir`.
pub fn make_dataset(dir: &Path, n_train: usize, n_val: usize, seed: u64) {
    std::fs::create_dir_all(dir.join("images")).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut rows = Vec::new();
    for i in 0..n_train + n_val {
        let u = rng.random_range(2..=29u32);
        let name = format!("images/img_{i:03}.png");
        column_image(u, &mut rng).save(dir.join(&name)).unwrap();
        rows.push(MetadataRow {
            file_name: name,
            omega: Some(omega_of_column(u)),
            source_id: format!("img_{i:03}"),
            noise: Noise::Clean,
            noise_params: "{}".into(),
            split: if i < n_train { Split::Train } else { Split::Val },
            fold: None,
        });
    }
    corridor_schema::io::write_csv_atomic(&dir.join("metadata.csv"), &rows).unwrap();
    std::fs::write(dir.join("dataset.json"), format!("{{\"schema_version\":1,\"seed\":{seed}}}\n")).unwrap();
}
