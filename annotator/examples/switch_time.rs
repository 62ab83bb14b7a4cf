//! How long switching images takes with 12 MP JPEGs, and how long the UI thread is ever busy
//! in one frame (a freeze would show there). Drives the real app headless through egui_kittest;
//! GPU texture upload is not part of the figures (no renderer here).
//!
//!   cargo run --release -p corridor-annotator --example switch_time -- [IMAGES] [PAUSE_MS]
//!
//! IMAGES (default 6) 4000×3000 JPEGs are generated in a temp folder. The user presses → every
//! PAUSE_MS (default 1500, a quick human pace) and then, as a worst case, with no pause at all.

use corridor_annotator::{AnnotatorApp, Mode};
use egui::Key;
use egui_kittest::Harness;
use std::time::{Duration, Instant};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let count: usize = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(6);
    let pause = Duration::from_millis(args.get(2).and_then(|a| a.parse().ok()).unwrap_or(1500));
    let dir = tempfile::tempdir().expect("temp dir");
    let t0 = Instant::now();
    for k in 0..count {
        let img = image::RgbImage::from_fn(4000, 3000, |u, v| {
            image::Rgb([((u / 7 + v / 5 + k as u32 * 31) % 256) as u8, ((u ^ v) % 256) as u8, (v / 12 % 256) as u8])
        });
        img.save(dir.path().join(format!("img_{k:03}.jpg"))).expect("write jpeg");
    }
    let bytes: u64 = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().metadata().unwrap().len()).sum();
    println!("generated {count} 4000x3000 JPEGs ({:.1} MB) in {:.1} s", bytes as f64 / 1e6, t0.elapsed().as_secs_f64());

    let app = AnnotatorApp::open(dir.path(), "bench", Mode::Annotate, None).expect("open");
    let mut h = Harness::builder()
        .with_size(egui::vec2(1280.0, 820.0))
        .build_ui_state(|ui, app: &mut AnnotatorApp| app.show(ui), app);
    // A desktop GPU takes 4000-px textures whole; don't let the default 2048 limit downscale.
    h.input_mut().max_texture_side = Some(16384);
    let max_frame = std::cell::Cell::new(Duration::ZERO);
    let step = |h: &mut Harness<'_, AnnotatorApp>| {
        let t = Instant::now();
        h.step();
        max_frame.set(max_frame.get().max(t.elapsed()));
    };
    let ready = |h: &Harness<'_, AnnotatorApp>| h.state().annotate().unwrap().current_ready();
    let t_first = Instant::now();
    while !ready(&h) {
        step(&mut h);
        std::thread::sleep(Duration::from_millis(2));
    }
    println!("first image on screen after {:.0} ms (cold, nothing prefetched)", t_first.elapsed().as_secs_f64() * 1e3);
    // From here on every frame counts (the first frames build the font atlas).
    max_frame.set(Duration::ZERO);

    let n1 = (count - 1) / 2;
    for (label, wait, n) in
        [("at a human pace", pause, n1), ("paging as fast as keys repeat", Duration::ZERO, count - 1 - n1)]
    {
        let start = h.state().annotate().unwrap().switch.samples_ms.len();
        for _ in 0..n {
            let until = Instant::now() + wait;
            while Instant::now() < until {
                step(&mut h);
                std::thread::sleep(Duration::from_millis(10));
            }
            h.key_press(Key::ArrowRight);
            step(&mut h);
            while !ready(&h) {
                step(&mut h);
                std::thread::sleep(Duration::from_millis(2));
            }
        }
        let s = &h.state().annotate().unwrap().switch.samples_ms[start..];
        let mean = s.iter().sum::<f64>() / s.len().max(1) as f64;
        let max = s.iter().copied().fold(0.0, f64::max);
        println!("switch {label}: {} switches, mean {mean:.0} ms, max {max:.0} ms", s.len());
    }
    println!("longest UI frame after the first image: {:.1} ms", max_frame.get().as_secs_f64() * 1e3);
    let d = &h.state().annotate().unwrap().switch.decode_ms;
    let mean = d.iter().sum::<f64>() / d.len().max(1) as f64;
    println!("background decode per 12 MP JPEG (worker thread): mean {mean:.0} ms over {} decodes", d.len());
}
