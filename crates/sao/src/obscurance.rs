//! Pass 3, raw obscurance (DESIGN.md §3.3; the reference's `SAO_AO.pix`, the slides'
//! "Alchemy AO" estimator with the SAO sampling, falloff kernels A–D and the free 2×2 blur).
//!
//! Work is done a 2×2 quad at a time, as a GPU fragment shader's quad does: the normal comes
//! from the quad's fine derivatives of the reconstructed position, and the quad filter
//! averages the quad's pairs. A derivative partner outside the image (odd sizes) reads the
//! clamped z at its own, unclamped pixel centre; a pair whose partner lies outside the image
//! is not quad-filtered.
//!
//! **The tap position (DESIGN §3.3's rule; the reference shader differs).** The
//! reference rebuilds a tap's position Q at the pixel centre `ssP + ½` with the z of level m
//! at `ssP >> m`. That z belongs to another pixel, up to 2^m − 1 pixels away (the pyramid
//! point-samples), and on any surface not facing the camera the mismatch puts Q in front of
//! the surface: a tilted plane came out 1–2.5 % occluded at 640×360 (visibility 0.977–0.993
//! for falloffs A–D, worse with resolution), and taps past the image edge invented geometry.
//! DESIGN makes this the rule: Q is rebuilt here at the centre of the level-0 pixel the z came from
//! ([`ZPyramid::source_pixel`], the same texel's own position), so every tap is a real
//! surface point: planes are unoccluded at any tilt and border taps see the edge pixels.
//! Tap directions, radii, mip selection and the z read are the reference's; the position
//! moves by less than 2^m pixels.
//!
//! **Rounding.** The tap offsets are `(α cos θ, α sin θ)` rotated by the pixel's
//! `disk·(cos φ, sin φ)` (the same product as DESIGN's `ssR·unit`, associated so that the
//! disk scales once per pixel), unfused. The tap vector `v = Q − C` and the dot products
//! `v·v`, `v·n − β` are chains of fused multiply-adds ([`SaoUniforms::tap_vector`],
//! `tap_dots`): fewer roundings and fewer instructions in the SIMD tap loop. Only
//! continuous terms are fused, so a GPU that rounds otherwise stays within a step.
//!
//! The plain scalar reference path runs the per-pixel functions that the SIMD kernels share
//! (the crate's `pixel::obscurance`, below both) one quad row after another; every other
//! path must equal it.

use rayon::prelude::*;

use crate::constants::{KEY_MAX, TURN_TO_RADIANS};
use crate::isa::Isa;
use crate::kernels::obscurance_quad_row_fast;
pub use crate::pixel::obscurance::SpiralTap;
use crate::pixel::obscurance::{quads_from, rotation_turns};
use crate::pyramid::ZPyramid;
use crate::uniforms::SaoUniforms;

/// The `samples` taps of the minimum-discrepancy spiral with `turns` turns (computed in
/// f64, rounded once).
pub fn spiral_taps(samples: u32, turns: u32) -> Vec<SpiralTap> {
    (0..samples)
        .map(|i| {
            let alpha = (i as f64 + 0.5) / samples as f64;
            let angle = alpha * turns as f64 * std::f64::consts::TAU;
            SpiralTap {
                x: (alpha * angle.cos()) as f32,
                y: (alpha * angle.sin()) as f32,
                alpha: alpha as f32,
                _pad: 0.0,
            }
        })
        .collect()
}

/// The per-pixel rotation φ = 10·h mod 2π in radians.
#[inline(always)]
pub fn rotation_angle(x: u32, y: u32) -> f32 {
    rotation_turns(x, y) as f32 * TURN_TO_RADIANS
}

/// Raw obscurance of the whole image with the scalar reference path: 8-bit visibility and
/// 16-bit key per pixel (`width·height` each). Background and the guard band get visibility
/// 255 and key 65535.
pub fn raw_obscurance(
    u: &SaoUniforms,
    taps: &[SpiralTap],
    zs: &ZPyramid,
    visibility: &mut [u8],
    keys: &mut [u16],
) {
    raw_obscurance_with(Isa::REFERENCE, u, taps, zs, visibility, keys)
}

/// [`raw_obscurance`] with the kernels of `isa` (every choice gives the same bytes). The
/// pyramid must come from [`ZPyramid::build`] or from [`ZPyramid::build_with`] with the same
/// `isa`; one built for another `isa` may lack the source pixels these taps read, and then
/// this panics.
pub fn raw_obscurance_with(
    isa: Isa,
    u: &SaoUniforms,
    taps: &[SpiralTap],
    zs: &ZPyramid,
    visibility: &mut [u8],
    keys: &mut [u16],
) {
    let (w, h) = (u.width(), u.height());
    assert_eq!(zs.size(0), (w, h), "pyramid made for another size");
    assert_eq!(visibility.len(), w * h);
    assert_eq!(keys.len(), w * h);
    assert_eq!(taps.len(), u.samples as usize);
    let g = u.guard_band as usize;
    assert!(2 * g < w && 2 * g < h, "guard band leaves no interior");
    let (y_lo, y_hi) = (g, h - g);
    // The fast path runs in column strips, each down the whole image, so that the rows of
    // every pyramid level that a strip's taps read stay in L2 (at 8K the small radii read a
    // 130 MB level 0). Strip edges lie on the 16-pixel block grid.
    let start = g & !1;
    let strip = if isa == Isa::REFERENCE {
        usize::MAX
    } else {
        OBSCURANCE_STRIP
    };
    let mut begin = start;
    loop {
        let end = begin.saturating_add(strip);
        visibility
            .par_chunks_mut(2 * w)
            .zip(keys.par_chunks_mut(2 * w))
            .enumerate()
            .for_each(|(qy, (vis, key))| {
                if begin == start {
                    vis.fill(255);
                    key.fill(KEY_MAX);
                }
                let y0 = 2 * qy;
                let rows = vis.len() / w;
                if y0 + rows <= y_lo || y0 >= y_hi {
                    return;
                }
                if isa != Isa::REFERENCE {
                    return obscurance_quad_row_fast(isa, u, taps, zs, y0, (begin, end), vis, key);
                }
                quads_from(u, taps, zs, y0, start, vis, key);
            });
        if end >= w - g {
            break;
        }
        begin = end;
    }
}

/// Width in pixels of the fast path's column strips (a multiple of 16): one strip up to
/// 2048 pixels wide, four at 7680.
const OBSCURANCE_STRIP: usize = 2048;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pixel::obscurance::rotation_hash;

    #[test]
    fn hash_and_angle_at_fixed_pixels() {
        assert_eq!(rotation_hash(0, 0), 0);
        assert_eq!(rotation_hash(1, 0), 3);
        assert_eq!(rotation_hash(0, 5), 5);
        // (3·7) ^ (3 + 21) = 21 ^ 24 = 13
        assert_eq!(rotation_hash(7, 3), 13);
        // wrapping: x·y overflows
        assert_eq!(
            rotation_hash(70000, 70000),
            210000 ^ 70000u32.wrapping_add(70000u32.wrapping_mul(70000))
        );
        // φ equals 10·h mod 2π within 0.006 rad for h < 2^24.
        for (x, y) in [(1, 0), (7, 3), (640, 360), (1919, 1079), (3000, 4000)] {
            let h = rotation_hash(x, y) as f64;
            let want = (10.0 * h).rem_euclid(std::f64::consts::TAU);
            let got = rotation_angle(x, y) as f64;
            let diff = (got - want).abs().min(std::f64::consts::TAU - (got - want).abs());
            assert!(diff < 0.006, "({x},{y}): {got} vs {want}");
        }
    }

    #[test]
    fn spiral_taps_for_eleven_samples() {
        let taps = spiral_taps(11, 3);
        assert_eq!(taps.len(), 11);
        assert!((taps[0].alpha - 0.5 / 11.0).abs() < 1e-7);
        let angle = (5.5f64 / 11.0) * 3.0 * std::f64::consts::TAU; // 3π
        assert!((taps[5].x as f64 - 0.5 * angle.cos()).abs() < 1e-6);
        assert!((taps[5].y as f64 - 0.5 * angle.sin()).abs() < 1e-6);
        for t in &taps {
            assert!(((t.x * t.x + t.y * t.y).sqrt() - t.alpha).abs() < 1e-6);
        }
    }
}
