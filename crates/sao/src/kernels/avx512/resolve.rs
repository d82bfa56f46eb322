//! Temporal accumulation on AVX-512: `kernels::resolve`'s AVX2 row on 16 lanes, with masks
//! where it has blends and masked gathers for the reprojected taps (32 registers hold the
//! block's state that the AVX2 row spills). The same operations in the same order as
//! `crate::temporal::accumulate_pixel`, so the bits are the reference's.

use std::arch::x86_64::*;

use super::round_unit_range_avx512;
use crate::constants::{BACKGROUND_Z, TEMPORAL_MAX_FRAMES};
use crate::temporal::{
    HistoryTexel, TemporalUniforms, MIN_HISTORY_WEIGHT, TEMPORAL_FLAG_HISTORY, TEMPORAL_FLAG_MOTION,
    TEMPORAL_FLAG_STILL,
};
use crate::uniforms::SaoUniforms;

/// The accumulation's running sums over a block's history taps, and the test they pass.
struct Taps {
    sum: __m512,
    total: __m512,
    frames: __m512i,
    /// The reprojected z a tap must match, within `limit`.
    expected_z: __m512,
    limit: __m512,
}

/// Lane indices of the even and the odd 32-bit halves of 16 texels in two registers.
const EVENS: [i32; 16] = [0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24, 26, 28, 30];
const ODDS: [i32; 16] = [1, 3, 5, 7, 9, 11, 13, 15, 17, 19, 21, 23, 25, 27, 29, 31];

/// 16 texels in two registers (8 each) as their packed words and z bits.
#[inline]
#[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
fn split(lo: __m512i, hi: __m512i) -> (__m512i, __m512i) {
    // SAFETY: the index arrays hold 16 i32.
    let (evens, odds) = unsafe {
        (
            _mm512_loadu_si512(EVENS.as_ptr().cast()),
            _mm512_loadu_si512(ODDS.as_ptr().cast()),
        )
    };
    (
        _mm512_permutex2var_epi32(lo, evens, hi),
        _mm512_permutex2var_epi32(lo, odds, hi),
    )
}

impl Taps {
    /// One bilinear history tap, as `accumulate_pixel`'s loop body: a lane outside `mask`,
    /// with no history or whose z disagrees adds weight +0 and leaves `frames` alone.
    #[inline]
    #[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
    fn blend(&mut self, (packed, z_bits): (__m512i, __m512i), mask: __mmask16, weight: __m512) {
        let texel_frames = _mm512_srli_epi32::<16>(packed);
        let history = _mm512_test_epi32_mask(texel_frames, texel_frames);
        let dz = _mm512_abs_ps(_mm512_sub_ps(_mm512_castsi512_ps(z_bits), self.expected_z));
        let far = _mm512_cmp_ps_mask::<_CMP_GT_OQ>(dz, self.limit);
        let keep = mask & history & !far;
        // In 16-bit steps, as the reference.
        let visibility = _mm512_cvtepi32_ps(_mm512_and_si512(packed, _mm512_set1_epi32(0xFFFF)));
        let weight = _mm512_maskz_mov_ps(keep, weight);
        self.sum = _mm512_add_ps(self.sum, _mm512_mul_ps(weight, visibility));
        self.total = _mm512_add_ps(self.total, weight);
        self.frames = _mm512_mask_min_epi32(self.frames, keep, self.frames, texel_frames);
    }
}

/// A row of the accumulation, 16 pixels at a time; returns where it stopped (the caller
/// finishes the row with `accumulate_pixel`). As `accumulate_row_avx2`: a tap the
/// reference skips gets weight +0, which leaves sums that are never −0 alone; a still
/// camera's block reads its own 16 texels, two loads; a moving one's taps come by plain
/// loads where they are a run of a row pair (stepping once at most), else by masked gathers
/// of exactly the texels read.
///
/// # Safety
/// The CPU must have AVX-512 F/BW/CD/DQ/VL and FMA.
#[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
#[allow(clippy::too_many_arguments)]
pub(in crate::kernels) unsafe fn accumulate_row_avx512(
    u: &SaoUniforms,
    t: &TemporalUniforms,
    history: &[HistoryTexel],
    motion: Option<&[[f32; 2]]>,
    z: &[f32],
    y: usize,
    row: &mut [f32],
    row_u8: &mut [u8],
    row_next: &mut [HistoryTexel],
) -> usize {
    let w = row.len();
    let (iw, ih) = (t.size[0] as i32, t.size[1] as i32);
    let texels = t.size[0] as usize * t.size[1] as usize;
    if z.len() < w || row_u8.len() < w || row_next.len() < w || history.len() < texels {
        return 0;
    }
    let splat = |v: f32| _mm512_set1_ps(v);
    let (zero, one, half) = (splat(0.0), splat(1.0), splat(0.5));
    let dot = |r: &[f32; 4], c: [__m512; 3]| {
        let xy = _mm512_add_ps(_mm512_mul_ps(splat(r[0]), c[0]), _mm512_mul_ps(splat(r[1]), c[1]));
        _mm512_add_ps(_mm512_add_ps(xy, _mm512_mul_ps(splat(r[2]), c[2])), splat(r[3]))
    };
    let has_history = t.flags & TEMPORAL_FLAG_HISTORY != 0;
    let still = t.flags & TEMPORAL_FLAG_STILL != 0;
    let use_motion = t.flags & TEMPORAL_FLAG_MOTION != 0;
    let orthographic = u.is_orthographic();
    let pi = u.proj_info;
    let r = &t.reprojection;
    let sy = y as f32 + 0.5;
    let cy = sy * pi[1] + pi[3];
    let lane_index = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
    let lane = _mm512_cvtepi32_ps(lane_index);
    let max_frames = _mm512_set1_epi32(TEMPORAL_MAX_FRAMES as i32);
    let mut xb = 0;
    while xb + 16 <= w {
        // SAFETY (loads and stores): each covers 16 lanes of a slice checked to hold them.
        let zs = unsafe { _mm512_loadu_ps(z.as_ptr().add(xb)) };
        let bytes = unsafe { _mm_loadu_si128(row_u8.as_ptr().add(xb).cast()) };
        let current = _mm512_div_ps(_mm512_cvtepi32_ps(_mm512_cvtepu8_epi32(bytes)), splat(255.0));
        let background = _mm512_cmp_ps_mask::<_CMP_LE_OQ>(zs, splat(BACKGROUND_Z));
        let sx = _mm512_add_ps(_mm512_add_ps(splat(xb as f32), lane), half);
        let cx = _mm512_add_ps(_mm512_mul_ps(sx, splat(pi[0])), splat(pi[2]));
        let c = if orthographic {
            [cx, splat(cy), zs]
        } else {
            [_mm512_mul_ps(zs, cx), _mm512_mul_ps(zs, splat(cy)), zs]
        };
        let expected_z = dot(&r[3], c);
        let mut taps = Taps {
            sum: zero,
            total: zero,
            frames: max_frames,
            expected_z,
            limit: zero,
        };
        if still {
            // Each pixel's own texel, weight 1, against its own z.
            taps.expected_z = zs;
            taps.limit = _mm512_mul_ps(splat(t.depth_tolerance), _mm512_abs_ps(zs));
            // SAFETY: texels y·w + xb .. + 16 lie in `history` (y < h, xb + 16 ≤ w).
            let own = unsafe {
                let at = history.as_ptr().add(y * w + xb).cast::<__m512i>();
                split(_mm512_loadu_si512(at), _mm512_loadu_si512(at.add(1)))
            };
            // Background lanes read too (inside the image); their result is replaced below.
            taps.blend(own, 0xFFFF, one);
        } else if has_history {
            let clip_w = dot(&r[2], c);
            let (px, py) = if use_motion {
                // As the reference: no vectors move nothing.
                let m = |l: usize, i: usize| motion.map_or(0.0, |m| m[xb + l][i]);
                let (mx, my): ([f32; 16], [f32; 16]) =
                    (std::array::from_fn(|l| m(l, 0)), std::array::from_fn(|l| m(l, 1)));
                unsafe {
                    (
                        _mm512_sub_ps(sx, _mm512_loadu_ps(mx.as_ptr())),
                        _mm512_sub_ps(splat(sy), _mm512_loadu_ps(my.as_ptr())),
                    )
                }
            } else {
                (
                    _mm512_div_ps(dot(&r[0], c), clip_w),
                    _mm512_div_ps(dot(&r[1], c), clip_w),
                )
            };
            let on_screen = _mm512_cmp_ps_mask::<_CMP_GT_OQ>(clip_w, zero)
                & _mm512_cmp_ps_mask::<_CMP_GE_OQ>(px, zero)
                & _mm512_cmp_ps_mask::<_CMP_LE_OQ>(px, splat(w as f32))
                & _mm512_cmp_ps_mask::<_CMP_GE_OQ>(py, zero)
                & _mm512_cmp_ps_mask::<_CMP_LE_OQ>(py, splat(t.size[1] as f32));
            // The floor of fx, fy ≥ −½: −1 or the truncation.
            let floor = |f: __m512| {
                let below = _mm512_cmp_ps_mask::<_CMP_LT_OQ>(f, zero);
                _mm512_mask_mov_epi32(_mm512_cvttps_epi32(f), below, _mm512_set1_epi32(-1))
            };
            let (fx, fy) = (_mm512_sub_ps(px, half), _mm512_sub_ps(py, half));
            let (x0, y0) = (floor(fx), floor(fy));
            let ax = _mm512_sub_ps(fx, _mm512_cvtepi32_ps(x0));
            let ay = _mm512_sub_ps(fy, _mm512_cvtepi32_ps(y0));
            taps.limit = _mm512_mul_ps(splat(t.depth_tolerance), _mm512_abs_ps(expected_z));
            let (bx, by) = (_mm512_sub_ps(one, ax), _mm512_sub_ps(one, ay));
            let weights = [
                _mm512_mul_ps(bx, by),
                _mm512_mul_ps(ax, by),
                _mm512_mul_ps(bx, ay),
                _mm512_mul_ps(ax, ay),
            ];
            // The lanes that use their taps (the others' results are replaced or get none).
            let reads = on_screen & !background;
            let wanted = |k: usize| on_screen & _mm512_cmp_ps_mask::<_CMP_GT_OQ>(weights[k], zero);
            // Most blocks of a smooth surface under a moving camera reproject to one run:
            // x0 counting up by one lane to lane on one y0, its 2 × 17 texels on the image.
            // Then each tap row is four plain loads (texels from x0 and from x0 + 1). Where
            // the reprojection's scale is not 1 the run steps once, x0 − lane one more from
            // some lane on: two more loads (from x0 + 2) and a blend per row.
            if reads != 0 {
                let d = _mm512_sub_epi32(x0, lane_index);
                let start = _mm512_mask_reduce_min_epi32(reads, d);
                let top = _mm512_mask_reduce_min_epi32(reads, y0);
                let stepped = _mm512_cmpeq_epi32_mask(d, _mm512_set1_epi32(start.wrapping_add(1)));
                let on_run = _mm512_cmpeq_epi32_mask(d, _mm512_set1_epi32(start)) | stepped;
                let one_row = _mm512_cmpeq_epi32_mask(y0, _mm512_set1_epi32(top));
                let steps = stepped & reads != 0;
                let texels = if steps { 18 } else { 17 };
                if on_run & one_row & reads == reads
                    && start >= 0
                    && start <= iw - texels
                    && top >= 0
                    && top + 2 <= ih
                {
                    for dy in 0..2 {
                        let at = (top + dy) as usize * iw as usize + start as usize;
                        // SAFETY: texels at .. at + 17 (at + 18 where the run steps) of row
                        // top + dy lie in `history` (checked just above; it holds iw·ih).
                        let (left, right) = unsafe {
                            let p = history.as_ptr().add(at);
                            let load = |q: *const HistoryTexel| {
                                let q = q.cast::<__m512i>();
                                split(_mm512_loadu_si512(q), _mm512_loadu_si512(q.add(1)))
                            };
                            let (a, b) = (load(p), load(p.add(1)));
                            if steps {
                                let c = load(p.add(2));
                                let pick = |(u, v): (__m512i, __m512i), (s, t): (__m512i, __m512i)| {
                                    (
                                        _mm512_mask_blend_epi32(stepped, u, s),
                                        _mm512_mask_blend_epi32(stepped, v, t),
                                    )
                                };
                                (pick(a, b), pick(b, c))
                            } else {
                                (a, b)
                            }
                        };
                        let k = 2 * dy as usize;
                        taps.blend(left, wanted(k), weights[k]);
                        taps.blend(right, wanted(k + 1), weights[k + 1]);
                    }
                } else {
                    gathered_taps(&mut taps, history, (x0, y0), (iw, ih), &weights, wanted);
                }
            }
        }
        let enough = _mm512_cmp_ps_mask::<_CMP_GE_OQ>(taps.total, splat(MIN_HISTORY_WEIGHT)) & !background;
        let previous = _mm512_mask_div_ps(
            current,
            enough,
            taps.sum,
            _mm512_mul_ps(taps.total, splat(65535.0)),
        );
        let frames = _mm512_maskz_mov_epi32(enough, taps.frames);
        let frames = _mm512_min_epi32(_mm512_add_epi32(frames, _mm512_set1_epi32(1)), max_frames);
        let alpha = _mm512_max_ps(_mm512_div_ps(one, _mm512_cvtepi32_ps(frames)), splat(t.floor));
        let v = _mm512_min_ps(
            _mm512_add_ps(previous, _mm512_mul_ps(_mm512_sub_ps(current, previous), alpha)),
            one,
        );
        // A background pixel keeps this frame's visibility and no history.
        let v = _mm512_mask_mov_ps(v, background, current);
        let frames = _mm512_mask_mov_epi32(frames, background, _mm512_setzero_si512());
        let packed = _mm512_or_si512(round_unit(v, 65535.0), _mm512_slli_epi32::<16>(frames));
        let z_bits = _mm512_castps_si512(zs);
        // Interleaved back into texels: packed word, then z bits.
        let first = _mm512_setr_epi32(0, 16, 1, 17, 2, 18, 3, 19, 4, 20, 5, 21, 6, 22, 7, 23);
        let second = _mm512_setr_epi32(8, 24, 9, 25, 10, 26, 11, 27, 12, 28, 13, 29, 14, 30, 15, 31);
        let bytes_out = _mm512_cvtepi32_epi8(round_unit(v, 255.0));
        unsafe {
            _mm512_storeu_ps(row.as_mut_ptr().add(xb), v);
            let next = row_next.as_mut_ptr().add(xb).cast::<__m512i>();
            _mm512_storeu_si512(next, _mm512_permutex2var_epi32(packed, first, z_bits));
            _mm512_storeu_si512(next.add(1), _mm512_permutex2var_epi32(packed, second, z_bits));
            _mm_storeu_si128(row_u8.as_mut_ptr().add(xb).cast(), bytes_out);
        }
        xb += 16;
    }
    xb
}

/// `round_unit_range(v.clamp(0, 1) · scale)` of 16 lanes (scale ≤ 2²³), as the AVX2 row's
/// `round_unit_lanes`.
#[inline]
#[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
fn round_unit(v: __m512, scale: f32) -> __m512i {
    let v = _mm512_min_ps(_mm512_max_ps(v, _mm512_setzero_ps()), _mm512_set1_ps(1.0));
    round_unit_range_avx512(_mm512_mul_ps(v, _mm512_set1_ps(scale)))
}

/// The four bilinear taps of a block by masked gathers of exactly the texels read (lanes
/// whose `wanted(k)` tap lies on the image), in the reference's order.
#[inline]
#[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
fn gathered_taps(
    taps: &mut Taps,
    history: &[HistoryTexel],
    (x0, y0): (__m512i, __m512i),
    (iw, ih): (i32, i32),
    weights: &[__m512; 4],
    wanted: impl Fn(usize) -> __mmask16,
) {
    // 0 ≤ v < n, per lane.
    let inside = |v: __m512i, n: i32| {
        _mm512_cmpge_epi32_mask(v, _mm512_setzero_si512()) & _mm512_cmplt_epi32_mask(v, _mm512_set1_epi32(n))
    };
    let base = history.as_ptr().cast();
    for (k, (dx, dy)) in [(0, 0), (1, 0), (0, 1), (1, 1)].into_iter().enumerate() {
        let tx = _mm512_add_epi32(x0, _mm512_set1_epi32(dx));
        let ty = _mm512_add_epi32(y0, _mm512_set1_epi32(dy));
        let mask = wanted(k) & inside(tx, iw) & inside(ty, ih);
        let index = _mm512_add_epi32(_mm512_mullo_epi32(ty, _mm512_set1_epi32(iw)), tx);
        let zeros = _mm512_setzero_si512();
        // SAFETY: lanes outside `mask` load nothing; the others index a texel of `history`
        // (0 ≤ tx < iw, 0 ≤ ty < ih, and history holds iw·ih texels, checked by the caller).
        let (lo, hi) = unsafe {
            (
                _mm512_mask_i32gather_epi64::<8>(
                    zeros,
                    mask as __mmask8,
                    _mm512_castsi512_si256(index),
                    base,
                ),
                _mm512_mask_i32gather_epi64::<8>(
                    zeros,
                    (mask >> 8) as __mmask8,
                    _mm512_extracti64x4_epi64::<1>(index),
                    base,
                ),
            )
        };
        taps.blend(split(lo, hi), mask, weights[k]);
    }
}
