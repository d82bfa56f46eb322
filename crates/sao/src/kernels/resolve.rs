//! The full-size resolve passes, half resolution's upsample and temporal accumulation, one row
//! at a time. Their per-pixel functions ([`crate::upsample`], [`crate::temporal`]) are the
//! reference; here they are compiled for the instruction set, so that their fused
//! multiply-adds are instructions rather than library calls; the upsample runs lane-wise
//! (its taps are 2×2-regular, so a row's samples need no gathers). The operations are the
//! same, in the same order, so the bits are.

#[cfg(target_arch = "x86_64")]
use super::{AVX2, AVX512};
use crate::constants::{BACKGROUND_Z, KEY_MAX};
use crate::key::{pack_key, pack_visibility};
use crate::temporal::{accumulate_pixel, HistoryTexel, TemporalUniforms};
use crate::uniforms::SaoUniforms;
use crate::upsample::{half_size, upsample_pixel};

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
        let visibility = match K {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: K = AVX2 or AVX512 is only instantiated inside `dispatch!`'s wrappers,
            // which run only where AVX2 and FMA (or AVX-512, which implies them) were
            // detected. L = 8 for AVX2; AVX-512 blocks of 16 run as two halves.
            AVX2 | AVX512 => unsafe { upsample_lanes_avx2(&taps, u.blur_edge_per_key) },
            _ => upsample_lanes(&taps, u.blur_edge_per_key),
        };
        for l in 0..L {
            let v = visibility[l];
            let v = if skip[l] { 1.0 } else { v };
            row[xb + l] = v;
            row_u8[xb + l] = pack_visibility(v);
        }
    }
    for x in blocks * L..w {
        let v = upsample_pixel(u, half, half_keys, x, y, z[x]);
        row[x] = v;
        row_u8[x] = pack_visibility(v);
    }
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
            sum[l] / (total[l] * 255.0)
        } else {
            nearest[l] / 255.0
        };
    }
    v
}

/// [`upsample_lanes`] in AVX2 intrinsics, 8 lanes at a time, the same operations (a fused
/// multiply-add where it has `mul_add`; `max(x, 0)` as `vmaxps(x, 0)`).
///
/// # Safety
/// The CPU must have AVX2 and FMA; `L` must be a multiple of 8.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn upsample_lanes_avx2<const L: usize>(p: &UpsampleLanes<L>, edge: f32) -> [f32; L] {
    use std::arch::x86_64::*;
    assert!(L.is_multiple_of(8));
    let mut out = [0.0f32; L];
    for h in (0..L).step_by(8) {
        // SAFETY: each load and store covers lanes h..h + 8 of an array of L ≥ h + 8.
        let ld = |a: &[f32; L]| unsafe { _mm256_loadu_ps(a[h..].as_ptr()) };
        let (zero, one) = (_mm256_setzero_ps(), _mm256_set1_ps(1.0));
        let sign = _mm256_set1_ps(-0.0);
        let neg_edge = _mm256_set1_ps(-edge);
        let background = _mm256_set1_ps(KEY_MAX as f32);
        let key = ld(&p.key);
        let mut sum = zero;
        let mut total = zero;
        let mut nearest = ld(&p.vals[0]);
        let mut nearest_dk = _mm256_set1_ps(f32::INFINITY);
        for t in 0..4 {
            let (k, v, b) = (ld(&p.keys[t]), ld(&p.vals[t]), ld(&p.bilinear[t]));
            let usable = _mm256_cmp_ps::<_CMP_NEQ_OQ>(k, background);
            let dk = _mm256_andnot_ps(sign, _mm256_sub_ps(k, key));
            let nearer = _mm256_and_ps(usable, _mm256_cmp_ps::<_CMP_LT_OQ>(dk, nearest_dk));
            nearest = _mm256_blendv_ps(nearest, v, nearer);
            nearest_dk = _mm256_blendv_ps(nearest_dk, dk, nearer);
            let keep = _mm256_max_ps(_mm256_fmadd_ps(neg_edge, dk, one), zero);
            let weight = _mm256_and_ps(usable, _mm256_mul_ps(b, keep));
            sum = _mm256_fmadd_ps(weight, v, sum);
            total = _mm256_add_ps(total, weight);
        }
        let scale = _mm256_set1_ps(255.0);
        let blended = _mm256_div_ps(sum, _mm256_mul_ps(total, scale));
        let fallback = _mm256_div_ps(nearest, scale);
        let v = _mm256_blendv_ps(fallback, blended, _mm256_cmp_ps::<_CMP_GT_OQ>(total, zero));
        // SAFETY: as the loads.
        unsafe { _mm256_storeu_ps(out[h..].as_mut_ptr(), v) };
    }
    out
}

dispatch! {
    /// One full-size row of the upsample with the kernels of `isa`: `z` is the row's
    /// camera-space z, `row`/`row_u8` its visibility.
    upsample_row_fast => upsample_row(u: &SaoUniforms, half: &[u8], half_keys: &[u16], z: &[f32], y: usize, row: &mut [f32], row_u8: &mut [u8])
}

#[allow(clippy::too_many_arguments)]
fn accumulate_row<const L: usize, const K: u8>(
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
    for x in 0..row.len() {
        let m = motion.map_or([0.0; 2], |m| m[x]);
        let (v, texel) = accumulate_pixel(u, t, history, (x, y), z[x], row_u8[x], m);
        row[x] = v;
        row_u8[x] = pack_visibility(v);
        row_next[x] = texel;
    }
}

dispatch! {
    /// One row of temporal accumulation with the kernels of `isa`: `z` and `motion` are the
    /// row's, `row_u8` holds the frame's 8-bit visibility on entry.
    accumulate_row_fast => accumulate_row(u: &SaoUniforms, t: &TemporalUniforms, history: &[HistoryTexel], motion: Option<&[[f32; 2]]>, z: &[f32], y: usize, row: &mut [f32], row_u8: &mut [u8], row_next: &mut [HistoryTexel])
}
