//! Ray-cast depth and ground truth against closed forms.

use glam::{DMat4, DVec3, DVec4, Vec3};
use sao::{ClipDepth, Intrinsics, Projection};
use sao_scene::builtin::{cuboid, quad};
use sao_scene::ground_truth::{self, obscurance_at_point, Progress, TruthSettings};
use sao_scene::{render, Camera, Scene, Tracer, View};

fn projections(w: u32, h: u32) -> Vec<(&'static str, Projection)> {
    let fovy = 50f64.to_radians();
    let aspect = w as f64 / h as f64;
    let gl = {
        let (n, f) = (0.1, 50.0);
        let t = 1.0 / (fovy / 2.0).tan();
        DMat4::from_cols(
            DVec4::new(t / aspect, 0.0, 0.0, 0.0),
            DVec4::new(0.0, t, 0.0, 0.0),
            DVec4::new(0.0, 0.0, (f + n) / (n - f), -1.0),
            DVec4::new(0.0, 0.0, 2.0 * f * n / (n - f), 0.0),
        )
    };
    let k = Intrinsics {
        fx: 30.0,
        fy: 31.0,
        cx: 14.0,
        cy: 11.5,
        width: w,
        height: h,
    };
    vec![
        (
            "standard",
            Projection::perspective(fovy, aspect, 0.1, 50.0).unwrap(),
        ),
        (
            "reversed",
            Projection::perspective_reversed(fovy, aspect, 0.1, 50.0).unwrap(),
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
            Projection::from_intrinsics(&k, 0.1, 50.0, false).unwrap(),
        ),
        (
            "ortho",
            Projection::orthographic(6.0, aspect, 0.1, 50.0, false).unwrap(),
        ),
        (
            "ortho reversed",
            Projection::orthographic(6.0, aspect, 0.1, 50.0, true).unwrap(),
        ),
    ]
}

#[test]
fn depth_of_a_facing_plane_is_the_closed_form_for_every_projection() {
    let (w, h) = (32, 24);
    let mut tris = Vec::new();
    let z = -5.0f32;
    let e = 100.0;
    quad(
        &mut tris,
        Vec3::new(-e, -e, z),
        Vec3::new(e, -e, z),
        Vec3::new(e, e, z),
        Vec3::new(-e, e, z),
    );
    let tracer = Tracer::new(&Scene::from_triangles(tris));
    let view_matrix = Camera::look_at([0.0, 0.0, 0.0], [0.0, 0.0, -1.0], 50.0).view_matrix();
    for (name, p) in projections(w, h) {
        let view = View::new(view_matrix, p, w, h).unwrap();
        let frame = render(&tracer, &view);
        let want = p.depth_from_z(-5.0) as f32;
        for (i, &d) in frame.depth.iter().enumerate() {
            assert!(
                (d - want).abs() <= 1e-6,
                "{name}: pixel {i}: depth {d}, want {want}"
            );
            assert!((frame.linear_depth[i] - 5.0).abs() < 1e-4, "{name}");
            let n = frame.normals[i];
            assert!((n[2] - 1.0).abs() < 1e-6, "{name}: normal {n:?}");
        }
        // Nothing beyond the far plane: a plane at 60 m is background.
        let mut far = Vec::new();
        quad(
            &mut far,
            Vec3::new(-e, -e, -60.0),
            Vec3::new(e, -e, -60.0),
            Vec3::new(e, e, -60.0),
            Vec3::new(-e, e, -60.0),
        );
        let frame = render(&Tracer::new(&Scene::from_triangles(far)), &view);
        let infinite = name.starts_with("infinite");
        for &d in &frame.depth {
            if infinite {
                assert!((d - p.depth_from_z(-60.0) as f32).abs() < 1e-6, "{name}");
            } else {
                assert_eq!(d, p.clear_depth(), "{name}");
            }
        }
    }
}

/// Slab intersection of a ray with an axis-aligned box; the entry t if it enters ahead.
fn ray_box(o: DVec3, d: DVec3, lo: DVec3, hi: DVec3) -> Option<f64> {
    let inv = d.recip();
    let (t0, t1) = ((lo - o) * inv, (hi - o) * inv);
    let tmin = t0.min(t1).max_element();
    let tmax = t0.max(t1).min_element();
    (tmax >= tmin && tmin > 0.0).then_some(tmin)
}

#[test]
fn depth_of_a_box_on_a_floor_is_the_closed_form() {
    let (w, h) = (64, 48);
    let (lo, hi) = (Vec3::new(-0.5, 0.0, -3.5), Vec3::new(0.5, 1.0, -2.5));
    let mut tris = Vec::new();
    cuboid(&mut tris, lo, hi);
    let e = 50.0;
    quad(
        &mut tris,
        Vec3::new(-e, 0.0, -e),
        Vec3::new(-e, 0.0, e),
        Vec3::new(e, 0.0, e),
        Vec3::new(e, 0.0, -e),
    );
    let tracer = Tracer::new(&Scene::from_triangles(tris));
    let camera = Camera::look_at([0.7, 1.6, 1.0], [0.0, 0.4, -3.0], 55.0);
    let (lo, hi) = (lo.as_dvec3(), hi.as_dvec3());
    for (name, p) in projections(w, h) {
        let view = View::new(camera.view_matrix(), p, w, h).unwrap();
        let frame = render(&tracer, &view);
        let inv = view.view.inverse();
        let mut checked = 0;
        for y in 0..h {
            for x in 0..w {
                let s = [x as f64 + 0.5, y as f64 + 0.5];
                let (o, d) = p.view_ray(s, w, h);
                let (wo, wd) = (inv.transform_point3(o), inv.transform_vector3(d));
                // Only hits past the near plane count (t = −z for these rays), as a rasteriser clips.
                let near = 0.1;
                let floor = Some(-wo.y / wd.y).filter(|&t| wd.y < 0.0 && t >= near);
                let boxed = ray_box(wo, wd, lo, hi).filter(|&t| t >= near);
                let t = match (floor, boxed) {
                    (Some(a), Some(b)) => a.min(b),
                    (a, b) => a.or(b).unwrap_or(f64::INFINITY),
                };
                // Skip rays that graze a box edge, where f32 rounding may pick either side.
                let hit = wo + wd * t;
                let near_edge = boxed.is_some() && {
                    let inside = |v: f64, a: f64, b: f64| (v - a).abs().min((v - b).abs());
                    let ds = [
                        inside(hit.x, lo.x, hi.x),
                        inside(hit.y, lo.y, hi.y),
                        inside(hit.z, lo.z, hi.z),
                    ];
                    let mut s = ds;
                    s.sort_by(f64::total_cmp);
                    s[1] < 1e-3
                };
                let i = (y * w + x) as usize;
                let z = o.z - t;
                let want = if t.is_finite() && -z <= 50.0 {
                    p.depth_from_z(z) as f32
                } else {
                    p.clear_depth()
                };
                if near_edge || (want - frame.depth[i]).abs() <= 2e-6 {
                    checked += usize::from(!near_edge);
                    continue;
                }
                let got_z = p.z_from_depth(frame.depth[i] as f64);
                assert!(
                    ((got_z - z) / z).abs() < 1e-5,
                    "{name}: pixel ({x}, {y}): depth {} (z {got_z}), closed form {want} (z {z})",
                    frame.depth[i]
                );
                checked += 1;
            }
        }
        assert!(
            checked > (w * h) as usize * 9 / 10,
            "{name}: only {checked} pixels checked"
        );
    }
}

fn plane_y(y: f32, e: f32) -> Vec<[Vec3; 3]> {
    let mut t = Vec::new();
    quad(
        &mut t,
        Vec3::new(-e, y, -e),
        Vec3::new(-e, y, e),
        Vec3::new(e, y, e),
        Vec3::new(e, y, -e),
    );
    t
}

fn settings(rays: u32) -> TruthSettings {
    TruthSettings {
        radius: 1.0,
        rays,
        ..TruthSettings::default()
    }
}

#[test]
fn truth_on_an_open_plane_is_one() {
    let tracer = Tracer::new(&Scene::from_triangles(plane_y(0.0, 50.0)));
    let (v, wv) = obscurance_at_point(&tracer, Vec3::new(0.3, 0.0, -0.2), Vec3::Y, &settings(256), 1, 2);
    assert_eq!((v, wv), (1.0, 1.0));
    // Through the whole pipeline: every visible pixel of the plane is 1, the sky is masked.
    let camera = Camera::look_at([0.0, 1.5, 3.0], [0.0, 0.0, -3.0], 60.0);
    let view = camera.view(40, 30).unwrap();
    let truth = ground_truth::obscurance(&tracer, &view, &settings(64), None).unwrap();
    assert!(truth.mask.iter().any(|&m| m) && truth.mask.iter().any(|&m| !m));
    assert!(truth.visibility.iter().all(|&v| v == 1.0));
}

/// Cosine-weighted fraction of the hemisphere over a floor point at distance a·r from two
/// walls that meet at a right angle (x = 0 and z = 0 planes): the region x ≥ −a, z ≥ −a of
/// the unit disk (Malley: cosine-weighted directions project uniformly onto the disk), over π.
fn corner_visibility(a: f64) -> f64 {
    let steps = 200_000;
    let (x0, x1) = (-a, 1.0);
    let dx = (x1 - x0) / steps as f64;
    let mut area = 0.0;
    for i in 0..steps {
        let x = x0 + (i as f64 + 0.5) * dx;
        let top = (1.0 - x * x).max(0.0).sqrt();
        let bottom = (-a).max(-top);
        area += (top - bottom).max(0.0) * dx;
    }
    area / std::f64::consts::PI
}

#[test]
fn truth_in_the_inner_corner_of_a_box_is_a_quarter() {
    // Floor y = 0 and walls x = 0, z = 0, all extending far into +x, +y, +z.
    let e = 20.0f32;
    let mut t = Vec::new();
    quad(
        &mut t,
        Vec3::ZERO,
        Vec3::new(0.0, 0.0, e),
        Vec3::new(e, 0.0, e),
        Vec3::new(e, 0.0, 0.0),
    );
    quad(
        &mut t,
        Vec3::ZERO,
        Vec3::new(0.0, e, 0.0),
        Vec3::new(0.0, e, e),
        Vec3::new(0.0, 0.0, e),
    );
    quad(
        &mut t,
        Vec3::ZERO,
        Vec3::new(e, 0.0, 0.0),
        Vec3::new(e, e, 0.0),
        Vec3::new(0.0, e, 0.0),
    );
    let tracer = Tracer::new(&Scene::from_triangles(t));
    let n = 4096;
    let delta = 1e-3f32;
    let want = corner_visibility(delta as f64);
    assert!((want - 0.25).abs() < 2e-3, "{want}"); // the quarter-space value, δ → 0
    let sigma = (want * (1.0 - want) / n as f64).sqrt();
    for (x, y) in [(0, 0), (5, 9), (100, 3)] {
        let (v, _) = obscurance_at_point(&tracer, Vec3::new(delta, 0.0, delta), Vec3::Y, &settings(n), x, y);
        assert!(
            (v as f64 - want).abs() < 3.0 * sigma,
            "corner visibility {v}, closed form {want:.4} ± {:.4}",
            3.0 * sigma
        );
    }
    // One wall only (a dihedral edge) at distance a·r: rays with disk x < −a hit it within r;
    // that disk segment's area is acos(a) − a·√(1 − a²).
    let a = 0.1f64;
    let tracer = Tracer::new(&Scene::from_triangles(t_half(e)));
    let want = 1.0 - ((a).acos() - a * (1.0 - a * a).sqrt()) / std::f64::consts::PI;
    let (v, _) = obscurance_at_point(
        &tracer,
        Vec3::new(a as f32, 0.0, 5.0),
        Vec3::Y,
        &settings(n),
        7,
        7,
    );
    let sigma = (want * (1.0 - want) / n as f64).sqrt();
    assert!(
        (v as f64 - want).abs() < 3.0 * sigma,
        "edge visibility {v}, closed form {want:.4}"
    );
}

fn t_half(e: f32) -> Vec<[Vec3; 3]> {
    let mut t = Vec::new();
    quad(
        &mut t,
        Vec3::new(0.0, 0.0, -e),
        Vec3::new(0.0, e, -e),
        Vec3::new(0.0, e, e),
        Vec3::new(0.0, 0.0, e),
    );
    t
}

#[test]
fn truth_under_a_large_overhang_matches_the_cosine_weighted_fraction() {
    // A ray at angle θ from the normal reaches a ceiling at height h after t = h / cos θ, so it
    // is occluded iff cos θ > h/r. Cosine-weighted, cos²θ is uniform: visibility = (h/r)².
    // Weighted by 1 − t²/r²: visibility = a²(1 − ln a²) with a = h/r.
    let r = 1.0f64;
    for h in [0.25f64, 0.6] {
        let mut tris = plane_y(0.0, 30.0);
        tris.extend(plane_y(h as f32, 30.0));
        let tracer = Tracer::new(&Scene::from_triangles(tris));
        let n = 4096;
        let a2 = (h / r) * (h / r);
        let want = a2;
        let want_weighted = a2 * (1.0 - a2.ln());
        let (v, wv) = obscurance_at_point(&tracer, Vec3::ZERO, Vec3::Y, &settings(n), 3, 4);
        let sigma = (want * (1.0 - want) / n as f64).sqrt();
        assert!((v as f64 - want).abs() < 3.0 * sigma, "h {h}: {v} vs {want:.4}");
        assert!(
            (wv as f64 - want_weighted).abs() < 3.0 * sigma.max(0.005),
            "h {h}: weighted {wv} vs {want_weighted:.4}"
        );
    }
}

#[test]
fn truth_is_deterministic_reports_progress_and_strides() {
    let (scene, camera) = Scene::builtin();
    let tracer = Tracer::new(&scene);
    let view = camera.view(64, 36).unwrap();
    let calls = std::sync::atomic::AtomicUsize::new(0);
    let progress = |p: Progress| {
        assert!(p.done <= p.total && p.total == 9);
        calls.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    };
    let s = TruthSettings {
        rays: 32,
        stride: 4,
        ..TruthSettings::default()
    };
    let a = ground_truth::obscurance(&tracer, &view, &s, Some(&progress)).unwrap();
    assert_eq!(calls.into_inner(), 9);
    let b = ground_truth::obscurance(&tracer, &view, &s, None).unwrap();
    assert_eq!(a, b);
    // The stride-4 grid samples the same pixels, with the same jitter, as stride 1.
    let full = ground_truth::obscurance(&tracer, &view, &TruthSettings { stride: 1, ..s }, None).unwrap();
    let sampled = a.sample_frame(&full.visibility).unwrap();
    assert_eq!(sampled, a.visibility);
    let other_seed = ground_truth::obscurance(&tracer, &view, &TruthSettings { seed: 9, ..s }, None).unwrap();
    assert_ne!(other_seed.visibility, a.visibility);
    assert!(ground_truth::obscurance(&tracer, &view, &TruthSettings { rays: 0, ..s }, None).is_err());
}
