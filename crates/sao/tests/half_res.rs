//! Half resolution: the passes at half size and the depth-aware upsample.

use glam::DVec3;
use sao::upsample::{half_depth, half_size, half_uniforms, upsample};
use sao::{DepthFormat, DepthImage, Isa, Projection, Sao, SaoUniforms, Settings};

use crate::common::{floor, isas_under_test, perspective, render, run, Camera, Shape};

fn half() -> Settings {
    Settings {
        half_resolution: true,
        ..Settings::pc()
    }
}

#[test]
fn half_size_rounds_up_and_half_depth_takes_the_even_pixels() {
    assert_eq!(half_size(640, 360), (320, 180));
    assert_eq!(half_size(7, 5), (4, 3));
    let full: Vec<f32> = (0..35).map(|i| i as f32).collect();
    let mut h = vec![0.0; 12];
    half_depth(&full, 7, &mut h);
    assert_eq!(
        h,
        [0.0, 2.0, 4.0, 6.0, 14.0, 16.0, 18.0, 20.0, 28.0, 30.0, 32.0, 34.0]
    );
}

#[test]
fn half_uniforms_put_each_half_pixel_on_its_source_pixel() {
    let p = perspective(641, 361);
    let u = SaoUniforms::new(&Settings::pc(), &p, 641, 361, DepthFormat::Window);
    let uh = half_uniforms(&u);
    assert_eq!(uh.size, [321, 181]);
    for (i, j) in [(0usize, 0usize), (17, 99), (320, 180)] {
        let a = uh.position(i as f32 + 0.5, j as f32 + 0.5, -3.0);
        let b = u.position((2 * i) as f32 + 0.5, (2 * j) as f32 + 0.5, -3.0);
        for k in 0..3 {
            assert!(
                (a[k] - b[k]).abs() <= 1e-6 * b[k].abs().max(1.0),
                "({i}, {j}): {a:?} vs {b:?}"
            );
        }
    }
    // Half the pixels per metre.
    assert_eq!(uh.disk_radius(-2.0), 0.5 * u.disk_radius(-2.0));
}

#[test]
fn planes_stay_unoccluded_at_half_resolution() {
    const W: usize = 640;
    const H: usize = 360;
    let p = perspective(W, H);
    for eye in [
        DVec3::new(0.0, 3.0, 3.0),
        DVec3::new(0.0, 1.5, 5.0),
        DVec3::new(0.7, 4.0, 1.0),
    ] {
        let cam = Camera::look_at(eye, DVec3::new(0.0, 0.0, -1.0), p);
        let depth = render(&[floor()], &cam, W, H);
        for s in [
            half(),
            Settings {
                half_resolution: true,
                ..Settings::accurate()
            },
        ] {
            let sao = run(&depth, W, H, &p, s);
            let v = sao.visibility();
            let min = (8..H - 8)
                .flat_map(|y| (8..W - 8).map(move |x| (x, y)))
                .map(|(x, y)| v[y * W + x])
                .fold(1.0f32, f32::min);
            assert!(min >= 254.0 / 255.0, "{eye}, {:?}: min {min}", s.estimator);
        }
    }
}

#[test]
fn half_resolution_is_close_to_full_resolution() {
    const W: usize = 480;
    const H: usize = 270;
    let p = perspective(W, H);
    let cam = Camera::look_at(DVec3::new(1.5, 2.5, 4.0), DVec3::new(0.0, 0.5, 0.0), p);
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
    let depth = render(&shapes, &cam, W, H);
    let full = run(&depth, W, H, &p, Settings::pc());
    let halved = run(&depth, W, H, &p, half());
    assert_eq!(halved.working_size(), (240, 135));
    assert_eq!(halved.raw_visibility().len(), 240 * 135);
    let (a, b) = (full.visibility(), halved.visibility());
    let mae = a.iter().zip(b).map(|(x, y)| (x - y).abs()).sum::<f32>() / a.len() as f32;
    let dark = a.iter().filter(|&&v| v < 0.9).count();
    assert!(
        dark > 1000,
        "the scene must have contact shadows to compare: {dark}"
    );
    assert!(mae < 0.02, "half resolution MAE against full {mae}");
}

#[test]
fn the_upsample_keeps_edges_sharp() {
    // Left half of the half image: near (key small), visibility 0; right half: far, visibility 1.
    let (w, h) = (16usize, 8usize);
    let p = Projection::perspective(1.0, 2.0, 0.1, 100.0).unwrap();
    let u = SaoUniforms::new(&Settings::pc(), &p, w as u32, h as u32, DepthFormat::Window);
    let (hw, hh) = half_size(w, h);
    let edge = 4; // half column where the far side starts
    let near = -2.0f32;
    let far = -20.0f32;
    let mut half = vec![0u8; hw * hh];
    let mut keys = vec![0u16; hw * hh];
    for j in 0..hh {
        for i in 0..hw {
            let z = if i < edge { near } else { far };
            half[j * hw + i] = if i < edge { 0 } else { 255 };
            keys[j * hw + i] = sao::key::pack_key(z, u.key_far_z);
        }
    }
    // The full image's edge is one pixel right of the even pixel 2·edge − 2 ... the near
    // surface covers full columns < 2·edge − 1, the far one the rest.
    let full_z: Vec<f32> = (0..w * h)
        .map(|i| if i % w < 2 * edge - 1 { near } else { far })
        .collect();
    let (mut out, mut out_u8) = (vec![0.0; w * h], vec![0; w * h]);
    upsample(&u, &half, &keys, &full_z, &mut out, &mut out_u8);
    for y in 0..h {
        for x in 0..w {
            let want = if x < 2 * edge - 1 { 0.0 } else { 1.0 };
            assert_eq!(out[y * w + x], want, "({x}, {y})");
        }
    }
    // Without the edge test (sharpness 0), the pixel between the sides is their mean.
    let soft = SaoUniforms::new(
        &Settings {
            sharpness: 0.0,
            ..Settings::pc()
        },
        &p,
        w as u32,
        h as u32,
        DepthFormat::Window,
    );
    upsample(&soft, &half, &keys, &full_z, &mut out, &mut out_u8);
    assert_eq!(out[2 * edge - 1], 0.5);
}

#[test]
fn every_path_gives_the_same_bits_at_half_resolution() {
    let shapes = [
        floor(),
        Shape::Aabb {
            min: DVec3::new(-0.5, 0.0, -0.5),
            max: DVec3::new(0.5, 1.0, 0.5),
        },
    ];
    for (w, h) in [(161usize, 91usize), (96, 64)] {
        let p = perspective(w, h);
        let cam = Camera::look_at(DVec3::new(1.0, 2.0, 3.0), DVec3::new(0.0, 0.3, 0.0), p);
        let depth = render(&shapes, &cam, w, h);
        for s in [
            half(),
            Settings {
                half_resolution: true,
                guard_band: 5,
                ..Settings::accurate()
            },
        ] {
            let image = DepthImage::new(&depth, w, h, DepthFormat::Window).unwrap();
            let mut reference = Sao::new(s).unwrap();
            reference.set_isa(Isa::REFERENCE);
            let want = reference.compute(&image, &p).unwrap().to_vec();
            for isa in isas_under_test() {
                let mut fast = Sao::new(s).unwrap();
                fast.set_isa(isa);
                let got = fast.compute(&image, &p).unwrap();
                assert!(
                    want.iter().zip(got).all(|(a, b)| a.to_bits() == b.to_bits()),
                    "{isa} {w}x{h}"
                );
            }
        }
    }
}

#[test]
fn the_guard_band_reads_one_at_half_resolution() {
    let (w, h) = (96usize, 64usize);
    let p = perspective(w, h);
    let cam = Camera::look_at(DVec3::new(0.0, 1.0, 2.0), DVec3::ZERO, p);
    let depth = render(&[floor()], &cam, w, h);
    let sao = run(
        &depth,
        w,
        h,
        &p,
        Settings {
            guard_band: 5,
            ..half()
        },
    );
    let v = sao.visibility();
    for y in 0..h {
        for x in 0..w {
            if x < 5 || y < 5 || x >= w - 5 || y >= h - 5 {
                assert_eq!(v[y * w + x], 1.0, "({x}, {y})");
            }
        }
    }
    // A guard band that leaves nothing of the half image is refused.
    let mut sao = Sao::new(Settings {
        guard_band: 31,
        ..half()
    })
    .unwrap();
    let image = DepthImage::new(&depth, w, h, DepthFormat::Window).unwrap();
    assert!(sao.compute(&image, &p).is_err());
}

#[test]
fn the_upsample_kernels_equal_the_reference_on_random_input() {
    use sao::upsample::upsample_with;
    let mut rng = crate::common::Rng(0x005e_ed0f_4a1f_u64);
    for (w, h, guard_band) in [(67usize, 35usize, 0u32), (130, 41, 3)] {
        let p = perspective(w, h);
        let s = Settings {
            guard_band,
            sharpness: 0.3,
            ..Settings::pc()
        };
        let u = SaoUniforms::new(&s, &p, w as u32, h as u32, DepthFormat::Window);
        let (hw, hh) = half_size(w, h);
        // Keys near the pixels' own (so some taps pass the edge test and some fail), some
        // background; z with background pixels.
        let z: Vec<f32> = (0..w * h)
            .map(|_| {
                if rng.next_f32() < 0.05 {
                    -2e6
                } else {
                    -1.0 - 4.0 * rng.next_f32()
                }
            })
            .collect();
        let half: Vec<u8> = (0..hw * hh).map(|_| (rng.next_f32() * 255.0) as u8).collect();
        let keys: Vec<u16> = (0..hw * hh)
            .map(|i| {
                if rng.next_f32() < 0.1 {
                    u16::MAX
                } else {
                    let zi = z[(i / hw * 2).min(h - 1) * w + (i % hw * 2).min(w - 1)].max(-5.0);
                    let k = sao::key::pack_key(zi, u.key_far_z) as f32 + 300.0 * (rng.next_f32() - 0.5);
                    k.clamp(0.0, 65534.0) as u16
                }
            })
            .collect();
        let run = |isa: Isa| {
            let (mut out, mut out_u8) = (vec![0.0f32; w * h], vec![0u8; w * h]);
            upsample_with(isa, &u, &half, &keys, &z, &mut out, &mut out_u8);
            (out.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), out_u8)
        };
        let want = run(Isa::REFERENCE);
        let fallback = want.0.iter().filter(|&&b| f32::from_bits(b) != 1.0).count();
        assert!(fallback > 0);
        for isa in isas_under_test() {
            assert!(run(isa) == want, "{isa} {w}x{h}");
        }
    }
}

/// Issue 17, found by `fuzz/frame`: the upsample's Σw·v / (255·Σw) rounded to 1.0000001
/// where every tap read 255, a visibility outside [0, 1] (here at pixel (1, 5); on every
/// kernel set, which give the same bits).
#[test]
fn issue_17_upsampled_visibility_never_exceeds_one() {
    let s = Settings {
        radius: 3.922_738_8,
        bias: 0.098_048_374,
        intensity: 3.970_031_3,
        samples: 93,
        falloff: sao::Falloff::A,
        blur_radius: 6,
        blur_stride: 1,
        sharpness: 1.765_163_7,
        key_far_z: -266.559_88,
        guard_band: 1,
        use_mip: false,
        ..half()
    };
    let (w, h) = (32, 32);
    let depth: Vec<f32> = (0..w * h).map(|i| 0.9 + 0.002 * (i / w) as f32).collect();
    let image = DepthImage::new(&depth, w, h, DepthFormat::Window).unwrap();
    let p = Projection::perspective(1.0, 1.0, 0.1, 100.0).unwrap();
    for isa in isas_under_test() {
        let mut sao = Sao::new(s).unwrap();
        sao.set_isa(isa);
        let v = sao.compute(&image, &p).unwrap();
        let (i, max) = v
            .iter()
            .copied()
            .enumerate()
            .fold((0, 0.0f32), |m, (i, v)| if v > m.1 { (i, v) } else { m });
        assert!(
            max <= 1.0,
            "{isa:?}: visibility {max} at pixel ({}, {})",
            i % w,
            i / w
        );
    }
}
