//! `sao view`: a scene rasterised on the GPU with SaoPass and a shading pass (`sao-view`),
//! rendered for `--frames N` frames from the scene's camera and written to `--screenshot`.
//!
//! This is the viewer's frame loop run headless; the interactive window (winit, egui panel,
//! camera controls) is not built yet, so both flags are required for now.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;

use crate::args::{SettingsArgs, Size};
use crate::output::median;
use crate::usage;

/// `sao view`.
#[derive(Debug, Clone, Args)]
#[command(after_long_help = "\
SCENE is \"builtin\" (the default), a scene of the shared data folder by name (sponza,
van-gogh, cornell, bunny; needs SAO_DATA_DIR), or a .gltf/.glb/.obj file with a camera JSON
beside it (SCENE.json), as `sao compare` takes them. The scene is rasterised on the GPU
(WGPU_BACKEND picks the adapter) into Depth32Float, SAO runs on that depth, and the shading
pass composes the view. Prints the adapter, the median frame time and SAO's per-pass GPU times
(where the adapter has timestamp queries), and writes the view (exactly WxH) as a PNG.

Exit codes: 0 done, 1 a file or the GPU at fault, 2 a usage error.")]
pub struct ViewArgs {
    /// Scene: \"builtin\", a shared scene name, or a .gltf/.glb/.obj file.
    #[arg(value_name = "SCENE", default_value = "builtin")]
    pub scene: String,
    /// View size in pixels.
    #[arg(long, value_name = "WxH", default_value = "1280x720")]
    pub size: Size,
    /// What the view shows: shaded, visibility, raw (before the blur), depth, normals.
    #[arg(long, value_name = "MODE", default_value = "shaded")]
    pub mode: String,
    /// Frames to render with the start camera before the screenshot (>= 1).
    #[arg(long, value_name = "N")]
    pub frames: Option<u32>,
    /// Write the last frame's view to FILE (PNG).
    #[arg(long, value_name = "FILE.png")]
    pub screenshot: Option<PathBuf>,
    /// Reversed-Z: the depth pre-pass clears to 0 and keeps the greater depth.
    #[arg(long)]
    pub reversed_z: bool,
    #[command(flatten)]
    pub settings: SettingsArgs,
}

/// Runs `sao view`.
#[cfg(feature = "gpu")]
pub fn run(a: ViewArgs) -> anyhow::Result<ExitCode> {
    use sao_view::{ViewMode, Viewer};

    let mode = ViewMode::from_name(&a.mode).ok_or_else(|| {
        usage(format!(
            "unknown --mode {:?} (shaded, visibility, raw, depth, normals)",
            a.mode
        ))
    })?;
    let (Some(frames), Some(screenshot)) = (a.frames, &a.screenshot) else {
        return Err(usage(
            "the interactive window is not built yet: give --frames N and --screenshot FILE.png",
        ));
    };
    if frames == 0 {
        return Err(usage("--frames must be >= 1"));
    }
    let (name, scene, mut camera, default_radius) = crate::compare::load(&a.scene)?;
    if a.reversed_z {
        camera = camera.with_depth(sao_scene::DepthConvention::Reversed);
    }
    let mut settings = a.settings.settings()?;
    if a.settings.radius.is_none() {
        settings.radius = default_radius;
    }
    let (w, h) = (a.size.width, a.size.height);
    let view = camera
        .view(w, h)
        .with_context(|| format!("the camera of {name}"))?;
    let gpu = sao_wgpu::GpuSao::new().context("opening the GPU")?;
    println!("{}", gpu.describe_adapter());
    let mut viewer = Viewer::new(gpu, &scene, (w, h), settings, 10.0 * settings.radius)?;
    viewer.set_mode(mode);
    let mut frame_ms = Vec::new();
    let mut passes: Vec<sao::PassTimings> = Vec::new();
    for _ in 0..frames {
        let t = viewer.render(&view)?;
        frame_ms.push(t.frame_ms);
        passes.extend(t.sao);
    }
    let rgba = viewer.read_view()?;
    let rgb: Vec<u8> = rgba.chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect();
    sao_scene::formats::write_rgb8_png(screenshot, w, h, &rgb)
        .with_context(|| format!("writing {}", screenshot.display()))?;
    println!(
        "{name} {w}x{h}, {} mode, {} samples, r = {} m: median frame {:.2} ms over {frames} frames (submit to done)",
        mode.name(),
        settings.samples,
        settings.radius,
        median(&frame_ms)
    );
    if !passes.is_empty() {
        let m = |f: fn(&sao::PassTimings) -> std::time::Duration| {
            median(
                &passes
                    .iter()
                    .map(|p| f(p).as_secs_f64() * 1e3)
                    .collect::<Vec<_>>(),
            )
        };
        println!(
            "SAO on the GPU (timestamps, median): csz {:.3} ms, pyramid {:.3}, obscurance {:.3}, blur h {:.3}, blur v {:.3}",
            m(|p| p.csz),
            m(|p| p.pyramid),
            m(|p| p.obscurance),
            m(|p| p.blur_h),
            m(|p| p.blur_v)
        );
    }
    println!("wrote {}", screenshot.display());
    Ok(ExitCode::SUCCESS)
}

/// Runs `sao view`: without the `gpu` feature there is no GPU to view with.
#[cfg(not(feature = "gpu"))]
pub fn run(_: ViewArgs) -> anyhow::Result<ExitCode> {
    Err(usage(
        "sao view needs the GPU: build sao-cli with its default feature `gpu`",
    ))
}
