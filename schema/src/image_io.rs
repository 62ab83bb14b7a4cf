//! Decoding user images safely: size caps before any pixel is allocated, EXIF orientation,
//! every colour type to RGB8, and errors that name the file instead of panicking.

use crate::error::SchemaError;
use image::{ImageDecoder, ImageReader, RgbImage};
use std::path::Path;

/// Refuse images above this many pixels before allocating any: a 30000×30000 PNG header would
/// ask for 2.7 GB. 120 MP lets a genuine 108 MP phone photo (12000×9000) through; the memory
/// budget is 3 bytes per pixel for the RGB8 result (≤ 360 MB) plus the decoder's own buffer of
/// the same order, per image being decoded (one per worker thread).
pub const MAX_PIXELS: u64 = 120_000_000;
/// Refuse files above this size.
pub const MAX_FILE_BYTES: u64 = 100 * 1024 * 1024;

/// Read an image file as RGB8, upright (EXIF orientation applied), within the caps above.
pub fn load_rgb(path: &Path) -> Result<RgbImage, SchemaError> {
    load_rgb_with_bytes(path).map(|(_, img)| img)
}

/// [`load_rgb`], keeping the file's bytes for callers that also hash them or read their EXIF.
pub fn load_rgb_with_bytes(path: &Path) -> Result<(Vec<u8>, RgbImage), SchemaError> {
    let bytes = read_capped(path)?;
    let img = decode_rgb(path, &bytes)?;
    Ok((bytes, img))
}

/// A file's bytes, refusing empty files and files over [`MAX_FILE_BYTES`] before reading them.
pub fn read_capped(path: &Path) -> Result<Vec<u8>, SchemaError> {
    let meta = std::fs::metadata(path).map_err(|e| SchemaError::io(path, e))?;
    if meta.len() == 0 {
        return Err(SchemaError::at(path, None, "empty file (0 bytes)"));
    }
    if meta.len() > MAX_FILE_BYTES {
        return Err(SchemaError::at(
            path,
            None,
            format!("file is {} bytes, over the {MAX_FILE_BYTES}-byte limit", meta.len()),
        ));
    }
    std::fs::read(path).map_err(|e| SchemaError::io(path, e))
}

/// Whether JPEG bytes end with the end-of-image marker (FF D9), allowing trailing padding. The
/// decoder fills whatever a truncated file lacks with grey and reports success, so a photo cut
/// short by a failed copy would otherwise be trained on as ~95 % grey with its label.
fn jpeg_is_complete(bytes: &[u8]) -> bool {
    let end = bytes.iter().rposition(|&b| b != 0 && b != b'\n' && b != b'\r' && b != b' ').map_or(0, |i| i + 1);
    let body = &bytes[..end];
    // A trailer after EOI (some cameras append one) is fine as long as a marker closes the image
    // near the end; a file whose last EOI is an embedded thumbnail's is not.
    match body.windows(2).rposition(|w| w == [0xFF, 0xD9]) {
        Some(i) => i + 2 == body.len() || i > body.len() / 2,
        None => false,
    }
}

/// The ISO base-media (HEIF) container's brand when `bytes` start with an `ftyp` box: HEIC
/// photos (an iPhone's default) and AVIF share it, and `image` decodes neither without a C
/// library, so the user is told what the file is and how to convert it instead of "format could
/// not be determined".
fn heif_brand(bytes: &[u8]) -> Option<&'static str> {
    if bytes.get(4..8)? != b"ftyp" {
        return None;
    }
    match bytes.get(8..12)? {
        b"avif" | b"avis" => Some("AVIF"),
        b"heic" | b"heix" | b"hevc" | b"hevx" | b"heim" | b"heis" | b"mif1" | b"msf1" => Some("HEIC/HEIF"),
        _ => None,
    }
}

/// What a user can act on, said after an unreadable format.
const READ_FORMATS: &str = "corridor reads JPEG, PNG, WebP, BMP and TIFF (convert it first, e.g. `convert IN OUT.png`)";

/// Why the file is not in a format this build decodes, or `None` when it is. The `image` crate
/// only says "The image format could not be determined" (or "… Gif is not supported"), which
/// leaves the user guessing; a file that is text (a web page or an error message that a download
/// saved under an image's name) is shown by what it begins with.
fn unread_format(format: Option<image::ImageFormat>, bytes: &[u8]) -> Option<String> {
    use image::ImageFormat as F;
    match format {
        Some(F::Jpeg | F::Png | F::WebP | F::Bmp | F::Tiff) => None,
        Some(f) => Some(format!("it is {}, which corridor does not read", format!("{f:?}").to_uppercase())),
        None => {
            let head = &bytes[..bytes.len().min(48)];
            // The cut may split a character: keep the whole ones before it.
            let text = match std::str::from_utf8(head) {
                Ok(t) => Some(t),
                Err(e) if e.error_len().is_none() => std::str::from_utf8(&head[..e.valid_up_to()]).ok(),
                Err(_) => None,
            };
            let text = text.filter(|t| !t.trim().is_empty() && t.chars().all(|c| !c.is_control() || c.is_whitespace()));
            Some(match text {
                Some(t) => format!("not an image: the file is text, beginning {:?}", t.trim_start()),
                None => {
                    format!("not an image in a known format (first bytes {})", hex::encode(&head[..head.len().min(8)]))
                }
            })
        }
    }
}

/// Decode `bytes` (the contents of `path`, named in errors) as RGB8, upright, within the caps.
pub fn decode_rgb(path: &Path, bytes: &[u8]) -> Result<RgbImage, SchemaError> {
    let bad = |e: image::ImageError| SchemaError::at(path, None, format!("cannot decode image: {e}"));
    if let Some(kind) = heif_brand(bytes) {
        return Err(SchemaError::at(
            path,
            None,
            format!(
                "cannot decode image: it is {kind}, which corridor does not read; convert it to JPEG first \
                 (e.g. `heif-convert IMG.heic IMG.jpg`, or ImageMagick's `convert IMG.heic IMG.jpg`)"
            ),
        ));
    }
    let reader =
        ImageReader::new(std::io::Cursor::new(bytes)).with_guessed_format().map_err(|e| SchemaError::io(path, e))?;
    if let Some(what) = unread_format(reader.format(), bytes) {
        return Err(SchemaError::at(path, None, format!("cannot decode image: {what}; {READ_FORMATS}")));
    }
    if reader.format() == Some(image::ImageFormat::Jpeg) && !jpeg_is_complete(bytes) {
        return Err(SchemaError::at(
            path,
            None,
            "cannot decode image: JPEG data ends prematurely (no end-of-image marker: the file is truncated)",
        ));
    }
    let mut decoder = reader.into_decoder().map_err(bad)?;
    let (w, h) = decoder.dimensions();
    if u64::from(w) * u64::from(h) > MAX_PIXELS {
        return Err(SchemaError::at(path, None, format!("image is {w}x{h}, over the {MAX_PIXELS}-pixel limit")));
    }
    let orientation = decoder.orientation().map_err(bad)?;
    let mut img = image::DynamicImage::from_decoder(decoder).map_err(bad)?;
    img.apply_orientation(orientation);
    Ok(img.into_rgb8())
}

/// Lowercase hex sha256 of a byte string.
pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::{Digest, Sha256};
    hex::encode(Sha256::digest(bytes))
}

/// Lowercase hex sha256 of a file's contents.
pub fn sha256_file(path: &Path) -> Result<String, SchemaError> {
    let bytes = std::fs::read(path).map_err(|e| SchemaError::io(path, e))?;
    Ok(sha256_hex(&bytes))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sha256_of_abc_is_the_fips_vector() {
        assert_eq!(sha256_hex(b"abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
    }

    #[test]
    fn zero_byte_corrupt_and_huge_images_are_named_errors() {
        let dir = tempfile::tempdir().unwrap();
        let empty = dir.path().join("empty.png");
        std::fs::write(&empty, b"").unwrap();
        assert!(load_rgb(&empty).unwrap_err().to_string().contains("empty.png: empty file"));

        let corrupt = dir.path().join("corrupt.jpg");
        std::fs::write(&corrupt, [0xFF, 0xD8, 0xFF, 0xE0, 0, 16, b'J', b'F', b'I', b'F', 0, 1, 2, 3]).unwrap();
        let e = load_rgb(&corrupt).unwrap_err().to_string();
        assert!(e.contains("corrupt.jpg: cannot decode image"), "{e}");

        // A valid PNG signature + IHDR claiming 30000×30000: refused from the header alone.
        let huge = dir.path().join("huge.png");
        let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
        let mut ihdr = b"IHDR".to_vec();
        ihdr.extend(30000u32.to_be_bytes());
        ihdr.extend(30000u32.to_be_bytes());
        ihdr.extend([8, 2, 0, 0, 0]);
        png.extend(13u32.to_be_bytes());
        png.extend(&ihdr);
        png.extend(crc32(&ihdr).to_be_bytes());
        for chunk in [&b"IDAT"[..], &b"IEND"[..]] {
            png.extend(0u32.to_be_bytes());
            png.extend(chunk);
            png.extend(crc32(chunk).to_be_bytes());
        }
        std::fs::write(&huge, &png).unwrap();
        let e = load_rgb(&huge).unwrap_err().to_string();
        assert!(e.contains("30000x30000, over the 120000000-pixel limit"), "{e}");
    }

    /// A file in a format this build does not decode, or no image at all, is named as what it
    /// is, with the formats that are read: a GIF by its magic bytes, a web page saved under an
    /// image's name by its first characters, binary junk by its first bytes.
    #[test]
    fn unread_formats_and_non_images_say_what_the_file_is() {
        let dir = tempfile::tempdir().unwrap();
        let cases: [(&str, &[u8], &str); 4] = [
            (
                "a.gif",
                b"GIF89a\x01\x00\x01\x00\x00\x00\x00;",
                "a.gif: cannot decode image: it is GIF, which corridor does not read",
            ),
            (
                "page.jpg",
                b"\n  <!DOCTYPE html><html><body>404</body></html>",
                "page.jpg: cannot decode image: not an image: the file is text, beginning \"<!DOCTYPE html><html><body>404</body></html>\"",
            ),
            (
                "junk.png",
                &[0x00, 0x9c, 0x13, 0xff, 0x10, 0x20, 0x30, 0x40, 0x50, 0x60],
                "junk.png: cannot decode image: not an image in a known format (first bytes 009c13ff10203040)",
            ),
            // 47 ASCII bytes and a 2-byte character cut at byte 48: still read as text.
            (
                "cut.jpg",
                "Access denied: you do not have permission to a é".as_bytes(),
                "not an image: the file is text, beginning \"Access denied: you do not have permission to a \"",
            ),
        ];
        for (name, bytes, want) in cases {
            let p = dir.path().join(name);
            std::fs::write(&p, bytes).unwrap();
            let e = load_rgb(&p).unwrap_err().to_string();
            assert!(e.contains(want), "{name}: {e}");
            assert!(
                e.ends_with(
                    "corridor reads JPEG, PNG, WebP, BMP and TIFF (convert it first, e.g. `convert IN OUT.png`)"
                ),
                "{e}"
            );
        }
        // The formats that are read pass this check (and decode as before).
        for f in [
            image::ImageFormat::Jpeg,
            image::ImageFormat::Png,
            image::ImageFormat::WebP,
            image::ImageFormat::Bmp,
            image::ImageFormat::Tiff,
        ] {
            assert_eq!(unread_format(Some(f), b""), None);
        }
    }

    /// A JPEG cut short decodes "successfully" as mostly grey in the decoder; we refuse it.
    #[test]
    fn a_truncated_jpeg_is_an_error_naming_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let img = image::RgbImage::from_fn(64, 48, |x, y| image::Rgb([(x * 4) as u8, (y * 5) as u8, 90]));
        let mut bytes = Vec::new();
        img.write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Jpeg).unwrap();
        let full = dir.path().join("full.jpg");
        std::fs::write(&full, &bytes).unwrap();
        assert_eq!(load_rgb(&full).unwrap().dimensions(), (64, 48));
        // Trailing padding after the end-of-image marker is fine.
        let padded = dir.path().join("padded.jpg");
        std::fs::write(&padded, [&bytes[..], &[0u8; 16]].concat()).unwrap();
        assert!(load_rgb(&padded).is_ok());
        let cut = dir.path().join("cut.jpg");
        std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
        let e = load_rgb(&cut).unwrap_err().to_string();
        assert!(e.contains("cut.jpg") && e.contains("ends prematurely"), "{e}");
    }

    /// WebP (lossless), BMP and TIFF, written by the image crate's encoders, read back pixel for
    /// pixel, as PNG is (a GIF, a format not decoded: `unread_formats_and_non_images_…`).
    #[test]
    fn webp_bmp_and_tiff_decode_to_the_same_pixels() {
        let dir = tempfile::tempdir().unwrap();
        let img =
            image::RgbImage::from_fn(37, 23, |x, y| image::Rgb([(x * 7) as u8, (y * 11) as u8, ((x * y) % 256) as u8]));
        for (name, format) in [
            ("a.webp", image::ImageFormat::WebP),
            ("a.bmp", image::ImageFormat::Bmp),
            ("a.tiff", image::ImageFormat::Tiff),
        ] {
            let p = dir.path().join(name);
            img.save_with_format(&p, format).unwrap();
            assert_eq!(load_rgb(&p).unwrap(), img, "{name}");
        }
    }

    /// The first bytes of an iPhone photo (an ISO-BMFF `ftyp` box, brand `heic`) and of an AVIF
    /// are named as what they are, with a way to convert them.
    #[test]
    fn heic_and_avif_are_named_with_how_to_convert_them() {
        let dir = tempfile::tempdir().unwrap();
        for (name, brand, kind) in [("IMG_0001.HEIC", b"heic", "HEIC/HEIF"), ("a.avif", b"avif", "AVIF")] {
            let p = dir.path().join(name);
            let mut bytes = [0, 0, 0, 24].to_vec();
            bytes.extend(b"ftyp");
            bytes.extend(brand);
            bytes.extend([0, 0, 0, 0]);
            bytes.extend(b"mif1");
            bytes.extend(brand);
            bytes.extend([0u8; 64]);
            std::fs::write(&p, &bytes).unwrap();
            let e = load_rgb(&p).unwrap_err().to_string();
            assert!(e.contains(&format!("{name}: cannot decode image: it is {kind}")) && e.contains("JPEG"), "{e}");
        }
    }

    #[test]
    fn grey_png_becomes_rgb8() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("g.png");
        image::GrayImage::from_pixel(3, 2, image::Luma([77])).save(&p).unwrap();
        let img = load_rgb(&p).unwrap();
        assert_eq!(img.dimensions(), (3, 2));
        assert_eq!(img.get_pixel(2, 1).0, [77, 77, 77]);
    }

    fn crc32(bytes: &[u8]) -> u32 {
        let mut crc = 0xFFFF_FFFFu32;
        for &b in bytes {
            crc ^= u32::from(b);
            for _ in 0..8 {
                crc = if crc & 1 != 0 { (crc >> 1) ^ 0xEDB8_8320 } else { crc >> 1 };
            }
        }
        !crc
    }
}
