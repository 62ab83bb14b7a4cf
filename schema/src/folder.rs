//! The images of a source folder, listed the one way the annotator, `corridor propose` and
//! `corridor stats` all see them: recursively, hidden entries skipped, sorted by the relative
//! `/`-separated path that journal records store in `image`.

use crate::error::SchemaError;
use std::path::{Path, PathBuf};

/// Image file extensions a folder listing keeps (case-insensitive): what cameras, phones' exports
/// and the web give, and what [`crate::image_io`] decodes.
pub const IMAGE_EXTENSIONS: &[&str] = &["jpg", "jpeg", "png", "webp", "bmp", "tif", "tiff"];

/// Photo formats cameras and phones write that we do not decode: HEIC/HEIF (an iPhone's
/// default), AVIF and raw files. A listing counts them (case-insensitive) so that a folder of
/// iPhone photos is not silently "empty" and a mixed one does not quietly lose some.
pub const UNDECODED_PHOTO_EXTENSIONS: &[&str] =
    &["heic", "heif", "hif", "avif", "dng", "cr2", "cr3", "nef", "arw", "raf", "orf", "rw2"];

/// Folders deeper than this below the root are not searched (a symlink loop cannot hang us).
pub const MAX_DEPTH: usize = 8;

/// One image of a folder.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FolderImage {
    /// Path relative to the folder, `/`-separated: a journal record's `image` field.
    pub rel: String,
    pub path: PathBuf,
}

/// What a folder holds: the images we read, and the photos we cannot.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Listing {
    /// Sorted by relative path.
    pub images: Vec<FolderImage>,
    /// Relative paths of photos in an [`UNDECODED_PHOTO_EXTENSIONS`] format, sorted.
    pub undecoded: Vec<String>,
}

impl Listing {
    /// A line for the user when photos were left out: how many, which (the first few), and how to
    /// convert them.
    pub fn undecoded_note(&self) -> Option<String> {
        let n = self.undecoded.len();
        let first = self.undecoded.first()?;
        let more = if n > 1 { format!(" and {} more", n - 1) } else { String::new() };
        Some(format!(
            "{n} photo{} left out ({first}{more}): HEIC/HEIF, AVIF and raw files are not decoded; \
             convert them to JPEG first, e.g. `mogrify -format jpg *.HEIC` (ImageMagick) or \
             `heif-convert IMG.heic IMG.jpg`",
            if n == 1 { "" } else { "s" }
        ))
    }
}

/// List the images under `dir` (recursively, hidden entries skipped), sorted by relative path,
/// and the photos in formats we do not decode.
pub fn list_images(dir: &Path) -> Result<Listing, SchemaError> {
    fn walk(root: &Path, dir: &Path, depth: usize, out: &mut Listing) -> Result<(), SchemaError> {
        let entries = std::fs::read_dir(dir).map_err(|e| SchemaError::io(dir, e))?;
        for entry in entries {
            let entry = entry.map_err(|e| SchemaError::io(dir, e))?;
            let name = entry.file_name().to_string_lossy().into_owned();
            if name.starts_with('.') {
                continue;
            }
            let path = entry.path();
            let ft = entry.file_type().map_err(|e| SchemaError::io(&path, e))?;
            if ft.is_dir() && depth < MAX_DEPTH {
                walk(root, &path, depth + 1, out)?;
            } else if ft.is_file() {
                let ext = path.extension().map(|e| e.to_string_lossy().to_lowercase()).unwrap_or_default();
                let rel = || {
                    let rel = path.strip_prefix(root).unwrap_or(&path);
                    rel.components().map(|c| c.as_os_str().to_string_lossy()).collect::<Vec<_>>().join("/")
                };
                if IMAGE_EXTENSIONS.contains(&ext.as_str()) {
                    out.images.push(FolderImage { rel: rel(), path });
                } else if UNDECODED_PHOTO_EXTENSIONS.contains(&ext.as_str()) {
                    out.undecoded.push(rel());
                }
            }
        }
        Ok(())
    }
    let mut out = Listing::default();
    walk(dir, dir, 0, &mut out)?;
    out.images.sort_by(|a, b| a.rel.cmp(&b.rel));
    out.undecoded.sort();
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lists_images_recursively_sorted_without_hidden_entries() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        std::fs::create_dir_all(d.join("images/sub")).unwrap();
        std::fs::create_dir_all(d.join(".locks")).unwrap();
        for f in [
            "images/b.PNG",
            "images/a.jpg",
            "images/sub/c.jpeg",
            "images/d.webp",
            "images/e.BMP",
            "images/f.tif",
            "images/g.tiff",
            "images/h.gif",
            "images/IMG_0002.HEIC",
            "images/sub/IMG_0001.heic",
            "images/i.avif",
            "images/.hidden.png",
            ".locks/x.png",
            "notes.txt",
        ] {
            std::fs::write(d.join(f), b"x").unwrap();
        }
        let listing = list_images(d).unwrap();
        let got: Vec<String> = listing.images.iter().map(|i| i.rel.clone()).collect();
        assert_eq!(
            got,
            [
                "images/a.jpg",
                "images/b.PNG",
                "images/d.webp",
                "images/e.BMP",
                "images/f.tif",
                "images/g.tiff",
                "images/sub/c.jpeg"
            ]
        );
        assert_eq!(listing.undecoded, ["images/IMG_0002.HEIC", "images/i.avif", "images/sub/IMG_0001.heic"]);
        let note = listing.undecoded_note().unwrap();
        assert!(note.starts_with("3 photos left out (images/IMG_0002.HEIC and 2 more): HEIC/HEIF"), "{note}");
        assert_eq!(Listing::default().undecoded_note(), None);
        let err = list_images(&d.join("missing")).unwrap_err().to_string();
        assert!(err.contains("missing"), "{err}");
    }
}
