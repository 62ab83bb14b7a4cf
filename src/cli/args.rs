//! Argument types shared by several commands.

use corridor_core::control::{Form, LabelProfile, Units};
use corridor_schema::Intrinsics;

/// `--threads N`, one meaning in every command: N worker threads, 0 (or the flag left out) =
/// one per core. Results never depend on it (every random stream is seeded per item).
#[derive(Debug, Clone, Copy, clap::Args)]
pub struct ThreadsArg {
    /// Worker threads; 0 = one per core [default: one per core]
    // (At most 1024: each worker is an OS thread with its own stack and buffers — a typo like
    // 99999999999 hung the command while it tried to start them.)
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(0..=1024))]
    pub threads: Option<u16>,
}

impl ThreadsArg {
    /// The number of workers this flag asks for.
    pub fn count(self) -> usize {
        match self.threads {
            None | Some(0) => std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
            Some(n) => usize::from(n),
        }
    }

    /// A rayon pool of [`Self::count`] workers.
    pub fn pool(self) -> anyhow::Result<rayon::ThreadPool> {
        Ok(rayon::ThreadPoolBuilder::new().num_threads(self.count()).build()?)
    }
}

/// A folder's images as [`corridor_schema::folder::list_images`] finds them, for the commands
/// that take a folder: a folder without any image is an error naming it (and the photos it
/// holds that are not decoded, HEIC …); such photos beside readable images are warned about.
pub fn folder_images(dir: &std::path::Path) -> anyhow::Result<Vec<corridor_schema::folder::FolderImage>> {
    use corridor_schema::folder::{IMAGE_EXTENSIONS, list_images};
    let listing = list_images(dir)?;
    let note = listing.undecoded_note();
    if listing.images.is_empty() {
        anyhow::bail!(
            "{}: no images in this folder (read: {}){}",
            dir.display(),
            IMAGE_EXTENSIONS.join(", "),
            note.map(|n| format!("; {n}")).unwrap_or_default()
        );
    }
    if let Some(n) = note {
        eprintln!("warning: {}: {n}", dir.display());
    }
    Ok(listing.images)
}

/// Image arguments with each folder replaced by its images ([`folder_images`]: recursively,
/// sorted, as the annotator lists them), so `corridor predict models/synth photos/` works as
/// `photos/*.jpg` would.
pub fn expand_image_args(paths: &[std::path::PathBuf]) -> anyhow::Result<Vec<std::path::PathBuf>> {
    let mut out = Vec::with_capacity(paths.len());
    for p in paths {
        if p.is_dir() {
            out.extend(folder_images(p)?.into_iter().map(|i| i.path));
        } else {
            out.push(p.clone());
        }
    }
    Ok(out)
}

/// The progress bar of a command that works through a list of images (stderr; drawn only on a
/// terminal, so piped output and tests see nothing of it).
pub fn image_bar(len: usize) -> anyhow::Result<indicatif::ProgressBar> {
    let bar = indicatif::ProgressBar::new(len as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {pos}/{len} images ({per_sec}, eta {eta})",
        )?
        .progress_chars("=> "),
    );
    Ok(bar)
}

/// On Ctrl-C, ask a running `build` to stop: it finishes the image in hand, removes its staging
/// folder and exits 1 — nothing half-written is left under the dataset's name.
pub fn stop_builds_on_ctrl_c() {
    // A second handler (pipeline → build) is refused by ctrlc; the first one already does this.
    let _ = ctrlc::set_handler(corridor_dataset::build::interrupt);
}

/// Parse `U,V` (either may be negative or fractional: points may lie outside the frame).
pub fn parse_point(s: &str) -> Result<[f64; 2], String> {
    let (a, b) = s.split_once(',').ok_or_else(|| format!("expected U,V (e.g. 150,100), got `{s}`"))?;
    let parse = |t: &str| {
        t.trim().parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| format!("`{t}` is not a finite number"))
    };
    Ok([parse(a)?, parse(b)?])
}

/// Parse `W,H` or `WxH` (positive integers).
pub fn parse_size(s: &str) -> Result<[u32; 2], String> {
    let (a, b) = s.split_once([',', 'x']).ok_or_else(|| format!("expected W,H or WxH (e.g. 640x480), got `{s}`"))?;
    let parse = |t: &str| {
        t.trim().parse::<u32>().ok().filter(|&v| v > 0).ok_or_else(|| format!("`{t}` is not a positive integer"))
    };
    Ok([parse(a)?, parse(b)?])
}

/// Feature units on the command line (corridor-core has no clap; this maps onto [`Units`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum UnitsArg {
    /// 224×224 resize, 1 m = 5675 px (the authors' released labels).
    Paper,
    /// Normalized image coordinates from intrinsics.
    Normalized,
}

impl From<UnitsArg> for Units {
    fn from(u: UnitsArg) -> Units {
        match u {
            UnitsArg::Paper => Units::Paper,
            UnitsArg::Normalized => Units::Normalized,
        }
    }
}

/// The inverse of J_ω on the command line (maps onto [`Form`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum FormArg {
    /// Moore–Penrose pseudo-inverse, −J_ω⁺F = −(J_ω·F)/(J_ω·J_ω): the law itself (eq. 4).
    #[default]
    Pinv,
    /// Transpose, −J_ωᵀF: the paper's expanded eq. 8 (no normalisation).
    Transpose,
}

impl From<FormArg> for Form {
    fn from(f: FormArg) -> Form {
        match f {
            FormArg::Pinv => Form::Pinv,
            FormArg::Transpose => Form::Transpose,
        }
    }
}

/// The labeling profile and its overrides (DESIGN §2): defaults reproduce the paper.
#[derive(Debug, Clone, clap::Args)]
pub struct ProfileArgs {
    /// Feature units: `paper` (224×224, 1 m = 5675 px, λ = 100, VP must be inside the frame) or
    /// `normalized` (from intrinsics, λ = 2.2, VP may lie outside)
    #[arg(long, value_enum, default_value = "paper")]
    pub profile: UnitsArg,
    /// Inverse of J_ω: `pinv` (the law, eq. 4) or `transpose` (the paper's expanded eq. 8)
    #[arg(long, value_enum, default_value = "pinv")]
    pub form: FormArg,
    /// Error gain λ [default: 100 for paper, 2.2 for normalized]
    #[arg(long)]
    pub lambda: Option<f64>,
    /// Camera height h above the floor, m [default: 0.5]
    #[arg(long = "h")]
    pub h: Option<f64>,
    /// Forward speed ν*, m/s [default: 0.2]
    #[arg(long = "v")]
    pub v: Option<f64>,
    /// Camera distance l ahead of the wheel axle, m [default: 0]
    #[arg(long = "l", allow_hyphen_values = true)]
    pub l: Option<f64>,
    /// Lateral camera offset w, m [default: 0]
    #[arg(long = "w", allow_hyphen_values = true)]
    pub w: Option<f64>,
    /// Focal length fx in pixels (normalized profile; overrides the record's intrinsics)
    #[arg(long)]
    pub fx: Option<f64>,
    /// Focal length fy in pixels
    #[arg(long)]
    pub fy: Option<f64>,
    /// Principal point cx in pixels
    #[arg(long, allow_hyphen_values = true)]
    pub cx: Option<f64>,
    /// Principal point cy in pixels
    #[arg(long, allow_hyphen_values = true)]
    pub cy: Option<f64>,
}

impl ProfileArgs {
    pub fn profile(&self) -> Result<LabelProfile, String> {
        let mut p = LabelProfile::for_units(self.profile.into());
        p.form = self.form.into();
        let g = &mut p.gains;
        let set = |dst: &mut f64, v: Option<f64>, name: &str| -> Result<(), String> {
            if let Some(v) = v {
                if !v.is_finite() {
                    return Err(format!("--{name} must be a finite number"));
                }
                *dst = v;
            }
            Ok(())
        };
        set(&mut g.lambda, self.lambda, "lambda")?;
        set(&mut g.h, self.h, "h")?;
        set(&mut g.v_star, self.v, "v")?;
        set(&mut g.l, self.l, "l")?;
        set(&mut g.w, self.w, "w")?;
        if g.h <= 0.0 {
            return Err("--h (camera height) must be positive".into());
        }
        Ok(p)
    }

    /// Intrinsics from the flags, if all four are given; an error if only some are.
    pub fn intrinsics(&self) -> Result<Option<Intrinsics>, String> {
        match (self.fx, self.fy, self.cx, self.cy) {
            (Some(fx), Some(fy), Some(cx), Some(cy)) => {
                if fx <= 0.0 || fy <= 0.0 {
                    return Err("--fx and --fy must be positive".into());
                }
                Ok(Some(Intrinsics { fx, fy, cx, cy }))
            }
            (None, None, None, None) => Ok(None),
            _ => Err("give all four of --fx --fy --cx --cy, or none".into()),
        }
    }
}

/// A file name in `dir` for the overlay of `image` (`STEM.SUFFIX.png`), unique among those
/// already `taken` and never one of the `inputs` (canonical paths): `corridor tvs dir/* --overlay dir` run twice
/// lists last run's `a.tvs.png` as an input, which `a.jpg`'s overlay must not replace.
pub fn overlay_path(
    dir: &std::path::Path,
    image: &std::path::Path,
    suffix: &str,
    taken: &mut std::collections::HashSet<std::path::PathBuf>,
    inputs: &std::collections::HashSet<std::path::PathBuf>,
) -> std::path::PathBuf {
    let stem = image.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "image".into());
    let mut k = 0;
    loop {
        let name = if k == 0 { format!("{stem}.{suffix}.png") } else { format!("{stem}-{k}.{suffix}.png") };
        let p = dir.join(name);
        let is_input = p.canonicalize().is_ok_and(|c| inputs.contains(&c));
        if !is_input && taken.insert(p.clone()) {
            return p;
        }
        k += 1;
    }
}

/// The overlay of `image` as PNG bytes.
pub fn png_bytes(image: &std::path::Path, overlay: &image::RgbImage) -> anyhow::Result<Vec<u8>> {
    let mut bytes = Vec::new();
    use anyhow::Context;
    overlay
        .write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)
        .with_context(|| format!("encoding the overlay of {}", image.display()))?;
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_and_sizes_parse_with_signs_and_reject_junk() {
        assert_eq!(parse_point("-40,300.5").unwrap(), [-40.0, 300.5]);
        assert!(parse_point("40").is_err());
        assert!(parse_point("nan,1").is_err());
        assert_eq!(parse_size("640x480").unwrap(), [640, 480]);
        assert_eq!(parse_size("224,224").unwrap(), [224, 224]);
        assert!(parse_size("0x5").is_err());
    }
}
