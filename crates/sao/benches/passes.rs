//! Criterion benchmarks of each pass and the whole frame (DESIGN.md §3) at 1280×720 and
//! 1920×1080 with r = 0.15, 1 and 4 m, on a seeded analytic scene (floor, boxes, spheres).
//! Passes run with the fastest kernels of this CPU (`Isa::best()`); `obscurance_reference`
//! is the scalar oracle, for the ratio. `upsample` (half resolution's) and `temporal` (the
//! accumulation of a still camera's frame into a full history) are the full-size resolve
//! passes on their own; `condition` is quantised depth's pre-pass
//! (`sao::quantisation`).
//! These are benchmarks, not timed tests; `sao bench` times whole frames on the built-in
//! scene and is what docs/PERFORMANCE.md quotes.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use glam::DVec3;
use sao::blur::{blur_f32_with, blur_u8_with, Axis};
use sao::obscurance::{raw_obscurance, raw_obscurance_with, spiral_taps};
use sao::pyramid::ZPyramid;
use sao::quantisation::{condition_depth_with, DepthStep};
use sao::temporal::accumulate_with;
use sao::upsample::upsample_with;
use sao::{csz, DepthFormat, DepthImage, Isa, Sao, SaoUniforms, Settings};

#[path = "../tests/common/mod.rs"]
mod common;
use common::{floor, perspective, render, Camera, Rng, Shape};

fn scene(w: usize, h: usize) -> (Vec<f32>, sao::Projection) {
    let p = perspective(w, h);
    let cam = Camera::look_at(DVec3::new(0.5, 1.7, 5.0), DVec3::new(0.0, 0.5, 0.0), p);
    let mut rng = Rng(0x5A0);
    let mut shapes = vec![floor()];
    for _ in 0..12 {
        let c = DVec3::new(
            rng.next_f32() as f64 * 6.0 - 3.0,
            0.0,
            rng.next_f32() as f64 * 6.0 - 4.0,
        );
        let s = 0.2 + rng.next_f32() as f64 * 0.6;
        shapes.push(Shape::Aabb {
            min: c - DVec3::new(s, 0.0, s),
            max: c + DVec3::new(s, 2.0 * s, s),
        });
        shapes.push(Shape::Sphere {
            centre: c + DVec3::new(s, 2.5 * s, 0.0),
            radius: 0.5 * s,
        });
    }
    (render(&shapes, &cam, w, h), p)
}

fn passes(c: &mut Criterion) {
    let isa = Isa::best();
    for (w, h) in [(1280, 720), (1920, 1080)] {
        let (depth, projection) = scene(w, h);
        let image = DepthImage::new(&depth, w, h, DepthFormat::Window).unwrap();
        let size = format!("{w}x{h}");
        let mut group = c.benchmark_group(format!("sao/{size}"));
        group.sample_size(10);
        for radius in [0.15f32, 1.0, 4.0] {
            let settings = Settings {
                radius,
                ..Settings::pc()
            };
            let u = SaoUniforms::new(&settings, &projection, w as u32, h as u32, DepthFormat::Window);
            let taps = spiral_taps(settings.samples, settings.effective_spiral_turns());
            let mut zs = ZPyramid::new();
            zs.resize(w, h);
            csz::reconstruct(&image, &u, zs.level0_mut()).unwrap();
            zs.build();
            let (mut vis, mut keys) = (vec![0u8; w * h], vec![0u16; w * h]);
            raw_obscurance(&u, &taps, &zs, &mut vis, &mut keys);
            let r = format!("r={radius}");
            if radius == 1.0 {
                group.bench_function("csz", |b| {
                    b.iter(|| csz::reconstruct_with(isa, &image, &u, zs.level0_mut()).unwrap())
                });
                group.bench_function("pyramid", |b| b.iter(|| zs.build_with(isa)));
                zs.build(); // with the source pixels, for the reference below
                let mut out = vec![0u8; w * h];
                group.bench_function("blur_h", |b| {
                    b.iter(|| blur_u8_with(isa, &u, &vis, &keys, Axis::Horizontal, &mut out))
                });
                let mut out = vec![0f32; w * h];
                group.bench_function("blur_v", |b| {
                    b.iter(|| blur_f32_with(isa, &u, &vis, &keys, Axis::Vertical, &mut out, None))
                });
                group.bench_function("obscurance_reference", |b| {
                    b.iter(|| raw_obscurance(&u, &taps, &zs, &mut vis, &mut keys))
                });
                // Quantised depth's conditioning, on the scene's linear depth in 1 cm steps.
                let z: Vec<f32> = zs.level(0).iter().map(|z| (-z / 0.01).round() * 0.01).collect();
                let mut conditioned = vec![0f32; w * h];
                let step = DepthStep::Linear { metres: 0.01 };
                group.bench_function("condition", |b| {
                    b.iter(|| condition_depth_with(isa, &z, w, h, &step, &mut conditioned).unwrap())
                });
                // The resolve passes on what a context left after a few frames.
                let mut half = Sao::new(Settings {
                    half_resolution: true,
                    ..settings
                })
                .unwrap();
                half.compute(&image, &projection).unwrap();
                let (mut out, mut out_u8) = (vec![0f32; w * h], vec![0u8; w * h]);
                group.bench_function("upsample", |b| {
                    b.iter(|| {
                        upsample_with(
                            isa,
                            &u,
                            half.half_visibility_u8(),
                            half.keys(),
                            half.z(),
                            &mut out,
                            &mut out_u8,
                        )
                    })
                });
                let mut still = Sao::new(Settings {
                    temporal: true,
                    ..settings
                })
                .unwrap();
                for _ in 0..4 {
                    still.compute(&image, &projection).unwrap();
                }
                let mut next = still.history().to_vec();
                // (the pass overwrites its 8-bit input; what it reads back costs the same)
                out_u8.copy_from_slice(still.visibility_u8());
                group.bench_function("temporal", |b| {
                    b.iter(|| {
                        let t = still.temporal_uniforms();
                        accumulate_with(
                            isa,
                            still.uniforms(),
                            t,
                            still.z(),
                            None,
                            still.history(),
                            &mut out,
                            &mut out_u8,
                            &mut next,
                        )
                    })
                });
            }
            group.bench_function(BenchmarkId::new("obscurance", &r), |b| {
                b.iter(|| raw_obscurance_with(isa, &u, &taps, &zs, &mut vis, &mut keys))
            });
            let mut sao = Sao::new(settings).unwrap();
            group.bench_function(BenchmarkId::new("frame", &r), |b| {
                b.iter(|| sao.compute(&image, &projection).map(|_| ()).unwrap())
            });
        }
        group.finish();
    }
}

criterion_group!(benches, passes);
criterion_main!(benches);
