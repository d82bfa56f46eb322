//! The `accurate` preset's fitting tool (issue 12): scores variants of
//! [`Settings::accurate`] against ray-traced truth, and optionally searches them, on a
//! training split of scenes; held-out scenes are only reported.
//!
//! ```text
//! SAO_DATA_DIR=… cargo run --release -p sao-scene --example fit_accurate -- \
//!     [--scenes builtin,sponza,van-gogh,cornell,bunny] [--train builtin,sponza] \
//!     [--size 960x540] [--rays 256] [--stride 4] [--search] [--maps DIR] [VARIANT …]
//! ```
//!
//! A VARIANT is `key=value` pairs joined by commas, applied to `Settings::accurate()`:
//! `slices`, `samples`, `hf` (horizon falloff start), `reach` (horizon reach), `i`
//! (intensity), `k` (SAO radius = k·r against the truth at r), `b` (bias, metres, scaled by
//! r), `blur`, `stride` (blur stride), `sharp`, `quad` (0 turns the quad filter off); `pc` alone is
//! `Settings::pc()`. Each prints one row per scene: MAE, its ratio to pc()'s, bias, near-edge
//! MAE. `--search` runs a pattern search over `hf`, `i` and `reach` from the first variant,
//! minimising the training scenes' mean MAE plus the largest |bias|, and prints the result.
//! `--maps DIR` writes `fit-SCENE.png` for the first variant: truth and SAO above their
//! signed error.

use std::time::Instant;

use sao::{Sao, Settings};
use sao_scene::ground_truth::{self, GroundTruth, TruthSettings};
use sao_scene::shared::{self, SharedScene};
use sao_scene::{quality, render, Camera, Frame, Scene, Tracer, View};

type Res<T> = Result<T, Box<dyn std::error::Error>>;

/// One scene, rendered and traced once.
struct Case {
    name: String,
    train: bool,
    radius: f32,
    view: View,
    frame: Frame,
    truth: GroundTruth,
    near_edge: Vec<bool>,
    pc_mae: f64,
    sao: Sao,
}

/// MAE, bias and near-edge MAE of `v` (at the truth's pixels) against the truth.
#[derive(Clone, Copy, Default)]
struct Score {
    mae: f64,
    bias: f64,
    edge: f64,
}

impl Case {
    fn load(name: &str, train: bool, (w, h): (u32, u32), rays: u32, stride: u32) -> Res<Case> {
        let (scene, camera, radius): (Scene, Camera, f32) = if name == "builtin" {
            let (s, c) = Scene::builtin();
            (s, c, 1.0)
        } else {
            let s = SharedScene::ALL
                .into_iter()
                .find(|s| s.name() == name)
                .ok_or_else(|| format!("unknown scene {name:?}"))?;
            let dir = shared::data_dir().ok_or("SAO_DATA_DIR is unset")?;
            (
                s.load(&dir)?,
                s.camera().ok_or("no camera")?,
                s.suggested_radius(),
            )
        };
        let tracer = Tracer::new(&scene);
        // The Cornell box's camera frames a square image.
        let width = if name == "cornell" { h } else { w };
        let view = camera.view(width, h)?;
        let frame = render(&tracer, &view);
        let ts = TruthSettings {
            radius,
            rays,
            stride,
            ..TruthSettings::default()
        };
        let t0 = Instant::now();
        let truth = ground_truth::obscurance(&tracer, &view, &ts, None)?;
        eprintln!("{name}: truth in {:.1} s", t0.elapsed().as_secs_f64());
        let near = quality::near_depth_edges(&frame.linear_depth, frame.width, frame.height)?;
        let near_edge = truth.sample_frame(&near)?;
        let mut case = Case {
            name: name.to_string(),
            train,
            radius,
            view,
            frame,
            truth,
            near_edge,
            pc_mae: 0.0,
            sao: Sao::new(Settings::pc())?,
        };
        case.pc_mae = case.score(&Variant::pc())?.mae;
        Ok(case)
    }

    /// The variant's visibility at the truth's pixels.
    fn run(&mut self, v: &Variant) -> Res<Vec<f32>> {
        self.sao.set_settings(v.settings(self.radius))?;
        let out = self
            .sao
            .compute(&self.frame.depth_image(), &self.view.projection)?;
        Ok(self.truth.sample_frame(out)?)
    }

    /// A PNG of the truth (left) and the variant (right) above the variant's signed error
    /// (red: too dark, blue: too bright, full scale ±0.25).
    fn write_map(&mut self, dir: &std::path::Path, v: &Variant) -> Res<()> {
        let s = self.run(v)?;
        let t = &self.truth;
        let (w, h) = (t.width as usize, t.height as usize);
        let mut img = image::RgbImage::new(2 * w as u32, 2 * h as u32);
        for y in 0..h {
            for x in 0..w {
                let i = y * w + x;
                let grey = |v: f32| {
                    let g = (v.clamp(0.0, 1.0) * 255.0).round() as u8;
                    image::Rgb([g, g, g])
                };
                let e = ((s[i] - t.visibility[i]) / 0.25).clamp(-1.0, 1.0);
                let a = (e.abs() * 255.0).round() as u8;
                let err = if !t.mask[i] {
                    image::Rgb([60, 70, 90])
                } else if e < 0.0 {
                    image::Rgb([a, 0, 0])
                } else {
                    image::Rgb([0, a / 3, a])
                };
                let (x, y) = (x as u32, y as u32);
                img.put_pixel(x, y, grey(t.visibility[i]));
                img.put_pixel(x + w as u32, y, grey(s[i]));
                img.put_pixel(x, y + h as u32, err);
                img.put_pixel(x + w as u32, y + h as u32, err);
            }
        }
        img.save(dir.join(format!("fit-{}.png", self.name)))?;
        Ok(())
    }

    fn score(&mut self, v: &Variant) -> Res<Score> {
        let s = self.run(v)?;
        let t = &self.truth.visibility;
        let (mut abs, mut sgn, mut n) = (0.0f64, 0.0f64, 0usize);
        let (mut edge, mut ne) = (0.0f64, 0usize);
        for i in 0..t.len() {
            if !self.truth.mask[i] {
                continue;
            }
            let e = (s[i] - t[i]) as f64;
            abs += e.abs();
            sgn += e;
            n += 1;
            if self.near_edge[i] {
                edge += e.abs();
                ne += 1;
            }
        }
        Ok(Score {
            mae: abs / n as f64,
            bias: sgn / n as f64,
            edge: edge / ne.max(1) as f64,
        })
    }
}

/// A variant of the accurate preset (or pc()).
#[derive(Clone, Debug)]
struct Variant {
    pc: bool,
    base: Settings,
    k: f32,
}

impl Variant {
    fn pc() -> Variant {
        Variant {
            pc: true,
            base: Settings::pc(),
            k: 1.0,
        }
    }

    fn parse(spec: &str) -> Res<Variant> {
        if spec == "pc" {
            return Ok(Variant::pc());
        }
        let mut v = Variant {
            pc: false,
            base: Settings::accurate(),
            k: 1.0,
        };
        for kv in spec.split(',').filter(|s| !s.is_empty()) {
            let (key, value) = kv
                .split_once('=')
                .ok_or_else(|| format!("{kv:?}: want key=value"))?;
            let f: f32 = value.parse()?;
            let s = &mut v.base;
            match key {
                "slices" => s.slices = f as u32,
                "samples" => s.samples = f as u32,
                "hf" => s.horizon_falloff = f,
                "i" => s.intensity = f,
                "k" => v.k = f,
                "reach" => s.horizon_reach = f,
                "blur" => s.blur_radius = f as u32,
                "stride" => s.blur_stride = f as u32,
                "sharp" => s.sharpness = f,
                "b" => s.bias = f,
                "quad" => s.quad_filter = f != 0.0,
                _ => return Err(format!("unknown key {key:?}").into()),
            }
        }
        Ok(v)
    }

    /// The settings for a scene whose truth radius is `r`.
    fn settings(&self, r: f32) -> Settings {
        let mut s = self.base;
        s.radius = self.k * r;
        if self.pc {
            s.radius = r;
        }
        s.key_far_z = -300.0 * r;
        if !self.pc {
            s.bias *= r;
        }
        s
    }

    fn describe(&self) -> String {
        if self.pc {
            return "pc".into();
        }
        let s = &self.base;
        format!(
            "slices={},samples={},hf={:.3},reach={:.3},i={:.3},k={:.3},b={},blur={},stride={},sharp={}",
            s.slices,
            s.samples,
            s.horizon_falloff,
            s.horizon_reach,
            s.intensity,
            self.k,
            s.bias,
            s.blur_radius,
            s.blur_stride,
            s.sharpness
        )
    }
}

fn report(cases: &mut [Case], v: &Variant) -> Res<f64> {
    println!("{}", v.describe());
    let mut objective = (0.0f64, 0.0f64, 0usize);
    for c in cases.iter_mut() {
        let s = c.score(v)?;
        println!(
            "  {:10} {} MAE {:.4} ({:.2}x pc {:.4})  bias {:+.4}  edge {:.4}",
            c.name,
            if c.train { "train" } else { "held " },
            s.mae,
            s.mae / c.pc_mae,
            c.pc_mae,
            s.bias,
            s.edge
        );
        if c.train {
            objective.0 += s.mae;
            objective.1 = objective.1.max(s.bias.abs());
            objective.2 += 1;
        }
    }
    Ok(objective.0 / objective.2.max(1) as f64 + objective.1)
}

fn train_objective(cases: &mut [Case], v: &Variant) -> Res<f64> {
    let (mut sum, mut worst, mut n) = (0.0f64, 0.0f64, 0usize);
    for c in cases.iter_mut().filter(|c| c.train) {
        let s = c.score(v)?;
        sum += s.mae;
        worst = worst.max(s.bias.abs());
        n += 1;
    }
    Ok(sum / n.max(1) as f64 + worst)
}

fn search(cases: &mut [Case], start: Variant) -> Res<Variant> {
    let mut best = start;
    let mut best_score = train_objective(cases, &best)?;
    let mut steps = [0.1f32, 0.1, 0.1, 0.5];
    for _ in 0..40 {
        let mut improved = false;
        for (axis, step) in steps.iter_mut().enumerate() {
            for dir in [1.0f32, -1.0] {
                let mut cand = best.clone();
                match axis {
                    0 => {
                        cand.base.horizon_falloff = (cand.base.horizon_falloff + dir * *step).clamp(0.0, 0.95)
                    }
                    1 => cand.base.intensity = (cand.base.intensity + dir * *step).max(0.0),
                    2 => cand.base.horizon_reach = (cand.base.horizon_reach + dir * *step).max(1.0),
                    _ => cand.base.bias *= (1.0 + *step).powf(dir),
                }
                let score = train_objective(cases, &cand)?;
                if score < best_score {
                    eprintln!("  {:.5} {}", score, cand.describe());
                    best_score = score;
                    best = cand;
                    improved = true;
                }
            }
        }
        if !improved {
            for s in steps.iter_mut() {
                *s *= 0.5;
            }
            if steps[0] < 0.01 {
                break;
            }
        }
    }
    Ok(best)
}

fn main() -> Res<()> {
    let mut scenes = "builtin,sponza,van-gogh,cornell,bunny".to_string();
    let mut train = "builtin,sponza".to_string();
    let (mut size, mut rays, mut stride, mut do_search) = ((960u32, 540u32), 256u32, 4u32, false);
    let mut variants = Vec::new();
    let mut maps = None;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = || args.next().ok_or_else(|| format!("{a} needs a value"));
        match a.as_str() {
            "--scenes" => scenes = value()?,
            "--train" => train = value()?,
            "--size" => {
                let v = value()?;
                let (w, h) = v.split_once('x').ok_or("--size WxH")?;
                size = (w.parse()?, h.parse()?);
            }
            "--rays" => rays = value()?.parse()?,
            "--stride" => stride = value()?.parse()?,
            "--search" => do_search = true,
            "--maps" => maps = Some(std::path::PathBuf::from(value()?)),
            _ => variants.push(Variant::parse(&a)?),
        }
    }
    if variants.is_empty() {
        variants.push(Variant::parse("")?);
    }
    let train: Vec<&str> = train.split(',').collect();
    let mut cases = Vec::new();
    for name in scenes.split(',') {
        cases.push(Case::load(name, train.contains(&name), size, rays, stride)?);
    }
    if let Some(dir) = &maps {
        for c in cases.iter_mut() {
            c.write_map(dir, &variants[0])?;
        }
    }
    if do_search {
        let best = search(&mut cases, variants[0].clone())?;
        report(&mut cases, &best)?;
        return Ok(());
    }
    for v in &variants {
        report(&mut cases, v)?;
    }
    Ok(())
}
