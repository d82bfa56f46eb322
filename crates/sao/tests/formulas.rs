//! The raw obscurance formulas of DESIGN.md §3.3 against values derived independently of the
//! crate (issue 20): hand-computed single taps, and an f64 oracle written from DESIGN alone.
//!
//! Nothing here reads the crate's constants or kernels: ε, β's sign, the falloff scales, the
//! r⁶ normalisation, `5/s` and the spiral-turns table are typed in from DESIGN, so a slip in
//! any of them makes these tests fail even where the crate's other tests agree with
//! themselves. Only the public API is used; every test runs with `use_mip: false` and
//! `quad_filter: false`, so `raw_visibility()` is exactly the per-pixel estimate.

use glam::DVec3;
use sao::{DepthFormat, DepthImage, Falloff, Projection, Sao, Settings};

use crate::common::{floor, render, Camera, Shape};

/// Settings that expose the raw per-pixel estimate: level-0 taps, no quad filter, no blur.
fn raw(radius: f32, falloff: Falloff, samples: u32, intensity: f32) -> Settings {
    Settings {
        radius,
        falloff,
        samples,
        intensity,
        quad_filter: false,
        use_mip: false,
        blur_radius: 0,
        ..Settings::pc()
    }
}

/// `raw_visibility()` of one frame.
fn raw_visibility(
    depth: &[f32],
    w: usize,
    h: usize,
    format: DepthFormat,
    p: &Projection,
    s: Settings,
) -> Vec<u8> {
    let mut sao = Sao::new(s).expect("valid settings");
    sao.compute(&DepthImage::new(depth, w, h, format).unwrap(), p)
        .expect("compute");
    sao.raw_visibility().to_vec()
}

// ---------------------------------------------------------------------------------------
// Hand-derived single taps.
//
// An 8×8 orthographic view with 5 cm pixels (height 0.4 m): every pixel is a wall 5 m away
// except columns 0–1 and rows 0–1, which stand Δ nearer. Pixel (2, 2) is the one to read:
// - its quad (x 2–3, y 2–3) is flat, so n = (0, 0, 1);
// - its hash is h = (3·2) XOR (2 + 2·2) = 6 XOR 6 = 0, so φ = 0;
// - with s = 1, τ = 1: α = ½, θ = π, the tap points −x, ssR = disk/2 with
//   disk = projScale·r = (8·(2/0.4)/2)·r = 20·r pixels; trunc(−10·r) ≤ −3 for both radii
//   below, so the tap clamps to column 0: Q is pixel (0, 2), raised by Δ;
// - v = Q − C = (0.5 − 2.5 pixels, 0, Δ) = (−0.1, 0, Δ) m, vv = 0.01 + Δ², vn = Δ.
// With s = 2 (τ = 1), α = ¼, ¾ and θ = π/2, 3π/2: the far tap goes up to row 0 (raised,
// v = (0, 0.1, Δ): the same vv and vn), the near one goes down into the flat wall (vn = 0,
// below the bias, no contribution), so S is the same one-tap sum and only 5/s changes.
// ---------------------------------------------------------------------------------------

const HAND: usize = 8;

/// The depth image above, as linear depth (−z, metres).
fn raised_edges(delta: f32) -> Vec<f32> {
    (0..HAND * HAND)
        .map(|i| {
            let (x, y) = (i % HAND, i / HAND);
            if x < 2 || y < 2 {
                5.0 - delta
            } else {
                5.0
            }
        })
        .collect()
}

/// Raw visibility (0..=255) of pixel (2, 2) of [`raised_edges`].
fn hand_pixel(delta: f32, s: Settings) -> u8 {
    let p = Projection::orthographic(0.4, 1.0, 0.0, 20.0, false).unwrap();
    let v = raw_visibility(&raised_edges(delta), HAND, HAND, DepthFormat::Linear, &p, s);
    v[2 * HAND + 2]
}

/// The failed checks of one test, all reported together so that a wrong formula shows every
/// case it breaks.
#[derive(Default)]
struct Failures(Vec<String>);

impl Failures {
    fn check(&mut self, ok: bool, message: impl FnOnce() -> String) {
        if !ok {
            self.0.push(message());
        }
    }

    fn finish(self) {
        const SHOWN: usize = 12;
        let more = match self.0.len().saturating_sub(SHOWN) {
            0 => String::new(),
            n => format!("\n… and {n} more"),
        };
        let shown = &self.0[..self.0.len().min(SHOWN)];
        assert!(self.0.is_empty(), "\n{}{more}", shown.join("\n"));
    }

    /// The stored byte must be `round(255·a)`, allowing f32's rounding of 255·a to land
    /// either side of a half (the hand cases keep 255·a at least 0.01 from one).
    fn byte(&mut self, what: &str, got: u8, a: f64) {
        self.check((got as f64 - 255.0 * a).abs() <= 0.51, || {
            format!("{what}: got {got}/255, want 255·{a:.6} = {:.3}", 255.0 * a)
        });
    }
}

/// r = 0.35 m, Δ = 0.2: vv = 0.05 < r² = 0.1225, vn − β = 0.2 − 0.012 = 0.188,
/// (vn − β)/(ε + vv) = 0.188/0.06 = 3.133333.
#[test]
fn one_tap_by_hand_at_radius_0_35_for_every_falloff() {
    let cases = [
        // A: 3.133333·r²·0.6 = 3.133333·0.1225·0.6 = 0.230300; ·0.5·5 → A = 1 − 0.575750.
        (Falloff::A, 0.5, 0.424250),
        // B: (r² − vv)³/r⁶ = 0.0725³/0.35⁶ = 3.810781e-4/1.838266e-3 = 0.207303;
        //    ·3.133333 = 0.649550; ·0.2·5 → A = 1 − 0.649550.
        (Falloff::B, 0.2, 0.350450),
        // C: 4·(1 − 0.05/0.1225)·0.188 = 4·0.591837·0.188 = 0.445061; ·0.2·5 → 1 − 0.445061.
        (Falloff::C, 0.2, 0.554939),
        // D: 2·0.188 = 0.376; ·0.25·5 → A = 1 − 0.47.
        (Falloff::D, 0.25, 0.53),
    ];
    let mut failures = Failures::default();
    for (falloff, intensity, want) in cases {
        let got = hand_pixel(0.2, raw(0.35, falloff, 1, intensity));
        failures.byte(&format!("{falloff:?} r = 0.35"), got, want);
    }
    failures.finish();
}

/// r = 2.5 m, Δ = 1.5: vv = 2.26 < r² = 6.25, vn − β = 1.488,
/// (vn − β)/(ε + vv) = 1.488/2.27 = 0.655507.
#[test]
fn one_tap_by_hand_at_radius_2_5_for_every_falloff() {
    let cases = [
        // A: 0.655507·6.25·0.6 = 2.458150; ·0.05·5 → A = 1 − 0.614537.
        (Falloff::A, 0.05, 0.385463),
        // B: (6.25 − 2.26)³/2.5⁶ = 63.521199/244.140625 = 0.260183; ·0.655507 = 0.170552;
        //    ·0.5·5 → A = 1 − 0.426379.
        (Falloff::B, 0.5, 0.573621),
        // C: 4·(1 − 2.26/6.25)·1.488 = 4·0.6384·1.488 = 3.799757; ·0.025·5 → 1 − 0.474970.
        (Falloff::C, 0.025, 0.525030),
        // D: 2·1.488 = 2.976; ·0.05·5 → A = 1 − 0.744.
        (Falloff::D, 0.05, 0.256),
    ];
    let mut failures = Failures::default();
    for (falloff, intensity, want) in cases {
        let got = hand_pixel(1.5, raw(2.5, falloff, 1, intensity));
        failures.byte(&format!("{falloff:?} r = 2.5"), got, want);
    }
    failures.finish();
}

/// `A = max(0, 1 − S·intensity·5/s)`: the same one-tap S (falloff D, r = 0.35: S = 0.376)
/// with s = 1 and s = 2, at two intensities.
#[test]
fn one_tap_by_hand_scales_by_intensity_times_5_over_s() {
    let cases = [
        (1, 0.5, 1.0 - 0.376 * 0.5 * 5.0),       // 0.06
        (2, 0.5, 1.0 - 0.376 * 0.5 * 5.0 / 2.0), // 0.53
        (1, 0.1, 1.0 - 0.376 * 0.1 * 5.0),       // 0.812
        (2, 0.9, 1.0 - 0.376 * 0.9 * 5.0 / 2.0), // 0.154
        (1, 1.0, 0.0),                           // 1 − 1.88, clamped
    ];
    let mut failures = Failures::default();
    for (samples, intensity, want) in cases {
        let got = hand_pixel(0.2, raw(0.35, Falloff::D, samples, intensity));
        failures.byte(&format!("s = {samples}, intensity {intensity}"), got, want);
    }
    failures.finish();
}

/// β is subtracted from v·n: falloff C at r = 0.35 (4·(1 − vv/r²) = 2.367347) with
/// vn = 0.2 and intensity 0.2, so A = 1 − 2.367347·(0.2 − β).
#[test]
fn one_tap_by_hand_subtracts_the_bias() {
    let mut failures = Failures::default();
    for (bias, want) in [
        (0.0, 1.0 - 2.367347 * 0.2),   // 0.526531
        (0.1, 1.0 - 2.367347 * 0.1),   // 0.763265
        (0.15, 1.0 - 2.367347 * 0.05), // 0.881633
        (0.25, 1.0),                   // vn < β: no contribution
    ] {
        let s = Settings {
            bias,
            ..raw(0.35, Falloff::C, 1, 0.2)
        };
        failures.byte(&format!("bias {bias}"), hand_pixel(0.2, s), want);
    }
    // A and B divide the same vn − β by ε + vv = 0.06: β = 0.1 gives
    // A: 0.1/0.06·0.1225·0.6 = 0.1225; ·0.5·5 → A = 1 − 0.30625.
    let s = Settings {
        bias: 0.1,
        ..raw(0.35, Falloff::A, 1, 0.5)
    };
    failures.byte("falloff A, bias 0.1", hand_pixel(0.2, s), 0.69375);
    failures.finish();
}

/// ε = 0.01 m² dominates ε + vv when the tap is close: Δ = 0.05 at r = 0.35 gives
/// vv = 0.01 + 0.0025 = 0.0125, vn − β = 0.038, (vn − β)/(ε + vv) = 0.038/0.0225 = 1.688889.
#[test]
fn one_tap_by_hand_adds_epsilon_to_vv() {
    let mut failures = Failures::default();
    // A: 1.688889·0.1225·0.6 = 0.124133; ·1·5 → A = 1 − 0.620667.
    let got = hand_pixel(0.05, raw(0.35, Falloff::A, 1, 1.0));
    failures.byte("falloff A, close tap", got, 0.379333);
    // B: (0.1225 − 0.0125)³/0.35⁶ = 0.11³/1.838266e-3 = 0.724052; ·1.688889 = 1.222843;
    //    ·0.25·5 → A = 1 − 1.528561, clamped; ·0.1·5 → A = 1 − 0.611422.
    let got = hand_pixel(0.05, raw(0.35, Falloff::B, 1, 0.1));
    failures.byte("falloff B, close tap", got, 0.388578);
    failures.finish();
}

// ---------------------------------------------------------------------------------------
// The f64 oracle: DESIGN §3.1 and §3.3 for `use_mip: false`, `quad_filter: false`.
// ---------------------------------------------------------------------------------------

/// DESIGN §3.3's spiral turns τ for s = 1..=99, typed in from DESIGN (not the crate's table).
const DESIGN_SPIRAL_TURNS: [u32; 99] = [
    1, 1, 2, 3, 2, 5, 2, 3, 2, 3, //
    3, 5, 5, 3, 4, 7, 5, 5, 7, 9, //
    8, 5, 5, 7, 7, 7, 8, 5, 8, 11, //
    12, 7, 10, 13, 8, 11, 8, 7, 14, 11, //
    11, 13, 12, 13, 19, 17, 13, 11, 18, 19, //
    11, 11, 14, 17, 21, 15, 16, 17, 18, 13, //
    17, 11, 17, 19, 18, 25, 18, 19, 19, 29, //
    21, 19, 27, 31, 29, 21, 18, 17, 29, 31, //
    31, 23, 18, 25, 26, 25, 23, 19, 34, 19, //
    27, 21, 25, 39, 29, 17, 21, 27, 29,
];

/// A depth image, its projection, and the camera-space z the oracle reads from it.
struct Frame {
    w: usize,
    h: usize,
    depth: Vec<f32>,
    format: DepthFormat,
    p: Projection,
    z: Vec<f64>,
}

impl Frame {
    /// Converts the input with DESIGN §3.1's formulas, in f64 from the stored f32 values.
    /// The scenes below have no background (checked), so there is no clear value to handle.
    fn new(depth: Vec<f32>, w: usize, h: usize, format: DepthFormat, p: Projection) -> Frame {
        let perspective = p.entry(3, 2) != 0.0;
        // Every projection used here has [0, 1] clip depth: clip z = A·z + B.
        let (a, b) = (p.entry(2, 2), p.entry(2, 3));
        let z = depth
            .iter()
            .map(|&v| {
                let v = v as f64;
                match (format, perspective) {
                    (DepthFormat::Linear, _) => -v,
                    // z = c0/(d·c1 + c2), (c0, c1, c2) = (−B, 1, A).
                    (DepthFormat::Window, true) => -b / (v + a),
                    (DepthFormat::Window, false) => (v - b) / a,
                    (DepthFormat::Distance, _) => unreachable!("not used"),
                }
            })
            .collect::<Vec<_>>();
        assert!(z.iter().all(|&z| z < 0.0 && z > -1000.0), "no background");
        Frame {
            w,
            h,
            depth,
            format,
            p,
            z,
        }
    }

    fn z_at(&self, x: i64, y: i64) -> f64 {
        let x = x.clamp(0, self.w as i64 - 1) as usize;
        let y = y.clamp(0, self.h as i64 - 1) as usize;
        self.z[y * self.w + x]
    }

    fn perspective(&self) -> bool {
        self.p.entry(3, 2) != 0.0
    }

    /// View-space position of screen point (sx, sy) at camera-space z.
    fn position(&self, sx: f64, sy: f64, z: f64) -> DVec3 {
        let (w, h) = (self.w as f64, self.h as f64);
        let e = |r, c| self.p.entry(r, c);
        if self.perspective() {
            // DESIGN §3.1's pi = (−2/(W·P00), 2/(H·P11), (1 − P02)/P00, −(1 + P12)/P11).
            let x = sx * (-2.0 / (w * e(0, 0))) + (1.0 - e(0, 2)) / e(0, 0);
            let y = sy * (2.0 / (h * e(1, 1))) - (1.0 + e(1, 2)) / e(1, 1);
            DVec3::new(z * x, z * y, z)
        } else {
            // Affine in S: invert ndc.x = P00·x + P03 = 2·sx/W − 1 and
            // ndc.y = P11·y + P13 = 1 − 2·sy/H (rows downward).
            let x = (2.0 * sx / w - 1.0 - e(0, 3)) / e(0, 0);
            let y = (1.0 - 2.0 * sy / h - e(1, 3)) / e(1, 1);
            DVec3::new(x, y, z)
        }
    }

    /// Position of pixel (x, y)'s centre with its level-0 z (clamped to the image).
    fn pixel(&self, x: i64, y: i64) -> DVec3 {
        let z = self.z_at(x, y);
        let (cx, cy) = (x.clamp(0, self.w as i64 - 1), y.clamp(0, self.h as i64 - 1));
        self.position(cx as f64 + 0.5, cy as f64 + 0.5, z)
    }

    /// The raw visibility A of every pixel (DESIGN §3.3), in f64.
    fn oracle(&self, s: &Settings) -> Vec<f64> {
        let r = s.radius as f64;
        let r2 = r * r;
        let bias = s.bias as f64;
        let eps = 0.01;
        let samples = s.samples as usize;
        let turns = s.spiral_turns.unwrap_or(DESIGN_SPIRAL_TURNS[samples - 1]) as f64;
        let proj_scale = self.h as f64 * self.p.entry(1, 1) / 2.0;
        let tau = std::f64::consts::TAU;
        let mut out = vec![0.0; self.w * self.h];
        for y in 0..self.h as i64 {
            for x in 0..self.w as i64 {
                let c = self.pixel(x, y);
                // Fine derivatives within the 2×2 quad (quads start at even x and y).
                let dx = self.pixel(x | 1, y) - self.pixel(x & !1, y);
                let dy = self.pixel(x, y | 1) - self.pixel(x, y & !1);
                let n = dy.cross(dx).normalize();
                let (xu, yu) = (x as u32, y as u32);
                let hash = (3u32.wrapping_mul(xu)) ^ yu.wrapping_add(xu.wrapping_mul(yu));
                let phi = tau * hash.wrapping_mul(0x976F_C894) as f64 / 4_294_967_296.0;
                let disk = if self.perspective() {
                    -proj_scale * r / c.z
                } else {
                    proj_scale * r
                };
                let mut sum = 0.0;
                for i in 0..samples {
                    let alpha = (i as f64 + 0.5) / samples as f64;
                    let theta = alpha * turns * tau + phi;
                    let ss_r = alpha * disk;
                    let tx = x + (ss_r * theta.cos()).trunc() as i64;
                    let ty = y + (ss_r * theta.sin()).trunc() as i64;
                    // mip off: level 0 at the tap pixel, clamped; Q at that pixel's centre.
                    let v = self.pixel(tx, ty) - c;
                    let (vv, vn) = (v.dot(v), v.dot(n));
                    let inside = if vv < r2 { 1.0 } else { 0.0 };
                    sum += match s.falloff {
                        Falloff::A => inside * ((vn - bias) / (eps + vv)).max(0.0) * r2 * 0.6,
                        Falloff::B => (r2 - vv).max(0.0).powi(3) * ((vn - bias) / (eps + vv)).max(0.0),
                        Falloff::C => 4.0 * (1.0 - vv / r2).max(0.0) * (vn - bias).max(0.0),
                        Falloff::D => 2.0 * inside * (vn - bias).max(0.0),
                    };
                }
                if s.falloff == Falloff::B {
                    sum /= r2 * r2 * r2;
                }
                out[(y as usize) * self.w + x as usize] =
                    (1.0 - sum * s.intensity as f64 * 5.0 / samples as f64).max(0.0);
            }
        }
        out
    }

    fn raw_visibility(&self, s: Settings) -> Vec<u8> {
        raw_visibility(&self.depth, self.w, self.h, self.format, &self.p, s)
    }
}

/// How far the crate's bytes are from `round(255·A)` of the oracle, in steps of 1/255.
struct Agreement {
    /// Pixels with |byte − 255·A| > 1 (a step plus the rounding).
    outliers: usize,
    /// Mean |byte − 255·A| (about ¼ from the rounding alone).
    mean: f64,
    /// Largest |byte − 255·A|.
    worst: f64,
    /// Oracle pixels strictly inside (0.02, 0.98): how much of the image the test sees.
    partial: usize,
    pixels: usize,
}

impl std::fmt::Display for Agreement {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} of {} pixels over a step off, mean {:.3} steps, worst {:.2} steps ({} partial)",
            self.outliers, self.pixels, self.mean, self.worst, self.partial
        )
    }
}

fn agreement(got: &[u8], want: &[f64]) -> Agreement {
    let d: Vec<f64> = got
        .iter()
        .zip(want)
        .map(|(&g, &a)| (g as f64 - 255.0 * a).abs())
        .collect();
    Agreement {
        outliers: d.iter().filter(|&&d| d > 1.0).count(),
        mean: d.iter().sum::<f64>() / d.len() as f64,
        worst: d.iter().cloned().fold(0.0, f64::max),
        partial: want.iter().filter(|&&a| a > 0.02 && a < 0.98).count(),
        pixels: d.len(),
    }
}

/// Tolerance: at most 0.5 % of the pixels more than one step off (a tap offset that f32 and
/// f64 truncate to different pixels), the mean within 0.3 steps (rounding alone gives at
/// most ¼ on average), and 5 % of the image partially occluded so that the comparison means
/// something. On this crate all pixels have agreed to within the rounding (≤ ½ step).
fn check_oracle(failures: &mut Failures, what: &str, frame: &Frame, s: Settings) {
    let got = frame.raw_visibility(s);
    let want = frame.oracle(&s);
    let a = agreement(&got, &want);
    assert!(
        a.partial * 20 >= a.pixels,
        "{what}: only {} of {} pixels partially occluded; the scene tests too little",
        a.partial,
        a.pixels
    );
    failures.check(a.outliers * 200 <= a.pixels && a.mean <= 0.3, || {
        format!("{what}: crate vs DESIGN oracle: {a}")
    });
}

const W: usize = 96;
const H: usize = 72;

/// A sphere and a box on a floor in front of a wall: creases, contacts and curvature, so
/// that A spans (0, 1). No background anywhere.
fn shapes() -> [Shape; 4] {
    [
        floor(),
        Shape::Plane {
            point: DVec3::new(0.0, 0.0, -2.0),
            normal: DVec3::Z,
        },
        Shape::Sphere {
            centre: DVec3::new(-0.3, 0.45, -0.6),
            radius: 0.45,
        },
        Shape::Aabb {
            min: DVec3::new(0.35, 0.0, -1.4),
            max: DVec3::new(1.0, 0.7, -0.8),
        },
    ]
}

/// The scene through a 60° perspective, as window depth.
fn perspective_frame() -> Frame {
    let p = Projection::perspective(60f64.to_radians(), W as f64 / H as f64, 0.1, 100.0).unwrap();
    let cam = Camera::look_at(DVec3::new(-0.5, 1.4, 2.0), DVec3::new(0.1, 0.35, -0.9), p);
    Frame::new(render(&shapes(), &cam, W, H), W, H, DepthFormat::Window, p)
}

/// The scene through an orthographic camera 3 m tall, as window depth.
fn orthographic_frame() -> Frame {
    let p = Projection::orthographic(3.0, W as f64 / H as f64, 0.0, 20.0, false).unwrap();
    let cam = Camera::look_at(DVec3::new(1.2, 2.5, 3.5), DVec3::new(0.1, 0.3, -0.9), p);
    Frame::new(render(&shapes(), &cam, W, H), W, H, DepthFormat::Window, p)
}

/// Intensities per falloff that keep A in (0, 1) over much of the image: A, C and D sum
/// unnormalised vn terms that grow with r.
fn intensity(falloff: Falloff, radius: f32) -> f32 {
    match (falloff, radius < 1.0) {
        (Falloff::B, true) => 0.5,
        (Falloff::B, false) => 1.0,
        (_, true) => 1.5,
        (_, false) => 0.15,
    }
}

#[test]
fn oracle_agrees_for_every_falloff_at_0_35_and_2_5_m() {
    let mut failures = Failures::default();
    for (name, frame) in [
        ("perspective", perspective_frame()),
        ("orthographic", orthographic_frame()),
    ] {
        for falloff in Falloff::ALL {
            for radius in [0.35, 2.5] {
                let s = raw(radius, falloff, 11, intensity(falloff, radius));
                let what = format!("{name} {falloff:?} r = {radius}");
                check_oracle(&mut failures, &what, &frame, s);
            }
        }
    }
    failures.finish();
}

#[test]
fn oracle_agrees_across_intensities_and_sample_counts() {
    let frame = perspective_frame();
    let mut failures = Failures::default();
    for (falloff, samples, intensity) in [
        (Falloff::B, 1, 0.3),
        (Falloff::D, 1, 0.1),
        (Falloff::B, 2, 0.5),
        (Falloff::D, 2, 0.2),
        (Falloff::B, 6, 0.6),
        (Falloff::D, 6, 0.3),
        (Falloff::B, 16, 1.6),
        (Falloff::D, 16, 0.5),
        (Falloff::B, 20, 0.25),
        (Falloff::D, 20, 0.25),
    ] {
        let s = raw(1.2, falloff, samples, intensity);
        let what = format!("{falloff:?} s = {samples} intensity {intensity}");
        check_oracle(&mut failures, &what, &frame, s);
    }
    failures.finish();
}

#[test]
fn oracle_agrees_across_biases() {
    let frame = orthographic_frame();
    let mut failures = Failures::default();
    for bias in [0.0, 0.05, 0.15] {
        for falloff in Falloff::ALL {
            let s = Settings {
                bias,
                ..raw(0.6, falloff, 11, 0.4)
            };
            check_oracle(&mut failures, &format!("{falloff:?} bias {bias}"), &frame, s);
        }
    }
    failures.finish();
}

/// Every entry of DESIGN's spiral-turns table, on a small linear-depth image.
#[test]
fn oracle_agrees_for_every_sample_count() {
    const W: usize = 24;
    const H: usize = 18;
    let p = Projection::perspective(60f64.to_radians(), W as f64 / H as f64, 0.1, 100.0).unwrap();
    let cam = Camera::look_at(DVec3::new(-0.5, 1.4, 2.0), DVec3::new(0.1, 0.35, -0.9), p);
    let window = Frame::new(render(&shapes(), &cam, W, H), W, H, DepthFormat::Window, p);
    let linear = window.z.iter().map(|&z| -z as f32).collect();
    let frame = Frame::new(linear, W, H, DepthFormat::Linear, p);
    let mut failures = Failures::default();
    for samples in 1..=99 {
        let s = raw(1.0, Falloff::B, samples, 1.0);
        let got = frame.raw_visibility(s);
        let a = agreement(&got, &frame.oracle(&s));
        // 432 pixels: two may sit on a truncation boundary.
        failures.check(a.outliers <= 2 && a.mean <= 0.35, || {
            format!("s = {samples}: {a}")
        });
    }
    failures.finish();
}
