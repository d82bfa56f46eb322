//! GPU equals CPU: every pass of sao-wgpu against the `sao` reference, on the adapter found
//! (CI: Mesa lavapipe with `WGPU_BACKEND=vulkan`).
//!
//! Tolerances (DESIGN.md §5, as the issue states them): camera-space z and every pyramid
//! level to relative 1e-6; raw visibility and the output of each blur max |Δ| ≤ 2/255 and
//! mean |Δ| ≤ 0.25/255; keys exact. Without an adapter the tests say so and pass, unless
//! `SAO_REQUIRE_GPU=1`, where they fail. One device is shared by all tests (creating one
//! per test is slow on lavapipe); each test takes its own context on it.

use glam::{DVec3, Mat4};
use sao::{ClipDepth, DepthFormat, DepthImage, Falloff, Frame, Intrinsics, Projection, Sao, Settings};
use sao_wgpu::{Error, GpuSao, SaoFrame, SaoPass, SaoPassDescriptor};

const MAX_DIFF: u32 = 2;
const MEAN_DIFF: f64 = 0.25;
const Z_REL: f32 = 1e-6;
/// Temporal history: z bits within this many ulps (relative 1e-6 is about 8 ulps).
const HISTORY_Z_ULPS: u32 = 16;
/// Temporal history: the fraction of pixels whose frame counts may differ.
const HISTORY_FRAMES_DIFFER: f64 = 0.001;

fn gpu() -> Option<GpuSao> {
    GpuSao::for_test()
}

// ---------------------------------------------------------------------------------------
// Scenes, ray-cast in view space.

#[derive(Clone, Copy)]
enum Shape {
    /// Points p with n·p = d (seen from either side).
    Plane {
        n: DVec3,
        d: f64,
    },
    Box {
        min: DVec3,
        max: DVec3,
    },
}

impl Shape {
    fn plane(point: DVec3, normal: DVec3) -> Shape {
        let n = normal.normalize();
        Shape::Plane { n, d: n.dot(point) }
    }

    /// The shape moved by `d`.
    fn translated(&self, d: DVec3) -> Shape {
        match *self {
            Shape::Plane { n, d: offset } => Shape::Plane {
                n,
                d: offset + n.dot(d),
            },
            Shape::Box { min, max } => Shape::Box {
                min: min + d,
                max: max + d,
            },
        }
    }

    fn hit(&self, o: DVec3, dir: DVec3) -> Option<f64> {
        match *self {
            Shape::Plane { n, d } => {
                let denom = n.dot(dir);
                let t = (d - n.dot(o)) / denom;
                (denom.abs() > 1e-12 && t > 1e-9).then_some(t)
            }
            Shape::Box { min, max } => {
                let (mut lo, mut hi) = (0.0f64, f64::INFINITY);
                for a in 0..3 {
                    let inv = 1.0 / dir[a];
                    let (t0, t1) = ((min[a] - o[a]) * inv, (max[a] - o[a]) * inv);
                    lo = lo.max(t0.min(t1));
                    hi = hi.min(t0.max(t1));
                }
                (lo <= hi && lo > 1e-9).then_some(lo)
            }
        }
    }
}

fn planes() -> Vec<Shape> {
    vec![
        Shape::plane(DVec3::new(0.0, -1.0, 0.0), DVec3::Y),
        Shape::plane(DVec3::new(0.0, 0.0, -9.0), DVec3::Z),
    ]
}

fn crease() -> Vec<Shape> {
    // A floor meeting an oblique wall: a concave crease across the image.
    vec![
        Shape::plane(DVec3::new(0.0, -1.0, 0.0), DVec3::new(0.0, 1.0, 0.15)),
        Shape::plane(DVec3::new(1.0, 0.0, -5.0), DVec3::new(-0.6, 0.1, 0.8)),
    ]
}

fn boxes() -> Vec<Shape> {
    let b = |x: f64, z: f64, s: f64, h: f64| Shape::Box {
        min: DVec3::new(x - s, -1.0, z - s),
        max: DVec3::new(x + s, -1.0 + h, z + s),
    };
    vec![
        Shape::plane(DVec3::new(0.0, -1.0, 0.0), DVec3::Y),
        Shape::plane(DVec3::new(0.0, 0.0, -12.0), DVec3::Z),
        b(-1.2, -5.0, 0.6, 1.5),
        b(0.9, -4.0, 0.4, 0.8),
        b(0.2, -7.0, 1.0, 2.5),
        Shape::Box {
            min: DVec3::new(-3.0, 1.2, -6.0),
            max: DVec3::new(3.0, 1.6, -3.5),
        },
    ]
}

/// Depth of `shapes` seen through `p` at w×h in `format`; no hit (or beyond `far`) is
/// background.
fn render(shapes: &[Shape], p: &Projection, w: usize, h: usize, format: DepthFormat, far: f64) -> Vec<f32> {
    let mut out = Vec::with_capacity(w * h);
    for y in 0..h {
        for x in 0..w {
            let s = [x as f64 + 0.5, y as f64 + 0.5];
            let (o, dir) = p.view_ray(s, w as u32, h as u32);
            let t = shapes
                .iter()
                .filter_map(|sh| sh.hit(o, dir))
                .fold(f64::INFINITY, f64::min);
            let point = o + dir * t;
            let hit = t.is_finite() && -point.z < far;
            out.push(match (format, hit) {
                (DepthFormat::Window, false) => p.clear_depth(),
                (_, false) => 0.0,
                (DepthFormat::Window, true) => p.depth_from_z(point.z) as f32,
                (DepthFormat::Linear, true) => -point.z as f32,
                (DepthFormat::Distance, true) => (point - o).length() as f32,
            });
        }
    }
    out
}

/// Linear depth in [1, 9] m from a fixed-seed LCG, 10 % of pixels missing (0).
fn random_depth(w: usize, h: usize, seed: u64) -> Vec<f32> {
    let mut state = seed;
    (0..w * h)
        .map(|_| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let u = (state >> 40) as f32 / (1u64 << 24) as f32;
            if u < 0.1 {
                0.0
            } else {
                1.0 + 8.0 * (u - 0.1) / 0.9
            }
        })
        .collect()
}

fn standard(w: usize, h: usize) -> Projection {
    Projection::perspective(60f64.to_radians(), w as f64 / h as f64, 0.1, 100.0).unwrap()
}

fn projections(w: usize, h: usize) -> Vec<(&'static str, Projection)> {
    let aspect = w as f64 / h as f64;
    let fovy = 60f64.to_radians();
    let gl = {
        let (n, f) = (0.1, 100.0);
        let t = 1.0 / (fovy / 2.0).tan();
        glam::DMat4::from_cols(
            glam::DVec4::new(t / aspect, 0.0, 0.0, 0.0),
            glam::DVec4::new(0.0, t, 0.0, 0.0),
            glam::DVec4::new(0.0, 0.0, (f + n) / (n - f), -1.0),
            glam::DVec4::new(0.0, 0.0, 2.0 * f * n / (n - f), 0.0),
        )
    };
    let k = Intrinsics {
        fx: 0.9 * w as f64,
        fy: 0.85 * w as f64,
        cx: 0.47 * w as f64,
        cy: 0.55 * h as f64,
        width: w as u32,
        height: h as u32,
    };
    vec![
        ("standard", standard(w, h)),
        (
            "reversed",
            Projection::perspective_reversed(fovy, aspect, 0.1, 100.0).unwrap(),
        ),
        (
            "infinite",
            Projection::perspective_infinite(fovy, aspect, 0.1).unwrap(),
        ),
        (
            "infinite reversed",
            Projection::perspective_infinite_reversed(fovy, aspect, 0.1).unwrap(),
        ),
        (
            "opengl",
            Projection::from_matrix_f64(gl, ClipDepth::NegOneToOne).unwrap(),
        ),
        (
            "intrinsics",
            Projection::from_intrinsics(&k, 0.1, 100.0, false).unwrap(),
        ),
        (
            "orthographic",
            Projection::orthographic(6.0, aspect, 0.5, 50.0, false).unwrap(),
        ),
        (
            "orthographic reversed",
            Projection::orthographic(6.0, aspect, 0.5, 50.0, true).unwrap(),
        ),
    ]
}

// ---------------------------------------------------------------------------------------
// Comparison.

/// max and mean |Δ| of two 8-bit images, in 1/255 units.
fn byte_diff(gpu: &[u8], cpu: &[u8]) -> (u32, f64, usize) {
    assert_eq!(gpu.len(), cpu.len());
    let mut max = 0;
    let mut sum = 0u64;
    let mut worst = 0;
    for (i, (&a, &b)) in gpu.iter().zip(cpu).enumerate() {
        let d = (a as i32 - b as i32).unsigned_abs();
        if d > max {
            max = d;
            worst = i;
        }
        sum += d as u64;
    }
    (max, sum as f64 / gpu.len().max(1) as f64, worst)
}

/// What the CPU reference's images of a case must show before GPU == CPU on them proves
/// anything: at least `occluded` of the pixels below [`OCCLUDED_BELOW`] and at least `lit`
/// fully lit (255), in the raw, horizontally blurred and final images alike. Parity holds
/// the GPU's images within 2/255 of these, so neither side can be all white (or all dark).
#[derive(Clone, Copy, Debug)]
struct Expect {
    occluded: f64,
    lit: f64,
}

/// "Occluded": visibility below 0.9 (230/255).
const OCCLUDED_BELOW: u8 = 230;

/// Every scene here unless its case says otherwise: ≥ 1 % of the pixels occluded (every
/// scene case measures 1.5–60 %; the planes' final image is the lowest) and ≥ 1 % fully lit.
const OCCLUDED_AND_LIT: Expect = Expect {
    occluded: 0.01,
    lit: 0.01,
};

impl Expect {
    /// Panics unless `bytes` (the CPU's `pass` image of case `name`) meets the expectation;
    /// returns the fractions for the summary line.
    fn assert_holds(&self, name: &str, pass: &str, bytes: &[u8]) -> String {
        let n = bytes.len().max(1) as f64;
        let occluded = bytes.iter().filter(|&&b| b < OCCLUDED_BELOW).count() as f64 / n;
        let lit = bytes.iter().filter(|&&b| b == 255).count() as f64 / n;
        assert!(
            occluded >= self.occluded && lit >= self.lit,
            "{name}: the CPU's {pass} image has {:.1} % of pixels below {OCCLUDED_BELOW}/255 and \
             {:.1} % at 255; the case needs ≥ {:.1} % and ≥ {:.1} %, or parity on it proves little",
            100.0 * occluded,
            100.0 * lit,
            100.0 * self.occluded,
            100.0 * self.lit
        );
        format!(
            " [{pass} {:.0} % occluded, {:.0} % lit]",
            100.0 * occluded,
            100.0 * lit
        )
    }
}

/// [`check_expecting`] with [`OCCLUDED_AND_LIT`].
fn check(
    gpu: &mut GpuSao,
    name: &str,
    image: &DepthImage<'_>,
    p: &Projection,
    settings: &Settings,
) -> String {
    check_expecting(gpu, name, image, p, settings, OCCLUDED_AND_LIT)
}

/// Runs `settings` on both paths and checks every pass against the CPU's accessors (z
/// pyramid, keys, `raw_visibility()`, `blurred_h()`, and `visibility_u8()` against the
/// R8Unorm target's bytes), and that the case is not trivial (`expect`); returns a one-line
/// summary.
fn check_expecting(
    gpu: &mut GpuSao,
    name: &str,
    image: &DepthImage<'_>,
    p: &Projection,
    settings: &Settings,
    expect: Expect,
) -> String {
    let mut cpu = Sao::new(*settings).unwrap();
    cpu.compute(image, p).unwrap();
    let frame = gpu.compute_with_intermediates(image, p, settings).unwrap();
    let line = compare(name, &frame, &cpu, expect);
    eprintln!("{line}");
    line
}

/// Checks a GPU frame (read back with its intermediates) against the CPU context that ran
/// the same frame: the z pyramid (and the full-size z), keys, `raw_visibility()`,
/// `blurred_h()`, with half resolution `half_visibility_u8()`, and `visibility_u8()`
/// against the R8Unorm target's bytes; with temporal accumulation the history (see
/// [`compare_history`]); and that the case is not trivial (`expect`). Returns a one-line
/// summary.
fn compare(name: &str, frame: &sao_wgpu::GpuFrame, cpu: &Sao, expect: Expect) -> String {
    let g = frame.intermediates.as_ref().unwrap();
    let (w, h) = cpu.size();
    let (ww, _) = cpu.working_size();
    assert_eq!((frame.width, frame.height), (w, h));

    let mut z_rel = 0.0f32;
    let full_z = [(usize::MAX, &g.z.z[..], cpu.z(), g.z.width)];
    let levels = g.pyramid.iter().enumerate().map(|(level, gl)| {
        assert_eq!(
            (gl.width, gl.height),
            cpu.pyramid().size(level),
            "{name}: level {level} size"
        );
        (level, &gl.z[..], cpu.pyramid().level(level), gl.width)
    });
    for (level, gz, cz, lw) in full_z.into_iter().chain(levels) {
        assert_eq!(gz.len(), cz.len(), "{name}: z level {level} size");
        for (i, (&a, &b)) in gz.iter().zip(cz).enumerate() {
            let rel = (a - b).abs() / b.abs();
            assert!(
                rel <= Z_REL,
                "{name}: z level {level} (MAX: full size) texel ({}, {}): gpu {a} cpu {b} (rel {rel:e})",
                i % lw,
                i / lw
            );
            z_rel = z_rel.max(rel);
        }
    }
    if let Some(i) = g.keys.iter().zip(cpu.keys()).position(|(a, b)| a != b) {
        panic!(
            "{name}: key at ({}, {}): gpu {} cpu {}",
            i % ww,
            i / ww,
            g.keys[i],
            cpu.keys()[i]
        );
    }
    let mut line = format!("{name}: z rel {z_rel:.1e}, keys exact");
    let mut images = vec![
        ("raw", &g.raw_visibility[..], cpu.raw_visibility(), ww),
        ("blur_h", &g.blurred_h[..], cpu.blurred_h(), ww),
    ];
    if cpu.settings().half_resolution {
        images.push(("half", &g.half_visibility[..], cpu.half_visibility_u8(), ww));
    }
    images.push(("final", &frame.visibility[..], cpu.visibility_u8(), w));
    for &(pass, gpu_bytes, cpu_bytes, iw) in &images {
        let (max, mean, worst) = byte_diff(gpu_bytes, cpu_bytes);
        line += &format!(", {pass} max {max} mean {mean:.4}");
        assert!(
            max <= MAX_DIFF && mean <= MEAN_DIFF,
            "{name}: {pass} max |Δ| {max}/255 (worst at ({}, {}): gpu {} cpu {}), mean {mean:.4}/255; \
             tolerance max {MAX_DIFF}, mean {MEAN_DIFF}",
            worst % iw,
            worst / iw,
            gpu_bytes[worst],
            cpu_bytes[worst]
        );
    }
    if cpu.settings().temporal {
        line += &compare_history(name, &g.history, cpu.history(), w);
    } else {
        assert!(
            g.history.is_empty(),
            "{name}: a history without temporal accumulation"
        );
    }
    // GPU == CPU on a scene that is all background, or never occluded, would prove little.
    for &(pass, _, bytes, _) in &images {
        line += &expect.assert_holds(name, pass, bytes);
    }
    line
}

/// Temporal accumulation's history, GPU against CPU: each texel's z bits within
/// [`HISTORY_Z_ULPS`] (they are CSZ's z, equal to relative 1e-6), its frame count equal at
/// all but [`HISTORY_FRAMES_DIFFER`] of the pixels (a reprojected z that lands within a
/// rounding of the rejection threshold may be kept on one side and not the other), and its
/// 16-bit visibility within the 8-bit tolerance: max |Δ| ≤ 2/255, mean ≤ 0.25/255.
fn compare_history(name: &str, gpu: &[sao::HistoryTexel], cpu: &[sao::HistoryTexel], w: usize) -> String {
    assert_eq!(gpu.len(), cpu.len(), "{name}: history size");
    let mut frames_differ = 0;
    let (mut max, mut sum) = (0.0f32, 0.0f64);
    let mut max_ulps = 0u32;
    for (i, (a, b)) in gpu.iter().zip(cpu).enumerate() {
        let ulps = (a.z_bits as i64 - b.z_bits as i64).unsigned_abs() as u32;
        max_ulps = max_ulps.max(ulps);
        assert!(
            ulps <= HISTORY_Z_ULPS,
            "{name}: history z at ({}, {}): gpu {} cpu {}",
            i % w,
            i / w,
            a.z(),
            b.z()
        );
        if a.frames() != b.frames() {
            frames_differ += 1;
        }
        let d = (a.visibility() - b.visibility()).abs() * 255.0;
        max = max.max(d);
        sum += d as f64;
    }
    let n = gpu.len().max(1);
    let mean = sum / n as f64;
    let differ = frames_differ as f64 / n as f64;
    assert!(
        differ <= HISTORY_FRAMES_DIFFER,
        "{name}: history frame counts differ at {frames_differ} of {n} pixels"
    );
    assert!(
        max <= MAX_DIFF as f32 && mean <= MEAN_DIFF,
        "{name}: history visibility max |Δ| {max}/255, mean {mean:.4}/255; tolerance max {MAX_DIFF}, mean {MEAN_DIFF}"
    );
    format!(", history z ≤ {max_ulps} ulp, frames differ at {frames_differ}, visibility max {max:.3} mean {mean:.4}")
}

fn scene_image(shapes: &[Shape], p: &Projection, w: usize, h: usize, format: DepthFormat) -> Vec<f32> {
    render(shapes, p, w, h, format, 90.0)
}

// ---------------------------------------------------------------------------------------
// Cases.

#[test]
fn analytic_planes_and_crease() {
    let Some(mut g) = gpu() else { return };
    let (w, h) = (96, 64);
    let p = standard(w, h);
    for (name, shapes) in [("planes", planes()), ("crease", crease()), ("boxes", boxes())] {
        let depth = scene_image(&shapes, &p, w, h, DepthFormat::Window);
        let image = DepthImage::new(&depth, w, h, DepthFormat::Window).unwrap();
        check(&mut g, name, &image, &p, &Settings::pc());
    }
}

#[test]
fn builtin_scene_640x360() {
    let Some(mut g) = gpu() else { return };
    let (scene, camera) = sao_scene::Scene::builtin();
    let tracer = sao_scene::Tracer::new(&scene);
    let view = camera.view(640, 360).unwrap();
    let frame = sao_scene::render(&tracer, &view);
    let image = DepthImage::new(&frame.depth, 640, 360, DepthFormat::Window).unwrap();
    check(
        &mut g,
        "builtin scene 640x360",
        &image,
        &view.projection,
        &Settings::pc(),
    );
    let image = DepthImage::new(&frame.linear_depth, 640, 360, DepthFormat::Linear).unwrap();
    let s = Settings {
        radius: 0.5,
        falloff: Falloff::C,
        ..Settings::pc()
    };
    check(
        &mut g,
        "builtin scene 640x360, linear, r 0.5, falloff C",
        &image,
        &view.projection,
        &s,
    );
}

#[test]
fn every_projection() {
    let Some(mut g) = gpu() else { return };
    let (w, h) = (80, 56);
    for (name, p) in projections(w, h) {
        let depth = scene_image(&boxes(), &p, w, h, DepthFormat::Window);
        let image = DepthImage::new(&depth, w, h, DepthFormat::Window).unwrap();
        check(&mut g, &format!("projection {name}"), &image, &p, &Settings::pc());
    }
}

#[test]
fn linear_and_distance_inputs() {
    let Some(mut g) = gpu() else { return };
    let (w, h) = (80, 56);
    for (name, p) in [("standard", standard(w, h)), projections(w, h).pop().unwrap()] {
        for format in [DepthFormat::Linear, DepthFormat::Distance] {
            let depth = scene_image(&boxes(), &p, w, h, format);
            let image = DepthImage::new(&depth, w, h, format).unwrap();
            check(
                &mut g,
                &format!("{} {name}", format.name()),
                &image,
                &p,
                &Settings::pc(),
            );
        }
    }
}

#[test]
fn all_falloffs() {
    let Some(mut g) = gpu() else { return };
    let (w, h) = (80, 56);
    let p = standard(w, h);
    let depth = scene_image(&boxes(), &p, w, h, DepthFormat::Window);
    let image = DepthImage::new(&depth, w, h, DepthFormat::Window).unwrap();
    for falloff in Falloff::ALL {
        let s = Settings {
            falloff,
            ..Settings::pc()
        };
        check(&mut g, &format!("falloff {falloff:?}"), &image, &p, &s);
    }
}

#[test]
fn horizon_estimator() {
    let Some(mut g) = gpu() else { return };
    let (w, h) = (96, 64);
    for (name, p) in projections(w, h) {
        let depth = scene_image(&boxes(), &p, w, h, DepthFormat::Window);
        let image = DepthImage::new(&depth, w, h, DepthFormat::Window).unwrap();
        check(
            &mut g,
            &format!("accurate, {name}"),
            &image,
            &p,
            &Settings::accurate(),
        );
    }
    let p = standard(w, h);
    let depth = scene_image(&boxes(), &p, w, h, DepthFormat::Window);
    let image = DepthImage::new(&depth, w, h, DepthFormat::Window).unwrap();
    for (slices, steps) in [(1, 4), (3, 2), (4, 3)] {
        let s = Settings {
            slices,
            samples: 2 * slices * steps,
            horizon_falloff: 0.5,
            horizon_reach: 1.3,
            ..Settings::accurate()
        };
        check(
            &mut g,
            &format!("horizon, {slices} slices × {steps}"),
            &image,
            &p,
            &s,
        );
    }
}

#[test]
fn sample_counts() {
    let Some(mut g) = gpu() else { return };
    let (w, h) = (80, 56);
    let p = standard(w, h);
    let depth = scene_image(&boxes(), &p, w, h, DepthFormat::Window);
    let image = DepthImage::new(&depth, w, h, DepthFormat::Window).unwrap();
    for samples in [1, 6, 11, 20, 80, 99] {
        let s = Settings {
            samples,
            ..Settings::pc()
        };
        check(&mut g, &format!("samples {samples}"), &image, &p, &s);
    }
    let s = Settings {
        spiral_turns: Some(13),
        ..Settings::pc()
    };
    check(&mut g, "spiral turns 13", &image, &p, &s);
}

#[test]
fn blur_radii_strides_and_sharpness() {
    let Some(mut g) = gpu() else { return };
    let (w, h) = (80, 56);
    let p = standard(w, h);
    let depth = scene_image(&boxes(), &p, w, h, DepthFormat::Window);
    let image = DepthImage::new(&depth, w, h, DepthFormat::Window).unwrap();
    for blur_radius in 0..=6 {
        let s = Settings {
            blur_radius,
            ..Settings::pc()
        };
        check(&mut g, &format!("blur radius {blur_radius}"), &image, &p, &s);
    }
    for (blur_stride, sharpness) in [(1, 1.0), (3, 1.0), (8, 1.0), (2, 0.0), (2, 4.0)] {
        let s = Settings {
            blur_stride,
            sharpness,
            ..Settings::pc()
        };
        check(
            &mut g,
            &format!("blur stride {blur_stride} sharpness {sharpness}"),
            &image,
            &p,
            &s,
        );
    }
}

#[test]
fn options_radii_and_keys() {
    let Some(mut g) = gpu() else { return };
    let (w, h) = (80, 56);
    let p = standard(w, h);
    let depth = scene_image(&boxes(), &p, w, h, DepthFormat::Window);
    let image = DepthImage::new(&depth, w, h, DepthFormat::Window).unwrap();
    let pc = Settings::pc();
    let cases = [
        ("radius 4", Settings { radius: 4.0, ..pc }),
        (
            "no quad filter",
            Settings {
                quad_filter: false,
                ..pc
            },
        ),
        ("no mip", Settings { use_mip: false, ..pc }),
        (
            "intensity 3, bias 0",
            Settings {
                intensity: 3.0,
                bias: 0.0,
                ..pc
            },
        ),
        (
            "key far -5",
            Settings {
                key_far_z: -5.0,
                ..pc
            },
        ),
    ];
    for (name, s) in cases {
        check(&mut g, name, &image, &p, &s);
    }
    // A 20 m radius reaches every surface of the 12 m deep room: occluded everywhere, so
    // no pixel is fully lit.
    let everywhere = Expect {
        lit: 0.0,
        ..OCCLUDED_AND_LIT
    };
    let s = Settings { radius: 20.0, ..pc };
    check_expecting(&mut g, "radius 20 (top mip)", &image, &p, &s, everywhere);
    // At 80×56 a 0.15 m disk spans about a pixel and occludes almost nothing (0.2 % of the
    // pixels); at four times the resolution it spans several.
    let (w, h) = (320, 224);
    let p = standard(w, h);
    let depth = scene_image(&boxes(), &p, w, h, DepthFormat::Window);
    let image = DepthImage::new(&depth, w, h, DepthFormat::Window).unwrap();
    let s = Settings { radius: 0.15, ..pc };
    check(&mut g, "radius 0.15 at 320x224", &image, &p, &s);
}

#[test]
fn guard_band() {
    let Some(mut g) = gpu() else { return };
    let (w, h) = (81, 57);
    let p = standard(w, h);
    let depth = scene_image(&boxes(), &p, w, h, DepthFormat::Window);
    let image = DepthImage::new(&depth, w, h, DepthFormat::Window).unwrap();
    for guard_band in [1, 4, 11] {
        let s = Settings {
            guard_band,
            ..Settings::pc()
        };
        check(&mut g, &format!("guard band {guard_band}"), &image, &p, &s);
    }
}

#[test]
fn random_depth_images() {
    let Some(mut g) = gpu() else { return };
    let (w, h) = (97, 61);
    let p = standard(w, h);
    let depth = random_depth(w, h, 7);
    let image = DepthImage::new(&depth, w, h, DepthFormat::Linear).unwrap();
    check(&mut g, "random", &image, &p, &Settings::pc());
    let s = Settings {
        falloff: Falloff::A,
        samples: 20,
        ..Settings::pc()
    };
    check(&mut g, "random, falloff A, 20 samples", &image, &p, &s);
    // Surfaces a micrometre from the eye: disks far beyond MAX_DISK_RADIUS pixels.
    let near: Vec<f32> = depth
        .iter()
        .map(|&d| if d > 8.0 { 1e-6 * d } else { d })
        .collect();
    let image = DepthImage::new(&near, w, h, DepthFormat::Linear).unwrap();
    check(
        &mut g,
        "random with micrometre-near pixels",
        &image,
        &p,
        &Settings::pc(),
    );
}

#[test]
fn odd_size_641x359() {
    let Some(mut g) = gpu() else { return };
    let (w, h) = (641, 359);
    let p = standard(w, h);
    let depth = scene_image(&boxes(), &p, w, h, DepthFormat::Window);
    let image = DepthImage::new(&depth, w, h, DepthFormat::Window).unwrap();
    check(&mut g, "boxes 641x359", &image, &p, &Settings::pc());
    let depth = random_depth(w, h, 11);
    let image = DepthImage::new(&depth, w, h, DepthFormat::Linear).unwrap();
    check(&mut g, "random 641x359", &image, &p, &Settings::pc());
}

#[test]
fn tiny_images_with_short_pyramids() {
    let Some(mut g) = gpu() else { return };
    let s = Settings {
        radius: 3.0,
        ..Settings::pc()
    };
    // One pixel: every tap reads the pixel itself, so nothing can occlude it.
    let single = Expect {
        occluded: 0.0,
        lit: 1.0,
    };
    for (w, h) in [(1, 1), (3, 70), (17, 5), (31, 2), (33, 33)] {
        let p = standard(w, h);
        let expect = if w * h == 1 { single } else { OCCLUDED_AND_LIT };
        // The boxes at 17×5 and 31×2 are a few floor and wall pixels that occlude nothing;
        // random depth occludes at every size but one pixel.
        if h >= 33 {
            let depth = scene_image(&boxes(), &p, w, h, DepthFormat::Window);
            let image = DepthImage::new(&depth, w, h, DepthFormat::Window).unwrap();
            check(&mut g, &format!("boxes {w}x{h}"), &image, &p, &s);
        }
        let depth = random_depth(w, h, 3);
        let image = DepthImage::new(&depth, w, h, DepthFormat::Linear).unwrap();
        check_expecting(&mut g, &format!("random {w}x{h}"), &image, &p, &s, expect);
    }
}

#[test]
fn context_reuse_across_sizes_and_settings() {
    let Some(mut g) = gpu() else { return };
    // The same context, sizes and settings changing back and forth: results never depend on
    // what ran before.
    for (w, h, samples) in [(64, 48, 11), (40, 30, 6), (64, 48, 20), (64, 48, 11)] {
        let p = standard(w, h);
        let depth = scene_image(&boxes(), &p, w, h, DepthFormat::Window);
        let image = DepthImage::new(&depth, w, h, DepthFormat::Window).unwrap();
        check(
            &mut g,
            &format!("reuse {w}x{h} s={samples}"),
            &image,
            &p,
            &Settings {
                samples,
                ..Settings::pc()
            },
        );
    }
}

#[test]
fn timestamps_cover_every_pass() {
    let Some(mut g) = gpu() else { return };
    let (w, h) = (64, 48);
    let p = standard(w, h);
    let depth = scene_image(&boxes(), &p, w, h, DepthFormat::Window);
    let image = DepthImage::new(&depth, w, h, DepthFormat::Window).unwrap();
    let frame = g.compute(&image, &p, &Settings::pc()).unwrap();
    assert!(frame.intermediates.is_none());
    match frame.timings {
        Some(t) => {
            eprintln!("timings at {w}x{h}: {t:?}");
            assert!(t.obscurance > std::time::Duration::ZERO, "{t:?}");
        }
        None => assert!(!g.has_timestamps()),
    }
}

#[test]
fn bad_input_gives_the_cpu_errors() {
    let Some(mut g) = gpu() else { return };
    let (w, h) = (16, 8);
    let p = standard(w, h);
    let mut depth = vec![0.5f32; w * h];
    depth[3 * w + 5] = 1.5;
    let image = DepthImage::new(&depth, w, h, DepthFormat::Window).unwrap();
    let cpu = sao::compute(&image, &p, &Settings::pc()).unwrap_err();
    let gpu = g.compute(&image, &p, &Settings::pc()).unwrap_err();
    assert_eq!(gpu.to_string(), cpu.to_string());
    assert!(matches!(gpu, Error::Sao(sao::Error::Depth(_))), "{gpu:?}");

    let depth = vec![2.0f32; w * h];
    let image = DepthImage::new(&depth, w, h, DepthFormat::Linear).unwrap();
    let s = Settings {
        radius: -1.0,
        ..Settings::pc()
    };
    let e = g.compute(&image, &p, &s).unwrap_err();
    assert_eq!(e.to_string(), "radius must be > 0 and finite, got -1");
    let s = Settings {
        guard_band: 4,
        ..Settings::pc()
    };
    let e = g.compute(&image, &p, &s).unwrap_err();
    assert_eq!(
        e.to_string(),
        sao::compute(&image, &p, &s).unwrap_err().to_string()
    );
    // The context still works afterwards.
    g.compute(&image, &p, &Settings::pc()).unwrap();
}

// ---------------------------------------------------------------------------------------
// Half resolution and temporal accumulation (sao::upsample, sao::temporal).

/// Half resolution: the half-size z, pyramid, raw obscurance, keys and blurs, and the
/// upsampled output against the CPU, with the tolerances of the full-size passes (the
/// upsample's `fma`s may round apart from the CPU's `mul_add`s where a GPU does not fuse
/// them, as lavapipe does not: within a step of the 8-bit output). Even and odd sizes, both
/// estimators, a guard band, random depth.
#[test]
fn half_resolution() {
    let Some(mut g) = gpu() else { return };
    let half = |s: Settings| Settings {
        half_resolution: true,
        ..s
    };
    for (w, h) in [(96, 64), (81, 57), (67, 34), (641, 359)] {
        let p = standard(w, h);
        let depth = scene_image(&boxes(), &p, w, h, DepthFormat::Window);
        let image = DepthImage::new(&depth, w, h, DepthFormat::Window).unwrap();
        check(
            &mut g,
            &format!("half res pc {w}x{h}"),
            &image,
            &p,
            &half(Settings::pc()),
        );
        check(
            &mut g,
            &format!("half res accurate {w}x{h}"),
            &image,
            &p,
            &half(Settings::accurate()),
        );
    }
    let (w, h) = (97, 61);
    let p = standard(w, h);
    let depth = scene_image(&crease(), &p, w, h, DepthFormat::Window);
    let image = DepthImage::new(&depth, w, h, DepthFormat::Window).unwrap();
    let s = Settings {
        guard_band: 5,
        ..half(Settings::pc())
    };
    check(&mut g, "half res crease, guard band 5", &image, &p, &s);
    let depth = random_depth(w, h, 5);
    let image = DepthImage::new(&depth, w, h, DepthFormat::Linear).unwrap();
    check(&mut g, "half res random", &image, &p, &half(Settings::pc()));
    let p = projections(w, h).pop().unwrap().1;
    let depth = scene_image(&boxes(), &p, w, h, DepthFormat::Window);
    let image = DepthImage::new(&depth, w, h, DepthFormat::Window).unwrap();
    check(&mut g, "half res orthographic", &image, &p, &half(Settings::pc()));
}

fn temporal(s: Settings) -> Settings {
    Settings { temporal: true, ..s }
}

/// One frame of a sequence: the depth and, for a moving camera, the view matrix.
struct SeqFrame {
    depth: Vec<f32>,
    view: Option<Mat4>,
}

/// Runs `frames` through one CPU and one GPU context (`compute` for a frame without a view,
/// a still camera; `compute_frame` otherwise) and checks every frame with [`compare`],
/// history included: each frame's input is the last one's output, so the tolerances hold
/// only if the two paths stay together over the sequence.
fn check_sequence(
    g: &mut GpuSao,
    name: &str,
    (w, h): (usize, usize),
    p: &Projection,
    s: &Settings,
    frames: &[SeqFrame],
) {
    let mut cpu = Sao::new(*s).unwrap();
    for (i, f) in frames.iter().enumerate() {
        let image = DepthImage::new(&f.depth, w, h, DepthFormat::Window).unwrap();
        let frame = match f.view {
            None => {
                cpu.compute(&image, p).unwrap();
                g.compute_with_intermediates(&image, p, s).unwrap()
            }
            Some(view) => {
                let frame = Frame::new(view, i as u32);
                cpu.compute_frame(&image, p, &frame).unwrap();
                g.compute_frame_with_intermediates(&image, p, s, &frame).unwrap()
            }
        };
        let line = compare(&format!("{name}, frame {i}"), &frame, &cpu, OCCLUDED_AND_LIT);
        let kept = cpu.history().iter().filter(|t| t.frames() > 1).count();
        eprintln!("{line} [{kept} pixels with history]");
    }
}

/// A camera translated along `step` per frame through the boxes: each frame's depth and
/// view matrix (translation only, so the boxes stay axis-aligned in view space).
fn moving_camera(p: &Projection, (w, h): (usize, usize), step: DVec3, n: usize) -> Vec<SeqFrame> {
    (0..n)
        .map(|i| {
            let eye = step * i as f64;
            let shapes: Vec<Shape> = boxes().iter().map(|s| s.translated(-eye)).collect();
            SeqFrame {
                depth: scene_image(&shapes, p, w, h, DepthFormat::Window),
                view: Some(Mat4::from_translation(-eye.as_vec3())),
            }
        })
        .collect()
}

/// Temporal accumulation of a still camera (repeated `compute` calls on one context) and of
/// a moving one (`compute_frame` with each frame's view), at full and half resolution:
/// every frame's output and history against the CPU's. Tolerances: the 8-bit images as the
/// single-frame passes; the history as [`compare_history`] states (lavapipe keeps the frame
/// counts and z bits exact here; the 16-bit visibility follows the 8-bit inputs).
#[test]
fn temporal_accumulation_still_and_moving() {
    let Some(mut g) = gpu() else { return };
    let (w, h) = (96, 64);
    let p = standard(w, h);
    let still: Vec<SeqFrame> = (0..4)
        .map(|_| SeqFrame {
            depth: scene_image(&boxes(), &p, w, h, DepthFormat::Window),
            view: None,
        })
        .collect();
    let moving = moving_camera(&p, (w, h), DVec3::new(0.06, 0.02, -0.1), 4);
    for (label, s) in [
        ("pc", temporal(Settings::pc())),
        ("accurate", temporal(Settings::accurate())),
        (
            "half res",
            Settings {
                half_resolution: true,
                ..temporal(Settings::pc())
            },
        ),
    ] {
        let mut g1 = g.share();
        check_sequence(
            &mut g1,
            &format!("temporal still {label}"),
            (w, h),
            &p,
            &s,
            &still,
        );
        let mut g2 = g.share();
        check_sequence(
            &mut g2,
            &format!("temporal moving {label}"),
            (w, h),
            &p,
            &s,
            &moving,
        );
    }
    // An odd size, a faster camera, a lower floor and a tighter depth test.
    let (w, h) = (81, 57);
    let p = standard(w, h);
    let moving = moving_camera(&p, (w, h), DVec3::new(-0.15, 0.0, -0.25), 3);
    let s = Settings {
        temporal_floor: 0.05,
        temporal_depth_tolerance: 0.01,
        ..temporal(Settings::pc())
    };
    check_sequence(
        &mut g,
        "temporal moving 81x57, floor 0.05, tolerance 0.01",
        (w, h),
        &p,
        &s,
        &moving,
    );
}

/// Motion vectors (an Rg32Float texture on the GPU) move the history as on the CPU: a wall
/// whose every pixel moved 3 px right keeps history everywhere but the first three columns.
#[test]
fn temporal_motion_vectors() {
    let Some(mut g) = gpu() else { return };
    let (w, h) = (64, 48);
    let p = standard(w, h);
    let depth = scene_image(&boxes(), &p, w, h, DepthFormat::Window);
    let image = DepthImage::new(&depth, w, h, DepthFormat::Window).unwrap();
    let motion: Vec<[f32; 2]> = (0..w * h).map(|i| [3.0, 0.25 * (i % 5) as f32]).collect();
    let s = temporal(Settings::pc());
    let mut cpu = Sao::new(s).unwrap();
    for i in 0..3 {
        let frame = Frame {
            motion: (i > 0).then_some(&motion[..]),
            ..Frame::new(Mat4::IDENTITY, i)
        };
        cpu.compute_frame(&image, &p, &frame).unwrap();
        let gpu_frame = g
            .compute_frame_with_intermediates(&image, &p, &s, &frame)
            .unwrap();
        let line = compare(
            &format!("motion vectors, frame {i}"),
            &gpu_frame,
            &cpu,
            OCCLUDED_AND_LIT,
        );
        eprintln!("{line}");
        if i == 2 {
            let history = &gpu_frame.intermediates.as_ref().unwrap().history;
            let kept = history.iter().filter(|t| t.frames() == 3).count();
            assert!(kept > w * h / 2, "history kept at {kept} pixels");
            assert!(history
                .chunks(w)
                .all(|row| row[..3].iter().all(|t| t.frames() <= 1)));
        }
    }
}

/// The GPU's history is dropped by a resize, by new settings and by a cut, as the CPU's, and
/// a still camera's frame count runs on across them (the spiral's turn matches the CPU's).
#[test]
fn temporal_history_resets_on_resize_settings_and_cuts() {
    let Some(mut g) = gpu() else { return };
    let s = temporal(Settings::pc());
    let mut cpu = Sao::new(s).unwrap();
    let max_frames = |f: &sao_wgpu::GpuFrame| {
        let history = &f.intermediates.as_ref().unwrap().history;
        history.iter().map(|t| t.frames()).max().unwrap()
    };
    let run = |g: &mut GpuSao, cpu: &mut Sao, (w, h): (usize, usize), s: &Settings, reset: bool| {
        let p = standard(w, h);
        let depth = scene_image(&boxes(), &p, w, h, DepthFormat::Window);
        let image = DepthImage::new(&depth, w, h, DepthFormat::Window).unwrap();
        let frame = if reset {
            let f = Frame {
                reset: true,
                ..Frame::new(Mat4::IDENTITY, 40)
            };
            cpu.compute_frame(&image, &p, &f).unwrap();
            g.compute_frame_with_intermediates(&image, &p, s, &f).unwrap()
        } else {
            cpu.compute(&image, &p).unwrap();
            g.compute_with_intermediates(&image, &p, s).unwrap()
        };
        compare("reset sequence", &frame, cpu, OCCLUDED_AND_LIT);
        max_frames(&frame)
    };
    for i in 1..=3 {
        assert_eq!(run(&mut g, &mut cpu, (96, 64), &s, false), i);
    }
    assert_eq!(
        run(&mut g, &mut cpu, (80, 60), &s, false),
        1,
        "a resize keeps history"
    );
    assert_eq!(run(&mut g, &mut cpu, (80, 60), &s, false), 2);
    assert_eq!(
        run(&mut g, &mut cpu, (80, 60), &s, true),
        1,
        "a cut keeps history"
    );
    assert_eq!(run(&mut g, &mut cpu, (80, 60), &s, false), 2);
    let s2 = Settings { radius: 0.5, ..s };
    cpu.set_settings(s2).unwrap();
    assert_eq!(
        run(&mut g, &mut cpu, (80, 60), &s2, false),
        1,
        "new settings keep history"
    );
    // Switching half resolution on rebuilds the targets and drops the history too.
    let s3 = Settings {
        half_resolution: true,
        ..s2
    };
    cpu.set_settings(s3).unwrap();
    assert_eq!(run(&mut g, &mut cpu, (80, 60), &s3, false), 1);
    assert_eq!(run(&mut g, &mut cpu, (80, 60), &s3, false), 2);
}

/// SaoPass::encode_frame: the CPU's error for a singular view matrix, a typed error for an
/// unusable motion texture, and a resize drops the pass's history.
#[test]
fn sao_pass_encode_frame_checks_and_resets() {
    let Some(g) = gpu() else { return };
    let (device, queue) = (g.device(), g.queue());
    use wgpu::TextureUsages as U;
    let (w, h) = (32u32, 16u32);
    let mut pass = SaoPass::with_pipelines(
        device,
        queue,
        g.pipelines().clone(),
        SaoPassDescriptor::new(w, h, temporal(Settings::pc())),
    )
    .unwrap();
    let p = standard(w as usize, h as usize);
    let depth = depth_texture(&g, w, h, wgpu::TextureFormat::R32Float, U::TEXTURE_BINDING);
    let mut encoder = device.create_command_encoder(&Default::default());
    let singular = SaoFrame::new(Mat4::ZERO, 0);
    let e = pass
        .encode_frame(&mut encoder, &depth, &p, &singular)
        .unwrap_err();
    assert!(matches!(e, Error::Sao(sao::Error::Frame(_))), "{e:?}");
    let r32 = depth_texture(&g, w, h, wgpu::TextureFormat::R32Float, U::TEXTURE_BINDING);
    let r32 = r32.create_view(&Default::default());
    let frame = SaoFrame {
        motion: Some(&r32),
        ..SaoFrame::new(Mat4::IDENTITY, 0)
    };
    let e = pass.encode_frame(&mut encoder, &depth, &p, &frame).unwrap_err();
    assert!(
        matches!(e, Error::MotionTexture(_)) && e.to_string().contains("R32Float"),
        "{e}"
    );
    assert!(!pass.has_history());
    pass.encode_frame(&mut encoder, &depth, &p, &SaoFrame::new(Mat4::IDENTITY, 0))
        .unwrap();
    assert!(pass.has_history());
    pass.resize(40, 16).unwrap();
    assert!(!pass.has_history(), "a resize keeps history");
    queue.submit([encoder.finish()]);
}

// ---------------------------------------------------------------------------------------
// SaoPass directly: Depth32Float input, wrong textures, resize.

fn depth_texture(
    g: &GpuSao,
    w: u32,
    h: u32,
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
) -> wgpu::Texture {
    g.device().create_texture(&wgpu::TextureDescriptor {
        label: Some("test depth"),
        size: wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats: &[],
    })
}

/// Copies an R32Float texture into a Depth32Float one by drawing a full-screen triangle
/// that writes `frag_depth` (buffer-to-depth copies are not allowed in WebGPU).
fn copy_to_depth32(g: &GpuSao, src: &wgpu::TextureView, dst: &wgpu::TextureView) {
    copy_to_depth(g, src, dst, wgpu::TextureFormat::Depth32Float);
}

/// [`copy_to_depth32`] into `dst`, a view of any depth `format` (the stencil, if any, is left
/// alone).
fn copy_to_depth(g: &GpuSao, src: &wgpu::TextureView, dst: &wgpu::TextureView, format: wgpu::TextureFormat) {
    let device = g.device();
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("to depth"),
        source: wgpu::ShaderSource::Wgsl(
            "@group(0) @binding(0) var src: texture_2d<f32>;
             @vertex fn vs(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
                 let xy = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u)) * 2.0 - 1.0;
                 return vec4<f32>(xy, 0.0, 1.0);
             }
             @fragment fn fs(@builtin(position) p: vec4<f32>) -> @builtin(frag_depth) f32 {
                 return textureLoad(src, vec2<i32>(p.xy), 0).x;
             }"
            .into(),
        ),
    });
    let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("to depth"),
        layout: None,
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some("vs"),
            compilation_options: Default::default(),
            buffers: &[],
        },
        primitive: Default::default(),
        depth_stencil: Some(wgpu::DepthStencilState {
            format,
            depth_write_enabled: Some(true),
            depth_compare: Some(wgpu::CompareFunction::Always),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module: &module,
            entry_point: Some("fs"),
            compilation_options: Default::default(),
            targets: &[],
        }),
        multiview_mask: None,
        cache: None,
    });
    let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: None,
        layout: &pipeline.get_bind_group_layout(0),
        entries: &[wgpu::BindGroupEntry {
            binding: 0,
            resource: wgpu::BindingResource::TextureView(src),
        }],
    });
    let mut encoder = device.create_command_encoder(&Default::default());
    {
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("to depth"),
            color_attachments: &[],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: dst,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &group, &[]);
        pass.draw(0..3, 0..1);
    }
    g.queue().submit([encoder.finish()]);
}

#[test]
fn sao_pass_reads_depth32float_like_r32float() {
    let Some(g) = gpu() else { return };
    let (w, h) = (72u32, 40u32);
    let p = standard(w as usize, h as usize);
    let depth = scene_image(&boxes(), &p, w as usize, h as usize, DepthFormat::Window);
    let (device, queue) = (g.device(), g.queue());
    use wgpu::TextureUsages as U;
    let float = depth_texture(
        &g,
        w,
        h,
        wgpu::TextureFormat::R32Float,
        U::TEXTURE_BINDING | U::COPY_DST,
    );
    queue.write_texture(
        float.as_image_copy(),
        bytemuck::cast_slice(&depth),
        wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(4 * w),
            rows_per_image: None,
        },
        float.size(),
    );
    let float_view = float.create_view(&Default::default());
    let d32 = depth_texture(
        &g,
        w,
        h,
        wgpu::TextureFormat::Depth32Float,
        U::TEXTURE_BINDING | U::RENDER_ATTACHMENT | U::COPY_SRC,
    );
    let d32_view = d32.create_view(&Default::default());
    copy_to_depth32(&g, &float_view, &d32_view);
    let copied: Vec<f32> =
        bytemuck::pod_collect_to_vec(&sao_wgpu::read_texture(device, queue, &d32, 0).unwrap());
    assert_eq!(copied, depth, "frag_depth copy is exact");

    let mut pass = SaoPass::with_pipelines(
        device,
        queue,
        g.pipelines().clone(),
        SaoPassDescriptor::new(w, h, Settings::pc()),
    )
    .unwrap();
    let mut run = |texture: &wgpu::Texture| {
        let mut encoder = device.create_command_encoder(&Default::default());
        let output = pass.encode(&mut encoder, texture, &p).unwrap();
        queue.submit([encoder.finish()]);
        sao_wgpu::read_texture(device, queue, output.texture(), 0).unwrap()
    };
    let from_float = run(&float);
    let from_d32 = run(&d32);
    assert_eq!(from_float, from_d32);
    // The intermediates of the last run (Depth32Float input), from the pass's own targets.
    let rgba = |t: &wgpu::Texture| sao_wgpu::read_texture(device, queue, t, 0).unwrap();
    let (raw, blurred) = (
        rgba(pass.targets().raw_ao_key()),
        rgba(pass.targets().blurred_ao_key()),
    );
    let red = |texels: &[u8]| texels.chunks_exact(4).map(|t| t[0]).collect::<Vec<u8>>();
    let keys: Vec<u16> = raw
        .chunks_exact(4)
        .map(|t| u16::from_be_bytes([t[1], t[2]]))
        .collect();
    let mut cpu = Sao::new(Settings::pc()).unwrap();
    cpu.compute(
        &DepthImage::new(&depth, w as usize, h as usize, DepthFormat::Window).unwrap(),
        &p,
    )
    .unwrap();
    assert_eq!(keys, cpu.keys(), "Depth32Float input: keys");
    let mut line = "Depth32Float input:".to_string();
    for (name, gpu_bytes, cpu_bytes) in [
        ("raw", red(&raw), cpu.raw_visibility()),
        ("blur_h", red(&blurred), cpu.blurred_h()),
        ("final", from_d32, cpu.visibility_u8()),
    ] {
        let (max, mean, _) = byte_diff(&gpu_bytes, cpu_bytes);
        line += &format!(" {name} max {max} mean {mean:.4}");
        assert!(
            max <= MAX_DIFF && mean <= MEAN_DIFF,
            "Depth32Float input: {name} max |Δ| {max}/255, mean {mean:.4}/255; \
             tolerance max {MAX_DIFF}, mean {MEAN_DIFF}"
        );
        line += &OCCLUDED_AND_LIT.assert_holds("Depth32Float input", name, cpu_bytes);
    }
    eprintln!("{line}");
}

#[test]
fn sao_pass_rejects_unusable_depth_textures_and_resizes() {
    let Some(g) = gpu() else { return };
    let (device, queue) = (g.device(), g.queue());
    use wgpu::TextureUsages as U;
    let mut pass = SaoPass::with_pipelines(
        device,
        queue,
        g.pipelines().clone(),
        SaoPassDescriptor::new(32, 16, Settings::pc()),
    )
    .unwrap();
    let p = standard(32, 16);
    let mut encoder = device.create_command_encoder(&Default::default());
    let r8 = depth_texture(&g, 32, 16, wgpu::TextureFormat::R8Unorm, U::TEXTURE_BINDING);
    let e = pass.encode(&mut encoder, &r8, &p).unwrap_err();
    assert!(e.to_string().contains("R8Unorm"), "{e}");
    let small = depth_texture(&g, 16, 16, wgpu::TextureFormat::R32Float, U::TEXTURE_BINDING);
    let e = pass.encode(&mut encoder, &small, &p).unwrap_err();
    assert!(e.to_string().contains("16x16"), "{e}");
    let no_binding = depth_texture(&g, 32, 16, wgpu::TextureFormat::R32Float, U::COPY_DST);
    let e = pass.encode(&mut encoder, &no_binding, &p).unwrap_err();
    assert!(matches!(e, Error::DepthTexture(_)), "{e}");
    // Depth32Float holds window depth only.
    pass.set_depth_format(DepthFormat::Linear);
    let d32 = depth_texture(&g, 32, 16, wgpu::TextureFormat::Depth32Float, U::TEXTURE_BINDING);
    let e = pass.encode(&mut encoder, &d32, &p).unwrap_err();
    assert!(e.to_string().contains("linear"), "{e}");
    pass.set_depth_format(DepthFormat::Window);
    // Resizing rebuilds the targets; the same size is a no-op; invalid settings change nothing.
    pass.resize(48, 20).unwrap();
    assert_eq!(pass.size(), (48, 20));
    let before = pass.visibility_view().clone();
    pass.resize(48, 20).unwrap();
    assert_eq!(&before, pass.visibility_view());
    assert!(pass.resize(0, 20).is_err());
    assert!(pass
        .set_settings(Settings {
            samples: 0,
            ..Settings::pc()
        })
        .is_err());
    assert!(pass
        .set_settings(Settings {
            guard_band: 10,
            ..Settings::pc()
        })
        .is_err());
    assert_eq!(pass.settings(), &Settings::pc());
    drop(encoder);
}

// ---------------------------------------------------------------------------------------
// SaoPass in an engine: several views per submit, every readable depth format and
// subresource, timestamps that never block, pipelines compiled on first use.

/// An R32Float texture holding `depth` (window depth), `w`×`h`.
fn r32_texture(g: &GpuSao, depth: &[f32], w: u32, h: u32) -> wgpu::Texture {
    use wgpu::TextureUsages as U;
    let t = depth_texture(
        g,
        w,
        h,
        wgpu::TextureFormat::R32Float,
        U::TEXTURE_BINDING | U::COPY_DST,
    );
    g.queue().write_texture(
        t.as_image_copy(),
        bytemuck::cast_slice(depth),
        wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(4 * w),
            rows_per_image: None,
        },
        t.size(),
    );
    t
}

/// Asserts `gpu` is within the parity tolerance of `want` (DESIGN §5).
fn assert_close(name: &str, gpu: &[u8], want: &[u8]) {
    let (max, mean, _) = byte_diff(gpu, want);
    eprintln!("{name}: max |Δ| {max}/255, mean {mean:.4}/255");
    assert!(
        max <= MAX_DIFF && mean <= MEAN_DIFF,
        "{name}: max |Δ| {max}/255, mean {mean:.4}/255; tolerance max {MAX_DIFF}, mean {MEAN_DIFF}"
    );
}

/// Two views recorded into one encoder and one submit, with different depth and different
/// projections: each view's output equals the CPU's for its own inputs. Before per-view
/// uniforms, both encodes read the second one's uniforms.
#[test]
fn sao_pass_two_views_in_one_submit() {
    let Some(g) = gpu() else { return };
    let (device, queue) = (g.device(), g.queue());
    let (w, h) = (64u32, 40u32);
    let (wu, hu) = (w as usize, h as usize);
    let near = standard(wu, hu);
    let wide = Projection::perspective(80f64.to_radians(), w as f64 / h as f64, 0.05, 300.0).unwrap();
    let depth_a = scene_image(&boxes(), &near, wu, hu, DepthFormat::Window);
    let depth_b = scene_image(&crease(), &wide, wu, hu, DepthFormat::Window);
    let (tex_a, tex_b) = (r32_texture(&g, &depth_a, w, h), r32_texture(&g, &depth_b, w, h));
    let mut desc = SaoPassDescriptor::new(w, h, Settings::pc());
    desc.views = 2;
    let mut pass = SaoPass::with_pipelines(device, queue, g.pipelines().clone(), desc).unwrap();
    assert_eq!(pass.views(), 2);
    // Two encoders in one submit: Mesa 22.3's lavapipe crashes in
    // vkCmdBeginDebugUtilsLabelEXT on a second debug group in one command buffer (the same
    // test with one encoder passes under WGPU_DEBUG=0). The uniforms problem is the same:
    // every write_buffer of a submit lands before any of its command buffers runs.
    let mut encoder = device.create_command_encoder(&Default::default());
    let a = pass.encode_view(0, &mut encoder, &tex_a, &near, None).unwrap();
    let mut encoder2 = device.create_command_encoder(&Default::default());
    let b = pass.encode_view(1, &mut encoder2, &tex_b, &wide, None).unwrap();
    let e = pass
        .encode_view(2, &mut encoder, &tex_b, &wide, None)
        .unwrap_err();
    assert!(matches!(e, Error::View { view: 2, views: 2 }), "{e}");
    queue.submit([encoder.finish(), encoder2.finish()]);
    assert_ne!(a, b, "the two views share an output");
    assert_eq!(Some(a.texture()), pass.targets().view_visibility(0));
    let gpu_a = sao_wgpu::read_texture(device, queue, a.texture(), 0).unwrap();
    let gpu_b = sao_wgpu::read_texture(device, queue, b.texture(), 0).unwrap();
    let cpu = |depth: &[f32], p: &Projection| {
        let image = DepthImage::new(depth, wu, hu, DepthFormat::Window).unwrap();
        let mut sao = Sao::new(Settings::pc()).unwrap();
        sao.compute(&image, p).unwrap();
        sao.visibility_u8().to_vec()
    };
    let (cpu_a, cpu_b) = (cpu(&depth_a, &near), cpu(&depth_b, &wide));
    assert_ne!(
        cpu_a, cpu_b,
        "the two views must differ for the test to mean anything"
    );
    assert_close("view 0 (boxes, 60°)", &gpu_a, &cpu_a);
    assert_close("view 1 (crease, 80°)", &gpu_b, &cpu_b);
    // The kept view outlives the next encode of the other view.
    let mut encoder = device.create_command_encoder(&Default::default());
    pass.encode_view(1, &mut encoder, &tex_a, &near, None).unwrap();
    queue.submit([encoder.finish()]);
    assert_eq!(
        sao_wgpu::read_texture(device, queue, a.texture(), 0).unwrap(),
        gpu_a
    );

    let mut desc = SaoPassDescriptor::new(w, h, Settings::pc());
    desc.views = 0;
    let e = SaoPass::with_pipelines(device, queue, g.pipelines().clone(), desc).unwrap_err();
    assert!(e.to_string().contains("views must be >= 1"), "{e}");
}

/// Every depth input SAO can read gives the Depth32Float image: Depth24Plus,
/// Depth24PlusStencil8, Depth32FloatStencil8 (where the device has it), a layer of a
/// Depth32Float array and mip 1 of a larger R32Float texture.
#[test]
fn sao_pass_reads_every_depth_format_and_subresource() {
    let Some(g) = gpu() else { return };
    let (device, queue) = (g.device(), g.queue());
    use wgpu::TextureFormat as F;
    use wgpu::TextureUsages as U;
    let (w, h) = (72u32, 40u32);
    let p = standard(w as usize, h as usize);
    let depth = scene_image(&boxes(), &p, w as usize, h as usize, DepthFormat::Window);
    let float = r32_texture(&g, &depth, w, h);
    let float_view = float.create_view(&Default::default());
    let mut pass = SaoPass::with_pipelines(
        device,
        queue,
        g.pipelines().clone(),
        SaoPassDescriptor::new(w, h, Settings::pc()),
    )
    .unwrap();
    let mut run = |depth: sao_wgpu::SaoDepth<'_>| {
        let mut encoder = device.create_command_encoder(&Default::default());
        let output = pass.encode(&mut encoder, depth, &p).unwrap();
        queue.submit([encoder.finish()]);
        sao_wgpu::read_texture(device, queue, output.texture(), 0).unwrap()
    };
    let d32 = depth_texture(
        &g,
        w,
        h,
        F::Depth32Float,
        U::TEXTURE_BINDING | U::RENDER_ATTACHMENT,
    );
    copy_to_depth32(&g, &float_view, &d32.create_view(&Default::default()));
    let reference = run((&d32).into());
    let mut formats = vec![F::Depth24Plus, F::Depth24PlusStencil8];
    if device.features().contains(wgpu::Features::DEPTH32FLOAT_STENCIL8) {
        formats.push(F::Depth32FloatStencil8);
    } else {
        eprintln!("Depth32FloatStencil8 skipped: the device lacks DEPTH32FLOAT_STENCIL8");
    }
    for format in formats {
        let t = depth_texture(&g, w, h, format, U::TEXTURE_BINDING | U::RENDER_ATTACHMENT);
        let attachment = t.create_view(&wgpu::TextureViewDescriptor {
            aspect: wgpu::TextureAspect::All,
            ..Default::default()
        });
        copy_to_depth(&g, &float_view, &attachment, format);
        assert_close(&format!("{format:?}"), &run((&t).into()), &reference);
    }
    // Layer 1 of a three-layer Depth32Float array.
    let array = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("test depth array"),
        size: wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: 3,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: F::Depth32Float,
        usage: U::TEXTURE_BINDING | U::RENDER_ATTACHMENT,
        view_formats: &[],
    });
    let layer = |i| {
        array.create_view(&wgpu::TextureViewDescriptor {
            dimension: Some(wgpu::TextureViewDimension::D2),
            base_array_layer: i,
            array_layer_count: Some(1),
            ..Default::default()
        })
    };
    let flat = r32_texture(&g, &vec![0.25f32; (w * h) as usize], w, h);
    copy_to_depth32(&g, &flat.create_view(&Default::default()), &layer(0));
    copy_to_depth32(&g, &float_view, &layer(1));
    assert_eq!(
        run(sao_wgpu::SaoDepth::layer(&array, 1)),
        reference,
        "array layer 1"
    );
    assert_ne!(
        run(sao_wgpu::SaoDepth::layer(&array, 0)),
        reference,
        "layer 0 is another image"
    );
    // Mip 1 of a 2w×2h R32Float texture.
    let big = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("test depth mips"),
        size: wgpu::Extent3d {
            width: 2 * w,
            height: 2 * h,
            depth_or_array_layers: 1,
        },
        mip_level_count: 2,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: F::R32Float,
        usage: U::TEXTURE_BINDING | U::COPY_DST,
        view_formats: &[],
    });
    queue.write_texture(
        wgpu::TexelCopyTextureInfo {
            mip_level: 1,
            ..big.as_image_copy()
        },
        bytemuck::cast_slice(&depth),
        wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(4 * w),
            rows_per_image: None,
        },
        wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: 1,
        },
    );
    let mip1 = sao_wgpu::SaoDepth {
        mip_level: 1,
        ..sao_wgpu::SaoDepth::new(&big)
    };
    assert_eq!(run(mip1), reference, "mip 1 of a larger texture");
    // Mip 0 of it is the wrong size, and missing subresources are named.
    let mut encoder = device.create_command_encoder(&Default::default());
    let e = pass.encode(&mut encoder, &big, &p).unwrap_err();
    assert!(e.to_string().contains("144x80 (mip 0)"), "{e}");
    let e = pass
        .encode(&mut encoder, sao_wgpu::SaoDepth::layer(&array, 3), &p)
        .unwrap_err();
    assert!(e.to_string().contains("array layer 3 does not exist"), "{e}");
    let no_mip = sao_wgpu::SaoDepth {
        mip_level: 2,
        ..sao_wgpu::SaoDepth::new(&big)
    };
    let e = pass.encode(&mut encoder, no_mip, &p).unwrap_err();
    assert!(e.to_string().contains("mip level 2 does not exist"), "{e}");
}

/// Timestamps are a descriptor option; `read_timings` returns `None` before the encode is
/// submitted and done, and `Some` after, without ever blocking.
#[test]
fn sao_pass_timestamps_are_optional_and_never_block() {
    let Some(g) = gpu() else { return };
    let (device, queue) = (g.device(), g.queue());
    let (w, h) = (48u32, 32u32);
    let p = standard(w as usize, h as usize);
    let depth = scene_image(&boxes(), &p, w as usize, h as usize, DepthFormat::Window);
    let texture = r32_texture(&g, &depth, w, h);
    let new_pass = |timestamps| {
        let mut desc = SaoPassDescriptor::new(w, h, Settings::pc());
        desc.timestamps = timestamps;
        SaoPass::with_pipelines(device, queue, g.pipelines().clone(), desc)
    };
    let mut untimed = new_pass(false).unwrap();
    assert!(!untimed.has_timestamps());
    let mut encoder = device.create_command_encoder(&Default::default());
    untimed.encode(&mut encoder, &texture, &p).unwrap();
    queue.submit([encoder.finish()]);
    device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
    assert!(untimed.read_timings().unwrap().is_none());
    if !device.features().contains(wgpu::Features::TIMESTAMP_QUERY) {
        let e = new_pass(true).unwrap_err();
        assert!(e.to_string().contains("TIMESTAMP_QUERY"), "{e}");
        eprintln!("timed half skipped: the device lacks TIMESTAMP_QUERY");
        return;
    }
    let mut pass = new_pass(true).unwrap();
    assert!(pass.has_timestamps());
    assert!(pass.read_timings().unwrap().is_none(), "before any encode");
    let mut encoder = device.create_command_encoder(&Default::default());
    pass.encode(&mut encoder, &texture, &p).unwrap();
    assert!(pass.read_timings().unwrap().is_none(), "recorded, not submitted");
    queue.submit([encoder.finish()]);
    device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
    let t = pass.read_timings().unwrap().expect("submitted and done");
    eprintln!("timings: {t:?}");
    assert!(t.obscurance > std::time::Duration::ZERO, "{t:?}");
    assert!(pass.read_timings().unwrap().is_none(), "read once");
    // An encoder dropped unsubmitted does not stop later encodes from being timed.
    let mut encoder = device.create_command_encoder(&Default::default());
    pass.encode(&mut encoder, &texture, &p).unwrap();
    drop(encoder);
    let mut encoder = device.create_command_encoder(&Default::default());
    pass.encode(&mut encoder, &texture, &p).unwrap();
    queue.submit([encoder.finish()]);
    device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
    assert!(
        pass.read_timings().unwrap().is_some(),
        "timed after a dropped encoder"
    );
}

/// Pipelines are compiled on first use, only those the settings need; `prepare` compiles
/// them ahead. Size checks come before any GPU work.
#[test]
fn sao_pipelines_are_compiled_on_first_use() {
    let Some(g) = gpu() else { return };
    let (device, queue) = (g.device(), g.queue());
    let pipelines = sao_wgpu::SaoPipelines::new(device).unwrap();
    assert!(pipelines.compiled().is_empty(), "{:?}", pipelines.compiled());
    assert!(pipelines.cache().is_none());
    let (w, h) = (32u32, 24u32);
    let p = standard(w as usize, h as usize);
    let depth = scene_image(&boxes(), &p, w as usize, h as usize, DepthFormat::Window);
    let texture = r32_texture(&g, &depth, w, h);
    let mut pass = SaoPass::with_pipelines(
        device,
        queue,
        pipelines.clone(),
        SaoPassDescriptor::new(w, h, Settings::pc()),
    )
    .unwrap();
    assert!(pipelines.compiled().is_empty(), "a pass alone compiles nothing");
    let mut encoder = device.create_command_encoder(&Default::default());
    pass.encode(&mut encoder, &texture, &p).unwrap();
    queue.submit([encoder.finish()]);
    assert_eq!(
        pipelines.compiled(),
        [
            "sao.csz.r32float",
            "sao.minify",
            "sao.obscurance.b",
            "sao.blur_h.r4",
            "sao.blur_v.r4"
        ]
    );
    let more = Settings {
        falloff: Falloff::C,
        half_resolution: true,
        ..temporal(Settings::pc())
    };
    pipelines
        .prepare(&more, wgpu::TextureFormat::Depth24Plus)
        .unwrap();
    assert_eq!(
        pipelines.compiled(),
        [
            "sao.csz.depth",
            "sao.csz.r32float",
            "sao.minify",
            "sao.half_depth",
            "sao.obscurance.b",
            "sao.obscurance.c",
            "sao.blur_h.r4",
            "sao.blur_v.r4",
            "sao.upsample",
            "sao.temporal.reproject",
            "sao.temporal.still"
        ]
    );
    let e = pipelines
        .prepare(&more, wgpu::TextureFormat::Rgba8Unorm)
        .unwrap_err();
    assert!(e.to_string().contains("Rgba8Unorm"), "{e}");
    // What wgpu would reject is an error before any GPU work.
    let max = device.limits().max_texture_dimension_2d;
    let e = pass.resize(max + 1, 8).unwrap_err();
    assert!(e.to_string().contains("max_texture_dimension_2d"), "{e}");
    assert_eq!(pass.size(), (w, h));
}

/// A `PipelineCache` in the descriptor is what `SaoPass::new`'s pipelines compile through;
/// the image is the one compiled without it.
#[test]
fn sao_pass_compiles_through_a_pipeline_cache() {
    let Some(g) = gpu() else { return };
    let (device, queue) = (g.device(), g.queue());
    if !device.features().contains(wgpu::Features::PIPELINE_CACHE) {
        eprintln!("skipped: the device lacks PIPELINE_CACHE");
        return;
    }
    // SAFETY: no data is given, so there is nothing from an earlier run to trust.
    let cache = unsafe {
        device.create_pipeline_cache(&wgpu::PipelineCacheDescriptor {
            label: Some("sao test cache"),
            data: None,
            fallback: true,
        })
    };
    let (w, h) = (40u32, 24u32);
    let p = standard(w as usize, h as usize);
    let depth = scene_image(&boxes(), &p, w as usize, h as usize, DepthFormat::Window);
    let texture = r32_texture(&g, &depth, w, h);
    let mut desc = SaoPassDescriptor::new(w, h, Settings::pc());
    desc.pipeline_cache = Some(cache.clone());
    let mut cached = SaoPass::new(device, queue, desc).unwrap();
    assert_eq!(cached.pipelines().cache(), Some(&cache));
    let mut plain = SaoPass::with_pipelines(
        device,
        queue,
        g.pipelines().clone(),
        SaoPassDescriptor::new(w, h, Settings::pc()),
    )
    .unwrap();
    // One encode per encoder: see sao_pass_two_views_in_one_submit about lavapipe.
    let run = |pass: &mut SaoPass| {
        let mut encoder = device.create_command_encoder(&Default::default());
        let out = pass.encode(&mut encoder, &texture, &p).unwrap();
        queue.submit([encoder.finish()]);
        sao_wgpu::read_texture(device, queue, out.texture(), 0).unwrap()
    };
    assert_eq!(run(&mut cached), run(&mut plain));
    assert!(!cached.pipelines().compiled().is_empty());
    eprintln!(
        "pipeline cache data after compiling: {} bytes",
        cache.get_data().map_or(0, |d| d.len())
    );
}

/// `Settings::depth_step`: the conditioning passes (`condition.wgsl`) give the CPU's
/// conditioned depth, so every pass matches the CPU's (`check` compares the z pyramid, keys
/// and each visibility), for a linear and a disparity step, with holes; `SaoPass` reading an
/// `R32Float` texture gives the same image as `GpuSao`; window depth is not conditioned.
/// Lines of several of the ramps' segments (`RAMP_SEGMENT`) and longer than `RAMP_REACH`:
/// treads that cross a segment's ends, within reach of both their ends and not.
#[test]
fn quantised_depth_across_ramp_segments_is_conditioned_as_the_cpu_does() {
    use sao::constants::RAMP_REACH;
    use sao::quantisation::DepthStep;
    let Some(mut g) = gpu() else { return };
    let (w, h) = (4 * RAMP_REACH + 90, 3 * RAMP_REACH + 20);
    let p = standard(w, h);
    let clean = scene_image(&boxes(), &p, w, h, DepthFormat::Linear);
    let fine: Vec<f32> = clean.iter().map(|z| (z / 0.01).round() * 0.01).collect();
    let settings = Settings {
        depth_step: DepthStep::Linear { metres: 0.01 },
        ..Settings::pc()
    };
    let image = DepthImage::new(&fine, w, h, DepthFormat::Linear).unwrap();
    check(
        &mut g,
        "linear step 1 cm, several segments",
        &image,
        &p,
        &settings,
    );
    // A wall whose treads are ~100 px wide along x and ~140 along y, so that many cross a
    // segment's ends with both ends within reach, and a grid of blocks in front of it.
    let wall: Vec<f32> = (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            let block = (x / 40) % 3 == 1 && (y / 40) % 3 == 1;
            let z = if block {
                2.5
            } else {
                3.0 + 0.0001 * x as f32 + 0.00007 * y as f32
            };
            (z / 0.01).round() * 0.01
        })
        .collect();
    let image = DepthImage::new(&wall, w, h, DepthFormat::Linear).unwrap();
    check(&mut g, "wide treads across the segments", &image, &p, &settings);
}

#[test]
fn quantised_depth_is_conditioned_as_the_cpu_does() {
    use sao::quantisation::DepthStep;
    let Some(mut g) = gpu() else { return };
    let (w, h) = (64, 48);
    let p = standard(w, h);
    let clean = scene_image(&boxes(), &p, w, h, DepthFormat::Linear);
    // A linear step, with a few holes (no measurement) that the fits must skip.
    let mut linear: Vec<f32> = clean.iter().map(|z| (z / 0.25).round() * 0.25).collect();
    for i in (0..linear.len()).step_by(37) {
        linear[i] = 0.0;
    }
    // Stereo depth: z = f·B / d with the disparity rounded to a quarter pixel.
    let focal_baseline = 40.0f32;
    let disparity: Vec<f32> = clean
        .iter()
        .map(|&z| focal_baseline / ((focal_baseline / z) * 4.0).round() * 4.0)
        .collect();
    // The same scene in 1 cm steps: treads wider than the fits' window on the floor and the
    // walls, which the ramps turn back into the planes.
    let fine: Vec<f32> = clean.iter().map(|z| (z / 0.01).round() * 0.01).collect();
    let cases = [
        (
            "linear step 25 cm, holes",
            &linear,
            DepthStep::Linear { metres: 0.25 },
        ),
        ("linear step 1 cm", &fine, DepthStep::Linear { metres: 0.01 }),
        (
            "disparity step 1/4 px",
            &disparity,
            DepthStep::Disparity {
                pixels: 0.25,
                focal_baseline,
            },
        ),
    ];
    for (name, depth, step) in cases {
        let image = DepthImage::new(depth, w, h, DepthFormat::Linear).unwrap();
        let settings = Settings {
            depth_step: step,
            ..Settings::pc()
        };
        check(&mut g, name, &image, &p, &settings);
        let plain = g.compute(&image, &p, &Settings::pc()).unwrap();
        let conditioned = g.compute(&image, &p, &settings).unwrap();
        assert_ne!(
            plain.visibility, conditioned.visibility,
            "{name}: the step changed something"
        );

        let (device, queue) = (g.device(), g.queue());
        let mut desc = SaoPassDescriptor::new(w as u32, h as u32, settings);
        desc.depth_format = DepthFormat::Linear;
        let mut pass = SaoPass::with_pipelines(device, queue, g.pipelines().clone(), desc).unwrap();
        let texture = r32_texture(&g, depth, w as u32, h as u32);
        let mut encoder = device.create_command_encoder(&Default::default());
        let output = pass.encode(&mut encoder, &texture, &p).unwrap();
        queue.submit([encoder.finish()]);
        let from_pass = sao_wgpu::read_texture(device, queue, output.texture(), 0).unwrap();
        let mut cpu = Sao::new(settings).unwrap();
        cpu.compute(&image, &p).unwrap();
        assert_close(&format!("SaoPass, {name}"), &from_pass, cpu.visibility_u8());
        assert_eq!(
            pass.pipelines().compiled()[..4],
            [
                "sao.condition_ramp_columns",
                "sao.condition_ramp_rows",
                "sao.condition_rows",
                "sao.condition_columns"
            ]
        );
    }
    // Window depth is never conditioned, on either path.
    let window = scene_image(&boxes(), &p, w, h, DepthFormat::Window);
    let image = DepthImage::new(&window, w, h, DepthFormat::Window).unwrap();
    let stepped = Settings {
        depth_step: DepthStep::Linear { metres: 0.25 },
        ..Settings::pc()
    };
    check(&mut g, "window depth with a step", &image, &p, &stepped);
    let plain = g.compute(&image, &p, &Settings::pc()).unwrap();
    assert_eq!(
        g.compute(&image, &p, &stepped).unwrap().visibility,
        plain.visibility
    );
}

// ---------------------------------------------------------------------------------------
// Validation: what the CPU rejects, the GPU rejects (issue 17).

/// Settings that `Settings::validate` refuses, one field each, and some it accepts.
fn validation_settings() -> Vec<(&'static str, Settings, bool)> {
    let pc = Settings::pc();
    let horizon = Settings::accurate();
    let s = |f: &dyn Fn(&mut Settings)| {
        let mut s = pc;
        f(&mut s);
        s
    };
    let hz = |f: &dyn Fn(&mut Settings)| {
        let mut s = horizon;
        f(&mut s);
        s
    };
    vec![
        ("pc", pc, true),
        ("accurate", horizon, true),
        ("radius 0", s(&|s| s.radius = 0.0), false),
        ("radius NaN", s(&|s| s.radius = f32::NAN), false),
        ("radius inf", s(&|s| s.radius = f32::INFINITY), false),
        ("bias -1", s(&|s| s.bias = -1.0), false),
        ("intensity NaN", s(&|s| s.intensity = f32::NAN), false),
        ("samples 0", s(&|s| s.samples = 0), false),
        ("samples 100", s(&|s| s.samples = 100), false),
        ("spiral_turns 0", s(&|s| s.spiral_turns = Some(0)), false),
        ("slices 0", hz(&|s| s.slices = 0), false),
        ("slices 5", hz(&|s| s.slices = 5), false),
        ("samples 13 horizon", hz(&|s| s.samples = 13), false),
        ("horizon_falloff 1", hz(&|s| s.horizon_falloff = 1.0), false),
        ("horizon_reach 0.5", hz(&|s| s.horizon_reach = 0.5), false),
        ("blur_radius 7", s(&|s| s.blur_radius = 7), false),
        ("blur_stride 0", s(&|s| s.blur_stride = 0), false),
        ("blur_stride 9", s(&|s| s.blur_stride = 9), false),
        ("sharpness -1", s(&|s| s.sharpness = -1.0), false),
        ("key_far_z 0", s(&|s| s.key_far_z = 0.0), false),
        ("temporal_floor 0", s(&|s| s.temporal_floor = 0.0), false),
        ("temporal_floor 1.5", s(&|s| s.temporal_floor = 1.5), false),
        (
            "temporal_depth_tolerance 0",
            s(&|s| s.temporal_depth_tolerance = 0.0),
            false,
        ),
        (
            "blur 0, temporal, half",
            s(&|s| {
                s.blur_radius = 0;
                s.temporal = true;
                s.half_resolution = true;
            }),
            true,
        ),
    ]
}

/// The CPU's verdict on a `w`×`h` frame with `s`: `Ok` or the error's message.
fn cpu_verdict(s: &Settings, w: usize, h: usize) -> Result<(), String> {
    let mut sao = Sao::new(*s).map_err(|e| e.to_string())?;
    let depth = vec![0.5f32; w * h];
    let image = DepthImage {
        data: &depth,
        width: w,
        height: h,
        format: DepthFormat::Window,
    };
    let p = Projection::perspective(1.0, 1.0, 0.1, 100.0).unwrap();
    sao.compute(&image, &p).map(|_| ()).map_err(|e| e.to_string())
}

/// Issue 17: `SaoPass` (new, set_settings, resize) and `GpuSao::compute` refuse exactly the
/// settings and sizes the CPU's `Sao` refuses, with the CPU's message where the reason is
/// the CPU's (a size beyond the device's texture limit may instead be the device's
/// `Unsupported`, which the CPU has no notion of).
#[test]
fn issue_17_gpu_validation_rejects_what_the_cpu_rejects() {
    let Some(mut g) = gpu() else { return };
    let (device, queue) = (g.device().clone(), g.queue().clone());
    let pipelines = g.pipelines().clone();
    let same = |what: &str, cpu: &Result<(), String>, gpu: Result<(), Error>| match (cpu, gpu) {
        (Ok(()), Ok(())) => {}
        (Err(c), Err(Error::Sao(e))) => assert_eq!(&e.to_string(), c, "{what}"),
        (
            Err(_),
            Err(Error::Unsupported {
                limit: "max_texture_dimension_2d",
                ..
            }),
        ) => {}
        (c, gpu) => panic!("{what}: CPU {c:?}, GPU {gpu:?}"),
    };
    let mut checked = 0;
    for (name, s, valid) in validation_settings() {
        assert_eq!(s.validate().is_ok(), valid, "{name}");
        let mut sizes = vec![(1, 1), (2, 2), (3, 5), (9, 4), (16, 16)];
        if valid {
            sizes.extend([(0, 8), (8, 0), (1 << 16, 1)]);
        }
        for guard_band in [0, 1, 2, 4] {
            for half_resolution in [false, true] {
                let s = Settings {
                    guard_band,
                    half_resolution,
                    ..s
                };
                for &(w, h) in &sizes {
                    let what = format!("{name}, guard band {guard_band}, half {half_resolution}, {w}x{h}");
                    let cpu = cpu_verdict(&s, w, h);
                    let desc = SaoPassDescriptor::new(w as u32, h as u32, s);
                    same(
                        &what,
                        &cpu,
                        SaoPass::with_pipelines(&device, &queue, pipelines.clone(), desc).map(|_| ()),
                    );
                    // The same verdict from a working pass asked to change.
                    let mut pass = SaoPass::with_pipelines(
                        &device,
                        &queue,
                        pipelines.clone(),
                        SaoPassDescriptor::new(16, 16, Settings::pc()),
                    )
                    .unwrap();
                    let changed = pass
                        .set_settings(s)
                        .and_then(|()| pass.resize(w as u32, h as u32));
                    same(&format!("{what} (set_settings, resize)"), &cpu, changed);
                    checked += 1;
                }
                // GpuSao::compute, which reads the image itself, on the small sizes.
                for &(w, h) in &sizes[..3] {
                    let depth = vec![0.5f32; w * h];
                    let image = DepthImage::new(&depth, w, h, DepthFormat::Window).unwrap();
                    let p = Projection::perspective(1.0, 1.0, 0.1, 100.0).unwrap();
                    let gpu = g.compute(&image, &p, &s).map(|_| ());
                    same(
                        &format!("{name} {w}x{h} GpuSao::compute"),
                        &cpu_verdict(&s, w, h),
                        gpu,
                    );
                }
            }
        }
    }
    assert!(checked > 500, "{checked}");
    // The context still works afterwards.
    let depth = vec![0.5f32; 64];
    let image = DepthImage::new(&depth, 8, 8, DepthFormat::Window).unwrap();
    g.compute(&image, &standard(8, 8), &Settings::pc()).unwrap();
}

/// Every preset with and without half resolution, temporal accumulation (three frames of a
/// turning camera) and a disparity step, on images from one pixel up to a few tiles: the
/// sizes where one-texel pyramid levels, half-size images of one texel and partial
/// workgroups meet. Every frame of every case against the CPU's, history included (the
/// CPU's fast paths meet the reference on the same sizes in `fast_path.rs`).
#[test]
fn every_feature_combination_on_tiny_images() {
    use sao::quantisation::DepthStep;
    let Some(g) = gpu() else { return };
    let anything = Expect {
        occluded: 0.0,
        lit: 0.0,
    };
    let focal_baseline = 30.0f32;
    let disparity_step = DepthStep::Disparity {
        pixels: 0.25,
        focal_baseline,
    };
    for (w, h) in [(1, 1), (1, 5), (2, 3), (5, 1), (7, 8), (17, 9), (33, 5)] {
        let p = standard(w, h);
        // A slanted plane as quarter-pixel disparity, with a few holes.
        let depth: Vec<f32> = (0..w * h)
            .map(|i| {
                let d = 12.0 - 0.31 * (i % w) as f32 - 0.17 * (i / w) as f32 + 0.05 * ((i * 37) % 7) as f32;
                if i % 11 == 7 {
                    0.0
                } else {
                    focal_baseline / ((d * 4.0).round() / 4.0)
                }
            })
            .collect();
        let image = DepthImage::new(&depth, w, h, DepthFormat::Linear).unwrap();
        for (name, preset) in [
            ("pc", Settings::pc()),
            ("accurate", Settings::accurate()),
            ("console", Settings::console()),
        ] {
            for half_resolution in [false, true] {
                for temporal in [false, true] {
                    for depth_step in [DepthStep::None, disparity_step] {
                        let s = Settings {
                            half_resolution,
                            temporal,
                            depth_step,
                            ..preset
                        };
                        let case = format!(
                            "{w}x{h} {name}, half {half_resolution}, temporal {temporal}, {depth_step:?}"
                        );
                        let (mut gpu, mut cpu) = (g.share(), Sao::new(s).unwrap());
                        for f in 0..3u32 {
                            let frame = Frame::new(Mat4::from_rotation_y(0.01 * f as f32), f);
                            cpu.compute_frame(&image, &p, &frame).unwrap();
                            let out = gpu
                                .compute_frame_with_intermediates(&image, &p, &s, &frame)
                                .unwrap_or_else(|e| panic!("{case}, frame {f}: {e}"));
                            compare(&format!("{case}, frame {f}"), &out, &cpu, anything);
                        }
                    }
                }
            }
        }
    }
}
