//! The viewer's frame loop on whatever GPU is present (CI: lavapipe) against the CPU: the
//! rasterised depth against ray-cast depth, the visibility view against `sao` on ray-cast
//! depth, every view mode, a settings change and a resize. Skips without an adapter unless
//! `SAO_REQUIRE_GPU=1`.

use sao::{DepthFormat, DepthImage, Sao, Settings};
use sao_scene::{quality, render, DepthConvention, Scene, Tracer, View};
use sao_view::{ViewMode, Viewer};
use sao_wgpu::GpuSao;

const W: u32 = 640;
const H: u32 = 360;

fn gpu() -> Option<GpuSao> {
    GpuSao::for_test()
}

/// The built-in scene, its start view at W×H in `depth`'s convention, and the ray-cast frame.
fn builtin(depth: DepthConvention) -> (Scene, View, sao_scene::Frame) {
    let (scene, camera) = Scene::builtin();
    let view = camera.with_depth(depth).view(W, H).unwrap();
    let frame = render(&Tracer::new(&scene), &view);
    (scene, view, frame)
}

/// Pixels away from silhouettes: not within 2 px of a depth edge or of background.
fn interior(frame: &sao_scene::Frame) -> Vec<bool> {
    let near = quality::near_depth_edges(&frame.linear_depth, frame.width, frame.height).unwrap();
    near.iter()
        .zip(&frame.linear_depth)
        .map(|(&n, &z)| !n && z > 0.0)
        .collect()
}

#[test]
fn rasterised_depth_equals_ray_cast_depth_away_from_silhouettes() {
    for convention in [DepthConvention::Standard, DepthConvention::Reversed] {
        let Some(gpu) = gpu() else { return };
        let (scene, view, frame) = builtin(convention);
        let mut viewer = Viewer::new(gpu, &scene, (W, H), Settings::pc(), 10.0).unwrap();
        viewer.render(&view).unwrap();
        let depth = viewer.read_depth().unwrap();
        let keep = interior(&frame);
        let (mut worst, mut n) = (0.0f64, 0usize);
        for i in 0..depth.len() {
            if !keep[i] {
                continue;
            }
            let z_gpu = view.projection.z_from_depth(depth[i] as f64);
            let z_cpu = -(frame.linear_depth[i] as f64);
            worst = worst.max(((z_gpu - z_cpu) / z_cpu).abs());
            n += 1;
        }
        assert!(
            n > (W * H / 2) as usize,
            "{convention:?}: only {n} interior pixels"
        );
        assert!(worst <= 1e-4, "{convention:?}: worst relative z error {worst:e}");
        // Background stays at the clear depth.
        let clear = view.projection.clear_depth();
        let sky = frame.linear_depth.iter().zip(&depth).filter(|(&z, _)| z == 0.0);
        let interior_sky = sky.filter(|(_, &d)| d != clear).count();
        assert!(
            interior_sky < (W + H) as usize,
            "{convention:?}: {interior_sky} sky pixels drawn"
        );
    }
}

#[test]
fn visibility_view_equals_the_cpu_on_ray_cast_depth() {
    for settings in [Settings::pc(), Settings::accurate()] {
        let Some(gpu) = gpu() else { return };
        let (scene, view, frame) = builtin(DepthConvention::Standard);
        let mut viewer = Viewer::new(gpu, &scene, (W, H), settings, 10.0).unwrap();
        viewer.set_mode(ViewMode::Visibility);
        viewer.render(&view).unwrap();
        let rgba = viewer.read_view().unwrap();
        let mut cpu = Sao::new(settings).unwrap();
        let image = DepthImage::new(&frame.depth, W as usize, H as usize, DepthFormat::Window).unwrap();
        cpu.compute(&image, &view.projection).unwrap();
        let want = cpu.visibility_u8();
        let (mut sum, mut close) = (0u64, 0usize);
        for (i, &b) in want.iter().enumerate() {
            let d = (rgba[4 * i] as i32 - b as i32).unsigned_abs();
            sum += d as u64;
            close += (d <= 8) as usize;
        }
        let n = want.len();
        let mae = sum as f64 / n as f64 / 255.0;
        let share = close as f64 / n as f64;
        eprintln!(
            "{:?}: MAE {mae:.4}, {:.2} % within 8/255",
            settings.estimator,
            100.0 * share
        );
        assert!(mae <= 0.01, "{:?}: MAE {mae}", settings.estimator);
        assert!(share >= 0.99, "{:?}: {share} within 8/255", settings.estimator);
    }
}

#[test]
fn every_mode_draws_and_settings_and_resize_change_the_view() {
    let Some(gpu) = gpu() else { return };
    let (scene, view, _) = builtin(DepthConvention::Standard);
    let mut viewer = Viewer::new(gpu, &scene, (W, H), Settings::pc(), 10.0).unwrap();
    let mut images = Vec::new();
    for mode in ViewMode::ALL {
        viewer.set_mode(mode);
        viewer.render(&view).unwrap();
        let rgba = viewer.read_view().unwrap();
        assert_eq!(rgba.len(), (4 * W * H) as usize);
        // Non-trivial: at least 16 distinct grey levels in the red channel.
        let mut seen = [false; 256];
        for p in rgba.chunks_exact(4) {
            seen[p[0] as usize] = true;
        }
        let levels = seen.iter().filter(|&&s| s).count();
        assert!(levels >= 16, "{}: {levels} levels", mode.name());
        images.push(rgba);
    }
    for i in 0..images.len() {
        for j in i + 1..images.len() {
            assert_ne!(
                images[i],
                images[j],
                "{} == {}",
                ViewMode::ALL[i].name(),
                ViewMode::ALL[j].name()
            );
        }
    }
    // A setting changed between frames, as the panel changes it, changes the visibility.
    viewer.set_mode(ViewMode::Visibility);
    viewer.render(&view).unwrap();
    let before = viewer.read_view().unwrap();
    viewer
        .set_settings(Settings {
            radius: 2.0,
            ..Settings::pc()
        })
        .unwrap();
    viewer.render(&view).unwrap();
    assert_ne!(
        viewer.read_view().unwrap(),
        before,
        "radius 2 looks like radius 1"
    );
    assert!(viewer
        .set_settings(Settings {
            samples: 0,
            ..Settings::pc()
        })
        .is_err());
    // Resizing rebuilds the targets; a view of the old size is refused.
    viewer.resize(320, 180).unwrap();
    assert!(viewer.render(&view).is_err());
    let (scene_camera, small) = (Scene::builtin().1, 320);
    let small_view = scene_camera.view(small, 180).unwrap();
    viewer.render(&small_view).unwrap();
    assert_eq!(viewer.read_view().unwrap().len(), 4 * 320 * 180);
}

#[test]
fn an_empty_scene_is_an_error() {
    let Some(gpu) = gpu() else { return };
    let err = Viewer::new(gpu, &Scene::new(), (W, H), Settings::pc(), 10.0).unwrap_err();
    assert_eq!(err.to_string(), "the scene has no triangles");
}

/// The viewer's visibility view against the CPU on ray-cast depth: MAE ≤ 0.01 and 99 % of the
/// pixels within 8/255 (the rasterised and ray-cast depths differ along silhouettes).
fn assert_close_to(rgba: &[u8], want: &[u8], what: &str) {
    let (mut sum, mut close) = (0u64, 0usize);
    for (i, &b) in want.iter().enumerate() {
        let d = (rgba[4 * i] as i32 - b as i32).unsigned_abs();
        sum += d as u64;
        close += (d <= 8) as usize;
    }
    let n = want.len();
    let mae = sum as f64 / n as f64 / 255.0;
    let share = close as f64 / n as f64;
    eprintln!("{what}: MAE {mae:.4}, {:.2} % within 8/255", 100.0 * share);
    assert!(mae <= 0.01, "{what}: MAE {mae}");
    assert!(share >= 0.99, "{what}: {share} within 8/255");
}

#[test]
fn temporal_accumulation_and_half_resolution_render_frames() {
    let Some(gpu) = gpu() else { return };
    let (scene, view, frame) = builtin(DepthConvention::Standard);
    let temporal = Settings {
        temporal: true,
        ..Settings::pc()
    };
    let mut viewer = Viewer::new(gpu, &scene, (W, H), temporal, 10.0).unwrap();
    viewer.set_mode(ViewMode::Visibility);
    // A still camera: each frame blends into the history, as the CPU's repeated compute.
    let image = DepthImage::new(&frame.depth, W as usize, H as usize, DepthFormat::Window).unwrap();
    let mut cpu = Sao::new(temporal).unwrap();
    let mut images = Vec::new();
    for i in 0..4 {
        viewer.render(&view).unwrap();
        cpu.compute(&image, &view.projection).unwrap();
        let rgba = viewer.read_view().unwrap();
        assert_close_to(&rgba, cpu.visibility_u8(), &format!("temporal frame {i}"));
        images.push(rgba);
    }
    assert_ne!(images[0], images[3], "the frames do not accumulate");
    // Half resolution switched on between frames, as the panel does: SaoPass's targets are
    // rebuilt and the shading pass reads the new ones.
    let half = Settings {
        half_resolution: true,
        ..temporal
    };
    viewer.set_settings(half).unwrap();
    cpu.set_settings(half).unwrap();
    for i in 0..3 {
        viewer.render(&view).unwrap();
        cpu.compute(&image, &view.projection).unwrap();
        assert_close_to(
            &viewer.read_view().unwrap(),
            cpu.visibility_u8(),
            &format!("half res frame {i}"),
        );
    }
    // A moving camera: the view matrix of each frame goes to encode_frame.
    for i in 1..=3 {
        let step = glam::DMat4::from_translation(glam::DVec3::new(0.02 * i as f64, 0.0, 0.03 * i as f64));
        let moved = View::new(step * view.view, view.projection, W, H).unwrap();
        viewer.render(&moved).unwrap();
    }
    // The raw view at half resolution fills the frame (scaled up), not its top-left quarter.
    viewer.set_mode(ViewMode::Raw);
    viewer.render(&view).unwrap();
    let raw = viewer.read_view().unwrap();
    let quarter = |x0: u32, y0: u32| {
        let mut seen = [false; 256];
        for y in y0..y0 + H / 2 {
            for x in x0..x0 + W / 2 {
                seen[raw[4 * (y * W + x) as usize] as usize] = true;
            }
        }
        seen.iter().filter(|&&s| s).count()
    };
    assert!(
        quarter(W / 2, H / 2) >= 16,
        "the raw view's bottom-right quarter is flat"
    );
}
