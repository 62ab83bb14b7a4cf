//! The report's plots, drawn with plotters into an in-memory RGB buffer and encoded as PNG bytes
//! (so the caller can write them atomically and embed them in report.html).
//!
//! Text uses the bundled DejaVu Sans (`assets/`), registered once with plotters' ab_glyph font
//! loader: no system fonts are needed, so the plots look the same on every machine.

use anyhow::{Result, anyhow};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::sync::Once;

const FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");
const FAMILY: &str = "sans-serif";

/// Series colours: ground truth black, CNN green, TVS yellow (as in the paper's figure); the
/// yellow is darkened a little so it reads on white.
pub const CNN_COLOUR: RGBColor = RGBColor(0, 150, 60);
pub const TVS_COLOUR: RGBColor = RGBColor(220, 170, 0);
pub const PAPER_COLOUR: RGBColor = RGBColor(90, 90, 200);

pub(crate) fn register_font() -> Result<()> {
    static ONCE: Once = Once::new();
    let mut result = Ok(());
    ONCE.call_once(|| {
        result = plotters::style::register_font(FAMILY, FontStyle::Normal, FONT)
            .map_err(|_| anyhow!("the bundled font assets/DejaVuSans.ttf could not be loaded"));
    });
    result
}

/// Draw with `f` on a white `w`×`h` canvas and return the PNG bytes.
fn render(w: u32, h: u32, f: impl FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> Result<()>) -> Result<Vec<u8>> {
    register_font()?;
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow!("plot: {e}"))?;
        f(&root)?;
        root.present().map_err(|e| anyhow!("plot: {e}"))?;
    }
    let img = image::RgbImage::from_raw(w, h, buf).ok_or_else(|| anyhow!("plot buffer has the wrong size"))?;
    encode_png(&img)
}

/// PNG bytes of an RGB image.
pub fn encode_png(img: &image::RgbImage) -> Result<Vec<u8>> {
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png)?;
    Ok(out.into_inner())
}

/// The legend every plot of the report uses: a translucent white box with a black border.
fn draw_legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
    position: SeriesLabelPosition,
) -> Result<()> {
    chart
        .configure_series_labels()
        .position(position)
        .label_font((FAMILY, 13))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(pe)
}

fn pe<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("plot: {e}")
}

/// A symmetric axis range covering every value with a 10 % margin (at least ±0.1).
fn symmetric_range(values: impl Iterator<Item = f64>) -> f64 {
    let m = values.filter(|v| v.is_finite()).fold(0.1_f64, |m, v| m.max(v.abs()));
    m * 1.1
}

/// Predicted vs true ω for one test set: CNN (green) and TVS where it answered (yellow), with
/// the identity line a perfect predictor would sit on.
pub fn scatter_png(title: &str, cnn: &[(f64, f64)], tvs: &[(f64, f64)]) -> Result<Vec<u8>> {
    let r = symmetric_range(cnn.iter().chain(tvs).flat_map(|&(t, p)| [t, p]));
    render(520, 480, |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(title, (FAMILY, 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(52)
            .build_cartesian_2d(-r..r, -r..r)
            .map_err(pe)?;
        chart
            .configure_mesh()
            .x_desc("true ω (rad/s, clockwise +)")
            .y_desc("predicted ω")
            .light_line_style(RGBColor(238, 238, 238))
            .label_style((FAMILY, 12))
            .draw()
            .map_err(pe)?;
        chart.draw_series(LineSeries::new([(-r, -r), (r, r)], BLACK.mix(0.6))).map_err(pe)?;
        chart
            .draw_series(tvs.iter().map(|&p| TriangleMarker::new(p, 4, TVS_COLOUR.filled())))
            .map_err(pe)?
            .label(format!("TVS ({} answered)", tvs.len()))
            .legend(|(x, y)| TriangleMarker::new((x, y), 4, TVS_COLOUR.filled()));
        chart
            .draw_series(cnn.iter().map(|&p| Circle::new(p, 3, CNN_COLOUR.filled())))
            .map_err(pe)?
            .label(format!("CNN ({})", cnn.len()))
            .legend(|(x, y)| Circle::new((x, y), 3, CNN_COLOUR.filled()));
        draw_legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
        Ok(())
    })
}

/// Bin edges shared by two samples: `bins` equal bins over their joint range.
fn histogram(values: &[f64], lo: f64, hi: f64, bins: usize) -> Vec<usize> {
    let mut counts = vec![0; bins];
    let width = (hi - lo) / bins as f64;
    for v in values.iter().filter(|v| v.is_finite()) {
        let i = (((v - lo) / width).floor().max(0.0) as usize).min(bins - 1);
        counts[i] += 1;
    }
    counts
}

/// Histogram of residuals (predicted − true ω) of the CNN and of TVS where it answered, as
/// shares of each method's images so the two are comparable.
pub fn residual_histogram_png(title: &str, cnn: &[f64], tvs: &[f64]) -> Result<Vec<u8>> {
    let r = symmetric_range(cnn.iter().chain(tvs).copied());
    let bins = 24;
    let width = 2.0 * r / bins as f64;
    let share = |v: &[f64]| -> Vec<f64> {
        let n = v.len().max(1) as f64;
        histogram(v, -r, r, bins).into_iter().map(|c| c as f64 / n).collect()
    };
    let (hc, ht) = (share(cnn), share(tvs));
    let top = hc.iter().chain(&ht).fold(0.05_f64, |m, &v| m.max(v)) * 1.15;
    render(640, 400, |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(title, (FAMILY, 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(52)
            .build_cartesian_2d(-r..r, 0.0..top)
            .map_err(pe)?;
        chart
            .configure_mesh()
            .x_desc("residual: predicted − true ω (rad/s)")
            .y_desc("share of images")
            .light_line_style(RGBColor(238, 238, 238))
            .label_style((FAMILY, 12))
            .draw()
            .map_err(pe)?;
        for (k, (h, colour, name, n)) in
            [(&hc, CNN_COLOUR, "CNN", cnn.len()), (&ht, TVS_COLOUR, "TVS (answered)", tvs.len())]
                .into_iter()
                .enumerate()
        {
            // Two bars side by side within each bin.
            let off = k as f64 * width / 2.0;
            chart
                .draw_series(h.iter().enumerate().map(|(i, &s)| {
                    let x0 = -r + i as f64 * width + off;
                    Rectangle::new([(x0, 0.0), (x0 + width / 2.0, s)], colour.filled())
                }))
                .map_err(pe)?
                .label(format!("{name} (n = {n})"))
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 10, y + 5)], colour.filled()));
        }
        draw_legend(&mut chart, SeriesLabelPosition::UpperRight)?;
        Ok(())
    })
}

/// One group of bars: a category name and, per series, a value with an optional interval.
pub struct BarGroup {
    pub name: String,
    pub values: Vec<Option<(f64, Option<[f64; 2]>)>>,
}

/// An R² chart of [`grouped_bars_png`]: the axis from 0 (or the lowest bar, never below −1:
/// worse is cut) to 1.4, headroom above R² = 1 for the legend.
pub fn r2_bars_png(
    title: &str,
    groups: &[BarGroup],
    series: &[(&str, RGBColor)],
    reference: Option<(&str, f64)>,
) -> Result<Vec<u8>> {
    let lo = groups.iter().flat_map(|g| g.values.iter().flatten().map(|v| v.0)).fold(0.0_f64, f64::min).max(-1.0);
    grouped_bars_png(title, "R²", groups, series, (lo, 1.4), reference)
}

/// Grouped bars with interval whiskers and an optional dashed reference line (the paper's
/// figure). `series` names and colours the bars of each group in order.
pub fn grouped_bars_png(
    title: &str,
    y_desc: &str,
    groups: &[BarGroup],
    series: &[(&str, RGBColor)],
    y_range: (f64, f64),
    reference: Option<(&str, f64)>,
) -> Result<Vec<u8>> {
    let n = groups.len().max(1) as f64;
    let (lo, hi) = y_range;
    render(720, 420, |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(title, (FAMILY, 18))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(52)
            .build_cartesian_2d(-0.5..n - 0.5, lo..hi)
            .map_err(pe)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .light_line_style(WHITE)
            .x_labels(0)
            .x_label_formatter(&|_| String::new())
            .y_desc(y_desc)
            .label_style((FAMILY, 12))
            .draw()
            .map_err(pe)?;
        let k = series.len().max(1) as f64;
        let bar = 0.8 / k;
        let clamp = |v: f64| v.clamp(lo, hi);
        for (s, &(name, colour)) in series.iter().enumerate() {
            let x_of = |g: usize| g as f64 - 0.4 + bar * s as f64;
            chart
                .draw_series(groups.iter().enumerate().filter_map(|(g, grp)| {
                    let (v, _) = grp.values.get(s).copied().flatten()?;
                    Some(Rectangle::new([(x_of(g), clamp(0.0)), (x_of(g) + bar * 0.9, clamp(v))], colour.filled()))
                }))
                .map_err(pe)?
                .label(name)
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 10, y + 5)], colour.filled()));
            for (g, grp) in groups.iter().enumerate() {
                if let Some((_, Some([a, b]))) = grp.values.get(s).copied().flatten() {
                    let xc = x_of(g) + bar * 0.45;
                    let w = bar * 0.2;
                    let style = BLACK.stroke_width(1);
                    chart
                        .draw_series([
                            PathElement::new([(xc, clamp(a)), (xc, clamp(b))], style),
                            PathElement::new([(xc - w, clamp(a)), (xc + w, clamp(a))], style),
                            PathElement::new([(xc - w, clamp(b)), (xc + w, clamp(b))], style),
                        ])
                        .map_err(pe)?;
                }
            }
        }
        if let Some((name, y)) = reference {
            let dashes: Vec<PathElement<(f64, f64)>> = (0..(n as usize * 10))
                .map(|i| {
                    let x0 = -0.5 + i as f64 * 0.1;
                    PathElement::new([(x0, y), (x0 + 0.06, y)], PAPER_COLOUR.stroke_width(2))
                })
                .collect();
            chart
                .draw_series(dashes)
                .map_err(pe)?
                .label(name)
                .legend(|(x, y)| PathElement::new([(x, y), (x + 14, y)], PAPER_COLOUR.stroke_width(2)));
        }
        // Category names under the axis, centred on their group.
        let style = TextStyle::from((FAMILY, 13).into_font()).pos(Pos::new(HPos::Center, VPos::Top));
        for (g, grp) in groups.iter().enumerate() {
            let (px, py) = chart.backend_coord(&(g as f64, lo));
            root.draw(&Text::new(grp.name.clone(), (px, py + 6), style.clone())).map_err(pe)?;
        }
        draw_legend(&mut chart, SeriesLabelPosition::UpperRight)?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn histogram_bins_cover_the_range_edges_included() {
        // [−1, 1] in 4 bins of 0.5: −1 → bin 0, −0.5 → 1, 0.49 → 2, 0.5 → 3, and 1.0 (the top
        // edge) into the last bin; NaN is skipped.
        assert_eq!(histogram(&[-1.0, -0.5, 0.49, 0.5, 1.0, f64::NAN], -1.0, 1.0, 4), vec![1, 1, 1, 2]);
    }

    fn decode(png: &[u8]) -> image::RgbImage {
        image::load_from_memory_with_format(png, image::ImageFormat::Png).unwrap().to_rgb8()
    }

    fn count(img: &image::RgbImage, c: RGBColor) -> usize {
        img.pixels().filter(|p| p.0 == [c.0, c.1, c.2]).count()
    }

    /// The plots draw what they are given: the CNN points appear in the CNN colour, text is
    /// rendered (dark pixels in the caption band), and the same input gives the same bytes.
    #[test]
    fn scatter_draws_points_and_text_deterministically() {
        let cnn: Vec<(f64, f64)> = (0..20).map(|i| (f64::from(i) / 10.0 - 1.0, f64::from(i) / 11.0 - 0.9)).collect();
        let a = scatter_png("clean: R² = 0.9", &cnn, &[(0.5, -0.5)]).unwrap();
        assert_eq!(a, scatter_png("clean: R² = 0.9", &cnn, &[(0.5, -0.5)]).unwrap());
        let img = decode(&a);
        assert_eq!(img.dimensions(), (520, 480));
        assert!(count(&img, CNN_COLOUR) > 20 * 10, "{}", count(&img, CNN_COLOUR));
        assert!(count(&img, TVS_COLOUR) > 5);
        let caption_dark = (0..img.width())
            .flat_map(|x| (0..28).map(move |y| (x, y)))
            .filter(|&(x, y)| img.get_pixel(x, y).0[0] < 100);
        assert!(caption_dark.count() > 50, "caption text not drawn");
        // Without TVS points there is no TVS colour except the legend marker.
        let none = decode(&scatter_png("t", &cnn, &[]).unwrap());
        assert!(count(&none, TVS_COLOUR) < count(&img, TVS_COLOUR));
    }

    #[test]
    fn bars_and_histogram_render() {
        let groups = vec![
            BarGroup { name: "clean".into(), values: vec![Some((0.8, Some([0.7, 0.9]))), Some((0.3, None))] },
            BarGroup { name: "motion".into(), values: vec![Some((0.6, None)), None] },
        ];
        let png = grouped_bars_png(
            "R²",
            "R²",
            &groups,
            &[("CNN", CNN_COLOUR), ("TVS", TVS_COLOUR)],
            (0.0, 1.0),
            Some(("paper", 0.88)),
        )
        .unwrap();
        let img = decode(&png);
        assert!(count(&img, CNN_COLOUR) > 1000 && count(&img, TVS_COLOUR) > 200 && count(&img, PAPER_COLOUR) > 50);
        let h = decode(&residual_histogram_png("res", &[0.1, -0.2, 0.0, 0.05], &[0.9]).unwrap());
        // Four CNN residuals, one TVS residual: both colours drawn, the CNN's bars taller.
        assert!(count(&h, CNN_COLOUR) > count(&h, TVS_COLOUR) && count(&h, TVS_COLOUR) > 100);
    }
}
