//! corridor-augment: the paper's four image noises and the seeded augmentation pipeline
//! (Dorbala et al., IROS 2019, §IV: each clean image gets one of mild Gaussian blur, strong
//! Gaussian blur, motion blur or JPEG compression, with the same ω).
//!
//! - [`gaussian`], [`motion`], [`jpeg`]: the operators on RGB8 images, fast and bit-exact
//!   (fixed-point kernels, the same bytes on any machine and thread count);
//! - [`noise`]: the parameters, relative to the image width (DESIGN §7), and `noise_params` JSON;
//! - [`seed`]: one random stream per (seed, source id, noise), never from processing order;
//! - [`pipeline`]: one clean image → its noisy copies; a folder → PNGs + `augment.csv`;
//! - [`bench`]: img/s per operator for `corridor bench augment`.
//!
//! Depends on `corridor-schema` only (DESIGN §5).

#[cfg(any(test, feature = "test-support"))]
pub mod bench;
mod border;
pub mod gaussian;
mod gaussian_wide;
pub mod jpeg;
pub mod motion;
pub mod noise;
pub mod pipeline;
pub mod png;
pub mod seed;
mod simd;
/// A corridor-like test image (feature `test-support`: the tests' and `corridor bench augment`'s input).
#[cfg(any(test, feature = "test-support"))]
pub mod testimg;

#[cfg(any(test, feature = "test-support"))]
pub use bench::bench;
pub use gaussian::gaussian_blur;
pub use jpeg::{jpeg_round_trip, psnr};
pub use motion::motion_blur;
pub use noise::{NoiseConfig, NoiseParams};
pub use pipeline::{AugmentError, NoisyImage, augment_dir, augment_image, output_name, source_id_of};
pub use png::encode_png_fast;
pub use seed::{choose_noise, noise_rng, noises_for};
