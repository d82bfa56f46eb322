//! `sao compare`: SAO variants against ray-traced truth, one truth per scene.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;
use sao_scene::ground_truth::{self, TruthSettings};
use sao_scene::shared::SharedScene;
use sao_scene::{quality, Camera, Scene, Tracer};
use serde::Serialize;

use crate::args::{BackendArgs, FalloffArg, List, PresetArg, QuietArgs, SizeArgs};
use crate::backend::Factory;
use crate::bench::{measure, Pose};
use crate::output::{median, Table};
use crate::scenes::progress_bar;
use crate::usage;

/// `sao compare`.
#[derive(Debug, Clone, Args)]
#[command(after_long_help = "\
SCENE is \"builtin\", a scene of the shared data folder by name (sponza, van-gogh, cornell,
bunny; needs SAO_DATA_DIR), or a .gltf/.glb/.obj file with a camera JSON beside it
(SCENE.json: {\"eye\": [x,y,z], \"target\": [x,y,z], \"fovy\": 60, \"near\": 0.1,
\"far\": 100}, the camera schema of `sao ao` plus the pose; the older \"fov_y_degrees\" is
read with a warning). Each variant is a sample count (from --presets and --samples) with a falloff,
or the accurate preset (its horizon estimator has no falloff);
all are compared with one truth per scene at the same radius. MAE, RMSE and SSIM are of the
visibility (1 = unoccluded) over the pixels that show a surface; bias is the mean of SAO −
truth there (negative: SAO is darker). Edge MAE is the MAE over those of them within 2 pixels
of a depth edge (a step of more than 5 % of the nearer depth between neighbours, or surface
against background); n/a (CSV: empty, JSON: null) when no pixel is near one. Grain is the
RMS of SAO's deviation from its own 5x5 mean, over the compared pixels where the truth is
flat (within 0.01 of its 5x5 mean; a linear gradient counts as flat), measured at the
truth's pixels (so the window spans 10x10 frame pixels): noise that the truth does not have.
A pixel counts only with its whole window inside the image and at least 13 of its 25
pixels compared; n/a (empty, null) when none does.

--temporal N and --half-res each add a row after every variant's: \"<variant> + temporal N\"
runs N frames of a still camera on one context with temporal accumulation (each frame turns
the spiral and blends into the history) and compares the Nth frame's visibility; its ms is
the median time of one frame over frames 2 to N (the first allocates and has no history).
\"<variant> + half-res\" runs obscurance and blur at half size with the depth-aware
upsample, timed as the single frame is. Given both, a variant has both rows, in that
order, and no row combines them. The GPU backend runs both as the CPU does.

Exit codes: 0 done and every row within --max-mae, 1 a scene or file at fault, 2 a usage
error, 3 done but a row's MAE is over --max-mae (each named on stderr): a threshold code of
its own, so a script can tell \"worse\" from \"broken\".")]
#[command(mut_arg("size", |a| a
    .default_value("480x270")
    .required(false)
    .help("Frame size in pixels, WxH; the truth is traced at every 2nd pixel of it")))]
pub struct CompareArgs {
    /// Scenes: "builtin", a shared scene name, or a .gltf/.glb/.obj file.
    #[arg(required = true, value_name = "SCENE")]
    pub scenes: Vec<String>,
    /// Presets to compare, comma-separated. Default pc, or none when --samples is given.
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        ignore_case = true,
        value_name = "NAME,..."
    )]
    pub presets: Option<Vec<PresetArg>>,
    /// Sample counts to compare as well, comma-separated (1..=99).
    #[arg(long, value_name = "N,...")]
    pub samples: Option<List<u32>>,
    /// Falloff kernels, comma-separated.
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        ignore_case = true,
        value_name = "K,...",
        default_value = "b"
    )]
    pub falloffs: Vec<FalloffArg>,
    /// Sampling radius in metres (scene units). Default: the shared scene's suggestion, 1
    /// otherwise.
    #[arg(long, value_name = "M")]
    pub radius: Option<f32>,
    #[command(flatten)]
    pub size: SizeArgs,
    /// Truth rays per pixel.
    #[arg(long, value_name = "N", default_value_t = 256)]
    pub rays: u32,
    #[command(flatten)]
    pub backend: BackendArgs,
    /// Write the results as CSV to FILE.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Write the results as JSON to FILE.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// Also a "<variant> + temporal N" row per variant: N (>= 2) frames of temporal
    /// accumulation with a still camera, the last one compared.
    #[arg(long, value_name = "N")]
    pub temporal: Option<u32>,
    /// Also a "<variant> + half-res" row per variant: obscurance and blur at half width and
    /// height, then the depth-aware upsample.
    #[arg(long)]
    pub half_res: bool,
    /// Exit with 3 (EXIT_OVER_MAX_MAE) if any row's MAE is above X (>= 0).
    #[arg(long, value_name = "X")]
    pub max_mae: Option<f64>,
    #[command(flatten)]
    pub quiet: QuietArgs,
}

/// `compare`'s exit code when it ran but a row is over `--max-mae`: its own code, apart from
/// the 1 (data at fault) and 2 (usage) that every command shares.
pub const EXIT_OVER_MAX_MAE: u8 = 3;

/// One result row; field names are the CSV header and the JSON keys.
#[derive(Debug, Clone, Serialize)]
pub struct CompareRow {
    /// Scene name.
    pub scene: String,
    /// Variant name, e.g. "pc/b", "16/c", "pc/b + temporal 8" or "pc/b + half-res".
    pub variant: String,
    /// Taps per pixel.
    pub samples: u32,
    /// Falloff kernel.
    pub falloff: String,
    /// Median SAO frame time, ms (temporal rows: of frames 2..=N).
    pub ms: f64,
    /// Mean absolute error of visibility.
    pub mae: f64,
    /// Root mean square error.
    pub rmse: f64,
    /// Structural similarity.
    pub ssim: f64,
    /// Mean of SAO − truth (negative: SAO darker).
    pub bias: f64,
    /// MAE over the compared pixels near a depth edge; `None` when there are none.
    pub edge_mae: Option<f64>,
    /// Compared pixels near a depth edge.
    pub edge_pixels: usize,
    /// RMS of SAO minus its 5×5 mean where the truth is flat (`sao_scene::metrics::grain`);
    /// `None` when no pixel qualifies.
    pub grain: Option<f64>,
}

struct Variant {
    name: String,
    preset: sao::Preset,
    samples: u32,
    /// `None` for the accurate preset, whose horizon estimator has no falloff kernel.
    falloff: Option<FalloffArg>,
}

impl Variant {
    fn settings(&self, radius: f32) -> sao::Settings {
        let mut s = sao::Settings::from_preset(self.preset);
        s.radius = radius;
        s.samples = self.samples;
        if let Some(f) = self.falloff {
            s.falloff = f.falloff();
        }
        s
    }

    fn falloff_name(&self) -> String {
        self.falloff
            .map_or("horizon".into(), |f| format!("{f:?}").to_ascii_lowercase())
    }
}

/// How a row runs its variant: one frame, or one of the rows `--temporal` and `--half-res`
/// add beside it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    /// The variant's settings, one frame.
    Single,
    /// N frames of temporal accumulation with a still camera; the last is compared.
    Temporal(u32),
    /// Half resolution, one frame.
    HalfRes,
}

impl Mode {
    /// The modes `a` asks for, in row order (a usage error for `--temporal` under 2).
    fn all(a: &CompareArgs) -> anyhow::Result<Vec<Mode>> {
        let mut modes = vec![Mode::Single];
        if let Some(n) = a.temporal {
            if n < 2 {
                return Err(usage(format!(
                    "--temporal must be >= 2 (frames to accumulate), got {n}"
                )));
            }
            modes.push(Mode::Temporal(n));
        }
        if a.half_res {
            modes.push(Mode::HalfRes);
        }
        Ok(modes)
    }

    /// The row name for `variant`.
    fn name(self, variant: &str) -> String {
        match self {
            Mode::Single => variant.to_string(),
            Mode::Temporal(n) => format!("{variant} + temporal {n}"),
            Mode::HalfRes => format!("{variant} + half-res"),
        }
    }

    /// `settings` with this mode's option on.
    fn settings(self, settings: sao::Settings) -> sao::Settings {
        match self {
            Mode::Single => settings,
            Mode::Temporal(_) => sao::Settings {
                temporal: true,
                ..settings
            },
            Mode::HalfRes => sao::Settings {
                half_resolution: true,
                ..settings
            },
        }
    }

    /// Runs `settings` (already [`Mode::settings`]) on a fresh engine: the visibility
    /// compared and the frame time reported, ms.
    fn run(
        self,
        factory: &Factory,
        settings: sao::Settings,
        depth: &sao::DepthImage<'_>,
        projection: &sao::Projection,
    ) -> anyhow::Result<(Vec<f32>, f64)> {
        let mut engine = factory.engine(settings)?;
        match self {
            Mode::Single | Mode::HalfRes => {
                let still = [Pose::still(*depth)];
                let m = measure(&mut engine, &still, projection, 3)?;
                Ok((engine.compute(depth, projection)?.to_vec(), m[5]))
            }
            Mode::Temporal(n) => {
                // Every call on the one engine is the next frame of a still camera; no
                // warm-up, which would be a frame of the history too.
                let mut times = Vec::with_capacity(n as usize);
                let mut visibility = Vec::new();
                for frame in 1..=n {
                    let v = engine.compute(depth, projection)?;
                    if frame == n {
                        visibility = v.to_vec();
                    }
                    if frame > 1 {
                        times.push(engine.frame_time().as_secs_f64() * 1e3);
                    }
                }
                Ok((visibility, median(&times)))
            }
        }
    }
}

fn variants(a: &CompareArgs) -> anyhow::Result<Vec<Variant>> {
    let mut counts: Vec<(String, sao::Preset, u32)> = Vec::new();
    let presets: Vec<PresetArg> = match (&a.presets, &a.samples) {
        (Some(p), _) => p.clone(),
        (None, Some(_)) => Vec::new(),
        (None, None) => vec![PresetArg::Pc],
    };
    for preset in presets {
        counts.push((
            preset.name().to_string(),
            preset.preset(),
            preset.preset().samples(),
        ));
    }
    for &n in a.samples.iter().flat_map(|s| s.0.iter()) {
        let most = sao::constants::MAX_SAMPLES;
        if !(1..=most).contains(&n) {
            return Err(usage(format!("--samples must be in 1..={most}, got {n}")));
        }
        counts.push((n.to_string(), sao::Preset::Custom { samples: n }, n));
    }
    let falloffs: Vec<(String, FalloffArg)> = a
        .falloffs
        .iter()
        .map(|&f| (format!("{f:?}").to_ascii_lowercase(), f))
        .collect();
    let mut out = Vec::new();
    for (name, preset, samples) in counts {
        if preset == sao::Preset::Accurate {
            out.push(Variant {
                name,
                preset,
                samples,
                falloff: None,
            });
            continue;
        }
        for (f, falloff) in &falloffs {
            out.push(Variant {
                name: format!("{name}/{f}"),
                preset,
                samples,
                falloff: Some(*falloff),
            });
        }
    }
    Ok(out)
}

/// Loads a scene spec: (name, scene, camera, default radius).
pub(crate) fn load(spec: &str) -> anyhow::Result<(String, Scene, Camera, f32)> {
    if spec == "builtin" {
        let (scene, camera) = Scene::builtin();
        return Ok(("builtin".into(), scene, camera, 1.0));
    }
    if let Some(shared) = SharedScene::from_name(spec) {
        let dir = sao_scene::shared::data_dir().ok_or_else(|| {
            usage(format!(
                "scene {spec} is in the shared data folder: set SAO_DATA_DIR"
            ))
        })?;
        let camera = shared
            .camera()
            .ok_or_else(|| usage(format!("scene {spec} has no documented camera")))?;
        let scene = shared
            .load(&dir)
            .with_context(|| format!("loading scene {spec}"))?;
        return Ok((spec.into(), scene, camera, shared.suggested_radius()));
    }
    let path = Path::new(spec);
    if !path.is_file() {
        return Err(usage(format!(
            "scene {spec:?} is not \"builtin\", a shared scene (sponza, van-gogh, cornell, bunny) or a file"
        )));
    }
    let camera_path = path.with_extension("json");
    let text = std::fs::read_to_string(&camera_path).map_err(|e| {
        usage(format!(
            "scene {spec} needs a camera: {} ({e})",
            camera_path.display()
        ))
    })?;
    let camera = crate::camera::read_scene_camera(&text, &camera_path)?;
    let scene = Scene::load(path, &Default::default()).with_context(|| format!("loading scene {spec}"))?;
    let name = path
        .file_stem()
        .map_or(spec.into(), |s| s.to_string_lossy().into_owned());
    Ok((name, scene, camera, 1.0))
}

/// Runs `sao compare`.
pub fn run(a: CompareArgs) -> anyhow::Result<ExitCode> {
    let variants = variants(&a)?;
    let modes = Mode::all(&a)?;
    if a.rays == 0 {
        return Err(usage("--rays must be >= 1"));
    }
    if let Some(max) = a.max_mae {
        // NaN would let every variant pass.
        if !(max.is_finite() && max >= 0.0) {
            return Err(usage(format!("--max-mae must be a number >= 0, got {max}")));
        }
    }
    let factory = Factory::new(a.backend.backend)?;
    let mut rows = Vec::new();
    for spec in &a.scenes {
        let (name, scene, camera, default_radius) = load(spec)?;
        let radius = a.radius.unwrap_or(default_radius);
        let tracer = Tracer::new(&scene);
        let view = camera.view(a.size.size.width, a.size.size.height)?;
        let frame = sao_scene::render(&tracer, &view);
        let edges = quality::near_depth_edges(&frame.linear_depth, frame.width, frame.height)?;
        let truth_settings = TruthSettings {
            radius,
            rays: a.rays,
            stride: 2,
            ..TruthSettings::default()
        };
        let (_, gh) = ground_truth::grid_size(view.width, view.height, truth_settings.stride);
        let bar = progress_bar(gh as u64, a.quiet.quiet, &format!("truth of {name}"));
        let report = |p: ground_truth::Progress| bar.set_position(p.done as u64);
        let truth = ground_truth::obscurance(&tracer, &view, &truth_settings, Some(&report))?;
        bar.finish_and_clear();
        let depth = frame.depth_image();
        for (v, mode) in variants.iter().flat_map(|v| modes.iter().map(move |&m| (v, m))) {
            let settings = mode.settings(v.settings(radius));
            let (visibility, ms) = mode.run(&factory, settings, &depth, &view.projection)?;
            let cmp = quality::compare(&visibility, &truth)?;
            let near_edge = quality::edge_metrics(&visibility, &truth, &edges)?;
            let grain = sao_scene::metrics::grain(
                &cmp.sao_sampled,
                &truth.visibility,
                &truth.mask,
                truth.width,
                truth.height,
            )?;
            rows.push(CompareRow {
                scene: name.clone(),
                variant: mode.name(&v.name),
                samples: v.samples,
                falloff: v.falloff_name(),
                ms,
                mae: cmp.metrics.mae,
                rmse: cmp.metrics.rmse,
                ssim: cmp.metrics.ssim,
                bias: cmp.metrics.bias,
                edge_mae: near_edge.mae,
                edge_pixels: near_edge.pixels,
                grain,
            });
        }
    }
    let mut t = Table::new(&[
        "scene",
        "variant",
        ">ms",
        ">MAE",
        ">RMSE",
        ">SSIM",
        ">bias",
        ">edge MAE",
        ">grain",
    ]);
    for r in &rows {
        t.row(vec![
            r.scene.clone(),
            r.variant.clone(),
            format!("{:.2}", r.ms),
            format!("{:.4}", r.mae),
            format!("{:.4}", r.rmse),
            format!("{:.3}", r.ssim),
            format!("{:+.4}", r.bias),
            r.edge_mae.map_or("n/a".into(), |e| format!("{e:.4}")),
            r.grain.map_or("n/a".into(), |g| format!("{g:.4}")),
        ]);
    }
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    t.write(&mut out)?;
    out.flush()?;
    if let Some(path) = &a.csv {
        sao_scene::formats::write_atomic(path, |w| {
            writeln!(
                w,
                "scene,variant,samples,falloff,ms,mae,rmse,ssim,bias,edge_mae,edge_pixels,grain"
            )?;
            for r in &rows {
                writeln!(
                    w,
                    "{},{},{},{},{:.4},{:.6},{:.6},{:.6},{:.6},{},{},{}",
                    csv_field(&r.scene),
                    csv_field(&r.variant),
                    r.samples,
                    r.falloff,
                    r.ms,
                    r.mae,
                    r.rmse,
                    r.ssim,
                    r.bias,
                    // Empty, not 0: no pixel near an edge has no error.
                    r.edge_mae.map_or(String::new(), |e| format!("{e:.6}")),
                    r.edge_pixels,
                    r.grain.map_or(String::new(), |g| format!("{g:.6}"))
                )?;
            }
            Ok(())
        })
        .with_context(|| format!("writing {}", path.display()))?;
    }
    if let Some(path) = &a.json {
        sao_scene::formats::write_atomic(path, |w| {
            serde_json::to_writer_pretty(&mut *w, &rows).map_err(std::io::Error::other)?;
            writeln!(w)?;
            Ok(())
        })
        .with_context(|| format!("writing {}", path.display()))?;
    }
    if let Some(max) = a.max_mae {
        let over: Vec<String> = rows
            .iter()
            // A NaN MAE (nothing to compare) is over, not within.
            .filter(|r| r.mae.is_nan() || r.mae > max)
            .map(|r| format!("{} {} (MAE {:.4})", r.scene, r.variant, r.mae))
            .collect();
        if !over.is_empty() {
            eprintln!("sao: over --max-mae {max}: {}", over.join(", "));
            return Ok(ExitCode::from(EXIT_OVER_MAX_MAE));
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// Quotes a CSV field when it needs it.
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Debug, Parser)]
    struct T {
        #[command(flatten)]
        a: CompareArgs,
    }

    fn parse(args: &[&str]) -> Result<CompareArgs, clap::Error> {
        let mut all = vec!["sao-compare"];
        all.extend_from_slice(args);
        Ok(T::try_parse_from(all)?.a)
    }

    #[test]
    fn compare_flags_and_variants() {
        let a = parse(&["builtin"]).unwrap();
        let v = variants(&a).unwrap();
        assert_eq!(v.len(), 1);
        assert_eq!((v[0].name.as_str(), v[0].samples), ("pc/b", 11));
        let a = parse(&[
            "builtin",
            "x.glb",
            "--presets",
            "console,future",
            "--samples",
            "16",
            "--falloffs",
            "a,D",
            "--radius",
            "0.5",
            "--size",
            "64x36",
            "--rays",
            "8",
            "--csv",
            "o.csv",
            "--json",
            "o.json",
            "--max-mae",
            "0.1",
            "-q",
        ])
        .unwrap();
        assert_eq!(a.scenes, ["builtin", "x.glb"]);
        let names: Vec<String> = variants(&a).unwrap().into_iter().map(|v| v.name).collect();
        assert_eq!(
            names,
            ["console/a", "console/d", "future/a", "future/d", "16/a", "16/d"]
        );
        // The accurate preset is one variant whatever the falloffs, and runs its own settings.
        let a = parse(&["builtin", "--presets", "pc,accurate", "--falloffs", "b,c"]).unwrap();
        let v = variants(&a).unwrap();
        let names: Vec<&str> = v.iter().map(|v| v.name.as_str()).collect();
        assert_eq!(names, ["pc/b", "pc/c", "accurate"]);
        let s = v[2].settings(0.25);
        assert_eq!(
            s,
            sao::Settings {
                radius: 0.25,
                ..sao::Settings::accurate()
            }
        );
        assert_eq!(v[2].falloff_name(), "horizon");
        let only = parse(&["builtin", "--samples", "4,8"]).unwrap();
        assert_eq!(variants(&only).unwrap().len(), 2);
        // Clap refuses unknown names, listing the possible values.
        let e = parse(&["builtin", "--presets", "pc,ultra"])
            .unwrap_err()
            .to_string();
        assert!(e.contains("ultra") && e.contains("accurate"), "{e}");
        let e = parse(&["builtin", "--falloffs", "e"]).unwrap_err().to_string();
        assert!(e.contains("possible values: a, b, c, d"), "{e}");
        let upper = parse(&["builtin", "--falloffs", "a,D"]).unwrap();
        assert_eq!(upper.falloffs, [FalloffArg::A, FalloffArg::D]);
        assert!(variants(&parse(&["builtin", "--samples", "0"]).unwrap()).is_err());
        assert!(parse(&[]).is_err());
        assert_eq!(csv_field("a,b"), "\"a,b\"");
    }

    #[test]
    fn temporal_and_half_res_add_rows() {
        let a = parse(&["builtin"]).unwrap();
        assert_eq!((a.temporal, a.half_res), (None, false));
        assert_eq!(Mode::all(&a).unwrap(), [Mode::Single]);
        let a = parse(&["builtin", "--temporal", "8", "--half-res"]).unwrap();
        let modes = Mode::all(&a).unwrap();
        assert_eq!(modes, [Mode::Single, Mode::Temporal(8), Mode::HalfRes]);
        let names: Vec<String> = modes.iter().map(|m| m.name("pc/b")).collect();
        assert_eq!(names, ["pc/b", "pc/b + temporal 8", "pc/b + half-res"]);
        let base = sao::Settings::pc();
        assert_eq!(Mode::Single.settings(base), base);
        let t = Mode::Temporal(8).settings(base);
        assert!(t.temporal && !t.half_resolution);
        let h = Mode::HalfRes.settings(base);
        assert!(h.half_resolution && !h.temporal);
        for n in ["0", "1"] {
            let a = parse(&["builtin", "--temporal", n]).unwrap();
            let e = Mode::all(&a).unwrap_err();
            assert!(e.downcast_ref::<crate::UsageError>().is_some(), "{e}");
            assert_eq!(
                e.to_string(),
                format!("--temporal must be >= 2 (frames to accumulate), got {n}")
            );
        }
        assert!(parse(&["builtin", "--temporal"]).is_err());
        assert!(parse(&["builtin", "--temporal", "-2"]).is_err());
    }
}
