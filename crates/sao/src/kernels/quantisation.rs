//! Quantised depth's conditioning ([`crate::quantisation`]), a row of one of its two line-fit
//! passes 16 pixels at a time: the neighbours at each offset are a run of the row (or of
//! another row), so the lanes need no gathers. The fits are [`fit_pixel`]'s own
//! ([`LineFits`], sixteen lanes instead of one), so the bits are the reference's; pixels whose
//! window leaves the image along a row go through [`fit_pixel`] itself.

use crate::constants::CONDITION_RADIUS;
use crate::quantisation::{fit_limits, fit_pixel, DepthStep, LineFits};

fn fit_row<const V: usize, const K: u8>(
    src: &[f32],
    width: usize,
    y: usize,
    column: bool,
    step: &DepthStep,
    row: &mut [f32],
) {
    // Sixteen pixels a block whatever the vector width V: each offset's turn of the loop
    // costs a few scalar instructions, paid once for more lanes (a quarter fewer
    // instructions than eight on AVX2).
    const L: usize = 16;
    let height = src.len() / width;
    let r = CONDITION_RADIUS;
    let centre = &src[y * width..(y + 1) * width];
    // Along a row the blocks whose windows stay inside it; along a column every block (an
    // offset whose row is off the image is skipped for all lanes alike, as the reference does).
    let (first, last) = if column {
        (0, width)
    } else {
        (r.min(width), width.saturating_sub(r).max(r.min(width)))
    };
    let blocks = (last - first) / L;
    for b in 0..blocks {
        let xb = first + b * L;
        let c: &[f32; L] = centre[xb..xb + L].try_into().unwrap();
        let limit = fit_limits(step, c);
        let mut fit = LineFits::<L>::new();
        for d in -(r as isize)..=r as isize {
            let run = if column {
                let yy = y as isize + d;
                if yy < 0 || yy >= height as isize {
                    continue;
                }
                &src[yy as usize * width + xb..][..L]
            } else {
                &centre[(xb as isize + d) as usize..][..L]
            };
            fit.add(run.try_into().unwrap(), c, &limit, d as f32);
        }
        row[xb..xb + L].copy_from_slice(&fit.values(c));
    }
    let done = first + blocks * L;
    for x in (0..first).chain(done..width) {
        row[x] = fit_pixel(src, width, (x, y), column, step);
    }
}

dispatch! {
    /// One row `y` of a line-fit pass of quantised depth's conditioning with the kernels of
    /// `isa` (`column`: the fit runs along the columns).
    fit_row_fast => fit_row(src: &[f32], width: usize, y: usize, column: bool, step: &DepthStep, row: &mut [f32])
}
