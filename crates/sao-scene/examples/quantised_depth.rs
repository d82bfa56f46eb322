//! Quantised stereo depth (issue 19): SAO on Middlebury 2014 disparity rounded as stereo
//! matchers deliver it, against SAO on the clean float disparity, today and after
//! `sao::quantisation::condition_depth`.
//!
//! ```text
//! SAO_DATA_DIR=../shared/data cargo run --release -p sao-scene --example quantised_depth
//! ```
//!
//! For each scene and rounding (¼ and 1 pixel): the step `detect_step` finds in the rounded
//! disparity, the MAE of the visibility against the clean input's (pc, r = 0.3 m, over the
//! measured pixels) without and with conditioning, and the conditioning's time beside the
//! frame's (best of 10).

use sao::quantisation::{condition_depth, detect_step, DepthStep};
use sao::{DepthFormat, DepthImage, Intrinsics, Projection, Sao, Settings};
use sao_scene::formats::{read, Limits};
use std::path::{Path, PathBuf};
use std::time::Instant;

type Res<T> = Result<T, Box<dyn std::error::Error>>;

/// (f, cx, cy, doffs, baseline in metres) from a Middlebury `calib.txt`.
fn calib(dir: &Path) -> Res<(f64, f64, f64, f64, f64)> {
    let text = std::fs::read_to_string(dir.join("calib.txt"))?;
    let value = |key: &str| -> Res<f64> {
        let line = text
            .lines()
            .find(|l| l.trim_start().starts_with(key))
            .ok_or(format!("calib.txt has no {key}"))?;
        Ok(line.split('=').nth(1).ok_or("no '='")?.trim().parse()?)
    };
    let cam0 = text.lines().next().ok_or("empty calib.txt")?;
    let inside = cam0
        .split('[')
        .nth(1)
        .and_then(|s| s.split(']').next())
        .ok_or("no cam0 matrix")?;
    let k: Vec<f64> = inside
        .split([' ', ';'])
        .filter(|s| !s.is_empty())
        .map(str::parse)
        .collect::<Result<_, _>>()?;
    Ok((k[0], k[2], k[5], value("doffs")?, value("baseline")? / 1000.0))
}

fn best_of_10(mut f: impl FnMut()) -> f64 {
    (0..10)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64() * 1e3
        })
        .fold(f64::INFINITY, f64::min)
}

fn main() -> Res<()> {
    let data =
        PathBuf::from(std::env::var("SAO_DATA_DIR").map_err(|_| "set SAO_DATA_DIR to the shared data")?);
    let settings = Settings {
        radius: 0.3,
        ..Settings::pc()
    };
    println!("| scene | rounding | step found | MAE today | MAE conditioned | condition ms | frame ms |");
    println!("|---|---|---:|---:|---:|---:|---:|");
    for scene in ["Adirondack", "Motorcycle"] {
        let dir = data.join("middlebury2014_Q").join(scene);
        let (f, cx, cy, doffs, baseline) = calib(&dir)?;
        let disparity = read(&dir.join("disp0GT.pfm"), &Limits::default())?;
        let (w, h) = (disparity.width, disparity.height);
        let intrinsics = Intrinsics {
            fx: f,
            fy: f,
            cx,
            cy,
            width: w as u32,
            height: h as u32,
        };
        let projection = Projection::from_intrinsics(&intrinsics, 0.1, f64::INFINITY, false)?;
        let depth_of = |d: f32| {
            if d.is_finite() && d > 0.0 {
                (baseline * f / (d as f64 + doffs)) as f32
            } else {
                0.0
            }
        };
        let mut sao = Sao::new(settings)?;
        let mut visibility = |z: &[f32]| -> Res<Vec<f32>> {
            Ok(sao
                .compute(&DepthImage::new(z, w, h, DepthFormat::Linear)?, &projection)?
                .to_vec())
        };
        let clean_z: Vec<f32> = disparity.data.iter().map(|&d| depth_of(d)).collect();
        let clean = visibility(&clean_z)?;
        let measured: Vec<usize> = (0..w * h).filter(|&i| clean_z[i] > 0.0).collect();
        let mae = |v: &[f32]| {
            measured
                .iter()
                .map(|&i| (v[i] - clean[i]).abs() as f64)
                .sum::<f64>()
                / measured.len() as f64
        };
        for rounding in [0.25f32, 1.0] {
            let rounded: Vec<f32> = disparity
                .data
                .iter()
                .map(|&d| {
                    if d.is_finite() {
                        (d / rounding).round() * rounding
                    } else {
                        d
                    }
                })
                .collect();
            let found = detect_step(&rounded).ok_or("no step found")?;
            let z: Vec<f32> = rounded.iter().map(|&d| depth_of(d)).collect();
            let today = visibility(&z)?;
            let step = DepthStep::Disparity {
                pixels: found,
                focal_baseline: (baseline * f) as f32,
            };
            let mut conditioned = vec![0.0f32; w * h];
            let condition_ms = best_of_10(|| condition_depth(&z, w, h, &step, &mut conditioned).unwrap());
            let now = visibility(&conditioned)?;
            let image = DepthImage::new(&z, w, h, DepthFormat::Linear)?;
            let mut frame = Sao::new(settings)?;
            let frame_ms = best_of_10(|| {
                frame.compute(&image, &projection).unwrap();
            });
            println!(
                "| {scene} | {rounding} px | {found} | {:.4} | {:.4} | {condition_ms:.2} | {frame_ms:.2} |",
                mae(&today),
                mae(&now)
            );
        }
    }
    Ok(())
}
