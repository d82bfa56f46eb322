//! The full-size resolve passes, half resolution's upsample and temporal accumulation, one row
//! at a time. Their per-pixel functions ([`crate::upsample`], [`crate::temporal`]) are the
//! reference; here they are compiled for the instruction set, so that their fused
//! multiply-adds are instructions rather than library calls; the upsample runs lane-wise
//! (its taps are 2×2-regular, so a row's samples need no gathers). The operations are the
//! same, in the same order, so the bits are.

use crate::constants::BACKGROUND_Z;
use crate::key::{is_background_key, pack_key, pack_visibility};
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
        let mut bilinear = [[0.0f32; L]; 4];
        let mut key = [0.0f32; L];
        let mut skip = [false; L];
        let zs = &z[xb..xb + L];
        for l in 0..L {
            let x = xb + l;
            for t in 0..4 {
                vals[t][l] = bytes[t][l] as f32;
            }
            let fx = if x & 1 == 1 { 0.5f32 } else { 0.0 };
            bilinear[0][l] = (1.0 - fx) * (1.0 - fy);
            bilinear[1][l] = fx * (1.0 - fy);
            bilinear[2][l] = (1.0 - fx) * fy;
            bilinear[3][l] = fx * fy;
            skip[l] = zs[l] <= BACKGROUND_Z || x < g || x >= w - g;
            key[l] = pack_key(zs[l], u.key_far_z) as f32;
        }
        let mut sum = [0.0f32; L];
        let mut total = [0.0f32; L];
        let mut nearest = vals[0];
        let mut nearest_dk = [f32::INFINITY; L];
        for t in 0..4 {
            for l in 0..L {
                let usable = !is_background_key(keys[t][l]);
                let dk = (keys[t][l] as f32 - key[l]).abs();
                let nearer = usable & (dk < nearest_dk[l]);
                nearest[l] = if nearer { vals[t][l] } else { nearest[l] };
                nearest_dk[l] = if nearer { dk } else { nearest_dk[l] };
                let weight = bilinear[t][l] * (-u.blur_edge_per_key).mul_add(dk, 1.0).max(0.0);
                let weight = if usable { weight } else { 0.0 };
                sum[l] = weight.mul_add(vals[t][l], sum[l]);
                total[l] += weight;
            }
        }
        for l in 0..L {
            let v = if total[l] > 0.0 {
                sum[l] / (total[l] * 255.0)
            } else {
                nearest[l] / 255.0
            };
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
