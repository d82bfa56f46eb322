//! The blur passes' rows on AVX2, as the AVX-512 ones (`kernels::avx512::blur`) on 8 lanes:
//! the horizontal row from f32 copies of its values and keys, and the vertical pass two rows
//! at a time, each tap row loaded and converted once for both. Several blocks' sums run side
//! by side, so that the FMA chains of one block do not wait on each other. Per pixel the
//! operations and their order are `kernels::blur::blur_block`'s, so the bits are the same.

use std::arch::x86_64::*;

use super::{bytes_avx2, round_unit_range_avx2, unit_scaled_avx2};
use crate::constants::{BLUR_WEIGHT_EPSILON, KEY_MAX, MAX_BLUR_RADIUS};
use crate::kernels::{BlurOutput, ROW_CHUNK, ROW_REACH};

/// Blocks of 8 pixels whose sums run side by side.
const SIDE_BY_SIDE: usize = 4;

/// One tap of `blur_block` on 8 lanes: values `tv` and keys `tk` with weight `w` into the
/// weighted sum and total of the pixels with keys `kc`.
#[inline]
#[target_feature(enable = "avx2,fma")]
fn blur_tap_avx2(
    (sum, total): (__m256, __m256),
    kc: __m256,
    w: __m256,
    edge: __m256,
    (tv, tk): (__m256, __m256),
) -> (__m256, __m256) {
    let diff = _mm256_and_ps(
        _mm256_sub_ps(tk, kc),
        _mm256_castsi256_ps(_mm256_set1_epi32(0x7FFF_FFFF)),
    );
    let keep = _mm256_max_ps(
        _mm256_fnmadd_ps(edge, diff, _mm256_set1_ps(1.0)),
        _mm256_setzero_ps(),
    );
    let weight = _mm256_mul_ps(w, keep);
    (_mm256_fmadd_ps(weight, tv, sum), _mm256_add_ps(total, weight))
}

/// `blur_block`'s quotient of a weighted sum and total.
#[inline]
#[target_feature(enable = "avx2,fma")]
fn blur_quotient_avx2((sum, total): (__m256, __m256)) -> __m256 {
    _mm256_div_ps(
        sum,
        _mm256_mul_ps(
            _mm256_add_ps(total, _mm256_set1_ps(BLUR_WEIGHT_EPSILON)),
            _mm256_set1_ps(255.0),
        ),
    )
}

/// The background lanes (key 65535) of f32 keys, as a mask and its movemask bits.
#[inline]
#[target_feature(enable = "avx2,fma")]
fn background_avx2(kc: __m256) -> (__m256, i32) {
    let mask = _mm256_cmp_ps::<_CMP_EQ_OQ>(kc, _mm256_set1_ps(KEY_MAX as f32));
    (mask, _mm256_movemask_ps(mask))
}

/// The blurred `result`, or the centre's own value `cv` / 255 where it is background.
#[inline]
#[target_feature(enable = "avx2,fma")]
fn with_background(result: __m256, cv: __m256, (mask, bits): (__m256, i32)) -> __m256 {
    match bits {
        0 => result,
        0xFF => _mm256_div_ps(cv, _mm256_set1_ps(255.0)),
        _ => _mm256_blendv_ps(result, _mm256_div_ps(cv, _mm256_set1_ps(255.0)), mask),
    }
}

/// Stores 8 blurred visibilities as `O`.
#[inline]
#[target_feature(enable = "avx2,fma")]
fn store<O: BlurOutput>(dst: &mut [O], v: __m256) {
    if O::PACKED {
        let bytes: &mut [u8] = bytemuck::cast_slice_mut(dst);
        assert_eq!(bytes.len(), 8);
        let packed = bytes_avx2(round_unit_range_avx2(unit_scaled_avx2(v, 255.0)));
        // SAFETY: `bytes` holds 8 bytes.
        unsafe { _mm_storel_epi64(bytes.as_mut_ptr().cast(), packed) };
    } else {
        let values: &mut [f32] = bytemuck::cast_slice_mut(dst);
        assert_eq!(values.len(), 8);
        // SAFETY: `values` holds 8 f32.
        unsafe { _mm256_storeu_ps(values.as_mut_ptr(), v) };
    }
}

/// The weights as vectors.
#[inline]
#[target_feature(enable = "avx2,fma")]
fn weight_vectors(weights: &[f32]) -> [__m256; 2 * MAX_BLUR_RADIUS as usize + 1] {
    let mut wk = [_mm256_setzero_ps(); 2 * MAX_BLUR_RADIUS as usize + 1];
    for (w, &v) in wk.iter_mut().zip(weights) {
        *w = _mm256_set1_ps(v);
    }
    wk
}

/// The horizontal blur of the `w`-pixel row at `row` in 8-pixel blocks from x = 0: tap k of
/// the pixel at x reads `x − back + k·stride` clamped to the row (the scalar `blur_pixel`'s
/// clamp), from the row's values and keys converted to f32, edge-replicated, once per chunk
/// of blocks. Returns the first x not done (the row's last `w mod 8` pixels).
///
/// # Safety
/// The CPU must have AVX2 and FMA.
#[target_feature(enable = "avx2,fma")]
pub(in crate::kernels) unsafe fn blur_row_h_avx2<O: BlurOutput>(
    vis: &[u8],
    keys: &[u16],
    (row, w, stride, back): (usize, usize, usize, usize),
    weights: &[f32],
    edge: f32,
    out: &mut [O],
) -> usize {
    assert!(weights.len() <= 2 * MAX_BLUR_RADIUS as usize + 1);
    assert!((weights.len() - 1) * stride == 2 * back && 2 * back <= ROW_REACH);
    if row + w > vis.len().min(keys.len()) || w > out.len() || w == 0 {
        return 0;
    }
    let wk = weight_vectors(weights);
    let wk = &wk[..weights.len()];
    let edge = _mm256_set1_ps(edge);
    let mut fv = [0.0f32; ROW_CHUNK + ROW_REACH + 8];
    let mut fk = [0.0f32; ROW_CHUNK + ROW_REACH + 8];
    let (vp, kp) = (vis.as_ptr(), keys.as_ptr());
    let mut x = 0;
    while x + 8 <= w {
        let blocks = ((w - x) / 8).min(ROW_CHUNK / 8);
        // Row positions x − back ..= x + 8·blocks − 1 + back, clamped to the row, as f32.
        let count = 8 * blocks + 2 * back;
        let mut i = 0;
        while i < count {
            let p = (x + i).wrapping_sub(back);
            if x + i >= back && p + 8 <= w {
                // SAFETY: row + p + 8 ≤ row + w, inside both slices; i + 8 ≤ count + 7
                // < fv.len().
                unsafe {
                    let v = _mm256_cvtepi32_ps(_mm256_cvtepu8_epi32(_mm_loadl_epi64(vp.add(row + p).cast())));
                    let k =
                        _mm256_cvtepi32_ps(_mm256_cvtepu16_epi32(_mm_loadu_si128(kp.add(row + p).cast())));
                    _mm256_storeu_ps(fv.as_mut_ptr().add(i), v);
                    _mm256_storeu_ps(fk.as_mut_ptr().add(i), k);
                }
                i += 8;
            } else {
                let p = (x + i).saturating_sub(back).min(w - 1);
                fv[i] = vis[row + p] as f32;
                fk[i] = keys[row + p] as f32;
                i += 1;
            }
        }
        let mut b = 0;
        while b < blocks {
            let at = x + 8 * b;
            let (fv, fk) = (&fv[8 * b..], &fk[8 * b..]);
            b += if b + SIDE_BY_SIDE <= blocks {
                let out = &mut out[at..at + 8 * SIDE_BY_SIDE];
                blur_h_blocks::<SIDE_BY_SIDE, O>(fv, fk, (back, stride), wk, edge, out)
            } else {
                blur_h_blocks::<1, O>(fv, fk, (back, stride), wk, edge, &mut out[at..at + 8])
            };
        }
        x += 8 * blocks;
    }
    x
}

/// N 8-pixel blocks of [`blur_row_h_avx2`] from f32 values `fv` and keys `fk` whose first
/// tap of the first pixel is at index 0: the centre is `back` further, tap k at `k·stride`.
/// Returns N.
#[inline]
#[target_feature(enable = "avx2,fma")]
fn blur_h_blocks<const N: usize, O: BlurOutput>(
    fv: &[f32],
    fk: &[f32],
    (back, stride): (usize, usize),
    wk: &[__m256],
    edge: __m256,
    out: &mut [O],
) -> usize {
    assert!(fv.len().min(fk.len()) >= 8 * N + back.max((wk.len() - 1) * stride) && out.len() == 8 * N);
    // SAFETY (loads): every index + 8 ≤ 8·N + max(back, (taps − 1)·stride), checked above.
    let ld = |a: &[f32], at: usize| unsafe { _mm256_loadu_ps(a.as_ptr().add(at)) };
    let centres: [(__m256, __m256); N] =
        std::array::from_fn(|j| (ld(fv, 8 * j + back), ld(fk, 8 * j + back)));
    let background = centres.map(|(_, kc)| background_avx2(kc));
    let mut results = [_mm256_setzero_ps(); N];
    if background.iter().any(|&(_, bits)| bits != 0xFF) {
        let mut acc = [(_mm256_setzero_ps(), _mm256_setzero_ps()); N];
        for (k, &w) in wk.iter().enumerate() {
            for j in 0..N {
                let i = 8 * j + k * stride;
                acc[j] = blur_tap_avx2(acc[j], centres[j].1, w, edge, (ld(fv, i), ld(fk, i)));
            }
        }
        results = acc.map(|a| blur_quotient_avx2(a));
    }
    for j in 0..N {
        let result = with_background(results[j], centres[j].0, background[j]);
        store(&mut out[8 * j..8 * j + 8], result);
    }
    N
}

/// The vertical blur of two rows a stride apart, in 8-pixel blocks from x = 0: the first
/// row's tap k and the second's tap k − 1 read row `rows[k]` (clamped, row-major start),
/// which is loaded and converted once for both. Returns the first x not done (the last
/// `w mod 8` pixels).
///
/// # Safety
/// The CPU must have AVX2 and FMA.
#[target_feature(enable = "avx2,fma")]
pub(in crate::kernels) unsafe fn blur_pair_v_avx2<O: BlurOutput>(
    vis: &[u8],
    keys: &[u16],
    rows: &[usize],
    weights: &[f32],
    edge: f32,
    first: &mut [O],
    second: &mut [O],
) -> usize {
    let taps = weights.len();
    assert!(taps % 2 == 1 && taps <= 2 * MAX_BLUR_RADIUS as usize + 1 && rows.len() == taps + 1);
    let w = first.len().min(second.len());
    if rows.iter().any(|&r| r + w > vis.len().min(keys.len())) {
        return 0;
    }
    let wk = weight_vectors(weights);
    let wk = &wk[..taps];
    let (vp, kp) = (vis.as_ptr(), keys.as_ptr());
    // SAFETY (loads): i = rows[k] + x with x + 8 ≤ w, so i + 8 ≤ both lengths (checked
    // above).
    let load = |i: usize| unsafe {
        (
            _mm256_cvtepi32_ps(_mm256_cvtepu8_epi32(_mm_loadl_epi64(vp.add(i).cast()))),
            _mm256_cvtepi32_ps(_mm256_cvtepu16_epi32(_mm_loadu_si128(kp.add(i).cast()))),
        )
    };
    let edge = _mm256_set1_ps(edge);
    let mut x = 0;
    while x + 8 <= w {
        let at = x;
        let load = |row: usize, j: usize| load(row + at + 8 * j);
        if x + 16 <= w {
            x += 16;
            let (a, b) = (&mut first[at..at + 16], &mut second[at..at + 16]);
            blur_pair_v_blocks::<2, O>(load, rows, wk, edge, a, b);
        } else {
            x += 8;
            let (a, b) = (&mut first[at..at + 8], &mut second[at..at + 8]);
            blur_pair_v_blocks::<1, O>(load, rows, wk, edge, a, b);
        }
    }
    x
}

/// N 8-pixel column blocks of [`blur_pair_v_avx2`], side by side: `load(row, j)` gives block
/// j's values and keys of the row starting at `row` as f32.
#[inline]
#[target_feature(enable = "avx2,fma")]
fn blur_pair_v_blocks<const N: usize, O: BlurOutput>(
    load: impl Fn(usize, usize) -> (__m256, __m256),
    rows: &[usize],
    wk: &[__m256],
    edge: __m256,
    first: &mut [O],
    second: &mut [O],
) {
    let (taps, last) = (wk.len(), rows.len() - 1);
    let centre = taps / 2;
    let ca: [(__m256, __m256); N] = std::array::from_fn(|j| load(rows[centre], j));
    let cb: [(__m256, __m256); N] = std::array::from_fn(|j| load(rows[centre + 1], j));
    let bg_a = ca.map(|(_, k)| background_avx2(k));
    let bg_b = cb.map(|(_, k)| background_avx2(k));
    let mut results = [(_mm256_setzero_ps(), _mm256_setzero_ps()); N];
    let all_background = |bg: &[(__m256, i32); N]| bg.iter().all(|&(_, bits)| bits == 0xFF);
    if !all_background(&bg_a) || !all_background(&bg_b) {
        let zero = (_mm256_setzero_ps(), _mm256_setzero_ps());
        let (mut a, mut b) = ([zero; N], [zero; N]);
        for j in 0..N {
            a[j] = blur_tap_avx2(a[j], ca[j].1, wk[0], edge, load(rows[0], j));
        }
        for k in 1..last {
            for j in 0..N {
                let tap = load(rows[k], j);
                a[j] = blur_tap_avx2(a[j], ca[j].1, wk[k], edge, tap);
                b[j] = blur_tap_avx2(b[j], cb[j].1, wk[k - 1], edge, tap);
            }
        }
        for j in 0..N {
            b[j] = blur_tap_avx2(b[j], cb[j].1, wk[last - 1], edge, load(rows[last], j));
            results[j] = (blur_quotient_avx2(a[j]), blur_quotient_avx2(b[j]));
        }
    }
    for j in 0..N {
        let a = with_background(results[j].0, ca[j].0, bg_a[j]);
        store(&mut first[8 * j..8 * j + 8], a);
        let b = with_background(results[j].1, cb[j].0, bg_b[j]);
        store(&mut second[8 * j..8 * j + 8], b);
    }
}
