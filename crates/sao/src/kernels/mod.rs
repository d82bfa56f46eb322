//! The fast path: the CSZ, pyramid, obscurance and blur passes over 8 or 16 pixels at a time.
//!
//! Each kernel is written once over fixed-size lane arrays (`[f32; L]`) with exactly the
//! operations, in exactly the order, of the scalar reference path ([`crate::csz::csz_value`]
//! and the per-pixel functions of [`crate::pixel`], which [`crate::obscurance`] and
//! [`crate::blur`] run for every pixel), and is compiled three times: plain, with AVX2 (L = 8)
//! and with AVX-512 (L = 16), chosen at run time ([`Isa::best`]; an [`Isa`] value is proof of
//! detection). The compiler turns the lane loops into vector instructions; where it does not
//! do that well (the obscurance block set-up and its taps' gathers, the blur rows, the
//! pyramid rows, and on AVX-512 CSZ) [`avx2`] and [`avx512`] write the same
//! operations with intrinsics. Nothing reassociates floating-point operations, and
//! multiply-adds are fused exactly where the reference fuses them (`mul_add`), so every path
//! gives the reference's bits, which the tests check. Where the pyramid's rotated-grid rule
//! holds, the AVX-512 and lane taps compute a deeper texel's source pixel from it
//! ([`crate::pixel::pyramid::SOURCE_OFFSETS`]) instead of reading [`ZPyramid::sources`],
//! which is then not built ([`needs_sources`]). Pixels a block cannot cover (image edges, odd
//! tails) go through the scalar functions themselves.
//!
//! A file per pass and instruction set:
//!
//! - this file: `dispatch!`, which makes a pass's entry `*_fast(isa, …)` from its lane kernel
//!   (the `#[target_feature]` wrappers and the match on the [`Isa`]), the kernel flavours
//!   `K`, [`needs_sources`], what the lane kernels and the intrinsics share ([`Levels`] and
//!   [`TapLanes`] for the taps, [`BlurOutput`] and the blur rows' chunk), and
//!   `falloff_factors!`, the falloff kernels on vectors of either instruction set;
//! - [`csz`], [`pyramid`], [`obscurance`], [`blur`]: each pass's lane kernels, generic over
//!   the lane count L and the flavour K, and its entries (re-exported here); [`resolve`] the
//!   upsample (whose AVX2 row the AVX-512 flavour runs too: an AVX-512 [`Isa`] is
//!   detected with AVX2 and FMA) and the accumulation, [`quantisation`] quantised depth's
//!   treads and line fits;
//! - [`avx2`]: the AVX2 intrinsics (in `avx2/obscurance.rs` the obscurance block set-up,
//!   taps and store; the blur block and, in `avx2/blur.rs`, the horizontal rows and
//!   vertical row pairs; the pyramid rows in `avx2/pyramid.rs`; quantised depth's 16 × 16
//!   transposes in `avx2/quantisation.rs`; the 8-bit packing);
//! - [`avx512`]: the AVX-512 intrinsics, one file per pass.
//!
//! Imports flow one way: the passes call the entries; the lane kernels call the intrinsics;
//! both take the shared types from this file and call down to [`crate::pixel`] (the scalar
//! formulas and edge fallbacks they share with the reference path) and to the key, uniforms
//! and constants, never up to a pass module.
//!
//! The only `unsafe` of the crate is here: calling a `#[target_feature]` function after
//! detecting the feature, and the intrinsics' loads, stores and gathers, whose bounds the
//! kernels establish.

// Lane loops index several lane arrays in step by design.
#![allow(clippy::needless_range_loop)]

use crate::constants::{MAX_BLUR_RADIUS, MAX_BLUR_STRIDE, Z_LEVELS};
use crate::isa::{Isa, IsaKind};
use crate::key::pack_visibility;
use crate::pixel::pyramid::ZPyramid;

/// Whether the kernels of `isa` read [`ZPyramid::sources`] for this pyramid (its size): the
/// lane, AVX2 and AVX-512 taps only where the rotated-grid rule does not hold; the scalar
/// reference follows [`ZPyramid::source_pixel`] down the levels.
pub(crate) fn needs_sources(isa: Isa, zs: &ZPyramid) -> bool {
    isa.kind() != IsaKind::Reference && !zs.sources_follow_the_rule()
}

/// Kernel flavours, the `K` parameter of the lane kernels.
const PORTABLE: u8 = 0;
const AVX2: u8 = 1;
const AVX512: u8 = 2;

// What the lane kernels and the intrinsics share: the taps' per-level tables and per-block
// lanes, the blur's output type and the horizontal blur's row chunk.

/// Per-level tables a tap needs, as lane-friendly arrays (8 entries, levels 0..=5 used).
struct Levels {
    offset: [u32; 8],
    width: [i32; 8],
    /// The last column and row, `width − 1` and `height − 1`: the clamp's bounds.
    last_x: [i32; 8],
    last_y: [i32; 8],
    /// `last_x | last_y << 16`, the clamp's bounds as 16-bit halves.
    last_xy: [i32; 8],
    /// `1 | width << 16`: (1, width) as 16-bit halves, for a multiply-add of (x, y).
    row_steps: [i32; 8],
    /// Every side below 2¹⁵, so that texel coordinates and widths fit in i16.
    narrow: bool,
    /// The pyramid's sources follow the rotated-grid rule ([`ZPyramid::sources_follow_the_rule`]).
    rule: bool,
    /// Every side at most 2¹⁴ (tap coordinates within ±2¹⁴ of a pixel fit in i16), and `rule`.
    packable: bool,
    sources_base: u32,
}

impl Levels {
    fn new(zs: &ZPyramid) -> Levels {
        let mut l = Levels {
            offset: [0; 8],
            width: [1; 8],
            last_x: [0; 8],
            last_y: [0; 8],
            last_xy: [0; 8],
            row_steps: [1 | 1 << 16; 8],
            narrow: false,
            rule: zs.sources_follow_the_rule(),
            packable: false,
            sources_base: zs.offset(1) as u32,
        };
        for m in 0..Z_LEVELS {
            l.offset[m] = zs.offset(m) as u32;
            let (w, h) = zs.size(m);
            l.width[m] = w as i32;
            l.last_x[m] = w as i32 - 1;
            l.last_y[m] = h as i32 - 1;
            l.last_xy[m] = l.last_x[m] | l.last_y[m] << 16;
            l.row_steps[m] = 1 | (w as i32) << 16;
        }
        let (w, h) = zs.size(0);
        l.narrow = w < 1 << 15 && h < 1 << 15;
        l.packable = w <= 1 << 14 && h <= 1 << 14 && l.rule;
        l
    }
}

/// The falloff index the kernels take for the horizon estimator (after A–D's 0..=3).
const HORIZON: u32 = crate::constants::HORIZON_KERNEL;

/// What a tap loop returns: per lane, Σ falloff in `[0]`, or with [`HORIZON`] each arm's
/// highest horizon in `[arm]`.
type TapOutput<const L: usize> = [[f32; L]; crate::pixel::horizon::MAX_ARMS];

/// What the tap loop needs of L pixels of one row (x = `x`..`x + L`).
struct TapLanes<const L: usize> {
    x: i32,
    y: i32,
    /// disk·cos φ and disk·sin φ: the pixel's rotation scaled by its disk radius.
    disk_cos: [f32; L],
    disk_sin: [f32; L],
    disk: [f32; L],
    c: [[f32; L]; 3],
    n: [[f32; L]; 3],
}

/// What a blur pass stores: 8-bit (pass 4) or f32 (pass 5).
pub trait BlurOutput: Copy + bytemuck::Pod {
    /// True for `u8` (stored as `pack_visibility`), false for `f32` (stored as is).
    const PACKED: bool;
    /// The stored form of a blurred visibility.
    fn from_visibility(v: f32) -> Self;
}

impl BlurOutput for u8 {
    const PACKED: bool = true;
    #[inline(always)]
    fn from_visibility(v: f32) -> u8 {
        pack_visibility(v)
    }
}

impl BlurOutput for f32 {
    const PACKED: bool = false;
    #[inline(always)]
    fn from_visibility(v: f32) -> f32 {
        v
    }
}

/// One row of the level below as the pyramid's intrinsics copy it (`downsample_row_avx2`,
/// `downsample_row_avx512`): how many texels the row holds (and sources, unless there are
/// none to write), the column offset `py & 1`, and the source rows of its even and its odd
/// texels (`sample_of`'s clamp, for a 1-row level).
#[cfg(target_arch = "x86_64")]
struct DownsampleRow {
    texels: usize,
    with_sources: bool,
    ox: usize,
    rows: (usize, usize),
}

#[cfg(target_arch = "x86_64")]
impl DownsampleRow {
    /// Row `py` below the `sw`×`sh` level of `src_len` values (and `inherited` sources);
    /// `None` where a source row would lie outside them.
    fn new(
        src_len: usize,
        inherited: Option<&[u32]>,
        (sw, sh): (usize, usize),
        py: usize,
        (z_row, source_row): (usize, usize),
    ) -> Option<DownsampleRow> {
        let with_sources = source_row > 0;
        let texels = if with_sources {
            z_row.min(source_row)
        } else {
            z_row
        };
        let (ra, rb) = (2 * py, (2 * py + 1).min(sh.saturating_sub(1)));
        let fits = ra < sh && rb * sw + sw <= src_len && inherited.is_none_or(|s| s.len() >= src_len);
        fits.then_some(DownsampleRow {
            texels,
            with_sources,
            ox: py & 1,
            rows: (ra, rb),
        })
    }
}

/// Pixels of a row the horizontal blurs' intrinsics convert to f32 at a time, and the most
/// its taps add to a chunk (both sides).
#[cfg(target_arch = "x86_64")]
const ROW_CHUNK: usize = 256;
#[cfg(target_arch = "x86_64")]
const ROW_REACH: usize = 2 * MAX_BLUR_RADIUS as usize * MAX_BLUR_STRIDE as usize;

/// Defines `$name(isa, args…)`, which runs the lane kernel `$kernel::<L, K>(args…)` compiled
/// for `isa`: 8 lanes for the baseline and AVX2, 16 for AVX-512. With `<O>` after the names,
/// both are generic over the blur's output type `O` as well (`BlurOutput` must be in scope
/// where it is used, as it is in [`blur`]).
macro_rules! dispatch {
    ($(#[$doc:meta])* $name:ident => $kernel:ident($($arg:ident: $ty:ty),*)) => {
        dispatch!(@ $(#[$doc])* $name [] => $kernel($($arg: $ty),*));
    };
    ($(#[$doc:meta])* $name:ident<O> => $kernel:ident($($arg:ident: $ty:ty),*)) => {
        dispatch!(@ $(#[$doc])* $name [O: BlurOutput] => $kernel($($arg: $ty),*));
    };
    (@ $(#[$doc:meta])* $name:ident [$($g:ident: $bound:ident)?] => $kernel:ident($($arg:ident: $ty:ty),*)) => {
        $(#[$doc])*
        #[allow(clippy::too_many_arguments)]
        pub fn $name<$($g: $bound)?>(isa: $crate::isa::Isa, $($arg: $ty),*) {
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2,fma")]
            #[allow(clippy::too_many_arguments)]
            fn avx2<$($g: $bound)?>($($arg: $ty),*) {
                $kernel::<8, { $crate::kernels::AVX2 } $(, $g)?>($($arg),*)
            }
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
            #[allow(clippy::too_many_arguments)]
            fn avx512<$($g: $bound)?>($($arg: $ty),*) {
                $kernel::<16, { $crate::kernels::AVX512 } $(, $g)?>($($arg),*)
            }
            match isa.kind() {
                #[cfg(target_arch = "x86_64")]
                // SAFETY: an `Isa` of kind AVX2 exists only where detection found AVX2 and
                // FMA (its field is private; `Isa::new` checks).
                $crate::isa::IsaKind::Avx2 => unsafe { avx2($($arg),*) },
                #[cfg(target_arch = "x86_64")]
                // SAFETY: likewise, an AVX-512 `Isa` exists only where detection found it.
                $crate::isa::IsaKind::Avx512 => unsafe { avx512($($arg),*) },
                _ => $kernel::<8, { $crate::kernels::PORTABLE } $(, $g)?>($($arg),*),
            }
        }
    };
}

/// [`crate::pixel::obscurance::falloff_kernel`]'s two factors for falloff `$f` on a vector of
/// lanes, in the same operations and order, written once for both instruction sets: the
/// set's add, sub, mul, div, max and splat, and `$inside(vv)`, 1 where vv < r² and 0
/// elsewhere. `max(x, 0)` gives 0 for NaN on both, as `f32::max(x, 0.0)` does.
#[cfg(target_arch = "x86_64")]
macro_rules! falloff_factors {
    (
        $f:expr,
        ($vv:expr, $vn_b:expr),
        ($r2:expr, $inv_r2:expr, $eps:expr, $zero:expr, $one:expr),
        [$add:ident, $sub:ident, $mul:ident, $div:ident, $max:ident, $splat:ident],
        $inside:expr
    ) => {{
        use $crate::constants::{FALLOFF_A_SCALE, FALLOFF_C_SCALE, FALLOFF_D_SCALE};
        let (vv, vn_b) = ($vv, $vn_b);
        match $f {
            0 => {
                let term = $max($div(vn_b, $add($eps, vv)), $zero);
                ($mul($mul($inside(vv), term), $r2), $splat(FALLOFF_A_SCALE))
            }
            1 => {
                let g = $max($sub($r2, vv), $zero);
                ($mul($mul(g, g), g), $max($div(vn_b, $add($eps, vv)), $zero))
            }
            2 => {
                let g = $max($sub($one, $mul(vv, $inv_r2)), $zero);
                ($mul($splat(FALLOFF_C_SCALE), g), $max(vn_b, $zero))
            }
            _ => ($mul($splat(FALLOFF_D_SCALE), $inside(vv)), $max(vn_b, $zero)),
        }
    }};
}

/// [`crate::pixel::obscurance::cos_sin_turns`]`(`[`crate::pixel::obscurance::pixel_turns`]`)`'s
/// hash and polynomials on a vector of lanes, in the same operations and order, written once
/// for both instruction sets: from the lanes' columns `$xs` and the row `$yv` (i32 vectors)
/// and the frame's turn, the quadrant (an i32 vector, 0..=3) and the sine and cosine of the
/// angle within it. The set's integer add, xor, mullo, and, sub and splat, `$quadrant_of`
/// (the shift right by 30), `$to_f32`, and its float add, mul and splat; the caller picks
/// and signs the pair by quadrant with its own masks.
#[cfg(target_arch = "x86_64")]
macro_rules! rotation_lanes {
    (
        ($xs:expr, $yv:expr, $frame_turns:expr),
        [$add_i:ident, $xor_i:ident, $mullo_i:ident, $and_i:ident, $sub_i:ident, $splat_i:ident],
        ($quadrant_of:expr, $to_f32:ident),
        [$add:ident, $mul:ident, $splat:ident]
    ) => {{
        use $crate::constants::{
            HASH_MULTIPLIER, ROTATION_COS_COEFFICIENTS, ROTATION_SIN_COEFFICIENTS, TURN_TO_RADIANS,
        };
        let (xs, yv) = ($xs, $yv);
        let hash = $xor_i($add_i(xs, $add_i(xs, xs)), $add_i(yv, $mullo_i(xs, yv)));
        let turns = $add_i(
            $mullo_i(hash, $splat_i(HASH_MULTIPLIER as i32)),
            $splat_i($frame_turns as i32),
        );
        let shifted = $add_i(turns, $splat_i(1 << 29));
        let quadrant = ($quadrant_of)(shifted);
        let offset = $sub_i($and_i(shifted, $splat_i(0x3FFF_FFFF)), $splat_i(1 << 29));
        let t = $mul($to_f32(offset), $splat(TURN_TO_RADIANS));
        let t2 = $mul(t, t);
        let one = $splat(1.0);
        let horner = |k: [f32; 4]| {
            let p = $add($splat(k[2]), $mul(t2, $splat(k[3])));
            let p = $add($splat(k[1]), $mul(t2, p));
            let p = $add($splat(k[0]), $mul(t2, p));
            $add(one, $mul(t2, p))
        };
        let sin_t = $mul(t, horner(ROTATION_SIN_COEFFICIENTS));
        let cos_t = horner(ROTATION_COS_COEFFICIENTS);
        (quadrant, sin_t, cos_t)
    }};
}

/// [`crate::pixel::obscurance`]'s `normal_from_derivatives` on a vector of lanes, in the
/// same operations and order, written once for both instruction sets: the normalised
/// cross product of the fine derivatives `$dy` × `$dx` (three-vector arrays), (0, 0, 1) where
/// its length is 0. The set's sub, mul, add, sqrt and div, and `$where_positive(len, v,
/// fallback)`, `v` in the lanes where `len` > 0 and `fallback` elsewhere.
#[cfg(target_arch = "x86_64")]
macro_rules! normal_lanes {
    (
        ($dy:expr, $dx:expr),
        [$sub:ident, $mul:ident, $add:ident, $sqrt:ident, $div:ident],
        ($zero:expr, $one:expr),
        $where_positive:expr
    ) => {{
        let ([ay, by, cy], [ax, bx, cx]) = ($dy, $dx);
        let n0 = $sub($mul(by, cx), $mul(cy, bx));
        let n1 = $sub($mul(cy, ax), $mul(ay, cx));
        let n2 = $sub($mul(ay, bx), $mul(by, ax));
        let len = $sqrt($add($add($mul(n0, n0), $mul(n1, n1)), $mul(n2, n2)));
        [
            ($where_positive)(len, $div(n0, len), $zero),
            ($where_positive)(len, $div(n1, len), $zero),
            ($where_positive)(len, $div(n2, len), $one),
        ]
    }};
}

// The four macros above are in scope in the modules below.

mod blur;
mod csz;
mod obscurance;
mod pyramid;
mod quantisation;
mod resolve;

#[cfg(target_arch = "x86_64")]
mod avx2;
#[cfg(target_arch = "x86_64")]
mod avx512;

pub(crate) use blur::{blur_row_fast, blur_rows_v_fast, pack_row_fast};
pub(crate) use csz::csz_row_fast;
pub(crate) use obscurance::obscurance_quad_row_fast;
pub(crate) use pyramid::downsample_row_fast;
pub(crate) use quantisation::{band_combine_fast, band_lines_fast, fit_row_fast, ramp_sweep_fast};
pub(crate) use resolve::{accumulate_row_fast, upsample_row_fast};
