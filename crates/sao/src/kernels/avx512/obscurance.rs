//! The obscurance pass on AVX-512: a whole block of 16 pixels by two rows
//! ([`crate::kernels::obscurance`]'s `quad_rows`), its taps, and its interior store.

use std::arch::x86_64::*;

use super::round_unit_range_avx512;
use crate::constants::{
    BACKGROUND_Z, EPSILON, KEY_MAX, LOG_MAX_OFFSET, MAX_DISK_RADIUS, MAX_MIP_LEVEL, QUAD_FILTER_MAX_DZ,
};
use crate::kernels::{Levels, TapLanes, TapOutput, HORIZON};
use crate::pixel::horizon::MAX_ARMS;
use crate::pixel::obscurance::SpiralTap;
use crate::pixel::pyramid::{ZPyramid, SOURCE_OFFSETS};
use crate::uniforms::{SaoUniforms, FLAG_QUAD_FILTER, FLAG_USE_MIP};

/// AVX-512 version of `kernels::obscurance::quad_rows` for L = 16: the same operations in
/// the same order (positions, fine derivatives, normals, disk, rotation, taps, quad filter).
///
/// # Safety
/// The CPU must have AVX-512 F/BW/CD/DQ/VL, and `L` must be 16.
#[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
pub(in crate::kernels) unsafe fn quad_rows_avx512<const L: usize, const F: u32>(
    u: &SaoUniforms,
    taps: &[SpiralTap],
    zs: &ZPyramid,
    levels: &Levels,
    xb: usize,
    y0: usize,
) -> [[f32; L]; 2] {
    assert_eq!(L, 16);
    let w = u.width();
    let z0 = zs.level(0);
    let pi = u.proj_info;
    let ortho = u.is_orthographic();
    let (zero, half, one) = (_mm512_setzero_ps(), _mm512_set1_ps(0.5), _mm512_set1_ps(1.0));
    let lane = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
    let xs = _mm512_add_epi32(_mm512_set1_epi32(xb as i32), lane);
    // u.position, unfused.
    let ax = _mm512_add_ps(
        _mm512_mul_ps(_mm512_add_ps(_mm512_cvtepi32_ps(xs), half), _mm512_set1_ps(pi[0])),
        _mm512_set1_ps(pi[2]),
    );
    // Lane l's quad partners: l | 1 and l & !1 (within each group of four lanes).
    let odd = |v: __m512| _mm512_permute_ps::<0xF5>(v);
    let even = |v: __m512| _mm512_permute_ps::<0xA0>(v);

    let mut z = [zero; 2];
    let mut c = [[zero; 3]; 2];
    for r in 0..2 {
        let row = &z0[(y0 + r) * w + xb..][..L];
        // SAFETY: `row` holds 16 f32.
        z[r] = unsafe { _mm512_loadu_ps(row.as_ptr()) };
        let sy = (y0 + r) as f32 + 0.5;
        let ay = _mm512_set1_ps(sy * pi[1] + pi[3]);
        let scale = if ortho { one } else { z[r] };
        c[r] = [_mm512_mul_ps(scale, ax), _mm512_mul_ps(scale, ay), z[r]];
    }
    let dy: [__m512; 3] = std::array::from_fn(|k| _mm512_sub_ps(c[1][k], c[0][k]));
    let dx: [[__m512; 3]; 2] =
        std::array::from_fn(|r| std::array::from_fn(|k| _mm512_sub_ps(odd(c[r][k]), even(c[r][k]))));

    let sign = _mm512_set1_epi32(i32::MIN);
    let bg_z = _mm512_set1_ps(BACKGROUND_Z);
    let background = z.map(|z| _mm512_cmp_ps_mask::<_CMP_LE_OQ>(z, bg_z));
    let mut a = [one; 2];
    for r in 0..2 {
        let y = (y0 + r) as u32;
        if background[r] == 0xFFFF {
            // All background (sky): the taps' sums would be replaced by 1 anyway.
            continue;
        }
        let n = normal_lanes!(
            (dy, dx[r]),
            [
                _mm512_sub_ps,
                _mm512_mul_ps,
                _mm512_add_ps,
                _mm512_sqrt_ps,
                _mm512_div_ps
            ],
            (zero, one),
            |len, v, fallback| _mm512_mask_blend_ps(_mm512_cmp_ps_mask::<_CMP_GT_OQ>(len, zero), fallback, v)
        );
        let disk = if ortho {
            _mm512_set1_ps(u.proj_scale * u.radius)
        } else {
            _mm512_div_ps(_mm512_set1_ps(-u.proj_scale * u.radius), z[r])
        };
        let disk = _mm512_min_ps(disk, _mm512_set1_ps(MAX_DISK_RADIUS));

        // cos_sin_turns(pixel_turns(u, x, y)), lane-wise.
        let (quadrant, sin_t, cos_t) = rotation_lanes!(
            (xs, _mm512_set1_epi32(y as i32), u.frame_turns),
            [
                _mm512_add_epi32,
                _mm512_xor_si512,
                _mm512_mullo_epi32,
                _mm512_and_si512,
                _mm512_sub_epi32,
                _mm512_set1_epi32
            ],
            (|v| _mm512_srli_epi32::<30>(v), _mm512_cvtepi32_ps),
            [_mm512_add_ps, _mm512_mul_ps, _mm512_set1_ps]
        );
        let odd_q = _mm512_test_epi32_mask(quadrant, _mm512_set1_epi32(1));
        let neg_cos = _mm512_test_epi32_mask(
            _mm512_add_epi32(quadrant, _mm512_set1_epi32(1)),
            _mm512_set1_epi32(2),
        );
        let neg_sin = _mm512_test_epi32_mask(quadrant, _mm512_set1_epi32(2));
        let flip = |v: __m512, k: __mmask16| {
            _mm512_castsi512_ps(_mm512_mask_xor_epi32(
                _mm512_castps_si512(v),
                k,
                _mm512_castps_si512(v),
                sign,
            ))
        };
        let cos_phi = flip(_mm512_mask_blend_ps(odd_q, cos_t, sin_t), neg_cos);
        let sin_phi = flip(_mm512_mask_blend_ps(odd_q, sin_t, cos_t), neg_sin);

        let mut lanes = TapLanes::<L> {
            x: xb as i32,
            y: y as i32,
            disk_cos: [0.0; L],
            disk_sin: [0.0; L],
            disk: [0.0; L],
            c: [[0.0; L]; 3],
            n: [[0.0; L]; 3],
        };
        // SAFETY: each destination holds 16 f32.
        unsafe {
            _mm512_storeu_ps(lanes.disk_cos.as_mut_ptr(), _mm512_mul_ps(disk, cos_phi));
            _mm512_storeu_ps(lanes.disk_sin.as_mut_ptr(), _mm512_mul_ps(disk, sin_phi));
            _mm512_storeu_ps(lanes.disk.as_mut_ptr(), disk);
            for k in 0..3 {
                _mm512_storeu_ps(lanes.c[k].as_mut_ptr(), c[r][k]);
                _mm512_storeu_ps(lanes.n[k].as_mut_ptr(), n[k]);
            }
        }
        // SAFETY: the caller's contract (AVX-512, L = 16); packed taps only where they fit.
        let sum = unsafe {
            if packed_taps_fit(levels, disk) {
                tap_sums_avx512::<L, F, true, true>(u, taps, zs, levels, &lanes)
            } else if levels.rule {
                tap_sums_avx512::<L, F, false, true>(u, taps, zs, levels, &lanes)
            } else {
                tap_sums_avx512::<L, F, false, false>(u, taps, zs, levels, &lanes)
            }
        };
        // SAFETY: `sum[0]` holds 16 f32.
        let sum = unsafe { _mm512_loadu_ps(sum[0].as_ptr()) };
        let visible = _mm512_max_ps(
            _mm512_sub_ps(one, _mm512_mul_ps(sum, _mm512_set1_ps(u.obscurance_scale))),
            zero,
        );
        a[r] = _mm512_mask_blend_ps(background[r], visible, one);
    }
    if u.flags & FLAG_QUAD_FILTER != 0 {
        let max_dz = _mm512_set1_ps(QUAD_FILTER_MAX_DZ);
        let steps = _mm512_setr_ps(
            -0.5, 0.5, -0.5, 0.5, -0.5, 0.5, -0.5, 0.5, -0.5, 0.5, -0.5, 0.5, -0.5, 0.5, -0.5, 0.5,
        );
        for r in 0..2 {
            let da = _mm512_sub_ps(odd(a[r]), even(a[r]));
            let flat = _mm512_cmp_ps_mask::<_CMP_LT_OQ>(_mm512_abs_ps(dx[r][2]), max_dz);
            a[r] = _mm512_mask_blend_ps(flat, a[r], _mm512_sub_ps(a[r], _mm512_mul_ps(da, steps)));
        }
        let flat = _mm512_cmp_ps_mask::<_CMP_LT_OQ>(_mm512_abs_ps(dy[2]), max_dz);
        let da = _mm512_sub_ps(a[1], a[0]);
        let a0 = _mm512_sub_ps(a[0], _mm512_mul_ps(da, _mm512_set1_ps(-0.5)));
        let a1 = _mm512_sub_ps(a[1], _mm512_mul_ps(da, half));
        a = [
            _mm512_mask_blend_ps(flat, a[0], a0),
            _mm512_mask_blend_ps(flat, a[1], a1),
        ];
    }
    let mut out = [[0.0f32; L]; 2];
    for r in 0..2 {
        // SAFETY: `out[r]` holds 16 f32.
        unsafe {
            _mm512_storeu_ps(
                out[r].as_mut_ptr(),
                _mm512_mask_blend_ps(background[r], a[r], one),
            )
        };
    }
    out
}

/// Whether [`tap_sums_avx512`] may pack the taps of pixels with disk radii `disk` into
/// 16-bit halves: each offset is at most `disk·(1 + 1e-6)` pixels, so with disks below
/// 16 000 and sides up to 2¹⁴ every unclamped coordinate stays inside ±2¹⁵ (and the
/// pyramid's sources follow the rotated-grid rule: sides of at least 32).
#[inline]
#[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
fn packed_taps_fit(levels: &Levels, disk: __m512) -> bool {
    levels.packable && _mm512_cmp_ps_mask::<_CMP_LT_OQ>(disk, _mm512_set1_ps(16_000.0)) == 0xFFFF
}

/// The interior store of `kernels::obscurance::obscurance_quad_row` for L = 16:
/// `pack_visibility` and `pack_key` lane-wise, background pixels keep 255 and 65535.
///
/// # Safety
/// The CPU must have AVX-512 F/BW/CD/DQ/VL, and `L` must be 16.
#[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
pub(in crate::kernels) unsafe fn store_block_avx512<const L: usize>(
    a: &[f32; L],
    z: &[f32; L],
    key_far_z: f32,
    vis: &mut [u8; L],
    key: &mut [u16; L],
) {
    assert_eq!(L, 16);
    let (zero, one) = (_mm512_setzero_ps(), _mm512_set1_ps(1.0));
    let clamp01 = |v: __m512| _mm512_min_ps(_mm512_max_ps(v, zero), one);
    // SAFETY: both hold 16 f32.
    let (a, z) = unsafe { (_mm512_loadu_ps(a.as_ptr()), _mm512_loadu_ps(z.as_ptr())) };
    let background = _mm512_cmp_ps_mask::<_CMP_LE_OQ>(z, _mm512_set1_ps(BACKGROUND_Z));
    let v = round_unit_range_avx512(_mm512_mul_ps(clamp01(a), _mm512_set1_ps(255.0)));
    let k = round_unit_range_avx512(_mm512_mul_ps(
        clamp01(_mm512_div_ps(z, _mm512_set1_ps(key_far_z))),
        _mm512_set1_ps(65535.0),
    ));
    let v = _mm512_mask_blend_epi32(background, v, _mm512_set1_epi32(255));
    let k = _mm512_mask_blend_epi32(background, k, _mm512_set1_epi32(KEY_MAX as i32));
    // SAFETY: `vis` holds 16 bytes and `key` 16 u16.
    unsafe {
        _mm_storeu_si128(vis.as_mut_ptr().cast(), _mm512_cvtepi32_epi8(v));
        _mm256_storeu_si256(key.as_mut_ptr().cast(), _mm512_cvtepi32_epi16(k));
    }
}

/// [`tap_sums_avx512`] for a block whose lanes the lane kernel set up (the horizon
/// estimator's blocks), packed where the taps fit as in [`quad_rows_avx512`].
///
/// # Safety
/// The CPU must have AVX-512 F/BW/CD/DQ/VL and FMA, and `L` must be 16.
#[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
pub(in crate::kernels) unsafe fn tap_sums_for_block<const L: usize, const F: u32>(
    u: &SaoUniforms,
    taps: &[SpiralTap],
    zs: &ZPyramid,
    levels: &Levels,
    p: &TapLanes<L>,
) -> TapOutput<L> {
    assert_eq!(L, 16);
    // SAFETY: `disk` holds 16 f32; the caller's contract for the rest.
    unsafe {
        if packed_taps_fit(levels, _mm512_loadu_ps(p.disk.as_ptr())) {
            tap_sums_avx512::<L, F, true, true>(u, taps, zs, levels, p)
        } else if levels.rule {
            tap_sums_avx512::<L, F, false, true>(u, taps, zs, levels, p)
        } else {
            tap_sums_avx512::<L, F, false, false>(u, taps, zs, levels, p)
        }
    }
}

/// AVX-512 version of `kernels::obscurance::tap_sums` for L = 16: Σ falloff, or with
/// [`HORIZON`] each arm's highest horizon.
///
/// With `PACKED` the tap addresses are computed on (x, y) pairs of 16-bit halves: one
/// shift, one clamp and one multiply-add per tap for both axes, and the source pixel of
/// a deeper texel comes from the rotated-grid rule ([`SOURCE_OFFSETS`]) instead of a
/// second gather. That is exact only where every unclamped tap coordinate fits in i16,
/// the image's sides in 14 bits and the rule holds for the pyramid, which the caller
/// checks per block with [`packed_taps_fit`].
///
/// # Safety
/// The CPU must have AVX-512 F/BW/CD/DQ/VL and FMA, and `L` must be 16.
#[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
pub(in crate::kernels) unsafe fn tap_sums_avx512<
    const L: usize,
    const F: u32,
    const PACKED: bool,
    const RULE: bool,
>(
    u: &SaoUniforms,
    taps: &[SpiralTap],
    zs: &ZPyramid,
    levels: &Levels,
    p: &TapLanes<L>,
) -> TapOutput<L> {
    assert_eq!(L, 16);
    // The gathers below read `sources` only without the rule.
    assert!(if RULE { levels.rule } else { zs.has_sources() });
    assert!(!PACKED || RULE);
    // SAFETY (loads and stores below): L = 16 f32 lanes, one __m512.
    let ld = |a: &[f32; L]| unsafe { _mm512_loadu_ps(a.as_ptr()) };
    let (disk_cos, disk_sin, disk) = (ld(&p.disk_cos), ld(&p.disk_sin), ld(&p.disk));
    let (cx, cy, cz) = (ld(&p.c[0]), ld(&p.c[1]), ld(&p.c[2]));
    let (nx, ny, nz) = (ld(&p.n[0]), ld(&p.n[1]), ld(&p.n[2]));
    let lane = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
    let xi = _mm512_add_epi32(_mm512_set1_epi32(p.x), lane);
    let yi = _mm512_set1_epi32(p.y);
    let xy = _mm512_or_si512(xi, _mm512_slli_epi32::<16>(yi));
    // SAFETY: 8 i32 are one __m256i.
    let tables = |t: &[i32; 8]| _mm512_castsi256_si512(unsafe { _mm256_loadu_si256(t.as_ptr().cast()) });
    let widths = tables(&levels.width);
    let row_steps = tables(&levels.row_steps);
    let last_xs = tables(&levels.last_x);
    let last_ys = tables(&levels.last_y);
    let last_xys = tables(&levels.last_xy);
    let offsets = tables(&levels.offset.map(|o| o as i32));
    let (pi0, pi1, pi2, pi3) = (
        _mm512_set1_ps(u.proj_info[0]),
        _mm512_set1_ps(u.proj_info[1]),
        _mm512_set1_ps(u.proj_info[2]),
        _mm512_set1_ps(u.proj_info[3]),
    );
    let ortho = u.is_orthographic();
    let use_mip = u.flags & FLAG_USE_MIP != 0;
    let (zero, one) = (_mm512_setzero_ps(), _mm512_set1_ps(1.0));
    let izero = _mm512_setzero_si512();
    let exp_bias = _mm512_set1_epi32(127 + LOG_MAX_OFFSET);
    let max_mip = _mm512_set1_epi32(MAX_MIP_LEVEL as i32);
    let lo16 = _mm512_set1_epi32(0xFFFF);
    // Bits of 2²³ and the float 2²³ − ½: (2²³ + s) − (2²³ − ½) = s + ½ exactly, for the
    // 16-bit source coordinates s, in two operations instead of convert and add.
    let magic = _mm512_set1_epi32(0x4B00_0000);
    let magic_half = _mm512_set1_ps(8_388_608.0 - 0.5);
    let (r2, inv_r2, bias) = (
        _mm512_set1_ps(u.radius_sq),
        _mm512_set1_ps(u.inv_radius_sq),
        _mm512_set1_ps(u.bias),
    );
    let eps = _mm512_set1_ps(EPSILON);
    let all = zs.all_levels().as_ptr();
    // `sources` from level 1's first texel on: indexed by the same idx as `all`, read
    // only by lanes with m ≥ 1, whose idx is at least `sources_base`.
    let sources = zs.sources().as_ptr().wrapping_sub(levels.sources_base as usize);
    // SAFETY: SOURCE_OFFSETS holds 32 u32, two __m512i.
    let (rule_lo, rule_hi) = unsafe {
        let t = SOURCE_OFFSETS.as_ptr().cast::<__m512i>();
        (_mm512_loadu_si512(t), _mm512_loadu_si512(t.add(1)))
    };
    let parities = _mm512_set1_epi32(0x1_0001);
    // Tap t's z (gathered) and source pixel. The loop issues tap i + 2's gather before
    // tap i's arithmetic: the arithmetic then finds its z (nearly) landed instead of
    // waiting for it in the scheduler, where it blocks later taps (measured: the pass
    // is ~7 % faster than in tap order; one tap ahead gave half of that, three no more).
    let fetch = |t: &SpiralTap| {
        let (tx, ty) = (_mm512_set1_ps(t.x), _mm512_set1_ps(t.y));
        // tap_offset: |offset| ≤ disk·(1 + 1e-6) with disk ≤ MAX_DISK_RADIUS, never NaN;
        // truncation alone differs from it only past ±2²⁴, where both clamp to the
        // same edge texel below.
        let ox = _mm512_cvttps_epi32(_mm512_sub_ps(
            _mm512_mul_ps(tx, disk_cos),
            _mm512_mul_ps(ty, disk_sin),
        ));
        let oy = _mm512_cvttps_epi32(_mm512_add_ps(
            _mm512_mul_ps(ty, disk_cos),
            _mm512_mul_ps(tx, disk_sin),
        ));
        let ss_r = _mm512_mul_ps(_mm512_set1_ps(t.alpha), disk);
        let m = if use_mip {
            // ss_r ≥ +0, so the shift leaves the biased exponent alone (no sign bit);
            // max(e − bias, 0) is a saturating 16-bit subtraction (e < 256).
            let e = _mm512_srli_epi32::<23>(_mm512_castps_si512(ss_r));
            _mm512_min_epu32(_mm512_subs_epu16(e, exp_bias), max_mip)
        } else {
            izero
        };
        // The clamped level-m texel as (x, y) 16-bit halves, and its row-major index.
        let (own, row_major, m2) = if PACKED {
            // m in both halves, for the 16-bit shifts.
            let m2 = _mm512_or_si512(m, _mm512_slli_epi32::<16>(m));
            let o = _mm512_ternarylogic_epi32::<0xEA>(ox, lo16, _mm512_slli_epi32::<16>(oy));
            let own = _mm512_min_epi16(
                _mm512_max_epi16(_mm512_srav_epi16(_mm512_add_epi16(o, xy), m2), izero),
                _mm512_permutexvar_epi32(m, last_xys),
            );
            (
                own,
                _mm512_madd_epi16(own, _mm512_permutexvar_epi32(m, row_steps)),
                m2,
            )
        } else {
            let mx = _mm512_min_epi32(
                _mm512_max_epi32(_mm512_srav_epi32(_mm512_add_epi32(xi, ox), m), izero),
                _mm512_permutexvar_epi32(m, last_xs),
            );
            let my = _mm512_min_epi32(
                _mm512_max_epi32(_mm512_srav_epi32(_mm512_add_epi32(yi, oy), m), izero),
                _mm512_permutexvar_epi32(m, last_ys),
            );
            let own = _mm512_or_si512(mx, _mm512_slli_epi32::<16>(my));
            let row_major = if levels.narrow {
                // mx·1 + my·width on the packed pair: one multiply-add of 16-bit halves.
                _mm512_madd_epi16(own, _mm512_permutexvar_epi32(m, row_steps))
            } else {
                _mm512_add_epi32(_mm512_mullo_epi32(my, _mm512_permutexvar_epi32(m, widths)), mx)
            };
            (own, row_major, _mm512_or_si512(m, _mm512_slli_epi32::<16>(m)))
        };
        let idx = _mm512_add_epi32(_mm512_permutexvar_epi32(m, offsets), row_major);
        // SAFETY: the texel lies inside level m, so idx inside `all`.
        let zq = unsafe { _mm512_i32gather_ps::<4>(idx, all.cast()) };
        let source = if RULE {
            // The source by the rotated-grid rule (the caller checked that it holds):
            // (x, y)·2^m plus SOURCE_OFFSETS[4m + 2(x & 1) + (y & 1)], for both halves.
            let rule = _mm512_add_epi32(
                _mm512_slli_epi32::<2>(m),
                _mm512_madd_epi16(_mm512_and_si512(own, parities), _mm512_set1_epi32(2 | 1 << 16)),
            );
            _mm512_add_epi16(
                _mm512_sllv_epi16(own, m2),
                _mm512_permutex2var_epi32(rule_lo, rule, rule_hi),
            )
        } else {
            // Level 0 positions are the clamped pixel itself; deeper levels look it up.
            let deep = _mm512_test_epi32_mask(m, m);
            // SAFETY: lanes with m ≥ 1 read sources[idx − offset(1)], inside levels 1..=5.
            unsafe { _mm512_mask_i32gather_epi32::<4>(own, deep, idx, sources.cast()) }
        };
        (zq, source)
    };
    let (fade_add, neg_fade_mul) = (
        _mm512_set1_ps(u.horizon_fade_add),
        _mm512_set1_ps(u.horizon_neg_fade_mul),
    );
    let arms = (u.arms as usize).max(1);
    let mut acc = [zero; MAX_ARMS];
    let mut arm = 0;
    let Some(first) = taps.first() else {
        return [[0.0; L]; MAX_ARMS];
    };
    // A fetched tap's v·v and v·n − β.
    let dots = |zq: __m512, source: __m512i| {
        let sx = _mm512_castsi512_ps(_mm512_ternarylogic_epi32::<0xEA>(source, lo16, magic));
        let sy = _mm512_castsi512_ps(_mm512_or_si512(_mm512_srli_epi32::<16>(source), magic));
        // u.tap_vector and tap_dots.
        let ax = _mm512_fmadd_ps(_mm512_sub_ps(sx, magic_half), pi0, pi2);
        let ay = _mm512_fmadd_ps(_mm512_sub_ps(sy, magic_half), pi1, pi3);
        let scale = if ortho { one } else { zq };
        let vx = _mm512_fmsub_ps(ax, scale, cx);
        let vy = _mm512_fmsub_ps(ay, scale, cy);
        let vz = _mm512_sub_ps(zq, cz);
        let vv = _mm512_fmadd_ps(vx, vx, _mm512_fmadd_ps(vy, vy, _mm512_mul_ps(vz, vz)));
        let vn_b = _mm512_fmadd_ps(vx, nx, _mm512_fmadd_ps(vy, ny, _mm512_fmsub_ps(vz, nz, bias)));
        (vv, vn_b)
    };
    // horizon_candidate, then raise (max returns its second operand for NaN).
    let raise = |horizon: __m512, (vv, vn_b): (__m512, __m512)| {
        let w = _mm512_min_ps(
            _mm512_max_ps(_mm512_fmadd_ps(vv, neg_fade_mul, fade_add), zero),
            one,
        );
        let signed = _mm512_mul_ps(vn_b, _mm512_abs_ps(vn_b));
        let candidate = _mm512_mul_ps(_mm512_mul_ps(w, w), _mm512_div_ps(signed, vv));
        _mm512_max_ps(candidate, horizon)
    };
    let accumulate = |sum: __m512, (vv, vn_b): (__m512, __m512)| {
        let inside = |vv| _mm512_mask_blend_ps(_mm512_cmp_ps_mask::<_CMP_LT_OQ>(vv, r2), zero, one);
        let (a, b) = falloff_factors!(
            F,
            (vv, vn_b),
            (r2, inv_r2, eps, zero, one),
            [
                _mm512_add_ps,
                _mm512_sub_ps,
                _mm512_mul_ps,
                _mm512_div_ps,
                _mm512_max_ps,
                _mm512_set1_ps
            ],
            inside
        );
        // falloff_kernel's factors, the product fused into the sum.
        _mm512_fmadd_ps(a, b, sum)
    };
    // Fetched taps i and i + 1 (the second unused past the last tap), and tap i − 1's
    // dot products: its falloff joins the sum one tap late, so that the division's
    // latency does not hold the sum's uops in the scheduler either (~2 % faster).
    let mut next = fetch(first);
    let mut after = taps.get(1).map(&fetch).unwrap_or(next);
    let mut prev = None;
    for i in 0..taps.len() {
        let (zq, source) = next;
        next = after;
        if let Some(t) = taps.get(i + 2) {
            after = fetch(t);
        }
        let d = dots(zq, source);
        if F == HORIZON {
            acc[arm] = raise(acc[arm], d);
            arm = if arm + 1 == arms { 0 } else { arm + 1 };
            continue;
        }
        if let Some(p) = prev {
            acc[0] = accumulate(acc[0], p);
        }
        prev = Some(d);
    }
    if let Some(p) = prev {
        acc[0] = accumulate(acc[0], p);
    }
    let mut out = [[0.0f32; L]; MAX_ARMS];
    for (o, a) in out.iter_mut().zip(&acc).take(if F == HORIZON { arms } else { 1 }) {
        // SAFETY: `o` holds 16 f32.
        unsafe { _mm512_storeu_ps(o.as_mut_ptr(), *a) };
    }
    out
}
