//! The result does not depend on the number of threads.

use glam::DVec3;
use sao::Settings;

use crate::common::{floor, perspective, render, run, Camera, Shape};

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|v| v.to_bits()).collect()
}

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
            [
                ("pyramid", bits(sao.pyramid().all_levels())),
                (
                    "raw visibility",
                    sao.raw_visibility().iter().map(|&v| v as u32).collect(),
                ),
                ("keys", sao.keys().iter().map(|&k| k as u32).collect()),
                (
                    "horizontal blur",
                    sao.blurred_h().iter().map(|&v| v as u32).collect(),
                ),
                ("final visibility", bits(sao.visibility())),
                (
                    "8-bit final visibility",
                    sao.visibility_u8().iter().map(|&v| v as u32).collect(),
                ),
            ]
        })
    };
    let one = frame(1);
    // The final output is not trivial: the test would prove nothing on a white image.
    let dark = one[5].1.iter().filter(|&&v| v < 200).count();
    assert!(dark > w * h / 50, "only {dark} occluded pixels");
    for threads in [2, 4, 5] {
        for ((what, a), (_, b)) in one.iter().zip(frame(threads)) {
            assert!(*a == b, "{what} with {threads} threads differs from one thread");
        }
    }
}
