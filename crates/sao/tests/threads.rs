//! The result does not depend on the number of threads.

use glam::DVec3;
use sao::Settings;

use crate::common::{floor, perspective, render, run, Camera, Shape};

#[test]
fn one_thread_and_many_give_identical_bytes() {
    let (w, h) = (203, 117); // odd sizes exercise partial quads and rows
    let p = perspective(w, h);
    let cam = Camera::look_at(DVec3::new(0.3, 1.4, 3.5), DVec3::new(0.0, 0.4, 0.0), p);
    let shapes = [
        floor(),
        Shape::Aabb {
            min: DVec3::new(-0.5, 0.0, -0.5),
            max: DVec3::new(0.5, 1.0, 0.5),
        },
        Shape::Sphere {
            centre: DVec3::new(1.2, 0.4, 0.3),
            radius: 0.4,
        },
    ];
    let depth = render(&shapes, &cam, w, h);
    let settings = Settings {
        guard_band: 3,
        ..Settings::pc()
    };
    let frame = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let sao = run(&depth, w, h, &p, settings);
            (
                sao.pyramid().level(3).to_vec(),
                sao.raw_visibility().to_vec(),
                sao.keys().to_vec(),
                sao.blurred_h().to_vec(),
                sao.visibility().iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            )
        })
    };
    let one = frame(1);
    for threads in [2, 5] {
        assert!(one == frame(threads), "{threads} threads differ from one");
    }
}
