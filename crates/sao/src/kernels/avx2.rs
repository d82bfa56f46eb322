//! AVX2 (with FMA) intrinsics where the compiler leaves the lane loops slow: the obscurance
//! block set-up, taps (gathers, variable shifts) and interior store ([`obscurance`]), the blur's block of 8 pixels and
//! its rows ([`blur`]), the pyramid's rows ([`pyramid`]), the conditioning's transposes ([`quantisation`]), and the 8-bit packing. Same operations, same order, multiply-adds fused exactly where the
//! reference fuses them. The lane kernels call these only inside `dispatch!`'s AVX2 wrapper
//! (K = AVX2, L = 8).

use std::arch::x86_64::*;

mod blur;
mod obscurance;
mod pyramid;
mod quantisation;

pub(super) use blur::{blur_pair_v_avx2, blur_row_h_avx2};
pub(super) use obscurance::{quad_rows_avx2, store_block_avx2, tap_sums_avx2};
pub(super) use pyramid::downsample_row_avx2;
pub(super) use quantisation::transpose16_avx2;

use crate::constants::{BLUR_WEIGHT_EPSILON, KEY_MAX};

/// `round_unit_range` of 8 lanes in [0, 2²³]: the whole part plus one where the fraction
/// is at least ½ (the comparison's all-ones lanes are −1).
#[inline]
#[target_feature(enable = "avx2,fma")]
fn round_unit_range_avx2(v: __m256) -> __m256i {
    let whole = _mm256_cvttps_epi32(v);
    let fraction = _mm256_sub_ps(v, _mm256_cvtepi32_ps(whole));
    let up = _mm256_castps_si256(_mm256_cmp_ps::<_CMP_GE_OQ>(fraction, _mm256_set1_ps(0.5)));
    _mm256_sub_epi32(whole, up)
}

/// `clamp(v, 0, 1)·scale` lane-wise, NaN to 0 (`max` returns its second operand for
/// NaN), which the reference's rounding of NaN (0) agrees with.
#[inline]
#[target_feature(enable = "avx2,fma")]
fn unit_scaled_avx2(v: __m256, scale: f32) -> __m256 {
    let clamped = _mm256_min_ps(_mm256_max_ps(v, _mm256_setzero_ps()), _mm256_set1_ps(1.0));
    _mm256_mul_ps(clamped, _mm256_set1_ps(scale))
}

/// `pack_visibility` of 8 values into the first 8 bytes of `dst`, lane-wise.
///
/// # Safety
/// The CPU must have AVX2.
#[target_feature(enable = "avx2,fma")]
pub(super) unsafe fn pack_visibility_avx2(v: &[f32; 8], dst: &mut [u8]) {
    assert!(dst.len() >= 8);
    // SAFETY: `v` holds 8 f32.
    let v = round_unit_range_avx2(unit_scaled_avx2(unsafe { _mm256_loadu_ps(v.as_ptr()) }, 255.0));
    // SAFETY: `dst` holds at least 8 bytes.
    unsafe { _mm_storel_epi64(dst.as_mut_ptr().cast(), bytes_avx2(v)) };
}

/// 8 × i32 in 0..=255 as the low 8 bytes: the packs work per 128-bit half, so the two
/// halves' first four bytes are gathered.
#[inline]
#[target_feature(enable = "avx2,fma")]
fn bytes_avx2(v: __m256i) -> __m128i {
    let words = _mm256_packus_epi32(v, v);
    let bytes = _mm256_packus_epi16(words, words);
    _mm256_castsi256_si128(_mm256_permutevar8x32_epi32(
        bytes,
        _mm256_setr_epi32(0, 4, 0, 0, 0, 0, 0, 0),
    ))
}

/// AVX2 version of `kernels::blur::blur_block` for L = 8.
///
/// # Safety
/// The CPU must have AVX2, `L` must be 8.
#[target_feature(enable = "avx2,fma")]
pub(super) unsafe fn blur_block_avx2<const L: usize>(
    vis: &[u8],
    keys: &[u16],
    centre: usize,
    bases: &[usize],
    weights: &[f32],
    edge: f32,
) -> [f32; L] {
    assert_eq!(L, 8);
    let load = |i: usize| {
        assert!(i + 8 <= vis.len() && i + 8 <= keys.len());
        // SAFETY: checked just above: 8 bytes and 8 u16 from `i`.
        unsafe {
            (
                _mm_loadl_epi64(vis.as_ptr().add(i).cast()),
                _mm_loadu_si128(keys.as_ptr().add(i).cast()),
            )
        }
    };
    let v_max = _mm256_set1_ps(255.0);
    let unpack_v = |v: __m128i| _mm256_cvtepi32_ps(_mm256_cvtepu8_epi32(v));
    let unpack_k = |k: __m128i| _mm256_cvtepi32_ps(_mm256_cvtepu16_epi32(k));
    let (cv, ck) = load(centre);
    let kc = unpack_k(ck);
    let (zero, one) = (_mm256_setzero_ps(), _mm256_set1_ps(1.0));
    let edge = _mm256_set1_ps(edge);
    let abs_mask = _mm256_castsi256_ps(_mm256_set1_epi32(0x7FFF_FFFF));
    let (mut sum, mut total) = (zero, zero);
    for (&base, &wk) in bases.iter().zip(weights) {
        let (tv, tk) = load(base);
        let diff = _mm256_and_ps(_mm256_sub_ps(unpack_k(tk), kc), abs_mask);
        let keep = _mm256_max_ps(_mm256_fnmadd_ps(edge, diff, one), zero);
        let weight = _mm256_mul_ps(_mm256_set1_ps(wk), keep);
        sum = _mm256_fmadd_ps(weight, unpack_v(tv), sum);
        total = _mm256_add_ps(total, weight);
    }
    let blurred = _mm256_div_ps(
        sum,
        _mm256_mul_ps(_mm256_add_ps(total, _mm256_set1_ps(BLUR_WEIGHT_EPSILON)), v_max),
    );
    let background = _mm256_castsi256_ps(_mm256_cmpeq_epi32(
        _mm256_cvtepu16_epi32(ck),
        _mm256_set1_epi32(KEY_MAX as i32),
    ));
    let result = _mm256_blendv_ps(blurred, _mm256_div_ps(unpack_v(cv), v_max), background);
    let mut out = [0.0f32; L];
    // SAFETY: `out` holds 8 f32.
    unsafe { _mm256_storeu_ps(out.as_mut_ptr(), result) };
    out
}
