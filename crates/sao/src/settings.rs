//! Settings and presets of SAO (DESIGN.md §4; the slides' "hard-coded constants").

use crate::constants::{
    spiral_turns, MAX_BLUR_RADIUS, MAX_BLUR_STRIDE, MAX_SAMPLES, MAX_SLICES, TEMPORAL_DEPTH_TOLERANCE,
    TEMPORAL_FLOOR,
};
use crate::error::SettingsError;
use crate::quantisation::DepthStep;

/// The falloff kernel that weights each tap (the slides' "Falloff Kernel" A–D, DESIGN §3.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Falloff {
    /// `[vv < r²]·max((vn − β)/(ε + vv), 0)·r²·0.6`: the kernel published in the paper.
    A,
    /// `max(r² − vv, 0)³·max((vn − β)/(ε + vv), 0) / r⁶`: the authors' recommendation.
    #[default]
    B,
    /// `4·max(1 − vv/r², 0)·max(vn − β, 0)`: no division.
    C,
    /// `2·[vv < r²]·max(vn − β, 0)`: no division, hard cut-off.
    D,
}

impl Falloff {
    /// All four kernels, in order.
    pub const ALL: [Falloff; 4] = [Falloff::A, Falloff::B, Falloff::C, Falloff::D];

    /// Index 0..=3, as the wgpu backend passes it to its shader.
    pub fn index(self) -> u32 {
        self as u32
    }
}

/// What turns the taps into visibility.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Estimator {
    /// SAO's estimate (the paper): `max(0, 1 − intensity·5/s·Σ falloff)` over the taps.
    #[default]
    Sum,
    /// Cosine-weighted visibility from the highest horizon per arm of the tap star, by
    /// GTAO's slice integral (`accurate`; see [`Settings::slices`]). Needs
    /// `samples = 2·slices·K` and takes K spiral turns, which lays the spiral's taps on
    /// `2·slices` straight arms of K taps each; falloff and bias are not used.
    Horizon,
}

impl Estimator {
    /// Index as the uniforms carry it (Sum = 0, Horizon = 1).
    pub fn index(self) -> u32 {
        self as u32
    }
}

/// Quality presets of the slides, by sample count. `Custom` takes any count in 1..=99.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Preset {
    /// 6 samples: the 2005 consoles' budget; noticeably noisy before the blur.
    Console,
    /// 11 samples + blur: the paper's DX11 PC setting, ~1/2 the AO cost of `High`.
    #[default]
    Pc,
    /// 20 samples: the top of the slides' 10–20 range for PCs.
    High,
    /// 80 samples: the slides' "future" budget, close to converged without a blur.
    Future,
    /// 12 taps with the horizon estimator (one slice: two arms of six), fitted to ray-traced truth
    /// ([`Settings::accurate`]).
    Accurate,
    /// Any sample count in 1..=99.
    Custom {
        /// Taps per pixel.
        samples: u32,
    },
}

impl Preset {
    /// Taps per pixel of this preset.
    pub fn samples(self) -> u32 {
        match self {
            Preset::Console => 6,
            Preset::Pc => 11,
            Preset::High => 20,
            Preset::Future => 80,
            Preset::Accurate => 12,
            Preset::Custom { samples } => samples,
        }
    }
}

/// Everything that tunes SAO. Plain data: set fields freely, then [`Settings::validate`]
/// (the [`crate::Sao`] context validates on every change).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// World-space sampling radius r, metres, > 0. Default 1.
    pub radius: f32,
    /// Bias β subtracted from v·n, metres, ≥ 0: hides self-occlusion of flat surfaces.
    /// Default 0.012.
    pub bias: f32,
    /// Intensity multiplier of the obscurance sum, ≥ 0. Default 1.
    pub intensity: f32,
    /// Taps per pixel s, 1..=99. Default 11 (`Preset::Pc`).
    pub samples: u32,
    /// Spiral turns τ; `None` takes the minimum-discrepancy table entry for `samples`.
    /// When set, ≥ 1.
    pub spiral_turns: Option<u32>,
    /// Falloff kernel of [`Estimator::Sum`]. Default B.
    pub falloff: Falloff,
    /// What turns the taps into visibility. Default [`Estimator::Sum`].
    pub estimator: Estimator,
    /// Slices of [`Estimator::Horizon`], 1..=4: the tap star has `2·slices` arms.
    /// Default 2.
    pub slices: u32,
    /// Where [`Estimator::Horizon`]'s falloff starts, as a fraction of the radius in
    /// [0, 1): a tap's horizon counts fully within `horizon_falloff·r` and fades to nothing
    /// at r (its weight linear in |v|²). Default 0.6.
    pub horizon_falloff: f32,
    /// How far [`Estimator::Horizon`]'s taps reach, as a multiple of the radius, ≥ 1: the
    /// tap disk is `horizon_reach·r`, so that the few taps of an arm still find the horizon
    /// near r. Default 1.
    pub horizon_reach: f32,
    /// Bilateral blur taps on each side of the centre, 0..=6 (0 disables both blurs). Default 4.
    pub blur_radius: u32,
    /// Pixels between blur taps, 1..=8. Default 2.
    pub blur_stride: u32,
    /// Edge sharpness of the bilateral blur, finite and ≥ 0 (0 blurs across edges). Default 1.
    pub sharpness: f32,
    /// Camera-space z (metres, < 0) that maps to key 1; farther pixels are treated by the blur
    /// like background. Default −300.
    pub key_far_z: f32,
    /// Guard band in pixels: obscurance and blur skip this border, which reads as unoccluded.
    /// Default 0.
    pub guard_band: u32,
    /// The reference's free 2×2 quad filter. Default on.
    pub quad_filter: bool,
    /// Read far taps from the z pyramid (SAO). Off reads every tap from level 0, as
    /// AlchemyAO did; only for measuring what the pyramid buys. Default on.
    pub use_mip: bool,
    /// Temporal accumulation: each frame turns the spiral by the golden angle and is blended
    /// into the reprojected history of earlier frames (`crate::temporal`). Default off.
    pub temporal: bool,
    /// The smallest weight of a new frame in temporal accumulation's moving average, in
    /// (0, 1]: the weight is `max(1/(n + 1), temporal_floor)` for n frames of history, so
    /// about `1/temporal_floor` frames are averaged. Default 0.1.
    pub temporal_floor: f32,
    /// Temporal accumulation's history rejection, > 0: history is dropped where its
    /// camera-space z differs from the reprojected z by more than this fraction of it
    /// (disocclusion). Default 0.05.
    pub temporal_depth_tolerance: f32,
    /// Obscurance and blur at half width and height, then a depth-aware upsample
    /// (`crate::upsample`). Default off.
    pub half_resolution: bool,
    /// The step linear or distance depth comes in (a sensor's 16-bit depth, rounded
    /// disparity), which [`crate::Sao::compute`] smooths the staircase of before the passes
    /// ([`crate::quantisation::condition_depth`]); window depth is never conditioned.
    /// Default [`DepthStep::None`] (continuous depth). `sao ao` and `sao_scene::depth_input`
    /// find it in the data.
    pub depth_step: DepthStep,
}

impl Default for Settings {
    fn default() -> Self {
        Settings::pc()
    }
}

impl Settings {
    /// The defaults with the sample count of `preset`; [`Preset::Accurate`] gives
    /// [`Settings::accurate`].
    pub fn from_preset(preset: Preset) -> Settings {
        let s = Settings {
            radius: 1.0,
            bias: 0.012,
            intensity: 1.0,
            samples: preset.samples(),
            spiral_turns: None,
            falloff: Falloff::B,
            estimator: Estimator::Sum,
            slices: 2,
            horizon_falloff: 0.6,
            horizon_reach: 1.0,
            blur_radius: 4,
            blur_stride: 2,
            sharpness: 1.0,
            key_far_z: -300.0,
            guard_band: 0,
            quad_filter: true,
            use_mip: true,
            temporal: false,
            temporal_floor: TEMPORAL_FLOOR,
            temporal_depth_tolerance: TEMPORAL_DEPTH_TOLERANCE,
            half_resolution: false,
            depth_step: DepthStep::None,
        };
        match preset {
            // Fitted on the built-in scene and Sponza (crates/sao-scene/examples/fit_accurate.rs,
            // docs/QUALITY.md). One slice of six taps a side beats two of three: an arm's
            // horizon is a maximum, which more taps find better, while the blur averages the
            // neighbours' slice directions. The falloff wants a near-hard cut at r (the
            // truth's), the intensity makes up for the horizons that an arm's few taps and one
            // depth layer miss, and the bias only has to hide taps on the pixel itself.
            Preset::Accurate => Settings {
                estimator: Estimator::Horizon,
                slices: 1,
                horizon_falloff: 0.98,
                horizon_reach: 1.0,
                intensity: 1.3,
                bias: 0.0002,
                // One slice leaves more pixel-to-pixel noise than SAO's sum, and a stride of 2
                // never mixes odd and even columns: stripes. Stride 1 is as accurate and does
                // not show them.
                blur_stride: 1,
                ..s
            },
            _ => s,
        }
    }

    /// 12 taps with [`Estimator::Horizon`] on one slice per pixel ([`Preset::Accurate`]): the
    /// constants fitted to ray-traced truth (docs/QUALITY.md).
    pub fn accurate() -> Settings {
        Settings::from_preset(Preset::Accurate)
    }

    /// 6 samples ([`Preset::Console`]).
    pub fn console() -> Settings {
        Settings::from_preset(Preset::Console)
    }

    /// 11 samples, the default ([`Preset::Pc`]).
    pub fn pc() -> Settings {
        Settings::from_preset(Preset::Pc)
    }

    /// 20 samples ([`Preset::High`]).
    pub fn high() -> Settings {
        Settings::from_preset(Preset::High)
    }

    /// 80 samples ([`Preset::Future`]).
    pub fn future() -> Settings {
        Settings::from_preset(Preset::Future)
    }

    /// Spiral turns in effect: the explicit value or the table's entry for `samples`; for
    /// [`Estimator::Horizon`], `samples / (2·slices)`, the turns that make the star.
    ///
    /// Only meaningful for validated settings; returns 1 for an out-of-range sample count.
    pub fn effective_spiral_turns(&self) -> u32 {
        if self.estimator == Estimator::Horizon {
            return (self.samples / (2 * self.slices.max(1))).max(1);
        }
        self.spiral_turns
            .or_else(|| spiral_turns(self.samples))
            .unwrap_or(1)
    }

    /// Checks every field against its documented range.
    pub fn validate(&self) -> Result<(), SettingsError> {
        fn bad(name: &'static str, requirement: &'static str, value: impl ToString) -> SettingsError {
            SettingsError {
                name,
                requirement,
                value: value.to_string(),
            }
        }
        if !(self.radius.is_finite() && self.radius > 0.0) {
            return Err(bad("radius", "> 0 and finite", self.radius));
        }
        if !(self.bias.is_finite() && self.bias >= 0.0) {
            return Err(bad("bias", ">= 0 and finite", self.bias));
        }
        if !(self.intensity.is_finite() && self.intensity >= 0.0) {
            return Err(bad("intensity", ">= 0 and finite", self.intensity));
        }
        // The requirements are text: these tie the numbers in them to the constants.
        const _: () = assert!(MAX_SAMPLES == 99 && MAX_SLICES == 4);
        const _: () = assert!(MAX_BLUR_RADIUS == 6 && MAX_BLUR_STRIDE == 8);
        if !(1..=MAX_SAMPLES).contains(&self.samples) {
            return Err(bad("samples", "in 1..=99", self.samples));
        }
        if let Some(turns) = self.spiral_turns {
            if turns == 0 {
                return Err(bad("spiral_turns", ">= 1", turns));
            }
        }
        if self.estimator == Estimator::Horizon {
            if !(1..=MAX_SLICES).contains(&self.slices) {
                return Err(bad("slices", "in 1..=4", self.slices));
            }
            if !self.samples.is_multiple_of(2 * self.slices) {
                return Err(bad(
                    "samples",
                    "a multiple of 2·slices with the horizon estimator",
                    self.samples,
                ));
            }
            if let Some(turns) = self.spiral_turns {
                if turns != self.effective_spiral_turns() {
                    return Err(bad(
                        "spiral_turns",
                        "unset or samples / (2·slices) with the horizon estimator",
                        turns,
                    ));
                }
            }
            if !(self.horizon_falloff >= 0.0 && self.horizon_falloff < 1.0) {
                return Err(bad("horizon_falloff", "in [0, 1)", self.horizon_falloff));
            }
            if !(self.horizon_reach.is_finite() && self.horizon_reach >= 1.0) {
                return Err(bad("horizon_reach", ">= 1 and finite", self.horizon_reach));
            }
        }
        if self.blur_radius > MAX_BLUR_RADIUS {
            return Err(bad("blur_radius", "in 0..=6", self.blur_radius));
        }
        if !(1..=MAX_BLUR_STRIDE).contains(&self.blur_stride) {
            return Err(bad("blur_stride", "in 1..=8", self.blur_stride));
        }
        if !(self.sharpness.is_finite() && self.sharpness >= 0.0) {
            return Err(bad("sharpness", ">= 0 and finite", self.sharpness));
        }
        if !(self.key_far_z.is_finite() && self.key_far_z < 0.0) {
            return Err(bad("key_far_z", "< 0 and finite", self.key_far_z));
        }
        if !(self.temporal_floor > 0.0 && self.temporal_floor <= 1.0) {
            return Err(bad("temporal_floor", "in (0, 1]", self.temporal_floor));
        }
        if !(self.temporal_depth_tolerance.is_finite() && self.temporal_depth_tolerance > 0.0) {
            return Err(bad(
                "temporal_depth_tolerance",
                "> 0 and finite",
                self.temporal_depth_tolerance,
            ));
        }
        if self.depth_step.check().is_err() {
            return Err(bad(
                "depth_step",
                "a step > 0 and finite",
                format!("{:?}", self.depth_step),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_are_valid_and_have_the_slides_sample_counts() {
        let counts: Vec<u32> = [
            Settings::console(),
            Settings::pc(),
            Settings::high(),
            Settings::future(),
        ]
        .iter()
        .map(|s| {
            s.validate().unwrap();
            s.samples
        })
        .collect();
        assert_eq!(counts, [6, 11, 20, 80]);
        assert_eq!(Settings::default(), Settings::pc());
        assert_eq!(Settings::pc().effective_spiral_turns(), 3);
    }

    #[test]
    fn invalid_values_are_named() {
        type Case = (fn(&mut Settings), &'static str);
        let cases: [Case; 13] = [
            (|s| s.radius = -1.0, "radius must be > 0 and finite, got -1"),
            (|s| s.radius = f32::NAN, "radius must be > 0 and finite, got NaN"),
            (
                |s| s.bias = f32::INFINITY,
                "bias must be >= 0 and finite, got inf",
            ),
            (
                |s| s.intensity = f32::NAN,
                "intensity must be >= 0 and finite, got NaN",
            ),
            (|s| s.samples = 0, "samples must be in 1..=99, got 0"),
            (|s| s.samples = 100, "samples must be in 1..=99, got 100"),
            (|s| s.spiral_turns = Some(0), "spiral_turns must be >= 1, got 0"),
            (|s| s.blur_radius = 7, "blur_radius must be in 0..=6, got 7"),
            (
                |s| s.sharpness = -0.5,
                "sharpness must be >= 0 and finite, got -0.5",
            ),
            (|s| s.key_far_z = 10.0, "key_far_z must be < 0 and finite, got 10"),
            (
                |s| s.temporal_floor = 0.0,
                "temporal_floor must be in (0, 1], got 0",
            ),
            (
                |s| s.temporal_floor = f32::NAN,
                "temporal_floor must be in (0, 1], got NaN",
            ),
            (
                |s| s.temporal_depth_tolerance = -0.1,
                "temporal_depth_tolerance must be > 0 and finite, got -0.1",
            ),
        ];
        for (change, message) in cases {
            let mut s = Settings::pc();
            change(&mut s);
            assert_eq!(s.validate().unwrap_err().to_string(), message);
        }
        let mut s = Settings::pc();
        s.blur_stride = 0;
        assert!(s.validate().is_err());
    }

    #[test]
    fn the_accurate_preset_is_a_valid_star_and_its_fields_are_checked() {
        let a = Settings::accurate();
        a.validate().unwrap();
        assert_eq!(a, Settings::from_preset(Preset::Accurate));
        assert_eq!(a.estimator, Estimator::Horizon);
        assert_eq!(a.samples, Preset::Accurate.samples());
        // One slice: two arms of six taps, six turns.
        assert_eq!(a.effective_spiral_turns(), a.samples / (2 * a.slices));
        type Case = (fn(&mut Settings), &'static str);
        let cases: [Case; 6] = [
            (|s| s.slices = 0, "slices must be in 1..=4, got 0"),
            (|s| s.slices = 5, "slices must be in 1..=4, got 5"),
            (
                |s| s.samples = 13,
                "samples must be a multiple of 2·slices with the horizon estimator, got 13",
            ),
            (
                |s| s.spiral_turns = Some(5),
                "spiral_turns must be unset or samples / (2·slices) with the horizon estimator, got 5",
            ),
            (
                |s| s.horizon_falloff = 1.0,
                "horizon_falloff must be in [0, 1), got 1",
            ),
            (
                |s| s.horizon_reach = 0.5,
                "horizon_reach must be >= 1 and finite, got 0.5",
            ),
        ];
        for (change, message) in cases {
            let mut s = Settings::accurate();
            change(&mut s);
            assert_eq!(s.validate().unwrap_err().to_string(), message);
        }
        // The sum estimator ignores the horizon fields.
        let s = Settings {
            slices: 0,
            horizon_falloff: 7.0,
            ..Settings::pc()
        };
        s.validate().unwrap();
    }
}
