//! JPEG compression (the paper's fourth noise): encode at a quality, decode back, in memory.
//!
//! Encoding uses `jpeg-encoder` (AVX2 colour conversion and DCT when the CPU has it; ~3× faster
//! than `image`'s own encoder here, see the README's performance table) with 4:2:0 chroma
//! subsampling below quality 90, like libjpeg and OpenCV's `imencode`. Decoding goes through
//! `image`, whose JPEG decoder is `zune-jpeg`.

use image::RgbImage;

#[derive(Debug, thiserror::Error)]
pub enum JpegError {
    #[error("JPEG quality {0} is outside 1..=100")]
    Quality(u8),
    #[error("image {0}x{1} is too large for JPEG (65535 px per side at most)")]
    TooLarge(u32, u32),
    #[error("JPEG encoding failed: {0}")]
    Encode(String),
    #[error("JPEG decoding failed: {0}")]
    Decode(String),
}

/// Encode `img` as a baseline JPEG at `quality` (1–100).
pub fn encode_jpeg(img: &RgbImage, quality: u8) -> Result<Vec<u8>, JpegError> {
    if !(1..=100).contains(&quality) {
        return Err(JpegError::Quality(quality));
    }
    let (w, h) = img.dimensions();
    let (Ok(w16), Ok(h16)) = (u16::try_from(w), u16::try_from(h)) else {
        return Err(JpegError::TooLarge(w, h));
    };
    let mut bytes = Vec::with_capacity((w as usize * h as usize) / 4);
    let encoder = jpeg_encoder::Encoder::new(&mut bytes, quality);
    encoder
        .encode(img.as_raw(), w16, h16, jpeg_encoder::ColorType::Rgb)
        .map_err(|e| JpegError::Encode(e.to_string()))?;
    Ok(bytes)
}

/// Decode JPEG bytes we produced ourselves to RGB8.
pub fn decode_jpeg(bytes: &[u8]) -> Result<RgbImage, JpegError> {
    image::load_from_memory_with_format(bytes, image::ImageFormat::Jpeg)
        .map(|d| d.into_rgb8())
        .map_err(|e| JpegError::Decode(e.to_string()))
}

/// The JPEG noise: what a camera or a link that compresses at `quality` would deliver.
pub fn jpeg_round_trip(img: &RgbImage, quality: u8) -> Result<RgbImage, JpegError> {
    if img.width() == 0 || img.height() == 0 {
        return Ok(img.clone());
    }
    decode_jpeg(&encode_jpeg(img, quality)?)
}

/// Peak signal-to-noise ratio in dB of `b` against `a` over all channels (∞ when identical).
pub fn psnr(a: &RgbImage, b: &RgbImage) -> f64 {
    let mse = a.as_raw().iter().zip(b.as_raw()).map(|(&x, &y)| (f64::from(x) - f64::from(y)).powi(2)).sum::<f64>()
        / a.as_raw().len().max(1) as f64;
    if mse == 0.0 { f64::INFINITY } else { 10.0 * (255.0f64 * 255.0 / mse).log10() }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testimg::corridor_like;

    /// Mean absolute jump between horizontally adjacent pixels across 8-px block edges, divided by
    /// the same inside blocks: > 1 means visible block edges.
    fn blockiness(img: &RgbImage) -> f64 {
        let (w, h) = img.dimensions();
        let (mut edge, mut ne, mut inner, mut ni) = (0.0, 0.0, 0.0, 0.0);
        for y in 0..h {
            for x in 1..w {
                let d: f64 = (0..3)
                    .map(|c| (f64::from(img.get_pixel(x, y)[c]) - f64::from(img.get_pixel(x - 1, y)[c])).abs())
                    .sum();
                if x % 8 == 0 {
                    edge += d;
                    ne += 1.0;
                } else {
                    inner += d;
                    ni += 1.0;
                }
            }
        }
        (edge / ne) / (inner / ni)
    }

    #[test]
    fn quality_95_is_faithful_and_quality_10_is_degraded_with_blocking() {
        let img = corridor_like(320, 240, 7);
        let hi = jpeg_round_trip(&img, 95).unwrap();
        let lo = jpeg_round_trip(&img, 10).unwrap();
        assert_eq!(hi.dimensions(), img.dimensions());
        let (p_hi, p_lo) = (psnr(&img, &hi), psnr(&img, &lo));
        assert!(p_hi > 40.0, "q95 PSNR {p_hi:.2} dB");
        assert!(p_lo < 33.0, "q10 PSNR {p_lo:.2} dB");
        let (b_src, b_lo) = (blockiness(&img), blockiness(&lo));
        assert!(b_lo > 1.3 && b_lo > b_src * 1.25, "block edges: source {b_src:.2}, q10 {b_lo:.2}");
    }

    #[test]
    fn bad_quality_is_an_error_and_odd_sizes_work() {
        let img = corridor_like(13, 7, 1);
        assert!(matches!(encode_jpeg(&img, 0), Err(JpegError::Quality(0))));
        assert!(matches!(encode_jpeg(&img, 101), Err(JpegError::Quality(101))));
        assert_eq!(jpeg_round_trip(&img, 50).unwrap().dimensions(), (13, 7));
    }

    #[test]
    fn psnr_of_a_known_error() {
        let a = RgbImage::from_pixel(4, 4, image::Rgb([100, 100, 100]));
        let b = RgbImage::from_pixel(4, 4, image::Rgb([110, 100, 90]));
        // MSE = (100 + 0 + 100) / 3.
        let want = 10.0 * (255.0f64 * 255.0 / (200.0 / 3.0)).log10();
        assert!((psnr(&a, &b) - want).abs() < 1e-12);
    }
}
