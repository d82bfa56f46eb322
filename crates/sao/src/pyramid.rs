//! Pass 2, the z pyramid by rotated-grid subsampling (DESIGN.md §3.2; the reference's
//! `minify` shader, the slides' "z-MIP Generation Methods").
//!
//! Level i+1 has `max(1, ⌊size_i/2⌋)` texels per axis and point-samples level i at
//! `2p + (p.y & 1, p.x & 1)`, clamped. The alternating offset keeps the pyramid free of
//! directional bias; averaging would invent depths between surfaces.
//!
//! The pyramid's storage, [`ZPyramid`], and its per-texel reads live below the kernels (the
//! crate's `pixel::pyramid`); the build is here.

use rayon::prelude::*;

use crate::constants::Z_LEVELS;
use crate::isa::Isa;
use crate::kernels::{downsample_row_fast, needs_sources};
use crate::pixel::pyramid::pack_source;
pub use crate::pixel::pyramid::{next_level_size, ZPyramid};

/// Fills `dst` (`dw×dh`, the size [`next_level_size`] gives) from `src` (`sw×sh`).
#[cfg(test)]
fn downsample(src: &[f32], sw: usize, sh: usize, dst: &mut [f32], dw: usize, dh: usize) {
    assert_eq!(src.len(), sw * sh);
    assert_eq!(dst.len(), dw * dh);
    dst.par_chunks_mut(dw)
        .enumerate()
        .for_each(|(py, row)| downsample_row_from(src, None, (sw, sh), py, 0, row, &mut []));
}

/// The texel of an `sw`×`sh` level that texel (px, py) of the next level point-samples.
#[inline(always)]
fn sample_of(px: usize, py: usize, sw: usize, sh: usize) -> (usize, usize) {
    ((2 * px + (py & 1)).min(sw - 1), (2 * py + (px & 1)).min(sh - 1))
}

/// Texels `from..` of row `py` of the level below an `sw`×`sh` level `src`, and unless
/// `source_row` is empty their source pixels: level 0's texels sampled, or the `inherited`
/// sources of a deeper `src` (as [`downsample_row_fast`] takes them).
pub(crate) fn downsample_row_from(
    src: &[f32],
    inherited: Option<&[u32]>,
    (sw, sh): (usize, usize),
    py: usize,
    from: usize,
    z_row: &mut [f32],
    source_row: &mut [u32],
) {
    for px in from..z_row.len() {
        let (sx, sy) = sample_of(px, py, sw, sh);
        let j = sy * sw + sx;
        z_row[px] = src[j];
        if !source_row.is_empty() {
            source_row[px] = match inherited {
                Some(sources) => sources[j],
                None => pack_source(sx, sy),
            };
        }
    }
}

impl ZPyramid {
    /// Builds levels 1..=MAX_MIP_LEVEL from level 0 with the scalar reference path, and the
    /// level-0 pixel each texel holds: obscurance with any [`Isa`] can read the result.
    pub fn build(&mut self) {
        self.build_levels(Isa::REFERENCE, true)
    }

    /// [`ZPyramid::build`] with the kernels of `isa` (every choice gives the same bits),
    /// keeping only what obscurance with the same `isa` reads: the source pixels only where
    /// its taps cannot derive them from the rotated-grid rule (a level one texel wide).
    pub fn build_with(&mut self, isa: Isa) {
        let with_sources = needs_sources(isa, self);
        self.build_levels(isa, with_sources)
    }

    /// The build, with the source pixels only `with_sources` (otherwise
    /// [`ZPyramid::sources`] is empty). Allocates the sources the first time they are
    /// wanted at this size.
    fn build_levels(&mut self, isa: Isa, with_sources: bool) {
        let base = self.offsets[1];
        let n = self.offsets[Z_LEVELS] - base;
        if !with_sources {
            self.sources.clear();
        } else if self.sources.len() != n {
            self.sources.clear();
            self.sources.resize(n, 0);
        }
        for i in 1..Z_LEVELS {
            let (sw, sh) = self.sizes[i - 1];
            let (dw, dh) = self.sizes[i];
            let (z_lower, z_upper) = self.z.split_at_mut(self.offsets[i]);
            let src = &z_lower[self.offsets[i - 1]..];
            let z_rows = z_upper[..dw * dh]
                .par_chunks_mut(dw)
                .enumerate()
                .with_min_len((1 << 14) / dw + 1);
            // One row, with its sources unless `source_row` is empty.
            let row = |py: usize, z_row: &mut [f32], inherited: Option<&[u32]>, source_row: &mut [u32]| {
                let mut done = 0;
                if isa != Isa::REFERENCE {
                    downsample_row_fast(isa, src, inherited, (sw, sh), py, z_row, source_row, &mut done);
                }
                downsample_row_from(src, inherited, (sw, sh), py, done, z_row, source_row);
            };
            if !with_sources {
                z_rows.for_each(|(py, z_row)| row(py, z_row, None, &mut []));
                continue;
            }
            let (s_lower, s_upper) = self.sources.split_at_mut(self.offsets[i] - base);
            // Level 1's sources are the level-0 texels sampled; deeper levels inherit theirs.
            let inherited = (i > 1).then(|| &s_lower[self.offsets[i - 1] - base..]);
            let source_rows = s_upper[..dw * dh].par_chunks_mut(dw);
            z_rows
                .zip(source_rows)
                .for_each(|((py, z_row), source_row)| row(py, z_row, inherited, source_row));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotated_grid_rule_on_a_hand_checked_grid() {
        // 5×4 level 0 with value 10·y + x.
        let src: Vec<f32> = (0..4)
            .flat_map(|y| (0..5).map(move |x| (10 * y + x) as f32))
            .collect();
        let (dw, dh) = next_level_size(5, 4);
        assert_eq!((dw, dh), (2, 2));
        let mut dst = vec![0.0; 4];
        downsample(&src, 5, 4, &mut dst, dw, dh);
        // p = (0,0): (0,0); p = (1,0): (2, 1); p = (0,1): (1, 2); p = (1,1): (3, 3).
        assert_eq!(dst, [0.0, 12.0, 21.0, 33.0]);
    }

    #[test]
    fn offsets_clamp_at_odd_edges_and_levels_stop_at_one() {
        let src = [1.0, 2.0, 3.0]; // 3×1
        let mut dst = [0.0];
        downsample(&src, 3, 1, &mut dst, 1, 1);
        assert_eq!(dst, [1.0]);
        let src = [1.0, 2.0]; // 1×2: p = (0,0) reads (0, 0)
        downsample(&src, 1, 2, &mut dst, 1, 1);
        assert_eq!(dst, [1.0]);
        let mut p = ZPyramid::new();
        p.resize(3, 70);
        assert_eq!(
            (0..6).map(|i| p.size(i)).collect::<Vec<_>>(),
            [(3, 70), (1, 35), (1, 17), (1, 8), (1, 4), (1, 2)]
        );
    }

    #[test]
    fn source_pixels_hold_the_texels_values() {
        for (w, h) in [(64, 48), (67, 45), (5, 97), (1, 1)] {
            let mut p = ZPyramid::new();
            p.resize(w, h);
            for (i, z) in p.level0_mut().iter_mut().enumerate() {
                *z = i as f32;
            }
            p.build();
            for m in 0..Z_LEVELS {
                let (lw, lh) = p.size(m);
                for y in -2..lh as i32 + 2 {
                    for x in -2..lw as i32 + 2 {
                        let (sx, sy) = p.source_pixel(m, x, y);
                        assert!(sx >= 0 && sy >= 0 && (sx as usize) < w && (sy as usize) < h);
                        let want = (sy as usize * w + sx as usize) as f32;
                        assert_eq!(p.fetch(m, x, y), want, "{w}x{h} level {m} ({x},{y})");
                        if m > 0 {
                            let cx = x.clamp(0, lw as i32 - 1) as usize;
                            let cy = y.clamp(0, lh as i32 - 1) as usize;
                            let packed = p.sources()[p.offset(m) - p.offset(1) + cy * lw + cx];
                            assert_eq!(packed, pack_source(sx as usize, sy as usize));
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn every_isa_builds_the_same_levels_and_true_sources() {
        // 40x20 has a one-texel level (the fast taps then read sources), 64x48 has none.
        for (w, h) in [(40, 20), (64, 48), (3, 70), (131, 77)] {
            let mut reference = ZPyramid::new();
            reference.resize(w, h);
            for (i, z) in reference.level0_mut().iter_mut().enumerate() {
                *z = -1.0 - (i as f32 * 0.37).sin();
            }
            let mut fast = reference.clone();
            reference.build();
            for isa in Isa::available() {
                fast.build_with(isa);
                assert_eq!(fast.all_levels(), reference.all_levels(), "{isa} {w}x{h}");
                assert_eq!(fast.has_sources(), needs_sources(isa, &fast), "{isa} {w}x{h}");
                if fast.has_sources() {
                    assert_eq!(fast.sources(), reference.sources(), "{isa} {w}x{h}");
                } else {
                    assert!(fast.sources().is_empty());
                }
            }
        }
    }
}
