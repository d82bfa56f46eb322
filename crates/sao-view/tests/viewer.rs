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
