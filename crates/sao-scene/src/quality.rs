//! SAO against the ray-traced truth, in one call (DESIGN.md §5).
//!
//! [`evaluate`] ray-casts the frame's depth, runs `sao` on it with the given settings, traces
//! the truth with the same radius, and compares them. To compare several settings against
//! one truth (the truth is the slow part), call [`crate::render()`],
//! [`crate::ground_truth::obscurance`] once, then [`run_sao`] and [`compare`] per setting.
//!
//! How a full-resolution SAO image meets a coarser truth: the truth is cast at a stride
//! through exactly the frame pixels it stands for (see [`crate::ground_truth`]), so SAO's
//! value at those same pixels is compared with it; nothing is averaged or resampled. The
//! mask is the truth's surface mask (the primary rays are the same, so it equals the frame's).
//!
//! ```no_run
//! use sao_scene::{quality, ground_truth::TruthSettings, Scene, Tracer};
//! let (scene, camera) = Scene::builtin();
//! let tracer = Tracer::new(&scene);
//! let view = camera.view(1920, 1080)?;
//! let truth = TruthSettings { stride: 4, ..TruthSettings::default() }; // 480×270, 256 rays
//! let e = quality::evaluate(&tracer, &view, &sao::Settings::pc(), &truth, None)?;
//! println!("MAE {:.4} RMSE {:.4} (fit ×{:.2}: MAE {:.4})",
//!     e.comparison.metrics.mae, e.comparison.metrics.rmse,
//!     e.comparison.fit.scale, e.comparison.fit.fitted.mae);
//! # Ok::<(), sao_scene::SceneError>(())
//! ```

use crate::camera::View;
use crate::error::Result;
use crate::ground_truth::{self, GroundTruth, Progress, TruthSettings};
use crate::metrics::{self, IntensityFit, Metrics, RgbImage};
use crate::render::{render, Frame};
use crate::tracer::Tracer;

/// Errors at or above this show white in [`Comparison::heat_map`].
pub const HEAT_MAP_MAX_ERROR: f32 = 0.5;

/// SAO at the truth's pixels against the truth.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// Against the plain truth (cosine-weighted unoccluded fraction).
    pub metrics: Metrics,
    /// Against the truth weighted by kernel C's falloff (the like-for-like reference for
    /// `Falloff::C`).
    pub weighted_metrics: Metrics,
    /// Least-squares intensity fit against the plain truth (beside the raw numbers).
    pub fit: IntensityFit,
    /// SAO's visibility at the truth's pixels (truth resolution).
    pub sao_sampled: Vec<f32>,
    /// |SAO − truth| at truth resolution (see [`metrics::heat_map`]; full scale
    /// [`HEAT_MAP_MAX_ERROR`]).
    pub heat_map: RgbImage,
}

/// Everything [`evaluate`] made.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// The numbers and the heat map.
    pub comparison: Comparison,
    /// SAO's full-resolution visibility (frame size, row-major).
    pub sao_visibility: Vec<f32>,
    /// The ray-cast frame SAO ran on (depth, normals).
    pub frame: Frame,
    /// The truth.
    pub truth: GroundTruth,
}

/// Runs `sao` on a ray-cast frame (window depth, the view's projection).
pub fn run_sao(frame: &Frame, view: &View, settings: &sao::Settings) -> Result<Vec<f32>> {
    Ok(sao::compute(&frame.depth_image(), &view.projection, settings)?)
}

/// Compares a full-frame SAO visibility image with a truth laid on the same frame.
pub fn compare(sao_visibility: &[f32], truth: &GroundTruth) -> Result<Comparison> {
    let sampled = truth.sample_frame(sao_visibility)?;
    let (w, h) = (truth.width, truth.height);
    Ok(Comparison {
        metrics: metrics::compare(&sampled, &truth.visibility, &truth.mask, w, h)?,
        weighted_metrics: metrics::compare(&sampled, &truth.weighted_visibility, &truth.mask, w, h)?,
        fit: metrics::intensity_fit(&sampled, &truth.visibility, &truth.mask, w, h)?,
        heat_map: metrics::heat_map(&sampled, &truth.visibility, &truth.mask, w, h, HEAT_MAP_MAX_ERROR)?,
        sao_sampled: sampled,
    })
}

/// Renders `view`, runs SAO with `settings`, traces the truth with `truth` (its radius
/// replaced by `settings.radius`, so both measure the same thing), and compares them.
/// `progress` reports the truth's rows.
pub fn evaluate(
    tracer: &Tracer,
    view: &View,
    settings: &sao::Settings,
    truth: &TruthSettings,
    progress: Option<&(dyn Fn(Progress) + Sync)>,
) -> Result<Evaluation> {
    let frame = render(tracer, view);
    let sao_visibility = run_sao(&frame, view, settings)?;
    let truth_settings = TruthSettings {
        radius: settings.radius,
        ..*truth
    };
    let truth = ground_truth::obscurance(tracer, view, &truth_settings, progress)?;
    let comparison = compare(&sao_visibility, &truth)?;
    Ok(Evaluation {
        comparison,
        sao_visibility,
        frame,
        truth,
    })
}
