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

/// A decoded image, ready to become a texture.
pub struct Decoded {
    /// Pixels for display; downscaled when the image exceeds the GPU's texture limit (the marks
    /// always stay in the original pixel frame, `meta.width × meta.height`).
    pub pixels: egui::ColorImage,
    pub meta: ImageMeta,
    /// Wall time of decode + hash + conversion in the worker.
    pub decode_ms: f64,
}

/// One finished job: the image index and what came out.
pub type LoadResult = (usize, Result<Decoded, String>);

struct Job {
    index: usize,
    path: PathBuf,
    max_side: usize,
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
    shared: Arc<Shared>,
    results: Receiver<LoadResult>,
    in_flight: HashSet<usize>,
}

impl Loader {
    /// Start `threads` workers for the images at `paths`; `notify` is called after every finished
    /// job (the UI passes `ctx.request_repaint`).
    pub fn new(paths: Vec<PathBuf>, threads: usize, notify: Arc<dyn Fn() + Send + Sync>) -> Loader {
        let shared = Arc::new(Shared { queue: Mutex::new(Queue::default()), wake: Condvar::new() });
        let (tx, rx) = channel();
        for _ in 0..threads.max(1) {
            let shared = Arc::clone(&shared);
            let tx: Sender<LoadResult> = tx.clone();
            let notify = Arc::clone(&notify);
            std::thread::spawn(move || worker(&shared, &tx, notify.as_ref()));
        }
        Loader { paths, shared, results: rx, in_flight: HashSet::new() }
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
                q.jobs.push_back(Job { index: i, path: self.paths[i].clone(), max_side });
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

/// Decode one image: pixels (downscaled to `max_side` if needed) and the journal's metadata.
fn decode(job: &Job) -> Result<Decoded, String> {
    let t0 = Instant::now();
    let rgb = load_rgb(&job.path).map_err(|e| e.to_string())?;
    let sha256 = sha256_file(&job.path).map_err(|e| e.to_string())?;
    let (width, height) = rgb.dimensions();
    let max_side = job.max_side.max(1) as u32;
    let shown = if width > max_side || height > max_side {
        let k = f64::from(max_side) / f64::from(width.max(height));
        let (w, h) = ((f64::from(width) * k).floor().max(1.0) as u32, (f64::from(height) * k).floor().max(1.0) as u32);
        image::imageops::resize(&rgb, w, h, image::imageops::FilterType::Triangle)
    } else {
        rgb
    };
    let pixels = egui::ColorImage::from_rgb([shown.width() as usize, shown.height() as usize], shown.as_raw());
    Ok(Decoded { pixels, meta: ImageMeta { sha256, width, height }, decode_ms: t0.elapsed().as_secs_f64() * 1e3 })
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

/// Textures of decoded images, at most `capacity` of them, evicting the least recently used
/// image that is not wanted now. Bounded because a 12 MP image is 48 MB of texture.
pub struct TextureCache {
    capacity: usize,
    /// (image index, texture, original-size metadata), most recently used last.
    entries: Vec<(usize, egui::TextureHandle)>,
    /// Images that failed to decode, with the reason (not retried until the folder is reopened).
    pub errors: std::collections::HashMap<usize, String>,
}

impl TextureCache {
    pub fn new(capacity: usize) -> Self {
        TextureCache { capacity: capacity.max(1), entries: Vec::new(), errors: Default::default() }
    }

    pub fn get(&mut self, index: usize) -> Option<&egui::TextureHandle> {
        let pos = self.entries.iter().position(|(i, _)| *i == index)?;
        let e = self.entries.remove(pos);
        self.entries.push(e);
        self.entries.last().map(|(_, t)| t)
    }

    pub fn contains(&self, index: usize) -> bool {
        self.entries.iter().any(|(i, _)| *i == index) || self.errors.contains_key(&index)
    }

    pub fn len(&self) -> usize {
        self.entries.len()
    }

    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Turn a finished job into a texture (or a remembered error), keeping `keep` cached.
    pub fn insert(&mut self, ctx: &egui::Context, (index, result): LoadResult, keep: &[usize]) -> Option<ImageMeta> {
        match result {
            Ok(d) => {
                let options = egui::TextureOptions {
                    // Crisp pixels when zoomed in: a click aims at a pixel, not a blur.
                    magnification: egui::TextureFilter::Nearest,
                    ..egui::TextureOptions::LINEAR
                };
                let tex = ctx.load_texture(format!("image-{index}"), d.pixels, options);
                self.entries.retain(|(i, _)| *i != index);
                self.entries.push((index, tex));
                while self.entries.len() > self.capacity {
                    let victim = self.entries.iter().position(|(i, _)| !keep.contains(i)).unwrap_or(0);
                    drop(self.entries.remove(victim));
                }
                Some(d.meta)
            }
            Err(e) => {
                self.errors.insert(index, e);
                None
            }
        }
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
    fn decodes_in_the_background_and_downscales_to_the_texture_limit() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.png");
        image::RgbImage::from_pixel(40, 20, image::Rgb([10, 20, 30])).save(&p).unwrap();
        let bad = dir.path().join("b.png");
        std::fs::write(&bad, b"not a png").unwrap();
        let mut l = Loader::new(vec![p, bad], 1, Arc::new(|| {}));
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
        assert_eq!(d.pixels.size, [16, 8]);
        assert_eq!(d.pixels.pixels[0], egui::Color32::from_rgb(10, 20, 30));
        assert_eq!(d.meta.sha256.len(), 64);
        let err = got[1].1.as_ref().err().unwrap();
        assert!(err.contains("b.png"), "{err}");
        assert!(!l.is_pending(0) && !l.is_pending(1));
    }
}
