//! Calibration study (groundwork for issue 12, an `accurate` preset): fits SAO's existing
//! knobs to ray-traced truth on a training split and reports them on held-out scenes.
//!
//! For each scene it ray-casts depth at 1920×1080 (the Cornell box's camera is square:
//! 1080×1080) and traces the truth once (stride 4, 256 rays, radius r = the scene's suggested
//! radius, built-in 1 m), as `quality_table` does. Then, per falloff A–D, it fits in stages
//! (intensity; + bias; + radius multiplier k, SAO radius k·r against the truth at r; + a power
//! p applied post hoc to the final visibility, v^p) by a coarse grid sweep then a pattern
//! search, minimising the mean MAE over the training scenes only. 11 taps with pc()'s blur.
//! Kept: the best overall and, where that is A or B, the best of C and D (the falloffs that
//! scale exactly, see `--rule`); each is refined again at the other tap counts (16). Held-out
//! scenes are only reported, never searched on.
//!
//! ```text
//! SAO_DATA_DIR=… cargo run --release -p sao-scene --example calibrate -- \
//!     [--train builtin,sponza] [--held-out van-gogh,cornell,bunny] [--size 1920x1080]
//!     [--rays 256] [--stride 4] [--samples 11,16] [--rule scaled|raw] [--maps DIR]
//! ```
//!
//! Scene names: `builtin`, `sponza`, `van-gogh`, `cornell`, `bunny` (Suzanne has no camera).
//! `--rule scaled` (default) states every fitted constant for r = 1 and scales it with the
//! scene by dimensional analysis: bias β·r, key_far_z −300·r, and intensity I/r (falloffs A,
//! C, D, whose tap term grows like a length) or I·r (B, like an inverse length; A and B only
//! up to their fixed ε = 0.01 m²). `raw` takes the constants literally in every scene, as a
//! fixed preset would. Either way SAO runs at k·r. `--maps DIR` writes, per scene, a
//! PNG: top row the truth, pc() and each fitted 11-tap variant; bottom row their signed
//! errors (red: SAO too dark, blue: too bright; full scale 0.5). The Markdown report goes to
//! stdout, progress to stderr.

use std::collections::HashMap;
use std::path::PathBuf;
use std::time::Instant;

use sao::{Falloff, Sao, Settings};
use sao_scene::ground_truth::{self, GroundTruth, TruthSettings};
use sao_scene::metrics::{self, Metrics};
use sao_scene::shared::{self, SharedScene};
use sao_scene::{quality, render, Camera, Frame, Scene, Tracer, View};

type Res<T> = Result<T, Box<dyn std::error::Error>>;

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Source {
    Builtin,
    Shared(SharedScene),
}

impl Source {
    const ALL: [Source; 5] = [
        Source::Builtin,
        Source::Shared(SharedScene::CrytekSponza),
        Source::Shared(SharedScene::VanGoghRoom),
        Source::Shared(SharedScene::CornellBox),
        Source::Shared(SharedScene::StanfordBunny),
    ];

    fn name(self) -> &'static str {
        match self {
            Source::Builtin => "builtin",
            Source::Shared(s) => s.name(),
        }
    }

    fn label(self) -> &'static str {
        match self {
            Source::Builtin => "built-in",
            Source::Shared(SharedScene::CrytekSponza) => "Sponza (atrium)",
            Source::Shared(SharedScene::VanGoghRoom) => "van Gogh room",
            Source::Shared(SharedScene::CornellBox) => "Cornell box",
            Source::Shared(SharedScene::StanfordBunny) => "Stanford bunny",
            Source::Shared(SharedScene::Suzanne) => "Suzanne",
        }
    }

    fn parse(name: &str) -> Res<Source> {
        Source::ALL.into_iter().find(|s| s.name() == name).ok_or_else(|| {
            format!("unknown scene {name:?} (builtin, sponza, van-gogh, cornell, bunny)").into()
        })
    }

    fn radius(self) -> f32 {
        match self {
            Source::Builtin => 1.0,
            Source::Shared(s) => s.suggested_radius(),
        }
    }

    fn load(self) -> Res<(Scene, Camera)> {
        match self {
            Source::Builtin => Ok(Scene::builtin()),
            Source::Shared(s) => {
                let dir = shared::data_dir().ok_or("SAO_DATA_DIR is unset")?;
                Ok((s.load(&dir)?, s.camera().ok_or("no camera")?))
            }
        }
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Rule {
    Scaled,
    Raw,
}

impl Rule {
    fn other(self) -> Rule {
        match self {
            Rule::Scaled => Rule::Raw,
            Rule::Raw => Rule::Scaled,
        }
    }

    fn name(self) -> &'static str {
        match self {
            Rule::Scaled => "scaled",
            Rule::Raw => "raw",
        }
    }
}

/// How a falloff's tap term scales with the scene (ε neglected): A, C, D like a length
/// (v·n), B like its inverse ((v·n)/(v·v) with the r⁻⁶ weight dimensionless).
fn intensity_for(f: Falloff, i: f32, r: f32) -> f32 {
    match f {
        Falloff::B => i * r,
        _ => i / r,
    }
}

/// One scene, rendered and traced once, with its own SAO context.
struct Case {
    source: Source,
    train: bool,
    radius: f32,
    view: View,
    frame: Frame,
    truth: GroundTruth,
    /// Masked truth pixels, the only ones any metric reads.
    idx: Vec<u32>,
    /// Per truth pixel: its frame pixel lies near a depth edge.
    near_edge: Vec<bool>,
    sao: Sao,
}

impl Case {
    /// SAO with `s`, read at the truth's pixels.
    fn run(&mut self, s: &Settings) -> Res<Vec<f32>> {
        self.sao.set_settings(*s)?;
        let v = self
            .sao
            .compute(&self.frame.depth_image(), &self.view.projection)?;
        Ok(self.truth.sample_frame(v)?)
    }

    /// MAE and bias of `v^p` (`v` at the truth's pixels).
    fn errors(&self, v: &[f32], p: f32) -> (f64, f64) {
        let t = &self.truth.visibility;
        let (mut abs, mut sgn) = (0.0f64, 0.0f64);
        for &i in &self.idx {
            let x = v[i as usize];
            let e = (if p == 1.0 { x } else { x.powf(p) } - t[i as usize]) as f64;
            abs += e.abs();
            sgn += e;
        }
        let n = self.idx.len() as f64;
        (abs / n, sgn / n)
    }
}

/// Per truth pixel: whether its frame pixel is near a depth edge ([`quality::near_depth_edges`]).
fn near_edges(frame: &Frame, truth: &GroundTruth) -> Res<Vec<bool>> {
    let near = quality::near_depth_edges(&frame.linear_depth, frame.width, frame.height)?;
    Ok(truth.sample_frame(&near)?)
}

/// A candidate's identity for the cache: falloff, samples and the bits of I, β, k.
type Key = (u32, u32, u32, u32, u32);

/// A candidate: only existing knobs, plus the post-hoc power p.
#[derive(Clone, Copy, Debug)]
struct Params {
    falloff: Falloff,
    samples: u32,
    /// `None`: pc()'s 1 (and key_far_z), not yet a knob. Otherwise I, per the rule.
    intensity: Option<f32>,
    /// `None`: pc()'s 0.012 m, not yet a knob. Otherwise β, per the rule.
    bias: Option<f32>,
    k: f32,
    p: f32,
}

impl Params {
    fn pc() -> Params {
        Params {
            falloff: Falloff::B,
            samples: 11,
            intensity: None,
            bias: None,
            k: 1.0,
            p: 1.0,
        }
    }

    fn settings(&self, r: f32, rule: Rule) -> Settings {
        let pc = Settings::pc();
        let scaled = rule == Rule::Scaled;
        let bias = match self.bias {
            None => pc.bias,
            Some(b) if scaled => b * r,
            Some(b) => b,
        };
        let (intensity, key_far_z) = match self.intensity {
            None => (pc.intensity, pc.key_far_z),
            Some(i) if scaled => (intensity_for(self.falloff, i, r), pc.key_far_z * r),
            Some(i) => (i, pc.key_far_z),
        };
        Settings {
            radius: self.k * r,
            bias,
            intensity,
            key_far_z,
            samples: self.samples,
            falloff: self.falloff,
            ..pc
        }
    }

    /// Short form for the tables (I and β as stated for r = 1).
    fn describe(&self) -> String {
        let num = |v: Option<f32>, pc: &str| v.map_or(pc.to_string(), |v| format!("{v:.4}"));
        format!(
            "{:?}, {} taps, I {}, β {}, k {:.3}, p {:.3}",
            self.falloff,
            self.samples,
            num(self.intensity, "1 (pc)"),
            num(self.bias, "0.012 (pc)"),
            self.k,
            self.p
        )
    }

    /// As Rust, with the rule's scale factors written out.
    fn rust(&self, rule: Rule) -> String {
        let scaled = rule == Rule::Scaled;
        let i = self.intensity.unwrap_or(1.0);
        let intensity = match (scaled && self.intensity.is_some(), self.falloff) {
            (false, _) => format!("{i:.4}"),
            (true, Falloff::B) => format!("{i:.4} * r"),
            (true, _) => format!("{i:.4} / r"),
        };
        let b = self.bias.unwrap_or(0.012);
        let bias = if scaled && self.bias.is_some() {
            format!("{b:.4} * r")
        } else {
            format!("{b:.4}")
        };
        let key = if scaled && self.intensity.is_some() {
            "key_far_z: -300.0 * r, "
        } else {
            ""
        };
        let power = if self.p == 1.0 {
            String::new()
        } else {
            format!(", then v^{:.3}", self.p)
        };
        format!(
            "`Settings {{ falloff: Falloff::{:?}, samples: {}, intensity: {intensity}, bias: {bias}, \
             radius: {:.3} * r, {key}..Settings::pc() }}`{power}",
            self.falloff, self.samples, self.k
        )
    }

    fn key(&self) -> Key {
        (
            self.falloff.index(),
            self.samples,
            self.intensity.map_or(u32::MAX, f32::to_bits),
            self.bias.map_or(u32::MAX, f32::to_bits),
            self.k.to_bits(),
        )
    }
}

#[derive(Clone, Copy, PartialEq, Debug)]
enum Coord {
    Intensity,
    Bias,
    K,
}

impl Coord {
    fn get(self, p: &Params) -> f32 {
        match self {
            Coord::Intensity => p.intensity.unwrap_or(1.0),
            Coord::Bias => p.bias.unwrap_or(0.0),
            Coord::K => p.k,
        }
    }

    fn set(self, p: &mut Params, v: f32) {
        match self {
            Coord::Intensity => p.intensity = Some(v.clamp(0.01, 20.0)),
            Coord::Bias => p.bias = Some(v.clamp(0.0, 0.5)),
            Coord::K => p.k = v.clamp(0.1, 8.0),
        }
    }

    /// The coarse sweep's values (for r = 1).
    fn grid(self) -> &'static [f32] {
        match self {
            Coord::Intensity => &[0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.85, 1.0, 1.2, 1.5, 2.0, 3.0],
            Coord::Bias => &[0.0, 0.003, 0.006, 0.012, 0.025, 0.05, 0.1],
            Coord::K => &[0.4, 0.5, 0.6, 0.7, 0.85, 1.0, 1.2, 1.5, 2.0, 3.0],
        }
    }

    /// First refinement step (a factor for the log coordinates) and the last.
    fn steps(self) -> (f32, f32) {
        match self {
            Coord::Bias => (0.004, 0.0003),
            _ => (1.15, 1.004),
        }
    }

    fn moved(self, p: &Params, step: f32, dir: f32) -> Params {
        let mut q = *p;
        let v = self.get(p);
        let nv = match self {
            Coord::Bias => v + dir * step,
            _ => v * step.powf(dir),
        };
        self.set(&mut q, nv);
        q
    }
}

#[derive(Clone, Copy, Default)]
struct Cached {
    mae1: f64,
    power: Option<(f32, f64)>,
}

struct Study {
    cases: Vec<Case>,
    rule: Rule,
    /// Adds [`BIAS_PENALTY`] × the mean excess of |bias| over [`BIAS_CAP`] to the objective.
    capped: bool,
    cache: HashMap<(Key, bool), Cached>,
    evals: usize,
}

/// The bias target of issue 12.
const BIAS_CAP: f64 = 0.01;

/// Per unit of mean excess bias; well above MAE's slope under a uniform shift (at most 1),
/// so the search meets the cap rather than trade it for MAE wherever the knobs allow.
const BIAS_PENALTY: f64 = 5.0;

/// Mean MAE over the training cases with power p, plus the bias penalty when `capped`.
fn train_score(cases: &[Case], vs: &[Vec<f32>], p: f32, capped: bool) -> f64 {
    let train: Vec<(f64, f64)> = cases
        .iter()
        .zip(vs)
        .filter(|(c, _)| c.train)
        .map(|(c, v)| c.errors(v, p))
        .collect();
    let n = train.len() as f64;
    let mae = train.iter().map(|e| e.0).sum::<f64>() / n;
    let excess = train.iter().map(|e| (e.1.abs() - BIAS_CAP).max(0.0)).sum::<f64>() / n;
    mae + if capped { BIAS_PENALTY * excess } else { 0.0 }
}

/// The p minimising the training score: a log-spaced scan, then golden section around the
/// best.
fn best_power(cases: &[Case], vs: &[Vec<f32>], capped: bool) -> (f32, f64) {
    let f = |lp: f64| train_score(cases, vs, lp.exp() as f32, capped);
    let (lo, hi, n) = (0.25f64.ln(), 16.0f64.ln(), 25);
    let xs: Vec<f64> = (0..n)
        .map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64)
        .collect();
    let ys: Vec<f64> = xs.iter().map(|&x| f(x)).collect();
    let i = (0..n).min_by(|&a, &b| ys[a].total_cmp(&ys[b])).unwrap_or(0);
    let (mut a, mut b) = (xs[i.saturating_sub(1)], xs[(i + 1).min(n - 1)]);
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
    let (mut fc, mut fd) = (f(c), f(d));
    for _ in 0..20 {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = f(d);
        }
    }
    let (x, y) = if fc < fd { (c, fc) } else { (d, fd) };
    if ys[i] <= y {
        (xs[i].exp() as f32, ys[i])
    } else {
        (x.exp() as f32, y)
    }
}

impl Study {
    /// SAO on the training cases only (held-out entries stay empty).
    fn run_train(&mut self, p: &Params) -> Res<Vec<Vec<f32>>> {
        self.evals += 1;
        let rule = self.rule;
        self.cases
            .iter_mut()
            .map(|c| {
                if c.train {
                    c.run(&p.settings(c.radius, rule))
                } else {
                    Ok(Vec::new())
                }
            })
            .collect()
    }

    /// Training objective of `p`; with `free_power`, p is fitted inside and set in the result.
    fn objective(&mut self, p: &Params, free_power: bool) -> Res<(f64, Params)> {
        let key = (p.key(), self.capped);
        let hit = self.cache.get(&key).copied();
        let mut out = *p;
        match (hit, free_power) {
            (Some(c), false) if p.p == 1.0 => return Ok((c.mae1, out)),
            (
                Some(Cached {
                    power: Some((pp, m)), ..
                }),
                true,
            ) => {
                out.p = pp;
                return Ok((m, out));
            }
            _ => {}
        }
        let vs = self.run_train(p)?;
        let entry = Cached {
            mae1: train_score(&self.cases, &vs, 1.0, self.capped),
            power: free_power.then(|| best_power(&self.cases, &vs, self.capped)),
        };
        self.cache.insert(key, entry);
        match entry.power {
            Some((pp, m)) => {
                out.p = pp;
                Ok((m, out))
            }
            None if p.p == 1.0 => Ok((entry.mae1, out)),
            None => Ok((train_score(&self.cases, &vs, p.p, self.capped), out)),
        }
    }

    /// Coarse sweeps over each free coordinate, then a pattern search with shrinking steps.
    fn search(&mut self, start: Params, free: &[Coord], free_power: bool) -> Res<(f64, Params)> {
        let (mut best_j, mut best) = self.objective(&start, free_power)?;
        let sweeps = if free.len() > 1 { 2 } else { 1 };
        for _ in 0..sweeps {
            for &c in free {
                for &v in c.grid() {
                    let mut q = best;
                    c.set(&mut q, v);
                    let (j, q) = self.objective(&q, free_power)?;
                    if j < best_j {
                        (best_j, best) = (j, q);
                    }
                }
            }
        }
        let mut steps: Vec<f32> = free.iter().map(|c| c.steps().0).collect();
        loop {
            let mut improved = false;
            for (ci, &c) in free.iter().enumerate() {
                for dir in [1.0, -1.0] {
                    // Keep going while the direction pays.
                    loop {
                        let q = c.moved(&best, steps[ci], dir);
                        if c.get(&q) == c.get(&best) {
                            break;
                        }
                        let (j, q) = self.objective(&q, free_power)?;
                        if j < best_j - 1e-7 {
                            (best_j, best) = (j, q);
                            improved = true;
                        } else {
                            break;
                        }
                    }
                }
            }
            // The bias cap makes ridges that single-coordinate moves cannot follow: there,
            // also try each pair of coordinates moved together.
            if !improved && self.capped {
                'pairs: for a in 0..free.len() {
                    for b in a + 1..free.len() {
                        for (da, db) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
                            let q = free[a].moved(&best, steps[a], da);
                            let q = free[b].moved(&q, steps[b], db);
                            let (j, q) = self.objective(&q, free_power)?;
                            if j < best_j - 1e-7 {
                                (best_j, best) = (j, q);
                                improved = true;
                                break 'pairs;
                            }
                        }
                    }
                }
            }
            if !improved {
                let mut done = true;
                for (ci, &c) in free.iter().enumerate() {
                    let (_, last) = c.steps();
                    steps[ci] = match c {
                        Coord::Bias => steps[ci] / 2.0,
                        _ => steps[ci].sqrt(),
                    };
                    done &= steps[ci] < last;
                }
                if done {
                    break;
                }
            }
        }
        Ok((best_j, best))
    }

    /// Every case's sampled SAO (power applied) and full metrics.
    fn report(&mut self, p: &Params, rule: Rule) -> Res<Vec<(Vec<f32>, Metrics)>> {
        self.cases
            .iter_mut()
            .map(|c| {
                let mut v = c.run(&p.settings(c.radius, rule))?;
                if p.p != 1.0 {
                    v.iter_mut().for_each(|x| *x = x.powf(p.p));
                }
                let t = &c.truth;
                let m = metrics::compare(&v, &t.visibility, &t.mask, t.width, t.height)?;
                Ok((v, m))
            })
            .collect()
    }
}

struct Options {
    train: Vec<Source>,
    held_out: Vec<Source>,
    width: u32,
    height: u32,
    rays: u32,
    stride: u32,
    samples: Vec<u32>,
    rule: Rule,
    maps: Option<PathBuf>,
}

fn parse_options() -> Res<Options> {
    let mut o = Options {
        train: vec![Source::Builtin, Source::Shared(SharedScene::CrytekSponza)],
        held_out: Vec::new(),
        width: 1920,
        height: 1080,
        rays: 256,
        stride: 4,
        samples: vec![11, 16],
        rule: Rule::Scaled,
        maps: None,
    };
    let mut held: Option<Vec<Source>> = None;
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut val = || it.next().ok_or_else(|| format!("{a} needs a value"));
        let list = |s: &str| s.split(',').map(Source::parse).collect::<Res<Vec<_>>>();
        match a.as_str() {
            "--train" => o.train = list(val()?)?,
            "--held-out" => held = Some(list(val()?)?),
            "--size" => {
                let (w, h) = val()?.split_once('x').ok_or("--size WxH")?;
                (o.width, o.height) = (w.parse()?, h.parse()?);
            }
            "--rays" => o.rays = val()?.parse()?,
            "--stride" => o.stride = val()?.parse()?,
            "--samples" => o.samples = val()?.split(',').map(str::parse).collect::<Result<_, _>>()?,
            "--rule" => {
                o.rule = match val()?.as_str() {
                    "scaled" => Rule::Scaled,
                    "raw" => Rule::Raw,
                    v => return Err(format!("--rule scaled|raw, got {v}").into()),
                }
            }
            "--maps" => o.maps = Some(PathBuf::from(val()?)),
            _ => return Err(format!("unknown option {a} (see the header of calibrate.rs)").into()),
        }
    }
    o.held_out = held.unwrap_or_else(|| Source::ALL.into_iter().filter(|s| !o.train.contains(s)).collect());
    if o.train.is_empty() || o.samples.is_empty() {
        return Err("need at least one training scene and one sample count".into());
    }
    if let Some(s) = o.held_out.iter().find(|s| o.train.contains(s)) {
        return Err(format!("{} is in both splits", s.name()).into());
    }
    Ok(o)
}

fn load_case(source: Source, train: bool, o: &Options) -> Res<Case> {
    let (scene, camera) = source.load()?;
    let tracer = Tracer::new(&scene);
    // The Cornell box's camera frames a square image.
    let width = if source == Source::Shared(SharedScene::CornellBox) {
        o.height
    } else {
        o.width
    };
    let view = camera.view(width, o.height)?;
    let frame = render(&tracer, &view);
    let ts = TruthSettings {
        radius: source.radius(),
        rays: o.rays,
        stride: o.stride,
        ..TruthSettings::default()
    };
    let t0 = Instant::now();
    let truth = ground_truth::obscurance(&tracer, &view, &ts, None)?;
    eprintln!(
        "{}: {}x{} frame, truth {}x{} in {:.1} s",
        source.label(),
        width,
        o.height,
        truth.width,
        truth.height,
        t0.elapsed().as_secs_f64()
    );
    let idx = (0..truth.mask.len() as u32)
        .filter(|&i| truth.mask[i as usize])
        .collect();
    let near_edge = near_edges(&frame, &truth)?;
    Ok(Case {
        source,
        train,
        radius: source.radius(),
        view,
        frame,
        truth,
        idx,
        near_edge,
        sao: Sao::new(Settings::pc())?,
    })
}

/// Visibility in [0, 1] to grey; signed error to red (SAO too dark) or blue (too bright).
fn grey(v: f32) -> [u8; 3] {
    let g = (v.clamp(0.0, 1.0) * 255.0).round() as u8;
    [g, g, g]
}

fn signed(e: f32) -> [u8; 3] {
    let a = ((e.abs() / 0.5).min(1.0) * 255.0).round() as u8;
    if e < 0.0 {
        [a, 0, 0]
    } else {
        [0, a / 3, a]
    }
}

/// Top row: truth, then each image; bottom row: background, then each signed error.
fn write_map(dir: &std::path::Path, c: &Case, images: &[&[f32]]) -> Res<()> {
    let t = &c.truth;
    let (w, h) = (t.width as usize, t.height as usize);
    let cols = 1 + images.len();
    let mut data = vec![0u8; cols * w * 2 * h * 3];
    let mut put = |col: usize, row: usize, x: usize, y: usize, rgb: [u8; 3]| {
        let o = ((row * h + y) * cols * w + col * w + x) * 3;
        data[o..o + 3].copy_from_slice(&rgb);
    };
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            let tv = t.visibility[i];
            let bg = [60, 70, 90];
            put(0, 0, x, y, if t.mask[i] { grey(tv) } else { bg });
            put(0, 1, x, y, bg);
            for (k, v) in images.iter().enumerate() {
                put(k + 1, 0, x, y, if t.mask[i] { grey(v[i]) } else { bg });
                put(k + 1, 1, x, y, if t.mask[i] { signed(v[i] - tv) } else { bg });
            }
        }
    }
    let img = image::RgbImage::from_raw((cols * w) as u32, (2 * h) as u32, data).ok_or("image size")?;
    img.save(dir.join(format!("calibrate-{}.png", c.source.name())))?;
    Ok(())
}

/// Over the masked pixels that `keep` selects (it sees the pixel and the SAO image): MAE,
/// bias, their share of the pixels and their share of the total absolute error.
struct Subset {
    mae: f64,
    bias: f64,
    share: f64,
    error_share: f64,
}

fn subset(c: &Case, v: &[f32], keep: &dyn Fn(usize, &[f32]) -> bool) -> Option<Subset> {
    let t = &c.truth.visibility;
    let (mut n, mut abs, mut sgn, mut total) = (0usize, 0.0f64, 0.0f64, 0.0f64);
    for &i in &c.idx {
        let i = i as usize;
        let e = (v[i] - t[i]) as f64;
        total += e.abs();
        if keep(i, v) {
            n += 1;
            abs += e.abs();
            sgn += e;
        }
    }
    (n > 0).then(|| Subset {
        mae: abs / n as f64,
        bias: sgn / n as f64,
        share: n as f64 / c.idx.len() as f64,
        error_share: if total > 0.0 { abs / total } else { 0.0 },
    })
}

fn main() -> Res<()> {
    let o = parse_options()?;
    let started = Instant::now();
    let mut cases = Vec::new();
    for &s in &o.train {
        cases.push(load_case(s, true, &o)?);
    }
    for &s in &o.held_out {
        cases.push(load_case(s, false, &o)?);
    }
    let truth_s = started.elapsed().as_secs_f64();
    let rule = o.rule;
    let mut study = Study {
        cases,
        rule,
        capped: false,
        cache: HashMap::new(),
        evals: 0,
    };
    let names = |cases: &[Case], train: bool| -> String {
        let v: Vec<&str> = cases
            .iter()
            .filter(|c| c.train == train)
            .map(|c| c.source.label())
            .collect();
        if v.is_empty() {
            "none".into()
        } else {
            v.join(", ")
        }
    };
    let (train_names, held_names) = (names(&study.cases, true), names(&study.cases, false));

    // Stages per falloff; each starts from the previous stage's best.
    let s11 = o.samples[0];
    let stage_names = [
        "falloff alone",
        "+ intensity",
        "+ bias",
        "+ radius k",
        "+ power p (post hoc)",
    ];
    let all = [Coord::Intensity, Coord::Bias, Coord::K];
    let mut stages: Vec<Vec<(f64, Params)>> = vec![Vec::new(); stage_names.len()];
    for f in Falloff::ALL {
        let t0 = Instant::now();
        let p0 = Params {
            falloff: f,
            samples: s11,
            ..Params::pc()
        };
        let r0 = study.objective(&p0, false)?;
        let with_intensity = Params {
            intensity: Some(1.0),
            ..p0
        };
        let r1 = study.search(with_intensity, &[Coord::Intensity], false)?;
        let with_bias = Params {
            bias: Some(0.012),
            ..r1.1
        };
        let r2 = study.search(with_bias, &[Coord::Intensity, Coord::Bias], false)?;
        let r3 = study.search(r2.1, &all, false)?;
        let r4 = study.search(r3.1, &all, true)?;
        for (st, r) in stages.iter_mut().zip([r0, r1, r2, r3, r4]) {
            st.push(r);
        }
        eprintln!(
            "falloff {f:?}: {:.4} → {:.4} in {:.0} s ({} SAO runs so far)",
            r0.0,
            r4.0,
            t0.elapsed().as_secs_f64(),
            study.evals
        );
    }
    let best_of = |st: &[(f64, Params)]| -> (f64, Params) {
        *st.iter()
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .expect("four falloffs")
    };
    // The ladder: pc(), then the best falloff at each stage, then the other tap counts.
    let mut ladder: Vec<(String, f64, Params)> = Vec::new();
    let pc_j = study.objective(&Params::pc(), false)?.0;
    ladder.push(("pc()".into(), pc_j, Params::pc()));
    for (name, st) in stage_names.iter().zip(&stages) {
        let (j, p) = best_of(st);
        ladder.push((format!("{name}, {s11} taps"), j, p));
    }
    // A and B carry a fixed ε = 0.01 m², so only C and D follow the scaled rule exactly:
    // also keep the best of those two, chosen on the training scenes like the rest.
    let covariant = |f: Falloff| matches!(f, Falloff::C | Falloff::D);
    let mut variants: Vec<(String, usize, bool)> =
        vec![("knobs".into(), 4, false), ("knobs + p".into(), 5, true)];
    for (name, stage, power) in [("knobs, C/D", 3, false), ("knobs + p, C/D", 4, true)] {
        if covariant(ladder[stage + 1].2.falloff) {
            continue;
        }
        let cd: Vec<(f64, Params)> = stages[stage]
            .iter()
            .copied()
            .filter(|(_, p)| covariant(p.falloff))
            .collect();
        let (j, p) = best_of(&cd);
        variants.push((name.into(), ladder.len(), power));
        ladder.push((format!("{name}, {s11} taps"), j, p));
    }
    let mut rows: Vec<(String, usize)> = vec![("pc()".into(), 0)];
    rows.extend(
        variants
            .iter()
            .map(|(name, li, _)| (format!("fitted {name}, {s11} taps"), *li)),
    );
    for &n in &o.samples[1..] {
        let t0 = Instant::now();
        for (name, li, power) in &variants {
            let start = Params {
                samples: n,
                ..ladder[*li].2
            };
            let (j, p) = study.search(start, &all, *power)?;
            rows.push((format!("fitted {name}, {n} taps"), ladder.len()));
            ladder.push((format!("{name}, {n} taps"), j, p));
        }
        eprintln!("{n} taps in {:.0} s", t0.elapsed().as_secs_f64());
    }
    // Whether the bias target is reachable by calibration at all: the same search with the
    // training scenes' biases capped at ±0.01 (C and D, 11 taps).
    study.capped = true;
    let mut capped = Vec::new();
    for (name, stage, power) in [
        ("knobs, C/D, bias capped ±0.01", 3, false),
        ("knobs + p, C/D, bias capped ±0.01", 4, true),
    ] {
        let t0 = Instant::now();
        let mut best: Option<(f64, Params)> = None;
        for fi in [2, 3] {
            let r = study.search(stages[stage][fi].1, &all, power)?;
            if best.is_none_or(|b| r.0 < b.0) {
                best = Some(r);
            }
        }
        let (j, p) = best.expect("C and D");
        capped.push(ladder.len());
        rows.push((format!("fitted {name}, {s11} taps"), ladder.len()));
        ladder.push((format!("{name}, {s11} taps"), j, p));
        eprintln!("{name}: {j:.4} in {:.0} s", t0.elapsed().as_secs_f64());
    }
    study.capped = false;
    // The residual analysis and the maps: pc() and the C/D fits, plain and capped.
    let find = |name: &str| variants.iter().find(|v| v.0 == name).map(|v| v.1);
    let shown_at = [
        0,
        find("knobs, C/D").unwrap_or(4),
        find("knobs + p, C/D").unwrap_or(5),
        capped[0],
        capped[1],
    ];
    let shown: Vec<(String, usize)> = shown_at
        .iter()
        .map(|&li| rows.iter().find(|r| r.1 == li).expect("a row").clone())
        .collect();
    let search_s = started.elapsed().as_secs_f64() - truth_s;

    // Full metrics for every ladder entry on every scene, and the fitted rows under the
    // other rule (same constants, the other scaling), to show what the rule does.
    let mut results: Vec<Vec<(Vec<f32>, Metrics)>> = Vec::new();
    for (_, _, p) in &ladder {
        results.push(study.report(p, rule)?);
    }
    let mut other: Vec<Vec<(Vec<f32>, Metrics)>> = Vec::new();
    for (_, li) in &rows[1..] {
        other.push(study.report(&ladder[*li].2, rule.other())?);
    }
    let cases = &study.cases;
    let split = |c: &Case| if c.train { "train" } else { "held out" };

    println!("# SAO calibration against ray-traced truth\n");
    println!(
        "Training split: **{train_names}**. Held out (reported only, never searched on): **{held_names}**.\n"
    );
    println!(
        "Frames {}x{} (Cornell box {}x{}, its camera is square), truth stride {}, {} rays, truth \
         radius r per scene, SAO radius k·r, blur as pc(). Rule `{}`: {}. Objective: mean \
         training MAE. Truth and frames {:.0} s, search {:.0} s ({} SAO runs per training scene).\n",
        o.width,
        o.height,
        o.height,
        o.height,
        o.stride,
        o.rays,
        rule.name(),
        match rule {
            Rule::Scaled =>
                "I and β are stated for r = 1; bias β·r, key_far_z −300·r, intensity I/r (A, C, D) or I·r (B)",
            Rule::Raw => "I and β are used literally in every scene",
        },
        truth_s,
        search_s,
        study.evals
    );
    for c in cases {
        println!(
            "- {} ({}): r = {} m, {} compared pixels, {:.1} % near depth edges",
            c.source.label(),
            split(c),
            c.radius,
            c.idx.len(),
            100.0 * c.idx.iter().filter(|&&i| c.near_edge[i as usize]).count() as f64 / c.idx.len() as f64
        );
    }

    println!("\n## Best constants (rule `{}`)\n", rule.name());
    for (name, li) in &rows[1..] {
        println!("- {name}: {}", ladder[*li].2.rust(rule));
    }

    println!("\n## Per falloff and stage (mean training MAE)\n");
    println!("| stage | A | B | C | D |\n|---|---|---|---|---|");
    for (name, st) in stage_names.iter().zip(&stages) {
        let cells: Vec<String> = st.iter().map(|(j, _)| format!("{j:.4}")).collect();
        println!("| {name} | {} |", cells.join(" | "));
    }
    println!("\nEach falloff's constants after the last two stages:\n");
    for (f, ((j3, p3), (j4, p4))) in Falloff::ALL.iter().zip(stages[3].iter().zip(&stages[4])) {
        println!(
            "- {f:?}: {j3:.4} with {}; {j4:.4} with {}",
            p3.describe(),
            p4.describe()
        );
    }

    println!("\n## What each knob contributes (best falloff at each step; MAE / bias per scene)\n");
    let head: Vec<String> = cases
        .iter()
        .map(|c| format!("{} ({})", c.source.label(), split(c)))
        .collect();
    println!("| step | settings | train mean MAE | {} |", head.join(" | "));
    println!("|---|---|---|{}", "---|".repeat(cases.len()));
    for ((name, _, p), res) in ladder.iter().zip(&results) {
        let train: Vec<f64> = res
            .iter()
            .zip(cases)
            .filter(|(_, c)| c.train)
            .map(|((_, m), _)| m.mae)
            .collect();
        let j = train.iter().sum::<f64>() / train.len() as f64;
        let cells: Vec<String> = res
            .iter()
            .map(|(_, m)| format!("{:.4} / {:+.4}", m.mae, m.bias))
            .collect();
        println!("| {name} | {} | {j:.4} | {} |", p.describe(), cells.join(" | "));
    }

    println!("\n## pc() against the fitted settings (rule `{}`)\n", rule.name());
    println!("| scene | split | r (m) | settings | MAE | RMSE | bias | SSIM | MAE / pc |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for (ci, c) in cases.iter().enumerate() {
        let base = results[0][ci].1.mae;
        for (name, li) in &rows {
            let m = &results[*li][ci].1;
            println!(
                "| {} | {} | {} | {name} | {:.4} | {:.4} | {:+.4} | {:.3} | {:.2} |",
                c.source.label(),
                split(c),
                c.radius,
                m.mae,
                m.rmse,
                m.bias,
                m.ssim,
                m.mae / base
            );
        }
    }

    println!(
        "\n## The same constants under rule `{}` (not fitted that way; MAE / pc, bias)\n",
        rule.other().name()
    );
    println!("| settings | {} |", head.join(" | "));
    println!("|---|{}", "---|".repeat(cases.len()));
    for ((name, _), res) in rows[1..].iter().zip(&other) {
        let cells: Vec<String> = res
            .iter()
            .zip(&results[0])
            .map(|((_, m), (_, b))| format!("{:.2} / {:+.4}", m.mae / b.mae, m.bias))
            .collect();
        println!("| {name} | {} |", cells.join(" | "));
    }

    println!("\n## Targets: MAE ≤ 0.6 × pc() and |bias| ≤ 0.01 on each shared scene\n");
    println!("| settings | scene | split | MAE / pc | bias | MAE target | bias target |");
    println!("|---|---|---|---|---|---|---|");
    for (name, li) in &rows[1..] {
        for (ci, c) in cases.iter().enumerate() {
            if c.source == Source::Builtin {
                continue;
            }
            let m = &results[*li][ci].1;
            let ratio = m.mae / results[0][ci].1.mae;
            let ok = |b: bool| if b { "met" } else { "missed" };
            println!(
                "| {name} | {} | {} | {ratio:.3} | {:+.5} | {} | {} |",
                c.source.label(),
                split(c),
                m.bias,
                ok(ratio <= 0.6),
                ok(m.bias.abs() <= 0.01)
            );
        }
    }

    println!("\n## Where the error is left ({s11} taps)\n");
    println!(
        "Per subset of the compared pixels: its share of them, MAE / bias over it, and its share \
         of the image's total absolute error. \"Missed\": SAO ≥ 0.97 where the truth is < 0.85; \
         \"spurious\": SAO < 0.85 where the truth is ≥ 0.97 (both depend on the image).\n"
    );
    let titles: Vec<String> = shown.iter().map(|(n, _)| n.clone()).collect();
    println!("| scene | subset | {} |", titles.join(" | "));
    println!("|---|---|{}", "---|".repeat(shown.len()));
    for (ci, c) in cases.iter().enumerate() {
        let t = &c.truth.visibility;
        let z = |i: usize| {
            let (x, y) = c
                .truth
                .frame_pixel(i as u32 % c.truth.width, i as u32 / c.truth.width);
            c.frame.linear_depth[y as usize * c.frame.width as usize + x as usize] / c.radius
        };
        type Keep<'a> = Box<dyn Fn(usize, &[f32]) -> bool + 'a>;
        let subsets: Vec<(&str, Keep)> = vec![
            ("near depth edges", Box::new(|i, _| c.near_edge[i])),
            ("away from edges", Box::new(|i, _| !c.near_edge[i])),
            ("truth v < 0.6", Box::new(|i, _| t[i] < 0.6)),
            ("truth 0.6–0.85", Box::new(|i, _| (0.6..0.85).contains(&t[i]))),
            ("truth 0.85–0.97", Box::new(|i, _| (0.85..0.97).contains(&t[i]))),
            ("truth ≥ 0.97", Box::new(|i, _| t[i] >= 0.97)),
            ("missed", Box::new(|i, v| v[i] >= 0.97 && t[i] < 0.85)),
            ("spurious", Box::new(|i, v| v[i] < 0.85 && t[i] >= 0.97)),
            ("depth < 3r", Box::new(|i, _| z(i) < 3.0)),
            ("depth 3r–10r", Box::new(|i, _| (3.0..10.0).contains(&z(i)))),
            ("depth ≥ 10r", Box::new(|i, _| z(i) >= 10.0)),
        ];
        let cell = |s: Option<Subset>| match s {
            Some(s) => format!(
                "{:.1} %, {:.4} / {:+.4}, {:.0} %",
                100.0 * s.share,
                s.mae,
                s.bias,
                100.0 * s.error_share
            ),
            None => "–".into(),
        };
        for (name, keep) in &subsets {
            let cells: Vec<Option<Subset>> = shown
                .iter()
                .map(|(_, li)| subset(c, &results[*li][ci].0, keep))
                .collect();
            if cells.iter().all(Option::is_none) {
                continue;
            }
            let cells: Vec<String> = cells.into_iter().map(cell).collect();
            println!("| {} | {name} | {} |", c.source.label(), cells.join(" | "));
        }
    }

    if let Some(dir) = &o.maps {
        std::fs::create_dir_all(dir)?;
        for (ci, c) in cases.iter().enumerate() {
            let images: Vec<&[f32]> = shown
                .iter()
                .map(|(_, li)| results[*li][ci].0.as_slice())
                .collect();
            write_map(dir, c, &images)?;
        }
        println!(
            "\nMaps in {}: top row truth, then {}; bottom row their signed errors (red: too dark).",
            dir.display(),
            titles.join(", ")
        );
    }
    println!("\nTotal {:.0} s.", started.elapsed().as_secs_f64());
    Ok(())
}
