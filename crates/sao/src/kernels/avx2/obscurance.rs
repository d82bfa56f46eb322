//! The obscurance pass on AVX2: a whole block of 8 pixels by two rows
//! ([`crate::kernels::obscurance`]'s `quad_rows`, as `super::super::avx512` does it in 16
//! lanes), its taps (gathers, variable shifts) and its interior store.

use std::arch::x86_64::*;

use super::{bytes_avx2, round_unit_range_avx2, unit_scaled_avx2};
use crate::constants::{
    BACKGROUND_Z, EPSILON, KEY_MAX, LOG_MAX_OFFSET, MAX_DISK_RADIUS, MAX_MIP_LEVEL, QUAD_FILTER_MAX_DZ,
};
use crate::kernels::{Levels, TapLanes, TapOutput, HORIZON};
use crate::pixel::horizon::MAX_ARMS;
use crate::pixel::obscurance::SpiralTap;
use crate::pixel::pyramid::{ZPyramid, SOURCE_OFFSETS};
use crate::uniforms::{SaoUniforms, FLAG_QUAD_FILTER, FLAG_USE_MIP};

/// AVX2 version of `kernels::obscurance::quad_rows` for L = 8 and the falloff estimators:
/// the same operations in the same order (positions, fine derivatives, normals, disk,
/// rotation, taps, quad filter), where the lane kernel's loops left the rotation's hash
/// and polynomial, and the lanes' assembly, to scalar code.
///
/// # Safety
/// The CPU must have AVX2 and FMA, and `L` must be 8.
#[target_feature(enable = "avx2,fma")]
pub(in crate::kernels) unsafe fn quad_rows_avx2<const L: usize, const F: u32>(
    u: &SaoUniforms,
    taps: &[SpiralTap],
    zs: &ZPyramid,
    levels: &Levels,
    xb: usize,
    y0: usize,
) -> [[f32; L]; 2] {
    assert_eq!(L, 8);
    assert!(
        F != HORIZON,
        "the horizon estimator's blocks take the lane kernel"
    );
    let w = u.width();
    let z0 = zs.level(0);
    let pi = u.proj_info;
    let ortho = u.is_orthographic();
    let (zero, half, one) = (_mm256_setzero_ps(), _mm256_set1_ps(0.5), _mm256_set1_ps(1.0));
    let sign = _mm256_set1_ps(-0.0);
    let xs = _mm256_add_epi32(
        _mm256_set1_epi32(xb as i32),
        _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7),
    );
    // u.position, unfused.
    let ax = _mm256_add_ps(
        _mm256_mul_ps(_mm256_add_ps(_mm256_cvtepi32_ps(xs), half), _mm256_set1_ps(pi[0])),
        _mm256_set1_ps(pi[2]),
    );
    // Lane l's quad partners: l | 1 and l & !1 (within each group of four lanes).
    let odd = |v: __m256| _mm256_permute_ps::<0xF5>(v);
    let even = |v: __m256| _mm256_permute_ps::<0xA0>(v);

    let mut z = [zero; 2];
    let mut c = [[zero; 3]; 2];
    for r in 0..2 {
        let row = &z0[(y0 + r) * w + xb..][..L];
        // SAFETY: `row` holds 8 f32.
        z[r] = unsafe { _mm256_loadu_ps(row.as_ptr()) };
        let sy = (y0 + r) as f32 + 0.5;
        let ay = _mm256_set1_ps(sy * pi[1] + pi[3]);
        let scale = if ortho { one } else { z[r] };
        c[r] = [_mm256_mul_ps(scale, ax), _mm256_mul_ps(scale, ay), z[r]];
    }
    let dy: [__m256; 3] = std::array::from_fn(|k| _mm256_sub_ps(c[1][k], c[0][k]));
    let dx: [[__m256; 3]; 2] =
        std::array::from_fn(|r| std::array::from_fn(|k| _mm256_sub_ps(odd(c[r][k]), even(c[r][k]))));

    let bg_z = _mm256_set1_ps(BACKGROUND_Z);
    let background = z.map(|z| _mm256_cmp_ps::<_CMP_LE_OQ>(z, bg_z));
    let mut a = [one; 2];
    for r in 0..2 {
        let y = (y0 + r) as u32;
        if _mm256_movemask_ps(background[r]) == 0xFF {
            // All background (sky): the taps' sums would be replaced by 1 anyway.
            continue;
        }
        let n = normal_lanes!(
            (dy, dx[r]),
            [
                _mm256_sub_ps,
                _mm256_mul_ps,
                _mm256_add_ps,
                _mm256_sqrt_ps,
                _mm256_div_ps
            ],
            (zero, one),
            |len, v, fallback| _mm256_blendv_ps(fallback, v, _mm256_cmp_ps::<_CMP_GT_OQ>(len, zero))
        );
        let disk = if ortho {
            _mm256_set1_ps(u.proj_scale * u.radius)
        } else {
            _mm256_div_ps(_mm256_set1_ps(-u.proj_scale * u.radius), z[r])
        };
        let disk = _mm256_min_ps(disk, _mm256_set1_ps(MAX_DISK_RADIUS));

        // cos_sin_turns(pixel_turns(u, x, y)), lane-wise.
        let (quadrant, sin_t, cos_t) = rotation_lanes!(
            (xs, _mm256_set1_epi32(y as i32), u.frame_turns),
            [
                _mm256_add_epi32,
                _mm256_xor_si256,
                _mm256_mullo_epi32,
                _mm256_and_si256,
                _mm256_sub_epi32,
                _mm256_set1_epi32
            ],
            (|v| _mm256_srli_epi32::<30>(v), _mm256_cvtepi32_ps),
            [_mm256_add_ps, _mm256_mul_ps, _mm256_set1_ps]
        );
        // Lanes where bit `b` of `v` is set, as an all-ones mask.
        let bit = |v: __m256i, b: i32| {
            let b = _mm256_set1_epi32(b);
            _mm256_castsi256_ps(_mm256_cmpeq_epi32(_mm256_and_si256(v, b), b))
        };
        let odd_q = bit(quadrant, 1);
        let neg_cos = bit(_mm256_add_epi32(quadrant, _mm256_set1_epi32(1)), 2);
        let neg_sin = bit(quadrant, 2);
        let flip = |v: __m256, k: __m256| _mm256_xor_ps(v, _mm256_and_ps(k, sign));
        let cos_phi = flip(_mm256_blendv_ps(cos_t, sin_t, odd_q), neg_cos);
        let sin_phi = flip(_mm256_blendv_ps(sin_t, cos_t, odd_q), neg_sin);

        let mut lanes = TapLanes::<L> {
            x: xb as i32,
            y: y as i32,
            disk_cos: [0.0; L],
            disk_sin: [0.0; L],
            disk: [0.0; L],
            c: [[0.0; L]; 3],
            n: [[0.0; L]; 3],
        };
        // SAFETY: each destination holds 8 f32.
        unsafe {
            _mm256_storeu_ps(lanes.disk_cos.as_mut_ptr(), _mm256_mul_ps(disk, cos_phi));
            _mm256_storeu_ps(lanes.disk_sin.as_mut_ptr(), _mm256_mul_ps(disk, sin_phi));
            _mm256_storeu_ps(lanes.disk.as_mut_ptr(), disk);
            for k in 0..3 {
                _mm256_storeu_ps(lanes.c[k].as_mut_ptr(), c[r][k]);
                _mm256_storeu_ps(lanes.n[k].as_mut_ptr(), n[k]);
            }
        }
        // SAFETY: the caller's contract (AVX2 and FMA, L = 8).
        let sum = unsafe {
            if levels.rule {
                tap_sums_avx2::<L, F, true>(u, taps, zs, levels, &lanes)
            } else {
                tap_sums_avx2::<L, F, false>(u, taps, zs, levels, &lanes)
            }
        };
        // SAFETY: `sum[0]` holds 8 f32.
        let sum = unsafe { _mm256_loadu_ps(sum[0].as_ptr()) };
        let visible = _mm256_max_ps(
            _mm256_sub_ps(one, _mm256_mul_ps(sum, _mm256_set1_ps(u.obscurance_scale))),
            zero,
        );
        a[r] = _mm256_blendv_ps(visible, one, background[r]);
    }
    if u.flags & FLAG_QUAD_FILTER != 0 {
        let max_dz = _mm256_set1_ps(QUAD_FILTER_MAX_DZ);
        let steps = _mm256_setr_ps(-0.5, 0.5, -0.5, 0.5, -0.5, 0.5, -0.5, 0.5);
        let flat = |d: __m256| _mm256_cmp_ps::<_CMP_LT_OQ>(_mm256_andnot_ps(sign, d), max_dz);
        for r in 0..2 {
            let da = _mm256_sub_ps(odd(a[r]), even(a[r]));
            let filtered = _mm256_sub_ps(a[r], _mm256_mul_ps(da, steps));
            a[r] = _mm256_blendv_ps(a[r], filtered, flat(dx[r][2]));
        }
        let flat = flat(dy[2]);
        let da = _mm256_sub_ps(a[1], a[0]);
        let a0 = _mm256_sub_ps(a[0], _mm256_mul_ps(da, _mm256_set1_ps(-0.5)));
        let a1 = _mm256_sub_ps(a[1], _mm256_mul_ps(da, half));
        a = [_mm256_blendv_ps(a[0], a0, flat), _mm256_blendv_ps(a[1], a1, flat)];
    }
    let mut out = [[0.0f32; L]; 2];
    for r in 0..2 {
        // SAFETY: `out[r]` holds 8 f32.
        unsafe { _mm256_storeu_ps(out[r].as_mut_ptr(), _mm256_blendv_ps(a[r], one, background[r])) };
    }
    out
}

/// AVX2 version of `kernels::obscurance::tap_sums` for L = 8: Σ falloff, or with
/// [`HORIZON`] each arm's highest horizon.
///
/// # Safety
/// The CPU must have AVX2, and `L` must be 8.
#[target_feature(enable = "avx2,fma")]
pub(in crate::kernels) unsafe fn tap_sums_avx2<const L: usize, const F: u32, const RULE: bool>(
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

/// The interior store of `kernels::obscurance::obscurance_quad_row` for L = 8:
/// `pack_visibility` and `pack_key` lane-wise, background pixels keep 255 and 65535.
///
/// # Safety
/// The CPU must have AVX2, and `L` must be 8.
#[target_feature(enable = "avx2,fma")]
pub(in crate::kernels) unsafe fn store_block_avx2<const L: usize>(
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
