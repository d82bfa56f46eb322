//! The horizon estimator of the `accurate` preset, one pixel at a time: the same spiral taps,
//! turned into cosine-weighted visibility by the horizon integral of GTAO (Jimenez et al.
//! 2016) instead of SAO's sum of falloff terms.
//!
//! With `s = 2·S·K` taps and `τ = K` turns, tap i of the spiral lies at angle
//! `π(i + ½)/S` (+ the pixel's rotation): the spiral is a star of 2S arms, arm `a = i mod 2S`
//! holding K taps at growing radii, and arms `j` and `j + S` (j < S) are the two sides of
//! slice j, the plane through the eye and the screen line of arm j. Per arm, the highest
//! horizon (the largest cosine between a tap vector and the view vector V) among taps inside
//! the radius, faded toward the tangent plane by a linear falloff of |v|; per slice, the
//! closed-form cosine-weighted integral between its two horizons, weighted by the length of
//! the normal projected onto the slice. The visibility is the slices' integral over their
//! unoccluded integral (a ratio: a plane is unoccluded on every pixel, whatever its slices).
//!
//! Every function here is written in the operations, and the order, that the SIMD kernels
//! repeat lane-wise, so that all paths agree to the bit.

// `max(0).min(1)`, not `clamp`: it maps NaN to 0 as the SIMD max does, where clamp keeps NaN.
#![allow(clippy::manual_clamp)]
// Slices index their frames and both of their arms' horizons in step.
#![allow(clippy::needless_range_loop)]

use crate::constants::{ACOS_COEFFICIENTS, MAX_SLICES};
use crate::pixel::obscurance::{spiral_tap_vector, tap_dots, Disk, SpiralTap};
use crate::pixel::pyramid::ZPyramid;
use crate::uniforms::SaoUniforms;

/// Most arms of the star (two per slice).
pub(crate) const MAX_ARMS: usize = 2 * MAX_SLICES as usize;

/// acos(x) for x in [−1, 1] to within 7e-5 rad (Abramowitz and Stegun 4.4.45): a cubic in
/// |x| times √(1 − |x|), mirrored for x < 0. A polynomial, not libm, so every path agrees.
#[inline(always)]
pub(crate) fn acos_poly(x: f32) -> f32 {
    let [a0, a1, a2, a3] = ACOS_COEFFICIENTS;
    let ax = x.abs();
    let p = ax.mul_add(ax.mul_add(ax.mul_add(a3, a2), a1), a0);
    let r = (1.0 - ax).max(0.0).sqrt() * p;
    if x < 0.0 {
        std::f32::consts::PI - r
    } else {
        r
    }
}

/// The unit vector from the pixel's position `c` toward the eye (orthographic: +z).
#[inline(always)]
pub(crate) fn view_vector(u: &SaoUniforms, c: [f32; 3]) -> [f32; 3] {
    if u.is_orthographic() {
        return [0.0, 0.0, 1.0];
    }
    let inv = -1.0 / c[0].mul_add(c[0], c[1].mul_add(c[1], c[2] * c[2])).sqrt();
    [c[0] * inv, c[1] * inv, c[2] * inv]
}

/// Unit screen direction (x right, y down) of arm `a`, before the pixel's rotation: its
/// first tap's offset over its radius.
#[inline(always)]
pub(crate) fn arm_direction(taps: &[SpiralTap], a: usize) -> (f32, f32) {
    let t = taps[a];
    (t.x / t.alpha, t.y / t.alpha)
}

/// A slice's frame: the length of the normal projected onto it and its inverse square, and
/// cos γ, sin γ of the projected normal's signed angle from V (positive toward the slice's
/// first arm).
#[derive(Debug, Clone, Copy)]
pub(crate) struct SliceFrame {
    pub len: f32,
    pub inv_len_sq: f32,
    pub cos: f32,
    pub sin: f32,
}

/// The frame of the slice whose first arm points along screen direction (dx, dy), already
/// rotated, at a pixel with normal `n` and view vector `view`.
///
/// The slice plane holds V and the screen line's direction in view space, `d = (dx·p0,
/// dy·p1, 0)` (negated for a perspective camera, where the screen's x and y grow against
/// view x and y over z = −1); its axis is `a = cross(d, V)`, and the normal projected onto it
/// `n − a·(n·a)/(a·a)`.
#[inline(always)]
pub(crate) fn slice_frame(u: &SaoUniforms, n: [f32; 3], view: [f32; 3], (dx, dy): (f32, f32)) -> SliceFrame {
    let sign = if u.is_orthographic() { 1.0 } else { -1.0 };
    let d = [dx * u.proj_info[0] * sign, dy * u.proj_info[1] * sign];
    // a = cross((d0, d1, 0), V)
    let ax = d[1] * view[2];
    let ay = -(d[0] * view[2]);
    let az = d[0] * view[1] - d[1] * view[0];
    let aa = ax.mul_add(ax, ay.mul_add(ay, az * az));
    let k = n[0].mul_add(ax, n[1].mul_add(ay, n[2] * az)) / aa;
    let p = [n[0] - ax * k, n[1] - ay * k, n[2] - az * k];
    let len_sq = p[0].mul_add(p[0], p[1].mul_add(p[1], p[2] * p[2]));
    let len = len_sq.sqrt();
    let inv_len_sq = 1.0 / len_sq;
    let inv_len = len * inv_len_sq;
    let pv = p[0].mul_add(view[0], p[1].mul_add(view[1], p[2] * view[2]));
    let cos = if len > 0.0 {
        (pv * inv_len).max(0.0).min(1.0)
    } else {
        1.0
    };
    // The side of the projected normal: its component along d orthogonalised against V.
    let dv = d[0].mul_add(view[0], d[1] * view[1]);
    let side = d[0].mul_add(p[0], d[1] * p[1]) - dv * pv;
    let s = (1.0 - cos * cos).max(0.0).sqrt();
    SliceFrame {
        len,
        inv_len_sq,
        cos,
        sin: if side < 0.0 { -s } else { s },
    }
}

/// A tap's horizon candidate from `vv = v·v` and `vn_b = v·n − β`: the square of the sine
/// of its elevation above the tangent plane less the bias, with its sign,
/// `(v·n − β)·|v·n − β|/v·v`, times the square of the falloff
/// `w = clamp(fade_add − v·v·fade_mul, 0, 1)` (1 within `horizon_falloff·r`, 0 from r on).
/// Squares, so that a tap costs one division and no square root: the maximum of the squares
/// is the square of the maximum, whose root [`slice_integrals`] takes once per arm.
/// Elevation, not the angle from V: a tap off its arm's exact direction (offsets are whole
/// pixels) still reads 0 on a plane. The bias hides taps that land on the pixel itself, whose
/// v is rounding noise (NaN for v = 0, which [`raise`] skips), and depth quantisation.
#[inline(always)]
pub(crate) fn horizon_candidate(u: &SaoUniforms, vv: f32, vn_b: f32) -> f32 {
    let w = vv
        .mul_add(u.horizon_neg_fade_mul, u.horizon_fade_add)
        .max(0.0)
        .min(1.0);
    (w * w) * ((vn_b * vn_b.abs()) / vv)
}

/// `max(candidate, horizon)` as the SIMD max computes it: the candidate where it is
/// greater, else the horizon (so a NaN candidate leaves the horizon).
#[inline(always)]
pub(crate) fn raise(horizon: f32, candidate: f32) -> f32 {
    if candidate > horizon {
        candidate
    } else {
        horizon
    }
}

/// One side's cosine-weighted arc `(cos γ + 2h·sin γ − cos(2h − γ))/4` for the horizon
/// angle h = γ ± A, given A and `cos(2h − γ) = cos(γ ± 2A)`.
#[inline(always)]
fn arc(f: SliceFrame, h: f32, cos_2h_g: f32) -> f32 {
    ((2.0 * h).mul_add(f.sin, f.cos) - cos_2h_g) * 0.25
}

/// A slice's (visible, unoccluded) integrals from its arms' highest squared elevation sines
/// (`first` toward the slice's first arm; ≥ 0). Within the slice, elevation above the
/// tangent line is the tap's sine s over |projected n|, and the horizon angle from V is
/// γ + A on the first side, γ − A on the second, A = acos s. All from q = s²:
/// cos 2A = 2q − 1, sin 2A = 2√(q(1 − q)) and A = ½·acos(2q − 1).
#[inline(always)]
pub(crate) fn slice_integrals(f: SliceFrame, first: f32, second: f32) -> (f32, f32) {
    let q1 = (first * f.inv_len_sq).min(1.0);
    let q0 = (second * f.inv_len_sq).min(1.0);
    let (c1, c0) = (q1.mul_add(2.0, -1.0), q0.mul_add(2.0, -1.0));
    let (a1, a0) = (0.5 * acos_poly(c1), 0.5 * acos_poly(c0));
    let gamma = if f.sin < 0.0 {
        -acos_poly(f.cos)
    } else {
        acos_poly(f.cos)
    };
    let t1 = 2.0 * (q1 * (1.0 - q1)).max(0.0).sqrt();
    let t0 = 2.0 * (q0 * (1.0 - q0)).max(0.0).sqrt();
    let cos_first = f.cos.mul_add(c1, -(f.sin * t1));
    let cos_second = f.cos.mul_add(c0, f.sin * t0);
    let visible = f.len * (arc(f, gamma - a0, cos_second) + arc(f, gamma + a1, cos_first));
    let open = f.len * gamma.mul_add(f.sin, f.cos);
    (visible, open)
}

/// The pixel's visibility from the slices' summed integrals, scaled by the intensity:
/// `clamp(1 − I·(1 − visible/open), 0, 1)`, 1 where nothing is open.
#[inline(always)]
pub(crate) fn visibility_from(u: &SaoUniforms, visible: f32, open: f32) -> f32 {
    let ratio = if open > 0.0 { visible / open } else { 1.0 };
    (1.0 - ratio).mul_add(-u.obscurance_scale, 1.0).max(0.0).min(1.0)
}

/// The reference visibility of pixel (x, y) at `c` with normal `n`, rotation (cos φ, sin φ)
/// and spiral `disk` on the pyramid `zs`: slices' frames, the taps' horizons per arm, the
/// slices' integrals summed in slice order. (The taps' vectors come from
/// [`spiral_tap_vector`] called here rather than from a closure, which did not inline into
/// the fast path's tails.)
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn pixel_visibility(
    u: &SaoUniforms,
    taps: &[SpiralTap],
    zs: &ZPyramid,
    (x, y): (i32, i32),
    disk: &Disk,
    c: [f32; 3],
    n: [f32; 3],
    (cos_phi, sin_phi): (f32, f32),
) -> f32 {
    let view = view_vector(u, c);
    let arms = u.arms as usize;
    let slices = arms / 2;
    let mut frames = [SliceFrame {
        len: 1.0,
        inv_len_sq: 1.0,
        cos: 1.0,
        sin: 0.0,
    }; MAX_SLICES as usize];
    for j in 0..slices {
        let (dx, dy) = arm_direction(taps, j);
        let d = (dx * cos_phi - dy * sin_phi, dy * cos_phi + dx * sin_phi);
        frames[j] = slice_frame(u, n, view, d);
    }
    let mut horizon = [0.0f32; MAX_ARMS];
    for (i, t) in taps.iter().enumerate() {
        let a = i % arms;
        let (vv, vn_b) = tap_dots(u, spiral_tap_vector(u, zs, (x, y), disk, c, t), n);
        horizon[a] = raise(horizon[a], horizon_candidate(u, vv, vn_b));
    }
    let (mut visible, mut open) = (0.0f32, 0.0f32);
    for j in 0..slices {
        let (v, o) = slice_integrals(frames[j], horizon[j], horizon[j + slices]);
        visible += v;
        open += o;
    }
    visibility_from(u, visible, open)
}
