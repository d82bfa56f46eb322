//! Quantised depth's conditioning ([`crate::quantisation`]): the treads' sweeps, 16 lines at
//! a time, with the transposes (in registers on AVX2 and AVX-512) and the combination of a
//! band of rows around them, and a row of one of the two line-fit passes 16 pixels at a time
//! (the neighbours at each offset are a run of the row, or of another row, so the lanes need
//! no gathers). The fits are the reference's own ([`LineFits`], sixteen lanes instead of one,
//! and [`within_step`]), so the bits are the reference's; pixels whose window leaves the
//! image along a row go through [`fit_pixel_within`] itself.

#[cfg(target_arch = "x86_64")]
use super::{avx2, avx512, AVX2, AVX512};
use crate::constants::CONDITION_RADIUS;
use crate::quantisation::ramps::{combine, tread_values, Lanes, RunEnds, Steps, LANES};
use crate::quantisation::{fit_lanes, fit_pixel_within, within_step, DepthStep};

/// The treads' estimates of 16 lines at once (`crate::quantisation::ramps`): `lines` lines in
/// sweep order, line i the 16 values of `data` from i·`stride`, forward to find the risers
/// between each line and the one before (`edges`) and each pixel's left run end (kept in
/// `risers` and `distances`), back to find its right one, from the same edges, and the
/// estimate.
fn ramp_sweep<const V: usize, const K: u8>(
    (data, stride, lines): (&[f32], usize, usize),
    step: &DepthStep,
    (edges, risers, distances): (&mut [Lanes], &mut [Lanes], &mut [[i32; LANES]]),
    estimates: &mut [Lanes],
) {
    let n = lines
        .min(edges.len())
        .min(risers.len())
        .min(distances.len())
        .min(estimates.len());
    let steps = Steps::new(step);
    let mut left = RunEnds::<LANES>::new();
    let mut before = [f32::NAN; LANES];
    // A strip of columns is read in place (stride: the image's width), a band's lines from
    // their own array (stride 16).
    let line = |i: usize| -> &Lanes { data[i * stride..][..LANES].try_into().unwrap() };
    for i in 0..n {
        let c = line(i);
        edges[i] = steps.risers(c, &before);
        left.advance(&edges[i], c, &before);
        risers[i] = left.riser;
        distances[i] = left.distance;
        before = *c;
    }
    let mut right = RunEnds::<LANES>::new();
    let mut after = [f32::NAN; LANES];
    let mut edge = [f32::NAN; LANES];
    for i in (0..n).rev() {
        // The risers between this line and the next, found going forward (risers are
        // symmetric).
        let c = line(i);
        right.advance(&edge, c, &after);
        let left = RunEnds {
            riser: risers[i],
            distance: distances[i],
        };
        estimates[i] = tread_values(c, &left, &right);
        after = *c;
        edge = edges[i];
    }
}

/// `dst[i][j] = src[j][i]`, in registers where the flavour has intrinsics for it.
#[inline(always)]
fn transpose16<const K: u8>(src: [&Lanes; LANES], dst: &mut [Lanes; LANES]) {
    #[cfg(target_arch = "x86_64")]
    if K == AVX512 {
        // SAFETY: K = AVX512 only inside `dispatch!`'s AVX-512 wrapper (features detected).
        return unsafe { avx512::transpose16_avx512(src, dst) };
    } else if K == AVX2 {
        // SAFETY: K = AVX2 only inside `dispatch!`'s AVX2 wrapper (AVX2 and FMA detected).
        return unsafe { avx2::transpose16_avx2(src, dst) };
    }
    for (i, d) in dst.iter_mut().enumerate() {
        for (j, s) in src.iter().enumerate() {
            d[j] = s[i];
        }
    }
}

/// A band's rows as the lines of its row sweep, one per x with the rows in the lanes
/// (`lines` holds `width` lines; NaN in the lanes of rows below the image).
fn band_lines<const V: usize, const K: u8>(band_depth: &[f32], width: usize, lines: &mut [Lanes]) {
    let rows = (band_depth.len() / width).min(LANES);
    // Block by block of 16 × 16, so that the lines written stay in the L1 cache (a whole
    // row at a time strode through all of them). A band of 16 rows reads its blocks in
    // place; a last band or block smaller than that goes through a tile with NaN beside it.
    let mut tile = [[f32::NAN; LANES]; LANES];
    for (x0, block) in (0..width).step_by(LANES).zip(lines.chunks_mut(LANES)) {
        let n = block.len();
        let row = |j: usize| &band_depth[j * width + x0..][..n];
        match <&mut [Lanes; LANES]>::try_from(&mut *block) {
            Ok(block) if rows == LANES => {
                transpose16::<K>(std::array::from_fn(|j| row(j).try_into().unwrap()), block);
            }
            _ => {
                for (j, t) in tile.iter_mut().enumerate().take(rows) {
                    t[..n].copy_from_slice(row(j));
                }
                let mut lines_t = [[f32::NAN; LANES]; LANES];
                transpose16::<K>(std::array::from_fn(|j| &tile[j]), &mut lines_t);
                block.copy_from_slice(&lines_t[..n]);
            }
        }
    }
}

/// A band's results (`band_out`, its rows of `width`): its row sweep's `estimates` (one line
/// per x) transposed back block by block of 16 × 16, and each row's pixels combined with the
/// column estimates `columns` (strip by strip of the image's `height` rows; the band starts
/// at row `y0`) and the measurements `band_depth`.
fn band_combine<const V: usize, const K: u8>(
    estimates: &[Lanes],
    band_depth: &[f32],
    width: usize,
    (columns, height, y0): (&[Lanes], usize, usize),
    band_out: &mut [f32],
) {
    let rows = band_out.len() / width;
    let mut lines = [[f32::NAN; LANES]; LANES];
    let mut block = [[f32::NAN; LANES]; LANES];
    for (strip, x0) in (0..width).step_by(LANES).enumerate() {
        let n = LANES.min(width - x0);
        // A last strip narrower than 16 keeps NaN in the lanes beside the image.
        let src: &[Lanes; LANES] = match estimates[x0..].first_chunk() {
            Some(whole) if n == LANES => whole,
            _ => {
                lines[..n].copy_from_slice(&estimates[x0..x0 + n]);
                lines[n..].fill([f32::NAN; LANES]);
                &lines
            }
        };
        transpose16::<K>(std::array::from_fn(|i| &src[i]), &mut block);
        for (j, row) in block.iter().enumerate().take(rows) {
            let at = j * width + x0;
            let column = &columns[strip * height + y0 + j];
            if n == LANES {
                let c: &Lanes = band_depth[at..at + LANES].try_into().unwrap();
                band_out[at..at + LANES].copy_from_slice(&combine(c, row, column));
            } else {
                let mut c = [f32::NAN; LANES];
                c[..n].copy_from_slice(&band_depth[at..at + n]);
                band_out[at..at + n].copy_from_slice(&combine(&c, row, column)[..n]);
            }
        }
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
    // costs a few scalar instructions, paid once for more lanes (half the instructions of
    // eight on AVX2 at radius 2; thirty-two save 2 % more).
    const L: usize = 16;
    const R: usize = CONDITION_RADIUS;
    let height = src.len() / width;
    let centre = &src[y * width..(y + 1) * width];
    // The rows at offsets −R..=R along a column (None off the image: an offset whose row is
    // off the image is skipped for all lanes alike, as the reference does).
    let rows: [Option<&[f32]>; 2 * R + 1] = std::array::from_fn(|i| {
        let yy = (y + i).checked_sub(R)?;
        (yy < height).then(|| &src[yy * width..(yy + 1) * width])
    });
    // Along a row the blocks whose windows stay inside it; along a column every block. A
    // last block that would run past them starts early instead, overlapping the one before
    // (a pixel's value depends on its neighbours alone, so it is written twice, the same).
    let (first, last) = if column {
        (0, width)
    } else {
        (R.min(width), width.saturating_sub(R))
    };
    let blocks = last >= first + L;
    let done = if blocks { last } else { first };
    let whole = if blocks { (last - first) / L } else { 0 };
    let overlap = (blocks && (last - first) % L != 0).then(|| last - L);
    let starts = (0..whole).map(|b| first + b * L).chain(overlap);
    for xb in starts {
        let c: &[f32; L] = centre[xb..xb + L].try_into().unwrap();
        let mut v = if column {
            let taps: [Option<&[f32; L]>; 2 * R + 1] =
                std::array::from_fn(|i| rows[i].map(|r| r[xb..xb + L].try_into().unwrap()));
            fit_lanes(step, c, |d| taps[(R as isize + d) as usize])
        } else {
            // The block and its window's R pixels on each side, sliced once.
            let window: &[f32; L + 2 * R] = centre[xb - R..xb + L + R].try_into().unwrap();
            let taps: [&[f32; L]; 2 * R + 1] = std::array::from_fn(|i| window[i..i + L].try_into().unwrap());
            fit_lanes(step, c, |d| Some(taps[(R as isize + d) as usize]))
        };
        if let Some(m) = measurements {
            within_step(step, &mut v, m[xb..xb + L].try_into().unwrap());
        }
        row[xb..xb + L].copy_from_slice(&v);
    }
    for x in (0..first).chain(done..width) {
        row[x] = fit_pixel_within(src, width, (x, y), step, measurements);
    }
}

dispatch! {
    /// The treads' sweeps of 16 lines (`crate::quantisation::ramps`) with the kernels of
    /// `isa`.
    ramp_sweep_fast => ramp_sweep(lines: (&[f32], usize, usize), step: &DepthStep, ends: (&mut [Lanes], &mut [Lanes], &mut [[i32; LANES]]), estimates: &mut [Lanes])
}

dispatch! {
    /// One row `y` of a line-fit pass of quantised depth's conditioning with the kernels of
    /// `isa`: along the row, or with the row's `measurements` along the columns, clamped to
    /// within half a step of them.
    fit_row_fast => fit_row(src: &[f32], width: usize, y: usize, step: &DepthStep, row: &mut [f32], measurements: Option<&[f32]>)
}

dispatch! {
    /// A band's rows as its row sweep's lines (`crate::quantisation::ramps`), with the kernels
    /// of `isa`.
    band_lines_fast => band_lines(band_depth: &[f32], width: usize, lines: &mut [Lanes])
}

dispatch! {
    /// A band's results from its row sweep and the column estimates
    /// (`crate::quantisation::ramps`), with the kernels of `isa`.
    band_combine_fast => band_combine(estimates: &[Lanes], band_depth: &[f32], width: usize, band_columns: (&[Lanes], usize, usize), band_out: &mut [f32])
}
