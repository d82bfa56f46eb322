//! Times one 1920×1080 frame per instruction set: `cargo run --release -p sao --example isa_timing`.
use sao::{DepthFormat, DepthImage, Isa, Projection, Sao, Settings};

/// CPU time of all of this process's threads, from /proc (Linux), in ns.
fn cpu_ns() -> u64 {
    let Ok(tasks) = std::fs::read_dir("/proc/self/task") else {
        return 0;
    };
    tasks
        .filter_map(|t| std::fs::read_to_string(t.ok()?.path().join("schedstat")).ok())
        .filter_map(|s| s.split_whitespace().next()?.parse::<u64>().ok())
        .sum()
}

fn main() {
    let (w, h) = (1920usize, 1080usize);
    let p = Projection::perspective(1.0, w as f64 / h as f64, 0.1, 100.0).unwrap();
    // A tilted floor with bumps: cheap to make, realistic tap spread.
    let depth: Vec<f32> = (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as f64, (i / w) as f64);
            let z = -(2.0 + 6.0 * (1.0 - y / h as f64)) - 0.3 * ((x / 37.0).sin() * (y / 23.0).cos());
            p.depth_from_z(z) as f32
        })
        .collect();
    let image = DepthImage::new(&depth, w, h, DepthFormat::Window).unwrap();
    let only = std::env::args().nth(1);
    for isa in Isa::available()
        .into_iter()
        .filter(|i| only.as_deref().is_none_or(|o| i.name().eq_ignore_ascii_case(o)))
    {
        let mut sao = Sao::new(Settings::pc()).unwrap();
        sao.set_isa(isa);
        let mut frames = Vec::new();
        sao.compute(&image, &p).unwrap();
        let cpu0 = cpu_ns();
        for _ in 0..7 {
            sao.compute(&image, &p).unwrap();
            frames.push(sao.timings());
        }
        let cpu = (cpu_ns() - cpu0) as f64 / 7.0 / 1e6;
        frames.sort_by_key(|t| t.total());
        let t = frames[3];
        println!(
            "{isa}: cpu {cpu:.1} ms/frame; wall total {:.1} ms (csz {:.1}, pyramid {:.1}, ao {:.1}, blur h {:.1}, blur v {:.1})",
            t.total().as_secs_f64() * 1e3,
            t.csz.as_secs_f64() * 1e3,
            t.pyramid.as_secs_f64() * 1e3,
            t.obscurance.as_secs_f64() * 1e3,
            t.blur_h.as_secs_f64() * 1e3,
            t.blur_v.as_secs_f64() * 1e3
        );
    }
}
