//! Quantised depth on scenes the conditioning was not tuned on (issue 19): each scene's
//! exact linear depth, ray-cast, turned into the disparity of a virtual stereo pair, rounded
//! to ¼ and 1 pixel as a matcher would, and back to depth. The same measure as
//! `quantised_depth` (which uses the Middlebury scenes the radius and range were chosen on):
//! SAO's MAE against SAO on the exact depth, over the surface pixels, without and with
//! `sao::quantisation::condition_depth` (the step as `detect_step` finds it in the rounded
//! disparity).
//!
//! ```text
//! SAO_DATA_DIR=../shared/data cargo run --release -p sao-scene --example synthetic_stereo [-- --size 718x496 --disparity 40]
//! ```
//!
//! The virtual baseline puts the median surface pixel at `--disparity` pixels (default 40,
//! about Middlebury 2014's quarter-size scenes); the radius is each scene's
//! `suggested_radius` (the built-in scene's: 1 m).

use sao::quantisation::{condition_depth, detect_step, DepthStep};
use sao::{DepthFormat, DepthImage, Sao, Settings};
use sao_scene::shared::{data_dir, SharedScene};
use sao_scene::{render, Camera, Scene, Tracer};

type Res<T> = Result<T, Box<dyn std::error::Error>>;

fn main() -> Res<()> {
    let (mut size, mut median_disparity) = ((718u32, 496u32), 40.0f64);
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut value = || it.next().ok_or(format!("{flag} needs a value"));
        match flag.as_str() {
            "--size" => {
                let v = value()?;
                let (w, h) = v.split_once('x').ok_or("--size is WxH")?;
                size = (w.parse()?, h.parse()?);
            }
            "--disparity" => median_disparity = value()?.parse()?,
            other => return Err(format!("unknown flag {other:?}").into()),
        }
    }
    let mut scenes: Vec<(&str, Scene, Camera, f32)> = Vec::new();
    let (scene, camera) = Scene::builtin();
    scenes.push(("builtin", scene, camera, 1.0));
    match data_dir() {
        Some(dir) => {
            for s in SharedScene::ALL {
                if let Some(camera) = s.camera() {
                    scenes.push((s.name(), s.load(&dir)?, camera, s.suggested_radius()));
                }
            }
        }
        None => eprintln!("SAO_DATA_DIR is unset: the built-in scene only"),
    }
    let (w, h) = (size.0 as usize, size.1 as usize);
    println!("| scene | rounding | step found | MAE today | MAE conditioned |");
    println!("|---|---|---:|---:|---:|");
    for (name, scene, camera, radius) in &scenes {
        let view = camera.view(size.0, size.1)?;
        let frame = render(&Tracer::new(scene), &view);
        let clean = &frame.linear_depth;
        let surface: Vec<usize> = (0..w * h).filter(|&i| clean[i] > 0.0).collect();
        let mut zs: Vec<f32> = surface.iter().map(|&i| clean[i]).collect();
        zs.sort_by(f32::total_cmp);
        let focal = view.projection.proj_scale(size.1);
        // d = f·B / z: the baseline that puts the median surface at the chosen disparity.
        let focal_baseline = (median_disparity * zs[zs.len() / 2] as f64) as f32;
        let settings = Settings {
            radius: *radius,
            ..Settings::pc()
        };
        let mut sao = Sao::new(settings)?;
        let mut visibility = |z: &[f32]| -> Res<Vec<f32>> {
            Ok(sao
                .compute(&DepthImage::new(z, w, h, DepthFormat::Linear)?, &view.projection)?
                .to_vec())
        };
        let reference = visibility(clean)?;
        let mae = |v: &[f32]| {
            surface
                .iter()
                .map(|&i| (v[i] - reference[i]).abs() as f64)
                .sum::<f64>()
                / surface.len() as f64
        };
        for rounding in [0.25f32, 1.0] {
            let disparity: Vec<f32> = clean
                .iter()
                .map(|&z| {
                    if z > 0.0 {
                        (focal_baseline / z / rounding).round() * rounding
                    } else {
                        0.0
                    }
                })
                .collect();
            let measured: Vec<f32> = disparity.iter().copied().filter(|&d| d > 0.0).collect();
            let found = detect_step(&measured);
            // A disparity rounded to 0 is no measurement (infinitely far).
            let z: Vec<f32> = disparity
                .iter()
                .map(|&d| if d > 0.0 { focal_baseline / d } else { 0.0 })
                .collect();
            let today = visibility(&z)?;
            let step = found.map_or(DepthStep::None, |pixels| DepthStep::Disparity {
                pixels,
                focal_baseline,
            });
            let mut conditioned = vec![0.0f32; w * h];
            condition_depth(&z, w, h, &step, &mut conditioned)?;
            let now = visibility(&conditioned)?;
            println!(
                "| {name} | {rounding} px | {} | {:.4} | {:.4} |",
                found.map_or("none".to_string(), |s| s.to_string()),
                mae(&today),
                mae(&now)
            );
        }
        eprintln!("{name}: f = {focal:.1} px, f·B = {focal_baseline:.2} px·m");
    }
    Ok(())
}
