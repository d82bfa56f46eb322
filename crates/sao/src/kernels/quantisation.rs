//! Quantised depth's conditioning ([`crate::quantisation`]), a row of one of its two line-fit
//! passes 16 pixels at a time: the neighbours at each offset are a run of the row (or of
//! another row), so the lanes need no gathers. The same operations in the same order as
//! [`fit_pixel`] (its `fit_limit`, `fit_add` and `fit_value`, written out on lane arrays), so
//! the same bits; pixels whose window leaves the image along a row go
//! through [`fit_pixel`] itself.

use crate::constants::{CONDITION_RADIUS, CONDITION_RANGE};
use crate::quantisation::{fit_pixel, DepthStep};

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
        let c: [f32; L] = centre[xb..xb + L].try_into().unwrap();
        // `fit_limit` lane-wise, with the match on the step outside the lanes.
        let mut limit = [0.0f32; L];
        match *step {
            DepthStep::None => {}
            DepthStep::Linear { metres } => limit = [CONDITION_RANGE * metres; L],
            DepthStep::Disparity {
                pixels,
                focal_baseline,
            } => {
                for l in 0..L {
                    limit[l] = CONDITION_RANGE * (c[l] * c[l] * pixels / focal_baseline);
                }
            }
        }
        // The sums as five lane arrays (Σ1, Σd, Σd², Σ(v − c), Σ(v − c)·d), so that each
        // becomes one vector; `fit_add`'s operations, lane by lane.
        let mut sums = [[0.0f32; L]; 5];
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
            let df = d as f32;
            let [n, sd, sdd, sv, svd] = &mut sums;
            for l in 0..L {
                let dv = run[l] - c[l];
                let keep = (run[l] > 0.0) & (dv.abs() <= limit[l]);
                let k = if keep { 1.0 } else { 0.0 };
                let dv = if keep { dv } else { 0.0 };
                n[l] += k;
                sd[l] += k * df;
                sdd[l] += k * (df * df);
                sv[l] += dv;
                svd[l] += dv * df;
            }
        }
        // `fit_value` lane-wise: both candidates, then selects.
        let [n, sd, sdd, sv, svd] = &sums;
        let out = &mut row[xb..xb + L];
        for l in 0..L {
            let det = n[l] * sdd[l] - sd[l] * sd[l];
            let line = (sv[l] * sdd[l] - sd[l] * svd[l]) / det;
            let mean = sv[l] / n[l];
            let at_centre = if det > 0.5 { line } else { mean };
            let measured = (c[l] > 0.0) & (c[l] < f32::INFINITY);
            out[l] = if measured { c[l] + at_centre } else { c[l] };
        }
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
