//! Fast PNG output: thousands of images are written per dataset, so encoding speed matters more
//! than the last percent of size. `fdeflate` (image's `Fast`) with a single fixed filter.

use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::{ImageEncoder, RgbImage};

/// Encode RGB8 as PNG bytes with fast settings (deterministic: same pixels ⇒ same bytes).
pub fn encode_png_fast(img: &RgbImage) -> Result<Vec<u8>, image::ImageError> {
    let mut bytes = Vec::with_capacity(img.as_raw().len() / 2);
    PngEncoder::new_with_quality(&mut bytes, CompressionType::Fast, FilterType::Up).write_image(
        img.as_raw(),
        img.width(),
        img.height(),
        image::ExtendedColorType::Rgb8,
    )?;
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn png_round_trips_losslessly() {
        let img = crate::testimg::corridor_like(64, 48, 5);
        let bytes = encode_png_fast(&img).unwrap();
        let back = image::load_from_memory(&bytes).unwrap().into_rgb8();
        assert_eq!(back, img);
        assert_eq!(bytes, encode_png_fast(&img).unwrap());
    }
}
