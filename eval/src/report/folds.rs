//! The cross-validation page (`corridor cv`: per-fold bars of R², cv.json's table) and the
//! protocol page (`corridor pipeline --protocol both`: the grouped and the paper split's R² side
//! by side). Both self-contained like report.html, drawn with the report's own helpers.

use super::html::{Figure, STYLE, escape, figure, num, pct, with_ci};
use super::plots::{self, BarGroup};
use anyhow::{Context, Result};
use corridor_schema::Noise;
use corridor_schema::cv::{CvFile, MeanStd, ProtocolsFile};
use corridor_schema::io::write_atomic;
use plotters::style::RGBColor;
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// One colour per test set: clean in the CNN's green, the noises after it.
fn noise_colour(n: Noise) -> RGBColor {
    match n {
        Noise::Clean => plots::CNN_COLOUR,
        Noise::GaussianMild => RGBColor(70, 130, 200),
        Noise::GaussianStrong => RGBColor(30, 60, 140),
        Noise::Motion => RGBColor(200, 90, 40),
        Noise::Jpeg => RGBColor(150, 60, 150),
    }
}

fn mean_std(m: &MeanStd, digits: usize) -> String {
    match (m.mean, m.std) {
        (Some(a), Some(s)) => format!("{} ± {}", num(Some(a), digits), num(Some(s), digits)),
        (a, _) => num(a, digits),
    }
}

fn page_head(title: &str) -> String {
    format!(
        "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>{}</title><style>{STYLE}</style>\
</head><body><h1>{}</h1>",
        escape(title),
        escape(title)
    )
}

/// Write `cv_r2.png`, `cv_tvs.png` and `report.html` for `cv` into `out`; returns the page.
pub fn write_cv_report(out: &Path, cv: &CvFile) -> Result<PathBuf> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let noises: Vec<Noise> = cv.summary.iter().map(|s| s.noise).collect();
    let mut groups: Vec<BarGroup> = cv
        .per_fold
        .iter()
        .map(|f| BarGroup {
            name: format!("fold {}", f.fold + 1),
            values: noises
                .iter()
                .map(|n| f.test_sets.iter().find(|t| t.noise == *n).and_then(|t| t.r2).map(|r| (r, None)))
                .collect(),
        })
        .collect();
    let whisker = |m: &MeanStd| m.mean.map(|a| (a, m.std.map(|s| [a - s, a + s])));
    groups.push(BarGroup { name: "mean ± sd".into(), values: cv.summary.iter().map(|s| whisker(&s.r2)).collect() });
    let series: Vec<(&str, RGBColor)> = noises.iter().map(|n| (n.as_str(), noise_colour(*n))).collect();
    let r2_png = plots::r2_bars_png(
        &format!("CNN R² on each held-out fold ({} folds, {} split)", cv.folds, cv.split_protocol),
        &groups,
        &series,
        Some(("paper CNN ≈ 0.88", corridor_schema::metrics::PaperNumbers::PAPER.r2)),
    )?;
    write_atomic(&out.join("cv_r2.png"), &r2_png).context("writing cv_r2.png")?;

    let clean = cv.summary.iter().find(|s| s.noise == Noise::Clean);
    let mut tvs_groups: Vec<BarGroup> = cv
        .per_fold
        .iter()
        .map(|f| {
            let t = f.test_sets.iter().find(|t| t.noise == Noise::Clean);
            BarGroup {
                name: format!("fold {}", f.fold + 1),
                values: vec![t.and_then(|t| t.r2).map(|r| (r, None)), t.and_then(|t| t.tvs_r2).map(|r| (r, None))],
            }
        })
        .collect();
    if let Some(c) = clean {
        tvs_groups.push(BarGroup { name: "mean ± sd".into(), values: vec![whisker(&c.r2), whisker(&c.tvs_r2)] });
    }
    let tvs_png = plots::r2_bars_png(
        "Clean held-out images: CNN beside TVS (on the images it answered)",
        &tvs_groups,
        &[("CNN", plots::CNN_COLOUR), ("TVS (answered)", plots::TVS_COLOUR)],
        None,
    )?;
    write_atomic(&out.join("cv_tvs.png"), &tvs_png).context("writing cv_tvs.png")?;

    let mut h = page_head("Corridor-following CNN: cross-validation");
    let _ = write!(
        h,
        "<p class=\"muted\">source <code>{}</code> · {} folds · split protocol <b>{}</b> · model {} at {} px, {} epochs, \
batch {}, lr {} · seed {} · corridor {} · ω in rad/s, clockwise-positive</p>",
        escape(&cv.source),
        cv.folds,
        cv.split_protocol,
        escape(&cv.train.model),
        cv.train.input_size,
        cv.train.epochs,
        cv.train.batch,
        cv.train.lr,
        cv.seed,
        escape(&cv.tool_version)
    );
    if let Some(c) = clean {
        let _ = write!(
            h,
            "<p class=\"key\">Clean held-out folds: CNN R² <b>{}</b> (mean ± sample sd over {} folds; pooled over \
every held-out image: {}) · TVS {}.</p>",
            mean_std(&c.r2, 3),
            c.r2.n_folds,
            num(c.pooled_r2, 3),
            mean_std(&c.tvs_r2, 3)
        );
    }
    h.push_str(if cv.split_protocol == corridor_schema::SplitProtocol::Paper {
        "<p>Paper protocol: the folds split clean and noisy images one by one, so a held-out image's noisy or clean \
twin is usually trained on — these scores flatter the model (as the paper's did). Run with <code>--split \
grouped</code> for folds by source image.</p>"
    } else {
        "<p>Grouped protocol: the folds split the source images, so no held-out image has a twin in training. Each \
fold's held-out set holds its clean images and every noisy copy of them (a full test set per noise); the model of \
a fold trains on the clean image and the one seeded noise of every source of the other folds.</p>"
    });

    h.push_str(
        "<h2>Summary over folds</h2><table><tr><th>test set</th><th>CNN R²</th><th>MAE</th><th>RMSE</th>\
<th>pooled n</th><th>pooled R²</th><th>pooled MAE</th><th>TVS R² (answered)</th></tr>",
    );
    for s in &cv.summary {
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            s.noise,
            mean_std(&s.r2, 3),
            mean_std(&s.mae, 3),
            mean_std(&s.rmse, 3),
            s.pooled_n,
            num(s.pooled_r2, 3),
            num(s.pooled_mae, 3),
            mean_std(&s.tvs_r2, 3)
        );
    }
    h.push_str("</table>");

    h.push_str(
        "<h2>Per fold</h2><table><tr><th>fold</th><th>train / val images</th><th>best epoch</th><th>val R²</th>\
<th>test set</th><th>n</th><th>CNN R²</th><th>MAE</th><th>RMSE</th><th>TVS NIL</th><th>TVS R² (answered)</th></tr>",
    );
    for f in &cv.per_fold {
        for (i, t) in f.test_sets.iter().enumerate() {
            let lead = if i == 0 {
                format!(
                    "<td rowspan={0}>{1}</td><td rowspan={0}>{2} / {3}</td><td rowspan={0}>{4}</td><td rowspan={0}>{5}</td>",
                    f.test_sets.len(),
                    f.fold + 1,
                    f.train_images,
                    f.val_images,
                    f.best_epoch,
                    num(f.best_val_r2, 3)
                )
            } else {
                String::new()
            };
            let _ = write!(
                h,
                "<tr>{lead}<td>{}</td><td>{}</td><td>{}</td><td>{:.3}</td><td>{:.3}</td><td>{}</td><td>{}</td></tr>",
                t.noise,
                t.n,
                num(t.r2, 3),
                t.mae,
                t.rmse,
                pct(Some(t.tvs_nil_rate)),
                num(t.tvs_r2, 3)
            );
        }
    }
    h.push_str(
        "</table><p>Every fold's own report (bootstrap intervals, scatter plots, per-image predictions.csv) is in \
<code>folds/fold-N/report/</code>.</p><h2>Plots</h2><div class=\"figs\">",
    );
    for f in [
        Figure {
            title: "R² per held-out fold.".into(),
            caption:
                "The CNN on each fold's clean and single-noise held-out sets; the last group is the mean with ± 1 \
                      sample standard deviation. Values below −1 are cut at −1."
                    .into(),
            png: r2_png,
        },
        Figure {
            title: "CNN and TVS per fold.".into(),
            caption: "Clean held-out images: the CNN on all of them, TVS on those it answered.".into(),
            png: tvs_png,
        },
    ] {
        figure(&mut h, &f);
    }
    h.push_str("</div></body></html>\n");
    let path = out.join("report.html");
    write_atomic(&path, h.as_bytes()).context("writing report.html")?;
    Ok(path)
}

/// Write `protocols_r2.png` and `protocols.html` for `p` into `out`; returns the page.
pub fn write_protocols_report(out: &Path, p: &ProtocolsFile) -> Result<PathBuf> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let noises: Vec<Noise> = p.r2_gain_from_leak.iter().map(|d| d.noise).collect();
    let find = |i: usize, n: Noise| p.protocols.get(i).and_then(|r| r.test_sets.iter().find(|t| t.noise == n));
    let groups: Vec<BarGroup> = noises
        .iter()
        .map(|&n| BarGroup {
            name: n.to_string(),
            values: (0..p.protocols.len()).map(|i| find(i, n).and_then(|t| Some((t.cnn.r2?, t.cnn.r2_ci)))).collect(),
        })
        .collect();
    let colours = [plots::CNN_COLOUR, RGBColor(200, 60, 60)];
    let names: Vec<String> = p.protocols.iter().map(|r| format!("{} split", r.protocol)).collect();
    let series: Vec<(&str, RGBColor)> = names.iter().zip(colours).map(|(n, c)| (n.as_str(), c)).collect();
    let png = plots::r2_bars_png(
        "CNN R² per test set: leak-free (grouped) vs the paper's split",
        &groups,
        &series,
        Some(("paper CNN ≈ 0.88", corridor_schema::metrics::PaperNumbers::PAPER.r2)),
    )?;
    write_atomic(&out.join("protocols_r2.png"), &png).context("writing protocols_r2.png")?;

    let mut h = page_head("Corridor-following CNN: the paper's split beside a leak-free one");
    let _ = write!(
        h,
        "<p class=\"muted\">source <code>{}</code> · model {} at {} px, {} epochs, batch {}, lr {} · seed {} (the same \
for both) · corridor {}</p>",
        escape(&p.source),
        escape(&p.train.model),
        p.train.input_size,
        p.train.epochs,
        p.train.batch,
        p.train.lr,
        p.train.seed,
        escape(&p.tool_version)
    );
    let clean = |i: usize| find(i, Noise::Clean);
    if let (Some(g), Some(q)) = (clean(0), clean(1)) {
        let delta = p.r2_gain_from_leak.iter().find(|d| d.noise == Noise::Clean).and_then(|d| d.delta);
        let _ = write!(
            h,
            "<p class=\"key\">Clean test set: R² <b>{}</b> under the grouped split, <b>{}</b> under the paper's — the \
paper's protocol adds <b>{}</b>.</p>",
            with_ci(g.cnn.r2, g.cnn.r2_ci, 3).replace("<br>", " "),
            with_ci(q.cnn.r2, q.cnn.r2_ci, 3).replace("<br>", " "),
            num(delta, 3)
        );
    }
    h.push_str(
        "<p>Same source, seed, model and training budget; only the split differs. <b>grouped</b>: by source image, so \
no noisy copy of a test image is trained on. <b>paper</b>: every clean and noisy image drawn on its own (§II-B), so \
most test images have a twin in training. Each is scored on its own test set (clean images and every noise of them, \
95 % bootstrap intervals).</p><table><tr><th>test set</th>",
    );
    for r in &p.protocols {
        let _ = write!(h, "<th>{} R²</th>", r.protocol);
    }
    h.push_str("<th>paper − grouped</th>");
    for r in &p.protocols {
        let _ = write!(h, "<th>TVS R², {}</th>", r.protocol);
    }
    h.push_str("</tr>");
    for d in &p.r2_gain_from_leak {
        let _ = write!(h, "<tr><td>{}</td>", d.noise);
        for i in 0..p.protocols.len() {
            let t = find(i, d.noise);
            let _ =
                write!(h, "<td>{}</td>", t.map(|t| with_ci(t.cnn.r2, t.cnn.r2_ci, 3)).unwrap_or_else(|| "—".into()));
        }
        let _ = write!(h, "<td><b>{}</b></td>", num(d.delta, 3));
        for i in 0..p.protocols.len() {
            let _ = write!(h, "<td>{}</td>", num(find(i, d.noise).and_then(|t| t.tvs_r2), 3));
        }
        h.push_str("</tr>");
    }
    h.push_str(
        "</table><table><tr><th>protocol</th><th>train</th><th>val</th><th>test images</th><th>test images with a \
twin in train/val</th><th>folder</th></tr>",
    );
    for r in &p.protocols {
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td><code>{}/</code></td></tr>",
            r.protocol,
            r.train_images,
            r.val_images,
            r.test_images,
            r.test_images_with_twin_in_training,
            escape(&r.dir)
        );
    }
    h.push_str("</table><div class=\"figs\">");
    figure(
        &mut h,
        &Figure {
            title: "R² under both protocols.".into(),
            caption: "Each protocol's model on its own test sets, 95 % bootstrap intervals; the dashed line is the \
                      paper's ≈ 0.88."
                .into(),
            png,
        },
    );
    h.push_str("</div></body></html>\n");
    let path = out.join("protocols.html");
    write_atomic(&path, h.as_bytes()).context("writing protocols.html")?;
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use corridor_schema::SplitProtocol;
    use corridor_schema::cv::{CvFold, CvSummary, CvTestSet, NoiseDelta, ProtocolResult, ProtocolTestSet, TrainBudget};
    use corridor_schema::metrics::Regression;

    fn budget() -> TrainBudget {
        TrainBudget { model: "small".into(), epochs: 2, input_size: 32, batch: 8, lr: 0.005, seed: 0 }
    }

    /// Three folds with known R²: the page states mean ± sd as given, one bar image each, both
    /// PNGs embedded, nothing fetched.
    #[test]
    fn cv_page_shows_every_fold_and_the_spread() {
        let ts = |noise, r2: f64| CvTestSet {
            noise,
            n: 10,
            r2: Some(r2),
            mae: 0.1,
            rmse: 0.2,
            tvs_n: 8,
            tvs_r2: Some(0.9),
            tvs_mae: Some(0.05),
            tvs_nil_rate: 0.2,
        };
        let per_fold: Vec<CvFold> = [0.5, 0.6, 0.7]
            .iter()
            .enumerate()
            .map(|(i, &r)| CvFold {
                fold: i as u32,
                train_images: 40,
                val_images: 4,
                best_epoch: 2,
                best_val_r2: Some(0.4),
                test_sets: vec![ts(Noise::Clean, r), ts(Noise::Motion, r - 0.2)],
            })
            .collect();
        let ms = |m: f64, s: f64| MeanStd { n_folds: 3, mean: Some(m), std: Some(s) };
        let summary = vec![
            CvSummary {
                noise: Noise::Clean,
                r2: ms(0.6, 0.1),
                mae: ms(0.1, 0.0),
                rmse: ms(0.2, 0.0),
                tvs_r2: ms(0.9, 0.0),
                pooled_n: 30,
                pooled_r2: Some(0.61),
                pooled_mae: Some(0.1),
                pooled_rmse: Some(0.2),
            },
            CvSummary { noise: Noise::Motion, r2: ms(0.4, 0.1), ..summary_stub() },
        ];
        let cv = CvFile {
            schema_version: 1,
            tool_version: "0.1.0".into(),
            source: "sample_data".into(),
            split_protocol: SplitProtocol::Grouped,
            folds: 3,
            seed: 0,
            train: budget(),
            per_fold,
            summary,
        };
        let dir = tempfile::tempdir().unwrap();
        let page = write_cv_report(dir.path(), &cv).unwrap();
        let html = std::fs::read_to_string(page).unwrap();
        assert!(html.contains("CNN R² <b>0.600 ± 0.100</b>"), "{html}");
        assert!(html.contains("pooled over every held-out image: 0.610"));
        assert_eq!(html.matches("src=\"data:image/png;base64,").count(), 2);
        assert!(!html.contains("src=\"http") && !html.contains("<script"));
        assert!(dir.path().join("cv_r2.png").is_file() && dir.path().join("cv_tvs.png").is_file());
        // Three folds × two test sets in the per-fold table.
        assert_eq!(html.matches("<td>motion</td>").count(), 3 + 1);
    }

    fn summary_stub() -> CvSummary {
        let none = MeanStd { n_folds: 0, mean: None, std: None };
        CvSummary {
            noise: Noise::Motion,
            r2: none,
            mae: none,
            rmse: none,
            tvs_r2: none,
            pooled_n: 0,
            pooled_r2: None,
            pooled_mae: None,
            pooled_rmse: None,
        }
    }

    #[test]
    fn protocols_page_puts_both_r2_side_by_side() {
        let reg = |r2: f64| Regression {
            n: 20,
            r2: Some(r2),
            r2_ci: Some([r2 - 0.05, r2 + 0.05]),
            mae: 0.1,
            mae_ci: None,
            rmse: 0.1,
            rmse_ci: None,
        };
        let result = |protocol, r2: f64, twins| ProtocolResult {
            protocol,
            dir: protocol.to_string(),
            train_images: 300,
            val_images: 33,
            test_images_with_twin_in_training: twins,
            test_images: 100,
            test_sets: vec![ProtocolTestSet { noise: Noise::Clean, cnn: reg(r2), tvs_r2: Some(0.95) }],
        };
        let p = ProtocolsFile {
            schema_version: 1,
            tool_version: "0.1.0".into(),
            source: "s".into(),
            train: budget(),
            protocols: vec![result(SplitProtocol::Grouped, 0.7, 0), result(SplitProtocol::Paper, 0.85, 91)],
            r2_gain_from_leak: vec![NoiseDelta { noise: Noise::Clean, delta: Some(0.15) }],
        };
        let dir = tempfile::tempdir().unwrap();
        let html = std::fs::read_to_string(write_protocols_report(dir.path(), &p).unwrap()).unwrap();
        assert!(html.contains("paper's protocol adds <b>0.150</b>"), "{html}");
        assert!(html.contains("R² <b>0.700 <small>[0.650, 0.750]</small></b> under the grouped split"), "{html}");
        assert!(html.contains("<td>91</td>") && html.contains("<code>paper/</code>"));
        assert_eq!(html.matches("src=\"data:image/png;base64,").count(), 1);
        assert!(dir.path().join("protocols_r2.png").is_file());
    }
}
