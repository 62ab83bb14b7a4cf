//! The annotator driven as a person would: clicks at image positions, wheel, drags and key
//! presses through egui_kittest (no GPU, no display), asserting what lands in the journal.
//!
//! Where a click lands is worked out here from the documented view contract — at zoom 1 the
//! image is centred and scaled by 0.9·min(canvas_w/W, canvas_h/H); the wheel zooms by 2^(1/4)
//! per notch keeping the point under the cursor fixed; a drag moves the picture with the pointer
//! — not by calling the app's own mapping code.

use corridor_annotator::judge::{JUDGMENTS_FILE, order_for};
use corridor_annotator::session::ImageState;
use corridor_annotator::{AnnotatorApp, Mode};
use corridor_core::camera::{ImageSize, Pixel};
use corridor_core::control::{LabelProfile, label_pixels};
use corridor_schema::{AnnotationRecord, Choice, Op, Status, read_journal};
use egui::{Event, Key, Modifiers, MouseWheelUnit, PointerButton, Pos2, Rect, pos2, vec2};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use std::path::Path;
use std::time::{Duration, Instant};

fn make_image(dir: &Path, name: &str, w: u32, h: u32) {
    let img = image::RgbImage::from_fn(w, h, |u, v| image::Rgb([(u * 255 / w) as u8, (v * 255 / h) as u8, 90]));
    img.save(dir.join(name)).unwrap();
}

fn harness(app: AnnotatorApp) -> Harness<'static, AnnotatorApp> {
    Harness::builder().with_size(vec2(1100.0, 720.0)).build_ui_state(|ui, app: &mut AnnotatorApp| app.show(ui), app)
}

fn open(dir: &Path, mode: Mode) -> Harness<'static, AnnotatorApp> {
    open_as(dir, mode, "ann")
}

fn open_as(dir: &Path, mode: Mode, who: &str) -> Harness<'static, AnnotatorApp> {
    let mut h = harness(AnnotatorApp::open(dir, who, mode, Some(7)).unwrap());
    h.step();
    h
}

/// Step frames until `done` holds (background decoding), failing after 20 s.
fn wait_until(h: &mut Harness<'_, AnnotatorApp>, done: impl Fn(&AnnotatorApp) -> bool) {
    let t0 = Instant::now();
    while !done(h.state()) {
        assert!(t0.elapsed() < Duration::from_secs(20), "timed out waiting for the UI");
        std::thread::sleep(Duration::from_millis(5));
        h.step();
    }
    h.step();
}

fn wait_image(h: &mut Harness<'_, AnnotatorApp>) {
    wait_until(h, |a| a.annotate().unwrap().current_ready());
}

fn canvas(h: &Harness<'_, AnnotatorApp>) -> Rect {
    h.state().annotate().unwrap().last_canvas_rect.unwrap()
}

/// Screen position of image pixel `p` at zoom 1 (the fitted view), by the documented contract.
fn fitted(rect: Rect, size: [f64; 2], p: [f64; 2]) -> Pos2 {
    let s = 0.9 * (f64::from(rect.width()) / size[0]).min(f64::from(rect.height()) / size[1]);
    let c = rect.center();
    pos2((f64::from(c.x) + (p[0] - size[0] / 2.0) * s) as f32, (f64::from(c.y) + (p[1] - size[1] / 2.0) * s) as f32)
}

fn button(h: &mut Harness<'_, AnnotatorApp>, pos: Pos2, button: PointerButton, pressed: bool) {
    h.event(Event::PointerButton { pos, button, pressed, modifiers: Modifiers::NONE });
    h.step();
}

fn click(h: &mut Harness<'_, AnnotatorApp>, pos: Pos2) {
    h.hover_at(pos);
    h.step();
    button(h, pos, PointerButton::Primary, true);
    button(h, pos, PointerButton::Primary, false);
}

fn key(h: &mut Harness<'_, AnnotatorApp>, k: Key) {
    h.key_press(k);
    h.step();
}

fn journal(dir: &Path) -> Vec<AnnotationRecord> {
    if !dir.join("annotations.jsonl").exists() {
        return Vec::new();
    }
    let j = read_journal(&dir.join("annotations.jsonl")).unwrap();
    assert!(j.errors.is_empty(), "{:?}", j.errors);
    j.records.into_iter().map(|(_, r)| r).collect()
}

fn close(a: [f64; 2], b: [f64; 2], tol: f64) -> bool {
    (a[0] - b[0]).abs() <= tol && (a[1] - b[1]).abs() <= tol
}

#[test]
fn vp_and_median_clicks_save_the_record_whose_omega_is_the_control_law() {
    let dir = tempfile::tempdir().unwrap();
    make_image(dir.path(), "a.png", 224, 224);
    let mut h = open(dir.path(), Mode::Annotate);
    wait_image(&mut h);
    let r = canvas(&h);
    // DESIGN §2's first worked example: VP (150,100), median point (60,224), 224×224.
    click(&mut h, fitted(r, [224.0, 224.0], [150.0, 100.0]));
    assert!(journal(dir.path()).is_empty(), "a VP alone is not a record yet");
    click(&mut h, fitted(r, [224.0, 224.0], [60.0, 224.0]));
    let recs = journal(dir.path());
    assert_eq!(recs.len(), 1);
    let rec = &recs[0];
    assert_eq!(
        (rec.status, rec.op, rec.image.as_str(), rec.annotator.as_str()),
        (Status::Annotated, Op::Set, "a.png", "ann")
    );
    assert_eq!((rec.width, rec.height), (224, 224));
    assert_eq!(rec.sha256, corridor_schema::image_io::sha256_file(&dir.path().join("a.png")).unwrap());
    let (vp, med) = (rec.vp.unwrap(), rec.median.unwrap());
    assert!(close(vp, [150.0, 100.0], 1e-3) && close(med, [60.0, 224.0], 1e-3), "{vp:?} {med:?}");
    // ω of the saved record, as `corridor label` / `corridor omega` compute it...
    let row = corridor_core::label::label_record(rec, &LabelProfile::paper(), None).unwrap();
    let (_, w) = label_pixels(
        Pixel::new(vp[0], vp[1]),
        Pixel::new(med[0], med[1]),
        ImageSize::new(224, 224),
        None,
        &LabelProfile::paper(),
    )
    .unwrap();
    assert_eq!(row.omega, w.0);
    // ...equals the worked example's hand-checked value (clicks are exact to ~1e-4 px).
    assert!((row.omega - 0.823595).abs() < 2e-5, "ω = {}", row.omega);
    assert!((row.theta_v - 0.627837).abs() < 2e-5, "θ = {}", row.theta_v);
    // The side panel shows the same ω.
    h.get_by_label_contains("ω     +0.8235");
}

#[test]
fn clicks_map_to_image_pixels_at_1x_and_at_4x_zoom_after_a_pan() {
    let dir = tempfile::tempdir().unwrap();
    make_image(dir.path(), "a.png", 320, 240);
    let mut h = open(dir.path(), Mode::Annotate);
    wait_image(&mut h);
    let r = canvas(&h);
    let size = [320.0, 240.0];
    click(&mut h, fitted(r, size, [100.25, 50.5]));
    // Zoom 4× (8 notches) around P, then pan by D with the right button, then click Q.
    let p_img = [200.0, 150.0];
    let p = fitted(r, size, p_img);
    h.hover_at(p);
    h.step();
    h.event(Event::MouseWheel {
        unit: MouseWheelUnit::Line,
        delta: vec2(0.0, 8.0),
        phase: egui::TouchPhase::Move,
        source: egui::MouseWheelSource::Wheel,
        modifiers: Modifiers::NONE,
    });
    h.step();
    assert!((h.state().annotate().unwrap().view.zoom - 4.0).abs() < 1e-9);
    let a = pos2(p.x - 50.0, p.y - 40.0);
    let d = vec2(-30.0, 25.0);
    h.hover_at(a);
    h.step();
    button(&mut h, a, PointerButton::Secondary, true);
    h.hover_at(a + d);
    h.step();
    button(&mut h, a + d, PointerButton::Secondary, false);
    let q = pos2(p.x + 37.0, p.y + 61.0);
    click(&mut h, q);
    let s4 = 4.0 * 0.9 * (f64::from(r.width()) / size[0]).min(f64::from(r.height()) / size[1]);
    let expected = [
        p_img[0] + (f64::from(q.x - p.x) - f64::from(d.x)) / s4,
        p_img[1] + (f64::from(q.y - p.y) - f64::from(d.y)) / s4,
    ];
    let recs = journal(dir.path());
    assert_eq!(recs.len(), 1);
    assert!(close(recs[0].vp.unwrap(), [100.25, 50.5], 1e-3), "{:?}", recs[0].vp);
    assert!(close(recs[0].median.unwrap(), expected, 1e-3), "{:?} vs {expected:?}", recs[0].median);
    // Zoom reset brings back the fitted view.
    key(&mut h, Key::Num0);
    assert_eq!(h.state().annotate().unwrap().view, corridor_annotator::canvas::View::default());
}

#[test]
fn undo_then_redo_restores_the_record_also_after_reopening() {
    let dir = tempfile::tempdir().unwrap();
    make_image(dir.path(), "a.png", 224, 224);
    let mut h = open(dir.path(), Mode::Annotate);
    wait_image(&mut h);
    let r = canvas(&h);
    click(&mut h, fitted(r, [224.0, 224.0], [70.0, 110.0]));
    click(&mut h, fitted(r, [224.0, 224.0], [70.0, 224.0]));
    let first = journal(dir.path())[0].clone();
    key(&mut h, Key::Z);
    let recs = journal(dir.path());
    assert_eq!(recs.len(), 2);
    assert_eq!((recs[1].status, recs[1].op), (Status::Cleared, Op::Undo));
    assert_eq!(h.state().annotate().unwrap().session.current().state(), &ImageState::Cleared);
    // Close and reopen: the redo history survives.
    drop(h);
    let mut h = open(dir.path(), Mode::Annotate);
    wait_image(&mut h);
    assert!(h.state().annotate().unwrap().session.current().can_redo());
    key(&mut h, Key::Y);
    let recs = journal(dir.path());
    assert_eq!(recs.len(), 3);
    assert_eq!(recs[2].op, Op::Redo);
    assert_eq!((recs[2].status, recs[2].vp, recs[2].median), (first.status, first.vp, first.median));
    let s = &h.state().annotate().unwrap().session;
    assert!(matches!(s.current().state(), ImageState::Annotated(_)));
    assert_eq!((s.current().undo_depth(), s.current().redo_depth()), (1, 0));
    // The labeler sees the redone record as the current one.
    let row = corridor_core::label::label_journal(&dir.path().join("annotations.jsonl"), &LabelProfile::paper(), None)
        .unwrap();
    assert_eq!(row.rows.len(), 1);
    assert!((row.rows[0].omega - -0.740048).abs() < 2e-5, "{}", row.rows[0].omega);
}

#[test]
fn dragging_a_handle_saves_the_moved_point_and_undo_of_a_click_is_not_journaled() {
    let dir = tempfile::tempdir().unwrap();
    make_image(dir.path(), "a.png", 224, 224);
    let mut h = open(dir.path(), Mode::Annotate);
    wait_image(&mut h);
    let r = canvas(&h);
    let sz = [224.0, 224.0];
    // A stray first click, undone before it was ever saved.
    click(&mut h, fitted(r, sz, [10.0, 10.0]));
    key(&mut h, Key::Z);
    assert!(h.state().annotate().unwrap().session.draft().vp.is_none());
    click(&mut h, fitted(r, sz, [150.0, 100.0]));
    click(&mut h, fitted(r, sz, [60.0, 224.0]));
    // Drag the VP handle to (160, 90).
    let from = fitted(r, sz, [150.0, 100.0]);
    let to = fitted(r, sz, [160.0, 90.0]);
    h.hover_at(from);
    h.step();
    button(&mut h, from, PointerButton::Primary, true);
    h.hover_at(to);
    h.step();
    button(&mut h, to, PointerButton::Primary, false);
    let recs = journal(dir.path());
    assert_eq!(recs.len(), 2, "{recs:?}");
    assert!(close(recs[1].vp.unwrap(), [160.0, 90.0], 1e-3), "{:?}", recs[1].vp);
    assert!(close(recs[1].median.unwrap(), [60.0, 224.0], 1e-3));
}

#[test]
fn floor_wall_edges_give_the_vp_of_their_intersection_even_outside_the_image() {
    let dir = tempfile::tempdir().unwrap();
    make_image(dir.path(), "a.png", 320, 240);
    let mut h = open(dir.path(), Mode::Annotate);
    wait_image(&mut h);
    key(&mut h, Key::M);
    // Zoom out so the canvas reaches well beyond the frame.
    key(&mut h, Key::Minus);
    key(&mut h, Key::Minus);
    let r = canvas(&h);
    let zoom = h.state().annotate().unwrap().view.zoom;
    assert!((zoom - 0.5).abs() < 1e-9, "{zoom}");
    // Edges meeting at (160, -20), above the frame: left through (0, 220), right through (320, 220).
    let s = 0.5 * 0.9 * (f64::from(r.width()) / 320.0).min(f64::from(r.height()) / 240.0);
    let at = |p: [f64; 2]| {
        let c = r.center();
        pos2((f64::from(c.x) + (p[0] - 160.0) * s) as f32, (f64::from(c.y) + (p[1] - 120.0) * s) as f32)
    };
    let on = |t: f64, end: [f64; 2]| [160.0 + (end[0] - 160.0) * t, -20.0 + (end[1] + 20.0) * t];
    click(&mut h, at(on(0.4, [0.0, 220.0])));
    click(&mut h, at(on(1.0, [0.0, 220.0])));
    assert!(journal(dir.path()).is_empty(), "one edge is not enough");
    click(&mut h, at(on(0.5, [320.0, 220.0])));
    click(&mut h, at(on(0.9, [320.0, 220.0])));
    let recs = journal(dir.path());
    assert_eq!(recs.len(), 1);
    let seg = recs[0].segments.clone().unwrap();
    assert_eq!((seg.left.len(), seg.right.len()), (1, 1));
    let (vp, below) = corridor_core::label::marks_to_pixels(&recs[0]).unwrap();
    assert!((vp.u - 160.0).abs() < 0.05 && (vp.v + 20.0).abs() < 0.05, "{vp:?}");
    // Symmetric edges: the median line is vertical through the VP.
    assert!((below.u - 160.0).abs() < 0.05, "{below:?}");
}

#[test]
fn keys_mark_unreliable_skip_jump_and_count_progress() {
    let dir = tempfile::tempdir().unwrap();
    for n in ["a.png", "b.png", "c.png"] {
        make_image(dir.path(), n, 64, 48);
    }
    let mut h = open(dir.path(), Mode::Annotate);
    wait_image(&mut h);
    key(&mut h, Key::U);
    wait_image(&mut h);
    assert_eq!(h.state().annotate().unwrap().session.index(), 1);
    key(&mut h, Key::S);
    wait_image(&mut h);
    let p = h.state().annotate().unwrap().session.progress();
    assert_eq!((p.annotated, p.unreliable, p.skipped, p.remaining), (0, 1, 1, 1));
    // From c, "next unannotated" wraps to b (skipped images still wait for a decision).
    key(&mut h, Key::N);
    assert_eq!(h.state().annotate().unwrap().session.index(), 1);
    let recs = journal(dir.path());
    assert_eq!(
        recs.iter().map(|r| (r.image.as_str(), r.status)).collect::<Vec<_>>(),
        vec![("a.png", Status::Unreliable), ("b.png", Status::Skipped)]
    );
    h.get_by_label_contains("done 0 · unreliable 1 · skipped 1 · remaining 1");
    key(&mut h, Key::F1);
    h.get_by_label_contains("mark unreliable");
    key(&mut h, Key::F1);

    // Back on the decided image a, S only moves on: no `skipped` record replaces its decision.
    while h.state().annotate().unwrap().session.index() != 0 {
        key(&mut h, Key::ArrowLeft);
    }
    wait_image(&mut h);
    key(&mut h, Key::S);
    assert_eq!(h.state().annotate().unwrap().session.index(), 1, "S went on");
    assert_eq!(journal(dir.path()).len(), 2, "S wrote over a decided image");
    assert_eq!(h.state().annotate().unwrap().session.entry(0).state(), &ImageState::Unreliable);
}

#[test]
fn a_torn_last_line_is_reported_ignored_and_not_glued_to_the_next_record() {
    let dir = tempfile::tempdir().unwrap();
    make_image(dir.path(), "a.png", 64, 48);
    make_image(dir.path(), "b.png", 64, 48);
    let sha = corridor_schema::image_io::sha256_file(&dir.path().join("a.png")).unwrap();
    let good = format!(
        r#"{{"schema_version":1,"image":"a.png","sha256":"{sha}","width":64,"height":48,"annotator":"ann","time":"2026-01-01T00:00:00Z","status":"unreliable"}}"#
    );
    std::fs::write(dir.path().join("annotations.jsonl"), format!("{good}\n{}", &good[..40])).unwrap();
    let mut h = open(dir.path(), Mode::Annotate);
    {
        let s = &h.state().annotate().unwrap().session;
        assert!(s.open_report().torn_tail);
        assert_eq!(s.entry(0).state(), &ImageState::Unreliable);
        assert_eq!(s.index(), 1, "opens at the first image without a decision");
    }
    wait_image(&mut h);
    h.get_by_label_contains("annotations.jsonl:2: record cut short");
    key(&mut h, Key::U);
    let j = read_journal(&dir.path().join("annotations.jsonl")).unwrap();
    assert_eq!(j.records.len(), 2, "{:?}", j.errors);
    assert_eq!(j.records[1].1.image, "b.png");
    assert_eq!(j.errors.len(), 1, "only the old fragment is bad");
}

/// Drives `n` answers; the image must be on screen before each key counts.
fn answer(h: &mut Harness<'_, AnnotatorApp>, n: usize) {
    for k in 0..n {
        wait_until(h, |a| a.judge().unwrap().ready());
        key(h, if k % 3 == 0 { Key::ArrowLeft } else { Key::ArrowRight });
    }
}

fn unreliable_set(dir: &Path, names: &[&str]) {
    let mut text = String::new();
    for n in names {
        make_image(dir, n, 48, 32);
        text.push_str(&format!(
            r#"{{"schema_version":1,"image":"{n}","sha256":"00","width":48,"height":32,"annotator":"someone","time":"2026-01-01T00:00:00Z","status":"unreliable"}}"#
        ));
        text.push('\n');
    }
    make_image(dir, "reliable.png", 48, 32);
    std::fs::write(dir.join("annotations.jsonl"), text).unwrap();
}

#[test]
fn a_judge_session_writes_three_rows_per_image_in_distinct_orders_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let names = ["u1.png", "u2.png", "u3.png", "u4.png"];
    unreliable_set(dir.path(), &names);
    let mut h = open(dir.path(), Mode::Judge);
    answer(&mut h, 6);
    drop(h);
    // Reopen mid-pass-2: it continues at pass 2, third image, in the same stored order.
    let mut h = open(dir.path(), Mode::Judge);
    let pos = h.state().judge().unwrap().session.position().unwrap();
    assert_eq!((pos.pass, pos.place), (2, 2));
    answer(&mut h, 6);
    assert!(h.state().judge().unwrap().session.position().is_none());
    h.get_by_label_contains("All passes done");
    let rows = corridor_schema::judgment::read_judgments(&dir.path().join(JUDGMENTS_FILE)).unwrap();
    assert_eq!(rows.len(), 12);
    let mut orders = Vec::new();
    for pass in 1..=3u8 {
        let in_pass: Vec<_> = rows.iter().filter(|r| r.pass == pass).collect();
        let mut seen: Vec<&str> = in_pass.iter().map(|r| r.image.as_str()).collect();
        let order = seen.clone();
        seen.sort();
        assert_eq!(seen, names.to_vec(), "pass {pass} shows every unreliable image once");
        // The stored seed replays the order the rows were written in.
        let seed = in_pass[0].block_seed;
        assert!(in_pass.iter().all(|r| r.block_seed == seed));
        let replay: Vec<&str> = order_for(4, seed).into_iter().map(|i| names[i]).collect();
        assert_eq!(order, replay);
        orders.push(order);
    }
    assert!(orders[0] != orders[1] && orders[0] != orders[2] && orders[1] != orders[2], "{orders:?}");
    assert!(rows.iter().all(|r| r.annotator == "ann"));
    assert_eq!(rows[0].choice, Choice::Left);
    assert_eq!(rows[1].choice, Choice::Right);
}

#[test]
fn the_end_screen_shows_consistency_and_fleiss_kappa_of_two_judges() {
    let dir = tempfile::tempdir().unwrap();
    let names = ["u1.png", "u2.png", "u3.png", "u4.png"];
    unreliable_set(dir.path(), &names);
    // Each judge answers by what the image shows (here: its name), the same in every pass.
    let judge = |who: &str, lefts: &[&str]| {
        let mut h = open_as(dir.path(), Mode::Judge, who);
        while let Some(pos) = h.state().judge().unwrap().session.position() {
            wait_until(&mut h, |a| a.judge().unwrap().ready());
            key(&mut h, if lefts.contains(&pos.image.as_str()) { Key::ArrowLeft } else { Key::ArrowRight });
        }
        h
    };
    drop(judge("ann", &["u1.png", "u2.png"]));
    let h = judge("bob", &["u1.png"]);
    h.get_by_label_contains("All passes done");
    // Majorities ann L L R R, bob L R R R → per image [L, R] counts [2,0] [1,1] [0,2] [0,2]:
    // P̄ = (1 + 0 + 1 + 1)/4 = 0.75, p_L = 3/8, p_R = 5/8, P_e = 0.53125,
    // κ = (0.75 − 0.53125)/(1 − 0.53125) = 0.466667.
    h.get_by_label_contains("Fleiss' κ between 2 judges over 4 images: 0.467");
    let s = h.state().judge().unwrap().session.summary();
    assert!(s.judges.iter().all(|j| j.n_images == 4 && j.identical == 4 && j.pairwise == Some(1.0)), "{s:?}");
}

#[test]
fn a_torn_judgment_row_is_cut_off_and_the_session_resumes_after_the_saved_rows() {
    let dir = tempfile::tempdir().unwrap();
    let names = ["u1.png", "u2.png", "u3.png"];
    unreliable_set(dir.path(), &names);
    let mut h = open(dir.path(), Mode::Judge);
    answer(&mut h, 2);
    drop(h);
    let path = dir.path().join(JUDGMENTS_FILE);
    let saved = std::fs::read_to_string(&path).unwrap();
    std::fs::write(&path, format!("{saved}u3.png,ann,1,le")).unwrap();
    let h = open(dir.path(), Mode::Judge);
    let j = h.state().judge().unwrap();
    assert!(j.session.repaired.as_deref().unwrap().contains("torn"), "{:?}", j.session.repaired);
    assert_eq!(std::fs::read_to_string(&path).unwrap(), saved, "only the torn fragment is cut");
    let pos = j.session.position().unwrap();
    assert_eq!((pos.pass, pos.place), (1, 2));
}

const CHILD_ENV: &str = "CORRIDOR_ANNOTATOR_CRASH_CHILD";

/// The child half of the crash test: clicks a VP + median pair, says so, and waits to be killed.
#[test]
fn crash_child() {
    let Ok(dir) = std::env::var(CHILD_ENV) else { return };
    let dir = Path::new(&dir);
    let mut h = open(dir, Mode::Annotate);
    wait_image(&mut h);
    let r = canvas(&h);
    click(&mut h, fitted(r, [224.0, 224.0], [220.0, 105.0]));
    click(&mut h, fitted(r, [224.0, 224.0], [180.0, 224.0]));
    assert!(h.state().annotate().unwrap().session.saved_count() == 1);
    println!("CONFIRMED");
    use std::io::Write;
    std::io::stdout().flush().unwrap();
    loop {
        std::thread::sleep(Duration::from_secs(1));
    }
}

#[test]
fn sigkill_right_after_a_confirmed_click_loses_nothing() {
    use std::io::BufRead;
    let dir = tempfile::tempdir().unwrap();
    make_image(dir.path(), "a.png", 224, 224);
    let mut child = std::process::Command::new(std::env::current_exe().unwrap())
        .args(["--exact", "crash_child", "--nocapture", "--test-threads=1"])
        .env(CHILD_ENV, dir.path())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let stdout = child.stdout.take().unwrap();
    let mut confirmed = false;
    for line in std::io::BufReader::new(stdout).lines() {
        if line.unwrap().contains("CONFIRMED") {
            confirmed = true;
            break;
        }
    }
    assert!(confirmed, "the child never confirmed its click");
    child.kill().unwrap(); // SIGKILL on Unix: no destructor, no flush, nothing runs.
    let status = child.wait().unwrap();
    assert!(!status.success());
    // Restart: the record is there and the app shows it as the saved state.
    let h = open(dir.path(), Mode::Annotate);
    let s = &h.state().annotate().unwrap().session;
    let recs = journal(dir.path());
    assert_eq!(recs.len(), 1);
    assert!(close(recs[0].vp.unwrap(), [220.0, 105.0], 1e-3));
    assert!(close(recs[0].median.unwrap(), [180.0, 224.0], 1e-3));
    assert!(matches!(s.entry(0).state(), ImageState::Annotated(_)));
    let row = corridor_core::label::label_record(&recs[0], &LabelProfile::paper(), None).unwrap();
    assert!((row.omega - 2.084474).abs() < 2e-5, "{}", row.omega);
}

/// A proposals.jsonl as `corridor propose` writes it (annotator "tvs", the file's own hash).
fn write_proposals(dir: &Path, marks: &[(&str, [f64; 2], [f64; 2])]) {
    let mut text = String::new();
    for (name, vp, median) in marks {
        let sha = corridor_schema::image_io::sha256_file(&dir.join(name)).unwrap();
        let r = AnnotationRecord {
            schema_version: corridor_schema::SCHEMA_VERSION,
            image: name.to_string(),
            sha256: sha,
            width: 224,
            height: 224,
            annotator: "tvs".into(),
            time: "2026-01-01T00:00:00Z".into(),
            status: Status::Annotated,
            vp: Some(*vp),
            median: Some(*median),
            segments: None,
            intrinsics: None,
            op: Op::Set,
            origin: None,
            elapsed_ms: None,
            partial: None,
        };
        text.push_str(&serde_json::to_string(&r).unwrap());
        text.push('\n');
    }
    std::fs::write(dir.join(corridor_schema::PROPOSALS_FILE), text).unwrap();
}

fn drag(h: &mut Harness<'_, AnnotatorApp>, from: Pos2, to: Pos2) {
    h.hover_at(from);
    h.step();
    button(h, from, PointerButton::Primary, true);
    h.hover_at(to);
    h.step();
    button(h, to, PointerButton::Primary, false);
}

#[test]
fn a_proposal_is_accepted_with_enter_edited_by_a_drag_and_replaced_by_clicks() {
    use corridor_schema::Origin;
    let dir = tempfile::tempdir().unwrap();
    for n in ["a.png", "b.png", "c.png"] {
        make_image(dir.path(), n, 224, 224);
    }
    // DESIGN §2's worked examples 1–3 as the proposals.
    let ex = [
        ("a.png", [150.0, 100.0], [60.0, 224.0]),
        ("b.png", [70.0, 110.0], [70.0, 224.0]),
        ("c.png", [220.0, 105.0], [180.0, 224.0]),
    ];
    write_proposals(dir.path(), &ex);
    let sz = [224.0, 224.0];
    let mut h = open(dir.path(), Mode::Annotate);
    wait_image(&mut h);
    // Shown with its ω (example 1: ω = 0.823595) and on offer.
    h.get_by_label_contains("Proposal (tvs): ω +0.824");
    assert!(h.state().annotate().unwrap().session.offered_proposal().is_some());
    assert!(journal(dir.path()).is_empty(), "a proposal on screen is not a record");

    // Accept: Enter saves the proposal unchanged and goes to the next undecided image.
    key(&mut h, Key::Enter);
    let recs = journal(dir.path());
    assert_eq!(recs.len(), 1);
    let r = &recs[0];
    assert_eq!(
        (r.image.as_str(), r.status, r.origin, r.annotator.as_str()),
        ("a.png", Status::Annotated, Some(Origin::Proposal), "ann")
    );
    assert!(close(r.vp.unwrap(), ex[0].1, 1e-6) && close(r.median.unwrap(), ex[0].2, 1e-6), "{r:?}");
    assert!(r.elapsed_ms.unwrap() > 0, "{r:?}");
    assert_eq!(h.state().annotate().unwrap().session.index(), 1);

    // Edit: dragging the proposal's VP handle saves it as proposal_edited.
    wait_image(&mut h);
    let r_c = canvas(&h);
    drag(&mut h, fitted(r_c, sz, [70.0, 110.0]), fitted(r_c, sz, [80.0, 100.0]));
    let recs = journal(dir.path());
    assert_eq!(recs.len(), 2, "{recs:?}");
    let r = &recs[1];
    assert_eq!((r.image.as_str(), r.origin), ("b.png", Some(Origin::ProposalEdited)));
    assert!(close(r.vp.unwrap(), [80.0, 100.0], 1e-3), "{:?}", r.vp);
    assert!(close(r.median.unwrap(), [70.0, 224.0], 1e-9), "the median handle did not move");
    assert!(r.elapsed_ms.unwrap() > 0);
    // Enter on a decided image just goes on.
    key(&mut h, Key::Enter);
    assert_eq!(h.state().annotate().unwrap().session.index(), 2);

    // Replace: clicks start own marks; the proposal gives way.
    wait_image(&mut h);
    click(&mut h, fitted(r_c, sz, [100.0, 90.0]));
    assert!(h.state().annotate().unwrap().session.offered_proposal().is_none());
    click(&mut h, fitted(r_c, sz, [110.0, 224.0]));
    let recs = journal(dir.path());
    assert_eq!(recs.len(), 3);
    let r = &recs[2];
    assert_eq!((r.image.as_str(), r.origin), ("c.png", Some(Origin::Human)));
    assert!(close(r.vp.unwrap(), [100.0, 90.0], 1e-3) && close(r.median.unwrap(), [110.0, 224.0], 1e-3));
    assert!(r.elapsed_ms.unwrap() > 0);
    // Undo back to "not annotated": the proposal is on offer again.
    key(&mut h, Key::Z);
    assert!(h.state().annotate().unwrap().session.offered_proposal().is_some());
    // Every image saved once, and the labeler reads them as usual.
    let rows = corridor_core::label::label_journal(&dir.path().join("annotations.jsonl"), &LabelProfile::paper(), None)
        .unwrap();
    assert_eq!(rows.rows.len(), 2, "a.png and b.png; c.png was undone");
    assert!((rows.rows[0].omega - 0.823595).abs() < 2e-6, "{}", rows.rows[0].omega);
}

#[test]
fn a_partial_proposal_says_theta_v_is_missing_and_is_accepted_as_it_is() {
    use corridor_schema::Origin;
    let dir = tempfile::tempdir().unwrap();
    make_image(dir.path(), "b.png", 224, 224);
    // TVS's partial answer: the VP of DESIGN §2's example 2, the median point straight below it.
    write_proposals(dir.path(), &[("b.png", [70.0, 110.0], [70.0, 224.0])]);
    let path = dir.path().join(corridor_schema::PROPOSALS_FILE);
    let mut r: AnnotationRecord = serde_json::from_str(std::fs::read_to_string(&path).unwrap().trim()).unwrap();
    r.partial = Some("no_floor_wall_pair".into());
    std::fs::write(&path, serde_json::to_string(&r).unwrap() + "\n").unwrap();
    let mut h = open(dir.path(), Mode::Annotate);
    wait_image(&mut h);
    h.get_by_label_contains("θ_v missing (no_floor_wall_pair)");
    key(&mut h, Key::Enter);
    let recs = journal(dir.path());
    assert_eq!(recs.len(), 1);
    assert_eq!(recs[0].origin, Some(Origin::Proposal));
    assert!(close(recs[0].vp.unwrap(), [70.0, 110.0], 1e-6) && close(recs[0].median.unwrap(), [70.0, 224.0], 1e-6));
    // The journal is the user's: the proposal's `partial` flag does not travel into it.
    assert_eq!(recs[0].partial, None);
}

#[test]
fn a_proposal_for_another_version_of_the_file_is_not_offered() {
    let dir = tempfile::tempdir().unwrap();
    make_image(dir.path(), "a.png", 224, 224);
    write_proposals(dir.path(), &[("a.png", [150.0, 100.0], [60.0, 224.0])]);
    // The photo is replaced after proposing.
    make_image(dir.path(), "a.png", 224, 200);
    let mut h = open(dir.path(), Mode::Annotate);
    wait_image(&mut h);
    h.get_by_label_contains("for an older version of this file");
    key(&mut h, Key::Enter);
    assert!(journal(dir.path()).is_empty());
    h.get_by_label_contains("rerun `corridor propose`");
}

#[test]
fn judge_mode_never_shows_a_proposal() {
    let dir = tempfile::tempdir().unwrap();
    unreliable_set(dir.path(), &["u1.png", "u2.png"]);
    let sha = corridor_schema::image_io::sha256_file(&dir.path().join("u1.png")).unwrap();
    std::fs::write(
        dir.path().join(corridor_schema::PROPOSALS_FILE),
        format!(
            r#"{{"schema_version":1,"image":"u1.png","sha256":"{sha}","width":48,"height":32,"annotator":"tvs","time":"2026-01-01T00:00:00Z","status":"annotated","vp":[30,10],"median":[20,32]}}"#
        ) + "\n",
    )
    .unwrap();
    let mut h = open(dir.path(), Mode::Judge);
    for _ in 0..2 {
        wait_until(&mut h, |a| a.judge().unwrap().ready());
        assert!(h.query_by_label_contains("roposal").is_none());
        assert!(h.query_by_label_contains("ω").is_none());
        key(&mut h, Key::ArrowLeft);
    }
}

#[test]
fn an_undecodable_image_shows_its_error_and_can_be_marked_unreliable_or_skipped() {
    let dir = tempfile::tempdir().unwrap();
    make_image(dir.path(), "a_cut.png", 64, 48);
    make_image(dir.path(), "b_cut.png", 64, 48);
    make_image(dir.path(), "c.png", 64, 48);
    for n in ["a_cut.png", "b_cut.png"] {
        let p = dir.path().join(n);
        let bytes = std::fs::read(&p).unwrap();
        std::fs::write(&p, &bytes[..bytes.len() / 2]).unwrap();
    }
    let mut h = open(dir.path(), Mode::Annotate);
    wait_until(&mut h, |a| a.annotate().unwrap().session.current_entry().load_error().is_some());
    h.step();
    // The side panel names the file and the decoder's problem.
    h.get_by_label_contains("a_cut.png: cannot decode image");
    key(&mut h, Key::U);
    wait_until(&mut h, |a| a.annotate().unwrap().session.current_entry().load_error().is_some());
    key(&mut h, Key::S);
    let recs = journal(dir.path());
    assert_eq!(
        recs.iter().map(|r| (r.image.as_str(), r.status, r.width, r.height)).collect::<Vec<_>>(),
        vec![("a_cut.png", Status::Unreliable, 64, 48), ("b_cut.png", Status::Skipped, 64, 48)]
    );
    assert_eq!(recs[0].sha256, corridor_schema::image_io::sha256_file(&dir.path().join("a_cut.png")).unwrap());
    assert!(h.state().annotate().unwrap().session.save_error().is_none());
    assert_eq!(h.state().annotate().unwrap().session.index(), 2);
}

#[test]
fn the_side_panel_zoom_is_the_real_scale_of_the_fit() {
    let dir = tempfile::tempdir().unwrap();
    make_image(dir.path(), "a.png", 224, 224);
    let mut h = open(dir.path(), Mode::Annotate);
    wait_image(&mut h);
    let r = canvas(&h);
    // Fit: 0.9 · min(canvas w / 224, canvas h / 224) screen pixels per image pixel (1 pt = 1 px here).
    let fit = 0.9 * (f64::from(r.width()) / 224.0).min(f64::from(r.height()) / 224.0);
    assert!((fit - 1.0).abs() > 0.2, "the test needs a fit far from 100% ({fit})");
    h.get_by_label_contains(&format!("zoom {:.0}% (1.00× fit)", fit * 100.0));
}

#[test]
fn the_review_grid_sorts_by_disagreement_and_opens_the_clicked_image() {
    let dir = tempfile::tempdir().unwrap();
    for n in ["a.png", "b.png", "c.png"] {
        make_image(dir.path(), n, 224, 224);
    }
    // Proposals: a = example 1, b = example 2, c = example 3.
    write_proposals(
        dir.path(),
        &[
            ("a.png", [150.0, 100.0], [60.0, 224.0]),
            ("b.png", [70.0, 110.0], [70.0, 224.0]),
            ("c.png", [220.0, 105.0], [180.0, 224.0]),
        ],
    );
    // Our annotator accepts a, marks b as example 1 (|Δω| = 0.823595 + 0.740048 = 1.563643 vs
    // its proposal) and c as example 1 too (|Δω| = 2.084474 − 0.823595 = 1.260879).
    let mut h = open(dir.path(), Mode::Annotate);
    wait_image(&mut h);
    key(&mut h, Key::Enter);
    let sz = [224.0, 224.0];
    for _ in 0..2 {
        wait_image(&mut h);
        let r = canvas(&h);
        click(&mut h, fitted(r, sz, [150.0, 100.0]));
        click(&mut h, fitted(r, sz, [60.0, 224.0]));
        key(&mut h, Key::Enter);
    }
    assert_eq!(journal(dir.path()).len(), 3);
    key(&mut h, Key::G);
    assert!(h.state().annotate().unwrap().grid.is_some());
    h.get_by_label("disagreement with the proposal").click();
    h.step();
    h.step();
    let order = h.state().annotate().unwrap().grid.as_ref().unwrap().order.clone();
    assert_eq!(order, vec![1, 2, 0], "b (1.56), c (1.26), a (0)");
    // Open the most suspicious one.
    let (i, rect) = h.state().annotate().unwrap().grid.as_ref().unwrap().cells[0];
    assert_eq!(i, 1);
    click(&mut h, rect.center());
    let v = h.state().annotate().unwrap();
    assert!(v.grid.is_none());
    assert_eq!(v.session.index(), 1);
}

#[test]
fn delete_puts_a_proposal_aside_so_a_click_on_its_handle_starts_own_marks() {
    use corridor_schema::Origin;
    let dir = tempfile::tempdir().unwrap();
    make_image(dir.path(), "a.png", 224, 224);
    write_proposals(dir.path(), &[("a.png", [150.0, 100.0], [60.0, 224.0])]);
    let mut h = open(dir.path(), Mode::Annotate);
    wait_image(&mut h);
    let r = canvas(&h);
    let sz = [224.0, 224.0];
    key(&mut h, Key::Delete);
    assert!(h.state().annotate().unwrap().session.offered_proposal().is_none());
    assert!(journal(dir.path()).is_empty(), "putting a proposal aside saves nothing");
    // Clicks right on the proposal's handles now place own points (no grab).
    click(&mut h, fitted(r, sz, [150.0, 100.0]));
    click(&mut h, fitted(r, sz, [61.0, 224.0]));
    let recs = journal(dir.path());
    assert_eq!(recs.len(), 1);
    assert_eq!(recs[0].origin, Some(Origin::Human));
    assert!(close(recs[0].median.unwrap(), [61.0, 224.0], 1e-3), "{:?}", recs[0].median);
}

/// DESIGN §4: readers reject unknown versions. A journal a newer build wrote is not opened (no
/// window, nothing appended, not even the torn tail sealed), and the error names file and line.
#[test]
fn a_journal_from_a_newer_schema_is_refused_and_left_untouched() {
    let dir = tempfile::tempdir().unwrap();
    make_image(dir.path(), "a.png", 64, 48);
    let v1 = r#"{"schema_version":1,"image":"a.png","sha256":"00","width":64,"height":48,"annotator":"ann","time":"2026-01-01T00:00:00Z","status":"unreliable"}"#;
    let text = format!("{v1}\n{}\n{{\"schema_version\":1,\"ima", v1.replace(":1,", ":9,"));
    let path = dir.path().join("annotations.jsonl");
    std::fs::write(&path, &text).unwrap();
    let e = AnnotatorApp::open(dir.path(), "ann", Mode::Annotate, None).err().expect("refused");
    let e = format!("{e:#}");
    assert!(e.contains("annotations.jsonl:2: schema_version 9") && e.contains("newer"), "{e}");
    assert_eq!(std::fs::read_to_string(&path).unwrap(), text, "the journal was written to");
    // A torn fragment (no version to read) is still only reported: the crash-recovery case.
    std::fs::write(&path, format!("{v1}\n{{\"schema_version\":1,\"ima")).unwrap();
    assert!(AnnotatorApp::open(dir.path(), "ann", Mode::Annotate, None).is_ok());
}

/// A refused save is about its own image: going to the next image clears it (it used to stay,
/// red, on every image after, until the next successful save).
#[test]
fn a_refused_save_is_not_shown_on_the_next_image() {
    let dir = tempfile::tempdir().unwrap();
    make_image(dir.path(), "a.png", 64, 48);
    std::fs::write(dir.path().join("b_garbage.png"), "not an image").unwrap();
    make_image(dir.path(), "c.png", 64, 48);
    let mut h = open(dir.path(), Mode::Annotate);
    wait_image(&mut h);
    key(&mut h, Key::ArrowRight);
    wait_until(&mut h, |a| a.annotate().unwrap().session.current_entry().load_error().is_some());
    key(&mut h, Key::S);
    assert!(h.state().annotate().unwrap().session.save_error().is_some(), "a file of unknown size cannot be journaled");
    key(&mut h, Key::ArrowRight);
    let s = &h.state().annotate().unwrap().session;
    assert_eq!(s.index(), 2);
    assert_eq!(s.save_error(), None);
}

/// Judge mode: while the help covers the image no answer is taken, Esc closes the help (as in
/// annotate mode), and the help says where answers go.
#[test]
fn judge_mode_takes_no_answer_under_the_help_and_esc_closes_it() {
    let dir = tempfile::tempdir().unwrap();
    unreliable_set(dir.path(), &["u1.png", "u2.png"]);
    let mut h = open(dir.path(), Mode::Judge);
    wait_until(&mut h, |a| a.judge().unwrap().ready());
    key(&mut h, Key::F1);
    h.get_by_label_contains("appended to judgments.csv");
    key(&mut h, Key::ArrowLeft);
    key(&mut h, Key::ArrowRight);
    assert!(!dir.path().join(JUDGMENTS_FILE).exists(), "answered under the help");
    key(&mut h, Key::Escape);
    assert!(h.query_by_label_contains("appended to judgments.csv").is_none(), "Esc left the help open");
    answer(&mut h, 1);
    let rows = corridor_schema::judgment::read_judgments(&dir.path().join(JUDGMENTS_FILE)).unwrap();
    assert_eq!(rows.len(), 1);
}

#[test]
fn a_folder_of_iphone_heic_photos_says_they_were_left_out_and_how_to_convert_them() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("IMG_0001.HEIC"), b"\0\0\0\x18ftypheic").unwrap();
    let mut h = open(dir.path(), Mode::Annotate);
    h.step();
    h.get_by_label("No images.");
    h.get_by_label_contains("1 photo left out (IMG_0001.HEIC): HEIC/HEIF");
    drop(h);
    // Beside a readable image, the note stays on screen while that image is annotated.
    make_image(dir.path(), "a.png", 64, 48);
    let mut h = open(dir.path(), Mode::Annotate);
    wait_image(&mut h);
    assert_eq!(h.state().annotate().unwrap().session.len(), 1);
    h.get_by_label_contains("1 photo left out (IMG_0001.HEIC)");
}
