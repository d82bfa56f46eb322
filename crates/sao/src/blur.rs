//! Passes 4 and 5, the separable bilateral blur (DESIGN.md §3.4; the reference's
//! `SAO_blur.pix`, the slides' "Horizontal/Vertical bilateral blur").
//!
//! Each tap at offset `r·stride` along the axis weighs `(0.3 + g[|r|])·max(0, 1 −
//! 2000·sharpness·|key_r − key|)`, the centre `g[0]` alone (as the reference's
//! `SAO_blur.pix`); the result is `Σ w·A / (Σ w + 0.0001)`. Background and
//! guard-band pixels (key 1) pass through; taps outside the image clamp to its edge; the key
//! travels with the value. A blur radius of 0 copies its input: DESIGN's sum at radius 0
//! would darken every pixel by the factor w/(w + 0.0001), which "no blur" should not do.
//!
//! The sums are DESIGN's, rearranged to keep divisions out of the tap loop: the key test runs
//! on the integer keys (`2000·sharpness/65535 · |K_r − K|`, exact differences) and the
//! 8-bit values are summed as integers with one division at the end, `Σ w·v / ((Σ w +
//! 0.0001)·255)`; the weight `1 − edge·|ΔK|` and the weighted sum are fused multiply-adds.
//! The result is the same number up to f32 rounding (a GPU evaluating DESIGN's form agrees
//! within its ±1/255 tolerance), and every CPU path computes exactly this form.

use rayon::prelude::*;

use crate::isa::Isa;
use crate::kernels::{blur_row_fast, blur_rows_v_fast, pack_row_fast, BlurOutput};
use crate::pixel::blur::blur_pixel;
pub use crate::pixel::blur::Axis;
use crate::uniforms::SaoUniforms;

/// One blur pass to 8-bit visibility (the RGBA8 intermediate of pass 4), scalar reference.
pub fn blur_u8(u: &SaoUniforms, visibility: &[u8], keys: &[u16], axis: Axis, out: &mut [u8]) {
    blur_u8_with(Isa::REFERENCE, u, visibility, keys, axis, out)
}

/// One blur pass to f32 visibility (the final pass 5, which the 8-bit form rounds), scalar
/// reference.
pub fn blur_f32(u: &SaoUniforms, visibility: &[u8], keys: &[u16], axis: Axis, out: &mut [f32]) {
    blur_f32_with(Isa::REFERENCE, u, visibility, keys, axis, out, None)
}

fn check(u: &SaoUniforms, visibility: &[u8], keys: &[u16], out_len: usize) {
    assert_eq!(visibility.len(), u.width() * u.height());
    assert_eq!(keys.len(), visibility.len());
    assert_eq!(out_len, visibility.len());
}

/// Rows per parallel task and the distance of a row pair: the fast kernels blur the
/// vertical pass in pairs of rows `(y, y + stride)`, whose taps share all rows but one, so
/// a task takes `2·stride` rows; otherwise one row.
fn row_groups(isa: Isa, u: &SaoUniforms, axis: Axis) -> (usize, Option<usize>) {
    let stride = u.blur_stride as usize;
    if isa != Isa::REFERENCE && axis == Axis::Vertical && stride > 0 {
        (2 * stride, Some(stride))
    } else {
        (1, None)
    }
}

/// The rows of one group (or fewer, at the image's end) as pairs: row j with row
/// j + `stride` where the group has it; every row alone without a stride.
fn row_pairs<T>(
    group: &mut [T],
    w: usize,
    stride: Option<usize>,
) -> impl Iterator<Item = (usize, &mut [T], Option<&mut [T]>)> {
    let rows = group.len() / w;
    let (firsts, seconds) = group.split_at_mut(stride.map_or(rows, |s| s.min(rows)) * w);
    let mut seconds = seconds.chunks_mut(w);
    firsts
        .chunks_mut(w)
        .enumerate()
        .map(move |(j, first)| (j, first, seconds.next()))
}

/// Blurs the rows of task `g` (rows from `g·group`) into `rows`, with the kernels of `isa`.
#[allow(clippy::too_many_arguments)]
fn blur_group<O: BlurOutput>(
    isa: Isa,
    u: &SaoUniforms,
    visibility: &[u8],
    keys: &[u16],
    axis: Axis,
    (g, group, stride): (usize, usize, Option<usize>),
    rows: &mut [O],
) {
    for (j, first, second) in row_pairs(rows, u.width(), stride) {
        let y = g * group + j;
        if isa == Isa::REFERENCE {
            for (x, o) in first.iter_mut().enumerate() {
                *o = O::from_visibility(blur_pixel(u, visibility, keys, axis, x, y));
            }
        } else if stride.is_some() {
            blur_rows_v_fast(isa, u, visibility, keys, y, first, second);
        } else {
            blur_row_fast(isa, u, visibility, keys, axis, y, first);
        }
    }
}

/// [`blur_u8`] with the kernels of `isa` (every choice gives the same bytes).
pub fn blur_u8_with(isa: Isa, u: &SaoUniforms, visibility: &[u8], keys: &[u16], axis: Axis, out: &mut [u8]) {
    check(u, visibility, keys, out.len());
    let (group, stride) = row_groups(isa, u, axis);
    out.par_chunks_mut(group * u.width())
        .enumerate()
        .for_each(|(g, rows)| blur_group(isa, u, visibility, keys, axis, (g, group, stride), rows));
}

/// [`blur_f32`] with the kernels of `isa` (every choice gives the same bits); with
/// `out_u8`, also the 8-bit form `round(255·v)` of each result, in the same pass.
pub fn blur_f32_with(
    isa: Isa,
    u: &SaoUniforms,
    visibility: &[u8],
    keys: &[u16],
    axis: Axis,
    out: &mut [f32],
    out_u8: Option<&mut [u8]>,
) {
    check(u, visibility, keys, out.len());
    let w = u.width();
    let (group, stride) = row_groups(isa, u, axis);
    let run = |g: usize, rows: &mut [f32], bytes: Option<&mut [u8]>| {
        blur_group(isa, u, visibility, keys, axis, (g, group, stride), rows);
        if let Some(bytes) = bytes {
            // The reference takes the plain lanes: `pack_visibility` per value.
            pack_row_fast(isa, rows, bytes);
        }
    };
    match out_u8 {
        None => out
            .par_chunks_mut(group * w)
            .enumerate()
            .for_each(|(g, rows)| run(g, rows, None)),
        Some(bytes) => {
            assert_eq!(bytes.len(), out.len());
            out.par_chunks_mut(group * w)
                .zip(bytes.par_chunks_mut(group * w))
                .enumerate()
                .for_each(|(g, (rows, bytes))| run(g, rows, Some(bytes)))
        }
    }
}
