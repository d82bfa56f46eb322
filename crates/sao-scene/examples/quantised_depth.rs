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
//! measured pixels) without and with conditioning, and the conditioning's time inside a context
//! beside the frame's without it (medians of 21 interleaved pairs, and of their ratios).

use sao::quantisation::condition_depth;
use sao::{DepthFormat, DepthImage, Sao, Settings};
use sao_scene::depth_input::{CameraSpec, StepChoice};
use sao_scene::formats::{read, Limits};
use std::path::PathBuf;
use std::time::Instant;

type Res<T> = Result<T, Box<dyn std::error::Error>>;

/// The medians of the pairs' first and second times and of their ratios.
fn medians(pairs: &[(f64, f64)]) -> (f64, f64, f64) {
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    (
        median(pairs.iter().map(|p| p.0).collect()),
        median(pairs.iter().map(|p| p.1).collect()),
        median(pairs.iter().map(|p| p.0 / p.1).collect()),
    )
}

fn main() -> Res<()> {
    let data =
        PathBuf::from(std::env::var("SAO_DATA_DIR").map_err(|_| "set SAO_DATA_DIR to the shared data")?);
    let settings = Settings {
        radius: 0.3,
        ..Settings::pc()
    };
    println!(
        "| scene | rounding | step found | MAE today | MAE conditioned | condition ms | frame ms | ratio |"
    );
    println!("|---|---|---:|---:|---:|---:|---:|---:|");
    for scene in ["Adirondack", "Motorcycle"] {
        let dir = data.join("middlebury2014_Q").join(scene);
        let disparity = read(&dir.join("disp0GT.pfm"), &Limits::default())?;
        let (w, h) = (disparity.width, disparity.height);
        let camera =
            CameraSpec::from_calib(&std::fs::read_to_string(dir.join("calib.txt"))?)?.resolve(w, h)?;
        let projection = camera.projection;
        let mut sao = Sao::new(settings)?;
        let mut visibility = |z: &[f32]| -> Res<Vec<f32>> {
            Ok(sao
                .compute(&DepthImage::new(z, w, h, DepthFormat::Linear)?, &projection)?
                .to_vec())
        };
        let clean_z = camera.convert(&disparity.data, w, None)?;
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
            let step = camera.step(StepChoice::Auto, &rounded)?.ok_or("no step found")?;
            let found = step.raw;
            let z = camera.convert(&rounded, w, None)?;
            let today = visibility(&z)?;
            let mut conditioned = vec![0.0f32; w * h];
            condition_depth(&z, w, h, &step.step, &mut conditioned)?;
            let now = visibility(&conditioned)?;
            let image = DepthImage::new(&z, w, h, DepthFormat::Linear)?;
            // Timed as a frame runs it: inside a context that keeps its images, each
            // conditioning beside a frame without it in the same moments (this machine's load
            // moves from second to second), the medians of 21 pairs and of their ratios.
            let mut stepped = Sao::new(Settings {
                depth_step: step.step,
                ..settings
            })?;
            let mut frame = Sao::new(settings)?;
            let mut pairs = Vec::new();
            for _ in 0..21 {
                stepped.compute(&image, &projection)?;
                let condition = stepped.timings().condition.as_secs_f64() * 1e3;
                let t = Instant::now();
                frame.compute(&image, &projection)?;
                pairs.push((condition, t.elapsed().as_secs_f64() * 1e3));
            }
            let (condition_ms, frame_ms, ratio) = medians(&pairs);
            println!(
                "| {scene} | {rounding} px | {found} | {:.4} | {:.4} | {condition_ms:.2} | {frame_ms:.2} | {ratio:.3} |",
                mae(&today),
                mae(&now)
            );
        }
    }
    Ok(())
}
