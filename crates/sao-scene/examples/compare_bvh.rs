//! obvhs against the `bvh` crate on Crytek Sponza: build time and 1920×1080 primary rays
//! from the atrium camera, with the same triangle test (obvhs's Möller–Trumbore) on both so
//! that only the hierarchy differs. Backs the choice stated in `sao_scene::tracer`.
//!
//! `SAO_DATA_DIR=… cargo run --release -p sao-scene --features compare-bvh --example compare_bvh`

use std::time::Instant;

use bvh::aabb::{Aabb, Bounded};
use bvh::bounding_hierarchy::{BHShape, BoundingHierarchy};
use glam::Vec3A;
use nalgebra::{Point3, Vector3};
use rayon::prelude::*;
use sao_scene::shared::{self, SharedScene};
use sao_scene::Tracer;

struct Shape {
    tri: obvhs::triangle::Triangle,
    node: usize,
}

impl Bounded<f32, 3> for Shape {
    fn aabb(&self) -> Aabb<f32, 3> {
        let p = |v: Vec3A| Point3::new(v.x, v.y, v.z);
        Aabb::empty()
            .grow(&p(self.tri.v0))
            .grow(&p(self.tri.v1))
            .grow(&p(self.tri.v2))
    }
}

impl BHShape<f32, 3> for Shape {
    fn set_bh_node_index(&mut self, index: usize) {
        self.node = index;
    }
    fn bh_node_index(&self) -> usize {
        self.node
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = shared::data_dir().ok_or("skipped: SAO_DATA_DIR is unset")?;
    let scene = SharedScene::CrytekSponza.load(&dir)?;
    let camera = SharedScene::CrytekSponza.camera().ok_or("no camera")?;
    let (w, h) = (1920u32, 1080u32);
    let view = camera.view(w, h)?;
    let inverse = view.view.inverse();
    let rays: Vec<(glam::Vec3, glam::Vec3)> = (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .map(|(x, y)| {
            let (o, d) = view.projection.view_ray([x as f64 + 0.5, y as f64 + 0.5], w, h);
            (
                inverse.transform_point3(o).as_vec3(),
                (inverse.transform_vector3(d).normalize().as_vec3() + glam::Vec3::ZERO),
            )
        })
        .collect();
    println!(
        "Sponza: {} triangles, {} rays, {} threads",
        scene.triangle_count(),
        rays.len(),
        rayon::current_num_threads()
    );

    for round in 0..2 {
        let t0 = Instant::now();
        let tracer = Tracer::new(&scene);
        let t1 = Instant::now();
        let hits_o = rays
            .par_iter()
            .filter(|(o, d)| tracer.closest_hit(*o, *d, 0.0, f32::INFINITY).is_some())
            .count();
        let t2 = Instant::now();

        let t3 = Instant::now();
        let mut shapes: Vec<Shape> = scene
            .triangles()
            .iter()
            .map(|t| Shape {
                tri: obvhs::triangle::Triangle {
                    v0: t[0].into(),
                    v1: t[1].into(),
                    v2: t[2].into(),
                },
                node: 0,
            })
            .collect();
        let tree = bvh::bvh::Bvh::build_par(&mut shapes);
        let t4 = Instant::now();
        let hits_b = rays
            .par_iter()
            .filter(|(o, d)| {
                let ray = bvh::ray::Ray::new(Point3::new(o.x, o.y, o.z), Vector3::new(d.x, d.y, d.z));
                let probe = obvhs::ray::Ray::new_inf(Vec3A::from(*o), Vec3A::from(*d));
                let mut best = f32::INFINITY;
                for s in tree.nearest_traverse_iterator(&ray, &shapes) {
                    // Candidates come nearest box first: stop once a box starts beyond the best hit.
                    match ray.intersection_slice_for_aabb(&s.aabb()) {
                        Some((enter, _)) if enter > best => break,
                        _ => {}
                    }
                    best = best.min(s.tri.intersect(&probe));
                }
                best.is_finite()
            })
            .count();
        let t5 = Instant::now();
        println!(
            "round {round}: obvhs build {:.3} s, rays {:.3} s ({hits_o} hits) | bvh build {:.3} s, rays {:.3} s ({hits_b} hits)",
            (t1 - t0).as_secs_f64(),
            (t2 - t1).as_secs_f64(),
            (t4 - t3).as_secs_f64(),
            (t5 - t4).as_secs_f64()
        );
    }
    Ok(())
}
