//! Each pass on its own: CSZ conversions, the blur's invariants.

use sao::blur::{blur_f32, blur_u8, Axis};
use sao::csz;
use sao::key::pack_key;
use sao::{DepthFormat, DepthImage, Projection, SaoUniforms, Settings};

use crate::common::perspective;

fn uniforms(settings: &Settings, p: &Projection, w: usize, h: usize, format: DepthFormat) -> SaoUniforms {
    SaoUniforms::new(settings, p, w as u32, h as u32, format)
}

#[test]
fn csz_of_window_linear_and_distance_agree() {
    let (w, h) = (48, 32);
    let p = perspective(w, h);
    let s = Settings::pc();
    // A wall at z = −3: window depth, linear depth and ray distance of the same points.
    let z = -3.0f64;
    let window: Vec<f32> = vec![p.depth_from_z(z) as f32; w * h];
    let linear: Vec<f32> = vec![3.0; w * h];
    let distance: Vec<f32> = (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            p.view_position([x as f64 + 0.5, y as f64 + 0.5], z, w as u32, h as u32)
                .length() as f32
        })
        .collect();
    for (data, format) in [
        (&window, DepthFormat::Window),
        (&linear, DepthFormat::Linear),
        (&distance, DepthFormat::Distance),
    ] {
        let image = DepthImage::new(data, w, h, format).unwrap();
        let mut out = vec![0.0; w * h];
        csz::reconstruct(&image, &uniforms(&s, &p, w, h, format), &mut out).unwrap();
        for (i, &zi) in out.iter().enumerate() {
            // Window depth carries standard-Z's f32 error (≈ 3e-6 at a few metres).
            let tolerance = if format == DepthFormat::Window { 1e-5 } else { 1e-6 };
            assert!(
                ((zi as f64 - z) / z).abs() < tolerance,
                "{format:?} pixel {i}: {zi}"
            );
        }
    }
}

#[test]
fn csz_background_rules() {
    let (w, h) = (4, 1);
    let p = perspective(w, h);
    let r = Projection::perspective_reversed(1.0, 4.0, 0.1, 100.0).unwrap();
    let s = Settings::pc();
    let bg = sao::constants::BACKGROUND_Z;
    let cases: [(&Projection, DepthFormat, [f32; 4], [bool; 4]); 3] = [
        (
            &p,
            DepthFormat::Window,
            [1.0, 0.5, 0.0, 1.0],
            [true, false, false, true],
        ),
        (
            &r,
            DepthFormat::Window,
            [0.0, 0.5, 1.0, 0.0],
            [true, false, false, true],
        ),
        (
            &p,
            DepthFormat::Linear,
            [0.0, f32::NAN, 2.0, 1e7],
            [true, true, false, true],
        ),
    ];
    for (proj, format, values, background) in cases {
        let image = DepthImage::new(&values, w, h, format).unwrap();
        let mut out = vec![0.0; 4];
        csz::reconstruct(&image, &uniforms(&s, proj, w, h, format), &mut out).unwrap();
        for i in 0..4 {
            assert_eq!(out[i] == bg, background[i], "{format:?} {values:?} -> {out:?}");
            assert!(out[i] < 0.0);
        }
    }
}

#[test]
fn blur_keeps_a_constant_image_constant() {
    let (w, h) = (37, 23);
    let p = perspective(w, h);
    for radius in 0..=6 {
        for stride in [1, 2, 3] {
            let s = Settings {
                blur_radius: radius,
                blur_stride: stride,
                ..Settings::pc()
            };
            let u = uniforms(&s, &p, w, h, DepthFormat::Window);
            let vis = vec![150u8; w * h];
            let keys = vec![pack_key(-2.0, -300.0); w * h];
            for axis in [Axis::Horizontal, Axis::Vertical] {
                let mut out = vec![0u8; w * h];
                blur_u8(&u, &vis, &keys, axis, &mut out);
                assert!(
                    out.iter().all(|&v| v == 150),
                    "radius {radius} stride {stride} {axis:?}"
                );
            }
        }
    }
}

#[test]
fn blur_does_not_cross_a_half_metre_depth_step() {
    let (w, h) = (40, 8);
    let p = perspective(w, h);
    let s = Settings::pc();
    let u = uniforms(&s, &p, w, h, DepthFormat::Window);
    // Left half dark at z = −5, right half bright at z = −5.5.
    let mut vis = vec![0u8; w * h];
    let mut keys = vec![0u16; w * h];
    for y in 0..h {
        for x in 0..w {
            let near = x < w / 2;
            vis[y * w + x] = if near { 40 } else { 240 };
            keys[y * w + x] = pack_key(if near { -5.0 } else { -5.5 }, -300.0);
        }
    }
    let mut out = vec![0u8; w * h];
    blur_u8(&u, &vis, &keys, Axis::Horizontal, &mut out);
    assert_eq!(out, vis, "the step leaks");
    // A smaller step (1 cm) is blurred across.
    for y in 0..h {
        for x in w / 2..w {
            keys[y * w + x] = pack_key(-5.01, -300.0);
        }
    }
    blur_u8(&u, &vis, &keys, Axis::Horizontal, &mut out);
    assert!(
        out[w / 2 - 1] > 40 && out[w / 2] < 240,
        "a 1 cm step should blur: {:?}",
        &out[..w]
    );
}

#[test]
fn blur_passes_background_through() {
    let (w, h) = (9, 1);
    let p = perspective(w, h);
    let u = uniforms(&Settings::pc(), &p, w, h, DepthFormat::Window);
    let vis = [10, 20, 255, 40, 50, 60, 70, 80, 90];
    let mut keys = [pack_key(-3.0, -300.0); 9];
    keys[2] = u16::MAX;
    let mut out = [0u8; 9];
    blur_u8(&u, &vis, &keys, Axis::Horizontal, &mut out);
    assert_eq!(out[2], 255);
    assert!(out.iter().enumerate().all(|(i, &v)| i == 2 || v < 255), "{out:?}");
}

#[test]
fn blur_weighs_the_centre_by_g0_alone_and_the_others_by_0_3_plus_g() {
    // DESIGN §3.4 and the reference's SAO_blur.pix: total = g[0] for the centre, then
    // (0.3 + g[|r|])·keep for r ≠ 0. Weights typed in from DESIGN's table, not the crate's.
    let g = [0.153170f64, 0.144893, 0.122649, 0.092902, 0.062970];
    let (w, h) = (41, 1);
    let p = perspective(w, h);
    for (radius, stride) in [(4u32, 2u32), (2, 1), (1, 3)] {
        let s = Settings {
            blur_radius: radius,
            blur_stride: stride,
            ..Settings::pc()
        };
        let u = uniforms(&s, &p, w, h, DepthFormat::Window);
        // One key everywhere; a dark centre pixel among bright ones.
        let (c, dark, bright) = (20usize, 30u8, 230u8);
        let mut vis = vec![bright; w * h];
        vis[c] = dark;
        let keys = vec![pack_key(-2.0, -300.0); w * h];
        let mut out = vec![0f32; w * h];
        blur_f32(&u, &vis, &keys, Axis::Horizontal, &mut out);
        let others: f64 = (1..=radius as usize).map(|r| 2.0 * (0.3 + g[r])).sum();
        let want = (g[0] * dark as f64 + others * bright as f64) / ((g[0] + others + 0.0001) * 255.0);
        assert!(
            (out[c] as f64 - want).abs() < 2e-6,
            "radius {radius} stride {stride}: centre blurred to {}, want {want}",
            out[c]
        );
        // A neighbour one stride away sees the dark pixel with weight 0.3 + g[1].
        let n = c + stride as usize;
        let rest: f64 = (1..=radius as usize).map(|r| 2.0 * (0.3 + g[r])).sum::<f64>() - (0.3 + g[1]);
        let want = ((0.3 + g[1]) * dark as f64 + (g[0] + rest) * bright as f64)
            / ((g[0] + rest + 0.3 + g[1] + 0.0001) * 255.0);
        assert!(
            (out[n] as f64 - want).abs() < 2e-6,
            "radius {radius} stride {stride}: neighbour blurred to {}, want {want}",
            out[n]
        );
    }
}
