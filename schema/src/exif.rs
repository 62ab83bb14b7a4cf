//! A photo's camera intrinsics from its EXIF block, so `corridor tvs` can run its calibrated
//! Manhattan search on a phone or camera photo without the user knowing the focal length
//! (issue 15). The principal point is taken at the image centre (EXIF has none).
//!
//! Two routes, in the order cameras fill them in:
//! 1. `FocalLengthIn35mmFilm` (0xA405): the focal length a 36 × 24 mm frame would need for the
//!    same field of view. CIPA DC-008 defines the equivalence on the *diagonal* (43.27 mm), so
//!    f_px = f₃₅ · √(W² + H²) / 43.27 whatever the aspect ratio (a 4:3 phone photo included).
//! 2. `FocalLength` (0x920A, mm) × `FocalPlaneXResolution` (0xA20E, pixels per
//!    `FocalPlaneResolutionUnit`: 2 = inch, 3 = cm, 4 = mm, 5 = µm), scaled from the sensor's
//!    `PixelXDimension` to the decoded image when the photo was resized.
//!
//! Missing, zero or malformed fields give `None`: EXIF is a hint, never a reason to fail.

use crate::Intrinsics;
use exif::{In, Reader, Tag, Value};

/// The diagonal of a 36 × 24 mm frame, mm.
pub const FULL_FRAME_DIAGONAL_MM: f64 = 43.266_615_305_567_87;

/// Intrinsics of the `width` × `height` image (as decoded, upright) whose file bytes are `bytes`.
pub fn intrinsics_from_exif(bytes: &[u8], width: u32, height: u32) -> Option<Intrinsics> {
    let exif = Reader::new().read_from_container(&mut std::io::Cursor::new(bytes)).ok()?;
    let (w, h) = (f64::from(width), f64::from(height));
    let f = focal_35mm_px(&exif, w, h).or_else(|| focal_plane_px(&exif, w, h))?;
    let k = Intrinsics { fx: f, fy: f, cx: w / 2.0, cy: h / 2.0 };
    // Garbage fields give a field of view outside the believable range: EXIF is then ignored.
    k.check_for(width, height).is_ok().then_some(k)
}

fn number(exif: &exif::Exif, tag: Tag) -> Option<f64> {
    let field = exif.get_field(tag, In::PRIMARY)?;
    match &field.value {
        Value::Rational(v) => v.first().map(|r| r.to_f64()),
        Value::SRational(v) => v.first().map(|r| r.to_f64()),
        Value::Double(v) => v.first().copied(),
        Value::Float(v) => v.first().map(|&x| f64::from(x)),
        other => other.get_uint(0).map(f64::from),
    }
    .filter(|x| x.is_finite() && *x > 0.0)
}

fn focal_35mm_px(exif: &exif::Exif, w: f64, h: f64) -> Option<f64> {
    let f35 = number(exif, Tag::FocalLengthIn35mmFilm)?;
    Some(f35 * w.hypot(h) / FULL_FRAME_DIAGONAL_MM)
}

fn focal_plane_px(exif: &exif::Exif, w: f64, h: f64) -> Option<f64> {
    let f_mm = number(exif, Tag::FocalLength)?;
    let res = number(exif, Tag::FocalPlaneXResolution)?;
    let unit_mm = match number(exif, Tag::FocalPlaneResolutionUnit).map(|u| u as u32).unwrap_or(2) {
        2 => 25.4,
        3 => 10.0,
        4 => 1.0,
        5 => 0.001,
        _ => return None,
    };
    // The resolution refers to the sensor's pixels; a resized photo keeps the sensor's
    // dimensions in PixelX/YDimension (rotation aside: compare the long sides).
    let scale = match (number(exif, Tag::PixelXDimension), number(exif, Tag::PixelYDimension)) {
        (Some(px), Some(py)) => w.max(h) / px.max(py),
        _ => 1.0,
    };
    Some(f_mm * res / unit_mm * scale)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A little-endian TIFF block: IFD0 with an Exif-IFD pointer, the Exif IFD holding `entries`
    /// (tag, type, value) where type 3 = SHORT (value inline) and 5 = RATIONAL (value = n/d
    /// stored after the IFD). Written from the TIFF 6.0 / EXIF 2.3 layout, not by the parser.
    fn tiff(entries: &[(u16, u16, (u32, u32))]) -> Vec<u8> {
        let mut t = b"II*\0".to_vec();
        t.extend(8u32.to_le_bytes());
        // IFD0: one entry (ExifIFDPointer 0x8769, LONG) → the Exif IFD right after it.
        let exif_ifd = 8 + 2 + 12 + 4;
        t.extend(1u16.to_le_bytes());
        t.extend(0x8769u16.to_le_bytes());
        t.extend(4u16.to_le_bytes());
        t.extend(1u32.to_le_bytes());
        t.extend((exif_ifd as u32).to_le_bytes());
        t.extend(0u32.to_le_bytes());
        let data_at = exif_ifd + 2 + 12 * entries.len() + 4;
        let mut data = Vec::new();
        t.extend((entries.len() as u16).to_le_bytes());
        for &(tag, ty, (n, d)) in entries {
            t.extend(tag.to_le_bytes());
            t.extend(ty.to_le_bytes());
            t.extend(1u32.to_le_bytes());
            if ty == 3 {
                t.extend((n as u16).to_le_bytes());
                t.extend([0, 0]);
            } else {
                t.extend(((data_at + data.len()) as u32).to_le_bytes());
                data.extend(n.to_le_bytes());
                data.extend(d.to_le_bytes());
            }
        }
        t.extend(0u32.to_le_bytes());
        t.extend(data);
        t
    }

    /// A JPEG with the TIFF block in an APP1 "Exif" segment right after SOI.
    fn jpeg_with(tiff: &[u8]) -> Vec<u8> {
        let img = image::RgbImage::from_pixel(64, 48, image::Rgb([90, 100, 110]));
        let mut jpg = Vec::new();
        img.write_to(&mut std::io::Cursor::new(&mut jpg), image::ImageFormat::Jpeg).unwrap();
        let mut app1 = b"Exif\0\0".to_vec();
        app1.extend(tiff);
        let mut out = jpg[..2].to_vec();
        out.extend([0xFF, 0xE1]);
        out.extend(((app1.len() + 2) as u16).to_be_bytes());
        out.extend(app1);
        out.extend(&jpg[2..]);
        out
    }

    #[test]
    fn the_35mm_equivalent_is_taken_on_the_diagonal() {
        // 26 mm equivalent (a typical phone main camera) on a 4032 × 3024 photo: diagonal 5040 px,
        // f = 26 · 5040 / 43.2666 = 3028.66 px (a 77.2° horizontal field of view).
        let bytes = jpeg_with(&tiff(&[(0xA405, 3, (26, 0))]));
        let k = intrinsics_from_exif(&bytes, 4032, 3024).unwrap();
        assert!((k.fx - 3028.66).abs() < 0.01, "{k:?}");
        assert_eq!((k.fy, k.cx, k.cy), (k.fx, 2016.0, 1512.0));
        // The same photo resized to 640 × 480 keeps its field of view: f scales with the size.
        let small = intrinsics_from_exif(&bytes, 640, 480).unwrap();
        assert!((small.fx - 3028.66 * 640.0 / 4032.0).abs() < 0.01, "{small:?}");
    }

    #[test]
    fn focal_length_and_focal_plane_resolution_when_there_is_no_35mm_value() {
        // 4.25 mm lens, 1000 px per cm on the sensor (10 µm pitch), sensor
        // 4000 × 3000, photo resized to 2000 × 1500: 4.25 mm · 100 px/mm · 0.5 = 212.5 px.
        let t = tiff(&[
            (0x920A, 5, (425, 100)),
            (0xA002, 3, (4000, 0)),
            (0xA003, 3, (3000, 0)),
            (0xA20E, 5, (1000, 1)),
            (0xA210, 3, (3, 0)),
        ]);
        let k = intrinsics_from_exif(&jpeg_with(&t), 2000, 1500).unwrap();
        assert!((k.fx - 212.5).abs() < 1e-9, "{k:?}");
        // Inches are the EXIF default unit: 25400 px/inch = 1000 px/mm → 4250 px at full size.
        let t = tiff(&[(0x920A, 5, (425, 100)), (0xA20E, 5, (25400, 1))]);
        let k = intrinsics_from_exif(&jpeg_with(&t), 4000, 3000).unwrap();
        assert!((k.fx - 4250.0).abs() < 1e-9, "{k:?}");
    }

    #[test]
    fn no_exif_a_zero_focal_or_a_focal_length_alone_gives_none() {
        let mut plain = Vec::new();
        image::RgbImage::new(8, 8).write_to(&mut std::io::Cursor::new(&mut plain), image::ImageFormat::Jpeg).unwrap();
        assert_eq!(intrinsics_from_exif(&plain, 8, 8), None);
        assert_eq!(intrinsics_from_exif(&jpeg_with(&tiff(&[(0xA405, 3, (0, 0))])), 64, 48), None);
        // A focal length in mm is meaningless without the sensor's pixel pitch.
        assert_eq!(intrinsics_from_exif(&jpeg_with(&tiff(&[(0x920A, 5, (425, 100))])), 64, 48), None);
        assert_eq!(intrinsics_from_exif(b"not an image at all", 64, 48), None);
    }

    #[test]
    fn focal_lengths_no_lens_has_are_ignored() {
        // 640 × 480: the diagonal is 800 px, so f₃₅ mm gives f₃₅ · 800 / 43.27 px and a horizontal
        // field of view of 2·atan(320 / f_px): 900 mm → 16 641 px, 2.203° (kept); 65535 mm →
        // 0.03°, 1 mm → 173° (both dropped).
        let f35 = |mm: u32| intrinsics_from_exif(&jpeg_with(&tiff(&[(0xA405, 3, (mm, 0))])), 640, 480);
        let k = f35(900).expect("a long telephoto is still a lens");
        assert!(
            (k.fx - 16_641.0).abs() < 1.0 && (2.0 * (320.0 / k.fx).atan().to_degrees() - 2.203).abs() < 1e-3,
            "{k:?}"
        );
        assert!(f35(2).is_some(), "167°: an ultra-wide lens");
        assert_eq!(f35(65535), None);
        assert_eq!(f35(1), None);
        // FocalLength 4.25 mm at 1e-6 px/mm: a focal length of 4e-6 px.
        let t = tiff(&[(0x920A, 5, (425, 100)), (0xA20E, 5, (1, 1_000_000)), (0xA210, 3, (4, 0))]);
        assert_eq!(intrinsics_from_exif(&jpeg_with(&t), 640, 480), None);
    }
}
