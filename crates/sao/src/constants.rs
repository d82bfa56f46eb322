//! The algorithm's fixed constants (DESIGN.md §3), declared once.
//!
//! The CPU passes read these directly; the wgpu backend writes them into a generated WGSL
//! prelude, so no shader re-declares a value.

/// Highest level of the camera-space z pyramid (DESIGN §3.2). Level 0 is full resolution.
pub const MAX_MIP_LEVEL: u32 = 5;

/// Number of z levels including level 0.
pub const Z_LEVELS: usize = MAX_MIP_LEVEL as usize + 1;

/// A tap whose screen radius is below `2^LOG_MAX_OFFSET` pixels reads level 0 (DESIGN §3.3).
pub const LOG_MAX_OFFSET: i32 = 3;

/// Camera-space z (metres) stored for background pixels: finite, so squares stay finite in
/// f32, and so far away that every falloff is 0 (DESIGN §3.1).
pub const BACKGROUND_Z: f32 = -1.0e6;

/// Largest screen-space disk radius in pixels (2²⁴): far past any image, small enough that
/// tap offsets stay finite and exact in i32.
pub const MAX_DISK_RADIUS: f32 = 16_777_216.0;

/// ε of the falloff kernels A and B, in square metres (the paper's 1 cm, DESIGN §3.3).
pub const EPSILON: f32 = 0.01;

/// The slides' scale of falloff kernel A: `[vv < r²]·max((vn − β)/(ε + vv), 0)·r²·0.6`.
pub const FALLOFF_A_SCALE: f32 = 0.6;

/// The slides' scale of falloff kernel C: `4·max(1 − vv/r², 0)·max(vn − β, 0)`.
pub const FALLOFF_C_SCALE: f32 = 4.0;

/// The slides' scale of falloff kernel D: `2·[vv < r²]·max(vn − β, 0)`.
pub const FALLOFF_D_SCALE: f32 = 2.0;

/// The `5 ≈ 2σ` (σ = 2.25) numerator of the visibility estimate `1 − S·intensity·5/s`.
pub const TWO_SIGMA: f32 = 5.0;

/// Quad-filter threshold: a 2×2 pair is averaged where |dz| across it is below this (metres).
pub const QUAD_FILTER_MAX_DZ: f32 = 0.02;

/// Multiplier of the HPG12 rotation hash: `round(frac(10 / 2π) · 2³²)`, so that
/// `2π · (h · HASH_MULTIPLIER mod 2³²) / 2³²` equals `10·h mod 2π` (DESIGN §3.3).
pub const HASH_MULTIPLIER: u32 = 0x976F_C894;

/// Temporal accumulation turns the whole spiral by this fraction of a turn per frame (as a
/// 32-bit fraction, added to the hash's rotation, wrapping): `2³²/φ`, the golden angle the
/// other way round, so that any run of frames spreads its rotations near-evenly.
pub const FRAME_ROTATION_TURNS: u32 = 0x9E37_79B9;

/// Temporal accumulation's floor of the new frame's weight in the moving average (the
/// weight starts at 1/(n + 1) for a pixel with n frames of history).
pub const TEMPORAL_FLOOR: f32 = 0.1;

/// Temporal accumulation's history rejection: a history texel counts only if its
/// camera-space z is within this fraction of the z the reprojection expects.
pub const TEMPORAL_DEPTH_TOLERANCE: f32 = 0.05;

/// Frames of history a pixel can count; the moving average's weight has reached its floor
/// long before (`1/(n + 1)` ≤ 0.1 from n = 9).
pub const TEMPORAL_MAX_FRAMES: u32 = 255;

/// Half-width in pixels of the line fits that smooth quantised depth
/// ([`crate::quantisation::condition_depth`]). 2 since the treads' ramps run first (4
/// before them: the fits no longer need to bridge a tread, and half the taps cost half).
pub const CONDITION_RADIUS: usize = 2;

/// A fit's walk outward from a pixel ends at the first neighbour that differs from the last
/// one kept by more than this many quantisation steps plus the surface's change per pixel
/// (a real depth edge, not a step; [`crate::quantisation::condition_depth`]).
pub const CONDITION_RANGE: f32 = 1.5;

/// How far, in pixels along a row or a column, the treads' pass of quantised depth's
/// conditioning ([`crate::quantisation::condition_depth`]) looks for the risers that end a
/// pixel's tread: beyond, the tread is left to the fits (a plateau, or too far from its ends
/// for a line to be trusted). Chosen on Middlebury at 1 px (16, 32, 64, 128, 512: 128 best).
pub const RAMP_REACH: usize = 128;

/// How far, in pixels along a row or a column, [`crate::holes::fill_holes`] looks for the
/// measurements a hole is filled from: sensor holes (a structured-light camera's shadows
/// beside every foreground edge, dark or shiny surfaces) are a few to a few tens of pixels
/// wide; wider gaps (out of range, sky) stay background.
pub const HOLE_FILL_RADIUS: usize = 32;

/// Measurements on either side of a hole whose depths differ by at most this fraction of
/// the farther are one surface, and the hole is filled by the line between them
/// ([`crate::holes::fill_holes`]); farther apart, it is an edge, and the hole takes the
/// farther side's depth.
pub const HOLE_SAME_SURFACE: f32 = 0.1;

/// Taylor coefficients of sin on [−π/4, π/4] used for the per-pixel rotation
/// (`sao::pixel::obscurance::cos_sin_turns`): a³, a⁵, a⁷, a⁹ terms.
pub const ROTATION_SIN_COEFFICIENTS: [f32; 4] = [-1.0 / 6.0, 1.0 / 120.0, -1.0 / 5040.0, 1.0 / 362880.0];

/// Taylor coefficients of cos on [−π/4, π/4] used for the per-pixel rotation: a², a⁴, a⁶, a⁸
/// terms.
pub const ROTATION_COS_COEFFICIENTS: [f32; 4] = [-0.5, 1.0 / 24.0, -1.0 / 720.0, 1.0 / 40320.0];

/// Radians per unit of a 32-bit fraction of a turn: `2π / 2³²` (an f32 division by a power
/// of two, so exact).
pub const TURN_TO_RADIANS: f32 = std::f32::consts::TAU / 4_294_967_296.0;

/// Coefficients a0..a3 of acos(x) ≈ √(1 − x)·(a0 + a1·x + a2·x² + a3·x³) on [0, 1]
/// (Abramowitz and Stegun 4.4.45, |error| ≤ 6.7e-5 rad): the horizon estimator's angles.
pub const ACOS_COEFFICIENTS: [f32; 4] = [1.570_728_8, -0.212_114_4, 0.074_261, -0.018_729_3];

/// The falloff index that the CPU kernels and the obscurance shader take for the horizon
/// estimator, after falloffs A–D's 0..=3.
pub const HORIZON_KERNEL: u32 = 4;

/// Most slices of the horizon estimator (each is two arms of the tap star).
pub const MAX_SLICES: u32 = 4;

/// Largest supported sample count (the length of [`SPIRAL_TURNS`]).
pub const MAX_SAMPLES: u32 = 99;

/// Minimum-discrepancy spiral turns τ for s = 1..=99 samples (the authors' table):
/// `SPIRAL_TURNS[s - 1]`.
pub const SPIRAL_TURNS: [u32; MAX_SAMPLES as usize] = [
    1, 1, 2, 3, 2, 5, 2, 3, 2, 3, //
    3, 5, 5, 3, 4, 7, 5, 5, 7, 9, //
    8, 5, 5, 7, 7, 7, 8, 5, 8, 11, //
    12, 7, 10, 13, 8, 11, 8, 7, 14, 11, //
    11, 13, 12, 13, 19, 17, 13, 11, 18, 19, //
    11, 11, 14, 17, 21, 15, 16, 17, 18, 13, //
    17, 11, 17, 19, 18, 25, 18, 19, 19, 29, //
    21, 19, 27, 31, 29, 21, 18, 17, 29, 31, //
    31, 23, 18, 25, 26, 25, 23, 19, 34, 19, //
    27, 21, 25, 39, 29, 17, 21, 27, 29,
];

/// Largest bilateral blur radius, in taps on each side (DESIGN §4).
pub const MAX_BLUR_RADIUS: u32 = 6;

/// Largest bilateral blur stride, in pixels between taps.
pub const MAX_BLUR_STRIDE: u32 = 8;

/// Gaussian weights of the bilateral blur, `BLUR_GAUSSIAN[|r|]` for tap r (DESIGN §3.4).
///
/// Entries 0..=4 are DESIGN's table verbatim. That table is `exp(−r²/18)` normalised over
/// nine taps (σ = 3 taps, as DESIGN §3.4 says; the reference's comment says σ = 2); entries 5 and 6
/// continue the same curve so that radii 5 and 6 widen the kernel without reshaping it.
pub const BLUR_GAUSSIAN: [f32; MAX_BLUR_RADIUS as usize + 1] = [
    0.153170, 0.144893, 0.122649, 0.092902, 0.062970, 0.038193, 0.020729,
];

/// Constant added to the Gaussian weight of each blur tap but the centre (which weighs
/// `BLUR_GAUSSIAN[0]` alone, as in the reference), so that distant taps still count.
pub const BLUR_WEIGHT_FLOOR: f32 = 0.3;

/// Scale of the key difference in the blur's edge test: `max(0, 1 − EDGE_SCALE·sharpness·|Δkey|)`.
pub const BLUR_EDGE_SCALE: f32 = 2000.0;

/// Added to the blur's weight sum so that an all-rejected neighbourhood does not divide by 0.
pub const BLUR_WEIGHT_EPSILON: f32 = 0.0001;

/// Largest packed key: background and the guard band carry it.
pub const KEY_MAX: u16 = u16::MAX;

/// Workgroup edge of the wgpu backend's per-pixel passes (a `WORKGROUP_SIZE²` tile).
pub const WORKGROUP_SIZE: u32 = 8;

/// Pixels of a line that an invocation of the wgpu backend's ramps of quantised depth walks
/// (and up to [`RAMP_REACH`] more on each side, to its first run's start and its last run's
/// end): enough invocations to fill a GPU, few enough pixels that the walks past the ends
/// cost little.
pub const RAMP_SEGMENT: u32 = 64;

/// Spiral turns τ for `samples` taps, from [`SPIRAL_TURNS`]; `None` outside 1..=99.
pub fn spiral_turns(samples: u32) -> Option<u32> {
    samples
        .checked_sub(1)
        .and_then(|i| SPIRAL_TURNS.get(i as usize).copied())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spiral_turns_match_design_examples() {
        assert_eq!(spiral_turns(11), Some(3));
        assert_eq!(spiral_turns(16), Some(7));
        assert_eq!(spiral_turns(19), Some(7));
        assert_eq!(spiral_turns(1), Some(1));
        assert_eq!(spiral_turns(99), Some(29));
        assert_eq!(spiral_turns(0), None);
        assert_eq!(spiral_turns(100), None);
    }

    #[test]
    fn hash_multiplier_is_frac_ten_over_two_pi() {
        let exact = (10.0 / std::f64::consts::TAU).fract() * 4294967296.0;
        assert_eq!(exact.round() as u32, HASH_MULTIPLIER);
    }

    #[test]
    fn blur_gaussian_is_one_curve() {
        let norm: f64 = (-4..=4).map(|r: i32| (-(r * r) as f64 / 18.0).exp()).sum();
        for (r, &g) in BLUR_GAUSSIAN.iter().enumerate() {
            let want = (-((r * r) as f64) / 18.0).exp() / norm;
            assert!((g as f64 - want).abs() < 2e-6, "r = {r}: {g} vs {want}");
        }
    }
}
