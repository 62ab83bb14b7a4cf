//! report.html: one self-contained page (plots embedded as base64 PNG data URIs, inline CSS, no
//! script, no network), so it opens offline, mails as one file and archives as one file.

use corridor_schema::metrics::{MetricsFile, Regression, TestSetMetrics};
use std::fmt::Write;

/// A plot to embed.
pub struct Figure {
    pub title: String,
    pub caption: String,
    pub png: Vec<u8>,
}

/// One tile of the arrow strip, described under it.
pub struct StripEntry {
    pub file_name: String,
    pub truth: f64,
    pub cnn: f64,
    pub tvs: Option<f64>,
}

/// Standard base64 (RFC 4648, with padding), for data URIs.
pub fn base64(bytes: &[u8]) -> String {
    use base64::Engine;
    base64::engine::general_purpose::STANDARD.encode(bytes)
}

/// Escape text for HTML element content and attribute values.
pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// A number to `digits` decimals; `—` when undefined. A value that rounds to zero prints
/// without a sign (no "-0.000").
pub(crate) fn num(v: Option<f64>, digits: usize) -> String {
    match v {
        Some(v) => unsigned_zero(format!("{v:.digits$}")),
        None => "—".into(),
    }
}

fn unsigned_zero(s: String) -> String {
    if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') { s[1..].to_string() } else { s }
}

pub(crate) fn pct(v: Option<f64>) -> String {
    v.map(|v| format!("{:.2} %", v * 100.0)).unwrap_or_else(|| "—".into())
}

pub(crate) fn with_ci(v: Option<f64>, ci: Option<[f64; 2]>, digits: usize) -> String {
    match (v, ci) {
        (Some(v), Some([a, b])) => {
            format!("{}<br><small>[{}, {}]</small>", num(Some(v), digits), num(Some(a), digits), num(Some(b), digits))
        }
        (v, _) => num(v, digits),
    }
}

fn regression_cells(r: Option<&Regression>) -> String {
    match r {
        Some(r) => format!(
            "<td>{}</td><td>{}</td><td>{}</td>",
            with_ci(r.r2, r.r2_ci, 3),
            with_ci(Some(r.mae), r.mae_ci, 3),
            with_ci(Some(r.rmse), r.rmse_ci, 3)
        ),
        None => "<td>—</td><td>—</td><td>—</td>".into(),
    }
}

pub(crate) const STYLE: &str = "body{font-family:system-ui,'DejaVu Sans',sans-serif;margin:24px auto;max-width:1200px;\
color:#222;line-height:1.4}h1{margin-bottom:4px}h2{margin-top:32px;border-bottom:1px solid #ccc}\
table{border-collapse:collapse;margin:8px 0;font-size:13px}td,th{border:1px solid #ccc;padding:4px 8px;text-align:right}td{white-space:nowrap}\
th{background:#f3f3f3}td:first-child,th:first-child{text-align:left}small{color:#666}\
.muted{color:#666}.figs{display:flex;flex-wrap:wrap;gap:12px}figure{margin:0}\
figcaption{font-size:13px;color:#444;max-width:720px}.key{font-size:20px}\
.sw{display:inline-block;width:14px;height:14px;vertical-align:middle;border:1px solid #333}";

pub(crate) fn figure(out: &mut String, f: &Figure) {
    let _ = write!(
        out,
        "<figure><img alt=\"{}\" src=\"data:image/png;base64,{}\"><figcaption><b>{}</b> {}</figcaption></figure>",
        escape(&f.title),
        base64(&f.png),
        escape(&f.title),
        escape(&f.caption)
    );
}

fn test_set_name(t: &TestSetMetrics) -> String {
    if t.noise == corridor_schema::Noise::Clean { "clean".into() } else { format!("noise: {}", t.noise) }
}

/// The whole page. `figures` are shown in order after the tables; the strip (PNG bytes and one
/// entry per tile) closes the page.
pub fn render(m: &MetricsFile, figures: &[Figure], strip: Option<(&[u8], &[StripEntry])>) -> String {
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>corridor evaluation</title>\
<style>{STYLE}</style></head><body><h1>Corridor-following CNN: evaluation</h1>\
<p class=\"muted\">run <code>{}</code> · dataset <code>{}</code> · corridor {} · ω in rad/s, clockwise-positive \
(turn right &gt; 0) · intervals are {:.0} % percentile bootstrap, {} resamples, seed {}</p>",
        escape(&m.run),
        escape(&m.dataset),
        escape(&m.tool_version),
        m.bootstrap.level * 100.0,
        m.bootstrap.resamples,
        m.bootstrap.seed
    );

    // The headline: clean test set R², unreliable accuracy, TVS on the same images.
    if let Some(clean) = m.test_sets.iter().find(|t| t.noise == corridor_schema::Noise::Clean) {
        let _ = write!(
            h,
            "<p class=\"key\">Clean test set (n = {}): CNN R² <b>{}</b>{} (paper ≈ {:.2}) · TVS baseline R² {} on the {} \
images it answered, NIL on {}.",
            clean.n_images,
            num(clean.cnn.r2, 3),
            clean
                .cnn
                .r2_ci
                .map(|[a, b]| format!(" <small>[{}, {}]</small>", num(Some(a), 3), num(Some(b), 3)))
                .unwrap_or_default(),
            m.paper.r2,
            num(clean.tvs.answered.as_ref().and_then(|r| r.r2), 3),
            clean.tvs.answered.as_ref().map_or(0, |r| r.n),
            pct(Some(clean.tvs.nil_rate))
        );
        if let Some(u) = &m.unreliable {
            let _ = write!(
                h,
                " Unreliable images: accuracy <b>{}</b> (paper {}), FP score {} (paper {:.3}).",
                pct(u.accuracy_mean),
                pct(Some(m.paper.accuracy)),
                num(u.fp_score_mean, 3),
                m.paper.fp_score
            );
        }
        h.push_str("</p>");
    }

    h.push_str(
        "<h2>Regression of ω on the test sets</h2><p>Each noisy test set holds one copy of every clean test image \
under that noise; no source image of the test split is in train or validation (the split is grouped by source, \
unlike the paper's). TVS, the traditional line-segment pipeline, is scored on the images it answered, with the \
CNN on exactly those images beside it, and over all images with a NIL taken as “go straight” (ω = 0).</p>\
<table><tr><th rowspan=2>test set</th><th rowspan=2>n</th><th colspan=3>CNN</th><th rowspan=2>paper R²</th>\
<th rowspan=2>TVS NIL</th><th colspan=3>TVS on answered images</th><th rowspan=2>CNN R² on the same</th>\
<th rowspan=2>TVS R², NIL = straight</th></tr><tr><th>R²</th><th>MAE</th><th>RMSE</th><th>R²</th><th>MAE</th>\
<th>RMSE</th></tr>",
    );
    for t in &m.test_sets {
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{}</td>{}<td>≈ {:.2}</td><td>{}</td>{}<td>{}</td><td>{}</td></tr>",
            escape(&test_set_name(t)),
            t.n_images,
            regression_cells(Some(&t.cnn)),
            m.paper.r2,
            pct(Some(t.tvs.nil_rate)),
            regression_cells(t.tvs.answered.as_ref()),
            with_ci(t.tvs.cnn_on_answered.and_then(|r| r.r2), t.tvs.cnn_on_answered.and_then(|r| r.r2_ci), 3),
            num(t.tvs.r2_nil_as_straight, 3)
        );
    }
    h.push_str("</table>");

    h.push_str(
        "<p>Scored the second way: TVS's partial answers (vanishing point found, median line not: ω from x_v alone, \
θ_v = 0) counted as answers, where the table above counts them as NIL.</p><table><tr><th>test set</th><th>ok</th>\
<th>partial</th><th>NIL</th><th>TVS R² on ok + partial</th><th>MAE</th><th>CNN R² on the same</th>\
<th>TVS R², NIL = straight</th></tr>",
    );
    for t in &m.test_sets {
        let tv = &t.tvs;
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            escape(&test_set_name(t)),
            tv.n_ok,
            tv.n_partial,
            tv.n_nil,
            num(tv.answered_with_partial.as_ref().and_then(|r| r.r2), 3),
            num(tv.answered_with_partial.as_ref().map(|r| r.mae), 3),
            num(tv.cnn_on_answered_with_partial.as_ref().and_then(|r| r.r2), 3),
            num(tv.r2_nil_as_straight_with_partial, 3)
        );
    }
    h.push_str("</table>");

    // A heatmap run also has a point of its own: the centroid of its heat (what ω was read from).
    let looked = m.attention.is_some();
    h.push_str(
        "<h2>Vanishing point from ω (deep feature, eq. 9)</h2><p>The CNN's x_v is recovered from its predicted ω by \
inverting ω = λ(x_v + x_v³) with Cardano's formula, then mapped to the image's pixels; TVS's is the u of its \
vanishing point. Errors are |u − u_true| in pixels.",
    );
    if looked {
        h.push_str(
            " This run is a heatmap network: its attention columns are the u of its heat's centroid, the point its ω \
was read from (<code>corridor predict --overlay</code> rings it).",
        );
    }
    h.push_str(
        "</p><table><tr><th>test set</th><th>ground truth</th>\
<th>n</th><th>CNN mean</th><th>CNN median</th><th>TVS mean (answered)</th><th>TVS median</th>\
<th>CNN mean on TVS-answered</th>",
    );
    if looked {
        h.push_str("<th>attention mean</th><th>attention median</th>");
    }
    h.push_str("</tr>");
    for t in &m.test_sets {
        let x = &t.x_v;
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>",
            escape(&test_set_name(t)),
            escape(&x.ground_truth),
            x.n,
            num(x.cnn_mae_px, 1),
            num(x.cnn_median_px, 1),
            num(x.tvs_mae_px, 1),
            num(x.tvs_median_px, 1),
            num(x.cnn_mae_px_on_tvs_answered, 1)
        );
        if looked {
            let _ = write!(h, "<td>{}</td><td>{}</td>", num(x.attention_mae_px, 1), num(x.attention_median_px, 1));
        }
        h.push_str("</tr>");
    }
    h.push_str("</table>");
    h.push_str("<h2>Unreliable images (vanishing point outside the frame)</h2>");
    match &m.unreliable {
        None => h.push_str("<p>No unreliable images with judgments in this dataset.</p>"),
        Some(u) => {
            let _ = write!(
                h,
                "<p>{} images, {} judgments ({} not matched to an image of the split). Accuracy (eq. 11) is the share \
of images whose predicted ω has the sign of the judge's LEFT/RIGHT; the false-positive score (eq. 12) is the mean \
|ω| of the wrongly-signed predictions. Both are computed per judge per pass (unsure answers left out) and averaged, \
as the paper does.</p><table><tr><th></th><th>accuracy</th><th>FP score</th><th>FP, % of the largest test |ω|</th>\
</tr><tr><td>CNN</td><td>{}</td><td>{}</td><td>{}</td></tr><tr><td>TVS (answered {} of images)</td><td>{}</td>\
<td>{}</td><td></td></tr><tr><td>paper (CNN)</td><td>{}</td><td>{:.3}</td><td></td></tr></table>\
<p>Largest |ω| in the test set: {} rad/s. Judges' consistency across passes (same answer in every pass): {}; \
agreement between judges on their majority answers, Fleiss' κ: {}.</p>",
                u.n_images,
                u.n_judgments,
                u.n_unmatched,
                pct(u.accuracy_mean),
                num(u.fp_score_mean, 3),
                u.fp_score_pct_of_max.map(|v| format!("{v:.1} %")).unwrap_or_else(|| "—".into()),
                pct(Some(1.0 - u.tvs_nil_rate)),
                pct(u.tvs_accuracy_mean),
                num(u.tvs_fp_score_mean, 3),
                pct(Some(m.paper.accuracy)),
                m.paper.fp_score,
                num(u.max_test_abs_omega, 3),
                pct(u.consistency_mean),
                num(u.fleiss_kappa, 3)
            );
            h.push_str("<table><tr><th>judge</th><th>pass</th><th>n</th><th>accuracy</th><th>FP score</th></tr>");
            for p in &u.per_pass {
                let _ = write!(
                    h,
                    "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                    escape(&p.annotator),
                    p.pass,
                    p.n,
                    pct(p.accuracy),
                    num(p.fp_score, 3)
                );
            }
            h.push_str("</table>");
        }
    }
    if let Some(a) = &m.attention {
        let _ = write!(
            h,
            "<p>Where the CNN is unsure: how wide its heat lies about its centroid (<code>predict --json</code>'s <code>attention_spread</code>, \
1 = half the frame): median {} on the {} clean test images, {} on the {} unreliable ones (VP out of view). As a \
flag for “do not trust this answer”, the spread's ROC AUC is <b>{}</b> (0.5 is a coin, 1 a perfect flag).</p>",
            num(a.spread_median_reliable, 3),
            a.n_reliable,
            num(a.spread_median_unreliable, 3),
            a.n_unreliable,
            num(a.spread_auc, 3)
        );
        if !a.coverage.is_empty() {
            h.push_str(
                "<p>Answering only where the heat is narrow: the CNN on the clean test images of narrowest \
spread, for each share kept (a risk–coverage table; the threshold is what to set on \
<code>attention_spread</code>).</p><table><tr><th>share kept</th><th>n</th><th>spread ≤</th><th>CNN R²</th>\
<th>CNN MAE</th></tr>",
            );
            for c in &a.coverage {
                let _ = write!(
                    h,
                    "<tr><td>{:.0} %</td><td>{}</td><td>{:.3}</td><td>{}</td><td>{:.3}</td></tr>",
                    c.keep * 100.0,
                    c.n,
                    c.max_spread,
                    num(c.cnn_r2, 3),
                    c.cnn_mae
                );
            }
            h.push_str("</table>");
        }
    }

    h.push_str("<h2>Plots</h2><div class=\"figs\">");
    for f in figures {
        figure(&mut h, f);
    }
    h.push_str("</div>");

    if let Some((png, entries)) = strip {
        h.push_str(
            "<h2>Test images with steering arrows</h2><p><span class=\"sw\" style=\"background:#000\"></span> ground \
truth · <span class=\"sw\" style=\"background:#00c846\"></span> CNN · <span class=\"sw\" style=\"background:#ffd700\">\
</span> TVS (a yellow cross where it returned NIL). Each arrow leans by atan(ω · 1 s), right for a right turn. \
A heatmap CNN's images show where it looked: its heat, and a cyan ring at the point its answer was read from.</p>",
        );
        let _ = write!(
            h,
            "<img alt=\"arrow strip\" style=\"max-width:100%\" src=\"data:image/png;base64,{}\">",
            base64(png)
        );
        h.push_str("<table><tr><th>#</th><th>image</th><th>true ω</th><th>CNN ω</th><th>TVS ω</th></tr>");
        for (i, e) in entries.iter().enumerate() {
            let _ = write!(
                h,
                "<tr><td>{}</td><td>{}</td><td>{:.3}</td><td>{:.3}</td><td>{}</td></tr>",
                i + 1,
                escape(&e.file_name),
                e.truth,
                e.cnn,
                e.tvs.map(|w| format!("{w:.3}")).unwrap_or_else(|| "NIL".into())
            );
        }
        h.push_str("</table>");
    }
    h.push_str("</body></html>\n");
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    /// RFC 4648 §10 test vectors.
    #[test]
    fn base64_matches_rfc_4648_vectors() {
        for (i, o) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(i.as_bytes()), o);
        }
        assert_eq!(base64(&[0xff, 0xfe, 0xfd]), "//79");
    }

    #[test]
    fn escape_neutralises_markup() {
        assert_eq!(escape("<a href=\"x\">&</a>"), "&lt;a href=&quot;x&quot;&gt;&amp;&lt;/a&gt;");
    }

    #[test]
    fn intervals_and_missing_values_format() {
        assert_eq!(with_ci(Some(0.5), Some([0.25, 0.75]), 2), "0.50<br><small>[0.25, 0.75]</small>");
        assert_eq!(with_ci(None, Some([0.25, 0.75]), 2), "—");
        assert_eq!(pct(Some(0.7875)), "78.75 %");
        assert_eq!(num(Some(-0.0001), 3), "0.000");
        assert_eq!(num(Some(-0.25), 2), "-0.25");
    }
}
