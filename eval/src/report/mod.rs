//! The evaluation report: PNG plots (plotters), a strip of test images with steering arrows
//! (imageproc), and a self-contained report.html, all written next to metrics.json; and the
//! picture of where a heatmap network looked (`corridor predict --overlay`).

pub mod arrows;
pub mod attention;
pub mod folds;
pub mod html;
pub mod loss_curve;
pub mod plots;
pub mod trajectories;

use crate::score::ImageResult;
use anyhow::{Context, Result};
use corridor_schema::io::write_atomic;
use corridor_schema::metrics::MetricsFile;
use corridor_schema::{Noise, Split};
use image::RgbImage;
use std::path::{Path, PathBuf};

/// A test image chosen for the arrow strip, with its results.
pub struct StripImage<'a> {
    pub image: RgbImage,
    pub result: &'a ImageResult,
}

fn write_png(out: &Path, name: &str, png: &[u8]) -> Result<()> {
    write_atomic(&out.join(name), png).with_context(|| format!("writing {name}"))
}

/// Write metrics.json, every PNG and report.html into `out` (created if missing); returns the
/// path of report.html. Each file is written atomically.
pub fn write(out: &Path, m: &MetricsFile, results: &[ImageResult], strip: &[StripImage<'_>]) -> Result<PathBuf> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let json = serde_json::to_vec_pretty(m)?;
    write_atomic(&out.join("metrics.json"), &json).context("writing metrics.json")?;

    let mut figures = Vec::new();
    let groups: Vec<plots::BarGroup> = m
        .test_sets
        .iter()
        .map(|t| plots::BarGroup {
            name: t.noise.to_string(),
            values: vec![
                t.cnn.r2.map(|r| (r, t.cnn.r2_ci)),
                t.tvs.answered.and_then(|a| Some((a.r2?, a.r2_ci))),
                t.tvs.r2_nil_as_straight.map(|r| (r, None)),
            ],
        })
        .collect();
    let png = plots::r2_bars_png(
        "R² of ω per test set (95 % bootstrap intervals)",
        &groups,
        &[
            ("CNN", plots::CNN_COLOUR),
            ("TVS (answered)", plots::TVS_COLOUR),
            ("TVS (NIL = straight)", plotters::style::RGBColor(150, 120, 40)),
        ],
        Some(("paper CNN ≈ 0.88", m.paper.r2)),
    )?;
    write_png(out, "r2_by_test_set.png", &png)?;
    figures.push(html::Figure {
        title: "R² per test set.".into(),
        caption: "CNN and the TVS baseline on the clean test set and each single-noise test set; the dashed line \
                  is the paper's ≈ 0.88. Values below −1 are cut at −1."
            .into(),
        png,
    });

    for t in &m.test_sets {
        let of_set = |r: &&ImageResult| r.split == Split::Test && r.noise == t.noise && r.truth.is_some();
        let cnn: Vec<(f64, f64)> = results.iter().filter(of_set).map(|r| (r.truth.unwrap_or(0.0), r.cnn)).collect();
        let tvs: Vec<(f64, f64)> =
            results.iter().filter(of_set).filter_map(|r| Some((r.truth?, r.tvs.omega()?))).collect();
        let r2 = t.cnn.r2.map(|r| format!("{r:.3}")).unwrap_or_else(|| "—".into());
        let png = plots::scatter_png(&format!("{}: predicted vs true ω (CNN R² {r2})", t.noise), &cnn, &tvs)?;
        write_png(out, &format!("scatter_{}.png", t.noise), &png)?;
        figures.push(html::Figure {
            title: format!("Predicted vs true ω, {} test set.", t.noise),
            caption: "A perfect predictor lies on the diagonal.".into(),
            png,
        });
    }

    let clean = |r: &&ImageResult| r.split == Split::Test && r.noise == Noise::Clean && r.truth.is_some();
    let res_cnn: Vec<f64> = results.iter().filter(clean).map(|r| r.cnn - r.truth.unwrap_or(0.0)).collect();
    let res_tvs: Vec<f64> = results.iter().filter(clean).filter_map(|r| Some(r.tvs.omega()? - r.truth?)).collect();
    if !res_cnn.is_empty() {
        let png = plots::residual_histogram_png("Residuals on the clean test set", &res_cnn, &res_tvs)?;
        write_png(out, "residuals_clean.png", &png)?;
        figures.push(html::Figure {
            title: "Residuals, clean test set.".into(),
            caption: "Predicted − true ω, as a share of each method's images.".into(),
            png,
        });
    }

    if let Some(u) = &m.unreliable {
        let groups = vec![
            plots::BarGroup {
                name: "accuracy (eq. 11)".into(),
                values: vec![
                    u.accuracy_mean.map(|a| (a, None)),
                    u.tvs_accuracy_mean.map(|a| (a, None)),
                    Some((m.paper.accuracy, None)),
                ],
            },
            plots::BarGroup {
                name: "FP score (eq. 12), rad/s".into(),
                values: vec![
                    u.fp_score_mean.map(|a| (a, None)),
                    u.tvs_fp_score_mean.map(|a| (a, None)),
                    Some((m.paper.fp_score, None)),
                ],
            },
        ];
        let top = groups.iter().flat_map(|g| g.values.iter().flatten().map(|v| v.0)).fold(1.0_f64, f64::max);
        let png = plots::grouped_bars_png(
            "Unreliable images: agreement with human LEFT/RIGHT",
            "",
            &groups,
            &[("CNN", plots::CNN_COLOUR), ("TVS (answered)", plots::TVS_COLOUR), ("paper CNN", plots::PAPER_COLOUR)],
            (0.0, top * 1.5),
            None,
        )?;
        write_png(out, "unreliable.png", &png)?;
        figures.push(html::Figure {
            title: "Unreliable images.".into(),
            caption: "Accuracy: share of images turned the judges' way (higher is better). FP score: mean |ω| of the \
                      wrongly-signed turns (lower is better). Means over judges and passes."
                .into(),
            png,
        });
    }

    let tiles: Vec<arrows::Tile<'_>> = strip
        .iter()
        .map(|s| arrows::Tile {
            image: &s.image,
            truth: s.result.truth.unwrap_or(0.0),
            cnn: s.result.cnn,
            tvs: s.result.tvs.omega(),
        })
        .collect();
    let strip_png = if tiles.is_empty() { None } else { Some(plots::encode_png(&arrows::strip(&tiles, 180))?) };
    if let Some(png) = &strip_png {
        write_png(out, "arrows.png", png)?;
    }
    let entries: Vec<html::StripEntry> = strip
        .iter()
        .map(|s| html::StripEntry {
            file_name: s.result.file_name.clone(),
            truth: s.result.truth.unwrap_or(0.0),
            cnn: s.result.cnn,
            tvs: s.result.tvs.omega(),
        })
        .collect();
    let page = html::render(m, &figures, strip_png.as_deref().map(|p| (p, entries.as_slice())));
    let path = out.join("report.html");
    write_atomic(&path, page.as_bytes()).context("writing report.html")?;
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::score::{CnnAttention, ImageResult, Judgments, ScoreContext, TvsOutcome, score};
    use crate::unreliable::Judged;
    use corridor_core::camera::ImageSize;
    use corridor_core::metrics::Bootstrap;
    use corridor_schema::Choice;

    /// A synthetic evaluation: 12 clean + 12 motion test images with a good CNN and a TVS that
    /// NILs every third image, 4 judged unreliable images. Writes the whole report into
    /// `REPORT_PREVIEW_DIR` when set (to look at it), else a temp folder.
    #[test]
    fn write_produces_every_file_and_a_self_contained_page() {
        let mut results = Vec::new();
        for noise in [Noise::Clean, Noise::Motion] {
            for i in 0..12 {
                let t = f64::from(i) / 4.0 - 1.4;
                let err = if noise == Noise::Clean { 0.1 } else { 0.25 } * if i % 2 == 0 { 1.0 } else { -1.0 };
                results.push(ImageResult {
                    file_name: format!("images/test/{i}_{noise}.png"),
                    noise,
                    split: Split::Test,
                    size: ImageSize::new(160, 120),
                    truth: Some(t),
                    cnn: t + err,
                    tvs: if i % 3 == 0 {
                        TvsOutcome::Nil { reason: "no consistent VP".into() }
                    } else {
                        TvsOutcome::Answered { omega: t * 0.8, vp_u: 80.0 + t * 20.0 }
                    },
                    gt_vp_u: None,
                    attention: Some(CnnAttention { u_px: 80.0, v_px: 60.0, spread: 0.3 + f64::from(i) / 100.0 }),
                });
            }
        }
        let mut judged = Vec::new();
        for i in 0..4 {
            let name = format!("images/unreliable/u{i}.png");
            results.push(ImageResult {
                file_name: name.clone(),
                noise: Noise::Clean,
                split: Split::Unreliable,
                size: ImageSize::new(160, 120),
                truth: None,
                cnn: if i == 3 { -0.3 } else { 0.5 },
                tvs: TvsOutcome::Nil { reason: "VP outside the frame".into() },
                gt_vp_u: None,
                attention: Some(CnnAttention { u_px: 150.0, v_px: 60.0, spread: [0.5, 0.6, 0.2, 0.7][i] }),
            });
            for (a, pass) in [("ann", 1), ("ann", 2), ("bob", 1)] {
                judged.push(Judged { image: name.clone(), annotator: a.into(), pass, choice: Choice::Right });
            }
        }
        let ctx = ScoreContext {
            run: "runs/x/run".into(),
            dataset: "runs/x/dataset".into(),
            bootstrap: Bootstrap { resamples: 200, level: 0.95, seed: 0 },
            lambda: Some(100.0),
        };
        let m = score(&results, &Judgments { n_rows: judged.len(), judged, n_unmatched: 0 }, &ctx);
        let img = RgbImage::from_fn(160, 120, |x, y| image::Rgb([(x + y) as u8, 90, 140]));
        let strip: Vec<StripImage<'_>> =
            [0, 6, 11].iter().map(|&i| StripImage { image: img.clone(), result: &results[i] }).collect();
        let tmp = tempfile::tempdir().unwrap();
        let out = std::env::var_os("REPORT_PREVIEW_DIR").map(PathBuf::from).unwrap_or_else(|| tmp.path().to_path_buf());
        let page = write(&out, &m, &results, &strip).unwrap();
        for f in [
            "metrics.json",
            "report.html",
            "r2_by_test_set.png",
            "scatter_clean.png",
            "scatter_motion.png",
            "residuals_clean.png",
            "unreliable.png",
            "arrows.png",
        ] {
            assert!(out.join(f).is_file(), "{f} missing");
        }
        let back = corridor_schema::metrics::read_metrics(&out.join("metrics.json")).unwrap();
        // serde_json's float parsing may differ from the written value in the last bit.
        assert_eq!((back.test_sets.len(), back.unreliable.as_ref().map(|u| u.n_images)), (2, Some(4)));
        assert!((back.test_sets[1].cnn.r2.unwrap() - m.test_sets[1].cnn.r2.unwrap()).abs() < 1e-12);
        let html = std::fs::read_to_string(page).unwrap();
        // Self-contained: six embedded PNGs, nothing fetched from anywhere.
        assert_eq!(html.matches("src=\"data:image/png;base64,").count(), 6);
        assert!(!html.contains("src=\"http") && !html.contains("<link") && !html.contains("<script"));
        // The paper's numbers sit beside ours, and TVS's numbers are stated.
        assert!(html.contains("78.75 %") && html.contains("0.180") && html.contains("≈ 0.88"));
        assert!(html.contains("TVS baseline R²"));
        // 3 of 4 unreliable images turned right as every judge said: 75 %.
        assert!(html.contains("accuracy <b>75.00 %</b>"), "{html}");
        // The spread's flag: clean test spreads 0.30…0.41, unreliable 0.5, 0.6, 0.2, 0.7 — three
        // of them above all twelve, 0.2 below all: AUC (3·12 + 0)/(4·12) = 0.75.
        assert!(html.contains("ROC AUC is <b>0.750</b>"), "{html}");
        assert!(html.contains("<th>attention mean</th>"));
        // Keeping half of the 12 clean images, the narrowest six: spreads up to 0.35.
        assert!(html.contains("<tr><td>50 %</td><td>6</td><td>0.350</td>"), "{html}");
    }
}
