//! The first pass of quantised depth's conditioning: each tread of the staircase turned back
//! into the ramp it was rounded from.
//!
//! A slanted surface rounded to steps becomes treads (runs of equal values) and risers (one
//! step between neighbours). Where a run is bounded on both sides by a riser of about one
//! step, one up and one down the slope, the true surface crosses the level halfway between
//! the two treads at each riser; the linear interpolation between those two crossings is the
//! surface, however wide the tread. A fixed window cannot do that: wherever treads are wider
//! than the fits' window (surfaces nearly facing the camera, or steps that are large against
//! the surface's change, as 1-px disparity), the fits see a flat tread and keep it.
//!
//! Per pixel and along each axis: walk both ways over the run of values equal to the pixel's
//! (at most [`RAMP_REACH`] pixels to the first that differs); the pixel that ends the run on
//! each side must be a measurement within [`CONDITION_RANGE`] steps of the run (a riser, not
//! a depth edge or a hole), and the two risers must go opposite ways (a tread on a slope, not
//! a ridge or a trough). Then the axis's estimate is the interpolation between the two
//! risers' midpoints, half a pixel outside each end of the run. The pixel gets the mean of
//! the estimates of the axes that have one, or stays as it is. The line fits that follow
//! smooth what is left (steep slopes, where each pixel is its own tread) and the last pass
//! clamps the result to within half a step of the measurement.
//!
//! [`ramp_pixel`] is the scalar reference, one walk per pixel; [`ramps_fast`] sweeps each
//! column (16 at a time) and each row (16 rows at a time, transposed) forward and back,
//! carrying each run's riser and the distance from it ([`RunEnds`]), with the same lane
//! functions, so it gives the same bits.

use rayon::prelude::*;

use super::{disparity_scale, measured, DepthStep};
use crate::constants::{CONDITION_RANGE, RAMP_REACH};
use crate::isa::Isa;
use crate::kernels::{band_combine_fast, band_lines_fast, ramp_sweep_fast};

/// Lanes of the fast path's sweeps: columns of a strip, or rows of a band.
pub(crate) const LANES: usize = 16;

/// One pixel of each lane.
pub(crate) type Lanes = [f32; LANES];

/// [`DepthStep::uncertainty`] as one formula for every kind, base + z²·k, so that the
/// sweeps' loops hold no branch on the kind: (metres, 0) for linear steps and
/// (0, [`disparity_scale`]) for disparity give the same bits as the kind's own formula (x + 0
/// and 0 + x are x) wherever z is finite, and a riser is never taken where it is not.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Steps {
    base: f32,
    per_z_squared: f32,
}

impl Steps {
    /// The formula of `step`.
    pub(crate) fn new(step: &DepthStep) -> Steps {
        let (base, per_z_squared) = match *step {
            DepthStep::None => (0.0, 0.0),
            DepthStep::Linear { metres } => (metres, 0.0),
            DepthStep::Disparity {
                pixels,
                focal_baseline,
            } => (0.0, disparity_scale(pixels, focal_baseline)),
        };
        Steps { base, per_z_squared }
    }

    /// The risers between pixels `c` and the pixels `v` beside them: their midpoints, where
    /// both are measurements within [`CONDITION_RANGE`] steps of each other (a step, not a
    /// depth edge or a hole; the steps taken at the midpoint). Symmetric to the bit in `c`
    /// and `v`, so that the two runs beside a boundary agree on it and a sweep finds it once
    /// for both; NaN where there is none.
    #[inline(always)]
    pub(crate) fn risers<const L: usize>(&self, c: &[f32; L], v: &[f32; L]) -> [f32; L] {
        let mut out = [0.0; L];
        for l in 0..L {
            let mid = 0.5 * (c[l] + v[l]);
            let u = self.base + mid * mid * self.per_z_squared;
            let riser = measured(c[l]) & measured(v[l]) & ((v[l] - c[l]).abs() <= u * CONDITION_RANGE);
            out[l] = if riser { mid } else { f32::NAN };
        }
        out
    }
}

/// Per lane, one end of the run a pixel is in: the riser there (NaN where there is none)
/// and how far it is (the distance to the first pixel that differs; [`RAMP_REACH`] + 1
/// stands for anything farther).
#[derive(Debug, Clone, Copy)]
pub(crate) struct RunEnds<const L: usize> {
    pub(crate) riser: [f32; L],
    pub(crate) distance: [i32; L],
}

impl<const L: usize> RunEnds<L> {
    /// Before a sweep's first pixel.
    pub(crate) fn new() -> RunEnds<L> {
        RunEnds {
            riser: [f32::NAN; L],
            distance: [0; L],
        }
    }

    /// On to the next pixels `c` of a sweep, `before` the ones it came from (NaN before the
    /// first: never the same bits as a measurement, never a riser), `r` the risers between
    /// them ([`Steps::risers`]): the same run goes on where the bits are the same, else a run
    /// starts there.
    #[inline(always)]
    pub(crate) fn advance(&mut self, r: &[f32; L], c: &[f32; L], before: &[f32; L]) {
        for l in 0..L {
            // Selects as masks: written as `if`, the distance's became a branch per lane.
            let keep = -((c[l].to_bits() == before[l].to_bits()) as i32);
            let longer = (self.distance[l] + 1).min(RAMP_REACH as i32 + 1);
            self.distance[l] = (longer & keep) | (1 & !keep);
            let riser = (self.riser[l].to_bits() & keep as u32) | (r[l].to_bits() & !keep as u32);
            self.riser[l] = f32::from_bits(riser);
        }
    }
}

/// Each lane's estimate along the axis from its run's two ends: the line from the left
/// riser, half a pixel outside the run's start, to the right one, half a pixel outside its
/// end, where both are risers within [`RAMP_REACH`] going opposite ways and `c` is a
/// measurement; NaN elsewhere.
#[inline(always)]
pub(crate) fn tread_values<const L: usize>(c: &[f32; L], left: &RunEnds<L>, right: &RunEnds<L>) -> [f32; L] {
    let mut v = [0.0; L];
    for l in 0..L {
        let (zl, zr) = (left.riser[l], right.riser[l]);
        let (kl, kr) = (left.distance[l], right.distance[l]);
        let slope = ((zl < c[l]) & (zr > c[l])) | ((zl > c[l]) & (zr < c[l]));
        let near = (kl <= RAMP_REACH as i32) & (kr <= RAMP_REACH as i32);
        // The run is kl + kr − 1 pixels long; the left riser is kl − ½ pixels away.
        let inverse_length = 1.0 / (kl + kr - 1) as f32;
        let value = zl + (zr - zl) * ((kl as f32 - 0.5) * inverse_length);
        v[l] = if slope & near & measured(c[l]) {
            value
        } else {
            f32::NAN
        };
    }
    v
}

/// The pixels' results from their measurements `c` and the row's and the column's estimates
/// (NaN where none): the mean of the two, the one there is, or `c`. Selects, no branches:
/// with one estimate e the mean is ½·(e + e), which is e exactly.
#[inline(always)]
pub(crate) fn combine<const L: usize>(c: &[f32; L], row: &[f32; L], column: &[f32; L]) -> [f32; L] {
    let mut v = [0.0; L];
    for l in 0..L {
        // Selects as masks, so that the lanes' loop has no branches.
        let has_row = -(measured(row[l]) as i32) as u32;
        let has_column = -(measured(column[l]) as i32) as u32;
        let (r, k) = (row[l].to_bits(), column[l].to_bits());
        let a = f32::from_bits((r & has_row) | (k & !has_row));
        let b = f32::from_bits((k & has_column) | (r & !has_column));
        let mean = (0.5 * (a + b)).to_bits();
        let any = has_row | has_column;
        v[l] = f32::from_bits((mean & any) | (c[l].to_bits() & !any));
    }
    v
}

/// The scalar reference of one pixel (see the module docs).
pub(crate) fn ramp_pixel(depth: &[f32], width: usize, (x, y): (usize, usize), step: &DepthStep) -> f32 {
    let height = depth.len() / width;
    let c = [depth[y * width + x]];
    let steps = Steps::new(step);
    // The end of the pixel's run one way: the riser where it differs (NaN off the image,
    // as the sweeps see it), or none within reach.
    let end = |(dx, dy): (isize, isize)| -> RunEnds<1> {
        for k in 1..=RAMP_REACH {
            let (xx, yy) = (x as isize + dx * k as isize, y as isize + dy * k as isize);
            let v = if xx < 0 || yy < 0 || xx >= width as isize || yy >= height as isize {
                f32::NAN
            } else {
                depth[yy as usize * width + xx as usize]
            };
            if v.to_bits() != c[0].to_bits() {
                return RunEnds {
                    riser: steps.risers(&c, &[v]),
                    distance: [k as i32],
                };
            }
        }
        RunEnds {
            riser: [f32::NAN],
            distance: [RAMP_REACH as i32 + 1],
        }
    };
    let along = |(dx, dy): (isize, isize)| tread_values(&c, &end((-dx, -dy)), &end((dx, dy)));
    combine(&c, &along((1, 0)), &along((0, 1)))[0]
}

/// A sweep's images: its lines of lanes (a band's rows transposed, or the last strip's
/// columns beside NaN; other strips are read in place), its per-line state, and the
/// estimates of a band's rows.
#[derive(Debug, Clone, Default)]
struct Sweep {
    lines: Vec<Lanes>,
    ends: SweepEnds,
    estimates: Vec<Lanes>,
}

/// A sweep's per-line state: the risers between each line and the one before, and the
/// forward pass's run ends.
#[derive(Debug, Clone, Default)]
struct SweepEnds {
    edges: Vec<Lanes>,
    risers: Vec<Lanes>,
    distances: Vec<[i32; LANES]>,
}

impl SweepEnds {
    /// Sweeps `lines` lines of 16 values of `data`, `stride` apart, with the kernels of
    /// `isa`, into `estimates` (one per line).
    fn run(&mut self, isa: Isa, step: &DepthStep, lines: (&[f32], usize, usize), estimates: &mut [Lanes]) {
        let n = lines.2;
        self.edges.resize(n, [0.0; LANES]);
        self.risers.resize(n, [0.0; LANES]);
        self.distances.resize(n, [0; LANES]);
        let ends = (&mut self.edges[..], &mut self.risers[..], &mut self.distances[..]);
        ramp_sweep_fast(isa, lines, step, ends, estimates);
    }

    /// Lanes' worth of the images' capacity.
    fn capacity(&self) -> usize {
        self.edges.capacity() + self.risers.capacity() + self.distances.capacity()
    }
}

impl Sweep {
    /// Sweeps strip `strip`'s rows into `estimates`: in place in `depth`, or where the strip
    /// is narrower than 16 columns copied into `lines` with NaN beside the image.
    fn columns(
        &mut self,
        isa: Isa,
        (depth, width): (&[f32], usize),
        step: &DepthStep,
        strip: usize,
        estimates: &mut [Lanes],
    ) {
        let height = depth.len() / width;
        let x0 = strip * LANES;
        let n = LANES.min(width - x0);
        if n == LANES {
            return self.ends.run(isa, step, (&depth[x0..], width, height), estimates);
        }
        self.lines.clear();
        self.lines.extend(depth.chunks_exact(width).map(|row| {
            let mut lanes = [f32::NAN; LANES];
            lanes[..n].copy_from_slice(&row[x0..x0 + n]);
            lanes
        }));
        let lines = (bytemuck::cast_slice(&self.lines), LANES, height);
        self.ends.run(isa, step, lines, estimates);
    }

    /// Sweeps band `band`'s rows (one line per x, the rows in the lanes, NaN below the image)
    /// and combines each pixel's row estimate with its column's into `band_out`.
    fn rows(
        &mut self,
        isa: Isa,
        (depth, width): (&[f32], usize),
        step: &DepthStep,
        columns: &[Lanes],
        band: usize,
        band_out: &mut [f32],
    ) {
        let height = depth.len() / width;
        let y0 = band * LANES;
        let rows = band_out.len() / width;
        let band_depth = &depth[y0 * width..][..rows * width];
        // Every lane of every line is written below: no fill first.
        self.lines.resize(width, [f32::NAN; LANES]);
        band_lines_fast(isa, band_depth, width, &mut self.lines);
        self.estimates.resize(width, [0.0; LANES]);
        let lines = (bytemuck::cast_slice(&self.lines), LANES, width);
        self.ends.run(isa, step, lines, &mut self.estimates);
        let band_columns = (columns, height, y0);
        band_combine_fast(isa, &self.estimates, band_depth, width, band_columns, band_out);
    }
}

/// The sweeps' images, one set per worker thread, kept between frames so that a frame
/// after the first allocates nothing.
#[derive(Debug, Clone, Default)]
pub(crate) struct Sweeps(Vec<Sweep>);

impl Sweeps {
    /// The bytes the images hold.
    pub(crate) fn bytes(&self) -> usize {
        let lanes = |s: &Sweep| s.lines.capacity() + s.ends.capacity() + s.estimates.capacity();
        self.0.iter().map(|s| 4 * LANES * lanes(s)).sum()
    }
}

/// The fast path of the pass: `depth` (`width` columns) into `out`, the same bits as
/// [`ramp_pixel`] at every pixel. `columns` (at least the image's size, rounded up to whole
/// strips) holds the column estimates, strip by strip of [`LANES`] columns, each strip's rows
/// in order. The strips, then the bands of rows, are shared evenly among the workers.
pub(crate) fn ramps_fast(
    isa: Isa,
    depth: &[f32],
    width: usize,
    step: &DepthStep,
    columns: &mut [Lanes],
    sweeps: &mut Sweeps,
    out: &mut [f32],
) {
    let height = depth.len() / width;
    let workers = rayon::current_num_threads().max(1);
    if sweeps.0.len() < workers {
        sweeps.0.resize_with(workers, Sweep::default);
    }
    let strips = width.div_ceil(LANES);
    let columns = &mut columns[..strips * height];
    let per_worker = strips.div_ceil(workers);
    columns
        .par_chunks_mut(per_worker * height)
        .zip(sweeps.0.par_iter_mut())
        .enumerate()
        .for_each(|(worker, (chunk, sweep))| {
            for (k, estimates) in chunk.chunks_mut(height).enumerate() {
                sweep.columns(isa, (depth, width), step, worker * per_worker + k, estimates);
            }
        });
    let columns = &columns[..];
    let per_worker = height.div_ceil(LANES).div_ceil(workers);
    out.par_chunks_mut(per_worker * LANES * width)
        .zip(sweeps.0.par_iter_mut())
        .enumerate()
        .for_each(|(worker, (chunk, sweep))| {
            for (k, band_out) in chunk.chunks_mut(LANES * width).enumerate() {
                sweep.rows(
                    isa,
                    (depth, width),
                    step,
                    columns,
                    worker * per_worker + k,
                    band_out,
                );
            }
        });
}
