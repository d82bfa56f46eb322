//! One pixel at a time: the scalar formulas of the passes, the reference functions built
//! from them for one pixel, quad or texel, and the types they read (DESIGN.md §3).
//!
//! The passes' reference loops ([`crate::pyramid`], [`crate::obscurance`], [`crate::blur`])
//! and the SIMD kernels ([`crate::kernels`]) both call these; the kernels also take them for
//! the pixels a block cannot cover. So they live below both, and import neither: the passes
//! call the kernels, the kernels call down to here, and nothing here calls up.
//!
//! - [`pyramid`]: the z pyramid's storage ([`ZPyramid`](pyramid::ZPyramid), public as
//!   `sao::pyramid::ZPyramid`), its clamped fetch, each texel's source pixel and the
//!   rotated-grid rule that gives it in closed form.
//! - [`obscurance`]: the spiral tap, the per-pixel rotation, a tap's offset and mip level, the
//!   falloff kernels and dot products; the reference visibility of a pixel and a quad, and
//!   their store.
//! - [`horizon`]: the `accurate` preset's horizon estimator: slices from the tap star,
//!   horizons per arm and GTAO's cosine-weighted integral.
//! - [`blur`]: the blur axis, a tap's weight and the reference blur of one pixel.
//!
//! The CSZ pass has no entry here: its scalar function, [`crate::csz::csz_value`], is public
//! and the kernels only match it.

pub(crate) mod blur;
pub(crate) mod horizon;
pub(crate) mod obscurance;
pub(crate) mod pyramid;
