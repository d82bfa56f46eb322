//! Quantised depth's conditioning ([`crate::quantisation`]): the treads' sweeps, 16 lines at
//! a time, and a row of one of its two line-fit passes 16 pixels at a time (the neighbours
//! at each offset are a run of the row, or of another row, so the lanes need no gathers). The fits are the reference's own
//! ([`LineFits`], sixteen lanes instead of one, and [`within_step`]), so the bits are the
//! reference's; pixels whose window leaves the image along a row go through
//! [`fit_pixel_within`] itself.

use crate::constants::CONDITION_RADIUS;
use crate::quantisation::ramps::{tread_values, Lanes, RunEnds, Steps, LANES};
use crate::quantisation::{fit_lanes, fit_pixel_within, within_step, DepthStep};

/// The treads' estimates of 16 lines at once (`crate::quantisation::ramps`): `lines` in
/// sweep order, forward to find the risers between each line and the one before (`edges`)
/// and each pixel's left run end (kept in `risers` and `distances`), back to find its right
/// one, from the same edges, and the estimate.
fn ramp_sweep<const V: usize, const K: u8>(
    lines: &[Lanes],
    step: &DepthStep,
    (edges, risers, distances): (&mut [Lanes], &mut [Lanes], &mut [[i32; LANES]]),
    estimates: &mut [Lanes],
) {
    let n = lines
        .len()
        .min(edges.len())
        .min(risers.len())
        .min(distances.len())
        .min(estimates.len());
    let steps = Steps::new(step);
    let mut left = RunEnds::<LANES>::new();
    let mut before = [f32::NAN; LANES];
    for i in 0..n {
        edges[i] = steps.risers(&lines[i], &before);
        left.advance(&edges[i], &lines[i], &before);
        risers[i] = left.riser;
        distances[i] = left.distance;
        before = lines[i];
    }
    let mut right = RunEnds::<LANES>::new();
    let mut after = [f32::NAN; LANES];
    let mut edge = [f32::NAN; LANES];
    for i in (0..n).rev() {
        // The risers between this line and the next, found going forward (risers are
        // symmetric).
        right.advance(&edge, &lines[i], &after);
        let left = RunEnds {
            riser: risers[i],
            distance: distances[i],
        };
        estimates[i] = tread_values(&lines[i], &left, &right);
        after = lines[i];
        edge = edges[i];
    }
}

fn fit_row<const V: usize, const K: u8>(
    src: &[f32],
    width: usize,
    y: usize,
    step: &DepthStep,
    row: &mut [f32],
    measurements: Option<&[f32]>,
) {
    // The column pass is the last: it clamps to the row's measurements.
    let column = measurements.is_some();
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
        let mut v = fit_lanes(step, c, |d| {
            if column {
                let yy = y as isize + d;
                if yy < 0 || yy >= height as isize {
                    return None;
                }
                Some(src[yy as usize * width + xb..][..L].try_into().unwrap())
            } else {
                Some(centre[(xb as isize + d) as usize..][..L].try_into().unwrap())
            }
        });
        if let Some(m) = measurements {
            within_step(step, &mut v, m[xb..xb + L].try_into().unwrap());
        }
        row[xb..xb + L].copy_from_slice(&v);
    }
    let done = first + blocks * L;
    for x in (0..first).chain(done..width) {
        row[x] = fit_pixel_within(src, width, (x, y), step, measurements);
    }
}

dispatch! {
    /// The treads' sweeps of 16 lines (`crate::quantisation::ramps`) with the kernels of
    /// `isa`.
    ramp_sweep_fast => ramp_sweep(lines: &[Lanes], step: &DepthStep, ends: (&mut [Lanes], &mut [Lanes], &mut [[i32; LANES]]), estimates: &mut [Lanes])
}

dispatch! {
    /// One row `y` of a line-fit pass of quantised depth's conditioning with the kernels of
    /// `isa`: along the row, or with the row's `measurements` along the columns, clamped to
    /// within half a step of them.
    fit_row_fast => fit_row(src: &[f32], width: usize, y: usize, step: &DepthStep, row: &mut [f32], measurements: Option<&[f32]>)
}
