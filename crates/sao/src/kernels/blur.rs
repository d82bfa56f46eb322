//! The blur passes' lane kernels (DESIGN.md §3.4): a row of either pass in blocks of L
//! pixels, each [`crate::pixel::blur::blur_pixel`] lane-wise where the taps need no clamp
//! (the other pixels take the scalar function), the vertical pass also in pairs of rows,
//! and the 8-bit packing of the f32 result, stored as the pass's [`BlurOutput`].

use crate::constants::{BLUR_WEIGHT_EPSILON, KEY_MAX, MAX_BLUR_RADIUS};
use crate::key::{pack_visibility, unpack_visibility};
use crate::pixel::blur::{blur_pixel, tap_weight, Axis};
use crate::uniforms::SaoUniforms;

use super::BlurOutput;

#[cfg(target_arch = "x86_64")]
use super::{avx2, avx512, AVX2, AVX512};

/// The blurred visibility of the L pixels from index `centre`, whose taps start at `bases`
/// with `weights`: [`blur_pixel`] per lane (radius ≥ 1).
#[inline(always)]
fn blur_block<const L: usize>(
    vis: &[u8],
    keys: &[u16],
    centre: usize,
    bases: &[usize],
    weights: &[f32],
    edge: f32,
) -> [f32; L] {
    let key_src: &[u16; L] = keys[centre..centre + L].try_into().expect("L keys");
    let vis_src: &[u8; L] = vis[centre..centre + L].try_into().expect("L values");
    let mut key_c = [0.0f32; L];
    for l in 0..L {
        key_c[l] = key_src[l] as f32;
    }
    let mut sum = [0.0f32; L];
    let mut total = [0.0f32; L];
    for (&base, &wk) in bases.iter().zip(weights) {
        let tv = &vis[base..base + L];
        let tk = &keys[base..base + L];
        for l in 0..L {
            let weight = wk * (-edge).mul_add((tk[l] as f32 - key_c[l]).abs(), 1.0).max(0.0);
            sum[l] = weight.mul_add(tv[l] as f32, sum[l]);
            total[l] += weight;
        }
    }
    let mut out = [0.0f32; L];
    for l in 0..L {
        let blurred = sum[l] / ((total[l] + BLUR_WEIGHT_EPSILON) * 255.0);
        out[l] = if key_src[l] == KEY_MAX {
            unpack_visibility(vis_src[l])
        } else {
            blurred
        };
    }
    out
}

/// Stores L blurred visibilities as `O` (8-bit through the AVX2 pack where K is AVX2).
#[inline(always)]
fn store_lanes<const L: usize, const K: u8, O: BlurOutput>(v: &[f32; L], dst: &mut [O]) {
    let dst: &mut [O; L] = dst.try_into().expect("L outputs");
    #[cfg(target_arch = "x86_64")]
    if K == AVX2 && O::PACKED {
        let bytes: &mut [u8] = bytemuck::cast_slice_mut(dst);
        // SAFETY: K = AVX2 only inside the AVX2 wrapper (features detected, L = 8).
        unsafe { avx2::pack_visibility_avx2(v[..8].try_into().expect("8 lanes"), bytes) };
        return;
    }
    for l in 0..L {
        dst[l] = O::from_visibility(v[l]);
    }
}

/// The weights [`tap_weight`]`(|k − radius|)` of taps k = 0..=2·radius (the rest 0).
fn blur_weights(radius: usize) -> [f32; 2 * MAX_BLUR_RADIUS as usize + 1] {
    let mut weights = [0.0f32; 2 * MAX_BLUR_RADIUS as usize + 1];
    for (k, wk) in weights.iter_mut().enumerate().take(2 * radius + 1) {
        *wk = tap_weight(k.abs_diff(radius));
    }
    weights
}

/// Blur of row `y` into `out`, lanes over x; pixels whose taps would clamp take the scalar
/// [`blur_pixel`].
#[inline(always)]
fn blur_row<const L: usize, const K: u8, O: BlurOutput>(
    u: &SaoUniforms,
    vis: &[u8],
    keys: &[u16],
    axis: Axis,
    y: usize,
    out: &mut [O],
) {
    let (w, h) = (u.width(), u.height());
    let radius = u.blur_radius as usize;
    let stride = u.blur_stride as usize;
    let edge = u.blur_edge_per_key;
    let weights = blur_weights(radius);
    let row = y * w;
    if radius == 0 {
        for (o, &v) in out.iter_mut().zip(&vis[row..row + w]) {
            *o = O::from_visibility(unpack_visibility(v));
        }
        return;
    }
    let reach = radius * stride;
    // The x range whose taps all lie inside the row (horizontal); every x (vertical).
    let (lo, hi) = match axis {
        Axis::Horizontal => (reach.min(w), w.saturating_sub(reach)),
        Axis::Vertical => (0, w),
    };
    let mut x = 0;
    // (The portable lanes stay per block: there each multiply-add is a libm call, and a
    // converted row costs more than it saves.)
    #[cfg(target_arch = "x86_64")]
    if axis == Axis::Horizontal && (K == AVX512 || K == AVX2) {
        let (shape, taps) = ((row, w, stride, reach), &weights[..2 * radius + 1]);
        // SAFETY: instantiated only inside the AVX-512 or the AVX2 wrapper, as K says
        // (features detected).
        x = unsafe {
            if K == AVX512 {
                avx512::blur_row_h_avx512::<O>(vis, keys, shape, taps, edge, out)
            } else {
                avx2::blur_row_h_avx2::<O>(vis, keys, shape, taps, edge, out)
            }
        };
    }
    while x < lo {
        out[x] = O::from_visibility(blur_pixel(u, vis, keys, axis, x, y));
        x += 1;
    }
    // Tap k of the pixel at x reads from starts[k] + x − back (x ≥ back here).
    let back = match axis {
        Axis::Horizontal => reach,
        Axis::Vertical => 0,
    };
    let taps = 2 * radius + 1;
    let mut starts = [0usize; 2 * MAX_BLUR_RADIUS as usize + 1];
    for (k, start) in starts.iter_mut().enumerate().take(taps) {
        *start = match axis {
            Axis::Horizontal => row + k * stride,
            Axis::Vertical => {
                let t =
                    (y as isize + (k as isize - radius as isize) * stride as isize).clamp(0, h as isize - 1);
                t as usize * w
            }
        };
    }
    let (starts, weights) = (&starts[..taps], &weights[..taps]);
    #[cfg(target_arch = "x86_64")]
    if K == AVX512 {
        // SAFETY: instantiated only inside the AVX-512 wrapper (features detected, L = 16).
        x = unsafe {
            avx512::blur_blocks_avx512::<O>(vis, keys, row, (starts, back), weights, edge, x, hi, out)
        };
    }
    while x + L <= hi {
        let mut bases = [0usize; 2 * MAX_BLUR_RADIUS as usize + 1];
        for (base, &start) in bases.iter_mut().zip(starts) {
            *base = start + x - back;
        }
        let (bases, centre) = (&bases[..taps], row + x);
        let blurred = match K {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: instantiated only inside the AVX2 wrapper (features detected, L = 8);
            // the centre and every base + L lie inside the image.
            AVX2 => unsafe { avx2::blur_block_avx2::<L>(vis, keys, centre, bases, weights, edge) },
            _ => blur_block::<L>(vis, keys, centre, bases, weights, edge),
        };
        store_lanes::<L, K, O>(&blurred, &mut out[x..x + L]);
        x += L;
    }
    while x < w {
        out[x] = O::from_visibility(blur_pixel(u, vis, keys, axis, x, y));
        x += 1;
    }
}

dispatch! {
    /// One row of a blur pass, to 8-bit or f32 visibility, with the kernels of `isa`.
    blur_row_fast<O> => blur_row(u: &SaoUniforms, vis: &[u8], keys: &[u16], axis: Axis, y: usize, out: &mut [O])
}

#[inline(always)]
fn pack_row<const L: usize, const K: u8>(src: &[f32], dst: &mut [u8]) {
    let mut done = 0;
    #[cfg(target_arch = "x86_64")]
    if K == AVX512 {
        // SAFETY: K = AVX512 only inside the AVX-512 wrapper (features detected).
        done = unsafe { avx512::pack_row_avx512(src, dst) };
    } else if K == AVX2 {
        for (o, v) in dst.chunks_exact_mut(8).zip(src.chunks_exact(8)) {
            // SAFETY: K = AVX2 only inside the AVX2 wrapper (features detected).
            unsafe { avx2::pack_visibility_avx2(v.try_into().expect("8 values"), o) };
            done += 8;
        }
    }
    for (o, &v) in dst[done..].iter_mut().zip(&src[done..]) {
        *o = pack_visibility(v);
    }
}

dispatch! {
    /// 8-bit unorm of a row of visibilities, with the kernels of `isa`.
    pack_row_fast => pack_row(src: &[f32], dst: &mut [u8])
}

/// The vertical blur of row `y` into `first` and, with `second`, of row `y + stride` into
/// it: two rows whose taps share all rows but one, so AVX-512 and AVX2 load and convert
/// each shared row once for both and run their two sums side by side.
#[inline(always)]
fn blur_rows_v<const L: usize, const K: u8, O: BlurOutput>(
    u: &SaoUniforms,
    vis: &[u8],
    keys: &[u16],
    y: usize,
    first: &mut [O],
    second: Option<&mut [O]>,
) {
    let stride = u.blur_stride as usize;
    let Some(second) = second else {
        return blur_row::<L, K, O>(u, vis, keys, Axis::Vertical, y, first);
    };
    #[cfg(target_arch = "x86_64")]
    if (K == AVX512 || K == AVX2) && u.blur_radius > 0 {
        let (w, h) = (u.width(), u.height());
        let radius = u.blur_radius as isize;
        let taps = 2 * radius as usize + 1;
        let weights = blur_weights(radius as usize);
        let mut rows = [0usize; 2 * MAX_BLUR_RADIUS as usize + 2];
        // Row y's tap k and row y + stride's tap k − 1 both read rows[k]: the clamp of the
        // same row index.
        for (k, row) in rows.iter_mut().enumerate().take(taps + 1) {
            *row =
                (y as isize + (k as isize - radius) * stride as isize).clamp(0, h as isize - 1) as usize * w;
        }
        let (rows, weights, edge) = (&rows[..taps + 1], &weights[..taps], u.blur_edge_per_key);
        // SAFETY: instantiated only inside the AVX-512 or the AVX2 wrapper, as K says
        // (features detected).
        let done = unsafe {
            if K == AVX512 {
                avx512::blur_pair_v_avx512::<O>(vis, keys, rows, weights, edge, first, second)
            } else {
                avx2::blur_pair_v_avx2::<O>(vis, keys, rows, weights, edge, first, second)
            }
        };
        for x in done..w {
            first[x] = O::from_visibility(blur_pixel(u, vis, keys, Axis::Vertical, x, y));
            second[x] = O::from_visibility(blur_pixel(u, vis, keys, Axis::Vertical, x, y + stride));
        }
        return;
    }
    blur_row::<L, K, O>(u, vis, keys, Axis::Vertical, y, first);
    blur_row::<L, K, O>(u, vis, keys, Axis::Vertical, y + stride, second);
}

dispatch! {
    /// The vertical blur of row `y` and, with `second`, of row `y + stride`, to 8-bit or f32
    /// visibility, with the kernels of `isa`.
    blur_rows_v_fast<O> => blur_rows_v(u: &SaoUniforms, vis: &[u8], keys: &[u16], y: usize, first: &mut [O], second: Option<&mut [O]>)
}
