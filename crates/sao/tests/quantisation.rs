//! Quantised depth: the step's detection and the conditioning pre-pass, against the plane
//! they come from and across the instruction sets.

use glam::DVec3;
use sao::quantisation::{condition_depth, condition_depth_with, detect_step, DepthStep};
use sao::{DepthFormat, DepthImage, Isa, Sao, Settings};

use crate::common::{isas_under_test, perspective, Rng};

/// Linear depth of a plane tilted 50° about the vertical axis through (0, 0, −3), seen by
/// `perspective(w, h)`, as disparity f·B / z, rounded to `step` pixels and back.
fn tilted_plane(w: usize, h: usize, step: f32, focal_baseline: f32) -> (Vec<f32>, Vec<f32>) {
    let p = perspective(w, h);
    let normal = DVec3::new(50f64.to_radians().sin(), 0.0, 50f64.to_radians().cos());
    let point = DVec3::new(0.0, 0.0, -3.0);
    let mut clean = vec![0.0f32; w * h];
    for (i, z) in clean.iter_mut().enumerate() {
        let s = [(i % w) as f64 + 0.5, (i / w) as f64 + 0.5];
        let (origin, dir) = p.view_ray(s, w as u32, h as u32);
        let t = (point - origin).dot(normal) / dir.dot(normal);
        *z = -(origin + dir * t).z as f32;
    }
    let rounded = clean
        .iter()
        .map(|&z| {
            let d = focal_baseline / z;
            focal_baseline / ((d / step).round() * step)
        })
        .collect();
    (clean, rounded)
}

/// Mean visibility of linear depth `z` seen by `perspective(w, h)`, pc at r = 0.5 m.
fn mean_visibility(z: &[f32], w: usize, h: usize) -> f64 {
    let settings = Settings {
        radius: 0.5,
        ..Settings::pc()
    };
    let v = Sao::new(settings)
        .unwrap()
        .compute(
            &DepthImage::new(z, w, h, DepthFormat::Linear).unwrap(),
            &perspective(w, h),
        )
        .unwrap()
        .to_vec();
    v.iter().map(|&x| x as f64).sum::<f64>() / v.len() as f64
}

#[test]
fn a_rounded_disparity_plane_is_a_plane_again_and_unoccluded() {
    let (w, h) = (160usize, 120usize);
    let fb = 60.0;
    let (clean, rounded) = tilted_plane(w, h, 0.25, fb);
    let step = DepthStep::Disparity {
        pixels: 0.25,
        focal_baseline: fb,
    };
    let disparities: Vec<f32> = rounded.iter().map(|z| fb / z).collect();
    let found = detect_step(&disparities).expect("a step");
    assert!((found - 0.25).abs() < 1e-4, "{found}");
    let mut conditioned = vec![0.0f32; w * h];
    condition_depth(&rounded, w, h, &step, &mut conditioned).unwrap();
    let mean_err = |v: &[f32]| {
        v.iter()
            .zip(&clean)
            .map(|(a, b)| ((a - b) / b).abs() as f64)
            .sum::<f64>()
            / v.len() as f64
    };
    let (before, after) = (mean_err(&rounded), mean_err(&conditioned));
    eprintln!("rounded plane: mean relative depth error {before:.5}, conditioned {after:.5}");
    assert!(after < 0.8 * before, "{after} vs {before}");
    // SAO sees a plane: (nearly) unoccluded, where the staircase was dark.
    let mean = |z: &[f32]| mean_visibility(z, w, h);
    let (today, now, truth) = (mean(&rounded), mean(&conditioned), mean(&clean));
    eprintln!("rounded plane: mean visibility {today:.3}, conditioned {now:.3}, clean {truth:.3}");
    // (2.5× closer here; the fit cannot follow a slope steeper than its range within its
    // radius, where the staircase is finer than a pixel.)
    assert!(
        (now - truth).abs() < 0.5 * (today - truth).abs(),
        "{now} vs {today}, clean {truth}"
    );
    // A plane whose depth varies along one image axis has evenly spaced reciprocals (1/z is
    // linear in x), so the clean plane passes for quantised too; conditioned with the step
    // found, it stays the plane.
    let spacing = sao::quantisation::detect_inverse_step(&clean).expect("1/z linear in x");
    let step = DepthStep::Disparity {
        pixels: spacing,
        focal_baseline: 1.0,
    };
    condition_depth(&clean, w, h, &step, &mut conditioned).unwrap();
    let again = mean(&conditioned);
    assert!((again - truth).abs() < 0.002, "{again} vs clean {truth}");
}

#[test]
fn the_conditioning_kernels_equal_the_reference_on_random_input() {
    let mut rng = Rng(0x9e37_79b9_7f4a_u64);
    // (width, height, slope per pixel along x, along y, noise, holes): noisy short treads,
    // and noise-free treads wider than the fits and than RAMP_REACH.
    let cases = [
        (67usize, 35usize, 0.004f32, 0.0f32, 0.02f32, 0.04f32),
        (9, 20, 0.004, 0.0, 0.02, 0.04),
        (3, 3, 0.004, 0.0, 0.02, 0.04),
        // One block exactly (16), and a row pass of exactly one block (20 = 2 + 16 + 2).
        (16, 18, 0.004, 0.0, 0.02, 0.04),
        (20, 6, 0.004, 0.0, 0.02, 0.04),
        (130, 11, 0.004, 0.0, 0.02, 0.04),
        (300, 9, 0.00007, 0.0004, 0.0, 0.002),
        (40, 290, 0.0011, 0.00004, 0.0, 0.002),
    ];
    for (w, h, sx, sy, noise, holes) in cases {
        // Depth in 1 cm steps with holes, NaN and real edges.
        let depth: Vec<f32> = (0..w * h)
            .map(|i| {
                let r = rng.next_f32();
                let (x, y) = ((i % w) as f32, (i / w) as f32);
                if r < holes {
                    0.0
                } else if r < 1.25 * holes {
                    f32::NAN
                } else {
                    let base = if (i % w) < w / 3 { 1.0 } else { 2.5 };
                    ((base + sx * x + sy * y + noise * rng.next_f32()) / 0.01).round() * 0.01
                }
            })
            .collect();
        // A linear step, and a disparity step whose uncertainty grows with z² (each lane its
        // own limit and clamp).
        for step in [
            DepthStep::Linear { metres: 0.01 },
            DepthStep::Disparity {
                pixels: 0.25,
                focal_baseline: 40.0,
            },
        ] {
            let run = |isa: Isa| {
                let mut out = vec![0.0f32; w * h];
                condition_depth_with(isa, &depth, w, h, &step, &mut out).unwrap();
                out.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
            };
            let want = run(Isa::REFERENCE);
            assert!(want.iter().zip(&depth).any(|(&a, &b)| f32::from_bits(a) != b));
            for isa in isas_under_test() {
                assert!(run(isa) == want, "{isa} {w}x{h} {step:?}");
            }
        }
    }
}

#[test]
fn inverse_quantised_depth_is_found_and_conditioned() {
    // A structured-light sensor: disparity in steps, stored as 16-bit depth 5000·z rounded
    // to a multiple of 5 (TUM's Kinect files).
    let (w, h) = (160usize, 120usize);
    let (clean, _) = tilted_plane(w, h, 1.0, 1.0);
    let inverse_step = 1.0 / 240.0; // in 1/metres: 4 mm at 1 m, 38 mm at 3 m
    let stored: Vec<f32> = clean
        .iter()
        .map(|&z| {
            let z = 1.0 / ((1.0 / z / inverse_step).round() * inverse_step);
            (5000.0 * z / 5.0).round() * 5.0
        })
        .collect();
    assert_eq!(detect_step(&stored), None, "not a linear step");
    let found = sao::quantisation::detect_inverse_step(&stored).expect("an inverse step");
    let want = inverse_step / 5000.0;
    assert!((found / want - 1.0).abs() < 0.01, "{found} vs {want}");
    // Linearly quantised data is found by detect_step, tried first; noise has no step.
    let mut rng = Rng(5);
    let mm: Vec<f32> = (0..w * h)
        .map(|_| (1000.0 + 3000.0 * rng.next_f32()).round())
        .collect();
    assert_eq!(detect_step(&mm), Some(1.0));
    let noise: Vec<f32> = (0..w * h).map(|_| 1.0 + rng.next_f32()).collect();
    assert_eq!(sao::quantisation::detect_inverse_step(&noise), None);
    // Conditioned with that step (as a disparity step of f·B = 1), the plane comes back.
    let z: Vec<f32> = stored.iter().map(|v| v / 5000.0).collect();
    let step = DepthStep::Disparity {
        pixels: found * 5000.0,
        focal_baseline: 1.0,
    };
    let mut conditioned = vec![0.0f32; w * h];
    condition_depth(&z, w, h, &step, &mut conditioned).unwrap();
    let mean = |z: &[f32]| mean_visibility(z, w, h);
    let (today, now, truth) = (mean(&z), mean(&conditioned), mean(&clean));
    eprintln!("inverse-quantised plane: mean visibility {today:.3}, conditioned {now:.3}, clean {truth:.3}");
    assert!(
        (now - truth).abs() < 0.5 * (today - truth).abs(),
        "{now} vs {today}, clean {truth}"
    );
}

#[test]
fn the_depth_step_setting_conditions_inside_the_context() {
    let (w, h) = (160usize, 120usize);
    let fb = 60.0;
    let (_, rounded) = tilted_plane(w, h, 0.25, fb);
    let step = DepthStep::Disparity {
        pixels: 0.25,
        focal_baseline: fb,
    };
    let p = perspective(w, h);
    let plain = Settings {
        radius: 0.5,
        ..Settings::pc()
    };
    let mut conditioned = vec![0.0f32; w * h];
    condition_depth(&rounded, w, h, &step, &mut conditioned).unwrap();
    let image = |z| DepthImage::new(z, w, h, DepthFormat::Linear).unwrap();
    let want = Sao::new(plain)
        .unwrap()
        .compute(&image(&conditioned), &p)
        .unwrap()
        .to_vec();
    let mut sao = Sao::new(Settings {
        depth_step: step,
        ..plain
    })
    .unwrap();
    for _ in 0..2 {
        assert_eq!(sao.compute(&image(&rounded), &p).unwrap(), &want[..]);
        assert!(sao.timings().condition > std::time::Duration::ZERO);
    }
    let unconditioned = Sao::new(plain)
        .unwrap()
        .compute(&image(&rounded), &p)
        .unwrap()
        .to_vec();
    assert_ne!(unconditioned, want);
    // Window depth is never conditioned; a bad step is a settings error.
    let window: Vec<f32> = rounded
        .iter()
        .map(|&z| p.depth_from_z(-z as f64) as f32)
        .collect();
    let win = DepthImage::new(&window, w, h, DepthFormat::Window).unwrap();
    let a = Sao::new(plain).unwrap().compute(&win, &p).unwrap().to_vec();
    assert_eq!(sao.compute(&win, &p).unwrap(), &a[..]);
    assert_eq!(sao.timings().condition, std::time::Duration::ZERO);
    let e = Sao::new(Settings {
        depth_step: DepthStep::Linear { metres: -1.0 },
        ..plain
    })
    .unwrap_err();
    assert_eq!(e.name, "depth_step");
}
