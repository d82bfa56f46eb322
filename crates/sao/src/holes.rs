//! Holes in measured depth (0, NaN or +inf: no measurement) filled from their neighbours,
//! for the taps only.
//!
//! SAO reads a hole as background: infinitely far, so it occludes nothing and the taps that
//! land in it count as open sky. Sensor holes are not sky: a structured-light camera leaves
//! one beside every foreground edge (the projector's shadow, which lies on the background
//! surface), and on dark or shiny patches. [`fill_holes`] looks for the nearest
//! measurements on either side along a hole's row, within [`HOLE_FILL_RADIUS`] pixels: where
//! they are within [`HOLE_SAME_SURFACE`] of each other (one surface, a patch the sensor
//! missed) the hole gets the line between them, else the *farther* (the background surface,
//! where a shadow lies); then the same along the columns for what is left. A hole with no
//! measurement that near stays a hole. The caller runs SAO on the filled depth and marks the holes' own pixels as no
//! data again in the output ([`mark_holes`]): what a hole shows is not known, only what
//! its neighbours' taps see there.

use crate::constants::{HOLE_FILL_RADIUS, HOLE_SAME_SURFACE};
use crate::depth::check_buffers;
use crate::error::DepthError;
use crate::quantisation::measured;

/// Fills the holes of linear depth `depth` (`width × height`, row-major; metres, 0, NaN or
/// +inf for no measurement) into `out` (see the module docs); measurements are copied as
/// they are. Returns how many holes were filled.
pub fn fill_holes(depth: &[f32], width: usize, height: usize, out: &mut [f32]) -> Result<usize, DepthError> {
    check_buffers(width, height, &[depth.len(), out.len()])?;
    out.copy_from_slice(depth);
    let mut filled = 0;
    // Along the rows from the measurements, then along the columns from those and the rows'
    // fills, so that a hole is filled from its own row where it can be.
    for column in [false, true] {
        let (lines, len) = if column { (width, height) } else { (height, width) };
        let at = |line: usize, i: usize| {
            if column {
                i * width + line
            } else {
                line * width + i
            }
        };
        let mut src = vec![0.0f32; len];
        // The nearest measurement at or after each position (a backward sweep).
        let mut next = vec![None::<(usize, f32)>; len];
        for line in 0..lines {
            for (i, z) in src.iter_mut().enumerate() {
                *z = out[at(line, i)];
            }
            let mut ahead = None;
            for i in (0..len).rev() {
                if measured(src[i]) {
                    ahead = Some((i, src[i]));
                }
                next[i] = ahead;
            }
            let mut behind = None::<(usize, f32)>;
            for i in 0..len {
                if measured(src[i]) {
                    behind = Some((i, src[i]));
                    continue;
                }
                let near = |m: Option<(usize, f32)>| m.filter(|&(j, _)| j.abs_diff(i) <= HOLE_FILL_RADIUS);
                let fill = match (near(behind), near(next[i])) {
                    (Some((ja, a)), Some((jb, b))) => {
                        if (a - b).abs() <= HOLE_SAME_SURFACE * a.max(b) {
                            // One surface on both sides: the line between them.
                            let t = (i - ja) as f32 / (jb - ja) as f32;
                            a + t * (b - a)
                        } else {
                            a.max(b)
                        }
                    }
                    (Some((_, a)), None) | (None, Some((_, a))) => a,
                    (None, None) => continue,
                };
                out[at(line, i)] = fill;
                filled += 1;
            }
        }
    }
    Ok(filled)
}

/// Sets `visibility` to `background` (what SAO gives a hole: 1, unoccluded) wherever
/// `depth`, the depth before [`fill_holes`], has no measurement.
pub fn mark_holes(depth: &[f32], visibility: &mut [f32], background: f32) {
    for (v, &z) in visibility.iter_mut().zip(depth) {
        if !measured(z) {
            *v = background;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holes_take_the_farther_neighbour_and_wide_gaps_stay() {
        let (w, h) = (8, 1);
        let depth = [2.0, 0.0, f32::NAN, 5.0, 5.0, f32::INFINITY, 0.0, 0.0];
        let mut out = [0.0; 8];
        assert_eq!(fill_holes(&depth, w, h, &mut out).unwrap(), 5);
        assert_eq!(out, [2.0, 5.0, 5.0, 5.0, 5.0, 5.0, 5.0, 5.0]);
        let empty = [0.0f32; 2 * HOLE_FILL_RADIUS + 3];
        let mut far = empty;
        far[0] = 1.0;
        let mut out = [0.0; 2 * HOLE_FILL_RADIUS + 3];
        fill_holes(&far, far.len(), 1, &mut out).unwrap();
        assert_eq!(out[HOLE_FILL_RADIUS], 1.0);
        assert_eq!(out[HOLE_FILL_RADIUS + 1], 0.0, "beyond the radius stays a hole");
        // One surface on both sides: the line between them.
        let mut out = [0.0; 4];
        fill_holes(&[2.0, 0.0, 0.0, 2.15], 4, 1, &mut out).unwrap();
        assert!(
            (out[1] - 2.05).abs() < 1e-6 && (out[2] - 2.1).abs() < 1e-6,
            "{out:?}"
        );
        // Columns fill what rows could not.
        let depth = [0.0, 0.0, 3.0, 4.0];
        let mut out = [0.0; 4];
        assert_eq!(fill_holes(&depth, 2, 2, &mut out).unwrap(), 2);
        assert_eq!(out, [3.0, 4.0, 3.0, 4.0]);
        let mut v = [0.5; 4];
        mark_holes(&depth, &mut v, 1.0);
        assert_eq!(v, [1.0, 1.0, 0.5, 0.5]);
        assert!(fill_holes(&depth, 3, 2, &mut out).is_err());
        assert!(fill_holes(&[], 0, 0, &mut []).is_err());
    }
}
