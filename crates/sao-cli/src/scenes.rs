//! What `demo`, `render`, `compare` and `bench` do with a scene: ray-cast depth and normals
//! (`sao-scene`), SAO (through [`crate::backend`]), ray-traced truth, and the pictures a
//! person looks at. The computing is `sao-scene`'s and `sao`'s; this module only wires it
//! and writes files.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::Context;
use glam::{DVec3, Vec3};
use rayon::prelude::*;
use sao_scene::formats::{self, DepthMap, WriteOptions};
use sao_scene::ground_truth::{self, TruthSettings};
use sao_scene::{quality, Camera, Frame, Scene, Tracer, View};

use crate::args::Size;
use crate::backend::Factory;
use crate::output::Table;

/// The built-in scene ray-cast at `size` with its default camera orbited by each of
/// `degrees` about its target: window depth and the view (for `bench`).
pub fn builtin_frames(size: Size, degrees: &[f64]) -> anyhow::Result<Vec<(Frame, View)>> {
    let (scene, camera) = Scene::builtin();
    let tracer = Tracer::new(&scene);
    degrees
        .iter()
        .map(|&d| {
            let view = camera.orbited(d).view(size.width, size.height)?;
            Ok((sao_scene::render(&tracer, &view), view))
        })
        .collect()
}

/// A progress bar on stderr when it is a terminal and `quiet` is off; hidden otherwise.
pub fn progress_bar(len: u64, quiet: bool, what: &str) -> indicatif::ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(len);
    if let Ok(style) = indicatif::ProgressStyle::with_template("{msg} {bar:40} {pos}/{len} rows {elapsed}") {
        bar.set_style(style);
    }
    bar.set_message(what.to_string());
    bar
}

/// Truth at a quarter of the frame size (every 4th pixel), 256 rays.
pub const TRUTH_STRIDE: u32 = 4;

/// A scene run for `demo` and `render`.
pub struct SceneJob<'a> {
    /// The geometry.
    pub scene: &'a Scene,
    /// The camera.
    pub camera: Camera,
    /// Frame size.
    pub size: Size,
    /// SAO settings (the truth uses the same radius).
    pub settings: sao::Settings,
    /// Backend.
    pub factory: &'a Factory,
    /// Output directory.
    pub out: &'a Path,
    /// Also trace the truth and write truth/error/compare.
    pub truth: bool,
}

fn grey_to_rgb(v: &[f32]) -> Vec<u8> {
    v.iter()
        .flat_map(|&x| {
            let b = (x.clamp(0.0, 1.0) * 255.0).round() as u8;
            [b, b, b]
        })
        .collect()
}

/// Images side by side with a 4-pixel white gap, all `w`×`h` RGB.
fn side_by_side(images: &[&[u8]], w: usize, h: usize) -> (usize, Vec<u8>) {
    let gap = 4;
    let total = images.len() * w + (images.len() - 1) * gap;
    let mut out = vec![255u8; total * h * 3];
    for (k, img) in images.iter().enumerate() {
        let x0 = k * (w + gap);
        for y in 0..h {
            let src = &img[y * w * 3..(y + 1) * w * 3];
            let at = (y * total + x0) * 3;
            out[at..at + w * 3].copy_from_slice(src);
        }
    }
    (total, out)
}

/// "Simple sky + sun": the sun's diffuse light with ray-traced shadows plus sky ambient
/// multiplied by the visibility, on a grey albedo; background is a sky gradient.
fn shade(tracer: &Tracer, view: &View, frame: &Frame, visibility: &[f32]) -> Vec<u8> {
    let (w, h) = (frame.width as usize, frame.height as usize);
    let sun_world = DVec3::new(0.45, 0.8, 0.35).normalize();
    let view_to_world = view.view.inverse();
    let sun_view = view.view.transform_vector3(sun_world).normalize().as_vec3();
    // Exposed so that sunlit floor stays below white and the sky term, which visibility
    // darkens, carries a good part of every pixel.
    let (sun, sky) = (Vec3::new(1.0, 0.95, 0.85) * 0.85, Vec3::new(0.5, 0.58, 0.7));
    let albedo = 0.7;
    let encode = |c: Vec3| -> [u8; 3] {
        let g = |x: f32| (x.clamp(0.0, 1.0).powf(1.0 / 2.2) * 255.0).round() as u8;
        [g(c.x), g(c.y), g(c.z)]
    };
    let mut rgb = vec![0u8; w * h * 3];
    rgb.par_chunks_mut(w * 3).enumerate().for_each(|(y, row)| {
        for x in 0..w {
            let i = y * w + x;
            let c = if !frame.is_surface(i) {
                let t = y as f32 / h as f32;
                Vec3::new(0.35, 0.55, 0.85).lerp(Vec3::new(0.8, 0.87, 0.95), t)
            } else {
                let n = Vec3::from_array(frame.normals[i]);
                let lambert = n.dot(sun_view).max(0.0);
                let z = -(frame.linear_depth[i] as f64);
                let s = [x as f64 + 0.5, y as f64 + 0.5];
                let p_view = view.projection.view_position(s, z, frame.width, frame.height);
                let p = view_to_world.transform_point3(p_view).as_vec3();
                let n_world = view_to_world.transform_vector3(n.as_dvec3()).as_vec3();
                let lit = lambert > 0.0 && {
                    let eps = 1e-3 * (1.0 + p.abs().max_element());
                    !tracer.occluded(p + n_world * eps, sun_world.as_vec3(), 0.0, 1e6)
                };
                let direct = if lit { sun * lambert } else { Vec3::ZERO };
                (direct + sky * visibility[i]) * albedo
            };
            row[x * 3..x * 3 + 3].copy_from_slice(&encode(c));
        }
    });
    rgb
}

/// Warm frames timed after the first, for the per-pass times of the table.
const WARM_FRAMES: usize = 5;

/// Renders, runs SAO, shades, and (with `truth`) traces and compares; writes the images
/// into `out` and prints a table.
pub fn run_scene(job: &SceneJob<'_>, stdout: &mut impl Write) -> anyhow::Result<()> {
    std::fs::create_dir_all(job.out)
        .with_context(|| format!("creating output directory {}", job.out.display()))?;
    let path = |name: &str| -> PathBuf { job.out.join(name) };
    let mut steps: Vec<(String, Duration)> = Vec::new();
    let t = Instant::now();
    let tracer = Tracer::new(job.scene);
    steps.push((
        format!("BVH over {} triangles", tracer.triangle_count()),
        t.elapsed(),
    ));
    let view = job.camera.view(job.size.width, job.size.height)?;
    let t = Instant::now();
    let frame = sao_scene::render(&tracer, &view);
    steps.push((format!("ray-cast depth + normals {}", job.size), t.elapsed()));
    let (w, h) = (frame.width as usize, frame.height as usize);

    let mut engine = job.factory.engine(job.settings)?;
    let t = Instant::now();
    let visibility = engine.compute(&frame.depth_image(), &view.projection)?.to_vec();
    let sao_wall = t.elapsed();
    let first_frame = engine.frame_time();
    // The first frame pays for allocation and cold caches; a renderer pays that once. The
    // table shows the median of a few warm frames (what `sao bench` measures) beside it.
    let mut warm: Vec<(Duration, sao::PassTimings)> = Vec::with_capacity(WARM_FRAMES);
    for _ in 0..WARM_FRAMES {
        engine.compute(&frame.depth_image(), &view.projection)?;
        warm.push((engine.frame_time(), engine.timings()));
    }
    warm.sort_by_key(|&(total, _)| total);
    let (frame_time, timings) = warm[WARM_FRAMES / 2];

    let depth = DepthMap::new(w, h, frame.depth.clone())?;
    formats::write(&path("depth.exr"), &depth, &WriteOptions::default())
        .with_context(|| format!("writing {}", path("depth.exr").display()))?;
    let vis = DepthMap::new(w, h, visibility.clone())?;
    formats::write(&path("visibility.png"), &vis, &WriteOptions::default())
        .with_context(|| format!("writing {}", path("visibility.png").display()))?;
    let t = Instant::now();
    let shaded = shade(&tracer, &view, &frame, &visibility);
    formats::write_rgb8_png(&path("shaded.png"), frame.width, frame.height, &shaded)
        .with_context(|| format!("writing {}", path("shaded.png").display()))?;
    steps.push(("shading (sun with shadows, sky × visibility)".into(), t.elapsed()));

    let mut metrics = None;
    if job.truth {
        let settings = TruthSettings {
            radius: job.settings.radius,
            stride: TRUTH_STRIDE,
            ..TruthSettings::default()
        };
        let (gw, gh) = ground_truth::grid_size(frame.width, frame.height, TRUTH_STRIDE);
        let bar = progress_bar(gh as u64, false, "truth");
        let report = |p: ground_truth::Progress| bar.set_position(p.done as u64);
        let t = Instant::now();
        let truth = ground_truth::obscurance(&tracer, &view, &settings, Some(&report))?;
        bar.finish_and_clear();
        steps.push((
            format!("ray-traced truth {gw}x{gh}, {} rays/px", settings.rays),
            t.elapsed(),
        ));
        let cmp = quality::compare(&visibility, &truth)?;
        let (tw, th) = (truth.width as usize, truth.height as usize);
        let tv = DepthMap::new(tw, th, truth.visibility.clone())?;
        formats::write(&path("truth.png"), &tv, &WriteOptions::default())
            .with_context(|| format!("writing {}", path("truth.png").display()))?;
        formats::write_rgb8_png(&path("error.png"), truth.width, truth.height, &cmp.heat_map.data)
            .with_context(|| format!("writing {}", path("error.png").display()))?;
        let sao_small = grey_to_rgb(&cmp.sao_sampled);
        let truth_small = grey_to_rgb(&truth.visibility);
        let (cw, strip) = side_by_side(&[&sao_small, &truth_small, &cmp.heat_map.data], tw, th);
        formats::write_rgb8_png(&path("compare.png"), cw as u32, th as u32, &strip)
            .with_context(|| format!("writing {}", path("compare.png").display()))?;
        metrics = Some(cmp.metrics);
    }

    let mut table = Table::new(&["step", ">ms"]);
    let row = |t: &mut Table, name: &str, d: Duration| {
        t.row(vec![name.to_string(), format!("{:.2}", d.as_secs_f64() * 1e3)])
    };
    for (name, d) in &steps[..2] {
        row(&mut table, name, *d);
    }
    let b = engine.backend().name();
    for (name, d) in [
        ("csz", timings.csz),
        ("pyramid", timings.pyramid),
        ("obscurance", timings.obscurance),
        ("blur h", timings.blur_h),
        ("blur v", timings.blur_v),
    ] {
        row(&mut table, &format!("SAO {name} ({b})"), d);
    }
    row(
        &mut table,
        &format!(
            "SAO total ({b}, {} samples, r = {} m; median of {WARM_FRAMES} warm frames)",
            job.settings.samples, job.settings.radius
        ),
        frame_time,
    );
    row(&mut table, &format!("SAO first frame ({b}, cold)"), first_frame);
    row(
        &mut table,
        "SAO first frame wall clock (incl. allocation)",
        sao_wall,
    );
    for (name, d) in &steps[2..] {
        row(&mut table, name, *d);
    }
    table.write(stdout)?;
    if let Some(m) = metrics {
        writeln!(
            stdout,
            "\nagainst the truth ({} px): MAE {:.4}  RMSE {:.4}  SSIM {:.3}  bias {:+.4}",
            m.pixels, m.mae, m.rmse, m.ssim, m.bias
        )?;
    }
    let mut names = vec!["depth.exr", "visibility.png", "shaded.png"];
    if job.truth {
        names.extend(["truth.png", "error.png", "compare.png"]);
    }
    writeln!(stdout, "\nwrote {} in {}", names.join(", "), job.out.display())?;
    stdout.flush()?;
    Ok(())
}
