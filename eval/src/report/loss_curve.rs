//! The loss curve PNG of a run (train and validation MSE per epoch), drawn with plotters into a
//! memory buffer and written atomically. Text uses the bundled DejaVu Sans (no system fonts), registered by [`super::plots`].

use anyhow::{Context, Result, anyhow};
use corridor_trainer::EpochLog;
use plotters::prelude::*;
use std::path::Path;

const W: u32 = 800;
const H: u32 = 500;

/// Draw train and val loss against epoch into `path` (PNG).
pub fn write_loss_curve(path: &Path, rows: &[EpochLog]) -> Result<()> {
    super::plots::register_font()?;
    let mut buf = vec![0u8; (W * H * 3) as usize];
    draw(&mut buf, rows).map_err(|e| anyhow!("{}: drawing the loss curve: {e}", path.display()))?;
    let img = image::RgbImage::from_raw(W, H, buf)
        .ok_or_else(|| anyhow!("{}: loss-curve buffer has the wrong size", path.display()))?;
    let mut png = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .with_context(|| format!("{}: encoding PNG", path.display()))?;
    corridor_schema::io::write_atomic(path, &png)?;
    Ok(())
}

fn draw<'a>(buf: &'a mut [u8], rows: &[EpochLog]) -> Result<(), Box<dyn std::error::Error + 'a>> {
    let root = BitMapBackend::with_buffer(buf, (W, H)).into_drawing_area();
    root.fill(&WHITE)?;
    let max_epoch = rows.iter().map(|r| r.epoch).max().unwrap_or(1).max(2) as f64;
    let finite = |v: f64| v.is_finite().then_some(v);
    let values: Vec<f64> = rows.iter().flat_map(|r| [finite(r.train_loss), finite(r.val_loss)]).flatten().collect();
    // Log scale: a loss that falls by decades (or spikes) stays readable.
    let y_max = values.iter().cloned().fold(f64::MIN_POSITIVE, f64::max).max(1e-6) * 1.5;
    let y_min = values.iter().cloned().filter(|v| *v > 0.0).fold(f64::INFINITY, f64::min).min(y_max / 10.0) / 1.5;
    let mut chart = ChartBuilder::on(&root)
        .caption("Loss (MSE, log scale) per epoch", ("sans-serif", 22))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(1f64..max_epoch, (y_min..y_max).log_scale())?;
    chart.configure_mesh().x_desc("epoch").y_desc("MSE (rad²/s²)").draw()?;
    let clamp = |v: f64| if v.is_finite() { v.max(y_min) } else { y_max };
    let train: Vec<(f64, f64)> = rows.iter().map(|r| (r.epoch as f64, clamp(r.train_loss))).collect();
    let val: Vec<(f64, f64)> = rows.iter().map(|r| (r.epoch as f64, clamp(r.val_loss))).collect();
    chart
        .draw_series(LineSeries::new(train.clone(), BLUE.stroke_width(2)))?
        .label("train")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE.stroke_width(2)));
    chart.draw_series(train.iter().map(|&p| Circle::new(p, 3, BLUE.filled())))?;
    chart
        .draw_series(LineSeries::new(val.clone(), RED.stroke_width(2)))?
        .label("validation")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(2)));
    chart.draw_series(val.iter().map(|&p| Circle::new(p, 3, RED.filled())))?;
    chart.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw()?;
    root.present()?;
    Ok(())
}

/// The trainer's epoch hook that keeps `RUN/loss.png` up to date (for `corridor train` and
/// `corridor pipeline`).
pub fn loss_curve_hook(run_dir: &Path, rows: &[EpochLog]) -> Result<(), String> {
    write_loss_curve(&run_dir.join("loss.png"), rows).map_err(|e| format!("{e:#}"))
}
