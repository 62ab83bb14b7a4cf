//! The image canvas: fit-to-window, wheel zoom around the cursor, pan, a loupe for sub-pixel
//! clicks, and the marks drawn on top — also outside the image, since a VP or an edge end may
//! lie beyond the frame (the canvas is larger than the image and can be zoomed out and panned).
//!
//! The mapping is explicit: screen = origin + (image − center)·scale, with `origin` the canvas
//! centre, `center` the image point shown there and `scale` = fit·zoom. Clicks are converted with
//! its exact inverse from the press position (f32 screen points → f64 pixels), so a click at 4×
//! lands within 1/4 screen point / scale of where the cursor was.

use crate::draft::{Draft, Handle, MarkMode, Side};
use corridor_core::camera::Pixel;
use egui::{Align2, Color32, FontId, Pos2, Rect, Sense, Shape, Stroke, Vec2, pos2, vec2};

/// At zoom 1 the image fills this share of the canvas, leaving room to mark outside it.
pub const FIT_MARGIN: f64 = 0.9;
pub const MIN_ZOOM: f64 = 0.05;
pub const MAX_ZOOM: f64 = 64.0;
/// One wheel "line" (notch) zooms by 2^(1/4): four notches double, twelve give 8×.
pub const NOTCHES_PER_DOUBLING: f64 = 4.0;
/// A press that moves further than this (screen points) is a pan, not a click.
pub const CLICK_SLOP: f32 = 4.0;
/// A press this close to a handle (screen points) grabs it.
pub const GRAB_RADIUS: f32 = 9.0;
/// Side of the loupe square (screen points) and its magnification relative to the canvas.
pub const LOUPE_SIDE: f32 = 180.0;
pub const LOUPE_MAGNIFICATION: f64 = 8.0;

/// Image ↔ screen mapping of one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mapping {
    pub origin: Pos2,
    pub center: [f64; 2],
    /// Screen points per image pixel.
    pub scale: f64,
}

impl Mapping {
    pub fn to_screen(&self, p: [f64; 2]) -> Pos2 {
        pos2(
            (f64::from(self.origin.x) + (p[0] - self.center[0]) * self.scale) as f32,
            (f64::from(self.origin.y) + (p[1] - self.center[1]) * self.scale) as f32,
        )
    }
    pub fn to_image(&self, s: Pos2) -> [f64; 2] {
        [
            self.center[0] + (f64::from(s.x) - f64::from(self.origin.x)) / self.scale,
            self.center[1] + (f64::from(s.y) - f64::from(self.origin.y)) / self.scale,
        ]
    }
}

/// Zoom and pan of the canvas; `center: None` means the image centre (the fitted view).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    pub zoom: f64,
    pub center: Option<[f64; 2]>,
}

impl Default for View {
    fn default() -> Self {
        View { zoom: 1.0, center: None }
    }
}

/// Scale at zoom 1: the whole image fits with [`FIT_MARGIN`].
pub fn fit_scale(rect: Rect, size: [u32; 2]) -> f64 {
    let sx = f64::from(rect.width()) / f64::from(size[0].max(1));
    let sy = f64::from(rect.height()) / f64::from(size[1].max(1));
    sx.min(sy) * FIT_MARGIN
}

/// Zoom factor of a wheel movement of `delta_y` in `unit`s (up = positive = zoom in).
pub fn wheel_zoom_factor(unit: egui::MouseWheelUnit, delta_y: f32) -> f64 {
    let notches = match unit {
        egui::MouseWheelUnit::Line => f64::from(delta_y),
        egui::MouseWheelUnit::Point => f64::from(delta_y) / 40.0,
        egui::MouseWheelUnit::Page => f64::from(delta_y) * 10.0,
    };
    2f64.powf(notches / NOTCHES_PER_DOUBLING)
}

impl View {
    pub fn mapping(&self, rect: Rect, size: [u32; 2]) -> Mapping {
        let center = self.center.unwrap_or([f64::from(size[0]) / 2.0, f64::from(size[1]) / 2.0]);
        Mapping { origin: rect.center(), center, scale: fit_scale(rect, size) * self.zoom }
    }

    /// Zoom by `factor` keeping the image point under `at` where it is.
    pub fn zoom_at(&mut self, rect: Rect, size: [u32; 2], at: Pos2, factor: f64) {
        let before = self.mapping(rect, size);
        let fixed = before.to_image(at);
        self.zoom = (self.zoom * factor).clamp(MIN_ZOOM, MAX_ZOOM);
        let scale = fit_scale(rect, size) * self.zoom;
        self.center = Some([
            fixed[0] - (f64::from(at.x) - f64::from(before.origin.x)) / scale,
            fixed[1] - (f64::from(at.y) - f64::from(before.origin.y)) / scale,
        ]);
    }

    /// Move the picture with the pointer by `delta` screen points.
    pub fn pan(&mut self, rect: Rect, size: [u32; 2], delta: Vec2) {
        let m = self.mapping(rect, size);
        self.center = Some([m.center[0] - f64::from(delta.x) / m.scale, m.center[1] - f64::from(delta.y) / m.scale]);
    }

    pub fn reset(&mut self) {
        *self = View::default();
    }
}

/// Pointer gesture in progress on the canvas.
#[derive(Debug, Default, Clone)]
pub struct Interaction {
    grab: Option<Handle>,
    /// Primary press not on a handle: (press position, last position, already panning?).
    press: Option<(Pos2, Pos2, bool)>,
    /// Last position of a secondary/middle-button pan.
    pan_last: Option<Pos2>,
}

impl Interaction {
    pub fn is_busy(&self) -> bool {
        self.grab.is_some() || self.press.is_some() || self.pan_last.is_some()
    }
}

/// What the user did on the canvas this frame, in image pixels.
#[derive(Debug, Clone, PartialEq)]
pub enum CanvasEvent {
    Click([f64; 2]),
    BeginDrag(Handle),
    Drag(Handle, [f64; 2]),
    EndDrag,
}

/// What the canvas draws this frame.
pub struct CanvasInput<'a> {
    pub image: Option<&'a crate::loader::ImageTextures>,
    /// Image size in original pixels (the marks' frame); `None` while loading.
    pub size: Option<[u32; 2]>,
    pub draft: Option<&'a Draft>,
    pub mode: MarkMode,
    /// VP + median point of the marks (complete or completed by the hover point).
    pub live: Option<(Pixel, Pixel)>,
    /// Marks the canvas may be clicked for (false in judge mode).
    pub editable: bool,
    pub placeholder: &'a str,
    /// The draft is a proposal on offer: drawn dashed, labelled, with the edges it came from.
    pub proposal: Option<ProposalOverlay<'a>>,
}

/// How a proposal on offer is drawn.
pub struct ProposalOverlay<'a> {
    /// Shown by the VP, e.g. "proposal (tvs) ω +0.82 · Enter accepts".
    pub label: String,
    /// The floor–wall edges TVS used.
    pub edges: Option<&'a corridor_schema::Segments>,
}

pub struct CanvasOutput {
    pub events: Vec<CanvasEvent>,
    pub hover_image: Option<[f64; 2]>,
    pub rect: Rect,
    pub mapping: Option<Mapping>,
}

const VP_COLOR: Color32 = Color32::from_rgb(255, 220, 0);
const MEDIAN_COLOR: Color32 = Color32::from_rgb(0, 230, 255);
const LEFT_COLOR: Color32 = Color32::from_rgb(80, 255, 80);
const RIGHT_COLOR: Color32 = Color32::from_rgb(255, 80, 255);
const LINE_COLOR: Color32 = Color32::from_rgb(255, 140, 0);

/// Draw the canvas in the remaining space of `ui` and turn pointer input into events.
pub fn show(ui: &mut egui::Ui, view: &mut View, inter: &mut Interaction, input: &CanvasInput<'_>) -> CanvasOutput {
    let rect = ui.available_rect_before_wrap();
    let response = ui.allocate_rect(rect, Sense::click_and_drag());
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 0.0, Color32::from_gray(28));
    let mut out = CanvasOutput { events: Vec::new(), hover_image: None, rect, mapping: None };
    let Some(size) = input.size else {
        // Wrapped: a decode error names a path and can be long.
        let galley = painter.layout(
            input.placeholder.to_string(),
            FontId::proportional(18.0),
            Color32::GRAY,
            (rect.width() - 40.0).max(100.0),
        );
        painter.galley(rect.center() - galley.size() / 2.0, galley, Color32::GRAY);
        return out;
    };

    let hover = response.hover_pos();
    handle_zoom_and_pan(ui, view, inter, rect, size, hover);
    if input.editable {
        let before = view.mapping(rect, size);
        out.events = pointer_events(ui, inter, &before, input, hover);
        primary_pan(ui, view, inter, rect, size);
    }
    let m = view.mapping(rect, size);
    out.mapping = Some(m);
    out.hover_image = hover.map(|h| m.to_image(h));
    let img_rect = Rect::from_min_max(m.to_screen([0.0, 0.0]), m.to_screen([f64::from(size[0]), f64::from(size[1])]));
    if let Some(img) = input.image {
        paint_image(&painter, &m, img);
    }
    painter.rect_stroke(img_rect, 0.0, Stroke::new(1.0, Color32::from_gray(120)), egui::StrokeKind::Outside);
    draw_marks(&painter, &m, input, out.hover_image, true);
    if let (Some(h), Some(img), true) = (hover, input.image, input.editable) {
        draw_loupe(&painter, rect, &m, img, h, input, out.hover_image);
        // Crosshair over the whole canvas: lines up a click with distant image features.
        let faint = Stroke::new(1.0, Color32::from_rgba_unmultiplied(255, 255, 255, 60));
        painter.line_segment([pos2(rect.left(), h.y), pos2(rect.right(), h.y)], faint);
        painter.line_segment([pos2(h.x, rect.top()), pos2(h.x, rect.bottom())], faint);
    }
    if hover.is_some() {
        ui.ctx().set_cursor_icon(egui::CursorIcon::Crosshair);
    }
    out
}

fn handle_zoom_and_pan(
    ui: &egui::Ui,
    view: &mut View,
    inter: &mut Interaction,
    rect: Rect,
    size: [u32; 2],
    hover: Option<Pos2>,
) {
    let (wheel, pan_down, latest, pan_pressed) = ui.input(|i| {
        let wheel: Vec<(egui::MouseWheelUnit, f32)> = i
            .events
            .iter()
            .filter_map(|e| match e {
                egui::Event::MouseWheel { unit, delta, .. } => Some((*unit, delta.y)),
                _ => None,
            })
            .collect();
        let down = i.pointer.button_down(egui::PointerButton::Secondary) || i.pointer.middle_down();
        let pressed = i.pointer.button_pressed(egui::PointerButton::Secondary)
            || i.pointer.button_pressed(egui::PointerButton::Middle);
        (wheel, down, i.pointer.latest_pos(), pressed)
    });
    if let Some(at) = hover {
        for (unit, dy) in wheel {
            view.zoom_at(rect, size, at, wheel_zoom_factor(unit, dy));
        }
    }
    // Secondary or middle drag pans from anywhere on the canvas.
    if pan_pressed && hover.is_some() {
        inter.pan_last = latest;
    }
    if let Some(last) = inter.pan_last {
        match (pan_down, latest) {
            (true, Some(p)) => {
                view.pan(rect, size, p - last);
                inter.pan_last = Some(p);
            }
            _ => {
                if let Some(p) = latest {
                    view.pan(rect, size, p - last);
                }
                inter.pan_last = None;
            }
        }
    }
}

fn pointer_events(
    ui: &egui::Ui,
    inter: &mut Interaction,
    m: &Mapping,
    input: &CanvasInput<'_>,
    hover: Option<Pos2>,
) -> Vec<CanvasEvent> {
    let mut events = Vec::new();
    let (pressed, released, down, origin, latest) = ui.input(|i| {
        (
            i.pointer.primary_pressed(),
            i.pointer.primary_released(),
            i.pointer.primary_down(),
            i.pointer.press_origin(),
            i.pointer.latest_pos(),
        )
    });
    if pressed && hover.is_some() {
        let at = origin.or(hover).unwrap_or_default();
        let grab = input.draft.and_then(|d| {
            d.handles(input.mode)
                .into_iter()
                .filter_map(|h| d.handle_pos(h).map(|p| (h, m.to_screen(p).distance(at))))
                .filter(|(_, dist)| *dist <= GRAB_RADIUS)
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .map(|(h, _)| h)
        });
        match grab {
            Some(h) => {
                inter.grab = Some(h);
                events.push(CanvasEvent::BeginDrag(h));
            }
            None => inter.press = Some((at, at, false)),
        }
    }
    if let (Some(h), Some(p)) = (inter.grab, latest)
        && (down || released)
    {
        events.push(CanvasEvent::Drag(h, m.to_image(p)));
    }
    if let Some((at, _, panning)) = &mut inter.press
        && let Some(p) = latest
        && !*panning
        && p.distance(*at) > CLICK_SLOP
    {
        *panning = true;
    }
    if released {
        if inter.grab.take().is_some() {
            events.push(CanvasEvent::EndDrag);
        }
        if let Some((at, _, panning)) = inter.press.take()
            && !panning
        {
            events.push(CanvasEvent::Click(m.to_image(at)));
        }
    }
    events
}

/// Apply a primary-button pan (drag on empty canvas) recorded by [`pointer_events`].
fn primary_pan(ui: &egui::Ui, view: &mut View, inter: &mut Interaction, rect: Rect, size: [u32; 2]) {
    let latest = ui.input(|i| i.pointer.latest_pos());
    if let Some((_, last, true)) = &mut inter.press
        && let Some(p) = latest
    {
        view.pan(rect, size, p - *last);
        *last = p;
    }
}

/// Draw the image: the overview, and on top the full-resolution tiles already uploaded when
/// the view magnifies beyond the overview's resolution.
fn paint_image(painter: &egui::Painter, m: &Mapping, img: &crate::loader::ImageTextures) {
    let uv = Rect::from_min_max(pos2(0.0, 0.0), pos2(1.0, 1.0));
    let (w, h) = (f64::from(img.size[0]), f64::from(img.size[1]));
    painter.image(
        img.overview.id(),
        Rect::from_min_max(m.to_screen([0.0, 0.0]), m.to_screen([w, h])),
        uv,
        Color32::WHITE,
    );
    let overview_scale = img.overview.size()[0] as f64 / w;
    if m.scale <= overview_scale {
        return;
    }
    let clip = painter.clip_rect();
    for (r, tex) in &img.tiles {
        let Some(tex) = tex else { continue };
        let px = |a: u32, b: u32| m.to_screen([f64::from(a), f64::from(b)]);
        let screen = Rect::from_min_max(px(r[0], r[1]), px(r[2], r[3]));
        if screen.intersects(clip) {
            painter.image(tex.id(), screen, uv, Color32::WHITE);
        }
    }
}

/// Points where the infinite line through `a` and `b` crosses far outside `rect`.
fn extended(a: Pos2, b: Pos2, rect: Rect) -> Option<[Pos2; 2]> {
    let d = b - a;
    let len = d.length();
    if len < 1e-6 {
        return None;
    }
    let reach = (rect.size().length() + a.distance(rect.center())) * 2.0;
    let u = d / len;
    Some([a - u * reach, a + u * reach])
}

/// The part of segment `a`–`b` inside `rect` (Liang–Barsky), `None` when it misses it.
pub fn clip_segment(a: Pos2, b: Pos2, rect: Rect) -> Option<[Pos2; 2]> {
    let d = b - a;
    let (mut t0, mut t1) = (0.0f32, 1.0f32);
    for (p, q) in
        [(-d.x, a.x - rect.left()), (d.x, rect.right() - a.x), (-d.y, a.y - rect.top()), (d.y, rect.bottom() - a.y)]
    {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else if p < 0.0 {
            t0 = t0.max(q / p);
        } else {
            t1 = t1.min(q / p);
        }
    }
    (t0 <= t1).then(|| [a + d * t0, a + d * t1])
}

fn handle_dot(painter: &egui::Painter, p: Pos2, color: Color32) {
    painter.circle_stroke(p, 6.0, Stroke::new(2.0, Color32::BLACK));
    painter.circle_stroke(p, 6.0, Stroke::new(1.5, color));
    painter.line_segment([p - vec2(3.0, 0.0), p + vec2(3.0, 0.0)], Stroke::new(1.0, color));
    painter.line_segment([p - vec2(0.0, 3.0), p + vec2(0.0, 3.0)], Stroke::new(1.0, color));
}

/// A marker for a point outside the visible canvas: a dot on the edge pointing at it.
fn offscreen_marker(painter: &egui::Painter, rect: Rect, p: Pos2, color: Color32, label: &str) {
    let inner = rect.shrink(14.0);
    if inner.contains(p) {
        return;
    }
    let c = inner.center();
    let d = p - c;
    let t = [
        if d.x.abs() > 1e-6 { (inner.width() / 2.0) / d.x.abs() } else { f32::INFINITY },
        if d.y.abs() > 1e-6 { (inner.height() / 2.0) / d.y.abs() } else { f32::INFINITY },
    ];
    let edge = c + d * t[0].min(t[1]).min(1.0);
    painter.add(Shape::circle_filled(edge, 5.0, color));
    painter.text(edge, Align2::CENTER_BOTTOM, format!("{label} (off-screen)"), FontId::proportional(12.0), color);
}

/// Draw the marks; `edge_markers` adds the off-screen pointers (not inside the loupe).
fn draw_marks(
    painter: &egui::Painter,
    m: &Mapping,
    input: &CanvasInput<'_>,
    hover: Option<[f64; 2]>,
    edge_markers: bool,
) {
    let rect = painter.clip_rect();
    let offscreen_marker = |p: &egui::Painter, r: Rect, at: Pos2, c: Color32, l: &str| {
        if edge_markers {
            offscreen_marker(p, r, at, c, l);
        }
    };
    if let Some(p) = &input.proposal
        && let Some(edges) = p.edges
    {
        let faint = |c: Color32| Stroke::new(1.5, Color32::from_rgba_unmultiplied(c.r(), c.g(), c.b(), 150));
        for (segs, color) in [(&edges.left, LEFT_COLOR), (&edges.right, RIGHT_COLOR)] {
            for s in segs.iter() {
                painter.line_segment([m.to_screen([s[0], s[1]]), m.to_screen([s[2], s[3]])], faint(color));
            }
        }
    }
    if let Some((vp, med)) = input.live {
        let a = m.to_screen([vp.u, vp.v]);
        let b = m.to_screen([med.u, med.v]);
        if let Some([p, q]) = extended(a, b, rect) {
            if input.proposal.is_some() {
                // Clipped to the canvas: thousands of dashes off-screen would cost frames.
                if let Some(pq) = clip_segment(p, q, rect) {
                    painter.add(Shape::dashed_line(&pq, Stroke::new(2.0, LINE_COLOR), 10.0, 6.0));
                }
            } else {
                painter.line_segment([p, q], Stroke::new(2.0, LINE_COLOR));
            }
        }
        painter.circle_stroke(a, 9.0, Stroke::new(2.0, LINE_COLOR));
        if let (Some(p), true) = (&input.proposal, edge_markers) {
            painter.text(a + vec2(12.0, -12.0), Align2::LEFT_BOTTOM, &p.label, FontId::proportional(14.0), LINE_COLOR);
        }
        offscreen_marker(painter, rect, a, LINE_COLOR, "VP");
        // Edge extensions toward the VP, so a user sees how well the edges agree.
        if let Some(d) = input.draft
            && input.mode == MarkMode::Segments
        {
            for (segs, color) in [(&d.left, LEFT_COLOR), (&d.right, RIGHT_COLOR)] {
                for s in segs.iter() {
                    let e = m.to_screen([s[0], s[1]]);
                    let f = m.to_screen([s[2], s[3]]);
                    let near = if e.distance(a) < f.distance(a) { e } else { f };
                    painter.add(Shape::dashed_line(&[near, a], Stroke::new(1.0, color), 6.0, 4.0));
                }
            }
        }
    }
    let Some(d) = input.draft else { return };
    match input.mode {
        MarkMode::Points => {
            if let Some(vp) = d.vp {
                handle_dot(painter, m.to_screen(vp), VP_COLOR);
                offscreen_marker(painter, rect, m.to_screen(vp), VP_COLOR, "VP");
            }
            if let Some(md) = d.median {
                handle_dot(painter, m.to_screen(md), MEDIAN_COLOR);
            }
        }
        MarkMode::Segments => {
            for (segs, color) in [(&d.left, LEFT_COLOR), (&d.right, RIGHT_COLOR)] {
                for s in segs.iter() {
                    let (e, f) = (m.to_screen([s[0], s[1]]), m.to_screen([s[2], s[3]]));
                    painter.line_segment([e, f], Stroke::new(2.5, color));
                    handle_dot(painter, e, color);
                    handle_dot(painter, f, color);
                }
            }
            if let Some(p) = d.pending {
                let color = if d.side == Side::Left { LEFT_COLOR } else { RIGHT_COLOR };
                let ps = m.to_screen(p);
                handle_dot(painter, ps, color);
                if let Some(h) = hover {
                    painter.line_segment([ps, m.to_screen(h)], Stroke::new(1.5, color));
                }
            }
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn draw_loupe(
    painter: &egui::Painter,
    canvas: Rect,
    m: &Mapping,
    img: &crate::loader::ImageTextures,
    hover: Pos2,
    input: &CanvasInput<'_>,
    hover_image: Option<[f64; 2]>,
) {
    let Some(c) = hover_image else { return };
    let side = LOUPE_SIDE.min(canvas.width() / 3.0).min(canvas.height() / 3.0);
    if side < 40.0 {
        return;
    }
    // Keep the loupe away from the cursor: top-right, or top-left when the cursor is there.
    let right = Rect::from_min_size(pos2(canvas.right() - side - 8.0, canvas.top() + 8.0), vec2(side, side));
    let rect = if right.expand(20.0).contains(hover) {
        Rect::from_min_size(pos2(canvas.left() + 8.0, canvas.top() + 8.0), vec2(side, side))
    } else {
        right
    };
    let lm = Mapping { origin: rect.center(), center: c, scale: (m.scale * LOUPE_MAGNIFICATION).max(4.0) };
    painter.rect_filled(rect, 0.0, Color32::from_gray(15));
    let sub = painter.with_clip_rect(rect);
    paint_image(&sub, &lm, img);
    draw_marks(&sub, &lm, input, hover_image, false);
    let cs = Stroke::new(1.0, Color32::from_rgb(255, 60, 60));
    let mid = rect.center();
    sub.line_segment([pos2(rect.left(), mid.y), pos2(mid.x - 4.0, mid.y)], cs);
    sub.line_segment([pos2(mid.x + 4.0, mid.y), pos2(rect.right(), mid.y)], cs);
    sub.line_segment([pos2(mid.x, rect.top()), pos2(mid.x, mid.y - 4.0)], cs);
    sub.line_segment([pos2(mid.x, mid.y + 4.0), pos2(mid.x, rect.bottom())], cs);
    painter.rect_stroke(rect, 0.0, Stroke::new(1.0, Color32::WHITE), egui::StrokeKind::Outside);
    painter.text(
        rect.left_bottom() + vec2(4.0, -4.0),
        Align2::LEFT_BOTTOM,
        format!("u {:.2}  v {:.2}", c[0], c[1]),
        FontId::monospace(11.0),
        Color32::WHITE,
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rect() -> Rect {
        Rect::from_min_size(pos2(10.0, 20.0), vec2(400.0, 300.0))
    }

    #[test]
    fn clipping_keeps_the_part_inside_the_canvas() {
        let r = rect(); // x 10..410, y 20..320
        let [p, q] = clip_segment(pos2(-1000.0, 100.0), pos2(1000.0, 100.0), r).unwrap();
        assert_eq!((p, q), (pos2(10.0, 100.0), pos2(410.0, 100.0)));
        assert!(clip_segment(pos2(0.0, 0.0), pos2(5.0, 500.0), r).is_none());
    }

    #[test]
    fn mapping_round_trips_and_fits_with_margin() {
        let v = View::default();
        let m = v.mapping(rect(), [200, 100]);
        // Width-limited: 400/200 = 2 (< 300/100 = 3) → 1.8 with the 0.9 margin.
        assert!((m.scale - 1.8).abs() < 1e-12);
        let c = m.to_screen([100.0, 50.0]);
        assert_eq!(c, rect().center());
        let p = [12.34, -56.78];
        let back = m.to_image(m.to_screen(p));
        assert!((back[0] - p[0]).abs() < 1e-4 && (back[1] - p[1]).abs() < 1e-4);
    }

    #[test]
    fn zoom_keeps_the_point_under_the_cursor_and_pan_moves_with_the_pointer() {
        let mut v = View::default();
        let at = pos2(300.0, 100.0);
        let before = v.mapping(rect(), [200, 100]).to_image(at);
        v.zoom_at(rect(), [200, 100], at, wheel_zoom_factor(egui::MouseWheelUnit::Line, 8.0));
        assert!((v.zoom - 4.0).abs() < 1e-12);
        let after = v.mapping(rect(), [200, 100]).to_image(at);
        assert!((before[0] - after[0]).abs() < 1e-9 && (before[1] - after[1]).abs() < 1e-9);
        v.pan(rect(), [200, 100], vec2(36.0, 0.0));
        // 36 points at scale 1.8·4 = 7.2 pt/px is 5 px: the image point under `at` moved 5 px left.
        let panned = v.mapping(rect(), [200, 100]).to_image(at);
        assert!((panned[0] - (before[0] - 5.0)).abs() < 1e-9, "{panned:?} vs {before:?}");
        assert!((wheel_zoom_factor(egui::MouseWheelUnit::Line, 12.0) - 8.0).abs() < 1e-12);
    }
}
