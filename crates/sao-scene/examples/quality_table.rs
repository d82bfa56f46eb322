//! The table of docs/QUALITY.md: SAO at 1920×1080 against 256-ray truth on the stride-4
//! grid (480×270) for Sponza (atrium), the van Gogh room and the built-in scene.
//!
//! `SAO_DATA_DIR=… cargo run --release -p sao-scene --example quality_table [-- width height]`

use sao::{Falloff, Settings};
use sao_scene::ground_truth::{self, TruthSettings};
use sao_scene::shared::{self, SharedScene};
use sao_scene::{quality, render, Camera, Scene, Tracer};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let width: u32 = args.get(1).map(|s| s.parse()).transpose()?.unwrap_or(1920);
    let height: u32 = args.get(2).map(|s| s.parse()).transpose()?.unwrap_or(1080);
    let mut scenes: Vec<(String, Scene, Camera, f32)> = Vec::new();
    if let Some(dir) = shared::data_dir() {
        for s in [SharedScene::CrytekSponza, SharedScene::VanGoghRoom] {
            let label = if s == SharedScene::CrytekSponza {
                "Sponza (atrium)"
            } else {
                "van Gogh room"
            };
            scenes.push((
                label.into(),
                s.load(&dir)?,
                s.camera().ok_or("camera")?,
                s.suggested_radius(),
            ));
        }
    } else {
        eprintln!("skipped the shared scenes: SAO_DATA_DIR is unset");
    }
    let (scene, camera) = Scene::builtin();
    scenes.push(("built-in".into(), scene, camera, 1.0));

    println!("| scene | r (m) | SAO settings | MAE | RMSE | bias | SSIM | fit k | MAE after fit | MAE vs C-weighted truth |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for (label, scene, camera, radius) in &scenes {
        let tracer = Tracer::new(scene);
        let view = camera.view(width, height)?;
        let frame = render(&tracer, &view);
        let truth_settings = TruthSettings {
            radius: *radius,
            stride: 4,
            ..TruthSettings::default()
        };
        let t = std::time::Instant::now();
        let truth = ground_truth::obscurance(&tracer, &view, &truth_settings, None)?;
        eprintln!(
            "{label}: truth {}x{} in {:.1} s",
            truth.width,
            truth.height,
            t.elapsed().as_secs_f64()
        );
        let base = Settings {
            radius: *radius,
            ..Settings::pc()
        };
        let configs: Vec<(String, Settings)> = vec![
            ("pc() (11 taps, B, blur)".into(), base),
            (
                "90 taps, B, no blur".into(),
                Settings {
                    samples: 90,
                    blur_radius: 0,
                    ..base
                },
            ),
        ]
        .into_iter()
        .chain(
            Falloff::ALL
                .iter()
                .map(|&f| (format!("pc(), falloff {f:?}"), Settings { falloff: f, ..base })),
        )
        .collect();
        for (name, settings) in configs {
            let sao = quality::run_sao(&frame, &view, &settings)?;
            let c = quality::compare(&sao, &truth)?;
            let m = c.metrics;
            println!(
                "| {label} | {radius} | {name} | {:.4} | {:.4} | {:+.4} | {:.3} | {:.2} | {:.4} | {:.4} |",
                m.mae, m.rmse, m.bias, m.ssim, c.fit.scale, c.fit.fitted.mae, c.weighted_metrics.mae
            );
        }
    }
    Ok(())
}
