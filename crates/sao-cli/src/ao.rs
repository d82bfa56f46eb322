//! `sao ao`: ambient obscurance of depth files.
//!
//! Each input is read by extension, its values scaled and converted to what `sao` reads
//! (window depth or linear/distance metres), run through the chosen backend and written as a
//! visibility image. Many inputs (or a directory) go to `-o DIR` in parallel; one bad input
//! does not stop the others.

use std::collections::HashSet;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use clap::{Args, ValueEnum};
use rayon::prelude::*;
use sao_scene::depth_input::{self, CameraSpec, Holes, InputError, StepChoice};
use sao_scene::formats::{self, DepthMap, Format, Limits, Mask, PngDepth, WriteOptions};

use crate::args::{BackendArgs, QuietArgs, SettingsArgs};
use crate::backend::{Backend, Engine, Factory};
use crate::camera::{self, CameraArgs};
use crate::{usage, UsageError};

/// `sao ao INPUT... -o OUTPUT`.
#[derive(Debug, Clone, Args)]
#[command(after_long_help = AFTER_HELP)]
pub struct AoArgs {
    /// Depth files (.exr, .pfm, .png, .npy) or directories of them.
    #[arg(required = true, value_name = "INPUT")]
    pub inputs: Vec<PathBuf>,
    /// Output visibility file (format by extension), or a directory when there are several
    /// inputs, a directory input, or OUTPUT is an existing directory or ends in '/'.
    #[arg(short, long, value_name = "OUTPUT")]
    pub output: PathBuf,
    /// Format of the files written into an output directory. Default png.
    #[arg(long, value_enum, value_name = "EXT")]
    pub format: Option<OutFormat>,
    /// Write 16-bit PNGs (round(65535·v)) instead of 8-bit (round(255·v)).
    #[arg(long)]
    pub png16: bool,
    /// A PNG mask of the input's size: pixels where it is 0 are treated as background.
    #[arg(long, value_name = "PNG")]
    pub mask: Option<PathBuf>,
    /// Read files of any size (the default refuses images over 512 MiB decoded).
    #[arg(long)]
    pub no_limits: bool,
    /// The step the input's values come in, in its own units (before --depth-scale): "auto"
    /// finds it in the data (16-bit depth, rounded disparity) and says what it found, "none"
    /// for continuous data, or the step. Quantised linear, distance or disparity depth is
    /// smoothed within its step before SAO (sao::quantisation), so that its staircase does
    /// not read as occlusion; window depth never is.
    #[arg(long, value_name = "auto|none|STEP", default_value = "auto")]
    pub depth_step: StepChoice,
    /// Holes (0, NaN or inf in linear, distance and disparity depth, and masked pixels):
    /// "background" (far, occluding nothing) or "fill" them from their neighbours for the
    /// taps only (the farther of the nearest measurements along the row, then the column,
    /// within 32 px: a sensor's shadow lies on the background); they stay 1 (no data) in
    /// the output either way.
    #[arg(long, value_name = "background|fill", default_value = "background")]
    pub holes: Holes,
    #[command(flatten)]
    pub quiet: QuietArgs,
    #[command(flatten)]
    pub backend: BackendArgs,
    #[command(flatten)]
    pub camera: CameraArgs,
    #[command(flatten)]
    pub settings: SettingsArgs,
}

const AFTER_HELP: &str = "\
Examples:
  sao ao depth.exr -o vis.png --fovy 60 --near 0.1 --far 100
  sao ao TUM_depth.png -o vis.png --depth linear --depth-scale 0.0002 \\
      --intrinsics 525,525,319.5,239.5
  sao ao disp0GT.pfm --calib calib.txt --mask mask0nocc.png -o vis.png
  sao ao renders/ -o out/ --format exr --camera camera.json

Camera JSON (--camera FILE, or a sidecar beside an input: a.pfm.json, else a.json);
every field is optional, flags override the file, the file overrides the sidecar. It is the
schema scene cameras use too: a scene camera's \"fov_y_degrees\" is read as \"fovy\", and its
\"eye\", \"target\" and \"up\" are ignored (a depth file has no pose), each with a warning:
  {\"fovy\": 60}  or  {\"intrinsics\": [fx, fy, cx, cy]}  or  {\"ortho_height\": 10}
  or {\"matrix\": [[P00,P01,P02,P03], ..4 rows..], \"clip\": \"zero-to-one\"|\"neg-one-to-one\"}
  plus \"near\": M, \"far\": M|\"inf\", \"depth\": \"window\"|\"window-reversed\"|\"linear\"|
  \"distance\"|\"disparity\", \"depth_scale\": K, \"baseline\": M, \"doffs\": PX

Values (the `sao` library's policy, sao::DepthFormat): window depth must lie in [0, 1]
(the clear value 1, or 0 reversed, is background) and NaN there is an error; linear,
distance and disparity inputs use 0 or NaN (and disparity inf) for no measurement, which is
background. Negative depth is an error.

--backend gpu writes 8-bit visibility (its target is R8Unorm), so it refuses float outputs
(.exr, .pfm, .npy, --png16): use --backend cpu for those.

Exit codes: 0 all written, 1 a file or its data was at fault, 2 a usage error.";

/// Output format of a directory batch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum OutFormat {
    /// 8-bit (or --png16) greyscale PNG.
    Png,
    /// One f32 channel "Y".
    Exr,
    /// Little-endian greyscale PFM.
    Pfm,
    /// 2-D little-endian f32 NumPy array.
    Npy,
}

impl OutFormat {
    fn format(self) -> Format {
        match self {
            OutFormat::Png => Format::Png,
            OutFormat::Exr => Format::Exr,
            OutFormat::Pfm => Format::Pfm,
            OutFormat::Npy => Format::Npy,
        }
    }
}

/// One input and where its visibility goes.
#[derive(Debug, Clone)]
struct Job {
    input: PathBuf,
    output: PathBuf,
}

/// What every job shares.
struct Shared {
    settings: sao::Settings,
    depth_step: StepChoice,
    holes: Holes,
    /// One input and not --quiet: say what step was used.
    report_step: bool,
    camera_file: CameraSpec,
    flags: CameraSpec,
    mask: Option<Mask>,
    limits: Limits,
    write: WriteOptions,
}

fn known_extension(path: &Path) -> bool {
    Format::from_path(path).is_ok()
}

/// Expands directories and decides the output of each input.
fn plan(a: &AoArgs) -> anyhow::Result<(Vec<Job>, bool)> {
    let out_is_dir = a.output.is_dir() || a.output.as_os_str().to_string_lossy().ends_with(['/', '\\']);
    let any_dir = a.inputs.iter().any(|p| p.is_dir());
    let batch = a.inputs.len() > 1 || any_dir || out_is_dir;
    let mut inputs = Vec::new();
    for p in &a.inputs {
        if p.is_dir() {
            let mut found: Vec<PathBuf> = std::fs::read_dir(p)
                .with_context(|| format!("reading directory {}", p.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.is_file() && known_extension(f))
                .collect();
            if found.is_empty() {
                return Err(usage(format!(
                    "no depth files (.exr, .pfm, .png, .npy) in directory {}",
                    p.display()
                )));
            }
            found.sort();
            inputs.extend(found);
        } else {
            Format::from_path(p).map_err(|e| usage(format!("input {}: {e}", p.display())))?;
            inputs.push(p.clone());
        }
    }
    let jobs: Vec<Job> = if batch {
        let ext = a.format.map_or(Format::Png, OutFormat::format).extension();
        inputs
            .into_iter()
            .map(|input| {
                let stem = input.file_stem().unwrap_or_default();
                let output = a.output.join(Path::new(stem).with_extension(ext));
                Job { input, output }
            })
            .collect()
    } else {
        let format =
            Format::from_path(&a.output).map_err(|e| usage(format!("output {}: {e}", a.output.display())))?;
        if let Some(f) = a.format {
            if f.format() != format {
                return Err(usage(format!(
                    "--format {} disagrees with the output's extension {}",
                    f.format().extension(),
                    a.output.display()
                )));
            }
        }
        vec![Job {
            input: inputs.remove(0),
            output: a.output.clone(),
        }]
    };
    let mut seen = HashSet::new();
    for j in &jobs {
        if !seen.insert(j.output.clone()) {
            return Err(usage(format!(
                "two inputs would write the same output {} (rename one)",
                j.output.display()
            )));
        }
        if same_file(&j.input, &j.output) {
            return Err(usage(format!(
                "output {} would overwrite its input",
                j.output.display()
            )));
        }
    }
    Ok((jobs, batch))
}

/// Refuses float outputs from a backend whose visibility is 8-bit, rather than writing 256
/// levels into a float file without a word.
fn check_precision(backend: Backend, jobs: &[Job], png16: bool) -> anyhow::Result<()> {
    if backend.has_float_output() {
        return Ok(());
    }
    let what = if png16 {
        Some("--png16".to_string())
    } else {
        jobs.iter()
            .map(|j| Format::from_path(&j.output))
            .find_map(|f| match f {
                Ok(Format::Png) | Err(_) => None,
                Ok(f) => Some(format!(".{} output", f.extension())),
            })
    };
    match what {
        Some(what) => Err(usage(format!(
            "--backend {} writes 8-bit visibility, so {what} would hold only 256 levels: \
             use --backend cpu for float output, or write an 8-bit .png",
            backend.name()
        ))),
        None => Ok(()),
    }
}

fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}

fn process(job: &Job, shared: &Shared, engine: &mut Engine) -> anyhow::Result<()> {
    let map = formats::read(&job.input, &shared.limits)
        .with_context(|| format!("reading depth map {}", job.input.display()))?;
    let mut spec = CameraSpec::default();
    if let Some(side) = depth_input::sidecar(&job.input) {
        spec = camera::read_camera_file(&side)?;
    }
    let spec = spec
        .overridden_by(&shared.camera_file)
        .overridden_by(&shared.flags);
    let resolved = camera::resolve(&spec, map.width, map.height)
        .with_context(|| format!("depth map {}", job.input.display()))?;
    if let Some(w) = spec.value_warning(&map.data, depth_input::Spelling::Flags) {
        eprintln!("sao: warning: {}: {w}", job.input.display());
    }
    if let Some(m) = &shared.mask {
        if (m.width, m.height) != (map.width, map.height) {
            anyhow::bail!(
                "mask is {}x{} but depth map {} is {}x{}",
                m.width,
                m.height,
                job.input.display(),
                map.width,
                map.height
            );
        }
    }
    let mask = shared.mask.as_ref().map(|m| &m.keep[..]);
    let prepared = resolved
        .prepare(
            &map.data,
            (map.width, map.height),
            mask,
            shared.depth_step,
            shared.holes,
        )
        .map_err(|e| match e {
            InputError::Camera(e) => camera::camera_error(&e),
            e => anyhow::Error::new(e),
        })
        .with_context(|| format!("depth map {}", job.input.display()))?;
    if shared.report_step {
        if let Some(step) = &prepared.step {
            let how = if step.found {
                "found in the data"
            } else {
                "--depth-step"
            };
            let what = if step.inverse {
                format!(
                    "their reciprocals come in steps of {:e} (a sensor that quantises disparity, ",
                    step.raw as f32
                )
            } else {
                // As f32, the precision the step was found in: 0.01, not 0.009999999776482582.
                format!("values come in steps of {} (", step.raw as f32)
            };
            eprintln!(
                "sao: {}: {what}{how}); smoothed within the step (--depth-step none to keep them)",
                job.input.display(),
            );
        }
        if prepared.filled > 0 {
            eprintln!(
                "sao: {}: {} holes filled from their neighbours for the taps (shown as no data)",
                job.input.display(),
                prepared.filled
            );
        }
    }
    let image = sao::DepthImage::new(&prepared.values, map.width, map.height, prepared.format)
        .with_context(|| format!("depth map {}", job.input.display()))?;
    let mut visibility = engine
        .compute(&image, &resolved.projection)
        .with_context(|| format!("depth map {}", job.input.display()))?
        .to_vec();
    prepared.finish(&mut visibility);
    let out = DepthMap::new(map.width, map.height, visibility)?;
    formats::write(&job.output, &out, &shared.write)
        .with_context(|| format!("writing {}", job.output.display()))?;
    Ok(())
}

/// Runs `sao ao`.
pub fn run(a: AoArgs) -> anyhow::Result<ExitCode> {
    let settings = a.settings.settings()?;
    let backend = a.backend.backend.resolve()?;
    let (jobs, batch) = plan(&a)?;
    check_precision(backend, &jobs, a.png16)?;
    let factory = Factory::new(backend)?;
    let mut camera_file = CameraSpec::default();
    if let Some(calib) = &a.camera.calib {
        camera_file = camera::read_calib(calib)?;
    }
    if let Some(path) = &a.camera.camera {
        camera_file = camera_file.overridden_by(&camera::read_camera_file(path)?);
    }
    let limits = if a.no_limits {
        Limits::no_limits()
    } else {
        Limits::default()
    };
    let mask = match &a.mask {
        Some(p) => {
            Some(formats::read_mask(p, &limits).with_context(|| format!("reading mask {}", p.display()))?)
        }
        None => None,
    };
    let shared = Shared {
        settings,
        depth_step: a.depth_step,
        holes: a.holes,
        report_step: !batch && !a.quiet.quiet,
        camera_file,
        flags: camera::from_flags(&a.camera),
        mask,
        limits,
        write: WriteOptions {
            png_depth: if a.png16 {
                PngDepth::Sixteen
            } else {
                PngDepth::Eight
            },
            exr_channel: "Y".into(),
        },
    };
    if !batch {
        let mut engine = factory.engine(shared.settings)?;
        process(&jobs[0], &shared, &mut engine)?;
        return Ok(ExitCode::SUCCESS);
    }
    std::fs::create_dir_all(&a.output)
        .with_context(|| format!("creating output directory {}", a.output.display()))?;
    let bar = if a.quiet.quiet || !std::io::stderr().is_terminal() {
        indicatif::ProgressBar::hidden()
    } else {
        let bar = indicatif::ProgressBar::new(jobs.len() as u64);
        if let Ok(style) =
            indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} {elapsed} {wide_msg}")
        {
            bar.set_style(style);
        }
        bar
    };
    let results: Vec<(usize, anyhow::Result<()>)> = jobs
        .par_iter()
        .enumerate()
        .map_init(
            || factory.engine(shared.settings),
            |engine, (i, job)| {
                let r = match engine {
                    Ok(engine) => process(job, &shared, engine),
                    Err(e) => Err(anyhow::anyhow!("{e:#}")),
                };
                bar.inc(1);
                (i, r)
            },
        )
        .collect();
    bar.finish_and_clear();
    let failures: Vec<(usize, anyhow::Error)> = results
        .into_iter()
        .filter_map(|(i, r)| r.err().map(|e| (i, e)))
        .collect();
    for (_, e) in &failures {
        eprintln!("sao: {e:#}");
    }
    if failures.is_empty() {
        if !a.quiet.quiet {
            eprintln!(
                "sao: wrote {} visibility images to {}",
                jobs.len(),
                a.output.display()
            );
        }
        return Ok(ExitCode::SUCCESS);
    }
    let names: Vec<String> = failures
        .iter()
        .map(|(i, _)| jobs[*i].input.display().to_string())
        .collect();
    eprintln!(
        "sao: {} of {} inputs failed: {}",
        failures.len(),
        jobs.len(),
        names.join(", ")
    );
    let usage_failure = failures
        .iter()
        .any(|(_, e)| e.chain().any(|c| c.downcast_ref::<UsageError>().is_some()));
    Ok(ExitCode::from(if usage_failure { 2 } else { 1 }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Debug, Parser)]
    struct T {
        #[command(flatten)]
        a: AoArgs,
    }

    fn parse(args: &[&str]) -> Result<AoArgs, clap::Error> {
        let mut all = vec!["sao-ao"];
        all.extend_from_slice(args);
        Ok(T::try_parse_from(all)?.a)
    }

    #[test]
    fn ao_flags() {
        let a = parse(&[
            "a.pfm",
            "b.npy",
            "-o",
            "out",
            "--format",
            "exr",
            "--png16",
            "-q",
            "--backend",
            "cpu",
        ])
        .unwrap();
        assert_eq!(a.inputs.len(), 2);
        assert_eq!(
            (a.format, a.png16, a.quiet.quiet, a.backend.backend),
            (Some(OutFormat::Exr), true, true, Backend::Cpu)
        );
        let a = parse(&["a.pfm", "-o", "v.png", "--mask", "m.png", "--no-limits"]).unwrap();
        assert_eq!(a.mask.as_deref(), Some(Path::new("m.png")));
        assert!(a.no_limits);
        assert!(parse(&["a.pfm"]).is_err(), "-o is required");
        assert!(parse(&["-o", "x.png"]).is_err(), "an input is required");
        assert!(parse(&["a.pfm", "-o", "x.png", "--backend", "tpu"]).is_err());
        assert!(parse(&["a.pfm", "-o", "x.png", "--format", "tiff"]).is_err());
    }
}

#[cfg(test)]
mod precision_tests {
    use super::*;

    #[test]
    fn an_8_bit_backend_refuses_float_outputs() {
        let job = |out: &str| Job {
            input: "a.pfm".into(),
            output: out.into(),
        };
        assert!(check_precision(Backend::Gpu, &[job("v.png")], false).is_ok());
        assert!(check_precision(Backend::Cpu, &[job("v.exr")], true).is_ok());
        for (jobs, png16, want) in [
            (vec![job("v.exr")], false, ".exr output"),
            (vec![job("v.png"), job("w.npy")], false, ".npy output"),
            (vec![job("v.pfm")], false, ".pfm output"),
            (vec![job("v.png")], true, "--png16"),
        ] {
            let e = check_precision(Backend::Gpu, &jobs, png16).unwrap_err();
            assert!(e.downcast_ref::<UsageError>().is_some(), "{e}");
            assert!(e.to_string().contains(want), "{e}");
            assert!(e.to_string().contains("--backend cpu"), "{e}");
        }
    }
}
