//! Ray casting through a bounding volume hierarchy (the `obvhs` crate).
//!
//! Why `obvhs` and not `bvh`: on Crytek Sponza (262,267 triangles) on this 2-core machine,
//! obvhs builds its compressed 8-wide BVH (PLOC, parallel) and casts 1920×1080 primary rays
//! several times faster than `bvh` 0.13 builds its binary SAH tree and casts the same rays;
//! it matches this workspace's glam, and is maintained. The numbers are in
//! docs/PERFORMANCE.md ("Scenes and truth") and come from `examples/compare_bvh.rs`.

use std::time::{Duration, Instant};

use glam::{Vec3, Vec3A};
use obvhs::cwbvh::CwBvh;
use obvhs::ray::{Ray, RayHit};

use crate::scene::Scene;

/// Builds the BVH on a thread with a stack sized to the input: obvhs converts its binary
/// tree to the wide one recursively, and degenerate input (100,000 copies of one triangle)
/// makes that tree a chain deep enough to overflow an 8 MiB stack. Only the pages touched are
/// committed, so the large reservation costs nothing in the usual case.
fn build_with_deep_stack(triangles: &[obvhs::triangle::Triangle]) -> CwBvh {
    let build = || {
        obvhs::cwbvh::builder::build_cwbvh_from_tris(
            triangles,
            obvhs::BvhBuildParams::medium_build(),
            &mut Duration::default(),
        )
    };
    let stack = (16usize << 20)
        .saturating_add(triangles.len().saturating_mul(1024))
        .min(4 << 30);
    std::thread::scope(|scope| {
        match std::thread::Builder::new()
            .name("sao-scene bvh build".into())
            .stack_size(stack)
            .spawn_scoped(scope, build)
        {
            Ok(handle) => match handle.join() {
                Ok(bvh) => bvh,
                Err(panic) => std::panic::resume_unwind(panic),
            },
            // No thread to be had: build here, as the caller's stack allows.
            Err(_) => build(),
        }
    })
}

/// `direction` with −0.0 components made +0.0: obvhs 0.4's wide-BVH traversal misses
/// every hit of a ray whose direction has a −0.0 component (a pinhole ray through the
/// principal point has one), so no ray reaches it with one.
#[inline]
fn canonical(direction: Vec3) -> Vec3A {
    Vec3A::from(direction + Vec3::ZERO)
}

/// The closest intersection along a ray.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Ray parameter of the hit, in units of the ray direction's length.
    pub t: f32,
    /// Index of the triangle in [`Scene::triangles`].
    pub triangle: u32,
    /// Unit geometric normal of the triangle, as wound (not oriented to the ray).
    pub normal: Vec3,
}

/// A scene prepared for ray casting: the BVH and the triangles in BVH order.
///
/// Building it is the costly step (Sponza: see docs/PERFORMANCE.md); build once and share
/// it (it is `Sync`) between [`crate::render()`], [`crate::ground_truth::obscurance`] and
/// [`crate::quality::evaluate`].
#[derive(Debug, Clone)]
pub struct Tracer {
    bvh: Option<CwBvh>,
    triangles: Vec<obvhs::triangle::Triangle>,
    /// For each triangle in BVH order, its index in the scene.
    original: Vec<u32>,
    build_time: Duration,
}

impl Tracer {
    /// Builds the BVH over `scene`'s triangles (degenerate ones, of zero area, are skipped:
    /// no ray can hit them). Uses rayon.
    pub fn new(scene: &Scene) -> Tracer {
        let start = Instant::now();
        let mut kept = Vec::with_capacity(scene.triangle_count());
        let mut kept_index = Vec::with_capacity(scene.triangle_count());
        for (i, t) in scene.triangles().iter().enumerate() {
            let tri = obvhs::triangle::Triangle {
                v0: Vec3A::from(t[0]),
                v1: Vec3A::from(t[1]),
                v2: Vec3A::from(t[2]),
            };
            let n = (tri.v1 - tri.v0).cross(tri.v2 - tri.v0);
            if n.length_squared() > 0.0 && n.is_finite() {
                kept.push(tri);
                kept_index.push(i as u32);
            }
        }
        if kept.is_empty() {
            return Tracer {
                bvh: None,
                triangles: Vec::new(),
                original: Vec::new(),
                build_time: start.elapsed(),
            };
        }
        let bvh = build_with_deep_stack(&kept);
        // Lay the triangles out in BVH order so a leaf's primitive id indexes them directly.
        let triangles = bvh.primitive_indices.iter().map(|&i| kept[i as usize]).collect();
        let original = bvh
            .primitive_indices
            .iter()
            .map(|&i| kept_index[i as usize])
            .collect();
        Tracer {
            bvh: Some(bvh),
            triangles,
            original,
            build_time: start.elapsed(),
        }
    }

    /// Wall-clock time [`Tracer::new`] took.
    pub fn build_time(&self) -> Duration {
        self.build_time
    }

    /// Triangles in the BVH (the scene's, less degenerate ones).
    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// The closest hit with `t` in `[tmin, tmax]` along `origin + t·direction`, if any.
    /// `direction` need not be unit length; `t` is in its units.
    #[inline]
    pub fn closest_hit(&self, origin: Vec3, direction: Vec3, tmin: f32, tmax: f32) -> Option<Hit> {
        let bvh = self.bvh.as_ref()?;
        let ray = Ray::new(Vec3A::from(origin), canonical(direction), tmin, tmax);
        let mut hit = RayHit::none();
        if bvh.ray_traverse(ray, &mut hit, |r, id| self.triangles[id].intersect(r)) {
            let id = hit.primitive_id as usize;
            Some(Hit {
                t: hit.t,
                triangle: self.original[id],
                normal: Vec3::from(self.triangles[id].compute_normal()),
            })
        } else {
            None
        }
    }

    /// Whether anything lies along `origin + t·direction` for t in `[tmin, tmax]` (stops at
    /// the first hit found, which is cheaper than [`Tracer::closest_hit`]).
    #[inline]
    pub fn occluded(&self, origin: Vec3, direction: Vec3, tmin: f32, tmax: f32) -> bool {
        let Some(bvh) = self.bvh.as_ref() else {
            return false;
        };
        let ray = Ray::new(Vec3A::from(origin), canonical(direction), tmin, tmax);
        !bvh.ray_traverse_miss(ray, |r, id| self.triangles[id].intersect(r))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hits_a_quad_and_misses_beside_it() {
        let a = Vec3::new(-1.0, -1.0, -5.0);
        let b = Vec3::new(1.0, -1.0, -5.0);
        let c = Vec3::new(1.0, 1.0, -5.0);
        let d = Vec3::new(-1.0, 1.0, -5.0);
        let degenerate = [a, a, b];
        let scene = Scene::from_triangles(vec![degenerate, [a, b, c], [a, c, d]]);
        let tracer = Tracer::new(&scene);
        assert_eq!(tracer.triangle_count(), 2);
        let hit = tracer
            .closest_hit(Vec3::ZERO, Vec3::new(0.2, 0.1, -1.0), 0.0, f32::INFINITY)
            .unwrap();
        assert!((hit.t - 5.0).abs() < 1e-5);
        assert!(hit.triangle == 1 || hit.triangle == 2);
        assert!((hit.normal.z.abs() - 1.0).abs() < 1e-6);
        assert!(tracer
            .closest_hit(Vec3::ZERO, Vec3::new(0.5, 0.0, -1.0), 0.0, 4.9)
            .is_none());
        assert!(tracer
            .closest_hit(Vec3::ZERO, Vec3::new(0.0, 0.3, 1.0), 0.0, f32::INFINITY)
            .is_none());
        assert!(tracer.occluded(Vec3::ZERO, Vec3::new(0.0, 0.0, -1.0), 0.0, 6.0));
        assert!(!tracer.occluded(Vec3::ZERO, Vec3::new(0.0, 0.0, -1.0), 0.0, 4.0));
        // A −0.0 direction component (obvhs 0.4 misses those unless canonicalised).
        assert!(tracer
            .closest_hit(Vec3::ZERO, Vec3::new(-0.0, 0.0, -1.0), 0.1, 50.0)
            .is_some());
        let empty = Tracer::new(&Scene::new());
        assert!(empty.closest_hit(Vec3::ZERO, Vec3::X, 0.0, 1.0).is_none());
    }
}
