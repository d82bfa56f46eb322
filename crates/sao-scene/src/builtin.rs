//! The built-in procedural scene: everything ambient obscurance is for, made in code with no
//! asset files, identical on every run.
//!
//! Metres, +Y up, the default camera at z = +2.5 looking toward −Z. On a 30 m × 24 m floor:
//!
//! - a **room corner** (two 3.5 m walls meeting at x = −9, z = −14) with a crate in it;
//! - **boxes** standing on the floor (contact shadows) and a **sphere** of radius 0.7 m
//!   touching it at one point;
//! - a **colonnade**: four columns (cylinders on square bases, with capitals) under an
//!   entablature, an overhang 4 m up;
//! - a back wall with a semicircular **arch** through it and an **alcove** (a niche);
//! - **stairs**: seven steps of 0.18 m rise and 0.3 m run up to a landing;
//! - **thin geometry**: a table with a 3 cm top on 4 cm legs, and a 1 cm free-standing panel;
//! - **open sky**: no ceiling; the floor ends, and the frame's top is background.

use glam::{Quat, Vec3};

use crate::camera::Camera;
use crate::scene::{Scene, Triangle};

/// The default camera of the built-in scene: eye (0.5, 2.2, 2.5) → (0.5, 1.0, −9), vertical
/// fov 60°, near 0.1 m, far 100 m, standard depth. Everything listed above is in view at
/// 16:9.
pub fn camera() -> Camera {
    Camera::look_at([0.5, 2.2, 2.5], [0.5, 1.0, -9.0], 60.0)
}

/// Builds the scene (about 6,000 triangles).
pub fn scene() -> Scene {
    let mut s = Scene::new();
    // Floor, in 2 m tiles so no triangle is huge.
    let mut floor = Vec::new();
    let (x0, x1, z0, z1, tile) = (-15.0f32, 15.0f32, -16.0f32, 8.0f32, 2.0f32);
    let (nx, nz) = (((x1 - x0) / tile) as i32, ((z1 - z0) / tile) as i32);
    for i in 0..nx {
        for k in 0..nz {
            let (xa, za) = (x0 + i as f32 * tile, z0 + k as f32 * tile);
            let p = |x: f32, z: f32| Vec3::new(x, 0.0, z);
            quad(
                &mut floor,
                p(xa, za),
                p(xa, za + tile),
                p(xa + tile, za + tile),
                p(xa + tile, za),
            );
        }
    }
    s.push_object("floor", None, floor);

    // Room corner: inner faces at x = −9 and z = −14.
    let mut corner = Vec::new();
    cuboid(
        &mut corner,
        Vec3::new(-9.2, 0.0, -14.2),
        Vec3::new(-9.0, 3.5, -6.0),
    );
    cuboid(
        &mut corner,
        Vec3::new(-9.2, 0.0, -14.2),
        Vec3::new(-3.0, 3.5, -14.0),
    );
    s.push_object("room corner", None, corner);

    let mut boxes = Vec::new();
    oriented_box(
        &mut boxes,
        Vec3::new(-6.0, 0.5, -9.0),
        Vec3::new(0.5, 0.5, 0.5),
        25f32.to_radians(),
    );
    oriented_box(
        &mut boxes,
        Vec3::new(-4.7, 0.2, -8.0),
        Vec3::new(0.3, 0.2, 0.3),
        -10f32.to_radians(),
    );
    cuboid(
        &mut boxes,
        Vec3::new(-9.0, 0.0, -14.0),
        Vec3::new(-7.8, 0.8, -13.2),
    ); // crate in the corner
    s.push_object("boxes", None, boxes);

    let mut ball = Vec::new();
    sphere(&mut ball, Vec3::new(-2.6, 0.7, -6.0), 0.7, 48, 24);
    s.push_object("sphere", None, ball);

    // Colonnade under an entablature.
    let mut columns = Vec::new();
    for &x in &[-1.0f32, 1.5, 4.0, 6.5] {
        let z = -10.0;
        cuboid(
            &mut columns,
            Vec3::new(x - 0.45, 0.0, z - 0.45),
            Vec3::new(x + 0.45, 0.3, z + 0.45),
        );
        cylinder(&mut columns, Vec3::new(x, 0.3, z), 0.3, 3.2, 32);
        cuboid(
            &mut columns,
            Vec3::new(x - 0.4, 3.5, z - 0.4),
            Vec3::new(x + 0.4, 3.75, z + 0.4),
        );
    }
    cuboid(
        &mut columns,
        Vec3::new(-1.6, 3.75, -10.6),
        Vec3::new(7.1, 4.25, -9.4),
    );
    s.push_object("colonnade", None, columns);

    // Back wall (z in [−13.4, −13]) with an arch of radius 1 centred at x = 3.5, springing at 2 m.
    let mut wall = Vec::new();
    let (zf, zb) = (-13.0f32, -13.4f32);
    let (cx, spring, r) = (3.5f32, 2.0f32, 1.0f32);
    cuboid(&mut wall, Vec3::new(-2.0, 0.0, zb), Vec3::new(cx - r, 5.0, zf));
    cuboid(&mut wall, Vec3::new(cx + r, 0.0, zb), Vec3::new(9.0, 5.0, zf));
    cuboid(
        &mut wall,
        Vec3::new(cx - r, spring + r, zb),
        Vec3::new(cx + r, 5.0, zf),
    );
    // Spandrels: between the semicircle and its bounding half-square, in 16 sectors (so the
    // half-square's corners at 45° and 135° fall on sector edges).
    let sectors = 16;
    for k in 0..sectors {
        let angle = |k: i32| std::f32::consts::PI * k as f32 / sectors as f32;
        let arc = |a: f32| Vec3::new(cx + r * a.cos(), spring + r * a.sin(), zf);
        let square = |a: f32| {
            let (c, si) = (a.cos(), a.sin());
            let m = c.abs().max(si.abs());
            Vec3::new(cx + r * c / m, spring + r * si / m, zf)
        };
        let (a, b) = (angle(k), angle(k + 1));
        prism(
            &mut wall,
            &[arc(a), square(a), square(b), arc(b)],
            Vec3::new(0.0, 0.0, zb - zf),
        );
    }
    // Alcove: a niche 1 m deep in front of the wall's right part.
    cuboid(&mut wall, Vec3::new(5.8, 0.0, -13.0), Vec3::new(6.0, 2.7, -12.0));
    cuboid(&mut wall, Vec3::new(8.0, 0.0, -13.0), Vec3::new(8.2, 2.7, -12.0));
    cuboid(&mut wall, Vec3::new(5.8, 2.5, -13.0), Vec3::new(8.2, 2.7, -12.0));
    s.push_object("arch and alcove", None, wall);

    // Stairs rising toward −Z, then a landing.
    let mut stairs = Vec::new();
    let (rise, run, z_start) = (0.18f32, 0.3f32, -6.5f32);
    for k in 0..7 {
        let top = rise * (k + 1) as f32;
        let front = z_start - run * k as f32;
        cuboid(
            &mut stairs,
            Vec3::new(7.0, 0.0, front - run),
            Vec3::new(9.5, top, front),
        );
    }
    let landing_front = z_start - run * 7.0;
    cuboid(
        &mut stairs,
        Vec3::new(7.0, 0.0, landing_front - 2.0),
        Vec3::new(9.5, rise * 7.0, landing_front),
    );
    s.push_object("stairs", None, stairs);

    // Thin geometry: a table and a free-standing panel.
    let mut thin = Vec::new();
    let (tx, tz) = (2.5f32, -4.5f32);
    cuboid(
        &mut thin,
        Vec3::new(tx - 0.8, 0.75, tz - 0.4),
        Vec3::new(tx + 0.8, 0.78, tz + 0.4),
    );
    for (dx, dz) in [(-0.7f32, -0.3f32), (0.7, -0.3), (-0.7, 0.3), (0.7, 0.3)] {
        let (lx, lz) = (tx + dx, tz + dz);
        cuboid(
            &mut thin,
            Vec3::new(lx - 0.02, 0.0, lz - 0.02),
            Vec3::new(lx + 0.02, 0.75, lz + 0.02),
        );
    }
    cuboid(
        &mut thin,
        Vec3::new(-0.6, 0.0, -7.005),
        Vec3::new(0.9, 1.0, -6.995),
    );
    s.push_object("thin geometry", None, thin);
    s
}

/// Two triangles for the quad a b c d (in order around it).
pub fn quad(out: &mut Vec<Triangle>, a: Vec3, b: Vec3, c: Vec3, d: Vec3) {
    out.push([a, b, c]);
    out.push([a, c, d]);
}

/// An axis-aligned box from `lo` to `hi` (12 triangles).
pub fn cuboid(out: &mut Vec<Triangle>, lo: Vec3, hi: Vec3) {
    let c = (lo + hi) * 0.5;
    oriented_box(out, c, (hi - lo) * 0.5, 0.0);
}

/// A box centred at `c` with half extents `half`, turned `yaw` radians about +Y.
pub fn oriented_box(out: &mut Vec<Triangle>, c: Vec3, half: Vec3, yaw: f32) {
    let q = Quat::from_rotation_y(yaw);
    let p = |sx: f32, sy: f32, sz: f32| c + q * (half * Vec3::new(sx, sy, sz));
    let v = [
        p(-1.0, -1.0, -1.0),
        p(1.0, -1.0, -1.0),
        p(1.0, 1.0, -1.0),
        p(-1.0, 1.0, -1.0),
        p(-1.0, -1.0, 1.0),
        p(1.0, -1.0, 1.0),
        p(1.0, 1.0, 1.0),
        p(-1.0, 1.0, 1.0),
    ];
    for [a, b, cc, d] in [
        [0, 3, 2, 1], // −z
        [4, 5, 6, 7], // +z
        [0, 4, 7, 3], // −x
        [1, 2, 6, 5], // +x
        [0, 1, 5, 4], // −y
        [3, 7, 6, 2], // +y
    ] {
        quad(out, v[a], v[b], v[cc], v[d]);
    }
}

/// An upright cylinder standing on `base` (centre of its bottom cap), with both caps.
pub fn cylinder(out: &mut Vec<Triangle>, base: Vec3, radius: f32, height: f32, segments: u32) {
    let top = base + Vec3::Y * height;
    let rim = |i: u32| {
        let a = std::f32::consts::TAU * i as f32 / segments as f32;
        Vec3::new(radius * a.cos(), 0.0, radius * a.sin())
    };
    for i in 0..segments {
        let (a, b) = (rim(i), rim(i + 1));
        quad(out, base + a, base + b, top + b, top + a);
        out.push([base, base + b, base + a]);
        out.push([top, top + a, top + b]);
    }
}

/// A UV sphere.
pub fn sphere(out: &mut Vec<Triangle>, c: Vec3, radius: f32, longitudes: u32, latitudes: u32) {
    let p = |i: u32, j: u32| {
        let phi = std::f32::consts::TAU * i as f32 / longitudes as f32;
        let theta = std::f32::consts::PI * j as f32 / latitudes as f32;
        c + radius * Vec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin())
    };
    for j in 0..latitudes {
        for i in 0..longitudes {
            let (a, b, cc, d) = (p(i, j), p(i + 1, j), p(i + 1, j + 1), p(i, j + 1));
            if j != 0 {
                out.push([a, b, cc]);
            }
            if j + 1 != latitudes {
                out.push([a, cc, d]);
            }
        }
    }
}

/// A prism: the convex planar polygon `face` swept along `depth`, with both ends closed.
pub fn prism(out: &mut Vec<Triangle>, face: &[Vec3], depth: Vec3) {
    let n = face.len();
    for i in 1..n.saturating_sub(1) {
        out.push([face[0], face[i], face[i + 1]]);
        out.push([face[0] + depth, face[i + 1] + depth, face[i] + depth]);
    }
    for i in 0..n {
        let (a, b) = (face[i], face[(i + 1) % n]);
        quad(out, a, b, b + depth, a + depth);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deterministic_and_bounded() {
        let a = scene();
        let b = scene();
        assert_eq!(a.triangles(), b.triangles());
        assert!(
            a.triangle_count() > 3000 && a.triangle_count() < 20_000,
            "{}",
            a.triangle_count()
        );
        let (lo, hi) = a.bounds().unwrap();
        assert!(lo.y >= -1e-6 && hi.y <= 5.0 + 1e-6, "{lo} {hi}");
        camera().validate().unwrap();
    }
}
