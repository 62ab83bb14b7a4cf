//! Image coordinates and the two feature unit systems (DESIGN §2).
//!
//! Raw pixels, paper units and normalized coordinates are different types so a pixel can never
//! be fed to the control law by mistake.

pub use corridor_schema::Intrinsics;

/// The side of the square the paper resizes every image to before measuring features.
pub const PAPER_SIDE_PX: f64 = 224.0;
/// Centre of that square.
pub const PAPER_CENTRE_PX: f64 = 112.0;
/// The paper's scale: "1 m = 5675 px" on the 224×224 image.
pub const PAPER_PX_PER_UNIT: f64 = 5675.0;

/// A point in raw image pixels: origin top-left, u right, v **down**; sub-pixel, may lie outside
/// the frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pixel {
    pub u: f64,
    pub v: f64,
}

impl Pixel {
    pub fn new(u: f64, v: f64) -> Self {
        Pixel { u, v }
    }
    pub fn is_finite(self) -> bool {
        self.u.is_finite() && self.v.is_finite()
    }
}

/// Image size in pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ImageSize {
    pub width: u32,
    pub height: u32,
}

impl ImageSize {
    pub fn new(width: u32, height: u32) -> Self {
        ImageSize { width, height }
    }
    /// Whether a pixel lies inside the frame (borders included).
    pub fn contains(self, p: Pixel) -> bool {
        (0.0..=f64::from(self.width)).contains(&p.u) && (0.0..=f64::from(self.height)).contains(&p.v)
    }
}

/// A point in the feature units of a [`Camera`] (paper units or normalized), y down.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeaturePoint {
    pub x: f64,
    pub y: f64,
}

/// How pixels become the features the control law sees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Camera {
    /// The authors' released labels: resize to 224×224, x = (u·224/W − 112)/5675.
    PaperUnits,
    /// Normalized image coordinates, x = (u − c_x)/f_x.
    Normalized(Intrinsics),
}

impl Camera {
    pub fn to_feature(&self, p: Pixel, size: ImageSize) -> FeaturePoint {
        match self {
            Camera::PaperUnits => FeaturePoint {
                x: (p.u * PAPER_SIDE_PX / f64::from(size.width) - PAPER_CENTRE_PX) / PAPER_PX_PER_UNIT,
                y: (p.v * PAPER_SIDE_PX / f64::from(size.height) - PAPER_CENTRE_PX) / PAPER_PX_PER_UNIT,
            },
            Camera::Normalized(k) => FeaturePoint { x: (p.u - k.cx) / k.fx, y: (p.v - k.cy) / k.fy },
        }
    }

    /// The inverse of [`Camera::to_feature`].
    pub fn to_pixel(&self, f: FeaturePoint, size: ImageSize) -> Pixel {
        match self {
            Camera::PaperUnits => Pixel {
                u: (f.x * PAPER_PX_PER_UNIT + PAPER_CENTRE_PX) * f64::from(size.width) / PAPER_SIDE_PX,
                v: (f.y * PAPER_PX_PER_UNIT + PAPER_CENTRE_PX) * f64::from(size.height) / PAPER_SIDE_PX,
            },
            Camera::Normalized(k) => Pixel { u: f.x * k.fx + k.cx, v: f.y * k.fy + k.cy },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_units_match_design_example() {
        let f = Camera::PaperUnits.to_feature(Pixel::new(450.0, 200.0), ImageSize::new(640, 480));
        // 450·224/640 = 157.5 → (157.5 − 112)/5675
        assert!((f.x - 45.5 / 5675.0).abs() < 1e-15);
        assert!((f.y - (200.0 * 224.0 / 480.0 - 112.0) / 5675.0).abs() < 1e-15);
    }

    #[test]
    fn to_pixel_inverts_to_feature() {
        let size = ImageSize::new(320, 240);
        let k = Intrinsics { fx: 300.0, fy: 310.0, cx: 161.0, cy: 119.5 };
        for cam in [Camera::PaperUnits, Camera::Normalized(k)] {
            let p = Pixel::new(-40.25, 300.5);
            let q = cam.to_pixel(cam.to_feature(p, size), size);
            assert!((p.u - q.u).abs() < 1e-9 && (p.v - q.v).abs() < 1e-9, "{cam:?}");
        }
    }
}
