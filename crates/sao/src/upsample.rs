//! Half resolution ([`crate::Settings::half_resolution`]): the half-size depth the obscurance
//! and blur passes run on, and the depth-aware bilateral upsample of their result to full
//! size (as Filament's half-resolution SSAO).
//!
//! Half-size pixel (i, j) is full-size pixel (2i, 2j): a real sample of the surface rather
//! than an average of four depths that may straddle an edge. The half image is
//! `⌈w/2⌉ × ⌈h/2⌉`, and [`half_uniforms`] places each half pixel's centre on its source
//! pixel's centre, so that every position the passes rebuild is a point of the surface (a
//! tilted plane stays exactly unoccluded). The half image's own pyramid is built from these
//! samples; its levels ≥ 1 hold full-size pyramid texels' worth of depth, so only the nearest
//! taps (under 16 half pixels) read coarser depth than at full size.
//!
//! Full pixel (x, y) sits on half sample (x/2, y/2) when both are even and between two or four
//! of them otherwise; the upsample weights each of the four nearest samples by its bilinear
//! weight times the blur's edge test `max(0, 1 − blur_edge_per_key·|ΔK|)` on the 16-bit keys,
//! so that no visibility leaks across a depth edge. Where all four fail the edge test (a
//! one-pixel feature between the samples), the sample with the nearest key is taken.

use rayon::prelude::*;

use crate::constants::BACKGROUND_Z;
use crate::isa::Isa;
use crate::kernels::upsample_row_fast;
use crate::key::{is_background_key, pack_key, pack_visibility, unpack_visibility};
use crate::uniforms::SaoUniforms;

/// `(⌈width/2⌉, ⌈height/2⌉)`: the size the passes run at with half resolution.
pub fn half_size(width: usize, height: usize) -> (usize, usize) {
    (width.div_ceil(2), height.div_ceil(2))
}

/// The uniforms of the half-size passes, from the full-size `full`: half the size and the
/// projection scale, the guard band halved (rounded up), and position constants that map half
/// pixel centre (i + ½, j + ½) onto full pixel centre (2i + ½, 2j + ½).
pub fn half_uniforms(full: &SaoUniforms) -> SaoUniforms {
    let (hw, hh) = half_size(full.width(), full.height());
    let pi = full.proj_info;
    // (i + ½)·2a + (b − ½a) = (2i + ½)·a + b.
    let proj_info = [
        2.0 * pi[0],
        2.0 * pi[1],
        (pi[2] as f64 - 0.5 * pi[0] as f64) as f32,
        (pi[3] as f64 - 0.5 * pi[1] as f64) as f32,
    ];
    SaoUniforms {
        proj_info,
        size: [hw as u32, hh as u32],
        guard_band: full.guard_band.div_ceil(2),
        proj_scale: full.proj_scale * 0.5,
        ..*full
    }
}

/// Pass 2½ of half resolution: `half[j·⌈w/2⌉ + i] = full[2j·w + 2i]` for the full-size
/// camera-space z `full` of a `width`-wide image.
pub fn half_depth(full: &[f32], width: usize, half: &mut [f32]) {
    let height = full.len() / width;
    let (hw, hh) = half_size(width, height);
    assert_eq!(half.len(), hw * hh, "half-size z must be ⌈w/2⌉·⌈h/2⌉");
    half.par_chunks_mut(hw).enumerate().for_each(|(j, row)| {
        let src = &full[2 * j * width..];
        for (i, z) in row.iter_mut().enumerate() {
            *z = src[2 * i];
        }
    });
}

/// The upsampled visibility of full pixel (x, y) with camera-space z `z`, from the half-size
/// 8-bit visibility `half` and keys `half_keys` (`u` is the full-size uniforms). Background
/// and the full-size guard band read 1, as at full resolution.
#[inline(always)]
pub(crate) fn upsample_pixel(
    u: &SaoUniforms,
    half: &[u8],
    half_keys: &[u16],
    x: usize,
    y: usize,
    z: f32,
) -> f32 {
    let (w, h) = (u.width(), u.height());
    let g = u.guard_band as usize;
    if z <= BACKGROUND_Z || x < g || x >= w - g || y < g || y >= h - g {
        return 1.0;
    }
    let (hw, hh) = half_size(w, h);
    let key = pack_key(z, u.key_far_z) as f32;
    let (i0, j0) = (x / 2, y / 2);
    let (i1, j1) = ((i0 + 1).min(hw - 1), (j0 + 1).min(hh - 1));
    let (fx, fy) = (
        if x & 1 == 1 { 0.5f32 } else { 0.0 },
        if y & 1 == 1 { 0.5f32 } else { 0.0 },
    );
    let taps = [
        (i0, j0, (1.0 - fx) * (1.0 - fy)),
        (i1, j0, fx * (1.0 - fy)),
        (i0, j1, (1.0 - fx) * fy),
        (i1, j1, fx * fy),
    ];
    let (mut sum, mut total) = (0.0f32, 0.0f32);
    let (mut nearest, mut nearest_dk) = (half[j0 * hw + i0], f32::INFINITY);
    for (i, j, bilinear) in taps {
        let t = j * hw + i;
        let k = half_keys[t];
        if is_background_key(k) {
            continue;
        }
        let dk = (k as f32 - key).abs();
        if dk < nearest_dk {
            (nearest, nearest_dk) = (half[t], dk);
        }
        let weight = bilinear * (-u.blur_edge_per_key).mul_add(dk, 1.0).max(0.0);
        sum = weight.mul_add(half[t] as f32, sum);
        total += weight;
    }
    if total > 0.0 {
        // Σw·v / (255·Σw) rounds to one ulp above 1 where every tap is 255.
        (sum / (total * 255.0)).min(1.0)
    } else {
        unpack_visibility(nearest)
    }
}

/// Pixels `x0..` of full-size row `y` of the upsample, one [`upsample_pixel`] at a time (`z`,
/// `row` and `row_u8` are the whole row's): the reference path's row, the kernels' tails.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn upsample_span(
    u: &SaoUniforms,
    half: &[u8],
    half_keys: &[u16],
    z: &[f32],
    y: usize,
    x0: usize,
    row: &mut [f32],
    row_u8: &mut [u8],
) {
    for x in x0..row.len() {
        let v = upsample_pixel(u, half, half_keys, x, y, z[x]);
        row[x] = v;
        row_u8[x] = pack_visibility(v);
    }
}

/// The last pass of half resolution: full-size visibility (f32 and 8-bit) from the half-size
/// 8-bit visibility and keys, the full-size camera-space z `full_z` and the full-size
/// uniforms `u`, on the scalar reference path.
pub fn upsample(
    u: &SaoUniforms,
    half: &[u8],
    half_keys: &[u16],
    full_z: &[f32],
    out: &mut [f32],
    out_u8: &mut [u8],
) {
    upsample_with(Isa::REFERENCE, u, half, half_keys, full_z, out, out_u8);
}

/// [`upsample`] with the kernels of `isa` (every choice gives the same bits).
pub fn upsample_with(
    isa: Isa,
    u: &SaoUniforms,
    half: &[u8],
    half_keys: &[u16],
    full_z: &[f32],
    out: &mut [f32],
    out_u8: &mut [u8],
) {
    let (w, h) = (u.width(), u.height());
    let (hw, hh) = half_size(w, h);
    assert_eq!(half.len(), hw * hh, "half-size visibility must be ⌈w/2⌉·⌈h/2⌉");
    assert_eq!(half_keys.len(), hw * hh, "half-size keys must be ⌈w/2⌉·⌈h/2⌉");
    assert_eq!(full_z.len(), w * h, "full-size z must match the uniforms");
    assert_eq!(out.len(), w * h, "output must match the uniforms");
    assert_eq!(out_u8.len(), w * h, "8-bit output must match the uniforms");
    out.par_chunks_mut(w)
        .zip(out_u8.par_chunks_mut(w))
        .zip(full_z.par_chunks(w))
        .enumerate()
        .for_each(|(y, ((row, row_u8), z))| {
            if isa == Isa::REFERENCE {
                upsample_span(u, half, half_keys, z, y, 0, row, row_u8);
            } else {
                upsample_row_fast(isa, u, half, half_keys, z, y, row, row_u8);
            }
        });
}
