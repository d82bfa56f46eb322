//! The blur passes on AVX-512: the horizontal row from f32 copies of its values and keys, the
//! vertical blocks and row pairs, and the 8-bit packing of the f32 result.

use std::arch::x86_64::*;

use super::round_unit_range_avx512;
use crate::constants::{BLUR_WEIGHT_EPSILON, KEY_MAX, MAX_BLUR_RADIUS};
use crate::kernels::{BlurOutput, ROW_CHUNK, ROW_REACH};

/// The 16-pixel blocks of one blur row from `x` while `x + 16 ≤ hi`, each
/// `kernels::blur::blur_block` lane-wise, stored as `O`; returns the first x not done.
/// Tap k of the block at x reads from `starts[k] + x − back`; the centre is `row + x`.
/// Does nothing where `x < back`.
///
/// # Safety
/// The CPU must have AVX-512 F/BW/CD/DQ/VL.
#[allow(clippy::too_many_arguments)]
#[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
pub(in crate::kernels) unsafe fn blur_blocks_avx512<O: BlurOutput>(
    vis: &[u8],
    keys: &[u16],
    row: usize,
    (starts, back): (&[usize], usize),
    weights: &[f32],
    edge: f32,
    mut x: usize,
    hi: usize,
    out: &mut [O],
) -> usize {
    assert_eq!(starts.len(), weights.len());
    assert!(starts.len() <= 2 * MAX_BLUR_RADIUS as usize + 1);
    let n = vis.len().min(keys.len());
    // Every load below reads 16 values from start + x − back or row + x, x + 16 ≤ hi.
    let last = hi.saturating_sub(16);
    if x < back
        || hi < 16
        || row + last + 16 > n
        || starts.iter().any(|&s| s + last + 16 > n + back)
        || hi > out.len()
    {
        return x;
    }
    let mut wk = [_mm512_setzero_ps(); 2 * MAX_BLUR_RADIUS as usize + 1];
    for (w, &v) in wk.iter_mut().zip(weights) {
        *w = _mm512_set1_ps(v);
    }
    let wk = &wk[..weights.len()];
    let (vp, kp) = (vis.as_ptr(), keys.as_ptr());
    // SAFETY (loads): i + 16 ≤ n for every i = start + x or row + x used, checked above.
    let load = |i: usize| unsafe {
        (
            _mm512_cvtepi32_ps(_mm512_cvtepu8_epi32(_mm_loadu_si128(vp.add(i).cast()))),
            _mm256_loadu_si256(kp.add(i).cast()),
        )
    };
    let unpack_k = |k: __m256i| _mm512_cvtepi32_ps(_mm512_cvtepu16_epi32(k));
    let v_max = _mm512_set1_ps(255.0);
    let edge = _mm512_set1_ps(edge);
    let key_max = _mm256_set1_epi16(KEY_MAX as i16);
    while x + 16 <= hi {
        let at = x;
        x += 16;
        let (cv, ck) = load(row + at);
        let background = _mm256_cmpeq_epi16_mask(ck, key_max) as __mmask16;
        let dst = &mut out[at..at + 16];
        if background == 0xFFFF {
            // All background: every pixel passes through.
            store(dst, _mm512_div_ps(cv, v_max));
            continue;
        }
        let kc = unpack_k(ck);
        let [mut result] = blur_sums_avx512([kc], wk, edge, |k, _| {
            let (tv, tk) = load(starts[k] + at - back);
            (tv, unpack_k(tk))
        });
        if background != 0 {
            result = _mm512_mask_div_ps(result, background, cv, v_max);
        }
        store(dst, result);
    }
    x
}

/// One blur tap of `kernels::blur::blur_block` on 16 lanes: the tap's values `tv` and keys
/// `tk` with weight `w` into the weighted sum and the total of the pixels with keys `kc`.
#[inline]
#[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
fn blur_tap_avx512(
    (sum, total): (__m512, __m512),
    kc: __m512,
    w: __m512,
    edge: __m512,
    (tv, tk): (__m512, __m512),
) -> (__m512, __m512) {
    let diff = _mm512_castsi512_ps(_mm512_and_si512(
        _mm512_castps_si512(_mm512_sub_ps(tk, kc)),
        _mm512_set1_epi32(0x7FFF_FFFF),
    ));
    let keep = _mm512_max_ps(
        _mm512_fnmadd_ps(edge, diff, _mm512_set1_ps(1.0)),
        _mm512_setzero_ps(),
    );
    let weight = _mm512_mul_ps(w, keep);
    (_mm512_fmadd_ps(weight, tv, sum), _mm512_add_ps(total, weight))
}

/// `kernels::blur::blur_block`'s quotient of a weighted sum and total.
#[inline]
#[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
fn blur_quotient_avx512((sum, total): (__m512, __m512)) -> __m512 {
    _mm512_div_ps(
        sum,
        _mm512_mul_ps(
            _mm512_add_ps(total, _mm512_set1_ps(BLUR_WEIGHT_EPSILON)),
            _mm512_set1_ps(255.0),
        ),
    )
}

/// `kernels::blur::blur_block`'s sums and quotients for N 16-pixel blocks with centre keys
/// `kc`, side by side (their sums are independent chains): `tap(k, b)` gives tap k's 16
/// values and keys of block b as f32.
#[inline]
#[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
fn blur_sums_avx512<const N: usize>(
    kc: [__m512; N],
    wk: &[__m512],
    edge: __m512,
    mut tap: impl FnMut(usize, usize) -> (__m512, __m512),
) -> [__m512; N] {
    let mut acc = [(_mm512_setzero_ps(), _mm512_setzero_ps()); N];
    for (k, &w) in wk.iter().enumerate() {
        for b in 0..N {
            acc[b] = blur_tap_avx512(acc[b], kc[b], w, edge, tap(k, b));
        }
    }
    acc.map(|a| blur_quotient_avx512(a))
}

/// The vertical blur of two rows a stride apart, in 16-pixel blocks from x = 0: the
/// first row's tap k and the second's tap k − 1 read row `rows[k]` (clamped, row-major
/// start), which is loaded and converted once for both. Per pixel the same operations
/// in the same order as [`blur_blocks_avx512`]. Returns the first x not done (the last
/// `w mod 16` pixels).
///
/// # Safety
/// The CPU must have AVX-512 F/BW/CD/DQ/VL and FMA.
#[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
pub(in crate::kernels) unsafe fn blur_pair_v_avx512<O: BlurOutput>(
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
    let mut wk = [_mm512_setzero_ps(); 2 * MAX_BLUR_RADIUS as usize + 1];
    for (w, &v) in wk.iter_mut().zip(weights) {
        *w = _mm512_set1_ps(v);
    }
    let wk = &wk[..taps];
    let (vp, kp) = (vis.as_ptr(), keys.as_ptr());
    // SAFETY (loads): i = rows[k] + x with x + 16 ≤ w, so i + 16 ≤ both lengths (checked
    // above).
    let load = |i: usize| unsafe {
        (
            _mm512_cvtepi32_ps(_mm512_cvtepu8_epi32(_mm_loadu_si128(vp.add(i).cast()))),
            _mm512_cvtepi32_ps(_mm512_cvtepu16_epi32(_mm256_loadu_si256(kp.add(i).cast()))),
        )
    };
    let edge = _mm512_set1_ps(edge);
    let mut x = 0;
    while x + 16 <= w {
        let at = x;
        let n = if x + 32 <= w { 2 } else { 1 };
        x += 16 * n;
        let (a, b) = (&mut first[at..at + 16 * n], &mut second[at..at + 16 * n]);
        let load = |row: usize, j: usize| load(row + at + 16 * j);
        if n == 2 {
            blur_pair_v_blocks::<2, O>(load, rows, wk, edge, a, b);
        } else {
            blur_pair_v_blocks::<1, O>(load, rows, wk, edge, a, b);
        }
    }
    x
}

/// N 16-pixel column blocks of [`blur_pair_v_avx512`], side by side: `load(row, j)` gives
/// block j's values and keys of the row starting at `row` as f32.
#[inline]
#[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
fn blur_pair_v_blocks<const N: usize, O: BlurOutput>(
    load: impl Fn(usize, usize) -> (__m512, __m512),
    rows: &[usize],
    wk: &[__m512],
    edge: __m512,
    first: &mut [O],
    second: &mut [O],
) {
    let (taps, last) = (wk.len(), rows.len() - 1);
    let centre = taps / 2;
    let ca: [(__m512, __m512); N] = std::array::from_fn(|j| load(rows[centre], j));
    let cb: [(__m512, __m512); N] = std::array::from_fn(|j| load(rows[centre + 1], j));
    let key_max = _mm512_set1_ps(KEY_MAX as f32);
    let bg_a = ca.map(|(_, k)| _mm512_cmp_ps_mask::<_CMP_EQ_OQ>(k, key_max));
    let bg_b = cb.map(|(_, k)| _mm512_cmp_ps_mask::<_CMP_EQ_OQ>(k, key_max));
    let v_max = _mm512_set1_ps(255.0);
    let mut results = [(_mm512_setzero_ps(), _mm512_setzero_ps()); N];
    if bg_a != [0xFFFF; N] || bg_b != [0xFFFF; N] {
        let zero = (_mm512_setzero_ps(), _mm512_setzero_ps());
        let (mut a, mut b) = ([zero; N], [zero; N]);
        for j in 0..N {
            a[j] = blur_tap_avx512(a[j], ca[j].1, wk[0], edge, load(rows[0], j));
        }
        for k in 1..last {
            for j in 0..N {
                let tap = load(rows[k], j);
                a[j] = blur_tap_avx512(a[j], ca[j].1, wk[k], edge, tap);
                b[j] = blur_tap_avx512(b[j], cb[j].1, wk[k - 1], edge, tap);
            }
        }
        for j in 0..N {
            b[j] = blur_tap_avx512(b[j], cb[j].1, wk[last - 1], edge, load(rows[last], j));
            results[j] = (blur_quotient_avx512(a[j]), blur_quotient_avx512(b[j]));
        }
    }
    for j in 0..N {
        for (dst, result, cv, bg) in [
            (&mut first[16 * j..16 * j + 16], results[j].0, ca[j].0, bg_a[j]),
            (&mut second[16 * j..16 * j + 16], results[j].1, cb[j].0, bg_b[j]),
        ] {
            let result = match bg {
                0 => result,
                // All background: every pixel passes through.
                0xFFFF => _mm512_div_ps(cv, v_max),
                _ => _mm512_mask_div_ps(result, bg, cv, v_max),
            };
            store(dst, result);
        }
    }
}

/// The horizontal blur of the `w`-pixel row at `row` in 16-pixel blocks from x = 0, as
/// [`blur_blocks_avx512`] with tap k of the pixel at x at `x − back + k·stride` clamped
/// to the row (the scalar [`crate::pixel::blur::blur_pixel`]'s clamp): the row's values and
/// keys are converted to f32, edge-replicated, once per chunk of blocks rather than once per
/// tap.
/// Returns the first x not done (the row's last `w mod 16` pixels).
///
/// # Safety
/// The CPU must have AVX-512 F/BW/CD/DQ/VL and FMA.
#[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
pub(in crate::kernels) unsafe fn blur_row_h_avx512<O: BlurOutput>(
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
    let (mut x, hi) = (0, w);
    let mut wk = [_mm512_setzero_ps(); 2 * MAX_BLUR_RADIUS as usize + 1];
    for (w, &v) in wk.iter_mut().zip(weights) {
        *w = _mm512_set1_ps(v);
    }
    let wk = &wk[..weights.len()];
    let edge = _mm512_set1_ps(edge);
    let mut fv = [0.0f32; ROW_CHUNK + ROW_REACH + 16];
    let mut fk = [0.0f32; ROW_CHUNK + ROW_REACH + 16];
    let (vp, kp) = (vis.as_ptr(), keys.as_ptr());
    while x + 16 <= hi {
        let blocks = ((hi - x) / 16).min(ROW_CHUNK / 16);
        // Row positions x − back ..= x + 16·blocks − 1 + back, clamped to the row, as f32.
        let count = 16 * blocks + 2 * back;
        let mut i = 0;
        while i < count {
            let p = (x + i).wrapping_sub(back);
            if x + i >= back && p + 16 <= w {
                // SAFETY: row + p + 16 ≤ row + w, inside both slices; i + 16 ≤ count + 15
                // < fv.len().
                unsafe {
                    let v = _mm512_cvtepi32_ps(_mm512_cvtepu8_epi32(_mm_loadu_si128(vp.add(row + p).cast())));
                    let k =
                        _mm512_cvtepi32_ps(_mm512_cvtepu16_epi32(_mm256_loadu_si256(kp.add(row + p).cast())));
                    _mm512_storeu_ps(fv.as_mut_ptr().add(i), v);
                    _mm512_storeu_ps(fk.as_mut_ptr().add(i), k);
                }
                i += 16;
            } else {
                let p = (x + i).saturating_sub(back).min(w - 1);
                fv[i] = vis[row + p] as f32;
                fk[i] = keys[row + p] as f32;
                i += 1;
            }
        }
        // Blocks in fours, whose sums run side by side; the last few one at a time.
        let mut b = 0;
        while b < blocks {
            let at = x + 16 * b;
            let (fv, fk) = (&fv[16 * b..], &fk[16 * b..]);
            b += if b + 4 <= blocks {
                blur_h_blocks::<4, O>(fv, fk, (back, stride), wk, edge, &mut out[at..at + 64])
            } else {
                blur_h_blocks::<1, O>(fv, fk, (back, stride), wk, edge, &mut out[at..at + 16])
            };
        }
        x += 16 * blocks;
    }
    x
}

/// N 16-pixel blocks of [`blur_row_h_avx512`] from f32 values `fv` and keys `fk` whose
/// first tap of the first pixel is at index 0: the centre is `back` further, tap k at
/// `k·stride`. Returns N.
#[inline]
#[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
fn blur_h_blocks<const N: usize, O: BlurOutput>(
    fv: &[f32],
    fk: &[f32],
    (back, stride): (usize, usize),
    wk: &[__m512],
    edge: __m512,
    out: &mut [O],
) -> usize {
    assert!(fv.len().min(fk.len()) >= 16 * N + back.max((wk.len() - 1) * stride) && out.len() == 16 * N);
    // SAFETY (loads): every index + 16 ≤ 16·N + max(back, (taps − 1)·stride), checked above.
    let ld = |a: &[f32], at: usize| unsafe { _mm512_loadu_ps(a.as_ptr().add(at)) };
    let centres: [(__m512, __m512); N] =
        std::array::from_fn(|j| (ld(fv, 16 * j + back), ld(fk, 16 * j + back)));
    let key_max = _mm512_set1_ps(KEY_MAX as f32);
    let background = centres.map(|(_, kc)| _mm512_cmp_ps_mask::<_CMP_EQ_OQ>(kc, key_max));
    let results = if background == [0xFFFF; N] {
        // All background: every pixel passes through.
        [_mm512_setzero_ps(); N]
    } else {
        let tap = |k: usize, j: usize| {
            let i = 16 * j + k * stride;
            (ld(fv, i), ld(fk, i))
        };
        blur_sums_avx512(centres.map(|(_, kc)| kc), wk, edge, tap)
    };
    let v_max = _mm512_set1_ps(255.0);
    for j in 0..N {
        let (mut result, cv, bg) = (results[j], centres[j].0, background[j]);
        if bg == 0xFFFF {
            result = _mm512_div_ps(cv, v_max);
        } else if bg != 0 {
            result = _mm512_mask_div_ps(result, bg, cv, v_max);
        }
        store(&mut out[16 * j..16 * j + 16], result);
    }
    N
}

/// Stores 16 blurred visibilities as `O`.
#[inline]
#[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
fn store<O: BlurOutput>(dst: &mut [O], v: __m512) {
    if O::PACKED {
        let bytes: &mut [u8] = bytemuck::cast_slice_mut(dst);
        assert_eq!(bytes.len(), 16);
        // SAFETY: `bytes` holds 16 bytes.
        unsafe { _mm_storeu_si128(bytes.as_mut_ptr().cast(), pack_visibility_avx512(v)) };
    } else {
        let values: &mut [f32] = bytemuck::cast_slice_mut(dst);
        assert_eq!(values.len(), 16);
        // SAFETY: `values` holds 16 f32.
        unsafe { _mm512_storeu_ps(values.as_mut_ptr(), v) };
    }
}

/// `pack_visibility` of the leading multiple of 16 values of `src` into `dst`; returns
/// how many were done.
///
/// # Safety
/// The CPU must have AVX-512 F/BW/CD/DQ/VL.
#[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
pub(in crate::kernels) unsafe fn pack_row_avx512(src: &[f32], dst: &mut [u8]) -> usize {
    let mut done = 0;
    for (o, v) in dst.chunks_exact_mut(16).zip(src.chunks_exact(16)) {
        // SAFETY: both chunks hold 16 values.
        unsafe {
            _mm_storeu_si128(
                o.as_mut_ptr().cast(),
                pack_visibility_avx512(_mm512_loadu_ps(v.as_ptr())),
            )
        };
        done += 16;
    }
    done
}

/// `pack_visibility` of 16 lanes, as 16 bytes.
#[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
fn pack_visibility_avx512(a: __m512) -> __m128i {
    let clamped = _mm512_min_ps(_mm512_max_ps(a, _mm512_setzero_ps()), _mm512_set1_ps(1.0));
    _mm512_cvtepi32_epi8(round_unit_range_avx512(_mm512_mul_ps(
        clamped,
        _mm512_set1_ps(255.0),
    )))
}
