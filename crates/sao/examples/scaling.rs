//! Radius and resolution scaling of the fast path, interleaving the cases so that a noisy
//! machine hits them alike: `cargo run --release -p sao --example scaling`.
//! (`sao bench` on the built-in scene is the reference harness; this one needs no scene.)
use sao::{DepthFormat, DepthImage, Projection, Sao, Settings};

fn scene(w: usize, h: usize) -> (Vec<f32>, Projection) {
    let p = Projection::perspective(1.0, w as f64 / h as f64, 0.1, 100.0).unwrap();
    let depth = (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as f64 / w as f64, (i / w) as f64 / h as f64);
            let z = -(2.0 + 6.0 * (1.0 - y)) - 0.3 * ((x * 52.0).sin() * (y * 47.0).cos());
            p.depth_from_z(z) as f32
        })
        .collect();
    (depth, p)
}

fn main() {
    let cases: Vec<((usize, usize), f32)> = [(1280, 720), (2560, 1600), (7680, 4320)]
        .into_iter()
        .flat_map(|s| [0.15f32, 1.0, 4.0].map(|r| (s, r)))
        .collect();
    let scenes: Vec<_> = [(1280, 720), (2560, 1600), (7680, 4320)]
        .map(|(w, h)| ((w, h), scene(w, h)))
        .into();
    let mut samples: Vec<Vec<f64>> = vec![Vec::new(); cases.len()];
    let mut contexts: Vec<Sao> = cases
        .iter()
        .map(|&(_, radius)| {
            Sao::new(Settings {
                radius,
                ..Settings::pc()
            })
            .unwrap()
        })
        .collect();
    for round in 0..6 {
        for (i, &((w, h), _)) in cases.iter().enumerate() {
            let (_, (depth, p)) = scenes.iter().find(|(s, _)| *s == (w, h)).unwrap();
            let image = DepthImage::new(depth, w, h, DepthFormat::Window).unwrap();
            contexts[i].compute(&image, p).unwrap();
            if round > 0 {
                samples[i].push(contexts[i].timings().total().as_secs_f64() * 1e3);
            }
        }
    }
    println!("| size | r (m) | median ms | ns/px |");
    println!("|---|---|---|---|");
    for (i, &((w, h), r)) in cases.iter().enumerate() {
        let mut s = samples[i].clone();
        s.sort_by(|a, b| a.partial_cmp(b).unwrap());
        let median = s[s.len() / 2];
        println!(
            "| {w}x{h} | {r} | {median:.1} | {:.1} |",
            median * 1e6 / (w * h) as f64
        );
    }
}
