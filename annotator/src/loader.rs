//! Image decoding off the UI thread, with prefetch and a bounded cache.
//!
//! A 12 MP JPEG takes a few hundred milliseconds to decode on a small machine; doing that in the
//! frame would freeze the UI on every switch. Worker threads decode through
//! `corridor_schema::image_io::load_rgb` (the project's one decoding path: size caps, EXIF), hash
//! the file for the journal, and hand back pixels ready for a texture. The UI asks for the
//! current image first and its neighbours after, so by the time the user presses "next" the next
//! image is usually already a texture.

use crate::session::ImageMeta;
use corridor_schema::image_io::{load_rgb, sha256_file};
use std::collections::{HashSet, VecDeque};
use std::path::PathBuf;
use std::sync::mpsc::{Receiver, Sender, channel};
use std::sync::{Arc, Condvar, Mutex};
use std::time::Instant;

/// Side of the overview texture: the whole image at screen-like resolution, uploaded at once.
pub const OVERVIEW_SIDE: u32 = 1024;
/// Side of the full-resolution tiles, uploaded a few per frame so no frame stalls.
pub const TILE_SIDE: u32 = 1024;

/// A decoded image, ready to become textures.
///
/// Uploading a 12 MP image as one 48 MB texture stalls the frame that does it (≈ 100–250 ms
/// with a CPU renderer), so an image arrives as a small overview (shown at once) plus
/// full-resolution tiles that the UI uploads a few per frame and draws when zoomed in.
pub struct Decoded {
    /// The whole image within [`OVERVIEW_SIDE`] (the image itself when it is that small).
    pub overview: egui::ColorImage,
    /// Full-resolution tiles `([u0, v0, u1, v1], pixels)` covering the image exactly; empty
    /// when the overview already is full resolution.
    pub tiles: Vec<([u32; 4], egui::ColorImage)>,
    pub meta: ImageMeta,
    /// Wall time of decode + hash + tiling in the worker.
    pub decode_ms: f64,
}

/// Why an image could not be shown, and what its file still tells.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadFailure {
    /// The decoder's error, naming the file.
    pub message: String,
    /// Size from the file's header and hash of its bytes, when both can be read (a truncated
    /// JPEG keeps its header): enough to journal the image as unreliable or skipped.
    pub meta: Option<ImageMeta>,
}

impl std::fmt::Display for LoadFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

/// One finished job: the image index and what came out.
pub type LoadResult = (usize, Result<Decoded, LoadFailure>);

struct Job {
    index: usize,
    path: PathBuf,
    max_side: usize,
    /// Cut full-resolution tiles (the canvas) or only the overview (the review grid's thumbnails).
    tiles: bool,
}

#[derive(Default)]
struct Queue {
    jobs: VecDeque<Job>,
    shutdown: bool,
}

struct Shared {
    queue: Mutex<Queue>,
    wake: Condvar,
}

/// The decoding service. Dropping it stops the workers after their current job.
pub struct Loader {
    paths: Vec<PathBuf>,
    tiles: bool,
    shared: Arc<Shared>,
    results: Receiver<LoadResult>,
    in_flight: HashSet<usize>,
}

impl Loader {
    /// Start `threads` workers for the images at `paths`; `notify` is called after every finished
    /// job (the UI passes `ctx.request_repaint`).
    pub fn new(paths: Vec<PathBuf>, threads: usize, notify: Arc<dyn Fn() + Send + Sync>) -> Loader {
        Loader::start(paths, threads, notify, true)
    }

    /// A loader of thumbnails: each image only as its overview within `max_side` (no tiles).
    pub fn thumbnails(paths: Vec<PathBuf>, threads: usize, notify: Arc<dyn Fn() + Send + Sync>) -> Loader {
        Loader::start(paths, threads, notify, false)
    }

    fn start(paths: Vec<PathBuf>, threads: usize, notify: Arc<dyn Fn() + Send + Sync>, tiles: bool) -> Loader {
        let shared = Arc::new(Shared { queue: Mutex::new(Queue::default()), wake: Condvar::new() });
        let (tx, rx) = channel();
        for _ in 0..threads.max(1) {
            let shared = Arc::clone(&shared);
            let tx: Sender<LoadResult> = tx.clone();
            let notify = Arc::clone(&notify);
            std::thread::spawn(move || worker(&shared, &tx, notify.as_ref()));
        }
        Loader { paths, tiles, shared, results: rx, in_flight: HashSet::new() }
    }

    /// Ask for these images, most urgent first, skipping `have` (already cached). Replaces any
    /// queued request that is no longer wanted, so fast paging never builds a backlog.
    pub fn want(&mut self, order: &[usize], have: &dyn Fn(usize) -> bool, max_side: usize) {
        let Ok(mut q) = self.shared.queue.lock() else { return };
        // Jobs still queued were never started: forget them, then queue what is wanted now.
        for j in q.jobs.drain(..) {
            self.in_flight.remove(&j.index);
        }
        let mut queued = HashSet::new();
        for &i in order {
            if i < self.paths.len() && !have(i) && !self.in_flight.contains(&i) && queued.insert(i) {
                q.jobs.push_back(Job { index: i, path: self.paths[i].clone(), max_side, tiles: self.tiles });
            }
        }
        // Queued or running: in flight until its result is polled.
        for j in &q.jobs {
            self.in_flight.insert(j.index);
        }
        drop(q);
        self.shared.wake.notify_all();
    }

    /// Finished jobs since the last call.
    pub fn poll(&mut self) -> Vec<LoadResult> {
        let done: Vec<LoadResult> = self.results.try_iter().collect();
        for (i, _) in &done {
            self.in_flight.remove(i);
        }
        done
    }

    /// Whether image `i` is queued or being decoded.
    pub fn is_pending(&self, i: usize) -> bool {
        self.in_flight.contains(&i)
    }
}

impl Drop for Loader {
    fn drop(&mut self) {
        if let Ok(mut q) = self.shared.queue.lock() {
            q.shutdown = true;
            q.jobs.clear();
        }
        self.shared.wake.notify_all();
    }
}

fn worker(shared: &Shared, tx: &Sender<LoadResult>, notify: &(dyn Fn() + Send + Sync)) {
    loop {
        let job = {
            let Ok(mut q) = shared.queue.lock() else { return };
            loop {
                if q.shutdown {
                    return;
                }
                if let Some(j) = q.jobs.pop_front() {
                    break j;
                }
                q = match shared.wake.wait(q) {
                    Ok(q) => q,
                    Err(_) => return,
                };
            }
        };
        let result = decode(&job);
        if tx.send((job.index, result)).is_err() {
            return;
        }
        notify();
    }
}

fn color_image(img: &image::RgbImage) -> egui::ColorImage {
    egui::ColorImage::from_rgb([img.width() as usize, img.height() as usize], img.as_raw())
}

/// Decode one image: overview, tiles (each within the GPU's `max_side`) and the journal's
/// metadata. The marks always stay in the original pixel frame, `meta.width × meta.height`.
fn decode(job: &Job) -> Result<Decoded, LoadFailure> {
    let t0 = Instant::now();
    let fail = |message: String| LoadFailure { message, meta: header_meta(&job.path) };
    let rgb = load_rgb(&job.path).map_err(|e| fail(e.to_string()))?;
    let sha256 = sha256_file(&job.path).map_err(|e| fail(e.to_string()))?;
    let (width, height) = rgb.dimensions();
    let limit = u32::try_from(job.max_side).unwrap_or(u32::MAX).max(1);
    let (ov_side, tile) = (OVERVIEW_SIDE.min(limit), TILE_SIDE.min(limit));
    let (overview, tiles) = if width <= ov_side && height <= ov_side {
        (color_image(&rgb), Vec::new())
    } else {
        let k = f64::from(ov_side) / f64::from(width.max(height));
        let (w, h) = ((f64::from(width) * k).round().max(1.0) as u32, (f64::from(height) * k).round().max(1.0) as u32);
        let small = image::imageops::resize(&rgb, w, h, image::imageops::FilterType::Triangle);
        let mut tiles = Vec::new();
        for v0 in (0..height).step_by(tile as usize).filter(|_| job.tiles) {
            for u0 in (0..width).step_by(tile as usize) {
                let (u1, v1) = ((u0 + tile).min(width), (v0 + tile).min(height));
                let part = image::imageops::crop_imm(&rgb, u0, v0, u1 - u0, v1 - v0).to_image();
                tiles.push(([u0, v0, u1, v1], color_image(&part)));
            }
        }
        (color_image(&small), tiles)
    };
    Ok(Decoded {
        overview,
        tiles,
        meta: ImageMeta { sha256, width, height },
        decode_ms: t0.elapsed().as_secs_f64() * 1e3,
    })
}

/// Size (from the header) and hash of a file that did not decode, if both can be read.
fn header_meta(path: &std::path::Path) -> Option<ImageMeta> {
    let (width, height) = image::ImageReader::open(path).ok()?.with_guessed_format().ok()?.into_dimensions().ok()?;
    let sha256 = sha256_file(path).ok()?;
    (width > 0 && height > 0).then_some(ImageMeta { sha256, width, height })
}

/// The order to load in around image `current` of `n`: it, the next two, then the previous one.
pub fn prefetch_order(current: usize, n: usize) -> Vec<usize> {
    let mut out = vec![current];
    for k in [current + 1, current + 2, current.wrapping_sub(1)] {
        if k < n {
            out.push(k);
        }
    }
    out
}

/// The textures of one image: drawable handles (cheap to clone: reference-counted).
#[derive(Clone)]
pub struct ImageTextures {
    pub overview: egui::TextureHandle,
    /// Tile rectangles in original pixels and their texture once uploaded.
    pub tiles: Vec<([u32; 4], Option<egui::TextureHandle>)>,
    /// Original size in pixels.
    pub size: [u32; 2],
}

impl ImageTextures {
    /// Whether every tile is on the GPU.
    pub fn complete(&self) -> bool {
        self.tiles.iter().all(|(_, t)| t.is_some())
    }
}

struct Entry {
    index: usize,
    textures: ImageTextures,
    /// Tiles still to upload: (tile number, pixels).
    pending: std::collections::VecDeque<(usize, egui::ColorImage)>,
}

/// Textures of decoded images, at most `capacity` of them, evicting the least recently used
/// image that is not wanted now. Bounded because a 12 MP image is 48 MB of texture.
pub struct TextureCache {
    capacity: usize,
    /// Most recently used last.
    entries: Vec<Entry>,
    /// Images that failed to decode, with the reason (not retried until the folder is reopened).
    pub errors: std::collections::HashMap<usize, String>,
}

const TILE_OPTIONS: egui::TextureOptions = egui::TextureOptions {
    // Crisp pixels when zoomed in: a click aims at a pixel, not a blur.
    magnification: egui::TextureFilter::Nearest,
    ..egui::TextureOptions::LINEAR
};

impl TextureCache {
    pub fn new(capacity: usize) -> Self {
        TextureCache { capacity: capacity.max(1), entries: Vec::new(), errors: Default::default() }
    }

    /// The textures of an image (marks it recently used).
    pub fn get(&mut self, index: usize) -> Option<&ImageTextures> {
        let pos = self.entries.iter().position(|e| e.index == index)?;
        let e = self.entries.remove(pos);
        self.entries.push(e);
        self.entries.last().map(|e| &e.textures)
    }

    pub fn contains(&self, index: usize) -> bool {
        self.entries.iter().any(|e| e.index == index) || self.errors.contains_key(&index)
    }

    pub fn len(&self) -> usize {
        self.entries.len()
    }

    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Turn a finished job into textures (or a remembered error), keeping `keep` cached. Only
    /// the overview is uploaded now; tiles wait for [`TextureCache::upload`].
    pub fn insert(&mut self, ctx: &egui::Context, (index, result): LoadResult, keep: &[usize]) -> Option<ImageMeta> {
        match result {
            Ok(d) => {
                let options = if d.tiles.is_empty() { TILE_OPTIONS } else { egui::TextureOptions::LINEAR };
                let overview = ctx.load_texture(format!("image-{index}"), d.overview, options);
                let tiles = d.tiles.iter().map(|(r, _)| (*r, None)).collect();
                let pending = d.tiles.into_iter().enumerate().map(|(k, (_, px))| (k, px)).collect();
                let textures = ImageTextures { overview, tiles, size: [d.meta.width, d.meta.height] };
                self.entries.retain(|e| e.index != index);
                self.entries.push(Entry { index, textures, pending });
                while self.entries.len() > self.capacity {
                    let victim = self.entries.iter().position(|e| !keep.contains(&e.index)).unwrap_or(0);
                    drop(self.entries.remove(victim));
                }
                Some(d.meta)
            }
            Err(e) => {
                self.errors.insert(index, e.message);
                None
            }
        }
    }

    /// Upload up to `budget` pending tiles, images in `order` first (the current one, then the
    /// prefetched). Returns whether tiles remain, so the caller asks for another frame.
    pub fn upload(&mut self, ctx: &egui::Context, order: &[usize], budget: usize) -> bool {
        let mut left = budget;
        for &index in order {
            let Some(e) = self.entries.iter_mut().find(|e| e.index == index) else { continue };
            while left > 0 {
                let Some((k, px)) = e.pending.pop_front() else { break };
                let tex = ctx.load_texture(format!("image-{index}-tile-{k}"), px, TILE_OPTIONS);
                e.textures.tiles[k].1 = Some(tex);
                left -= 1;
            }
        }
        self.entries.iter().any(|e| !e.pending.is_empty() && order.contains(&e.index))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prefetch_order_puts_the_current_image_first_and_stays_in_range() {
        assert_eq!(prefetch_order(0, 5), vec![0, 1, 2]);
        assert_eq!(prefetch_order(3, 5), vec![3, 4, 2]);
        assert_eq!(prefetch_order(2, 5), vec![2, 3, 4, 1]);
        assert_eq!(prefetch_order(0, 1), vec![0]);
    }

    #[test]
    fn decodes_in_the_background_into_an_overview_and_exact_tiles() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.png");
        image::RgbImage::from_fn(40, 20, |u, v| image::Rgb([u as u8, v as u8, 30])).save(&p).unwrap();
        let bad = dir.path().join("b.png");
        std::fs::write(&bad, b"not a png").unwrap();
        let mut l = Loader::new(vec![p, bad], 1, Arc::new(|| {}));
        // A 16-texel GPU limit: overview 16x8, tiles of at most 16x16.
        l.want(&[0, 1], &|_| false, 16);
        let mut got = Vec::new();
        let t0 = Instant::now();
        while got.len() < 2 && t0.elapsed().as_secs() < 20 {
            got.extend(l.poll());
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        got.sort_by_key(|(i, _)| *i);
        let d = got[0].1.as_ref().unwrap();
        assert_eq!((d.meta.width, d.meta.height), (40, 20));
        assert_eq!(d.overview.size, [16, 8]);
        assert_eq!(d.meta.sha256.len(), 64);
        // 3 x 2 tiles cover the 40x20 image exactly, each holding its own original pixels.
        let rects: Vec<[u32; 4]> = d.tiles.iter().map(|(r, _)| *r).collect();
        assert_eq!(
            rects,
            vec![[0, 0, 16, 16], [16, 0, 32, 16], [32, 0, 40, 16], [0, 16, 16, 20], [16, 16, 32, 20], [32, 16, 40, 20]]
        );
        let (r, px) = &d.tiles[5];
        assert_eq!(px.size, [8, 4]);
        assert_eq!(px.pixels[0], egui::Color32::from_rgb(r[0] as u8, r[1] as u8, 30));
        let err = got[1].1.as_ref().err().unwrap();
        assert!(err.message.contains("b.png"), "{err}");
        assert_eq!(err.meta, None, "no header, no size");
        assert!(!l.is_pending(0) && !l.is_pending(1));
    }

    #[test]
    fn a_truncated_png_fails_naming_the_file_but_keeps_its_header_size() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("cut.png");
        let img = image::RgbImage::from_fn(64, 48, |u, v| image::Rgb([(u * 4) as u8, (v * 5) as u8, (u ^ v) as u8]));
        img.save(&p).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        std::fs::write(&p, &bytes[..bytes.len() / 2]).unwrap();
        let f = decode(&Job { index: 0, path: p.clone(), max_side: 4096, tiles: true })
            .err()
            .expect("a cut PNG must not decode");
        assert!(f.message.contains("cut.png"), "{}", f.message);
        let meta = f.meta.expect("the header survives");
        assert_eq!((meta.width, meta.height), (64, 48));
        assert_eq!(meta.sha256, corridor_schema::image_io::sha256_file(&p).unwrap());
    }

    #[test]
    fn small_images_are_their_own_overview() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.png");
        image::RgbImage::from_pixel(30, 10, image::Rgb([1, 2, 3])).save(&p).unwrap();
        let d = decode(&Job { index: 0, path: p, max_side: 4096, tiles: true }).unwrap();
        assert_eq!(d.overview.size, [30, 10]);
        assert!(d.tiles.is_empty());
    }
}
