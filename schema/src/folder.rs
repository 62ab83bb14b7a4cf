//! The images of a source folder, listed the one way the annotator, `corridor propose` and
//! `corridor stats` all see them: recursively, hidden entries skipped, sorted by the relative
//! `/`-separated path that journal records store in `image`.

use crate::error::SchemaError;
use std::path::{Path, PathBuf};

/// Image file extensions a folder listing keeps (case-insensitive): what cameras, phones' exports
/// and the web give, and what [`crate::image_io`] decodes.
pub const IMAGE_EXTENSIONS: &[&str] = &["jpg", "jpeg", "png", "webp", "bmp", "tif", "tiff"];

/// Folders deeper than this below the root are not searched (a symlink loop cannot hang us).
pub const MAX_DEPTH: usize = 8;

/// One image of a folder.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FolderImage {
    /// Path relative to the folder, `/`-separated: a journal record's `image` field.
    pub rel: String,
    pub path: PathBuf,
}

/// List the images under `dir` (recursively, hidden entries skipped), sorted by relative path.
pub fn list_images(dir: &Path) -> Result<Vec<FolderImage>, SchemaError> {
    fn walk(root: &Path, dir: &Path, depth: usize, out: &mut Vec<FolderImage>) -> Result<(), SchemaError> {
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
                if IMAGE_EXTENSIONS.contains(&ext.as_str()) {
                    let rel = path.strip_prefix(root).unwrap_or(&path);
                    let rel = rel.components().map(|c| c.as_os_str().to_string_lossy()).collect::<Vec<_>>().join("/");
                    out.push(FolderImage { rel, path });
                }
            }
        }
        Ok(())
    }
    let mut out = Vec::new();
    walk(dir, dir, 0, &mut out)?;
    out.sort_by(|a, b| a.rel.cmp(&b.rel));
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
            "images/.hidden.png",
            ".locks/x.png",
            "notes.txt",
        ] {
            std::fs::write(d.join(f), b"x").unwrap();
        }
        let got: Vec<String> = list_images(d).unwrap().into_iter().map(|i| i.rel).collect();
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
        let err = list_images(&d.join("missing")).unwrap_err().to_string();
        assert!(err.contains("missing"), "{err}");
    }
}
