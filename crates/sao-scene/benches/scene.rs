//! Criterion benches of ray casting and truth. The whole-run numbers of docs/PERFORMANCE.md
//! ("Scenes and truth") come from `examples/timings.rs`; these track the same work at
//! sizes criterion can repeat. Sponza benches run when `SAO_DATA_DIR` is set.

use criterion::{criterion_group, criterion_main, Criterion};
use sao_scene::ground_truth::{self, TruthSettings};
use sao_scene::shared::{self, SharedScene};
use sao_scene::{render, Scene, Tracer};

fn builtin(c: &mut Criterion) {
    let (scene, camera) = Scene::builtin();
    let tracer = Tracer::new(&scene);
    let view = camera.view(480, 270).unwrap();
    c.bench_function("builtin/bvh_build", |b| b.iter(|| Tracer::new(&scene)));
    c.bench_function("builtin/render_480x270", |b| b.iter(|| render(&tracer, &view)));
    let truth = TruthSettings {
        rays: 16,
        stride: 4,
        ..TruthSettings::default()
    };
    c.bench_function("builtin/truth_120x67x16", |b| {
        b.iter(|| ground_truth::obscurance(&tracer, &view, &truth, None).unwrap())
    });
}

fn sponza(c: &mut Criterion) {
    let Some(dir) = shared::data_dir() else {
        eprintln!("skipped Sponza benches: SAO_DATA_DIR is unset");
        return;
    };
    let scene = SharedScene::CrytekSponza.load(&dir).unwrap();
    let camera = SharedScene::CrytekSponza.camera().unwrap();
    let view = camera.view(1920, 1080).unwrap();
    let mut g = c.benchmark_group("sponza");
    g.sample_size(10);
    g.bench_function("bvh_build", |b| b.iter(|| Tracer::new(&scene)));
    g.bench_function("bvh_build_and_render_1920x1080", |b| {
        b.iter(|| render(&Tracer::new(&scene), &view))
    });
    g.finish();
}

criterion_group!(benches, builtin, sponza);
criterion_main!(benches);
