//! Times the GPU path with timestamp queries: every pass, at 1920×1080, 2560×1600, 3840×2160
//! and 7680×4320, for radii 0.15, 1 and 4 m (the Pc preset otherwise), on a synthetic depth
//! buffer of boxes on a floor. Prints a Markdown table of median GPU times per pass.
//! `scripts/gpu-bench.sh` runs it (after the parity tests); `sao bench` is the CLI's view.
//!
//! Options: `--frames N` (default 20), `--sizes WxH,WxH,...`, `--radii r,r,...`,
//! `--check` (also compare one 1920×1080 frame per radius with the CPU reference).

use std::time::{Duration, Instant};

use sao::{DepthFormat, DepthImage, PassTimings, Projection, Sao, Settings};
use sao_wgpu::{GpuSao, SaoPass, SaoPassDescriptor};

/// Window depth of a floor, a back wall and a grid of boxes, ray-cast on the CPU.
fn scene(p: &Projection, w: usize, h: usize) -> Vec<f32> {
    let mut boxes = Vec::new();
    for i in 0..5 {
        for j in 0..4 {
            let (x, z) = (-4.0 + 2.0 * i as f64, -4.0 - 2.5 * j as f64);
            let (s, ht) = (
                0.35 + 0.1 * ((i + j) % 3) as f64,
                0.5 + 0.4 * ((i * 3 + j) % 4) as f64,
            );
            boxes.push(([x - s, -1.0, z - s], [x + s, -1.0 + ht, z + s]));
        }
    }
    let mut out = vec![0.0f32; w * h];
    let rows_per_thread = h.div_ceil(std::thread::available_parallelism().map_or(1, |n| n.get()));
    std::thread::scope(|scope| {
        for (chunk, rows) in out.chunks_mut(rows_per_thread * w).enumerate() {
            let boxes = &boxes;
            scope.spawn(move || {
                for (i, d) in rows.iter_mut().enumerate() {
                    let (x, y) = (i % w, chunk * rows_per_thread + i / w);
                    let (o, dir) = p.view_ray([x as f64 + 0.5, y as f64 + 0.5], w as u32, h as u32);
                    let mut t = f64::INFINITY;
                    if dir.y < 0.0 {
                        t = t.min((-1.0 - o.y) / dir.y); // floor y = −1
                    }
                    t = t.min((-14.0 - o.z) / dir.z); // wall z = −14
                    for (lo, hi) in boxes {
                        let (mut near, mut far) = (0.0f64, f64::INFINITY);
                        for a in 0..3 {
                            let inv = 1.0 / dir[a];
                            let (t0, t1) = ((lo[a] - o[a]) * inv, (hi[a] - o[a]) * inv);
                            near = near.max(t0.min(t1));
                            far = far.min(t0.max(t1));
                        }
                        if near <= far && near > 0.0 {
                            t = t.min(near);
                        }
                    }
                    *d = p.depth_from_z(o.z + dir.z * t) as f32;
                }
            });
        }
    });
    out
}

/// The depth as an R32Float texture (window depth), for timing SaoPass directly.
fn upload(gpu: &GpuSao, depth: &[f32], w: u32, h: u32) -> wgpu::Texture {
    let texture = gpu.device().create_texture(&wgpu::TextureDescriptor {
        label: Some("bench depth"),
        size: wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::R32Float,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    gpu.queue().write_texture(
        texture.as_image_copy(),
        bytemuck::cast_slice(depth),
        wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(4 * w),
            rows_per_image: None,
        },
        texture.size(),
    );
    texture
}

fn median(mut v: Vec<Duration>) -> Duration {
    v.sort();
    v[v.len() / 2]
}

fn ms(d: Duration) -> String {
    format!("{:.3}", d.as_secs_f64() * 1e3)
}

fn list<T: std::str::FromStr>(s: &str) -> Vec<T> {
    s.split(',')
        .map(|x| x.trim().parse().ok().expect("bad list entry"))
        .collect()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut frames = 20usize;
    let mut sizes = vec![(1920usize, 1080usize), (2560, 1600), (3840, 2160), (7680, 4320)];
    let mut radii = vec![0.15f32, 1.0, 4.0];
    let mut check = false;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--frames" => frames = args.next().ok_or("--frames N")?.parse()?,
            "--radii" => radii = list(&args.next().ok_or("--radii r,r")?),
            "--sizes" => {
                sizes = args
                    .next()
                    .ok_or("--sizes WxH,...")?
                    .split(',')
                    .map(|s| {
                        let (w, h) = s.split_once('x').expect("WxH");
                        (w.parse().expect("width"), h.parse().expect("height"))
                    })
                    .collect()
            }
            "--check" => check = true,
            other => return Err(format!("unknown argument {other}").into()),
        }
    }
    let mut gpu = GpuSao::new()?;
    let adapter = gpu.describe_adapter();
    eprintln!("{adapter}");
    if !gpu.has_timestamps() {
        return Err("the adapter has no TIMESTAMP_QUERY: per-pass GPU times are unavailable".into());
    }
    println!(
        "{adapter}. Median of {frames} frames after one warm-up, ms: per-pass GPU timestamps, \
         and wall = encode → submit → wait.\n"
    );
    println!("| size | r (m) | csz | pyramid | obscurance | blur H | blur V | **total** | wall |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for &(w, h) in &sizes {
        let p = Projection::perspective(60f64.to_radians(), w as f64 / h as f64, 0.1, 100.0)?;
        let depth = scene(&p, w, h);
        let image = DepthImage::new(&depth, w, h, DepthFormat::Window)?;
        let depth_texture = upload(&gpu, &depth, w as u32, h as u32);
        for &radius in &radii {
            let settings = Settings {
                radius,
                ..Settings::pc()
            };
            if check && (w, h) == (1920, 1080) {
                let frame = gpu.compute(&image, &p, &settings)?;
                let mut cpu = Sao::new(settings)?;
                cpu.compute(&image, &p)?;
                let diffs = frame.visibility.iter().zip(cpu.visibility_u8());
                let max = diffs.clone().map(|(&a, &b)| a.abs_diff(b)).max().unwrap_or(0);
                let mean = diffs.map(|(&a, &b)| a.abs_diff(b) as f64).sum::<f64>() / (w * h) as f64;
                eprintln!("parity {w}x{h} r={radius}: max |Δ| {max}/255, mean {mean:.4}/255");
                if max > 2 || mean > 0.25 {
                    return Err(format!("parity failed at {w}x{h} r={radius}").into());
                }
            }
            // Timing uses SaoPass directly: the depth is uploaded once, and each frame is
            // encode → submit → wait, so the wall time is the device's, not the readback's.
            let mut desc = SaoPassDescriptor::new(w as u32, h as u32, settings);
            desc.depth_format = DepthFormat::Window;
            desc.timestamps = true;
            let mut pass = SaoPass::with_pipelines(gpu.device(), gpu.queue(), gpu.pipelines().clone(), desc)?;
            let (device, queue) = (gpu.device(), gpu.queue());
            let mut run = || -> Result<(Duration, PassTimings), sao_wgpu::Error> {
                let start = Instant::now();
                let mut encoder = device.create_command_encoder(&Default::default());
                pass.encode(&mut encoder, &depth_texture, &p)?;
                queue.submit([encoder.finish()]);
                device.poll(wgpu::PollType::wait_indefinitely())?;
                let wall = start.elapsed();
                Ok((wall, pass.read_timings()?.expect("timestamps checked above")))
            };
            run()?; // warm-up: pipelines, caches, clocks
            let mut passes = [const { Vec::new() }; 5];
            let mut totals = Vec::new();
            let mut walls = Vec::new();
            for _ in 0..frames {
                let (wall, t) = run()?;
                walls.push(wall);
                for (v, d) in passes
                    .iter_mut()
                    .zip([t.csz, t.pyramid, t.obscurance, t.blur_h, t.blur_v])
                {
                    v.push(d);
                }
                totals.push(t.total());
            }
            let [csz, pyr, ao, bh, bv] = passes.map(median);
            println!(
                "| {w}×{h} | {radius} | {} | {} | {} | {} | {} | **{}** | {} |",
                ms(csz),
                ms(pyr),
                ms(ao),
                ms(bh),
                ms(bv),
                ms(median(totals)),
                ms(median(walls))
            );
        }
    }
    Ok(())
}
