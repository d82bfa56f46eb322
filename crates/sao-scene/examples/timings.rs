//! Wall-clock timings for docs/PERFORMANCE.md ("Scenes and truth"): loading, BVH build,
//! ray-cast depth + normals at 1920×1080, and 256-ray ground truth at 480×270, on Sponza
//! (needs `SAO_DATA_DIR`) and the built-in scene.
//!
//! `cargo run --release -p sao-scene --example timings [-- runs]`

use std::time::{Duration, Instant};

use sao_scene::ground_truth::{self, TruthSettings};
use sao_scene::shared::{self, SharedScene};
use sao_scene::{render, Camera, Scene, Tracer};

/// CPU seconds (user + system) this process has used, from /proc (Linux).
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let after = stat.rsplit_once(')').map_or("", |(_, r)| r);
    let f: Vec<&str> = after.split_whitespace().collect();
    // Fields 14 and 15 (utime, stime) are the 12th and 13th after the name; 100 ticks/s.
    let tick = |i: usize| f.get(i).and_then(|x| x.parse::<f64>().ok()).unwrap_or(0.0);
    (tick(11) + tick(12)) / 100.0
}

fn median(mut v: Vec<Duration>) -> Duration {
    v.sort();
    v[v.len() / 2]
}

fn time_scene(
    name: &str,
    load: &dyn Fn() -> Scene,
    camera: &Camera,
    runs: usize,
) -> Result<(), Box<dyn std::error::Error>> {
    let t = Instant::now();
    let scene = load();
    let load_time = t.elapsed();
    let (mut build, mut primary, mut total) = (Vec::new(), Vec::new(), Vec::new());
    let view = camera.view(1920, 1080)?;
    let cpu0 = cpu_seconds();
    for _ in 0..runs {
        let t0 = Instant::now();
        let tracer = Tracer::new(&scene);
        let t1 = Instant::now();
        let frame = render(&tracer, &view);
        let t2 = Instant::now();
        std::hint::black_box(&frame);
        build.push(t1 - t0);
        primary.push(t2 - t1);
        total.push(t2 - t0);
    }
    let cpu = (cpu_seconds() - cpu0) / runs as f64;
    println!(
        "{name}: {} triangles, load {:.3} s; 1920x1080 depth+normals: BVH build {:.3} s + rays {:.3} s = {:.3} s (median of {runs}; {cpu:.2} CPU-s per run)",
        scene.triangle_count(),
        load_time.as_secs_f64(),
        median(build).as_secs_f64(),
        median(primary).as_secs_f64(),
        median(total).as_secs_f64()
    );
    let tracer = Tracer::new(&scene);
    let gt_view = camera.view(480, 270)?;
    let settings = TruthSettings::default(); // 256 rays, r = 1 m
    let t = Instant::now();
    let cpu0 = cpu_seconds();
    let truth = ground_truth::obscurance(&tracer, &gt_view, &settings, None)?;
    let gt = t.elapsed();
    let cpu = cpu_seconds() - cpu0;
    let hit = truth.mask.iter().filter(|&&m| m).count();
    println!(
        "{name}: truth 480x270 x {} rays (r = {} m): {:.2} s ({cpu:.1} CPU-s), {hit} surface pixels, {:.1} M rays/s",
        settings.rays,
        settings.radius,
        gt.as_secs_f64(),
        hit as f64 * settings.rays as f64 / gt.as_secs_f64() / 1e6
    );
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let runs: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(3);
    println!("rayon threads: {}", rayon::current_num_threads());
    if let Some(dir) = shared::data_dir() {
        let load = || SharedScene::CrytekSponza.load(&dir).expect("loading Sponza");
        let camera = SharedScene::CrytekSponza.camera().ok_or("no camera")?;
        time_scene("sponza (atrium)", &load, &camera, runs)?;
    } else {
        println!("skipped Sponza: SAO_DATA_DIR is unset");
    }
    let (_, camera) = Scene::builtin();
    time_scene("builtin", &|| Scene::builtin().0, &camera, runs)?;
    Ok(())
}
