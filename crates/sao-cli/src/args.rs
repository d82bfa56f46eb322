//! Argument types shared by the subcommands, and the step that turns parsed flags into
//! `sao::Settings` (parse first, validate after, as ripgrep's `LowArgs` → `HiArgs`).

use std::fmt;
use std::str::FromStr;

use clap::{Args, ValueEnum};

use crate::backend::Backend;
use crate::usage;

/// `--backend`, shared by every command that runs SAO once per image (`bench`, which times
/// several, takes a list of its own).
#[derive(Debug, Clone, Copy, Default, Args)]
pub struct BackendArgs {
    /// Which implementation runs the passes.
    #[arg(long, value_enum, default_value_t, value_name = "NAME")]
    pub backend: Backend,
}

/// `-q/--quiet`, shared by the commands that draw a progress bar.
#[derive(Debug, Clone, Copy, Default, Args)]
pub struct QuietArgs {
    /// No progress bar or summary (errors are still printed).
    #[arg(short, long)]
    pub quiet: bool,
}

/// `--size WxH`, shared by the commands that render a frame; each command gives its own
/// default with `#[command(mut_arg("size", |a| a.default_value(..).required(false)))]` (the
/// field is not an `Option`, so clap would otherwise require the flag).
#[derive(Debug, Clone, Copy, Args)]
pub struct SizeArgs {
    /// Frame size in pixels, WxH.
    #[arg(long, value_name = "WxH")]
    pub size: Size,
}

/// The command-line flag that sets the [`sao::Settings`] field `name`, for messages: users
/// typed the flag, not the field. `None` for fields no flag sets.
pub fn settings_flag(name: &str) -> Option<&'static str> {
    Some(match name {
        "radius" => "--radius",
        "bias" => "--bias",
        "intensity" => "--intensity",
        "samples" => "--samples",
        "blur_radius" => "--blur-radius",
        "blur_stride" => "--blur-stride",
        "sharpness" => "--sharpness",
        "key_far_z" => "--key-far",
        "guard_band" => "--guard-band",
        _ => return None,
    })
}

/// A settings error as a usage error that names the flag ("--blur-radius must be in
/// 0..=6, got 9"), or the setting where no flag sets it.
pub fn settings_error(e: &sao::SettingsError) -> anyhow::Error {
    match settings_flag(e.name) {
        // The flag is metres > 0; the field is the negated camera-space z.
        Some("--key-far") => usage(format!(
            "--key-far must be > 0 metres, got {}",
            e.value.strip_prefix('-').unwrap_or(&e.value)
        )),
        Some(flag) => usage(format!("{flag} must be {}, got {}", e.requirement, e.value)),
        None => usage(format!("invalid settings: {e}")),
    }
}

/// An image size `WxH` in pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Size {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
}

impl Size {
    /// `width · height`.
    pub fn pixels(self) -> u64 {
        self.width as u64 * self.height as u64
    }
}

impl FromStr for Size {
    type Err = String;

    fn from_str(s: &str) -> Result<Size, String> {
        let (w, h) = s
            .split_once(['x', 'X'])
            .ok_or_else(|| format!("size {s:?} is not WxH, e.g. 1920x1080"))?;
        let parse = |v: &str| {
            v.trim()
                .parse::<u32>()
                .ok()
                .filter(|&n| (1..1 << 24).contains(&n))
                .ok_or_else(|| format!("size {s:?}: {v:?} is not a whole number in 1..16777216"))
        };
        Ok(Size {
            width: parse(w)?,
            height: parse(h)?,
        })
    }
}

impl fmt::Display for Size {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}x{}", self.width, self.height)
    }
}

/// A point or direction `X,Y,Z`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vec3Arg(pub [f64; 3]);

impl FromStr for Vec3Arg {
    type Err = String;

    fn from_str(s: &str) -> Result<Vec3Arg, String> {
        let v = parse_floats(s, 3)?;
        Ok(Vec3Arg([v[0], v[1], v[2]]))
    }
}

/// Exactly `n` comma-separated finite numbers.
pub fn parse_floats(s: &str, n: usize) -> Result<Vec<f64>, String> {
    let v = s
        .split(',')
        .map(|t| {
            t.trim()
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| format!("{t:?} is not a finite number"))
        })
        .collect::<Result<Vec<f64>, String>>()?;
    if v.len() != n {
        return Err(format!("want {n} comma-separated numbers, got {}", v.len()));
    }
    Ok(v)
}

/// A far plane: metres or `inf`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Far(pub f64);

impl FromStr for Far {
    type Err = String;

    fn from_str(s: &str) -> Result<Far, String> {
        sao_scene::depth_input::parse_far(s).map(Far)
    }
}

/// `--preset`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PresetArg {
    /// 6 samples per pixel.
    Console,
    /// 11 samples (the default).
    Pc,
    /// 20 samples.
    High,
    /// 80 samples.
    Future,
    /// 12 samples with the horizon estimator, fitted to ray-traced truth.
    Accurate,
}

impl PresetArg {
    /// The core crate's preset.
    pub fn preset(self) -> sao::Preset {
        match self {
            PresetArg::Console => sao::Preset::Console,
            PresetArg::Pc => sao::Preset::Pc,
            PresetArg::High => sao::Preset::High,
            PresetArg::Future => sao::Preset::Future,
            PresetArg::Accurate => sao::Preset::Accurate,
        }
    }

    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            PresetArg::Console => "console",
            PresetArg::Pc => "pc",
            PresetArg::High => "high",
            PresetArg::Future => "future",
            PresetArg::Accurate => "accurate",
        }
    }
}

/// `--falloff`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FalloffArg {
    /// The paper's kernel: (v·n − β)/(ε + v·v) inside r.
    A,
    /// The authors' recommendation (default): (r² − v·v)³ · (v·n − β)/(ε + v·v).
    B,
    /// No division: (1 − v·v/r²) · (v·n − β).
    C,
    /// No division, hard cut-off at r.
    D,
}

impl FalloffArg {
    /// The core crate's falloff.
    pub fn falloff(self) -> sao::Falloff {
        match self {
            FalloffArg::A => sao::Falloff::A,
            FalloffArg::B => sao::Falloff::B,
            FalloffArg::C => sao::Falloff::C,
            FalloffArg::D => sao::Falloff::D,
        }
    }
}

/// The SAO settings flags, shared by `ao`, `demo` and `render`.
#[derive(Debug, Clone, Default, Args)]
#[command(next_help_heading = "SAO settings")]
pub struct SettingsArgs {
    /// Quality preset: samples per pixel 6 (console), 11 (pc, default), 20 (high), 80 (future);
    /// accurate: 12 samples with the horizon estimator, fitted to ray-traced truth.
    #[arg(long, value_enum, value_name = "NAME")]
    pub preset: Option<PresetArg>,
    /// World-space sampling radius r, metres (> 0). Default 1.
    #[arg(long, allow_negative_numbers = true, value_name = "M")]
    pub radius: Option<f32>,
    /// Bias β subtracted from v·n, metres (>= 0); hides self-occlusion. Default 0.012.
    #[arg(long, allow_negative_numbers = true, value_name = "M")]
    pub bias: Option<f32>,
    /// Intensity multiplier of the obscurance (>= 0). Default 1.
    #[arg(long, allow_negative_numbers = true, value_name = "K")]
    pub intensity: Option<f32>,
    /// Taps per pixel, 1..=99 (overrides the preset's count).
    #[arg(long, value_name = "N")]
    pub samples: Option<u32>,
    /// Falloff kernel of the slides, a..d. Default b.
    #[arg(long, value_enum, value_name = "K")]
    pub falloff: Option<FalloffArg>,
    /// Bilateral blur taps on each side, 0..=6 (0 turns the blur off). Default 4.
    #[arg(long, value_name = "N")]
    pub blur_radius: Option<u32>,
    /// Pixels between blur taps, 1..=8. Default 2.
    #[arg(long, value_name = "N")]
    pub blur_stride: Option<u32>,
    /// Edge sharpness of the blur (>= 0; 0 blurs across depth edges). Default 1.
    #[arg(long, allow_negative_numbers = true, value_name = "X")]
    pub sharpness: Option<f32>,
    /// Distance in metres (> 0) at which the blur's depth key saturates. Default 300.
    #[arg(long, allow_negative_numbers = true, value_name = "M")]
    pub key_far: Option<f32>,
    /// Border in pixels left unoccluded, whose depth taps may still read. Default 0.
    #[arg(long, value_name = "PX")]
    pub guard_band: Option<u32>,
    /// Read every tap from full resolution (AlchemyAO-style; slower at large radii).
    #[arg(long)]
    pub no_mip: bool,
    /// Turn off the free 2×2 quad filter.
    #[arg(long)]
    pub no_quad_filter: bool,
    /// Obscurance and blur at half width and height, then a depth-aware upsample (about a
    /// third of the cost).
    #[arg(long)]
    pub half_res: bool,
}

impl SettingsArgs {
    /// The preset these flags run: its name (default "pc"), or "custom" when `--samples`
    /// gives another count than the preset's (the preset sets nothing else).
    pub fn preset_name(&self) -> &'static str {
        let preset = self.preset.unwrap_or(PresetArg::Pc);
        match self.samples {
            Some(n) if n != preset.preset().samples() => "custom",
            _ => preset.name(),
        }
    }

    /// The settings these flags describe, validated; invalid values are usage errors.
    pub fn settings(&self) -> anyhow::Result<sao::Settings> {
        let mut s = sao::Settings::from_preset(self.preset.map_or(sao::Preset::Pc, PresetArg::preset));
        if let Some(v) = self.radius {
            s.radius = v;
        }
        if let Some(v) = self.bias {
            s.bias = v;
        }
        if let Some(v) = self.intensity {
            s.intensity = v;
        }
        if let Some(v) = self.samples {
            s.samples = v;
        }
        if let Some(v) = self.falloff {
            s.falloff = v.falloff();
        }
        if let Some(v) = self.blur_radius {
            s.blur_radius = v;
        }
        if let Some(v) = self.blur_stride {
            s.blur_stride = v;
        }
        if let Some(v) = self.sharpness {
            s.sharpness = v;
        }
        if let Some(v) = self.key_far {
            if !(v.is_finite() && v > 0.0) {
                return Err(usage(format!("--key-far must be > 0 metres, got {v}")));
            }
            s.key_far_z = -v;
        }
        if let Some(v) = self.guard_band {
            s.guard_band = v;
        }
        s.use_mip = !self.no_mip;
        s.quad_filter = !self.no_quad_filter;
        s.half_resolution = self.half_res;
        s.validate().map_err(|e| settings_error(&e))?;
        Ok(s)
    }
}

/// A comma-separated list, e.g. `--sizes 1280x720,1920x1080` (one flag value).
#[derive(Debug, Clone, PartialEq)]
pub struct List<T>(pub Vec<T>);

impl<T> std::ops::Deref for List<T> {
    type Target = [T];

    fn deref(&self) -> &[T] {
        &self.0
    }
}

impl<T: FromStr> FromStr for List<T>
where
    T::Err: fmt::Display,
{
    type Err = String;

    fn from_str(s: &str) -> Result<List<T>, String> {
        parse_list(s).map(List)
    }
}

/// Parses a comma-separated list; empty is an error.
pub fn parse_list<T: FromStr>(s: &str) -> Result<Vec<T>, String>
where
    T::Err: fmt::Display,
{
    let v = s
        .split(',')
        .map(str::trim)
        .filter(|t| !t.is_empty())
        .map(|t| t.parse::<T>().map_err(|e| format!("{t:?}: {e}")))
        .collect::<Result<Vec<T>, String>>()?;
    if v.is_empty() {
        return Err("the list is empty".into());
    }
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Debug, Parser)]
    struct T {
        #[command(flatten)]
        s: SettingsArgs,
    }

    fn settings(args: &[&str]) -> anyhow::Result<sao::Settings> {
        let mut all = vec!["t"];
        all.extend_from_slice(args);
        T::try_parse_from(all)?.s.settings()
    }

    #[test]
    fn sizes() {
        assert_eq!(
            "1920x1080".parse::<Size>().unwrap(),
            Size {
                width: 1920,
                height: 1080
            }
        );
        assert_eq!("64X48".parse::<Size>().unwrap().to_string(), "64x48");
        for bad in ["1920", "0x5", "ax5", "5x", "-1x5", "99999999x1"] {
            assert!(bad.parse::<Size>().is_err(), "{bad}");
        }
    }

    #[test]
    fn vectors_and_far() {
        assert_eq!("1,2.5,-3".parse::<Vec3Arg>().unwrap().0, [1.0, 2.5, -3.0]);
        assert!("1,2".parse::<Vec3Arg>().is_err());
        assert!("1,nan,2".parse::<Vec3Arg>().is_err());
        assert_eq!("inf".parse::<Far>().unwrap().0, f64::INFINITY);
        assert_eq!("100".parse::<Far>().unwrap().0, 100.0);
        assert!("-1".parse::<Far>().is_err());
        assert_eq!(parse_list::<u32>("1, 2,3").unwrap(), [1, 2, 3]);
        assert!(parse_list::<u32>("").is_err());
    }

    #[test]
    fn every_settings_flag() {
        assert_eq!(settings(&[]).unwrap(), sao::Settings::pc());
        assert_eq!(settings(&["--preset", "future"]).unwrap().samples, 80);
        let s = settings(&[
            "--preset",
            "console",
            "--radius",
            "0.5",
            "--bias",
            "0.02",
            "--intensity",
            "2",
            "--samples",
            "16",
            "--falloff",
            "c",
            "--blur-radius",
            "3",
            "--blur-stride",
            "1",
            "--sharpness",
            "0.5",
            "--key-far",
            "50",
            "--guard-band",
            "8",
            "--no-mip",
            "--no-quad-filter",
        ])
        .unwrap();
        assert_eq!(
            (s.radius, s.bias, s.intensity, s.samples, s.falloff),
            (0.5, 0.02, 2.0, 16, sao::Falloff::C)
        );
        assert_eq!(
            (s.blur_radius, s.blur_stride, s.sharpness, s.key_far_z),
            (3, 1, 0.5, -50.0)
        );
        assert_eq!((s.guard_band, s.use_mip, s.quad_filter), (8, false, false));
    }

    #[test]
    fn preset_names() {
        let name = |args: &[&str]| {
            let mut all = vec!["t"];
            all.extend_from_slice(args);
            T::try_parse_from(all).unwrap().s.preset_name()
        };
        assert_eq!(name(&[]), "pc");
        assert_eq!(name(&["--preset", "console"]), "console");
        assert_eq!(name(&["--preset", "console", "--samples", "6"]), "console");
        assert_eq!(name(&["--preset", "console", "--samples", "7"]), "custom");
        assert_eq!(name(&["--samples", "16"]), "custom");
        assert_eq!(name(&["--samples", "11", "--falloff", "c"]), "pc");
    }

    #[test]
    fn bad_settings_are_usage_errors() {
        for (args, want) in [
            (&["--radius", "-1"][..], "--radius must be > 0 and finite, got -1"),
            (&["--samples", "0"], "--samples must be in 1..=99, got 0"),
            (&["--blur-radius", "9"], "--blur-radius must be in 0..=6, got 9"),
            (&["--blur-stride", "0"], "--blur-stride must be"),
            (&["--sharpness", "-1"], "--sharpness must be"),
            (&["--key-far", "0"], "--key-far must be > 0 metres, got 0"),
        ] {
            let e = settings(args).unwrap_err();
            assert!(e.to_string().starts_with(want), "{e}");
            assert!(!e.to_string().contains('_'), "names a Rust field: {e}");
            assert!(e.downcast_ref::<crate::UsageError>().is_some());
        }
        assert!(settings(&["--falloff", "e"]).is_err());
        assert!(settings(&["--preset", "ultra"]).is_err());
    }
}

#[cfg(test)]
mod shared_tests {
    use super::*;
    use clap::Parser;

    #[derive(Debug, Parser)]
    #[command(mut_arg("size", |a| a.default_value("64x32").required(false)))]
    struct T {
        #[command(flatten)]
        backend: BackendArgs,
        #[command(flatten)]
        quiet: QuietArgs,
        #[command(flatten)]
        size: SizeArgs,
    }

    #[test]
    fn shared_flags_parse_with_a_per_command_default() {
        let t = T::try_parse_from(["t"]).unwrap();
        assert_eq!((t.backend.backend, t.quiet.quiet), (Backend::Auto, false));
        assert_eq!(t.size.size.to_string(), "64x32");
        let t = T::try_parse_from(["t", "--backend", "cpu", "-q", "--size", "8x4"]).unwrap();
        assert_eq!((t.backend.backend, t.quiet.quiet), (Backend::Cpu, true));
        assert_eq!(t.size.size.to_string(), "8x4");
        assert!(T::try_parse_from(["t", "--backend", "tpu"]).is_err());
    }

    #[test]
    fn every_settings_field_with_a_flag_maps_to_it() {
        assert_eq!(settings_flag("blur_radius"), Some("--blur-radius"));
        assert_eq!(settings_flag("key_far_z"), Some("--key-far"));
        assert_eq!(settings_flag("slices"), None);
    }
}
