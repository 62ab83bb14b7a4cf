//! The augmentation stage: clean images + labels → noisy images with the same ω.
//!
//! [`augment_image`] is the unit of work (one clean image → its noisy copies); it is pure, seeded
//! from (seed, source id, noise), so a pool of any size produces identical bytes. [`augment_dir`]
//! is the `corridor augment` command's job on a folder; `corridor build` calls [`augment_image`].

use crate::noise::{NoiseConfig, NoiseParams};
use crate::png::encode_png_fast;
use crate::seed::{noise_rng, noises_for};
use corridor_schema::{AugmentRow, LabelRow, Noise};
use image::RgbImage;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum AugmentError {
    #[error("{0}")]
    Schema(#[from] corridor_schema::SchemaError),
    #[error("{path}: {message}")]
    Image { path: PathBuf, message: String },
    #[error("{0}")]
    Config(String),
}

/// One noisy copy of a clean image.
#[derive(Debug, Clone)]
pub struct NoisyImage {
    pub params: NoiseParams,
    pub image: RgbImage,
}

/// The noisy copies of one clean image: the four noises if `all_noises`, else the seeded choice.
pub fn augment_image(
    img: &RgbImage,
    source_id: &str,
    seed: u64,
    all_noises: bool,
    cfg: &NoiseConfig,
) -> Result<Vec<NoisyImage>, String> {
    augment_noises(img, source_id, seed, &noises_for(seed, source_id, all_noises), cfg)
}

/// The copies of `img` for the given noises. Each copy depends only on (seed, source id, noise),
/// so a copy made here equals the same noise's copy from any other call.
pub fn augment_noises(
    img: &RgbImage,
    source_id: &str,
    seed: u64,
    noises: &[Noise],
    cfg: &NoiseConfig,
) -> Result<Vec<NoisyImage>, String> {
    noises
        .iter()
        .map(|&noise| {
            let params = NoiseParams::sample(noise, img.width(), cfg, &mut noise_rng(seed, source_id, noise));
            let image = params.apply(img).map_err(|e| format!("{noise}: {e}"))?;
            Ok(NoisyImage { params, image })
        })
        .collect()
}

/// The source id of an image path from labels.csv / the journal: the path without its extension
/// and without a leading `images/` (the folder every source keeps its images in).
pub fn source_id_of(image: &str) -> String {
    let p = image.replace('\\', "/");
    let p = p.strip_prefix("./").unwrap_or(&p);
    let p = p.strip_prefix("images/").unwrap_or(p);
    match p.rfind('.') {
        Some(dot) if dot > p.rfind('/').map_or(0, |s| s + 1) => p[..dot].to_string(),
        _ => p.to_string(),
    }
}

/// A flat file stem for a source id (`/` would create folders): `a/b` → `a~b`.
pub fn file_stem_of(source_id: &str) -> String {
    source_id.replace(['/', '\\'], "~")
}

/// The output name of a copy: `<stem>__<noise>.png`.
pub fn output_name(source_id: &str, noise: Noise) -> String {
    format!("{}__{}.png", file_stem_of(source_id), noise)
}

/// Options of `corridor augment`.
#[derive(Debug, Clone)]
pub struct DirOptions {
    pub seed: u64,
    pub all_noises: bool,
    pub config: NoiseConfig,
    pub progress: bool,
}

/// What `augment_dir` wrote and what it skipped (image path, reason).
#[derive(Debug, Default)]
pub struct DirReport {
    pub rows: Vec<AugmentRow>,
    pub skipped: Vec<(String, String)>,
}

/// Resolve a label's image path against the images folder: `DIR/image`, or, when the label path
/// starts with the folder's own name (labels.csv paths are relative to the journal, e.g.
/// `images/a.png` while DIR is `…/images`), `DIR/` + the rest.
pub fn resolve_image(images_dir: &Path, image: &str) -> PathBuf {
    let direct = images_dir.join(image);
    if direct.exists() {
        return direct;
    }
    let p = Path::new(image);
    let mut comps = p.components();
    if let (Some(first), Some(name)) = (comps.next(), images_dir.file_name())
        && first.as_os_str() == name
    {
        let rest = images_dir.join(comps.as_path());
        if rest.exists() {
            return rest;
        }
    }
    direct
}

/// `corridor augment`: every labeled image of `images_dir` → noisy PNGs + `augment.csv` in `out`.
/// Unreadable images are skipped and reported; the others are still written. A missing
/// `images_dir` is one error, before anything is written: otherwise every label would be
/// reported as its own unreadable file and an `augment.csv` with only a header left behind.
///
/// `out` is written into as it is: the caller (the CLI) points it at an empty staging folder,
/// so outputs of an earlier run can never mix with this one's.
pub fn augment_dir(
    images_dir: &Path,
    labels: &[LabelRow],
    out: &Path,
    opts: &DirOptions,
) -> Result<DirReport, AugmentError> {
    opts.config.validate().map_err(AugmentError::Config)?;
    if !images_dir.is_dir() {
        return Err(AugmentError::Image {
            path: images_dir.to_path_buf(),
            message: "IMAGES_DIR not found (no such folder)".into(),
        });
    }
    std::fs::create_dir_all(out).map_err(|e| corridor_schema::SchemaError::io(out, e))?;
    // Two label rows with one source id would write the same files: refuse up front.
    let mut seen: BTreeMap<String, &str> = BTreeMap::new();
    for l in labels {
        let id = source_id_of(&l.image);
        if let Some(prev) = seen.insert(file_stem_of(&id), &l.image) {
            return Err(AugmentError::Config(format!(
                "`{prev}` and `{}` map to the same output name `{}`",
                l.image,
                file_stem_of(&id)
            )));
        }
    }
    let bar = if opts.progress { ProgressBar::new(labels.len() as u64) } else { ProgressBar::hidden() };
    bar.set_style(
        ProgressStyle::with_template("augment {bar:40} {pos}/{len} images [{elapsed_precise} < {eta}]")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let results: Vec<Result<Vec<AugmentRow>, (String, String)>> = labels
        .par_iter()
        .map(|label| {
            let r = augment_one_file(images_dir, label, out, opts);
            bar.inc(1);
            r.map_err(|e| (label.image.clone(), e))
        })
        .collect();
    bar.finish_and_clear();
    let mut report = DirReport::default();
    for r in results {
        match r {
            Ok(rows) => report.rows.extend(rows),
            Err(s) => report.skipped.push(s),
        }
    }
    report.rows.sort_by(|a, b| a.file_name.cmp(&b.file_name));
    corridor_schema::io::write_csv_atomic(&out.join("augment.csv"), &report.rows)?;
    Ok(report)
}

fn augment_one_file(
    images_dir: &Path,
    label: &LabelRow,
    out: &Path,
    opts: &DirOptions,
) -> Result<Vec<AugmentRow>, String> {
    let path = resolve_image(images_dir, &label.image);
    let img = corridor_schema::image_io::load_rgb(&path).map_err(|e| e.to_string())?;
    let source_id = source_id_of(&label.image);
    let mut rows = Vec::new();
    for noisy in augment_image(&img, &source_id, opts.seed, opts.all_noises, &opts.config)? {
        let name = output_name(&source_id, noisy.params.noise());
        let bytes = encode_png_fast(&noisy.image).map_err(|e| format!("encoding {name}: {e}"))?;
        corridor_schema::io::write_atomic(&out.join(&name), &bytes).map_err(|e| e.to_string())?;
        rows.push(AugmentRow {
            file_name: name,
            source_id: source_id.clone(),
            noise: noisy.params.noise(),
            noise_params: noisy.params.to_json(),
            omega: label.omega,
        });
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn source_ids_drop_the_images_folder_and_the_extension() {
        assert_eq!(source_id_of("images/img_0001.png"), "img_0001");
        assert_eq!(source_id_of("./images/hall/a.b.jpg"), "hall/a.b");
        assert_eq!(source_id_of("x/noext"), "x/noext");
        assert_eq!(source_id_of(".hidden/x"), ".hidden/x");
        assert_eq!(output_name("hall/a", Noise::Motion), "hall~a__motion.png");
    }

    #[test]
    fn the_same_seed_gives_the_same_copies_and_another_seed_other_ones() {
        let img = crate::testimg::corridor_like(64, 48, 2);
        let cfg = NoiseConfig::default();
        let a = augment_image(&img, "img_7", 5, true, &cfg).unwrap();
        let b = augment_image(&img, "img_7", 5, true, &cfg).unwrap();
        assert_eq!(a.iter().map(|n| n.params.noise()).collect::<Vec<_>>(), Noise::NOISY.to_vec());
        for (x, y) in a.iter().zip(&b) {
            assert_eq!(x.params, y.params);
            assert_eq!(x.image, y.image);
        }
        let c = augment_image(&img, "img_7", 6, true, &cfg).unwrap();
        assert!(a.iter().zip(&c).any(|(x, y)| x.params != y.params));
        // One noise: the seeded choice; its parameters are those of the all-noises run.
        let one = augment_image(&img, "img_7", 5, false, &cfg).unwrap();
        assert_eq!(one.len(), 1);
        let same = a.iter().find(|n| n.params.noise() == one[0].params.noise()).unwrap();
        assert_eq!(same.params, one[0].params);
    }
}
