//! Pass 2, the z pyramid by rotated-grid subsampling (DESIGN.md §3.2; the reference's
//! `minify` shader, the slides' "z-MIP Generation Methods").
//!
//! Level i+1 has `max(1, ⌊size_i/2⌋)` texels per axis and point-samples level i at
//! `2p + (p.y & 1, p.x & 1)`, clamped. The alternating offset keeps the pyramid free of
//! directional bias; averaging would invent depths between surfaces.

use rayon::prelude::*;

use crate::constants::Z_LEVELS;
use crate::isa::Isa;
use crate::kernels::{downsample_row_fast, needs_sources};

/// Size of the level below a `(w, h)` level.
pub fn next_level_size(w: usize, h: usize) -> (usize, usize) {
    ((w / 2).max(1), (h / 2).max(1))
}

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

/// The closed form of [`ZPyramid::source_pixel`] where no clamp applies, as packed offsets:
/// entry `4m + 2p + q` is `(q·A + p·B) | (p·A + q·B) << 16` with `A = Σ 2^(m−j)` over odd
/// j ≤ m and `B` the same over even j ≥ 2, so that texel (x, y) of level m holds level-0
/// pixel `(x·2^m, y·2^m)` plus that entry, p = x & 1 and q = y & 1. (Each step down maps
/// (x, y) to (2x + (y & 1), 2y + (x & 1)), swapping the parities.) Entries past level 7 are
/// zero.
pub(crate) const SOURCE_OFFSETS: [u32; 32] = {
    let mut t = [0u32; 32];
    let mut i = 0;
    while i < 32 {
        let (m, p, q) = (i as u32 / 4, (i as u32 / 2) & 1, i as u32 & 1);
        let (mut a, mut b, mut j) = (0u32, 0u32, 1u32);
        while j <= m {
            if j % 2 == 1 {
                a += 1 << (m - j);
            } else {
                b += 1 << (m - j);
            }
            j += 1;
        }
        t[i] = (q * a + p * b) | (p * a + q * b) << 16;
        i += 1;
    }
    t
};

/// The level-0 pixel texel (x, y) of level `m` holds, by [`SOURCE_OFFSETS`]: exact for
/// texels inside their level where [`ZPyramid::sources_follow_the_rule`].
#[inline(always)]
pub(crate) fn source_by_rule(m: usize, x: i32, y: i32) -> (i32, i32) {
    let add = SOURCE_OFFSETS[4 * m + 2 * (x & 1) as usize + (y & 1) as usize];
    ((x << m) + (add & 0xFFFF) as i32, (y << m) + (add >> 16) as i32)
}

/// Packs a level-0 pixel for [`ZPyramid::sources`]: `x | y << 16`.
#[inline(always)]
pub(crate) fn pack_source(x: usize, y: usize) -> u32 {
    x as u32 | (y as u32) << 16
}

/// The camera-space z pyramid: level 0 (full resolution) and levels 1..=MAX_MIP_LEVEL, in
/// one allocation (levels one after another), plus for levels 1..=5 the level-0 pixel each
/// texel was copied from.
#[derive(Debug, Clone, Default)]
pub struct ZPyramid {
    z: Vec<f32>,
    sources: Vec<u32>,
    offsets: [usize; Z_LEVELS + 1],
    sizes: [(usize, usize); Z_LEVELS],
}

impl ZPyramid {
    /// An empty pyramid; [`ZPyramid::resize`] gives it storage.
    pub fn new() -> ZPyramid {
        ZPyramid::default()
    }

    /// Gives every level the size a `width×height` level 0 implies (each side below 2¹⁶).
    /// Allocates only when the size changes.
    pub fn resize(&mut self, width: usize, height: usize) {
        if self.sizes[0] == (width, height) && !self.z.is_empty() {
            return;
        }
        assert!(
            width < 1 << 16 && height < 1 << 16,
            "pyramid sides must be below 65536"
        );
        let (mut w, mut h) = (width, height);
        let mut total = 0;
        for i in 0..Z_LEVELS {
            self.sizes[i] = (w, h);
            self.offsets[i] = total;
            total += w * h;
            (w, h) = next_level_size(w, h);
        }
        self.offsets[Z_LEVELS] = total;
        self.z = vec![0.0; total];
        // Made by the first build that wants them (ZPyramid::build_with).
        self.sources = Vec::new();
    }

    /// Zeroes every level and source pixel, keeping the storage.
    pub fn clear(&mut self) {
        self.z.fill(0.0);
        self.sources.fill(0);
    }

    /// `(width, height)` of level `i`.
    pub fn size(&self, i: usize) -> (usize, usize) {
        self.sizes[i]
    }

    /// Level `i`, row-major.
    pub fn level(&self, i: usize) -> &[f32] {
        &self.z[self.offsets[i]..self.offsets[i + 1]]
    }

    /// Level 0, for the CSZ pass to write.
    pub fn level0_mut(&mut self) -> &mut [f32] {
        let end = self.offsets[1];
        &mut self.z[..end]
    }

    /// All levels, one after another (level i starts at [`ZPyramid::offset`]`(i)`).
    pub fn all_levels(&self) -> &[f32] {
        &self.z
    }

    /// Start of level `i` in [`ZPyramid::all_levels`].
    pub fn offset(&self, i: usize) -> usize {
        self.offsets[i]
    }

    /// For each texel of levels 1..=5 (indexed like [`ZPyramid::all_levels`] minus
    /// `offset(1)`), the level-0 pixel it holds, packed by [`pack_source`]; empty unless the
    /// last build made them ([`ZPyramid::has_sources`]).
    pub(crate) fn sources(&self) -> &[u32] {
        &self.sources
    }

    /// Whether [`ZPyramid::sources`] holds every texel's source pixel.
    pub(crate) fn has_sources(&self) -> bool {
        self.sources.len() == self.offsets[Z_LEVELS] - self.offsets[1]
    }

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

    /// z at texel (x, y) of level `m`, with the coordinates clamped to that level.
    #[inline(always)]
    pub fn fetch(&self, m: usize, x: i32, y: i32) -> f32 {
        let (w, h) = self.sizes[m];
        let x = x.clamp(0, w as i32 - 1) as usize;
        let y = y.clamp(0, h as i32 - 1) as usize;
        self.z[self.offsets[m] + y * w + x]
    }

    /// The level-0 pixel whose z texel (x, y) of level `m` holds (coordinates clamped to
    /// level m first): the rotated-grid offsets and edge clamps of the downsampling, followed
    /// down the levels.
    #[inline(always)]
    pub fn source_pixel(&self, m: usize, x: i32, y: i32) -> (i32, i32) {
        let (w, h) = self.sizes[m];
        let mut x = x.clamp(0, w as i32 - 1);
        let mut y = y.clamp(0, h as i32 - 1);
        for level in (0..m).rev() {
            let (lw, lh) = self.sizes[level];
            let nx = (2 * x + (y & 1)).min(lw as i32 - 1);
            let ny = (2 * y + (x & 1)).min(lh as i32 - 1);
            (x, y) = (nx, ny);
        }
        (x, y)
    }

    /// Whether [`SOURCE_OFFSETS`] gives every texel's source pixel exactly: no level above
    /// the last has a side of one texel, the only case where the sampling clamps (a level
    /// has ⌊side/2⌋ texels otherwise, so 2x + 1 stays inside its parent).
    pub(crate) fn sources_follow_the_rule(&self) -> bool {
        self.sizes[..Z_LEVELS - 1].iter().all(|&(w, h)| w >= 2 && h >= 2)
    }

    /// Bytes of storage held.
    pub fn bytes(&self) -> usize {
        self.z.capacity() * 4 + self.sources.capacity() * 4
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn source_offsets_are_source_pixel_where_no_level_is_one_texel_wide() {
        for (w, h) in [(32, 32), (33, 47), (97, 61), (64, 130), (41, 35)] {
            let mut p = ZPyramid::new();
            p.resize(w, h);
            assert!(p.sources_follow_the_rule(), "{w}x{h}");
            for m in 0..Z_LEVELS {
                let (lw, lh) = p.size(m);
                for y in 0..lh {
                    for x in 0..lw {
                        let (x, y) = (x as i32, y as i32);
                        let rule = source_by_rule(m, x, y);
                        assert_eq!(
                            rule,
                            p.source_pixel(m, x, y),
                            "{w}x{h} level {m} texel ({x}, {y})"
                        );
                    }
                }
            }
        }
        let mut p = ZPyramid::new();
        p.resize(40, 20);
        assert!(!p.sources_follow_the_rule(), "level 4 of 40x20 is one texel high");
    }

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
