//! CPU frame times of several variants measured in turn, one frame of each per round, on the
//! built-in scene: a shared or busy machine slows every variant of a round alike, so the
//! per-round ratios hold where single runs of `sao bench` move by ±50 %
//! (docs/PERFORMANCE.md).
//!
//! ```text
//! cargo run --release -p sao-scene --example interleaved -- MODE [--size 1920x1080] [--rounds 60]
//! ```
//!
//! MODE is one of
//! - `isa`: every fast instruction set this CPU has, the best first (AVX-512, AVX2), r = 1 m;
//! - `radius`: r = 0.15, 1 and 4 m;
//! - `size`: 1280×720, 1920×1080 and 7680×4320 (per pixel; `--size` is ignored);
//! - `temporal`: plain, temporal accumulation with a still camera, and with a moving one
//!   (0.5° about the target from each frame to the next, as `sao bench --moving`); beside
//!   the ratios it prints what accumulation adds: (its pass + its blur V − the plain frame's
//!   blur V) / the plain frame.
//!
//! For each variant: the 10th percentile and the median of the frame total (per megapixel
//! for `size`), and the median over rounds of its total over the first variant's.

use sao::{DepthImage, Frame as SaoFrame, Isa, IsaKind, PassTimings, Sao, Settings};
use sao_scene::{render, Frame, Scene, Tracer, View};

type Res<T> = Result<T, Box<dyn std::error::Error>>;

/// One variant: its context, the frames it cycles through and how it is shown.
struct Variant {
    name: String,
    sao: Sao,
    /// Depth and view per pose; a variant with two poses moves between them.
    poses: Vec<(Frame, View)>,
    /// Give each frame its view matrix (temporal accumulation with a moving camera).
    moving: bool,
    /// Pixels per frame, for `size`'s per-pixel figures.
    pixels: f64,
    /// Each timed round's passes.
    timings: Vec<PassTimings>,
}

fn ms(d: std::time::Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// The 10th percentile and the median.
fn spread(v: &[f64]) -> (f64, f64) {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    (v[v.len() / 10], v[v.len() / 2])
}

fn main() -> Res<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mode = args.first().cloned().unwrap_or_default();
    let value = |flag: &str| args.iter().position(|a| a == flag).and_then(|i| args.get(i + 1));
    let rounds: usize = value("--rounds").map_or(Ok(60), |r| r.parse())?;
    if rounds == 0 {
        return Err("--rounds must be at least 1".into());
    }
    let (w, h) = match value("--size") {
        Some(s) => {
            let (w, h) = s.split_once('x').ok_or("--size wants WxH")?;
            (w.parse::<u32>()?, h.parse::<u32>()?)
        }
        None => (1920, 1080),
    };
    let (scene, camera) = Scene::builtin();
    let tracer = Tracer::new(&scene);
    let pose = |w: u32, h: u32, degrees: f64| -> Res<(Frame, View)> {
        let view = camera.orbited(degrees).view(w, h)?;
        Ok((render(&tracer, &view), view))
    };
    let variant = |name: String, settings: Settings, poses: Vec<(Frame, View)>| -> Res<Variant> {
        let pixels = (poses[0].1.width * poses[0].1.height) as f64;
        Ok(Variant {
            name,
            sao: Sao::new(settings)?,
            poses,
            moving: false,
            pixels,
            timings: vec![],
        })
    };
    let pc = Settings::pc();
    let mut variants = Vec::new();
    match mode.as_str() {
        "isa" => {
            let still = pose(w, h, 0.0)?;
            // The best first, so that the ratios are the others' over it.
            let fast = Isa::available()
                .into_iter()
                .filter(|i| !matches!(i.kind(), IsaKind::Reference | IsaKind::Portable));
            for isa in fast.rev() {
                let mut v = variant(isa.name().to_string(), pc, vec![still.clone()])?;
                v.sao.set_isa(isa);
                variants.push(v);
            }
        }
        "radius" => {
            let still = pose(w, h, 0.0)?;
            for r in [0.15, 1.0, 4.0] {
                let s = Settings { radius: r, ..pc };
                variants.push(variant(format!("r = {r} m"), s, vec![still.clone()])?);
            }
        }
        "size" => {
            for (w, h) in [(1280, 720), (1920, 1080), (7680, 4320)] {
                variants.push(variant(format!("{w}x{h}"), pc, vec![pose(w, h, 0.0)?])?);
            }
        }
        "temporal" => {
            let still = pose(w, h, 0.0)?;
            let temporal = Settings { temporal: true, ..pc };
            variants.push(variant("plain".into(), pc, vec![still.clone()])?);
            variants.push(variant("temporal, still".into(), temporal, vec![still.clone()])?);
            let mut moving = variant("temporal, moving".into(), temporal, vec![still, pose(w, h, 0.5)?])?;
            moving.moving = true;
            variants.push(moving);
        }
        _ => return Err("MODE must be isa, radius, size or temporal".into()),
    }
    if variants.is_empty() {
        return Err("this CPU has no SIMD instruction set to compare (AVX2 or AVX-512)".into());
    }
    // One warm-up frame each, then the rounds.
    for round in 0..=rounds {
        for v in &mut variants {
            let (frame, view) = &v.poses[round % v.poses.len()];
            let depth: DepthImage<'_> = frame.depth_image();
            if v.moving {
                let f = SaoFrame::new(view.view.as_mat4(), round as u32);
                v.sao.compute_frame(&depth, &view.projection, &f)?;
            } else {
                v.sao.compute(&depth, &view.projection)?;
            }
            if round > 0 {
                v.timings.push(v.sao.timings());
            }
        }
    }
    let per_mpx = mode == "size";
    let unit = if per_mpx { "ms/Mpx" } else { "ms" };
    // Each round's total, per megapixel for `size`; the ratios are of these, round by round.
    let totals = |v: &Variant| -> Vec<f64> {
        let scale = if per_mpx { 1e6 / v.pixels } else { 1.0 };
        v.timings.iter().map(|t| ms(t.total()) * scale).collect()
    };
    let first = totals(&variants[0]);
    println!("{rounds} rounds, {} threads", rayon::current_num_threads());
    for v in &variants {
        let scaled = totals(v);
        let (p10, median) = spread(&scaled);
        let ratios: Vec<f64> = scaled.iter().zip(&first).map(|(t, f)| t / f).collect();
        print!(
            "{:<18} total p10 {p10:7.3} {unit}, median {median:7.3} {unit}; / {}: median {:.3}",
            v.name,
            variants[0].name,
            spread(&ratios).1
        );
        if mode == "temporal" && !std::ptr::eq(v, &variants[0]) {
            let adds: Vec<f64> = v
                .timings
                .iter()
                .zip(&variants[0].timings)
                .map(|(t, p)| (ms(t.temporal) + ms(t.blur_v) - ms(p.blur_v)) / ms(p.total()))
                .collect();
            let (pass_p10, pass) = spread(&v.timings.iter().map(|t| ms(t.temporal)).collect::<Vec<_>>());
            let (a10, a) = spread(&adds);
            print!("; its pass p10 {pass_p10:.3} ms, median {pass:.3} ms; adds p10 {a10:.3}, median {a:.3}");
        }
        println!();
    }
    Ok(())
}
