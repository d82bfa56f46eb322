//! Temporal stability on a camera path (issue 14): flicker and error against truth of SAO
//! with and without temporal accumulation, on the built-in scene.
//!
//! ```text
//! cargo run --release -p sao-scene --example temporal_path -- \
//!     [--size 640x360] [--frames 60] [--degrees 10] [--rays 128] [--truth-frames 0,20,40,59] \
//!     [--preset pc|accurate] [--half-res] [--floor F]
//! ```
//!
//! The camera orbits the built-in scene's target about the vertical axis by `--degrees` over
//! `--frames` frames. Flicker of frame t is the mean |v_t − v_{t−1}| over the pixels whose
//! surface point frame t−1 also saw (its z within 1 % at the four pixels around the point's
//! reprojection), v_{t−1} read bilinearly there; the row gives the mean over the path. The error against
//! ray-traced truth (MAE over the surface) is traced on the `--truth-frames`.

use glam::DVec3;
use sao::{Frame as SaoFrame, Sao, Settings};
use sao_scene::ground_truth::{self, TruthSettings};
use sao_scene::{render, Frame, Scene, Tracer, View};

type Res<T> = Result<T, Box<dyn std::error::Error>>;

struct Args {
    size: (u32, u32),
    frames: u32,
    degrees: f64,
    rays: u32,
    truth_frames: Vec<u32>,
    settings: Settings,
}

fn parse() -> Res<Args> {
    let mut a = Args {
        size: (640, 360),
        frames: 60,
        degrees: 10.0,
        rays: 128,
        truth_frames: vec![],
        settings: Settings::pc(),
    };
    let mut truth: Option<Vec<u32>> = None;
    let mut floor: Option<f32> = None;
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut value = || it.next().ok_or(format!("{flag} needs a value"));
        match flag.as_str() {
            "--size" => {
                let v = value()?;
                let (w, h) = v.split_once('x').ok_or("--size is WxH")?;
                a.size = (w.parse()?, h.parse()?);
            }
            "--frames" => a.frames = value()?.parse()?,
            "--degrees" => a.degrees = value()?.parse()?,
            "--rays" => a.rays = value()?.parse()?,
            "--truth-frames" => truth = Some(value()?.split(',').map(str::parse).collect::<Result<_, _>>()?),
            "--preset" => {
                a.settings = match value()?.as_str() {
                    "pc" => Settings::pc(),
                    "accurate" => Settings::accurate(),
                    other => return Err(format!("unknown preset {other:?}").into()),
                }
            }
            "--half-res" => a.settings.half_resolution = true,
            "--floor" => floor = Some(value()?.parse()?),
            other => return Err(format!("unknown flag {other:?}").into()),
        }
    }
    if let Some(f) = floor {
        a.settings.temporal_floor = f;
    }
    a.settings.validate()?;
    if a.frames < 2 {
        return Err("--frames must be >= 2".into());
    }
    a.truth_frames = truth.unwrap_or_else(|| {
        let n = a.frames - 1;
        vec![0, n / 3, 2 * n / 3, n]
    });
    Ok(a)
}

/// World position of pixel i of a frame (None for background).
fn world_point(view: &View, frame: &Frame, i: usize) -> Option<DVec3> {
    if !frame.is_surface(i) {
        return None;
    }
    let (w, _) = (view.width as usize, view.height as usize);
    let s = [(i % w) as f64 + 0.5, (i / w) as f64 + 0.5];
    let p = sao_scene::render::view_position(view, s, -(frame.linear_depth[i] as f64));
    Some(view.view.inverse().transform_point3(p))
}

/// Mean |v − v_prev| over the pixels of `frame` that `prev_frame` also saw, v_prev read
/// bilinearly at the point's reprojection (all four of its pixels must show the point's
/// surface: its z within 1 %).
fn flicker(
    view: &View,
    frame: &Frame,
    v: &[f32],
    prev_view: &View,
    prev_frame: &Frame,
    prev_v: &[f32],
) -> f64 {
    let (w, h) = (view.width as usize, view.height as usize);
    let (mut sum, mut n) = (0.0f64, 0usize);
    for (i, &vi) in v.iter().enumerate() {
        let Some(world) = world_point(view, frame, i) else {
            continue;
        };
        let p = prev_view.view.transform_point3(world);
        let (s, _) = prev_view.projection.project(p, w as u32, h as u32);
        let (fx, fy) = (s[0] - 0.5, s[1] - 0.5);
        let (x0, y0) = (fx.floor(), fy.floor());
        if !(x0 >= 0.0 && y0 >= 0.0 && x0 + 1.0 < w as f64 && y0 + 1.0 < h as f64) {
            continue;
        }
        let (ax, ay) = (fx - x0, fy - y0);
        let j = y0 as usize * w + x0 as usize;
        let taps = [
            (j, (1.0 - ax) * (1.0 - ay)),
            (j + 1, ax * (1.0 - ay)),
            (j + w, (1.0 - ax) * ay),
            (j + w + 1, ax * ay),
        ];
        let seen = taps.iter().all(|&(k, _)| {
            prev_frame.is_surface(k) && (-(prev_frame.linear_depth[k] as f64) - p.z).abs() <= 0.01 * p.z.abs()
        });
        if !seen {
            continue;
        }
        let previous: f64 = taps.iter().map(|&(k, a)| a * prev_v[k] as f64).sum();
        sum += (vi as f64 - previous).abs();
        n += 1;
    }
    sum / n.max(1) as f64
}

fn main() -> Res<()> {
    let a = parse()?;
    let (scene, camera) = Scene::builtin();
    let tracer = Tracer::new(&scene);
    let (w, h) = a.size;
    let mut single = Sao::new(a.settings)?;
    let mut temporal = Sao::new(Settings {
        temporal: true,
        ..a.settings
    })?;
    let truth_settings = TruthSettings {
        radius: a.settings.radius,
        rays: a.rays,
        stride: 2,
        ..TruthSettings::default()
    };
    let mut previous: Option<(View, Frame, Vec<f32>, Vec<f32>)> = None;
    let (mut flicker_single, mut flicker_temporal) = (0.0f64, 0.0f64);
    let mut maes: Vec<(u32, f64, f64)> = Vec::new();
    for t in 0..a.frames {
        let angle = a.degrees * t as f64 / (a.frames - 1) as f64;
        let view = camera.orbited(angle).view(w, h)?;
        let frame = render(&tracer, &view);
        let depth = frame.depth_image();
        let vs = single.compute(&depth, &view.projection)?.to_vec();
        let vt = temporal
            .compute_frame(&depth, &view.projection, &SaoFrame::new(view.view.as_mat4(), t))?
            .to_vec();
        if let Some((pv, pf, ps, pt)) = &previous {
            flicker_single += flicker(&view, &frame, &vs, pv, pf, ps);
            flicker_temporal += flicker(&view, &frame, &vt, pv, pf, pt);
        }
        if a.truth_frames.contains(&t) {
            let truth = ground_truth::obscurance(&tracer, &view, &truth_settings, None)?;
            let mae = |v: &[f32]| -> Res<f64> {
                let s = truth.sample_frame(v)?;
                let m = sao_scene::metrics::mae(&s, &truth.visibility, &truth.mask)?;
                Ok(m)
            };
            maes.push((t, mae(&vs)?, mae(&vt)?));
        }
        previous = Some((view, frame, vs, vt));
    }
    let n = (a.frames - 1) as f64;
    let (fs, ft) = (flicker_single / n, flicker_temporal / n);
    println!(
        "built-in scene, {w}x{h}, {} frames orbiting {}°, {} samples ({:?}), half resolution {}, temporal floor {}",
        a.frames, a.degrees, a.settings.samples, a.settings.estimator, a.settings.half_resolution, a.settings.temporal_floor
    );
    println!(
        "flicker: single frame {fs:.5}, temporal {ft:.5} ({:.2}x, {:.1}x less)",
        ft / fs,
        fs / ft
    );
    println!("| frame | MAE single | MAE temporal |");
    println!("| ---: | ---: | ---: |");
    for (t, s, tm) in &maes {
        println!("| {t} | {s:.4} | {tm:.4} |");
    }
    let mean = |f: fn(&(u32, f64, f64)) -> f64| maes.iter().map(f).sum::<f64>() / maes.len() as f64;
    println!("| mean | {:.4} | {:.4} |", mean(|m| m.1), mean(|m| m.2));
    Ok(())
}
