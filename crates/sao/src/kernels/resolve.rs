//! The full-size resolve passes, half resolution's upsample and temporal accumulation, one row
//! at a time. Their per-pixel functions ([`crate::upsample`], [`crate::temporal`]) are the
//! reference; here they are compiled for the instruction set, so that their fused
//! multiply-adds are instructions rather than library calls; the upsample runs lane-wise
//! (its taps are 2×2-regular, so a row's samples need no gathers). The operations are the
//! same, in the same order, so the bits are.

#[cfg(target_arch = "x86_64")]
use super::{avx512, AVX2, AVX512};
use crate::constants::{BACKGROUND_Z, KEY_MAX};
use crate::key::{pack_key, pack_visibility};
use crate::temporal::{accumulate_row, HistoryTexel, TemporalUniforms};
use crate::uniforms::SaoUniforms;
use crate::upsample::{half_size, upsample_span};

fn upsample_row<const L: usize, const K: u8>(
    u: &SaoUniforms,
    half: &[u8],
    half_keys: &[u16],
    z: &[f32],
    y: usize,
    row: &mut [f32],
    row_u8: &mut [u8],
) {
    let (w, h) = (u.width(), u.height());
    let g = u.guard_band as usize;
    let (hw, hh) = half_size(w, h);
    let (j0, j1) = (y / 2, (y / 2 + 1).min(hh - 1));
    let fy = if y & 1 == 1 { 0.5f32 } else { 0.0 };
    let rows_ok = y >= g && y < h - g;
    // upsample_pixel lane-wise, L pixels at a time, in its operations and order: the taps'
    // bytes and keys are loaded into lane arrays (each half sample serves two pixels of the
    // row), the rest is arithmetic on the arrays, with masks where the reference branches.
    let blocks = if rows_ok { w / L } else { 0 };
    let (v0, v1) = (&half[j0 * hw..(j0 + 1) * hw], &half[j1 * hw..(j1 + 1) * hw]);
    let (k0, k1) = (
        &half_keys[j0 * hw..(j0 + 1) * hw],
        &half_keys[j1 * hw..(j1 + 1) * hw],
    );
    #[cfg(target_arch = "x86_64")]
    if (K == AVX2 || K == AVX512) && rows_ok {
        // SAFETY: K = AVX2 or AVX512 only inside `dispatch!`'s wrappers of those sets, whose
        // detection both include AVX2 and FMA.
        let done = unsafe { upsample_row_avx2(u, (v0, v1), (k0, k1), z, fy, row, row_u8) };
        upsample_span(u, half, half_keys, z, y, done, row, row_u8);
        return;
    }
    for b in 0..blocks {
        let xb = b * L;
        // The taps' bytes and keys, gathered (two pixels share each sample), then everything
        // else in loops over the lanes that vectorise.
        let mut bytes = [[0u8; L]; 4];
        let mut keys = [[0u16; L]; 4];
        for l in 0..L {
            let x = xb + l;
            let (i0, i1) = (x / 2, (x / 2 + 1).min(hw - 1));
            (bytes[0][l], bytes[1][l], bytes[2][l], bytes[3][l]) = (v0[i0], v0[i1], v1[i0], v1[i1]);
            (keys[0][l], keys[1][l], keys[2][l], keys[3][l]) = (k0[i0], k0[i1], k1[i0], k1[i1]);
        }
        let mut vals = [[0.0f32; L]; 4];
        let mut keyf = [[0.0f32; L]; 4];
        let mut bilinear = [[0.0f32; L]; 4];
        let mut key = [0.0f32; L];
        let mut skip = [false; L];
        let zs = &z[xb..xb + L];
        for l in 0..L {
            let x = xb + l;
            for t in 0..4 {
                vals[t][l] = bytes[t][l] as f32;
                keyf[t][l] = keys[t][l] as f32;
            }
            let fx = if x & 1 == 1 { 0.5f32 } else { 0.0 };
            bilinear[0][l] = (1.0 - fx) * (1.0 - fy);
            bilinear[1][l] = fx * (1.0 - fy);
            bilinear[2][l] = (1.0 - fx) * fy;
            bilinear[3][l] = fx * fy;
            skip[l] = zs[l] <= BACKGROUND_Z || x < g || x >= w - g;
            key[l] = pack_key(zs[l], u.key_far_z) as f32;
        }
        let taps = UpsampleLanes {
            vals,
            keys: keyf,
            bilinear,
            key,
        };
        let visibility = upsample_lanes(&taps, u.blur_edge_per_key);
        for l in 0..L {
            let v = visibility[l];
            let v = if skip[l] { 1.0 } else { v };
            row[xb + l] = v;
            row_u8[xb + l] = pack_visibility(v);
        }
    }
    upsample_span(u, half, half_keys, z, y, blocks * L, row, row_u8);
}

/// The upsample's four taps for L pixels: each tap's 8-bit visibility and 16-bit key as f32,
/// its bilinear weight, and the pixels' own keys.
struct UpsampleLanes<const L: usize> {
    vals: [[f32; L]; 4],
    keys: [[f32; L]; 4],
    bilinear: [[f32; L]; 4],
    key: [f32; L],
}

/// `upsample_pixel`'s blend of the taps, lane-wise, in its operations and order (a
/// background tap gets weight 0, which adds +0 and leaves the sums' bits alone).
#[inline(always)]
fn upsample_lanes<const L: usize>(p: &UpsampleLanes<L>, edge: f32) -> [f32; L] {
    let background = KEY_MAX as f32;
    let mut sum = [0.0f32; L];
    let mut total = [0.0f32; L];
    let mut nearest = p.vals[0];
    let mut nearest_dk = [f32::INFINITY; L];
    for t in 0..4 {
        for l in 0..L {
            let usable = p.keys[t][l] != background;
            let dk = (p.keys[t][l] - p.key[l]).abs();
            let nearer = usable & (dk < nearest_dk[l]);
            nearest[l] = if nearer { p.vals[t][l] } else { nearest[l] };
            nearest_dk[l] = if nearer { dk } else { nearest_dk[l] };
            let weight = p.bilinear[t][l] * (-edge).mul_add(dk, 1.0).max(0.0);
            let weight = if usable { weight } else { 0.0 };
            sum[l] = weight.mul_add(p.vals[t][l], sum[l]);
            total[l] += weight;
        }
    }
    let mut v = [0.0f32; L];
    for l in 0..L {
        v[l] = if total[l] > 0.0 {
            (sum[l] / (total[l] * 255.0)).min(1.0)
        } else {
            nearest[l] / 255.0
        };
    }
    v
}

/// A row of the upsample in AVX2, 8 pixels at a time, for the pixels whose taps' right
/// neighbour needs no clamping; returns where it stopped (the caller finishes the row with
/// `upsample_pixel`). The same operations as [`upsample_lanes`] and its inputs: the taps'
/// bytes and keys are runs of the half rows, each value duplicated (two pixels share a
/// sample); the bilinear weights alternate with the column's parity; the key is
/// `pack_key`'s clamp, scale and `round_unit_range` (through i32).
///
/// # Safety
/// The CPU must have AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn upsample_row_avx2(
    u: &SaoUniforms,
    (v0, v1): (&[u8], &[u8]),
    (k0, k1): (&[u16], &[u16]),
    z: &[f32],
    fy: f32,
    row: &mut [f32],
    row_u8: &mut [u8],
) -> usize {
    use std::arch::x86_64::*;
    let (w, hw) = (row.len(), v0.len());
    let g = u.guard_band as usize;
    // Lanes alternate even and odd columns (blocks start at multiples of 8).
    let odd = [0.0f32, 0.5, 0.0, 0.5, 0.0, 0.5, 0.0, 0.5];
    let mut bilinear = [[0.0f32; 8]; 4];
    for l in 0..8 {
        let fx = odd[l];
        bilinear[0][l] = (1.0 - fx) * (1.0 - fy);
        bilinear[1][l] = fx * (1.0 - fy);
        bilinear[2][l] = (1.0 - fx) * fy;
        bilinear[3][l] = fx * fy;
    }
    // SAFETY (all loads and stores below): each covers 8 lanes of a slice checked to hold them.
    let bil = bilinear.map(|b| unsafe { _mm256_loadu_ps(b.as_ptr()) });
    let (zero, one) = (_mm256_setzero_ps(), _mm256_set1_ps(1.0));
    let sign = _mm256_set1_ps(-0.0);
    let neg_edge = _mm256_set1_ps(-u.blur_edge_per_key);
    let background = _mm256_set1_ps(KEY_MAX as f32);
    let key_far = _mm256_set1_ps(u.key_far_z);
    let (scale, bg_z) = (_mm256_set1_ps(255.0), _mm256_set1_ps(BACKGROUND_Z));
    let lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    let (g_lo, g_hi) = (_mm256_set1_epi32(g as i32), _mm256_set1_epi32((w - g) as i32));
    let mut xb = 0;
    // Taps i0 = x/2 ≤ xb/2 + 3 and i1 = i0 + 1 ≤ xb/2 + 4 must stay in the half row unclamped.
    while xb + 8 <= w && xb / 2 + 4 < hw {
        let i = xb / 2;
        let zs = unsafe { _mm256_loadu_ps(z[xb..xb + 8].as_ptr()) };
        let key = _mm256_cvtepi32_ps(round_unit_lanes(_mm256_div_ps(zs, key_far), 65535.0));
        let taps = [
            (duplicated_bytes(v0, i), duplicated_keys(k0, i)),
            (duplicated_bytes(v0, i + 1), duplicated_keys(k0, i + 1)),
            (duplicated_bytes(v1, i), duplicated_keys(k1, i)),
            (duplicated_bytes(v1, i + 1), duplicated_keys(k1, i + 1)),
        ];
        let mut sum = zero;
        let mut total = zero;
        let mut nearest = taps[0].0;
        let mut nearest_dk = _mm256_set1_ps(f32::INFINITY);
        for (t, &(v, k)) in taps.iter().enumerate() {
            let usable = _mm256_cmp_ps::<_CMP_NEQ_OQ>(k, background);
            let dk = _mm256_andnot_ps(sign, _mm256_sub_ps(k, key));
            let nearer = _mm256_and_ps(usable, _mm256_cmp_ps::<_CMP_LT_OQ>(dk, nearest_dk));
            nearest = _mm256_blendv_ps(nearest, v, nearer);
            nearest_dk = _mm256_blendv_ps(nearest_dk, dk, nearer);
            let keep = _mm256_max_ps(_mm256_fmadd_ps(neg_edge, dk, one), zero);
            let weight = _mm256_and_ps(usable, _mm256_mul_ps(bil[t], keep));
            sum = _mm256_fmadd_ps(weight, v, sum);
            total = _mm256_add_ps(total, weight);
        }
        let blended = _mm256_min_ps(_mm256_div_ps(sum, _mm256_mul_ps(total, scale)), one);
        let fallback = _mm256_div_ps(nearest, scale);
        let v = _mm256_blendv_ps(fallback, blended, _mm256_cmp_ps::<_CMP_GT_OQ>(total, zero));
        // Background and the guard band's columns read 1.
        let xs = _mm256_add_epi32(_mm256_set1_epi32(xb as i32), lane);
        let left = _mm256_cmpgt_epi32(g_lo, xs);
        let right = _mm256_andnot_si256(_mm256_cmpgt_epi32(g_hi, xs), _mm256_set1_epi32(-1));
        let columns = _mm256_castsi256_ps(_mm256_or_si256(left, right));
        let skip = _mm256_or_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(zs, bg_z), columns);
        let v = _mm256_blendv_ps(v, one, skip);
        unsafe { _mm256_storeu_ps(row[xb..xb + 8].as_mut_ptr(), v) };
        let bytes_out = round_unit_lanes(v, 255.0);
        store_bytes(&mut row_u8[xb..xb + 8], bytes_out);
        xb += 8;
    }
    xb
}

/// `round_unit_range(v.clamp(0, 1) · scale)` of 8 lanes (scale ≤ 2²³; through i32): what
/// `pack_key`, `pack_visibility` and `HistoryTexel::new` do per value.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
fn round_unit_lanes(v: std::arch::x86_64::__m256, scale: f32) -> std::arch::x86_64::__m256i {
    use std::arch::x86_64::*;
    let v = _mm256_min_ps(_mm256_max_ps(v, _mm256_setzero_ps()), _mm256_set1_ps(1.0));
    let v = _mm256_mul_ps(v, _mm256_set1_ps(scale));
    let whole = _mm256_cvttps_epi32(v);
    let fraction = _mm256_sub_ps(v, _mm256_cvtepi32_ps(whole));
    let up = _mm256_castps_si256(_mm256_cmp_ps::<_CMP_GE_OQ>(fraction, _mm256_set1_ps(0.5)));
    _mm256_sub_epi32(whole, up)
}

/// The accumulation's running sums over a block's history taps.
#[cfg(target_arch = "x86_64")]
struct TapSums {
    sum: std::arch::x86_64::__m256,
    total: std::arch::x86_64::__m256,
    frames: std::arch::x86_64::__m256i,
}

/// The reprojected z a history tap must match, within `limit`.
#[cfg(target_arch = "x86_64")]
struct DepthTest {
    expected_z: std::arch::x86_64::__m256,
    limit: std::arch::x86_64::__m256,
}

/// One bilinear history tap into the sums, as `accumulate_pixel`'s loop body: `texels` are
/// the taps' packed words and z bits, `mask` the lanes that read it; a lane outside it, with
/// no history or whose z disagrees adds weight 0 and leaves `frames` alone.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
fn blend_tap(
    taps: &mut TapSums,
    test: &DepthTest,
    (packed, z_bits): (std::arch::x86_64::__m256i, std::arch::x86_64::__m256i),
    mask: std::arch::x86_64::__m256,
    weight: std::arch::x86_64::__m256,
) {
    use crate::constants::TEMPORAL_MAX_FRAMES;
    use std::arch::x86_64::*;
    let texel_frames = _mm256_srli_epi32::<16>(packed);
    let no_history = _mm256_cmpeq_epi32(texel_frames, _mm256_setzero_si256());
    let dz = _mm256_andnot_ps(
        _mm256_set1_ps(-0.0),
        _mm256_sub_ps(_mm256_castsi256_ps(z_bits), test.expected_z),
    );
    let far = _mm256_cmp_ps::<_CMP_GT_OQ>(dz, test.limit);
    let keep = _mm256_andnot_ps(_mm256_or_ps(_mm256_castsi256_ps(no_history), far), mask);
    // In 16-bit steps, as the reference.
    let visibility = _mm256_cvtepi32_ps(_mm256_and_si256(packed, _mm256_set1_epi32(0xFFFF)));
    let weight = _mm256_and_ps(keep, weight);
    taps.sum = _mm256_add_ps(taps.sum, _mm256_mul_ps(weight, visibility));
    taps.total = _mm256_add_ps(taps.total, weight);
    let texel_frames = _mm256_blendv_epi8(
        _mm256_set1_epi32(TEMPORAL_MAX_FRAMES as i32),
        texel_frames,
        _mm256_castps_si256(keep),
    );
    taps.frames = _mm256_min_epi32(taps.frames, texel_frames);
}

/// Stores 8 lanes of values in [0, 255] as bytes.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
fn store_bytes(out: &mut [u8], v: std::arch::x86_64::__m256i) {
    use std::arch::x86_64::*;
    let words = _mm_packus_epi32(_mm256_castsi256_si128(v), _mm256_extracti128_si256::<1>(v));
    let bytes = _mm_packus_epi16(words, words);
    out[..8].copy_from_slice(&_mm_cvtsi128_si64(bytes).to_le_bytes());
}

/// Bytes `r[i..i + 4]` as f32 lanes, each twice (two full-size pixels share a half sample).
/// A function with the kernel's features rather than a closure, so that it inlines.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
fn duplicated_bytes(r: &[u8], i: usize) -> std::arch::x86_64::__m256 {
    use std::arch::x86_64::*;
    let four = i32::from_le_bytes(r[i..i + 4].try_into().unwrap());
    let x = _mm_cvtsi32_si128(four);
    _mm256_cvtepi32_ps(_mm256_cvtepu8_epi32(_mm_unpacklo_epi8(x, x)))
}

/// Keys `r[i..i + 4]` as f32 lanes, each twice.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
fn duplicated_keys(r: &[u16], i: usize) -> std::arch::x86_64::__m256 {
    use std::arch::x86_64::*;
    let four = &r[i..i + 4];
    // SAFETY: four u16 are the 8 bytes loaded.
    let x = unsafe { _mm_loadl_epi64(four.as_ptr().cast()) };
    _mm256_cvtepi32_ps(_mm256_cvtepu16_epi32(_mm_unpacklo_epi16(x, x)))
}

dispatch! {
    /// One full-size row of the upsample with the kernels of `isa`: `z` is the row's
    /// camera-space z, `row`/`row_u8` its visibility.
    upsample_row_fast => upsample_row(u: &SaoUniforms, half: &[u8], half_keys: &[u16], z: &[f32], y: usize, row: &mut [f32], row_u8: &mut [u8])
}

#[allow(clippy::too_many_arguments)]
fn accumulate_row_isa<const L: usize, const K: u8>(
    u: &SaoUniforms,
    t: &TemporalUniforms,
    history: &[HistoryTexel],
    motion: Option<&[[f32; 2]]>,
    z: &[f32],
    y: usize,
    row: &mut [f32],
    row_u8: &mut [u8],
    row_next: &mut [HistoryTexel],
) {
    let mut done = 0;
    #[cfg(target_arch = "x86_64")]
    if K == AVX512 {
        // SAFETY: K = AVX512 only inside `dispatch!`'s AVX-512 wrapper (features detected).
        done = unsafe { avx512::accumulate_row_avx512(u, t, history, motion, z, y, row, row_u8, row_next) };
    } else if K == AVX2 {
        // SAFETY: K = AVX2 only inside `dispatch!`'s AVX2 wrapper (AVX2 and FMA detected).
        done = unsafe { accumulate_row_avx2(u, t, history, motion, z, y, row, row_u8, row_next) };
    }
    accumulate_row(u, t, history, motion, z, (done, y), row, row_u8, row_next);
}

/// A row of the accumulation in AVX2, 8 pixels at a time; returns where it stopped (the
/// caller finishes the row with `accumulate_pixel`). The same operations as
/// [`crate::temporal::accumulate_pixel`], in its order and without fused multiply-adds: a
/// tap the reference skips (zero weight, off the image, no history, a depth that disagrees)
/// gets weight 0 here, which adds +0 to sums that are never −0 and leaves their bits alone;
/// the history texels come in by plain loads where a block's taps all lie on the image and by
/// masked gathers elsewhere, so that nothing outside `history` is read; a still camera's
/// block reads its own 8 texels, two loads.
///
/// # Safety
/// The CPU must have AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[allow(clippy::too_many_arguments)]
unsafe fn accumulate_row_avx2(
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
    use crate::constants::TEMPORAL_MAX_FRAMES;
    use crate::temporal::{
        MIN_HISTORY_WEIGHT, TEMPORAL_FLAG_HISTORY, TEMPORAL_FLAG_MOTION, TEMPORAL_FLAG_STILL,
    };
    use std::arch::x86_64::*;
    let w = row.len();
    let (iw, ih) = (t.size[0] as i32, t.size[1] as i32);
    let splat = |v: f32| _mm256_set1_ps(v);
    let (zero, one, half) = (splat(0.0), splat(1.0), splat(0.5));
    let sign = splat(-0.0);
    let dot = |r: &[f32; 4], c: [__m256; 3]| {
        let xy = _mm256_add_ps(_mm256_mul_ps(splat(r[0]), c[0]), _mm256_mul_ps(splat(r[1]), c[1]));
        _mm256_add_ps(_mm256_add_ps(xy, _mm256_mul_ps(splat(r[2]), c[2])), splat(r[3]))
    };
    let has_history = t.flags & TEMPORAL_FLAG_HISTORY != 0;
    let still = t.flags & TEMPORAL_FLAG_STILL != 0;
    let use_motion = t.flags & TEMPORAL_FLAG_MOTION != 0;
    let orthographic = u.is_orthographic();
    let pi = u.proj_info;
    let r = &t.reprojection;
    let sy = y as f32 + 0.5;
    let cy = sy * pi[1] + pi[3];
    let lane = _mm256_setr_ps(0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0);
    let max_frames = _mm256_set1_epi32(TEMPORAL_MAX_FRAMES as i32);
    let base = history.as_ptr().cast::<i64>();
    let split = _mm256_setr_epi32(0, 2, 4, 6, 1, 3, 5, 7);
    let mut xb = 0;
    while xb + 8 <= w {
        // SAFETY (loads and stores): each covers 8 lanes of a slice checked to hold them.
        let zs = unsafe { _mm256_loadu_ps(z[xb..xb + 8].as_ptr()) };
        let bytes = i64::from_le_bytes(row_u8[xb..xb + 8].try_into().unwrap());
        let current = _mm256_div_ps(
            _mm256_cvtepi32_ps(_mm256_cvtepu8_epi32(_mm_cvtsi64_si128(bytes))),
            splat(255.0),
        );
        let background = _mm256_cmp_ps::<_CMP_LE_OQ>(zs, splat(crate::constants::BACKGROUND_Z));
        let sx = _mm256_add_ps(_mm256_add_ps(splat(xb as f32), lane), half);
        let cx = _mm256_add_ps(_mm256_mul_ps(sx, splat(pi[0])), splat(pi[2]));
        let c = if orthographic {
            [cx, splat(cy), zs]
        } else {
            [_mm256_mul_ps(zs, cx), _mm256_mul_ps(zs, splat(cy)), zs]
        };
        let expected_z = dot(&r[3], c);
        let mut sum = zero;
        let mut total = zero;
        let mut frames = max_frames;
        if still {
            // Each pixel's own texel, weight 1, against its own z: the block's 8 texels are
            // two plain loads, split into packed words and z bits.
            let mut taps = TapSums { sum, total, frames };
            let test = DepthTest {
                expected_z: zs,
                limit: _mm256_mul_ps(splat(t.depth_tolerance), _mm256_andnot_ps(sign, zs)),
            };
            let texels = &history[y * w + xb..][..8];
            // SAFETY: 8 texels of 8 bytes are two __m256i.
            let (lo, hi) = unsafe {
                let at = texels.as_ptr().cast::<__m256i>();
                (
                    _mm256_permutevar8x32_epi32(_mm256_loadu_si256(at), split),
                    _mm256_permutevar8x32_epi32(_mm256_loadu_si256(at.add(1)), split),
                )
            };
            let own = (
                _mm256_permute2x128_si256::<0x20>(lo, hi),
                _mm256_permute2x128_si256::<0x31>(lo, hi),
            );
            // Background lanes read too (inside the image); their result is replaced below.
            blend_tap(
                &mut taps,
                &test,
                own,
                _mm256_castsi256_ps(_mm256_set1_epi32(-1)),
                one,
            );
            (sum, total, frames) = (taps.sum, taps.total, taps.frames);
        } else if has_history {
            let clip_w = dot(&r[2], c);
            let (px, py) = if use_motion {
                // As the reference: no vectors move nothing.
                let m = |l: usize, i: usize| motion.map_or(0.0, |m| m[xb + l][i]);
                let (mx, my): ([f32; 8], [f32; 8]) =
                    (std::array::from_fn(|l| m(l, 0)), std::array::from_fn(|l| m(l, 1)));
                unsafe {
                    (
                        _mm256_sub_ps(sx, _mm256_loadu_ps(mx.as_ptr())),
                        _mm256_sub_ps(splat(sy), _mm256_loadu_ps(my.as_ptr())),
                    )
                }
            } else {
                (
                    _mm256_div_ps(dot(&r[0], c), clip_w),
                    _mm256_div_ps(dot(&r[1], c), clip_w),
                )
            };
            let on_screen = _mm256_and_ps(
                _mm256_and_ps(
                    _mm256_cmp_ps::<_CMP_GT_OQ>(clip_w, zero),
                    _mm256_and_ps(
                        _mm256_cmp_ps::<_CMP_GE_OQ>(px, zero),
                        _mm256_cmp_ps::<_CMP_LE_OQ>(px, splat(w as f32)),
                    ),
                ),
                _mm256_and_ps(
                    _mm256_cmp_ps::<_CMP_GE_OQ>(py, zero),
                    _mm256_cmp_ps::<_CMP_LE_OQ>(py, splat(t.size[1] as f32)),
                ),
            );
            // The floor of fx, fy ≥ −½: −1 or the truncation.
            let floor = |f: __m256| {
                let below = _mm256_castps_si256(_mm256_cmp_ps::<_CMP_LT_OQ>(f, zero));
                _mm256_blendv_epi8(_mm256_cvttps_epi32(f), _mm256_set1_epi32(-1), below)
            };
            let (fx, fy) = (_mm256_sub_ps(px, half), _mm256_sub_ps(py, half));
            let (x0, y0) = (floor(fx), floor(fy));
            let ax = _mm256_sub_ps(fx, _mm256_cvtepi32_ps(x0));
            let ay = _mm256_sub_ps(fy, _mm256_cvtepi32_ps(y0));
            let limit = _mm256_mul_ps(splat(t.depth_tolerance), _mm256_andnot_ps(sign, expected_z));
            let (bx, by) = (_mm256_sub_ps(one, ax), _mm256_sub_ps(one, ay));
            let weights = [
                _mm256_mul_ps(bx, by),
                _mm256_mul_ps(ax, by),
                _mm256_mul_ps(bx, ay),
                _mm256_mul_ps(ax, ay),
            ];
            // The taps the reference reads: positive weight, on the image (the second is
            // checked only where some tap may be off it, below).
            let wanted = |k: usize| _mm256_and_ps(on_screen, _mm256_cmp_ps::<_CMP_GT_OQ>(weights[k], zero));
            let mut taps = TapSums { sum, total, frames };
            let test = DepthTest { expected_z, limit };
            // Where every lane that reads history has its 2×2 taps on the image (nearly every
            // block), the taps are two 16-byte loads per lane (texels x0 and x0 + 1 of rows
            // y0 and y0 + 1), transposed; elsewhere masked gathers fetch exactly the taps
            // read. Either way a tap outside its mask adds nothing. Taps are blended as they
            // arrive, in the reference's order.
            let clamped_x = _mm256_min_epi32(
                _mm256_max_epi32(x0, _mm256_setzero_si256()),
                _mm256_set1_epi32(iw - 2),
            );
            let clamped_y = _mm256_min_epi32(
                _mm256_max_epi32(y0, _mm256_setzero_si256()),
                _mm256_set1_epi32(ih - 2),
            );
            let fits = _mm256_and_si256(
                _mm256_cmpeq_epi32(clamped_x, x0),
                _mm256_cmpeq_epi32(clamped_y, y0),
            );
            let idle = _mm256_or_ps(
                background,
                _mm256_andnot_ps(on_screen, _mm256_castsi256_ps(_mm256_set1_epi32(-1))),
            );
            let loads_fit = iw >= 2
                && ih >= 2
                && _mm256_movemask_ps(_mm256_or_ps(_mm256_castsi256_ps(fits), idle)) == 0xFF;
            if loads_fit {
                let index = _mm256_add_epi32(_mm256_mullo_epi32(clamped_y, _mm256_set1_epi32(iw)), clamped_x);
                let mut at = [0i32; 8];
                // SAFETY: 8 i32 into an array of 8.
                unsafe { _mm256_storeu_si256(at.as_mut_ptr().cast(), index) };
                for row in 0..2 {
                    // SAFETY: texels at[l] and at[l] + 1 of rows y0 and y0 + 1 lie in
                    // `history` (clamped to 0 ≤ x0 ≤ w − 2, 0 ≤ y0 ≤ h − 2; it holds w·h).
                    let pair = |l: usize| unsafe {
                        history.as_ptr().add(at[l] as usize + row * w).cast::<__m128i>()
                    };
                    let a: [__m256i; 4] =
                        std::array::from_fn(|l| unsafe { _mm256_loadu2_m128i(pair(l + 4), pair(l)) });
                    let t0 = _mm256_unpacklo_epi32(a[0], a[1]);
                    let t1 = _mm256_unpacklo_epi32(a[2], a[3]);
                    let t2 = _mm256_unpackhi_epi32(a[0], a[1]);
                    let t3 = _mm256_unpackhi_epi32(a[2], a[3]);
                    // Every lane that reads a tap has all four on the image.
                    let k = 2 * row;
                    blend_tap(
                        &mut taps,
                        &test,
                        (_mm256_unpacklo_epi64(t0, t1), _mm256_unpackhi_epi64(t0, t1)),
                        wanted(k),
                        weights[k],
                    );
                    blend_tap(
                        &mut taps,
                        &test,
                        (_mm256_unpacklo_epi64(t2, t3), _mm256_unpackhi_epi64(t2, t3)),
                        wanted(k + 1),
                        weights[k + 1],
                    );
                }
            } else {
                // 0 ≤ v < n, per lane.
                let inside = |v: __m256i, n: i32| {
                    _mm256_andnot_si256(
                        _mm256_cmpgt_epi32(_mm256_setzero_si256(), v),
                        _mm256_cmpgt_epi32(_mm256_set1_epi32(n), v),
                    )
                };
                for (k, (dx, dy)) in [(0, 0), (1, 0), (0, 1), (1, 1)].into_iter().enumerate() {
                    let tx = _mm256_add_epi32(x0, _mm256_set1_epi32(dx));
                    let ty = _mm256_add_epi32(y0, _mm256_set1_epi32(dy));
                    let mask = _mm256_and_si256(
                        _mm256_castps_si256(wanted(k)),
                        _mm256_and_si256(inside(tx, iw), inside(ty, ih)),
                    );
                    let index = _mm256_add_epi32(_mm256_mullo_epi32(ty, _mm256_set1_epi32(iw)), tx);
                    let zeros = _mm256_setzero_si256();
                    // SAFETY: lanes outside `mask` load nothing; the others index a texel of
                    // `history` (0 ≤ tx < w, 0 ≤ ty < h, and history holds w·h texels).
                    let (lo, hi) = unsafe {
                        (
                            _mm256_mask_i32gather_epi64::<8>(
                                zeros,
                                base,
                                _mm256_castsi256_si128(index),
                                _mm256_cvtepi32_epi64(_mm256_castsi256_si128(mask)),
                            ),
                            _mm256_mask_i32gather_epi64::<8>(
                                zeros,
                                base,
                                _mm256_extracti128_si256::<1>(index),
                                _mm256_cvtepi32_epi64(_mm256_extracti128_si256::<1>(mask)),
                            ),
                        )
                    };
                    // Four 8-byte texels per gather, split into packed words and z bits.
                    let lo = _mm256_permutevar8x32_epi32(lo, split);
                    let hi = _mm256_permutevar8x32_epi32(hi, split);
                    let texels = (
                        _mm256_permute2x128_si256::<0x20>(lo, hi),
                        _mm256_permute2x128_si256::<0x31>(lo, hi),
                    );
                    blend_tap(&mut taps, &test, texels, _mm256_castsi256_ps(mask), weights[k]);
                }
            }
            (sum, total, frames) = (taps.sum, taps.total, taps.frames);
        }
        let enough = _mm256_cmp_ps::<_CMP_GE_OQ>(total, splat(MIN_HISTORY_WEIGHT));
        let enough = _mm256_andnot_ps(background, enough);
        let previous = _mm256_blendv_ps(
            current,
            _mm256_div_ps(sum, _mm256_mul_ps(total, splat(65535.0))),
            enough,
        );
        let frames = _mm256_and_si256(frames, _mm256_castps_si256(enough));
        let frames = _mm256_min_epi32(_mm256_add_epi32(frames, _mm256_set1_epi32(1)), max_frames);
        let alpha = _mm256_max_ps(_mm256_div_ps(one, _mm256_cvtepi32_ps(frames)), splat(t.floor));
        let v = _mm256_min_ps(
            _mm256_add_ps(previous, _mm256_mul_ps(_mm256_sub_ps(current, previous), alpha)),
            one,
        );
        // A background pixel keeps this frame's visibility and no history.
        let v = _mm256_blendv_ps(v, current, background);
        let frames = _mm256_andnot_si256(_mm256_castps_si256(background), frames);
        let packed = _mm256_or_si256(round_unit_lanes(v, 65535.0), _mm256_slli_epi32::<16>(frames));
        let z_bits = _mm256_castps_si256(zs);
        let lo = _mm256_unpacklo_epi32(packed, z_bits);
        let hi = _mm256_unpackhi_epi32(packed, z_bits);
        let bytes_out = round_unit_lanes(v, 255.0);
        unsafe {
            _mm256_storeu_ps(row[xb..xb + 8].as_mut_ptr(), v);
            let next = row_next[xb..xb + 8].as_mut_ptr().cast::<__m256i>();
            _mm256_storeu_si256(next, _mm256_permute2x128_si256::<0x20>(lo, hi));
            _mm256_storeu_si256(next.add(1), _mm256_permute2x128_si256::<0x31>(lo, hi));
        }
        store_bytes(&mut row_u8[xb..xb + 8], bytes_out);
        xb += 8;
    }
    xb
}

dispatch! {
    /// One row of temporal accumulation with the kernels of `isa`: `z` and `motion` are the
    /// row's, `row_u8` holds the frame's 8-bit visibility on entry.
    accumulate_row_fast => accumulate_row_isa(u: &SaoUniforms, t: &TemporalUniforms, history: &[HistoryTexel], motion: Option<&[[f32; 2]]>, z: &[f32], y: usize, row: &mut [f32], row_u8: &mut [u8], row_next: &mut [HistoryTexel])
}
