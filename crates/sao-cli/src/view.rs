//! `sao view`: a scene rasterised on the GPU with SaoPass and a shading pass, in a window with
//! every setting on a panel (`sao-view`); with `--frames N --screenshot FILE` the same window
//! renders N frames, writes the view and closes (offscreen, with no window, where there is no
//! display).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;

use crate::args::{SettingsArgs, SizeArgs, Vec3Arg};
use crate::output::median;
use crate::usage;

/// `sao view`.
#[derive(Debug, Clone, Args)]
#[command(after_long_help = "\
SCENE is \"builtin\" (the default), a scene of the shared data folder by name (sponza,
van-gogh, cornell, bunny; needs SAO_DATA_DIR), or a .gltf/.glb/.obj file with a camera JSON
beside it (SCENE.json) or --eye/--target/--fovy, as `sao compare` and `sao render` take them.
The scene is rasterised on the GPU (WGPU_BACKEND picks the adapter) into Depth32Float, SAO runs
on that depth, and the shading pass composes the view.

In the window: left drag orbits (fly mode: looks), right drag pans, the wheel zooms, Tab
switches orbit and fly, W/A/S/D/Q/E fly, F12 or P writes sao-view-N.png (the 3D view only),
Esc quits; the panel holds every SAO setting, the view mode, the frame times and the adapter.
The window starts with temporal accumulation on (each frame's view reprojects the earlier
frames); the panel's checkboxes switch it and half resolution.

With --frames N --screenshot FILE.png the window renders N frames from the start camera,
writes the view (exactly WxH) and closes; without a display (no DISPLAY or WAYLAND_DISPLAY)
the same frames are rendered offscreen. Prints the adapter, the median frame time and SAO's
per-pass GPU times where the adapter has timestamp queries.

Exit codes: 0 done, 1 a file or the GPU at fault, 2 a usage error.")]
#[command(mut_arg("size", |a| a.default_value("1280x720").required(false)))]
pub struct ViewArgs {
    /// Scene: \"builtin\", a shared scene name, or a .gltf/.glb/.obj file.
    #[arg(value_name = "SCENE", default_value = "builtin")]
    pub scene: String,
    #[command(flatten)]
    pub size: SizeArgs,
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
    /// Start camera's eye, scene units (with --target and --fovy; instead of the scene's).
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true, requires_all = ["target", "fovy"])]
    pub eye: Option<Vec3Arg>,
    /// Point the start camera looks at.
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true, requires_all = ["eye", "fovy"])]
    pub target: Option<Vec3Arg>,
    /// Start camera's vertical field of view, degrees.
    #[arg(long, value_name = "DEG", requires_all = ["eye", "target"])]
    pub fovy: Option<f64>,
    /// A scene file's positions times K (e.g. 0.01 for centimetres to metres).
    #[arg(long, value_name = "K", default_value_t = 1.0)]
    pub scale: f32,
    /// Leave out a scene file's nodes, meshes, materials or OBJ groups with this exact name
    /// (repeatable).
    #[arg(long, value_name = "NAME", num_args = 1..)]
    pub drop: Vec<String>,
    #[command(flatten)]
    pub settings: SettingsArgs,
}

/// The scene and start camera of `a`: `sao compare`'s scene names, or a file loaded with
/// `--scale` and `--drop`; `--eye/--target/--fovy` replace the camera (keeping its near, far
/// and depth convention), which a file then needs no JSON for.
#[cfg(feature = "gpu")]
fn load(a: &ViewArgs) -> anyhow::Result<(String, sao_scene::Scene, sao_scene::Camera, f32)> {
    if !(a.scale.is_finite() && a.scale > 0.0) {
        return Err(usage(format!("--scale must be > 0, got {}", a.scale)));
    }
    let flags = match (a.eye, a.target, a.fovy) {
        (Some(eye), Some(target), Some(fovy)) => Some(sao_scene::Camera::look_at(eye.0, target.0, fovy)),
        _ => None,
    };
    let path = std::path::Path::new(&a.scene);
    let is_file = path.is_file();
    if is_file && (flags.is_some() || a.scale != 1.0 || !a.drop.is_empty()) {
        let options = sao_scene::LoadOptions {
            scale: a.scale,
            exclude: a.drop.clone(),
        };
        let scene = sao_scene::Scene::load(path, &options)
            .with_context(|| format!("loading scene {}", path.display()))?;
        let camera = match flags {
            Some(c) => c,
            None => {
                let json = path.with_extension("json");
                let text = std::fs::read_to_string(&json).map_err(|e| {
                    usage(format!(
                        "scene {} needs a camera: {} ({e})",
                        a.scene,
                        json.display()
                    ))
                })?;
                crate::camera::read_scene_camera(&text, &json)?
            }
        };
        let name = path
            .file_stem()
            .map_or(a.scene.clone(), |s| s.to_string_lossy().into_owned());
        return Ok((name, scene, camera, 1.0));
    }
    if !is_file && (a.scale != 1.0 || !a.drop.is_empty()) {
        return Err(usage("--scale and --drop apply to scene files only"));
    }
    let (name, scene, camera, radius) = crate::compare::load(&a.scene)?;
    let camera = match flags {
        Some(c) => sao_scene::Camera {
            near: camera.near,
            far: camera.far,
            depth: camera.depth,
            ..c
        },
        None => camera,
    };
    Ok((name, scene, camera, radius))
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
    if a.frames.is_some() != a.screenshot.is_some() {
        return Err(usage("--frames N and --screenshot FILE.png go together"));
    }
    if a.frames == Some(0) {
        return Err(usage("--frames must be >= 1"));
    }
    let (name, scene, mut camera, default_radius) = load(&a)?;
    if a.reversed_z {
        camera = camera.with_depth(sao_scene::DepthConvention::Reversed);
    }
    let mut settings = a.settings.settings()?;
    if a.settings.radius.is_none() {
        settings.radius = default_radius;
    }
    // The interactive window accumulates over frames (the panel switches it off); a
    // --frames run keeps single-frame SAO, so that its screenshot is `sao ao`'s result.
    settings.temporal |= a.frames.is_none();
    let (w, h) = (a.size.size.width, a.size.size.height);
    let view = camera
        .view(w, h)
        .with_context(|| format!("the camera of {name}"))?;
    let depth_scale = 10.0 * settings.radius;
    let display = ["DISPLAY", "WAYLAND_DISPLAY"]
        .iter()
        .any(|v| std::env::var_os(v).is_some_and(|d| !d.is_empty()));
    let (frame_ms, passes) = if display || a.frames.is_none() {
        let report = sao_view::run_window(sao_view::WindowOptions {
            scene,
            camera,
            size: (w, h),
            settings,
            mode,
            depth_scale,
            frames: a.frames,
            screenshot: a.screenshot.clone(),
        })
        .context("the viewer's window")?;
        println!("{}", report.adapter);
        let frame_ms: Vec<f64> = report.frames.iter().map(|t| t.frame_ms).collect();
        let passes: Vec<sao::PassTimings> = report.frames.iter().filter_map(|t| t.sao).collect();
        (frame_ms, passes)
    } else {
        println!("no display (DISPLAY and WAYLAND_DISPLAY unset): rendering offscreen");
        let gpu = sao_wgpu::GpuSao::new().context("opening the GPU")?;
        println!("{}", gpu.describe_adapter());
        let mut viewer = Viewer::new(gpu, &scene, (w, h), settings, depth_scale)?;
        viewer.set_mode(mode);
        let mut frame_ms = Vec::new();
        let mut passes = Vec::new();
        for _ in 0..a.frames.unwrap_or(1) {
            let t = viewer.render(&view)?;
            frame_ms.push(t.frame_ms);
            passes.extend(t.sao);
        }
        let rgba = viewer.read_view()?;
        let rgb: Vec<u8> = rgba.chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect();
        let screenshot = a.screenshot.as_ref().expect("checked with --frames");
        sao_scene::formats::write_rgb8_png(screenshot, w, h, &rgb)
            .with_context(|| format!("writing {}", screenshot.display()))?;
        (frame_ms, passes)
    };
    let frames = frame_ms.len();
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
    if let Some(screenshot) = &a.screenshot {
        println!("wrote {}", screenshot.display());
    }
    Ok(ExitCode::SUCCESS)
}

/// Runs `sao view`: without the `gpu` feature there is no GPU to view with.
#[cfg(not(feature = "gpu"))]
pub fn run(_: ViewArgs) -> anyhow::Result<ExitCode> {
    Err(usage(
        "sao view needs the GPU: build sao-cli with its default feature `gpu`",
    ))
}
