//! Ray-traced ground-truth obscurance (DESIGN.md §5 "Truth").
//!
//! At each sampled pixel the primary ray through its centre finds the visible point P and its
//! true (geometric) normal n, turned to face the camera. From `P + n·offset` (against
//! self-hits) N rays leave in cosine-weighted directions of the hemisphere around n; a ray is
//! occluded when it hits anything within the radius r. Then
//!
//! - `visibility = 1 − (occluded rays)/N`, the cosine-weighted unoccluded fraction, and
//! - `weighted_visibility = 1 − Σ max(1 − t²/r², 0)/N` over the hits at distance t: the same
//!   rays weighted by the falloff of SAO's kernel C, to compare that kernel like for like.
//!
//! Sampling: N directions are stratified, a jittered √N×√N grid when N is a perfect square
//! (256 = 16²) and a Latin hypercube otherwise, mapped to the disk by Shirley and Chiu's
//! concentric map and lifted to the hemisphere (Malley's method). The jitter comes from a
//! SplitMix64 stream seeded by (seed, x, y) of the full-resolution pixel, so results are
//! deterministic and independent of thread count and of the stride.
//!
//! Resolution: the truth is cast on a grid of the frame's pixels with a stride: truth pixel
//! (i, j) is frame pixel `(stride·i + ⌊stride/2⌋, stride·j + ⌊stride/2⌋)`, through that
//! pixel's own centre. Stride 1 is every pixel (any resolution: make a [`View`] of that size);
//! stride 4 is the usual quarter resolution. Because the truth rays start at exactly the
//! pixels SAO shaded, [`crate::quality`] compares SAO's value at those pixels with the truth
//! directly, with no resampling.

use std::sync::atomic::{AtomicUsize, Ordering};

use glam::Vec3;
use rayon::prelude::*;

use crate::camera::View;
use crate::error::{Result, SceneError};
use crate::render::PrimaryRays;
use crate::tracer::Tracer;

/// How to compute the truth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruthSettings {
    /// World-space radius r, metres, > 0: hits farther away do not occlude. Default 1
    /// (SAO's default radius).
    pub radius: f32,
    /// Rays per pixel N, ≥ 1. Default 256.
    pub rays: u32,
    /// Seed of the per-pixel jitter. Default 0x5A0.
    pub seed: u64,
    /// Pixel stride of the truth grid, ≥ 1 (4 = quarter resolution). Default 1.
    pub stride: u32,
    /// Distance along the normal the rays start from P, metres; `None` chooses
    /// `1e-4·r + 4e-6·max(|P|)` (above f32 rounding of P, far below any contact gap).
    pub offset: Option<f32>,
}

impl Default for TruthSettings {
    fn default() -> Self {
        TruthSettings {
            radius: 1.0,
            rays: 256,
            seed: 0x5A0,
            stride: 1,
            offset: None,
        }
    }
}

impl TruthSettings {
    /// Checks the fields.
    pub fn validate(&self) -> Result<()> {
        if !(self.radius.is_finite() && self.radius > 0.0) {
            return Err(SceneError::Invalid(format!(
                "truth radius must be > 0, got {}",
                self.radius
            )));
        }
        if self.rays == 0 {
            return Err(SceneError::Invalid("truth rays must be >= 1, got 0".into()));
        }
        if self.stride == 0 {
            return Err(SceneError::Invalid("truth stride must be >= 1, got 0".into()));
        }
        if let Some(o) = self.offset {
            if !(o.is_finite() && o >= 0.0) {
                return Err(SceneError::Invalid(format!("truth offset must be >= 0, got {o}")));
            }
        }
        Ok(())
    }
}

/// How far a computation has come: `done` of `total` rows of the truth image.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Progress {
    /// Rows finished.
    pub done: usize,
    /// Rows in all.
    pub total: usize,
}

/// The truth image and what it was computed for.
#[derive(Debug, Clone, PartialEq)]
pub struct GroundTruth {
    /// Truth image width (columns of the grid).
    pub width: u32,
    /// Truth image height.
    pub height: u32,
    /// The stride of the grid on the frame.
    pub stride: u32,
    /// Frame width the grid was laid on.
    pub frame_width: u32,
    /// Frame height the grid was laid on.
    pub frame_height: u32,
    /// Cosine-weighted unoccluded fraction, row-major; 1 for background.
    pub visibility: Vec<f32>,
    /// Visibility with the hits weighted by kernel C's falloff `max(1 − t²/r², 0)`.
    pub weighted_visibility: Vec<f32>,
    /// True where the pixel shows a surface (compare there), false for background.
    pub mask: Vec<bool>,
    /// The settings used.
    pub settings: TruthSettings,
}

impl GroundTruth {
    /// The frame pixel that truth pixel (i, j) samples.
    pub fn frame_pixel(&self, i: u32, j: u32) -> (u32, u32) {
        frame_pixel(self.stride, i, j)
    }

    /// Picks the values of a full-frame image (e.g. SAO's visibility or a per-pixel mask,
    /// `frame_width × frame_height`, row-major) at the truth grid's pixels.
    pub fn sample_frame<T: Copy>(&self, image: &[T]) -> Result<Vec<T>> {
        let (fw, fh) = (self.frame_width as usize, self.frame_height as usize);
        if image.len() != fw * fh {
            return Err(SceneError::Invalid(format!(
                "image holds {} values, the truth's frame is {fw}x{fh}",
                image.len()
            )));
        }
        let mut out = Vec::with_capacity(self.visibility.len());
        for j in 0..self.height {
            for i in 0..self.width {
                let (x, y) = self.frame_pixel(i, j);
                out.push(image[y as usize * fw + x as usize]);
            }
        }
        Ok(out)
    }
}

fn frame_pixel(stride: u32, i: u32, j: u32) -> (u32, u32) {
    (stride * i + stride / 2, stride * j + stride / 2)
}

/// Size of the truth grid with `stride` on a `width`×`height` frame.
pub fn grid_size(width: u32, height: u32, stride: u32) -> (u32, u32) {
    let n = |len: u32| {
        let first = stride / 2;
        if len <= first {
            0
        } else {
            (len - first).div_ceil(stride)
        }
    };
    (n(width), n(height))
}

/// SplitMix64: a tiny, well-tested generator; enough for jitter, and stable forever.
#[derive(Debug, Clone)]
struct SplitMix64(u64);

impl SplitMix64 {
    fn new(seed: u64, x: u32, y: u32) -> SplitMix64 {
        let mut s = SplitMix64(seed ^ ((x as u64) << 32 | y as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
        s.next_u64();
        s
    }

    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    fn next_f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
    }
}

/// Shirley–Chiu concentric map of [0, 1)² onto the unit disk (keeps strata compact).
#[inline]
fn concentric_disk(u: f32, v: f32) -> (f32, f32) {
    let (a, b) = (2.0 * u - 1.0, 2.0 * v - 1.0);
    if a == 0.0 && b == 0.0 {
        return (0.0, 0.0);
    }
    let quarter_pi = std::f32::consts::FRAC_PI_4;
    let (r, phi) = if a * a > b * b {
        (a, quarter_pi * (b / a))
    } else {
        (b, 2.0 * quarter_pi - quarter_pi * (a / b))
    };
    (r * phi.cos(), r * phi.sin())
}

/// Orthonormal tangents of unit `n` (Duff et al., "Building an orthonormal basis, revisited").
#[inline]
fn tangents(n: Vec3) -> (Vec3, Vec3) {
    let sign = 1.0f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (
        Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
        Vec3::new(b, sign + n.y * n.y * a, -n.y),
    )
}

/// Stratified sample points in [0, 1)² for one pixel.
fn strata(n: u32, rng: &mut SplitMix64, perm: &mut Vec<u32>, out: &mut Vec<(f32, f32)>) {
    out.clear();
    let k = (n as f64).sqrt().round() as u32;
    if k * k == n {
        let inv = 1.0 / k as f32;
        for a in 0..k {
            for b in 0..k {
                out.push((
                    (a as f32 + rng.next_f32()) * inv,
                    (b as f32 + rng.next_f32()) * inv,
                ));
            }
        }
    } else {
        perm.clear();
        perm.extend(0..n);
        for i in (1..n as usize).rev() {
            let j = (rng.next_u64() % (i as u64 + 1)) as usize;
            perm.swap(i, j);
        }
        let inv = 1.0 / n as f32;
        for (i, &p) in perm.iter().enumerate() {
            out.push((
                (i as f32 + rng.next_f32()) * inv,
                (p as f32 + rng.next_f32()) * inv,
            ));
        }
    }
}

/// Obscurance at one surface point `p` with unit normal `n` (facing the open side).
/// Returns `(visibility, weighted_visibility)`. `(x, y)` picks the jitter stream.
pub fn obscurance_at_point(
    tracer: &Tracer,
    p: Vec3,
    n: Vec3,
    settings: &TruthSettings,
    x: u32,
    y: u32,
) -> (f32, f32) {
    let mut perm = Vec::new();
    let mut samples = Vec::new();
    point(tracer, p, n, settings, x, y, &mut perm, &mut samples)
}

#[allow(clippy::too_many_arguments)]
#[inline]
fn point(
    tracer: &Tracer,
    p: Vec3,
    n: Vec3,
    settings: &TruthSettings,
    x: u32,
    y: u32,
    perm: &mut Vec<u32>,
    samples: &mut Vec<(f32, f32)>,
) -> (f32, f32) {
    let r = settings.radius;
    let offset = settings
        .offset
        .unwrap_or_else(|| 1e-4 * r + 4e-6 * p.abs().max_element());
    let origin = p + n * offset;
    let (t1, t2) = tangents(n);
    let mut rng = SplitMix64::new(settings.seed, x, y);
    strata(settings.rays, &mut rng, perm, samples);
    let inv_r2 = 1.0 / (r * r);
    let (mut hits, mut weighted) = (0u32, 0.0f32);
    for &(u, v) in samples.iter() {
        let (dx, dy) = concentric_disk(u, v);
        let dz = (1.0 - dx * dx - dy * dy).max(0.0).sqrt();
        let dir = t1 * dx + t2 * dy + n * dz;
        if let Some(hit) = tracer.closest_hit(origin, dir, 0.0, r) {
            hits += 1;
            weighted += (1.0 - hit.t * hit.t * inv_r2).max(0.0);
        }
    }
    let inv_n = 1.0 / settings.rays as f32;
    (1.0 - hits as f32 * inv_n, 1.0 - weighted * inv_n)
}

/// Ground-truth obscurance of `view` on the grid `settings.stride` lays on it, in parallel
/// (rayon). `progress`, if given, is called (from worker threads) after each truth row.
///
/// ```
/// use sao_scene::ground_truth::{obscurance, TruthSettings};
/// use sao_scene::{Scene, Tracer};
/// let (scene, camera) = Scene::builtin();
/// let tracer = Tracer::new(&scene);
/// let truth = obscurance(
///     &tracer,
///     &camera.view(64, 36)?,
///     &TruthSettings { rays: 16, stride: 4, ..TruthSettings::default() },
///     None,
/// )?;
/// assert_eq!((truth.width, truth.height), (16, 9));
/// # Ok::<(), sao_scene::SceneError>(())
/// ```
pub fn obscurance(
    tracer: &Tracer,
    view: &View,
    settings: &TruthSettings,
    progress: Option<&(dyn Fn(Progress) + Sync)>,
) -> Result<GroundTruth> {
    settings.validate()?;
    let (gw, gh) = grid_size(view.width, view.height, settings.stride);
    let rays = PrimaryRays::new(view);
    let n = gw as usize * gh as usize;
    let mut visibility = vec![1.0f32; n];
    let mut weighted = vec![1.0f32; n];
    let mut mask = vec![false; n];
    let done = AtomicUsize::new(0);
    if n > 0 {
        visibility
            .par_chunks_mut(gw as usize)
            .zip(weighted.par_chunks_mut(gw as usize))
            .zip(mask.par_chunks_mut(gw as usize))
            .enumerate()
            .for_each_init(
                || (Vec::new(), Vec::new()),
                |(perm, samples), (j, ((vis, wvis), m))| {
                    for i in 0..gw as usize {
                        let (x, y) = frame_pixel(settings.stride, i as u32, j as u32);
                        let s = [x as f64 + 0.5, y as f64 + 0.5];
                        if let Some(hit) = rays.cast(tracer, s) {
                            let (v, w) = point(
                                tracer,
                                hit.world_position,
                                hit.world_normal,
                                settings,
                                x,
                                y,
                                perm,
                                samples,
                            );
                            vis[i] = v;
                            wvis[i] = w;
                            m[i] = true;
                        }
                    }
                    let d = done.fetch_add(1, Ordering::Relaxed) + 1;
                    if let Some(cb) = progress {
                        cb(Progress {
                            done: d,
                            total: gh as usize,
                        });
                    }
                },
            );
    }
    Ok(GroundTruth {
        width: gw,
        height: gh,
        stride: settings.stride,
        frame_width: view.width,
        frame_height: view.height,
        visibility,
        weighted_visibility: weighted,
        mask,
        settings: *settings,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_sizes() {
        assert_eq!(grid_size(1920, 1080, 4), (480, 270));
        assert_eq!(grid_size(480, 270, 4), (120, 67));
        assert_eq!(grid_size(7, 5, 1), (7, 5));
        assert_eq!(grid_size(1, 1, 4), (0, 0));
        assert_eq!(frame_pixel(4, 0, 0), (2, 2));
        assert_eq!(frame_pixel(1, 3, 2), (3, 2));
    }

    #[test]
    fn directions_are_unit_and_in_the_hemisphere() {
        let n = Vec3::new(0.3, -0.8, 0.2).normalize();
        let (t1, t2) = tangents(n);
        assert!(t1.dot(n).abs() < 1e-6 && t2.dot(n).abs() < 1e-6 && t1.dot(t2).abs() < 1e-6);
        let mut rng = SplitMix64::new(1, 2, 3);
        let (mut perm, mut s) = (Vec::new(), Vec::new());
        for count in [256, 37] {
            strata(count, &mut rng, &mut perm, &mut s);
            assert_eq!(s.len(), count as usize);
            // Cosine weighting: E[cos θ] = 2/3.
            let mean_cos: f32 = s
                .iter()
                .map(|&(u, v)| {
                    let (x, y) = concentric_disk(u, v);
                    assert!(x * x + y * y <= 1.0 + 1e-6);
                    (1.0 - x * x - y * y).max(0.0).sqrt()
                })
                .sum::<f32>()
                / count as f32;
            assert!((mean_cos - 2.0 / 3.0).abs() < 0.02, "{mean_cos}");
        }
    }
}
