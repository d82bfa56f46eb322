//! AVX2 (with FMA) intrinsics where the compiler leaves the lane loops slow: the obscurance
//! taps (gathers, variable shifts) and the interior store, the blur's block of 8 pixels and
//! its rows ([`blur`]), the pyramid's rows ([`pyramid`]), and the 8-bit packing. Same operations, same order, multiply-adds fused exactly where the
//! reference fuses them. The lane kernels call these only inside `dispatch!`'s AVX2 wrapper
//! (K = AVX2, L = 8).

use std::arch::x86_64::*;

mod blur;
mod pyramid;

pub(super) use blur::{blur_pair_v_avx2, blur_row_h_avx2};
pub(super) use pyramid::downsample_row_avx2;

use super::{Levels, TapLanes, TapOutput, HORIZON};
use crate::constants::{BACKGROUND_Z, BLUR_WEIGHT_EPSILON, EPSILON, KEY_MAX, LOG_MAX_OFFSET, MAX_MIP_LEVEL};
use crate::pixel::horizon::MAX_ARMS;
use crate::pixel::obscurance::SpiralTap;
use crate::pixel::pyramid::{ZPyramid, SOURCE_OFFSETS};
use crate::uniforms::{SaoUniforms, FLAG_USE_MIP};

/// AVX2 version of `kernels::obscurance::tap_sums` for L = 8: Σ falloff, or with
/// [`HORIZON`] each arm's highest horizon.
///
/// # Safety
/// The CPU must have AVX2, and `L` must be 8.
#[target_feature(enable = "avx2,fma")]
pub(super) unsafe fn tap_sums_avx2<const L: usize, const F: u32, const RULE: bool>(
    u: &SaoUniforms,
    taps: &[SpiralTap],
    zs: &ZPyramid,
    levels: &Levels,
    p: &TapLanes<L>,
) -> TapOutput<L> {
    assert_eq!(L, 8);
    // The source gather below reads `sources` only without the rule.
    assert!(if RULE { levels.rule } else { zs.has_sources() });
    // SAFETY (loads and stores below): L = 8 f32 lanes, one __m256.
    let ld = |a: &[f32; L]| unsafe { _mm256_loadu_ps(a.as_ptr()) };
    let (disk_cos, disk_sin, disk) = (ld(&p.disk_cos), ld(&p.disk_sin), ld(&p.disk));
    let (cx, cy, cz) = (ld(&p.c[0]), ld(&p.c[1]), ld(&p.c[2]));
    let (nx, ny, nz) = (ld(&p.n[0]), ld(&p.n[1]), ld(&p.n[2]));
    let xi = _mm256_add_epi32(_mm256_set1_epi32(p.x), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
    let yi = _mm256_set1_epi32(p.y);
    // SAFETY: 8 i32 are one __m256i.
    let tables = |t: &[i32; 8]| unsafe { _mm256_loadu_si256(t.as_ptr().cast()) };
    let widths = tables(&levels.width);
    let last_xs = tables(&levels.last_x);
    let last_ys = tables(&levels.last_y);
    let offsets = tables(&levels.offset.map(|o| o as i32));
    let base = _mm256_set1_epi32(levels.sources_base as i32);
    let (pi0, pi1, pi2, pi3) = (
        _mm256_set1_ps(u.proj_info[0]),
        _mm256_set1_ps(u.proj_info[1]),
        _mm256_set1_ps(u.proj_info[2]),
        _mm256_set1_ps(u.proj_info[3]),
    );
    let ortho = u.is_orthographic();
    let use_mip = u.flags & FLAG_USE_MIP != 0;
    let (zero, half, one) = (_mm256_setzero_ps(), _mm256_set1_ps(0.5), _mm256_set1_ps(1.0));
    let izero = _mm256_setzero_si256();
    let exp_bias = _mm256_set1_epi32(127 + LOG_MAX_OFFSET);
    let max_mip = _mm256_set1_epi32(MAX_MIP_LEVEL as i32);
    let lo16 = _mm256_set1_epi32(0xFFFF);
    let (r2, inv_r2, bias) = (
        _mm256_set1_ps(u.radius_sq),
        _mm256_set1_ps(u.inv_radius_sq),
        _mm256_set1_ps(u.bias),
    );
    let eps = _mm256_set1_ps(EPSILON);
    let all = zs.all_levels().as_ptr();
    let sources = zs.sources().as_ptr();
    // SOURCE_OFFSETS of level m for parities (x, y) = (0, 1) and (1, 0), as (x, y)
    // halves: the rule's constant is their sum weighted by the parities (that of (1, 1)
    // is the sum of both).
    let rule_table = |k: usize| {
        let t: [i32; 8] = std::array::from_fn(|m| SOURCE_OFFSETS.get(4 * m + k).map_or(0, |&o| o as i32));
        // SAFETY: 8 i32 are one __m256i.
        unsafe { _mm256_loadu_si256(t.as_ptr().cast()) }
    };
    let (rule_y, rule_x) = (rule_table(1), rule_table(2));
    let one_i = _mm256_set1_epi32(1);
    // As in the AVX-512 version: truncation alone equals tap_offset here.
    let offset = |v: __m256| _mm256_cvttps_epi32(v);
    // Tap t's z and source pixel, gathered two taps ahead of the arithmetic (as in the
    // AVX-512 loop).
    let fetch = |t: &SpiralTap| {
        let (tx, ty) = (_mm256_set1_ps(t.x), _mm256_set1_ps(t.y));
        let px = _mm256_add_epi32(
            xi,
            offset(_mm256_sub_ps(
                _mm256_mul_ps(tx, disk_cos),
                _mm256_mul_ps(ty, disk_sin),
            )),
        );
        let py = _mm256_add_epi32(
            yi,
            offset(_mm256_add_ps(
                _mm256_mul_ps(ty, disk_cos),
                _mm256_mul_ps(tx, disk_sin),
            )),
        );
        let ss_r = _mm256_mul_ps(_mm256_set1_ps(t.alpha), disk);
        let m = if use_mip {
            // ss_r ≥ +0: no sign bit above the exponent.
            let e = _mm256_srli_epi32::<23>(_mm256_castps_si256(ss_r));
            _mm256_min_epi32(_mm256_max_epi32(_mm256_sub_epi32(e, exp_bias), izero), max_mip)
        } else {
            izero
        };
        let lw = _mm256_permutevar8x32_epi32(widths, m);
        let mx = _mm256_min_epi32(
            _mm256_max_epi32(_mm256_srav_epi32(px, m), izero),
            _mm256_permutevar8x32_epi32(last_xs, m),
        );
        let my = _mm256_min_epi32(
            _mm256_max_epi32(_mm256_srav_epi32(py, m), izero),
            _mm256_permutevar8x32_epi32(last_ys, m),
        );
        let idx = _mm256_add_epi32(
            _mm256_permutevar8x32_epi32(offsets, m),
            _mm256_add_epi32(_mm256_mullo_epi32(my, lw), mx),
        );
        // SAFETY: mx < lw and my < lh, so idx lies inside level m of `all`.
        let zq = unsafe { _mm256_i32gather_ps::<4>(all, idx) };
        let own = _mm256_or_si256(mx, _mm256_slli_epi32::<16>(my));
        let packed = if RULE {
            // The source by the rotated-grid rule (the caller checked that it holds), on
            // (x, y) halves: (x, y)·2^m (each stays below 2¹⁶) plus the level's constant
            // for (x & 1, y & 1).
            let odd_x = _mm256_sub_epi32(izero, _mm256_and_si256(mx, one_i));
            let odd_y = _mm256_sub_epi32(izero, _mm256_and_si256(my, one_i));
            let rule = _mm256_add_epi32(
                _mm256_and_si256(_mm256_permutevar8x32_epi32(rule_y, m), odd_y),
                _mm256_and_si256(_mm256_permutevar8x32_epi32(rule_x, m), odd_x),
            );
            _mm256_add_epi32(_mm256_sllv_epi32(own, m), rule)
        } else {
            let deep = _mm256_cmpgt_epi32(m, izero);
            // SAFETY: for m ≥ 1, idx − offset(1) indexes `sources` (levels 1..=5).
            unsafe {
                _mm256_mask_i32gather_epi32::<4>(own, sources.cast(), _mm256_sub_epi32(idx, base), deep)
            }
        };
        (zq, packed)
    };
    let (fade_add, neg_fade_mul) = (
        _mm256_set1_ps(u.horizon_fade_add),
        _mm256_set1_ps(u.horizon_neg_fade_mul),
    );
    let arms = (u.arms as usize).max(1);
    let mut acc = [zero; MAX_ARMS];
    let mut arm = 0;
    let Some(first) = taps.first() else {
        return [[0.0; L]; MAX_ARMS];
    };
    let mut next = fetch(first);
    let mut after = taps.get(1).map(&fetch).unwrap_or(next);
    for i in 0..taps.len() {
        let (zq, packed) = next;
        next = after;
        if let Some(t) = taps.get(i + 2) {
            after = fetch(t);
        }
        let sx = _mm256_cvtepi32_ps(_mm256_and_si256(packed, lo16));
        let sy = _mm256_cvtepi32_ps(_mm256_srli_epi32::<16>(packed));
        // u.tap_vector and tap_dots.
        let ax = _mm256_fmadd_ps(_mm256_add_ps(sx, half), pi0, pi2);
        let ay = _mm256_fmadd_ps(_mm256_add_ps(sy, half), pi1, pi3);
        let scale = if ortho { one } else { zq };
        let vx = _mm256_fmsub_ps(ax, scale, cx);
        let vy = _mm256_fmsub_ps(ay, scale, cy);
        let vz = _mm256_sub_ps(zq, cz);
        let vv = _mm256_fmadd_ps(vx, vx, _mm256_fmadd_ps(vy, vy, _mm256_mul_ps(vz, vz)));
        let vn_b = _mm256_fmadd_ps(vx, nx, _mm256_fmadd_ps(vy, ny, _mm256_fmsub_ps(vz, nz, bias)));
        if F == HORIZON {
            // horizon_candidate, then raise (max returns its second operand for NaN).
            let w = _mm256_min_ps(
                _mm256_max_ps(_mm256_fmadd_ps(vv, neg_fade_mul, fade_add), zero),
                one,
            );
            let signed = _mm256_mul_ps(vn_b, _mm256_andnot_ps(_mm256_set1_ps(-0.0), vn_b));
            let candidate = _mm256_mul_ps(_mm256_mul_ps(w, w), _mm256_div_ps(signed, vv));
            acc[arm] = _mm256_max_ps(candidate, acc[arm]);
            arm = if arm + 1 == arms { 0 } else { arm + 1 };
            continue;
        }
        let inside = |vv| _mm256_and_ps(_mm256_cmp_ps::<_CMP_LT_OQ>(vv, r2), one);
        let (a, b) = falloff_factors!(
            F,
            (vv, vn_b),
            (r2, inv_r2, eps, zero, one),
            [
                _mm256_add_ps,
                _mm256_sub_ps,
                _mm256_mul_ps,
                _mm256_div_ps,
                _mm256_max_ps,
                _mm256_set1_ps
            ],
            inside
        );
        // falloff_kernel's factors, the product fused into the sum.
        acc[0] = _mm256_fmadd_ps(a, b, acc[0]);
    }
    let mut out = [[0.0f32; L]; MAX_ARMS];
    for (o, a) in out.iter_mut().zip(&acc).take(if F == HORIZON { arms } else { 1 }) {
        // SAFETY: `o` holds 8 f32.
        unsafe { _mm256_storeu_ps(o.as_mut_ptr(), *a) };
    }
    out
}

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

/// The interior store of `kernels::obscurance::obscurance_quad_row` for L = 8:
/// `pack_visibility` and `pack_key` lane-wise, background pixels keep 255 and 65535.
///
/// # Safety
/// The CPU must have AVX2, and `L` must be 8.
#[target_feature(enable = "avx2,fma")]
pub(super) unsafe fn store_block_avx2<const L: usize>(
    a: &[f32; L],
    z: &[f32; L],
    key_far_z: f32,
    vis: &mut [u8; L],
    key: &mut [u16; L],
) {
    assert_eq!(L, 8);
    // SAFETY: both hold 8 f32.
    let (av, zv) = unsafe { (_mm256_loadu_ps(a.as_ptr()), _mm256_loadu_ps(z.as_ptr())) };
    let background = _mm256_castps_si256(_mm256_cmp_ps::<_CMP_LE_OQ>(zv, _mm256_set1_ps(BACKGROUND_Z)));
    let v = round_unit_range_avx2(unit_scaled_avx2(av, 255.0));
    let k = round_unit_range_avx2(unit_scaled_avx2(
        _mm256_div_ps(zv, _mm256_set1_ps(key_far_z)),
        65535.0,
    ));
    let v = _mm256_blendv_epi8(v, _mm256_set1_epi32(255), background);
    let k = _mm256_blendv_epi8(k, _mm256_set1_epi32(KEY_MAX as i32), background);
    // Keys to 16 bits: the pack works per 128-bit half, so the halves' first four words
    // are gathered.
    let order = _mm256_setr_epi32(0, 1, 4, 5, 0, 0, 0, 0);
    let keys = _mm256_permutevar8x32_epi32(_mm256_packus_epi32(k, k), order);
    // SAFETY: `key` holds 8 u16 and `vis` 8 bytes.
    unsafe {
        _mm_storeu_si128(key.as_mut_ptr().cast(), _mm256_castsi256_si128(keys));
        _mm_storel_epi64(vis.as_mut_ptr().cast(), bytes_avx2(v));
    }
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
