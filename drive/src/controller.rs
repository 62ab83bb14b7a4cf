//! Controllers: what turns an observation of the corridor into ω. The simulator calls them at
//! the control rate; they see the camera image (when they ask for it) and, for the ground-truth
//! controller only, the exact geometry.

use anyhow::Result;
use corridor_core::camera::{Camera, ImageSize};
use corridor_core::control::{Form, Gains, OmegaCw, features_from_pixels, omega};
use corridor_synth::{Pose, Scene, Truth, TruthError};
use image::RgbImage;

/// What a controller may look at in one control step.
pub struct Observation<'a> {
    pub scene: &'a Scene,
    /// The camera's pose (only the ground-truth controller may use it).
    pub pose: &'a Pose,
    pub size: ImageSize,
    /// The exact features of the frame, or why it has none (camera facing ≥ 90° off the axis).
    pub truth: &'a Result<Truth, TruthError>,
    /// The rendered camera image, when [`Controller::needs_image`] said so.
    pub image: Option<&'a RgbImage>,
}

/// One control decision: an angular velocity, or NIL (no estimate from this frame) with a reason.
#[derive(Debug, Clone, PartialEq)]
pub enum Decision {
    Omega(OmegaCw),
    Nil(String),
}

pub trait Controller: Send {
    /// Short name for reports (`gt`, `tvs`, `model:RUN`).
    fn name(&self) -> String;
    /// Whether the simulator must render the camera image for [`Controller::decide`].
    fn needs_image(&self) -> bool;
    fn decide(&mut self, obs: &Observation<'_>) -> Result<Decision>;
}

/// The ground-truth controller: the control law (paper eq. 1–4, pseudo-inverse) on the exact
/// features in normalized image coordinates, where the law's interaction matrix is geometrically
/// right (h is the camera height, l the camera's distance ahead of the axle).
///
/// When the camera faces 90° or more away from the corridor there is no vanishing point; the
/// controller then turns back towards the corridor axis at `max_turn`.
#[derive(Debug, Clone)]
pub struct GtController {
    pub gains: Gains,
    pub max_turn: OmegaCw,
}

impl Controller for GtController {
    fn name(&self) -> String {
        "gt".into()
    }
    fn needs_image(&self) -> bool {
        false
    }
    fn decide(&mut self, obs: &Observation<'_>) -> Result<Decision> {
        match obs.truth {
            Ok(t) => {
                let f = features_from_pixels(t.vp, t.median, obs.size, &Camera::Normalized(t.intrinsics))?;
                Ok(Decision::Omega(omega(&f, &self.gains, Form::Pinv)?))
            }
            Err(e) => Ok(without_vp(e, obs, self.max_turn)),
        }
    }
}

/// A frame with no exact features: facing ≥ 90° away, turn back at `max_turn` — turned left
/// (yaw > 0) ⇒ turn right (ω > 0), and vice versa; any other reason is NIL.
fn without_vp(e: &TruthError, obs: &Observation<'_>, max_turn: OmegaCw) -> Decision {
    match e {
        TruthError::NoVanishingPoint => Decision::Omega(OmegaCw(max_turn.0 * obs.pose.yaw_rad.signum())),
        e => Decision::Nil(e.to_string()),
    }
}

/// A perfect CNN: the exact training label of the frame (paper units, what `corridor synth`
/// writes to truth.csv and a model learns) scaled by `omega_scale` like the model's answer.
/// What `model:RUN` would reach with no estimation error — the ceiling of an image controller
/// under these settings. No VP (camera facing ≥ 90° off the axis): back at `max_turn`, as `gt`.
#[derive(Debug, Clone)]
pub struct LabelController {
    pub omega_scale: f64,
    pub max_turn: OmegaCw,
}

impl Controller for LabelController {
    fn name(&self) -> String {
        "label".into()
    }
    fn needs_image(&self) -> bool {
        false
    }
    fn decide(&mut self, obs: &Observation<'_>) -> Result<Decision> {
        match obs.truth {
            Ok(t) => Ok(Decision::Omega(OmegaCw(t.omega.0 * self.omega_scale))),
            Err(e) => Ok(without_vp(e, obs, self.max_turn)),
        }
    }
}

/// The traditional baseline on each rendered frame: TVS (line segments → VP → median line → ω,
/// paper profile), or NIL when it finds no corridor (e.g. the VP is outside the frame). A
/// partial answer (VP found, median line not: ω from x_v alone, θ_v = 0) steers like a full
/// one: heading towards the VP is what the law does first anyway. `config.partial = false`
/// turns such frames back into NIL (the paper's TVS).
///
/// `omega_scale` converts the label's ω (paper units, ≈ 3.4·tan(heading) for a 320-px, 60° camera)
/// into the command: at 0.6 Hz the loop is stable only for a loop gain below ≈ 1.2 per second.
pub struct TvsController {
    pub config: corridor_tvs::TvsConfig,
    pub omega_scale: f64,
}

impl Controller for TvsController {
    fn name(&self) -> String {
        "tvs".into()
    }
    fn needs_image(&self) -> bool {
        true
    }
    fn decide(&mut self, obs: &Observation<'_>) -> Result<Decision> {
        let img = obs.image.ok_or_else(|| anyhow::anyhow!("tvs controller called without an image"))?;
        Ok(match corridor_tvs::tvs(img, &self.config) {
            Ok(f) => Decision::Omega(OmegaCw(f.omega.0 * self.omega_scale)),
            Err(nil) => Decision::Nil(nil.to_string()),
        })
    }
}

/// A trained CNN (`corridor train`'s run folder) regressing ω from each rendered frame; it
/// never says NIL. `omega_scale` as for [`TvsController`].
pub struct ModelController {
    pub name: String,
    pub predictor: std::sync::Arc<corridor_trainer::Predictor>,
    pub omega_scale: f64,
}

impl Controller for ModelController {
    fn name(&self) -> String {
        self.name.clone()
    }
    fn needs_image(&self) -> bool {
        true
    }
    fn decide(&mut self, obs: &Observation<'_>) -> Result<Decision> {
        let img = obs.image.ok_or_else(|| anyhow::anyhow!("model controller called without an image"))?;
        let w = self.predictor.predict(std::slice::from_ref(img))?;
        let w = w.first().copied().ok_or_else(|| anyhow::anyhow!("the model returned no prediction"))?;
        Ok(Decision::Omega(OmegaCw(w * self.omega_scale)))
    }
}
