//! Top-down trajectory plot (one small panel per run: the corridor's walls, the goal line, the
//! path coloured by outcome) and a strip of camera frames. No text is drawn, so no font is
//! needed; the lateral axis of each panel is stretched to the panel's height.

use anyhow::{Result, anyhow};
use corridor_drive::{DriveOutput, Outcome, RunResult};
use image::RgbImage;
use plotters::prelude::*;

const PANEL_W: u32 = 420;
const PANEL_H: u32 = 64;
const COLS: u32 = 2;

fn outcome_colour(o: Outcome) -> RGBColor {
    match o {
        Outcome::ReachedEnd => RGBColor(20, 140, 40),
        Outcome::Collided => RGBColor(210, 30, 30),
        Outcome::Stalled => RGBColor(200, 140, 0),
        Outcome::TimedOut => RGBColor(90, 90, 90),
    }
}

/// One panel per run: `runs[i]` = (corridor width, corridor length, goal margin, result).
pub fn trajectories(runs: &[(f64, f64, f64, &RunResult)]) -> Result<RgbImage> {
    let n = runs.len().max(1) as u32;
    let rows = n.div_ceil(COLS);
    let (w, h) = (PANEL_W * COLS, PANEL_H * rows);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let panels = root.split_evenly((rows as usize, COLS as usize));
        let err = |e: &dyn std::fmt::Display| anyhow!("plotting trajectories: {e}");
        for (panel, (width, length, goal, r)) in panels.iter().zip(runs) {
            let hw = width / 2.0;
            let mut chart =
                ChartBuilder::on(panel).margin(6).build_cartesian_2d(0f64..*length, -hw..hw).map_err(|e| err(&e))?;
            let walls = BLACK.stroke_width(2);
            chart.draw_series(LineSeries::new([(0.0, -hw), (*length, -hw)], walls)).map_err(|e| err(&e))?;
            chart.draw_series(LineSeries::new([(0.0, hw), (*length, hw)], walls)).map_err(|e| err(&e))?;
            let g = length - goal;
            chart.draw_series(LineSeries::new([(g, -hw), (g, hw)], BLUE.stroke_width(1))).map_err(|e| err(&e))?;
            chart
                .draw_series(LineSeries::new([(0.0, 0.0), (*length, 0.0)], RGBColor(200, 200, 200).stroke_width(1)))
                .map_err(|e| err(&e))?;
            let colour = outcome_colour(r.outcome);
            // World x is "right" looking down +z; draw it downwards so left stays on top.
            let path: Vec<(f64, f64)> = r.trajectory.iter().map(|p| (p.z_m, -p.x_m)).collect();
            chart.draw_series(LineSeries::new(path.iter().copied(), colour.stroke_width(2))).map_err(|e| err(&e))?;
            if let Some(&start) = path.first() {
                chart.draw_series([Circle::new(start, 4, colour.filled())]).map_err(|e| err(&e))?;
            }
        }
        root.present().map_err(|e| err(&e))?;
    }
    RgbImage::from_raw(w, h, buf).ok_or_else(|| anyhow!("plot buffer has the wrong size"))
}

/// Frames side by side, separated by 4 px of white.
pub fn frame_strip(frames: &[RgbImage]) -> Option<RgbImage> {
    let first = frames.first()?;
    let (fw, fh) = first.dimensions();
    let n = frames.len() as u32;
    let mut out = RgbImage::from_pixel(n * fw + (n - 1) * 4, fh, image::Rgb([255, 255, 255]));
    for (i, f) in frames.iter().enumerate() {
        image::imageops::replace(&mut out, f, i64::from(i as u32 * (fw + 4)), 0);
    }
    Some(out)
}

/// Encode as PNG (fast compression: these are plots, not data).
fn png(img: &RgbImage) -> Result<Vec<u8>> {
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    let mut bytes = Vec::new();
    img.write_with_encoder(PngEncoder::new_with_quality(&mut bytes, CompressionType::Fast, FilterType::Adaptive))?;
    Ok(bytes)
}

/// Write `trajectories.png` and, when frames were kept, `frames.png` (run 0's camera view) of a
/// drive into `out`, next to the CSVs that [`corridor_drive::write_outputs`] wrote.
pub fn write_drive_plots(out: &std::path::Path, d: &DriveOutput, goal_margin_m: f64) -> Result<()> {
    use corridor_schema::io::write_atomic;
    let panels: Vec<(f64, f64, f64, &RunResult)> = d.runs.iter().map(|(w, l, r)| (*w, *l, goal_margin_m, r)).collect();
    write_atomic(&out.join("trajectories.png"), &png(&trajectories(&panels)?)?)?;
    if let Some(strip) = d.runs.first().and_then(|(_, _, r)| frame_strip(&r.frames)) {
        write_atomic(&out.join("frames.png"), &png(&strip)?)?;
    }
    Ok(())
}
