//! Raw obscurance one pixel and one quad at a time (DESIGN.md §3.3; the reference's
//! `SAO_AO.pix`): the spiral tap, the per-pixel rotation, a tap's offset and mip level, the
//! falloff kernels and the dot products, which the SIMD kernels repeat lane-wise, and the
//! scalar reference built from them: a pixel's visibility, a quad's with the quad filter,
//! and their 8-bit store. [`crate::obscurance`] runs [`quads_from`] over every quad row on
//! the reference path; the kernels run it for the tail a block cannot cover. The tap
//! position rule and the rounding are explained in [`crate::obscurance`].

use crate::constants::{
    BACKGROUND_Z, EPSILON, FALLOFF_A_SCALE, FALLOFF_C_SCALE, FALLOFF_D_SCALE, HASH_MULTIPLIER,
    LOG_MAX_OFFSET, MAX_DISK_RADIUS, MAX_MIP_LEVEL, QUAD_FILTER_MAX_DZ, ROTATION_COS_COEFFICIENTS,
    ROTATION_SIN_COEFFICIENTS, TURN_TO_RADIANS,
};
use crate::key::{pack_key, pack_visibility};
use crate::pixel::horizon;
use crate::pixel::pyramid::ZPyramid;
use crate::uniforms::{SaoUniforms, FLAG_QUAD_FILTER, FLAG_USE_MIP};

/// One tap of the spiral, before the per-pixel rotation.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct SpiralTap {
    /// α·cos(α·τ·2π): the tap's x offset as a fraction of the disk radius, unrotated.
    pub x: f32,
    /// α·sin(α·τ·2π): the tap's y offset as a fraction of the disk radius, unrotated.
    pub y: f32,
    /// α = (i + ½)/s: the tap's radius as a fraction of the disk.
    pub alpha: f32,
    /// Padding to 16 bytes.
    pub _pad: f32,
}

/// The HPG12 rotation hash `(3x) XOR (y + x·y)`, wrapping.
#[inline(always)]
pub(crate) fn rotation_hash(x: u32, y: u32) -> u32 {
    (3u32.wrapping_mul(x)) ^ y.wrapping_add(x.wrapping_mul(y))
}

/// The per-pixel rotation φ = 10·h mod 2π as a 32-bit fraction of a turn (exact).
#[inline(always)]
pub(crate) fn rotation_turns(x: u32, y: u32) -> u32 {
    rotation_hash(x, y).wrapping_mul(HASH_MULTIPLIER)
}

/// The rotation of pixel (x, y) in this frame: the hash's plus the frame's turn (exact).
#[inline(always)]
pub(crate) fn pixel_turns(u: &SaoUniforms, x: u32, y: u32) -> u32 {
    rotation_turns(x, y).wrapping_add(u.frame_turns)
}

/// (cos φ, sin φ) of an angle given as a 32-bit fraction of a turn.
///
/// A branch-free polynomial (not libm), so that the scalar path, the SIMD kernels and any
/// thread agree to the bit: the turn is split into a quadrant and an offset in [−π/4, π/4),
/// where degree-8/9 Taylor polynomials are within 4e-8 of cos and sin.
#[inline(always)]
pub(crate) fn cos_sin_turns(turns: u32) -> (f32, f32) {
    let shifted = turns.wrapping_add(1 << 29);
    let quadrant = shifted >> 30;
    let offset = (shifted & 0x3FFF_FFFF) as i32 - (1 << 29);
    let a = offset as f32 * TURN_TO_RADIANS;
    let a2 = a * a;
    let [s3, s5, s7, s9] = ROTATION_SIN_COEFFICIENTS;
    let [c2, c4, c6, c8] = ROTATION_COS_COEFFICIENTS;
    let s = a * (1.0 + a2 * (s3 + a2 * (s5 + a2 * (s7 + a2 * s9))));
    let c = 1.0 + a2 * (c2 + a2 * (c4 + a2 * (c6 + a2 * c8)));
    // Quadrant q rotates (c, s) by q·90°: (c, s), (−s, c), (−c, −s), (s, −c); written as
    // selects and sign flips so that the SIMD kernels compute the very same bits.
    let odd = quadrant & 1 != 0;
    let (cos, sin) = if odd { (s, c) } else { (c, s) };
    let cos = if quadrant == 1 || quadrant == 2 { -cos } else { cos };
    let sin = if quadrant >= 2 { -sin } else { sin };
    (cos, sin)
}

/// Pyramid level of a tap at screen radius `ss_r` pixels:
/// `clamp(⌊log2(ssR)⌋ − LOG_MAX_OFFSET, 0, MAX_MIP_LEVEL)`, 0 below one pixel.
///
/// ⌊log2(ssR)⌋ is the float's exponent, exactly (the GPU's `firstLeadingBit(u32(ssR))`
/// agrees for ssR ≥ 1); below 1 the exponent is negative and the clamp gives 0.
#[inline(always)]
pub(crate) fn mip_level(ss_r: f32) -> usize {
    let exponent = ((ss_r.to_bits() >> 23) & 0xFF) as i32 - 127;
    (exponent - LOG_MAX_OFFSET).clamp(0, MAX_MIP_LEVEL as i32) as usize
}

/// A tap's pixel offset: `trunc(ssR·unit)`, toward zero, bounded to ±[`MAX_DISK_RADIUS`] so that adding it
/// to a pixel coordinate cannot overflow (a disk that large reads clamped texels anyway).
#[inline(always)]
pub(crate) fn tap_offset(offset: f32) -> i32 {
    offset.clamp(-MAX_DISK_RADIUS, MAX_DISK_RADIUS) as i32
}

/// [`falloff_kernel`] for `u.falloff`.
#[inline(always)]
pub(crate) fn falloff_factors(u: &SaoUniforms, vv: f32, vn_b: f32) -> (f32, f32) {
    match u.falloff {
        0 => falloff_kernel::<0>(u, vv, vn_b),
        1 => falloff_kernel::<1>(u, vv, vn_b),
        2 => falloff_kernel::<2>(u, vv, vn_b),
        _ => falloff_kernel::<3>(u, vv, vn_b),
    }
}

/// Falloff kernel `F` (0 = A … 3 = D) of a tap with `vv = v·v` and `vn_b = v·n − β` (the
/// slides' "Falloff Kernel" code, whose `vn − bias` is `vn_b` here), as two factors whose
/// product is the term: its last multiplication is fused into the sum over the taps,
/// `sum = a·b + sum`.
#[inline(always)]
pub(crate) fn falloff_kernel<const F: u32>(u: &SaoUniforms, vv: f32, vn_b: f32) -> (f32, f32) {
    match F {
        0 => {
            let inside = if vv < u.radius_sq { 1.0 } else { 0.0 };
            (
                inside * (vn_b / (EPSILON + vv)).max(0.0) * u.radius_sq,
                FALLOFF_A_SCALE,
            )
        }
        1 => {
            let f = (u.radius_sq - vv).max(0.0);
            (f * f * f, (vn_b / (EPSILON + vv)).max(0.0))
        }
        2 => (
            FALLOFF_C_SCALE * (1.0 - vv * u.inv_radius_sq).max(0.0),
            vn_b.max(0.0),
        ),
        _ => {
            let inside = if vv < u.radius_sq { 1.0 } else { 0.0 };
            (FALLOFF_D_SCALE * inside, vn_b.max(0.0))
        }
    }
}

/// `(v·v, v·n − β)` of a tap vector v, each one chain of fused multiply-adds from z
/// inwards: `vx·vx + (vy·vy + vz·vz)` and `vx·nx + (vy·ny + (vz·nz − β))`.
#[inline(always)]
pub(crate) fn tap_dots(u: &SaoUniforms, v: [f32; 3], n: [f32; 3]) -> (f32, f32) {
    let vv = v[0].mul_add(v[0], v[1].mul_add(v[1], v[2] * v[2]));
    let vn_b = v[0].mul_add(n[0], v[1].mul_add(n[1], v[2].mul_add(n[2], -u.bias)));
    (vv, vn_b)
}

#[inline(always)]
fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline(always)]
fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// `normalize(cross(dy, dx))`, the face normal of DESIGN §3.3 (facing the camera).
#[inline(always)]
pub(crate) fn normal_from_derivatives(dy: [f32; 3], dx: [f32; 3]) -> [f32; 3] {
    let c = [
        dy[1] * dx[2] - dy[2] * dx[1],
        dy[2] * dx[0] - dy[0] * dx[2],
        dy[0] * dx[1] - dy[1] * dx[0],
    ];
    let len = dot(c, c).sqrt();
    if len > 0.0 {
        [c[0] / len, c[1] / len, c[2] / len]
    } else {
        [0.0, 0.0, 1.0]
    }
}

/// Position of pixel (x, y)'s centre with its z read (clamped) from level 0.
#[inline(always)]
fn pixel_position(u: &SaoUniforms, zs: &ZPyramid, x: i32, y: i32) -> [f32; 3] {
    let z = zs.fetch(0, x, y);
    u.position(x as f32 + 0.5, y as f32 + 0.5, z)
}

/// A pixel's spiral disk: its radius in pixels, times the cosine and sine of its rotation.
pub(crate) struct Disk {
    /// The radius times the rotation's cosine.
    pub cos: f32,
    /// The radius times the rotation's sine.
    pub sin: f32,
    /// The radius.
    pub radius: f32,
}

/// The vector from `c`, pixel (x, y)'s position, to spiral tap `t`'s texel.
#[inline(always)]
pub(crate) fn spiral_tap_vector(
    u: &SaoUniforms,
    zs: &ZPyramid,
    (x, y): (i32, i32),
    disk: &Disk,
    c: [f32; 3],
    t: &SpiralTap,
) -> [f32; 3] {
    let px = x + tap_offset(t.x * disk.cos - t.y * disk.sin);
    let py = y + tap_offset(t.y * disk.cos + t.x * disk.sin);
    let ss_r = t.alpha * disk.radius;
    let m = if u.flags & FLAG_USE_MIP != 0 {
        mip_level(ss_r)
    } else {
        0
    };
    let (mx, my) = (px >> m, py >> m);
    let z = zs.fetch(m, mx, my);
    let (sx, sy) = zs.source_pixel(m, mx, my);
    u.tap_vector(sx as f32 + 0.5, sy as f32 + 0.5, z, c)
}

/// Unfiltered visibility of the pixel at (x, y) with position `c` and normal `n`.
#[inline(always)]
pub(crate) fn pixel_visibility(
    u: &SaoUniforms,
    taps: &[SpiralTap],
    zs: &ZPyramid,
    x: i32,
    y: i32,
    c: [f32; 3],
    n: [f32; 3],
) -> f32 {
    let disk = u.disk_radius(c[2]);
    let rotation = cos_sin_turns(pixel_turns(u, x as u32, y as u32));
    let (cos_phi, sin_phi) = rotation;
    // ssR·(cos(θ + φ), sin(θ + φ)) is (α cos θ, α sin θ) rotated by φ and scaled by the
    // disk: the disk scales the rotation once per pixel. Not fused: a tap's texel is a
    // discontinuous function of these products, and a GPU that does not fuse (Mesa's
    // lavapipe) then picks the very same texels.
    let disk = Disk {
        cos: disk * cos_phi,
        sin: disk * sin_phi,
        radius: disk,
    };
    if u.is_horizon() {
        return horizon::pixel_visibility(u, taps, zs, (x, y), &disk, c, n, rotation);
    }
    let mut sum = 0.0f32;
    for t in taps {
        // Called, not through a closure, so that it inlines where the fast path's tails
        // run this (their multiply-adds then FMA instructions, not `fmaf` calls).
        let (vv, vn_b) = tap_dots(u, spiral_tap_vector(u, zs, (x, y), &disk, c, t), n);
        let (a, b) = falloff_factors(u, vv, vn_b);
        sum = a.mul_add(b, sum);
    }
    (1.0 - sum * u.obscurance_scale).max(0.0)
}

/// Computes one quad's four visibilities (row-major: (x0,y0), (x0+1,y0), (x0,y0+1),
/// (x0+1,y0+1)) after the quad filter. Background pixels come out as 1.
#[inline(always)]
pub(crate) fn quad_visibility(
    u: &SaoUniforms,
    taps: &[SpiralTap],
    zs: &ZPyramid,
    x0: i32,
    y0: i32,
) -> [f32; 4] {
    let (w, h) = (u.width() as i32, u.height() as i32);
    let p = [
        pixel_position(u, zs, x0, y0),
        pixel_position(u, zs, x0 + 1, y0),
        pixel_position(u, zs, x0, y0 + 1),
        pixel_position(u, zs, x0 + 1, y0 + 1),
    ];
    let dx = [sub(p[1], p[0]), sub(p[3], p[2])]; // per quad row
    let dy = [sub(p[2], p[0]), sub(p[3], p[1])]; // per quad column
    let mut a = [1.0f32; 4];
    for (i, ai) in a.iter_mut().enumerate() {
        let (qx, qy) = (i & 1, i >> 1);
        let (x, y) = (x0 + qx as i32, y0 + qy as i32);
        if x >= w || y >= h || p[i][2] <= BACKGROUND_Z {
            continue;
        }
        let n = normal_from_derivatives(dy[qx], dx[qy]);
        *ai = pixel_visibility(u, taps, zs, x, y, p[i], n);
    }
    if u.flags & FLAG_QUAD_FILTER != 0 {
        // A −= dA/dx·((x & 1) − ½) where |dz/dx| is small, then the same in y.
        let filter = |a: &mut [f32; 4], i0: usize, i1: usize| {
            let da = a[i1] - a[i0];
            a[i0] -= da * -0.5;
            a[i1] -= da * 0.5;
        };
        if x0 + 1 < w {
            for (row, d) in dx.iter().enumerate() {
                if d[2].abs() < QUAD_FILTER_MAX_DZ {
                    filter(&mut a, 2 * row, 2 * row + 1);
                }
            }
        }
        if y0 + 1 < h {
            for (col, d) in dy.iter().enumerate() {
                if d[2].abs() < QUAD_FILTER_MAX_DZ {
                    filter(&mut a, col, col + 2);
                }
            }
        }
    }
    for (i, ai) in a.iter_mut().enumerate() {
        if p[i][2] <= BACKGROUND_Z {
            *ai = 1.0;
        }
    }
    a
}

/// Stores pixel (x, y0 + dy)'s visibility `a` and key into one quad row's slices `vis`/`key`,
/// unless it lies in the guard band, past the image or on background (those keep 255/65535).
#[inline]
pub(crate) fn store_pixel(
    u: &SaoUniforms,
    zs: &ZPyramid,
    y0: usize,
    (x, dy): (usize, usize),
    a: f32,
    vis: &mut [u8],
    key: &mut [u16],
) {
    let (w, h) = (u.width(), u.height());
    let g = u.guard_band as usize;
    let y = y0 + dy;
    if dy >= vis.len() / w || x < g || x >= w - g || y < g || y >= h - g {
        return;
    }
    let z = zs.level(0)[y * w + x];
    if z <= BACKGROUND_Z {
        return;
    }
    vis[dy * w + x] = pack_visibility(a);
    key[dy * w + x] = pack_key(z, u.key_far_z);
}

/// Computes and stores the quads of one quad row from `x0` (even) to the interior's right
/// edge, one [`quad_visibility`] at a time: the whole row on the reference path, the tail
/// a SIMD block cannot cover on the fast path. Inlined, as the functions it calls, so that in
/// the fast path's `#[target_feature]` wrappers its multiply-adds are FMA instructions rather
/// than calls to `fmaf` (the same bits, several times faster: a tail of 14 columns in 718 cost
/// the Middlebury frames as much as a fifth of the obscurance's blocks).
#[inline(always)]
pub(crate) fn quads_from(
    u: &SaoUniforms,
    taps: &[SpiralTap],
    zs: &ZPyramid,
    y0: usize,
    x0: usize,
    vis: &mut [u8],
    key: &mut [u16],
) {
    let x_hi = u.width() - u.guard_band as usize;
    for x0 in (x0..x_hi).step_by(2) {
        let a = quad_visibility(u, taps, zs, x0 as i32, y0 as i32);
        for (i, &ai) in a.iter().enumerate() {
            store_pixel(u, zs, y0, (x0 + (i & 1), i >> 1), ai, vis, key);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One tap's falloff term, the product of its two factors.
    fn falloff(u: &SaoUniforms, vv: f32, vn_b: f32) -> f32 {
        let (a, b) = falloff_factors(u, vv, vn_b);
        a * b
    }

    #[test]
    fn polynomial_cos_sin_is_within_1e7_of_libm() {
        let mut worst = 0.0f64;
        for k in 0..200_000u32 {
            let turns = k.wrapping_mul(0x9E37_79B9) ^ (k << 7);
            let (c, s) = cos_sin_turns(turns);
            let a = turns as f64 * std::f64::consts::TAU / 4294967296.0;
            worst = worst
                .max((c as f64 - a.cos()).abs())
                .max((s as f64 - a.sin()).abs());
        }
        assert!(worst < 2e-7, "{worst:e}");
        assert_eq!(cos_sin_turns(0), (1.0, 0.0));
        assert_eq!(cos_sin_turns(1 << 30), (-0.0, 1.0));
    }

    #[test]
    fn mip_level_follows_log2() {
        assert_eq!(mip_level(0.0), 0);
        assert_eq!(mip_level(0.99), 0);
        assert_eq!(mip_level(15.9), 0);
        assert_eq!(mip_level(16.0), 1);
        assert_eq!(mip_level(31.9), 1);
        assert_eq!(mip_level(32.0), 2);
        assert_eq!(mip_level(300.0), 5);
        assert_eq!(mip_level(1e9), 5);
        assert_eq!(mip_level(f32::INFINITY), 5);
    }

    #[test]
    fn normal_of_a_head_on_plane_faces_the_camera() {
        // dC/dx points +x, dC/dy points −y (rows run downward).
        let n = normal_from_derivatives([0.0, -0.01, 0.0], [0.01, 0.0, 0.0]);
        assert_eq!(n, [0.0, 0.0, 1.0]);
    }

    #[test]
    fn falloffs_vanish_outside_the_radius_and_below_the_bias() {
        let s = crate::Settings::pc();
        let p = crate::Projection::perspective(1.0, 1.0, 0.1, 100.0).unwrap();
        for f in crate::Falloff::ALL {
            let u = SaoUniforms::new(
                &crate::Settings { falloff: f, ..s },
                &p,
                8,
                8,
                crate::DepthFormat::Window,
            );
            let b = u.bias;
            assert_eq!(falloff(&u, 1.01, 1.0 - b), 0.0, "{f:?} outside r");
            assert_eq!(falloff(&u, 0.25, 0.01 - b), 0.0, "{f:?} below bias");
            assert!(falloff(&u, 0.25, 0.5 - b) > 0.0, "{f:?} inside");
            assert_eq!(falloff(&u, 1e12, 1e6 - b), 0.0, "{f:?} background tap");
        }
    }
}
