//! `sao bench`: per-pass and whole-frame timings on the built-in scene.
//!
//! The scene is ray-cast once per size (not timed); then, per radius and backend, one
//! warm-up frame (which also allocates) and N timed frames. Medians are reported, and the
//! worst frame, since in real time the worst case is what matters. The SAO settings flags are
//! those of `sao ao` (default `pc`), the radius excepted: it comes from `--radii`. The
//! criterion benches in `crates/sao/benches/` time each pass alone on seeded inputs.

use std::io::Write;
use std::process::ExitCode;

use clap::Args;
use serde::Serialize;

use crate::args::{settings_error, List, SettingsArgs, Size};
use crate::backend::{Backend, Engine, Factory};
use crate::output::{median, Table};
use crate::{scenes, usage};

/// `sao bench`.
#[derive(Debug, Clone, Args)]
// The radius is `--radii`'s; `--radius` stays a (hidden) flag only to be refused by name.
#[command(mut_arg("radius", |a| a.hide(true)))]
pub struct BenchArgs {
    /// Frame sizes, WxH, comma-separated.
    #[arg(
        long,
        value_name = "WxH,...",
        default_value = "1280x720,1920x1080,2560x1600,3840x2160,7680x4320"
    )]
    pub sizes: List<Size>,
    /// World-space radii in metres, comma-separated (cost should not depend on them).
    #[arg(long, value_name = "M,...", default_value = "0.15,1,4")]
    pub radii: List<f32>,
    /// Backends to time, comma-separated (auto, cpu, gpu).
    #[arg(long, value_name = "NAME,...", default_value = "auto")]
    pub backend: List<Backend>,
    /// Timed frames per configuration, after one warm-up frame.
    #[arg(long, value_name = "N", default_value_t = 10)]
    pub frames: u32,
    /// Print a JSON array instead of the Markdown table.
    #[arg(long)]
    pub json: bool,
    /// Temporal accumulation on, to time its pass: every frame blends into the history. A
    /// still camera reads each pixel's own history texel; a moving one (`--moving`)
    /// reprojects four, which costs about three times as much (docs/PERFORMANCE.md).
    #[arg(long)]
    pub temporal: bool,
    /// A moving camera: it turns by 0.5° about the scene's target from each frame to the
    /// next, back and forth between two poses, and each frame gives its view matrix, so that
    /// temporal accumulation reprojects its history (without `--temporal` only the depth
    /// changes).
    #[arg(long)]
    pub moving: bool,
    /// What runs (`--no-mip` shows what the pyramid buys).
    #[command(flatten)]
    pub settings: SettingsArgs,
}

/// One row of the results; the JSON field names are part of the interface.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BenchRow {
    /// "1920x1080".
    pub size: String,
    /// Radius, metres.
    pub radius: f32,
    /// The backend that ran.
    pub backend: String,
    /// The preset ("console", "pc", "high", "future"), or "custom" when `--samples` changed
    /// its count.
    pub preset: String,
    /// Taps per pixel.
    pub samples: u32,
    /// Falloff kernel, "a".."d".
    pub falloff: String,
    /// Blur taps on each side (0: no blur).
    pub blur_radius: u32,
    /// Whether taps read the depth pyramid's mips (false under `--no-mip`).
    pub mip: bool,
    /// Whether the passes ran at half resolution (`--half-res`).
    pub half_res: bool,
    /// Whether temporal accumulation ran (`--temporal`).
    pub temporal: bool,
    /// Whether the camera moved from frame to frame (`--moving`).
    pub moving: bool,
    /// Median of pass 1, ms.
    pub csz_ms: f64,
    /// Median of pass 2, ms.
    pub pyramid_ms: f64,
    /// Median of pass 3, ms.
    pub ao_ms: f64,
    /// Median of pass 4, ms.
    pub blur_h_ms: f64,
    /// Median of pass 5, ms.
    pub blur_v_ms: f64,
    /// Median of half resolution's half-size depth and upsample, ms (0 at full resolution).
    pub upsample_ms: f64,
    /// Median of temporal accumulation, ms (0 without it).
    pub temporal_ms: f64,
    /// Median of the frame total, ms (CPU: the sum of the passes; GPU: submit to done).
    pub total_ms: f64,
    /// The worst frame's total, ms.
    pub total_max_ms: f64,
    /// Median total per pixel, ns.
    pub ns_per_px: f64,
}

/// How far the camera of `--moving` turns from one frame to the next, degrees (its help
/// says so too): about what a player's camera turns in a frame at 60 Hz while looking round
/// slowly.
pub const MOVING_DEGREES: f64 = 0.5;

/// One pose of the camera: the depth seen from it and, for a moving camera, its view matrix.
pub struct Pose<'a> {
    /// The depth seen from the pose.
    pub depth: sao::DepthImage<'a>,
    /// The view matrix, given to the engine with each frame (`None`: a still camera's
    /// `compute`).
    pub view: Option<glam::Mat4>,
}

impl<'a> Pose<'a> {
    /// A still camera's pose: the depth alone.
    pub fn still(depth: sao::DepthImage<'a>) -> Pose<'a> {
        Pose { depth, view: None }
    }
}

/// The poses of `frames` (each ray-cast depth and its view), with their view matrices where
/// the camera is `moving`.
fn poses(frames: &[(sao_scene::Frame, sao_scene::View)], moving: bool) -> Vec<Pose<'_>> {
    frames
        .iter()
        .map(|(frame, view)| Pose {
            depth: frame.depth_image(),
            view: moving.then(|| view.view.as_mat4()),
        })
        .collect()
}

/// Times `frames` frames after a warm-up, cycling through `poses`: the medians of the five
/// passes and of the frame total, the worst total, then the medians of the upsample and the
/// accumulation.
pub fn measure(
    engine: &mut Engine,
    poses: &[Pose<'_>],
    projection: &sao::Projection,
    frames: u32,
) -> anyhow::Result<[f64; 9]> {
    let frame = |engine: &mut Engine, i: u32| -> anyhow::Result<()> {
        let pose = &poses[i as usize % poses.len()];
        match pose.view {
            Some(view) => engine.compute_frame(&pose.depth, projection, &sao::Frame::new(view, i))?,
            None => engine.compute(&pose.depth, projection)?,
        };
        Ok(())
    };
    frame(engine, 0)?;
    let mut passes: [Vec<f64>; 8] = Default::default();
    for i in 1..=frames {
        frame(engine, i)?;
        let t = engine.timings();
        for (v, d) in passes.iter_mut().zip([
            t.csz,
            t.pyramid,
            t.obscurance,
            t.blur_h,
            t.blur_v,
            engine.frame_time(),
            t.upsample,
            t.temporal,
        ]) {
            v.push(d.as_secs_f64() * 1e3);
        }
    }
    let worst = passes[5].iter().copied().fold(0.0, f64::max);
    Ok([
        median(&passes[0]),
        median(&passes[1]),
        median(&passes[2]),
        median(&passes[3]),
        median(&passes[4]),
        median(&passes[5]),
        worst,
        median(&passes[6]),
        median(&passes[7]),
    ])
}

/// Runs `sao bench`.
pub fn run(a: BenchArgs) -> anyhow::Result<ExitCode> {
    if a.frames == 0 {
        return Err(usage("--frames must be >= 1"));
    }
    let factories = a
        .backend
        .iter()
        .map(|&b| Factory::new(b))
        .collect::<anyhow::Result<Vec<Factory>>>()?;
    if let Some(r) = a.settings.radius {
        return Err(usage(format!(
            "sao bench takes its radii from --radii, not --radius (got --radius {r})"
        )));
    }
    // The flag the user typed is --radii, so its values are checked under that name.
    if let Some(&r) = a.radii.iter().find(|r| !(r.is_finite() && **r > 0.0)) {
        return Err(usage(format!(
            "--radii must be > 0 and finite metres each, got {r}"
        )));
    }
    let base = sao::Settings {
        temporal: a.temporal,
        ..a.settings.settings()?
    };
    let preset = a.settings.preset_name();
    let mut rows = Vec::new();
    for &size in a.sizes.iter() {
        let degrees: &[f64] = if a.moving { &[0.0, MOVING_DEGREES] } else { &[0.0] };
        let frames = scenes::builtin_frames(size, degrees)?;
        let poses = poses(&frames, a.moving);
        // The orbit keeps the camera's intrinsics: one projection serves both poses.
        let projection = frames[0].1.projection;
        for &radius in a.radii.iter() {
            let settings = sao::Settings { radius, ..base };
            settings.validate().map_err(|e| settings_error(&e))?;
            for factory in &factories {
                let mut engine = factory.engine(settings)?;
                let m = measure(&mut engine, &poses, &projection, a.frames)?;
                rows.push(BenchRow {
                    size: size.to_string(),
                    radius,
                    backend: engine.backend().name().to_string(),
                    preset: preset.to_string(),
                    samples: settings.samples,
                    falloff: falloff_name(&settings).to_string(),
                    blur_radius: settings.blur_radius,
                    mip: settings.use_mip,
                    half_res: settings.half_resolution,
                    temporal: settings.temporal,
                    moving: a.moving,
                    csz_ms: m[0],
                    pyramid_ms: m[1],
                    ao_ms: m[2],
                    blur_h_ms: m[3],
                    blur_v_ms: m[4],
                    upsample_ms: m[7],
                    temporal_ms: m[8],
                    total_ms: m[5],
                    total_max_ms: m[6],
                    ns_per_px: m[5] * 1e6 / size.pixels() as f64,
                });
            }
        }
    }
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    if a.json {
        serde_json::to_writer_pretty(&mut out, &rows)?;
        writeln!(out)?;
    } else {
        table(&rows).write(&mut out)?;
        writeln!(out, "\nsettings: {}", describe(preset, &base))?;
        let devices: Vec<String> = factories.iter().map(Factory::describe).collect();
        writeln!(
            out,
            "median of {} frames after a warm-up; camera {}; worst = the slowest frame's total; GPU totals are submit to done, its passes timestamps; {}",
            a.frames,
            if a.moving {
                format!("moving ({MOVING_DEGREES}° a frame)")
            } else {
                "still".to_string()
            },
            devices.join("; ")
        )?;
    }
    out.flush()?;
    Ok(ExitCode::SUCCESS)
}

/// The falloff's name as `--falloff` spells it, or "horizon" for the horizon estimator.
fn falloff_name(s: &sao::Settings) -> &'static str {
    if s.estimator == sao::Estimator::Horizon {
        return "horizon";
    }
    match s.falloff {
        sao::Falloff::A => "a",
        sao::Falloff::B => "b",
        sao::Falloff::C => "c",
        sao::Falloff::D => "d",
    }
}

/// The line under the table saying what ran (all but the radius, which is a column).
fn describe(preset: &str, s: &sao::Settings) -> String {
    let on = |b: bool| if b { "on" } else { "off" };
    format!(
        "preset {preset}, {} samples, falloff {}, bias {} m, intensity {}, blur radius {} stride {} sharpness {}, key far {} m, guard band {} px, mips {}, quad filter {}, half resolution {}, temporal {}",
        s.samples,
        falloff_name(s),
        s.bias,
        s.intensity,
        s.blur_radius,
        s.blur_stride,
        s.sharpness,
        -s.key_far_z,
        s.guard_band,
        on(s.use_mip),
        on(s.quad_filter),
        on(s.half_resolution),
        on(s.temporal)
    )
}

/// The Markdown table of `sao bench`.
pub fn table(rows: &[BenchRow]) -> Table {
    let mut t = Table::new(&[
        "size",
        ">radius m",
        "backend",
        ">samples",
        ">csz ms",
        ">pyramid ms",
        ">ao ms",
        ">blur h ms",
        ">blur v ms",
        ">upsample ms",
        ">temporal ms",
        ">total ms",
        ">worst ms",
        ">ns/px",
    ]);
    for r in rows {
        t.row(vec![
            r.size.clone(),
            format!("{}", r.radius),
            r.backend.clone(),
            r.samples.to_string(),
            format!("{:.2}", r.csz_ms),
            format!("{:.2}", r.pyramid_ms),
            format!("{:.2}", r.ao_ms),
            format!("{:.2}", r.blur_h_ms),
            format!("{:.2}", r.blur_v_ms),
            format!("{:.2}", r.upsample_ms),
            format!("{:.2}", r.temporal_ms),
            format!("{:.2}", r.total_ms),
            format!("{:.2}", r.total_max_ms),
            format!("{:.1}", r.ns_per_px),
        ]);
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::{CommandFactory, Parser};

    #[derive(Debug, Parser)]
    struct T {
        #[command(flatten)]
        a: BenchArgs,
    }

    fn parse(args: &[&str]) -> Result<BenchArgs, clap::Error> {
        let mut all = vec!["sao-bench"];
        all.extend_from_slice(args);
        Ok(T::try_parse_from(all)?.a)
    }

    #[test]
    fn bench_flags() {
        let a = parse(&[]).unwrap();
        assert_eq!(a.sizes.len(), 5);
        assert_eq!(*a.radii, [0.15, 1.0, 4.0]);
        assert_eq!(
            (&*a.backend, a.frames, a.json, a.settings.no_mip),
            (&[Backend::Auto][..], 10, false, false)
        );
        assert_eq!(a.settings.settings().unwrap(), sao::Settings::pc());
        let a = parse(&[
            "--sizes",
            "64x32,32x16",
            "--radii",
            "0.5",
            "--backend",
            "cpu,gpu",
            "--no-mip",
            "--frames",
            "3",
            "--json",
        ])
        .unwrap();
        assert_eq!(a.sizes[1].to_string(), "32x16");
        assert_eq!(*a.backend, [Backend::Cpu, Backend::Gpu]);
        assert!(a.settings.no_mip && a.json && a.frames == 3);
        // The settings flags of `sao ao`.
        let a = parse(&[
            "--preset",
            "console",
            "--falloff",
            "c",
            "--bias",
            "0.02",
            "--intensity",
            "2",
            "--blur-radius",
            "0",
            "--blur-stride",
            "1",
            "--sharpness",
            "0.5",
            "--key-far",
            "50",
            "--guard-band",
            "4",
            "--no-quad-filter",
        ])
        .unwrap();
        let s = a.settings.settings().unwrap();
        assert_eq!(
            (a.settings.preset_name(), s.samples, s.falloff),
            ("console", 6, sao::Falloff::C)
        );
        assert_eq!(
            (
                s.bias,
                s.intensity,
                s.blur_radius,
                s.blur_stride,
                s.sharpness,
                s.key_far_z
            ),
            (0.02, 2.0, 0, 1, 0.5, -50.0)
        );
        assert_eq!((s.guard_band, s.quad_filter, s.use_mip), (4, false, true));
        assert_eq!(
            parse(&["--samples", "16"]).unwrap().settings.preset_name(),
            "custom"
        );
        // `--radius` parses (to be refused by name in `run`) but is not in the help.
        assert_eq!(parse(&["--radius", "2"]).unwrap().settings.radius, Some(2.0));
        let mut help = Vec::new();
        T::command().write_long_help(&mut help).unwrap();
        let help = String::from_utf8(help).unwrap();
        assert!(help.contains("--preset") && help.contains("--radii"), "{help}");
        assert!(!help.contains("--radius"), "{help}");
        assert!(parse(&["--preset", "ultra"]).is_err());
        assert!(parse(&["--falloff", "e"]).is_err());
        assert!(parse(&["--sizes", "64"]).is_err());
        assert!(parse(&["--radii", "x"]).is_err());
        assert!(parse(&["--backend", "npu"]).is_err());
    }

    #[test]
    fn a_moving_camera_gives_each_frame_its_pose_and_view() {
        let size: Size = "48x27".parse().unwrap();
        let frames = scenes::builtin_frames(size, &[0.0, MOVING_DEGREES]).unwrap();
        let poses = poses(&frames, true);
        let projection = frames[0].1.projection;
        let settings = sao::Settings {
            temporal: true,
            ..sao::Settings::pc()
        };
        let mut engine = Engine::new(Backend::Cpu, settings).unwrap();
        measure(&mut engine, &poses, &projection, 3).unwrap();
        // The warm-up and three frames: poses 0, 1, 0, 1, numbered 0 to 3; then one more.
        let mut sao = sao::Sao::new(settings).unwrap();
        let frame = |i: usize| sao::Frame::new(poses[i % 2].view.unwrap(), i as u32);
        for i in 0..4 {
            sao.compute_frame(&poses[i % 2].depth, &projection, &frame(i))
                .unwrap();
        }
        let want = sao
            .compute_frame(&poses[0].depth, &projection, &frame(4))
            .unwrap();
        let got = engine
            .compute_frame(&poses[0].depth, &projection, &frame(4))
            .unwrap();
        assert!(got == want);
        // A still camera's history differs (its frames are all pose 0, its own texels).
        let mut still = Engine::new(Backend::Cpu, settings).unwrap();
        let pose = [Pose::still(poses[0].depth)];
        measure(&mut still, &pose, &projection, 3).unwrap();
        assert!(still.compute(&poses[0].depth, &projection).unwrap() != want);
    }

    #[test]
    fn the_settings_line_names_every_setting() {
        let mut s = sao::Settings::console();
        s.use_mip = false;
        assert_eq!(
            describe("console", &s),
            "preset console, 6 samples, falloff b, bias 0.012 m, intensity 1, blur radius 4 stride 2 sharpness 1, key far 300 m, guard band 0 px, mips off, quad filter on, half resolution off, temporal off"
        );
    }

    #[test]
    fn json_fields_are_the_documented_ones() {
        let row = BenchRow {
            size: "64x32".into(),
            radius: 1.0,
            backend: "cpu".into(),
            preset: "pc".into(),
            samples: 11,
            falloff: "b".into(),
            blur_radius: 4,
            mip: true,
            half_res: false,
            temporal: false,
            moving: false,
            csz_ms: 0.1,
            pyramid_ms: 0.1,
            ao_ms: 1.0,
            blur_h_ms: 0.2,
            blur_v_ms: 0.2,
            upsample_ms: 0.0,
            temporal_ms: 0.0,
            total_ms: 1.6,
            total_max_ms: 2.0,
            ns_per_px: 781.25,
        };
        let v = serde_json::to_value(&row).unwrap();
        let keys: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
        let mut want = vec![
            "size",
            "radius",
            "backend",
            "preset",
            "samples",
            "falloff",
            "blur_radius",
            "mip",
            "half_res",
            "temporal",
            "moving",
            "csz_ms",
            "pyramid_ms",
            "ao_ms",
            "blur_h_ms",
            "blur_v_ms",
            "upsample_ms",
            "temporal_ms",
            "total_ms",
            "total_max_ms",
            "ns_per_px",
        ];
        want.sort();
        let mut got = keys.clone();
        got.sort();
        assert_eq!(got, want);
    }
}
