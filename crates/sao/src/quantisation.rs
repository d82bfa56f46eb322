//! Quantised depth (issue 19): the step of a sensor's or a stereo matcher's values, and a
//! pre-pass that smooths the staircase they make of every slanted surface, within the step.
//!
//! A depth map whose values come in steps (16-bit depth, disparity rounded to ¼ or 1 pixel)
//! turns a slanted plane into flat treads and risers: SAO takes the treads' normals for the
//! surface's and the risers for occluders, and draws a dark grid over every wall.
//! [`condition_depth`] runs three passes and keeps the result within half a step of the
//! measurement (the true surface lies there):
//!
//! 1. the treads turned into ramps (`ramps`): a pixel on a run of equal values that ends in
//!    a riser of about a step on each side, one up and one down, gets the line between the
//!    two risers' midpoints, along the row and along the column (their mean where both have
//!    one), however wide the tread, up to [`RAMP_REACH`](crate::constants::RAMP_REACH);
//! 2. and 3. a line fitted along the row, then along the column, to the neighbours within
//!    [`CONDITION_RADIUS`] pixels that continue the pixel's surface, which smooths what the
//!    ramps leave (slopes steeper than a step per pixel, where the rounding is noise rather
//!    than a staircase, and ridges). Each side of the window is walked outward and ends at
//!    the first neighbour that differs from the last one kept by more than
//!    [`CONDITION_RANGE`] steps plus the surface's own change per pixel there (so that no fit
//!    crosses a real depth edge). A line rather than a mean, so that a pixel whose window is
//!    cut by an edge is not pulled toward its neighbours' depth.
//!
//! The fits' radius and range were chosen on the shared Middlebury 2014 scenes (Adirondack
//! and Motorcycle at quarter size, disparity rounded to ¼ and 1 pixel), the walk on those and
//! on rendered scenes as synthetic stereo, the ramps and their reach on Middlebury
//! (docs/QUALITY.md, "Real depth").

use bytemuck::{Pod, Zeroable};
use rayon::prelude::*;

use crate::constants::{CONDITION_RADIUS, CONDITION_RANGE};
use crate::depth::check_buffers;
use crate::error::DepthError;
use crate::isa::Isa;
use crate::kernels::fit_row_fast;

pub(crate) mod ramps;

/// How a depth map's values are quantised, which gives each pixel's depth uncertainty.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum DepthStep {
    /// Continuous values (float renders, ground truth): nothing to condition.
    #[default]
    None,
    /// Linear depth (or distance) in steps of `metres` (16-bit depth: its scale).
    Linear {
        /// The step, metres.
        metres: f32,
    },
    /// Depth from stereo disparity d in steps of `pixels`: z = f·B / (d + doffs), so a step
    /// Δd is Δz = z²·Δd / (f·B) at depth z.
    Disparity {
        /// The disparity step, pixels.
        pixels: f32,
        /// Focal length (pixels) times baseline (metres).
        focal_baseline: f32,
    },
}

impl DepthStep {
    /// The size of one step in depth at linear depth `z` (metres; 0 for continuous input):
    /// the step itself for linear depth, z²·Δd / (f·B) for disparity (with Δd / (f·B) rounded
    /// once, as every path computes it).
    pub fn uncertainty(&self, z: f32) -> f32 {
        uncertainties(self, &[z])[0]
    }

    /// Checks that the step and the focal length × baseline are > 0 and finite.
    pub fn check(&self) -> Result<(), DepthError> {
        let positive = |name: &'static str, v: f32| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(DepthError::InvalidStep { name, value: v })
            }
        };
        match *self {
            DepthStep::None => Ok(()),
            DepthStep::Linear { metres } => positive("depth step", metres),
            DepthStep::Disparity {
                pixels,
                focal_baseline,
            } => positive("disparity step", pixels).and(positive("focal length × baseline", focal_baseline)),
        }
    }
}

/// The step of quantised `values` (in their own units: raw 16-bit depth, disparity in
/// pixels), or `None` for continuous data. Non-finite and non-positive values (holes) are
/// ignored. The step is the smallest gap between the distinct values of an even sample of
/// the map ([`STEP_SAMPLE`] values), accepted only if every gap is a whole multiple of it
/// (within 1 % of it), there are at least [`MIN_DISTINCT_VALUES`] distinct values, it is at
/// least [`MIN_RELATIVE_STEP`] of the largest and every value of the map lies on the lattice
/// it makes.
pub fn detect_step(values: &[f32]) -> Option<f32> {
    let distinct: Vec<f32> = sample_distinct(values)?.into_iter().map(|v| v as f32).collect();
    let gaps: Vec<f64> = distinct.windows(2).map(|p| p[1] as f64 - p[0] as f64).collect();
    let step = gaps.iter().copied().fold(f64::INFINITY, f64::min);
    // Gaps rounded from values far above the step (16-bit depth scaled to metres) carry
    // their values' rounding: allow for it beside the 1 %.
    let largest = *distinct.last()? as f64;
    let slack = 0.01 * step + 4.0 * f32::EPSILON as f64 * largest;
    let whole = gaps.iter().all(|&g| {
        let k = (g / step).round();
        (g - k * step).abs() <= slack
    });
    // A step near the values' own f32 precision is the float format, not a quantiser
    // (16-bit data has steps ≥ 2⁻¹⁶ of its largest value).
    let coarse = step >= MIN_RELATIVE_STEP * largest;
    if !(whole && coarse) {
        return None;
    }
    // The sample found a lattice; every value must lie on it, or on one of its divisions (a
    // sample can miss every other level). Its spacing from the span of the sample, which
    // holds many steps, so that the rounding of two neighbours does not grow with the
    // distance from the origin.
    let origin = distinct[0] as f64;
    let span = largest - origin;
    let coarse_step = span / (span / step).round().max(1.0);
    (1..=16).map(|m| coarse_step / m as f64).find_map(|step| {
        let slack = 0.01 * step + 4.0 * f32::EPSILON as f64 * largest;
        let on_lattice = values.par_iter().all(|&v| {
            !(v.is_finite() && v > 0.0) || {
                let k = ((v as f64 - origin) / step).round();
                (v as f64 - origin - k * step).abs() <= slack
            }
        });
        (on_lattice && step >= MIN_RELATIVE_STEP * largest).then_some(step as f32)
    })
}

/// At most this many of a map's values are looked at to find its step (evenly spaced
/// through the map): enough to meet nearly every level of 16-bit or rounded data.
pub const STEP_SAMPLE: usize = 1 << 14;

/// The distinct measured values (positive, finite) of an even sample of `values`, sorted, or
/// `None` where there are too few to be evidence of a step ([`MIN_DISTINCT_VALUES`]).
fn sample_distinct(values: &[f32]) -> Option<Vec<f64>> {
    // An odd stride, so that the sample does not keep to every other column of an even width.
    let stride = values.len().div_ceil(STEP_SAMPLE).max(1) | 1;
    let mut sample: Vec<f64> = values
        .iter()
        .step_by(stride)
        .copied()
        .filter(|v| v.is_finite() && *v > 0.0)
        .map(f64::from)
        .collect();
    sample.sort_unstable_by(f64::total_cmp);
    sample.dedup();
    (sample.len() >= MIN_DISTINCT_VALUES).then_some(sample)
}

/// The step of `values` in inverse depth (in 1/their units), for sensors that quantise
/// disparity but store depth (Kinect v1 and other structured-light cameras: z = 1/(a·d + b)
/// for integer d), or `None`. Tried where [`detect_step`] finds no step, on the same sample
/// of the map: the reciprocals' gaps must be whole multiples k of the step within [`INVERSE_STEP_SLACK`]·k (a registered
/// depth map's step drifts a little with depth) plus what rounding the stored depth to its
/// own grid moves a reciprocal (TUM's 16-bit files hold 5000·z rounded, most values to a
/// multiple of 5: a value's grid is the largest of 1, 2, 5, 10 dividing it, in
/// integer-valued data, else its f32 precision). The step is the median of the gaps of one
/// step that rounding moves by under 5 %.
pub fn detect_inverse_step(values: &[f32]) -> Option<f32> {
    let distinct = sample_distinct(values)?;
    let integers = distinct.iter().all(|v| v.fract() == 0.0);
    // Reciprocals in ascending order, each with how far rounding may have moved it.
    let inverse: Vec<(f64, f64)> = distinct
        .iter()
        .rev()
        .map(|&v| {
            let grid = if integers {
                [10.0, 5.0, 2.0, 1.0]
                    .into_iter()
                    .find(|g| v % g == 0.0)
                    .unwrap_or(1.0)
            } else {
                0.0
            };
            let rounding = 0.5 * f64::max(grid, 4.0 * f32::EPSILON as f64 * v);
            (1.0 / v, rounding / (v * v))
        })
        .collect();
    let gaps: Vec<(f64, f64)> = inverse
        .windows(2)
        .map(|p| (p[1].0 - p[0].0, p[0].1 + p[1].1))
        .collect();
    let precise = |&&(g, e): &&(f64, f64)| e < 0.05 * g;
    let smallest = gaps
        .iter()
        .filter(precise)
        .map(|g| g.0)
        .fold(f64::INFINITY, f64::min);
    let mut single: Vec<f64> = gaps
        .iter()
        .filter(precise)
        .map(|g| g.0)
        .filter(|g| (g / smallest).round() == 1.0)
        .collect();
    if single.is_empty() {
        return None;
    }
    single.sort_unstable_by(f64::total_cmp);
    let step = single[single.len() / 2];
    let whole = gaps.iter().all(|&(g, e)| {
        let k = (g / step).round();
        k >= 1.0 && (g - k * step).abs() <= INVERSE_STEP_SLACK * k * step + e
    });
    let coarse = step >= MIN_RELATIVE_STEP * inverse.last().map_or(0.0, |p| p.0);
    (whole && coarse).then_some(step as f32)
}

/// [`ConditionUniforms::kind`] of [`DepthStep::None`].
pub const CONDITION_KIND_NONE: u32 = 0;
/// [`ConditionUniforms::kind`] of [`DepthStep::Linear`].
pub const CONDITION_KIND_LINEAR: u32 = 1;
/// [`ConditionUniforms::kind`] of [`DepthStep::Disparity`].
pub const CONDITION_KIND_DISPARITY: u32 = 2;

/// A [`DepthStep`] as a `#[repr(C)]` block a GPU can take verbatim (16 bytes): what a
/// shader running [`condition_depth`] needs besides [`CONDITION_RADIUS`] and
/// [`CONDITION_RANGE`].
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct ConditionUniforms {
    /// `CONDITION_KIND_*`.
    pub kind: u32,
    /// The step: metres ([`DepthStep::Linear`]) or disparity pixels
    /// ([`DepthStep::Disparity`]); 0 for none.
    pub step: f32,
    /// [`DepthStep::Disparity`]'s Δd / (f·B), one f32 division: the step in depth at
    /// depth z is z² times this; 0 otherwise.
    pub disparity_scale: f32,
    /// Padding to 16 bytes.
    pub _pad: u32,
}

const _: () = assert!(std::mem::size_of::<ConditionUniforms>() == 16);

impl ConditionUniforms {
    /// The block of `step`.
    pub fn new(step: &DepthStep) -> ConditionUniforms {
        let (kind, step, disparity_scale) = match *step {
            DepthStep::None => (CONDITION_KIND_NONE, 0.0, 0.0),
            DepthStep::Linear { metres } => (CONDITION_KIND_LINEAR, metres, 0.0),
            DepthStep::Disparity {
                pixels,
                focal_baseline,
            } => (
                CONDITION_KIND_DISPARITY,
                pixels,
                disparity_scale(pixels, focal_baseline),
            ),
        };
        ConditionUniforms {
            kind,
            step,
            disparity_scale,
            _pad: 0,
        }
    }
}

/// How far, as a fraction of each step, the gaps of inverse-quantised depth may stray from
/// whole steps ([`detect_inverse_step`]).
pub const INVERSE_STEP_SLACK: f64 = 0.02;

/// The smallest step, relative to the largest value, taken for quantisation (2⁻²⁰: 8 times
/// finer than 16-bit data, 8 times coarser than f32's precision).
pub const MIN_RELATIVE_STEP: f64 = 1.0 / (1u32 << 20) as f64;

/// Fewer distinct values than this are not evidence of a step (a few flat planes are not a
/// quantised map).
pub const MIN_DISTINCT_VALUES: usize = 16;

/// Smooths the staircase of quantised linear depth (metres along the view axis; 0 or NaN
/// = no measurement, left alone) within its `step` (see the module docs): `depth` is
/// `width × height`, row-major, and `out` gets the result. With [`DepthStep::None`] `out` is
/// `depth`.
pub fn condition_depth(
    depth: &[f32],
    width: usize,
    height: usize,
    step: &DepthStep,
    out: &mut [f32],
) -> Result<(), DepthError> {
    condition_depth_with(Isa::best(), depth, width, height, step, out)
}

/// [`condition_depth`] with the kernels of `isa` (every choice gives the same bits;
/// [`Isa::REFERENCE`] is the scalar oracle).
pub fn condition_depth_with(
    isa: Isa,
    depth: &[f32],
    width: usize,
    height: usize,
    step: &DepthStep,
    out: &mut [f32],
) -> Result<(), DepthError> {
    check_buffers(width, height, &[depth.len(), out.len()])?;
    step.check()?;
    condition_checked(isa, depth, width, step, &mut ConditionScratch::default(), out);
    Ok(())
}

/// The conditioning's intermediate images, which a context keeps between frames (grown as
/// needed on the first frame, so that later frames allocate nothing).
#[derive(Debug, Clone, Default)]
pub(crate) struct ConditionScratch {
    /// The row fit's result; the treads' column estimates before it (strip by strip of
    /// [`ramps::LANES`] columns, so a little longer than the image where its width is no
    /// multiple of that).
    along_rows: Vec<f32>,
    /// The treads' sweeps' own images, one set per worker.
    sweeps: ramps::Sweeps,
}

impl ConditionScratch {
    /// The bytes the images hold.
    pub(crate) fn bytes(&self) -> usize {
        4 * self.along_rows.capacity() + self.sweeps.bytes()
    }
}

/// [`condition_depth_with`] on checked sizes and step: the treads turned into ramps
/// ([`ramps`]) in `out`, then the row fit from there into the scratch, and the column fit
/// back into `out`, clamped to the measurements.
pub(crate) fn condition_checked(
    isa: Isa,
    depth: &[f32],
    width: usize,
    step: &DepthStep,
    scratch: &mut ConditionScratch,
    out: &mut [f32],
) {
    if *step == DepthStep::None {
        out.copy_from_slice(depth);
        return;
    }
    let ConditionScratch { along_rows, sweeps } = scratch;
    let height = depth.len() / width;
    along_rows.resize(width.div_ceil(ramps::LANES) * ramps::LANES * height, 0.0);
    if isa == Isa::REFERENCE {
        out.par_chunks_mut(width).enumerate().for_each(|(y, row)| {
            for (x, o) in row.iter_mut().enumerate() {
                *o = ramps::ramp_pixel(depth, width, (x, y), step);
            }
        });
    } else {
        let columns = bytemuck::cast_slice_mut(&mut along_rows[..]);
        ramps::ramps_fast(isa, depth, width, step, columns, sweeps, out);
    }
    let along_rows = &mut along_rows[..depth.len()];
    fit_rows(isa, out, width, step, along_rows, None);
    fit_rows(isa, along_rows, width, step, out, Some(depth));
}

/// One separable pass of the fit, rows in parallel: along the rows, or along the columns and
/// then clamped to the measurements `depth` (the last pass; in its row loop rather than one
/// more pass over the image, where it cost a quarter of the conditioning).
fn fit_rows(isa: Isa, src: &[f32], width: usize, step: &DepthStep, out: &mut [f32], depth: Option<&[f32]>) {
    out.par_chunks_mut(width).enumerate().for_each(|(y, row)| {
        let measurements = depth.map(|d| &d[y * width..(y + 1) * width]);
        if isa == Isa::REFERENCE {
            for (x, o) in row.iter_mut().enumerate() {
                *o = fit_pixel_within(src, width, (x, y), step, measurements);
            }
        } else {
            fit_row_fast(isa, src, width, y, step, row, measurements);
        }
    });
}

/// `v` clamped to within half a step of the measurements `z` (the surface lies there), per
/// lane; left alone where `z` is no measurement. The reference runs one lane, the kernels
/// sixteen.
#[inline(always)]
pub(crate) fn within_step<const L: usize>(step: &DepthStep, v: &mut [f32; L], z: &[f32; L]) {
    let u = uncertainties(step, z);
    for l in 0..L {
        let half = 0.5 * u[l];
        // `v` is finite (a fit through its own centre), so this is `clamp` without its
        // assertion, which kept the loop from vectorising.
        let clamped = v[l].max(z[l] - half).min(z[l] + half);
        v[l] = if measured(z[l]) { clamped } else { v[l] };
    }
}

/// [`DepthStep::uncertainty`] of each lane's depth, the step's kind matched once for all
/// lanes so that the loop vectorises.
#[inline(always)]
pub(crate) fn uncertainties<const L: usize>(step: &DepthStep, z: &[f32; L]) -> [f32; L] {
    let mut u = [0.0; L];
    match *step {
        DepthStep::None => {}
        DepthStep::Linear { metres } => u = [metres; L],
        DepthStep::Disparity {
            pixels,
            focal_baseline,
        } => {
            // Δd / (f·B) rounded once ([`disparity_scale`]): no division per pixel here or
            // on the GPU, whose divisions need not round as the CPU's do.
            let k = disparity_scale(pixels, focal_baseline);
            for l in 0..L {
                u[l] = z[l] * z[l] * k;
            }
        }
    }
    u
}

/// A disparity step's depth uncertainty per z², Δd / (f·B), as every path takes it: one f32
/// division, so that z²·Δd / (f·B) costs each pixel two multiplications and no division.
#[inline(always)]
pub(crate) fn disparity_scale(pixels: f32, focal_baseline: f32) -> f32 {
    pixels / focal_baseline
}

/// A depth that is a measurement: positive, non-zero and finite (not NaN).
#[inline(always)]
pub(crate) fn measured(z: f32) -> bool {
    // Positive finite (non-zero) floats are the bit patterns 1 ..= 0x7f7f_ffff: one integer
    // comparison, where two float comparisons and their `&` cost the lane loops a quarter
    // of their instructions in mask conversions.
    z.to_bits().wrapping_sub(1) < 0x7f7f_ffff
}

/// [`CONDITION_RANGE`] steps at the centres' depths `c`: the part of a fit's slack that does
/// not depend on the slope ([`fit_lanes`]).
#[inline(always)]
pub(crate) fn fit_limits<const L: usize>(step: &DepthStep, c: &[f32; L]) -> [f32; L] {
    let mut limits = uncertainties(step, c);
    for limit in &mut limits {
        *limit *= CONDITION_RANGE;
    }
    limits
}

/// The sums of L line fits, one per lane: Σ1, Σd, Σd², Σ(v − c), Σ(v − c)·d over the kept
/// neighbours. The scalar reference runs one lane, the kernels sixteen; lane arrays rather
/// than a struct per fit, so that each sum is a vector there.
pub(crate) struct LineFits<const L: usize> {
    n: [f32; L],
    sd: [f32; L],
    sdd: [f32; L],
    sv: [f32; L],
    svd: [f32; L],
}

impl<const L: usize> LineFits<L> {
    /// The sums of the centres alone: a measured centre is always kept and adds 1 to Σ1 and
    /// exactly 0 to the others (d = 0, v − c = +0, and no sum here is ever −0), so the
    /// passes start from it and skip offset 0. (A centre that is no measurement is returned
    /// as it is, whatever its sums.)
    pub(crate) fn new() -> LineFits<L> {
        LineFits {
            n: [1.0; L],
            sd: [0.0; L],
            sdd: [0.0; L],
            sv: [0.0; L],
            svd: [0.0; L],
        }
    }

    /// The neighbours `v` at offset `d` of centres `c`, on one side's outward walk: each lane
    /// keeps `v` if it is measured and lies within `slack` of `prev`, the last neighbour kept
    /// on that side (the centre at first); the first that does not ends that lane's walk. A
    /// kept one adds 1, d, d², …; a dropped one 0, branch-free (NaN and ∞ fail one of the
    /// tests). Returns the walk's next `prev`: `v` where kept, NaN where the walk has ended
    /// (no difference from NaN is within any slack).
    #[inline(always)]
    pub(crate) fn add_chained(
        &mut self,
        v: &[f32; L],
        c: &[f32; L],
        prev: &[f32; L],
        slack: &[f32; L],
        d: f32,
    ) -> [f32; L] {
        // A fresh array written whole: a select into the caller's own array became masked
        // stores, and the next offset's loads waited on them.
        let mut next = [0.0; L];
        for l in 0..L {
            let keep = measured(v[l]) & ((v[l] - prev[l]).abs() <= slack[l]);
            next[l] = if keep { v[l] } else { f32::NAN };
            let k = if keep { 1.0 } else { 0.0 };
            let dv = if keep { v[l] - c[l] } else { 0.0 };
            self.n[l] += k;
            self.sd[l] += k * d;
            self.sdd[l] += k * (d * d);
            self.sv[l] += dv;
            self.svd[l] += dv * d;
        }
        next
    }

    /// The fitted lines' values at their centres `c`; a mean where the kept neighbours do
    /// not span a line; `c` itself where it is no measurement (both candidates, then
    /// selects).
    #[inline(always)]
    pub(crate) fn values(&self, c: &[f32; L]) -> [f32; L] {
        // A plain lane loop: `array::from_fn`'s closure was not always inlined into the
        // kernels, and then nothing vectorised.
        let mut v = [0.0; L];
        for l in 0..L {
            let det = self.n[l] * self.sdd[l] - self.sd[l] * self.sd[l];
            let line = (self.sv[l] * self.sdd[l] - self.sd[l] * self.svd[l]) / det;
            let mean = self.sv[l] / self.n[l];
            let at_centre = if det > 0.5 { line } else { mean };
            v[l] = if measured(c[l]) { c[l] + at_centre } else { c[l] };
        }
        v
    }
}

/// |v − c| per lane where `v` (the neighbours at one offset) is a measurement, +∞ where it
/// is not or `v` is off the image (`None`).
#[inline(always)]
fn nearest_differences<const L: usize>(v: Option<&[f32; L]>, c: &[f32; L]) -> [f32; L] {
    let mut g = [f32::INFINITY; L];
    if let Some(v) = v {
        for l in 0..L {
            let diff = (v[l] - c[l]).abs();
            g[l] = if measured(v[l]) { diff } else { f32::INFINITY };
        }
    }
    g
}

/// The line fits of L centres `c` to their neighbours `at(d)` (the run of pixels at offset
/// d along the pass, `None` off the image) within [`CONDITION_RADIUS`], at the centres. Each
/// side is walked outward and stops at the first neighbour that is no measurement or
/// differs from the last one kept by more than the slack: [`CONDITION_RANGE`] steps plus
/// the surface's own change per pixel there (the smaller of the two nearest neighbours'
/// differences from the centre), so that a slope steeper than a step per pixel, whose
/// rounding is noise rather than a staircase, is still fitted, and a real depth edge (a
/// jump well beyond the slope) still ends the fit. Left side first, then right, each from
/// the centre out.
#[inline(always)]
pub(crate) fn fit_lanes<'a, const L: usize>(
    step: &DepthStep,
    c: &[f32; L],
    at: impl Fn(isize) -> Option<&'a [f32; L]>,
) -> [f32; L] {
    let limit = fit_limits(step, c);
    let (left, right) = (nearest_differences(at(-1), c), nearest_differences(at(1), c));
    let mut slack = [0.0; L];
    for l in 0..L {
        let g = left[l].min(right[l]);
        slack[l] = limit[l] + if g < f32::INFINITY { g } else { 0.0 };
    }
    let mut fit = LineFits::<L>::new();
    for side in [-1isize, 1] {
        let mut prev = *c;
        for k in 1..=CONDITION_RADIUS as isize {
            let d = side * k;
            let Some(v) = at(d) else { break };
            prev = fit.add_chained(v, c, &prev, &slack, d as f32);
        }
    }
    fit.values(c)
}

/// [`fit_pixel`] of a pass: along the row, or with the row's `measurements` along the column
/// and clamped to within half a step of the pixel's.
#[inline(always)]
pub(crate) fn fit_pixel_within(
    src: &[f32],
    width: usize,
    (x, y): (usize, usize),
    step: &DepthStep,
    measurements: Option<&[f32]>,
) -> f32 {
    let mut v = [fit_pixel(src, width, (x, y), measurements.is_some(), step)];
    if let Some(m) = measurements {
        within_step(step, &mut v, &[m[x]]);
    }
    v[0]
}

/// The scalar reference of one pixel of a pass: the line fitted to the neighbours of `src`
/// along the row (or the column) within [`CONDITION_RADIUS`], at the pixel.
pub(crate) fn fit_pixel(
    src: &[f32],
    width: usize,
    (x, y): (usize, usize),
    column: bool,
    step: &DepthStep,
) -> f32 {
    let height = src.len() / width;
    let c = [src[y * width + x]];
    fit_lanes(step, &c, |d| {
        let (xx, yy) = if column {
            (x as isize, y as isize + d)
        } else {
            (x as isize + d, y as isize)
        };
        if xx < 0 || yy < 0 || xx >= width as isize || yy >= height as isize {
            return None;
        }
        Some(<&[f32; 1]>::try_from(&src[yy as usize * width + xx as usize..][..1]).unwrap())
    })[0]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_are_found_and_continuous_data_has_none() {
        let quarter: Vec<f32> = (0..1000).map(|i| 10.0 + 0.25 * ((i * 7) % 97) as f32).collect();
        assert_eq!(detect_step(&quarter), Some(0.25));
        // 16-bit depth scaled to metres (TUM: value / 5000).
        let scaled: Vec<f32> = (0..1000)
            .map(|i| (4000 + (i * 13) % 900) as f32 / 5000.0)
            .collect();
        let s = detect_step(&scaled).unwrap();
        assert!((s - 1.0 / 5000.0).abs() < 1e-7, "{s}");
        let float: Vec<f32> = (0..1000).map(|i| 10.0 + (i as f32 * 0.618).sin() * 3.0).collect();
        assert_eq!(detect_step(&float), None);
        // A large map is sampled, then checked whole: values off the sample's lattice, even
        // only between the samples, mean no step.
        let n = 4 * STEP_SAMPLE;
        let mut big: Vec<f32> = (0..n).map(|i| 1000.0 + (i % 700) as f32).collect();
        assert_eq!(detect_step(&big), Some(1.0));
        big[1] += 0.37;
        assert_eq!(detect_step(&big), None);
        let continuous: Vec<f32> = (0..n).map(|i| 1.0 + (i as f32 * 0.618).sin().abs()).collect();
        assert_eq!(detect_step(&continuous), None);
        assert_eq!(detect_inverse_step(&continuous), None);
        // Holes are ignored; too few distinct values are no evidence.
        assert_eq!(detect_step(&[0.0, f32::NAN, 1.0, 2.0, 3.0]), None);
    }

    /// 64×8 pixels: a ramp of `slope` metres per pixel from 2 m on the left half, a wall
    /// 1 m away on the right; the truth, and its conditioning after rounding to 1 cm (the
    /// rounded depth beside it).
    fn ramp_and_wall(slope: f32) -> (usize, Vec<f32>, Vec<f32>, Vec<f32>) {
        let (w, h) = (64usize, 8usize);
        let truth: Vec<f32> = (0..w * h)
            .map(|i| {
                let x = i % w;
                if x < w / 2 {
                    2.0 + slope * x as f32
                } else {
                    1.0
                }
            })
            .collect();
        let quantised: Vec<f32> = truth.iter().map(|z| (z / 0.01).round() * 0.01).collect();
        let mut out = vec![0.0; w * h];
        condition_depth(&quantised, w, h, &DepthStep::Linear { metres: 0.01 }, &mut out).unwrap();
        (w, truth, quantised, out)
    }

    #[test]
    fn a_quantised_ramp_comes_back_to_the_ramp_and_an_edge_stays() {
        // 3 mm per pixel in 1 cm steps: a staircase of treads about three pixels wide.
        let (w, truth, quantised, out) = ramp_and_wall(0.003);
        let err = |v: &[f32]| {
            let xs = CONDITION_RADIUS..w / 2 - CONDITION_RADIUS;
            xs.map(|x| (v[x] - truth[x]).abs()).fold(0.0f32, f32::max)
        };
        assert!(err(&quantised) > 0.004);
        assert!(err(&out) < 0.0015, "{} after", err(&out));
        // Within half a step of the measurement everywhere; the wall is untouched.
        assert!(out
            .iter()
            .zip(&quantised)
            .all(|(o, q)| (o - q).abs() <= 0.005 + 1e-6));
        assert!((w / 2..w).all(|x| out[x] == 1.0));
    }

    #[test]
    fn a_slope_steeper_than_a_step_per_pixel_is_smoothed_and_an_edge_stays() {
        // 0.0237 m per pixel in 1 cm steps: each pixel is 2–3 steps from the next, so the
        // rounding is noise, not a staircase, and a range test against the centre alone
        // (|v − c| ≤ 1.5 steps) would keep no neighbour.
        let (w, truth, quantised, out) = ramp_and_wall(0.0237);
        let rms = |v: &[f32]| {
            let xs = CONDITION_RADIUS..w / 2 - CONDITION_RADIUS;
            let n = xs.len() as f32;
            (xs.map(|x| (v[x] - truth[x]).powi(2)).sum::<f32>() / n).sqrt()
        };
        assert!(
            rms(&out) < 0.4 * rms(&quantised),
            "{} → {}",
            rms(&quantised),
            rms(&out)
        );
        assert!((w / 2..w).all(|x| out[x] == 1.0), "the wall is untouched");
    }

    #[test]
    fn treads_wider_than_the_fits_come_back_to_their_ramp_and_a_ridge_stays() {
        // 0.7 mm per pixel in 1 cm steps: treads about 14 px wide, far beyond the fits'
        // window, rising to a ridge at x = 160 and falling again.
        let (w, h) = (240usize, 6usize);
        let truth: Vec<f32> = (0..w * h)
            .map(|i| {
                let x = (i % w) as f32;
                2.0 + 0.0007 * x.min(320.0 - x)
            })
            .collect();
        let quantised: Vec<f32> = truth.iter().map(|z| (z / 0.01).round() * 0.01).collect();
        let mut out = vec![0.0; w * h];
        condition_depth(&quantised, w, h, &DepthStep::Linear { metres: 0.01 }, &mut out).unwrap();
        let err = |v: &[f32]| (30..130).map(|x| (v[x] - truth[x]).abs()).fold(0.0f32, f32::max);
        // Between the first riser and the ridge: the ramp, to within half a pixel's slope.
        assert!(err(&quantised) > 0.004);
        assert!(err(&out) < 0.0005, "{} after", err(&out));
        // The ridge's tread, whose risers both go down, is no slope: left to the fits, and
        // everything stays within half a step of its measurement.
        assert!(out
            .iter()
            .zip(&quantised)
            .all(|(o, q)| (o - q).abs() <= 0.005 + 1e-6));
    }

    #[test]
    fn continuous_input_and_holes_pass_through_and_bad_steps_are_errors() {
        let depth = vec![1.0, 0.0, f32::NAN, 2.0];
        let mut out = vec![9.0; 4];
        condition_depth(&depth, 2, 2, &DepthStep::None, &mut out).unwrap();
        assert!(out[0] == 1.0 && out[1] == 0.0 && out[2].is_nan() && out[3] == 2.0);
        condition_depth(&depth, 2, 2, &DepthStep::Linear { metres: 0.5 }, &mut out).unwrap();
        assert!(out[1] == 0.0 && out[2].is_nan());
        for bad in [
            DepthStep::Linear { metres: 0.0 },
            DepthStep::Disparity {
                pixels: f32::NAN,
                focal_baseline: 1.0,
            },
        ] {
            assert!(matches!(
                condition_depth(&depth, 2, 2, &bad, &mut out),
                Err(DepthError::InvalidStep { .. })
            ));
        }
        assert!(matches!(
            condition_depth(&depth, 3, 2, &DepthStep::None, &mut out),
            Err(DepthError::LengthMismatch { .. })
        ));
    }
}
