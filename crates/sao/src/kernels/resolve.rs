//! The full-size resolve passes, half resolution's upsample and temporal accumulation, one row
//! at a time. Their per-pixel functions ([`crate::upsample`], [`crate::temporal`]) are the
//! reference; here they are compiled for the instruction set, so that their fused
//! multiply-adds are instructions rather than library calls and the compiler may use the
//! wider registers. The operations are the same, so the bits are.

use crate::key::pack_visibility;
use crate::temporal::{accumulate_pixel, HistoryTexel, TemporalUniforms};
use crate::uniforms::SaoUniforms;
use crate::upsample::upsample_pixel;

fn upsample_row<const L: usize, const K: u8>(
    u: &SaoUniforms,
    half: &[u8],
    half_keys: &[u16],
    z: &[f32],
    y: usize,
    row: &mut [f32],
    row_u8: &mut [u8],
) {
    for (x, (o, o8)) in row.iter_mut().zip(row_u8.iter_mut()).enumerate() {
        let v = upsample_pixel(u, half, half_keys, x, y, z[x]);
        *o = v;
        *o8 = pack_visibility(v);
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
