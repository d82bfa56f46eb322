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
//! Near depth edges SAO guesses most (what lies behind a silhouette is not in the depth
//! buffer), so [`edge_metrics`] also measures the error over the compared pixels that
//! [`near_depth_edges`] marks: those within [`EDGE_DISTANCE`] frame pixels of a depth edge.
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
use crate::error::{Result, SceneError};
use crate::ground_truth::{self, GroundTruth, Progress, TruthSettings};
use crate::metrics::{self, IntensityFit, Metrics, RgbImage};
use crate::render::{render, Frame};
use crate::tracer::Tracer;

/// Errors at or above this show white in [`Comparison::heat_map`].
pub const HEAT_MAP_MAX_ERROR: f32 = 0.5;

/// Between 4-neighbours p and q, both surfaces, a depth edge is a step
/// `|z_p − z_q| > EDGE_DEPTH_STEP · min(z_p, z_q)` in linear depth (relative, so the same at
/// any scene scale). A plane seen at α from its normal steps by about δ·tan α between
/// neighbours (δ the pixel's angle), so it stays under 5 % unless seen within ≈ 4° of
/// edge-on at 480×270 with a 60° field of view (≈ 1° at 1920×1080).
pub const EDGE_DEPTH_STEP: f32 = 0.05;

/// A pixel is near a depth edge if a pixel at an edge lies within this Chebyshev distance
/// of it, in frame pixels (a 5×5 window).
pub const EDGE_DISTANCE: usize = 2;

/// SAO's error over the compared pixels near a depth edge (see [`edge_metrics`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EdgeMetrics {
    /// Mean absolute error of visibility over those pixels; `None` when there are none (an
    /// empty set has no error, not a zero one).
    pub mae: Option<f64>,
    /// Compared pixels (truth resolution) near a depth edge.
    pub pixels: usize,
}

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
    /// The error near depth edges of the frame (see [`near_depth_edges`]).
    pub near_edge: EdgeMetrics,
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
    let edges = near_depth_edges(&frame.linear_depth, frame.width, frame.height)?;
    let near_edge = edge_metrics(&sao_visibility, &truth, &edges)?;
    Ok(Evaluation {
        comparison,
        sao_visibility,
        frame,
        truth,
        near_edge,
    })
}

/// Marks the frame pixels near a depth edge, from linear depth (metres along −z, row-major;
/// 0, negative or non-finite = background, as [`Frame::linear_depth`] holds it).
///
/// Two 4-neighbours are *at* an edge when one is a surface and the other background, or
/// when both are surfaces and their depths differ by more than [`EDGE_DEPTH_STEP`] of the
/// nearer one. A pixel is *near* an edge when a pixel at one lies within [`EDGE_DISTANCE`]
/// of it (Chebyshev distance, itself included), so both sides of the edge count. A surface
/// seen almost edge-on counts too (see [`EDGE_DEPTH_STEP`]).
pub fn near_depth_edges(linear_depth: &[f32], width: u32, height: u32) -> Result<Vec<bool>> {
    let (w, h) = (width as usize, height as usize);
    if linear_depth.len() != w * h {
        return Err(SceneError::Invalid(format!(
            "{} depth values do not make a {width}x{height} frame",
            linear_depth.len()
        )));
    }
    let surface = |z: f32| z.is_finite() && z > 0.0;
    let step = |a: f32, b: f32| match (surface(a), surface(b)) {
        (true, true) => (a - b).abs() > EDGE_DEPTH_STEP * a.min(b),
        (sa, sb) => sa != sb,
    };
    let z = linear_depth;
    let mut at = vec![false; w * h];
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            if x + 1 < w && step(z[i], z[i + 1]) {
                at[i] = true;
                at[i + 1] = true;
            }
            if y + 1 < h && step(z[i], z[i + w]) {
                at[i] = true;
                at[i + w] = true;
            }
        }
    }
    // The 5×5 window's "any" is separable: along rows, then along columns.
    let d = EDGE_DISTANCE;
    let mut rows = vec![false; w * h];
    for y in 0..h {
        for x in 0..w {
            let (lo, hi) = (x.saturating_sub(d), (x + d).min(w - 1));
            rows[y * w + x] = at[y * w + lo..=y * w + hi].contains(&true);
        }
    }
    let mut near = vec![false; w * h];
    for y in 0..h {
        let (lo, hi) = (y.saturating_sub(d), (y + d).min(h - 1));
        for x in 0..w {
            near[y * w + x] = (lo..=hi).any(|yy| rows[yy * w + x]);
        }
    }
    Ok(near)
}

/// SAO's error over the compared pixels (the truth's mask) whose frame pixel is near a
/// depth edge. `sao_visibility` and `near_edge` (from [`near_depth_edges`]) are full-frame
/// images; both are read at the truth's pixels, as [`compare`] reads SAO.
pub fn edge_metrics(sao_visibility: &[f32], truth: &GroundTruth, near_edge: &[bool]) -> Result<EdgeMetrics> {
    let (fw, fh) = (truth.frame_width as usize, truth.frame_height as usize);
    if near_edge.len() != fw * fh {
        return Err(SceneError::Invalid(format!(
            "edge mask holds {} values, the truth's frame is {fw}x{fh}",
            near_edge.len()
        )));
    }
    let sampled = truth.sample_frame(sao_visibility)?;
    let near = truth.sample_frame(near_edge)?;
    let mask: Vec<bool> = near
        .iter()
        .enumerate()
        .map(|(k, &n)| n && truth.mask.get(k) == Some(&true))
        .collect();
    let pixels = mask.iter().filter(|&&m| m).count();
    let mae = match pixels {
        0 => None,
        _ => Some(metrics::mae(&sampled, &truth.visibility, &mask)?),
    };
    Ok(EdgeMetrics { mae, pixels })
}
