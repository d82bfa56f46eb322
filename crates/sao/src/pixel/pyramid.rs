//! The z pyramid's storage (DESIGN.md §3.2): level 0 and levels 1..=MAX_MIP_LEVEL in one
//! allocation, the clamped fetch of a texel, and the level-0 pixel each texel holds, followed
//! down the levels or by the rotated-grid rule in closed form. [`crate::pyramid`] builds the
//! levels (its `impl ZPyramid` holds [`ZPyramid::build`] and [`ZPyramid::build_with`]) and
//! re-exports the type as `sao::pyramid::ZPyramid`; obscurance and the kernels read it.

use crate::constants::Z_LEVELS;

/// Size of the level below a `(w, h)` level.
pub fn next_level_size(w: usize, h: usize) -> (usize, usize) {
    ((w / 2).max(1), (h / 2).max(1))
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
    // The crate's, so that the build in `crate::pyramid` can fill them.
    pub(crate) z: Vec<f32>,
    pub(crate) sources: Vec<u32>,
    pub(crate) offsets: [usize; Z_LEVELS + 1],
    pub(crate) sizes: [(usize, usize); Z_LEVELS],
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
        let most = crate::depth::MAX_SIDE;
        assert!(
            width < most && height < most,
            "pyramid sides must be below {most}"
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
}
