//! Analytic scenes ray-cast into depth images for the tests.

#![allow(dead_code)]

use glam::{DMat4, DVec3};
use sao::{DepthFormat, DepthImage, Isa, IsaKind, Projection, Sao, Settings};

/// A primitive of a test scene, in world space.
#[derive(Debug, Clone, Copy)]
pub enum Shape {
    /// Infinite plane through `point` with `normal` (either side is hit).
    Plane { point: DVec3, normal: DVec3 },
    /// Axis-aligned box.
    Aabb { min: DVec3, max: DVec3 },
    /// Sphere.
    Sphere { centre: DVec3, radius: f64 },
}

fn hit(shape: &Shape, o: DVec3, d: DVec3) -> Option<f64> {
    match *shape {
        Shape::Plane { point, normal } => {
            let denom = normal.dot(d);
            if denom.abs() < 1e-12 {
                return None;
            }
            let t = normal.dot(point - o) / denom;
            (t > 0.0).then_some(t)
        }
        Shape::Aabb { min, max } => {
            let inv = d.recip();
            let t0 = (min - o) * inv;
            let t1 = (max - o) * inv;
            let tmin = t0.min(t1).max_element();
            let tmax = t0.max(t1).min_element();
            (tmax >= tmin.max(0.0) && tmin > 0.0).then_some(tmin)
        }
        Shape::Sphere { centre, radius } => {
            let oc = o - centre;
            let a = d.dot(d);
            let b = oc.dot(d);
            let c = oc.dot(oc) - radius * radius;
            let disc = b * b - a * c;
            if disc < 0.0 {
                return None;
            }
            let t = (-b - disc.sqrt()) / a;
            (t > 0.0).then_some(t)
        }
    }
}

/// A camera: world→view matrix and projection.
#[derive(Debug, Clone, Copy)]
pub struct Camera {
    pub view: DMat4,
    pub projection: Projection,
}

impl Camera {
    pub fn look_at(eye: DVec3, target: DVec3, projection: Projection) -> Camera {
        // Right-handed look-at: the camera's −Z points at the target, +Y up.
        let f = (target - eye).normalize();
        let r = f.cross(DVec3::Y).normalize();
        let u = r.cross(f);
        let view = DMat4::from_cols(
            glam::DVec4::new(r.x, u.x, -f.x, 0.0),
            glam::DVec4::new(r.y, u.y, -f.y, 0.0),
            glam::DVec4::new(r.z, u.z, -f.z, 0.0),
            glam::DVec4::new(-r.dot(eye), -u.dot(eye), f.dot(eye), 1.0),
        );
        Camera { view, projection }
    }

    pub fn identity(projection: Projection) -> Camera {
        Camera {
            view: DMat4::IDENTITY,
            projection,
        }
    }

    /// Pixel and window depth of a world point.
    pub fn pixel_of(&self, world: DVec3, w: usize, h: usize) -> (usize, usize) {
        let p = self.view.transform_point3(world);
        let (s, _) = self.projection.project(p, w as u32, h as u32);
        (s[0].floor() as usize, s[1].floor() as usize)
    }
}

/// Window depth of the first hit per pixel centre; the clear depth where nothing is hit.
pub fn render(shapes: &[Shape], cam: &Camera, w: usize, h: usize) -> Vec<f32> {
    let inv = cam.view.inverse();
    let mut out = vec![cam.projection.clear_depth(); w * h];
    for y in 0..h {
        for x in 0..w {
            let (o, d) = cam
                .projection
                .view_ray([x as f64 + 0.5, y as f64 + 0.5], w as u32, h as u32);
            let (wo, wd) = (inv.transform_point3(o), inv.transform_vector3(d));
            let t = shapes
                .iter()
                .filter_map(|s| hit(s, wo, wd))
                .fold(f64::INFINITY, f64::min);
            if t.is_finite() {
                let d = cam.projection.depth_from_z(o.z - t);
                // Beyond the far plane or before the near plane nothing is drawn.
                if (0.0..=1.0).contains(&d) {
                    out[y * w + x] = d as f32;
                }
            }
        }
    }
    out
}

/// Runs SAO on window depth.
pub fn run(depth: &[f32], w: usize, h: usize, projection: &Projection, settings: Settings) -> Sao {
    let mut sao = Sao::new(settings).expect("valid settings");
    sao.compute(
        &DepthImage::new(depth, w, h, DepthFormat::Window).unwrap(),
        projection,
    )
    .expect("compute");
    sao
}

/// A 60° perspective for a w×h image.
pub fn perspective(w: usize, h: usize) -> Projection {
    Projection::perspective(60f64.to_radians(), w as f64 / h as f64, 0.1, 200.0).unwrap()
}

/// The floor y = 0.
pub fn floor() -> Shape {
    Shape::Plane {
        point: DVec3::ZERO,
        normal: DVec3::Y,
    }
}

/// Mean of `v` over column `x`, rows `rows`.
pub fn column_mean(v: &[f32], w: usize, x: usize, rows: std::ops::Range<usize>) -> f32 {
    let n = rows.len() as f32;
    rows.map(|y| v[y * w + x]).sum::<f32>() / n
}

/// Tiny deterministic generator (xorshift64*) for random inputs.
pub struct Rng(pub u64);

impl Rng {
    pub fn next_f32(&mut self) -> f32 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        ((self.0.wrapping_mul(0x2545F4914F6CDD1D) >> 40) as f32) / (1u64 << 24) as f32
    }
}

/// The instruction sets this CPU runs, for a test that compares them. Once per test (by its
/// thread's name) it prints which ran and which this CPU lacks, on stderr past the test
/// harness's capture, so that `cargo test` shows it. `SAO_REQUIRE_ISA=avx512,avx2` makes a
/// listed set that this CPU lacks fail the test instead: CI sets it from the CPU's flags.
pub fn isas_under_test() -> Vec<Isa> {
    use std::io::Write;
    use std::sync::Mutex;
    static REPORTED: Mutex<Vec<String>> = Mutex::new(Vec::new());
    let test = std::thread::current().name().unwrap_or("a test").to_string();
    let available = Isa::available();
    if let Ok(required) = std::env::var("SAO_REQUIRE_ISA") {
        for name in required.split(',').map(str::trim).filter(|n| !n.is_empty()) {
            let kind = IsaKind::from_name(name).unwrap_or_else(|| {
                panic!("SAO_REQUIRE_ISA names {name:?}; known: reference, portable, avx2, avx512")
            });
            assert!(
                kind.is_available(),
                "{test}: SAO_REQUIRE_ISA requires {name}, which this CPU does not run: its kernels went untested"
            );
        }
    }
    let mut reported = REPORTED.lock().unwrap_or_else(|e| e.into_inner());
    if !reported.contains(&test) {
        let ran: Vec<&str> = available.iter().map(|i| i.name()).collect();
        let lacking: Vec<&str> = IsaKind::ALL
            .into_iter()
            .filter(|k| !k.is_available())
            .map(IsaKind::name)
            .collect();
        let lacking = if lacking.is_empty() {
            "none".to_string()
        } else {
            lacking.join(", ")
        };
        // Straight to stderr: the harness captures only print!/eprint!.
        let _ = writeln!(
            std::io::stderr(),
            "{test}: compared instruction sets {}; not on this CPU (untested): {lacking}",
            ran.join(", ")
        );
        reported.push(test);
    }
    available
}
