//! Pass 2, the z pyramid by rotated-grid subsampling (DESIGN.md §3.2; the reference's
//! `minify` shader, the slides' "z-MIP Generation Methods").
//!
//! Level i+1 has `max(1, ⌊size_i/2⌋)` texels per axis and point-samples level i at
//! `2p + (p.y & 1, p.x & 1)`, clamped. The alternating offset keeps the pyramid free of
//! directional bias; averaging would invent depths between surfaces.

use rayon::prelude::*;

use crate::constants::Z_LEVELS;

/// Size of the level below a `(w, h)` level.
pub fn next_level_size(w: usize, h: usize) -> (usize, usize) {
    ((w / 2).max(1), (h / 2).max(1))
}

/// Fills `dst` (`dw×dh`, the size [`next_level_size`] gives) from `src` (`sw×sh`).
pub fn downsample(src: &[f32], sw: usize, sh: usize, dst: &mut [f32], dw: usize, dh: usize) {
    assert_eq!(src.len(), sw * sh);
    assert_eq!(dst.len(), dw * dh);
    dst.par_chunks_mut(dw).enumerate().for_each(|(py, row)| {
        for (px, out) in row.iter_mut().enumerate() {
            let sx = (2 * px + (py & 1)).min(sw - 1);
            let sy = (2 * py + (px & 1)).min(sh - 1);
            *out = src[sy * sw + sx];
        }
    });
}

/// The camera-space z pyramid: level 0 (full resolution) and levels 1..=MAX_MIP_LEVEL.
#[derive(Debug, Clone, Default)]
pub struct ZPyramid {
    levels: [Vec<f32>; Z_LEVELS],
    sizes: [(usize, usize); Z_LEVELS],
}

impl ZPyramid {
    /// An empty pyramid; [`ZPyramid::resize`] gives it storage.
    pub fn new() -> ZPyramid {
        ZPyramid::default()
    }

    /// Gives every level the size a `width×height` level 0 implies. Allocates only when the
    /// size changes.
    pub fn resize(&mut self, width: usize, height: usize) {
        if self.sizes[0] == (width, height) && !self.levels[0].is_empty() {
            return;
        }
        let (mut w, mut h) = (width, height);
        for i in 0..Z_LEVELS {
            self.sizes[i] = (w, h);
            self.levels[i] = vec![0.0; w * h];
            (w, h) = next_level_size(w, h);
        }
    }

    /// `(width, height)` of level `i`.
    pub fn size(&self, i: usize) -> (usize, usize) {
        self.sizes[i]
    }

    /// Level `i`, row-major.
    pub fn level(&self, i: usize) -> &[f32] {
        &self.levels[i]
    }

    /// Level 0, for the CSZ pass to write.
    pub fn level0_mut(&mut self) -> &mut [f32] {
        &mut self.levels[0]
    }

    /// Builds levels 1..=MAX_MIP_LEVEL from level 0.
    pub fn build(&mut self) {
        for i in 1..Z_LEVELS {
            let (sw, sh) = self.sizes[i - 1];
            let (dw, dh) = self.sizes[i];
            let (lower, upper) = self.levels.split_at_mut(i);
            downsample(&lower[i - 1], sw, sh, &mut upper[0], dw, dh);
        }
    }

    /// z at texel (x, y) of level `m`, with the coordinates clamped to that level.
    #[inline(always)]
    pub fn fetch(&self, m: usize, x: i32, y: i32) -> f32 {
        let (w, h) = self.sizes[m];
        let x = x.clamp(0, w as i32 - 1) as usize;
        let y = y.clamp(0, h as i32 - 1) as usize;
        self.levels[m][y * w + x]
    }

    /// The level-0 pixel whose z texel (x, y) of level `m` holds (coordinates clamped to
    /// level m first): the rotated-grid offsets and edge clamps of [`downsample`], followed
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

    /// Bytes of storage held.
    pub fn bytes(&self) -> usize {
        self.levels.iter().map(|l| l.capacity() * 4).sum()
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
}
