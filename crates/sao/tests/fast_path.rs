//! The SIMD kernels equal the scalar reference path bit for bit (CPU speed issue).

use glam::DVec3;
use sao::{DepthFormat, DepthImage, Falloff, Isa, Projection, Sao, Settings};

use crate::common::{floor, isas_under_test, perspective, render, Camera, Rng, Shape};

/// Every output of a frame: raw visibility, keys, horizontal blur, final visibility (bits),
/// its 8-bit copy, and the z pyramid (bits).
type Frame = (Vec<u8>, Vec<u16>, Vec<u8>, Vec<u32>, Vec<u8>, Vec<u32>);

pub fn frame(
    isa: Isa,
    depth: &[f32],
    w: usize,
    h: usize,
    format: DepthFormat,
    p: &Projection,
    s: Settings,
) -> Frame {
    let mut sao = Sao::new(s).unwrap();
    sao.set_isa(isa);
    sao.compute(&DepthImage::new(depth, w, h, format).unwrap(), p)
        .unwrap();
    (
        sao.raw_visibility().to_vec(),
        sao.keys().to_vec(),
        sao.blurred_h().to_vec(),
        sao.visibility().iter().map(|v| v.to_bits()).collect(),
        sao.visibility_u8().to_vec(),
        sao.pyramid().all_levels().iter().map(|v| v.to_bits()).collect(),
    )
}

/// The first pixel where two images differ, as "(x, y): a vs b".
fn first_difference<T: PartialEq + std::fmt::Debug>(a: &[T], b: &[T], w: usize) -> Option<String> {
    assert_eq!(a.len(), b.len());
    (0..a.len())
        .find(|&i| a[i] != b[i])
        .map(|i| format!("({}, {}): {:?} vs {:?}", i % w, i / w, a[i], b[i]))
}

fn assert_all_paths_equal(
    what: &str,
    depth: &[f32],
    w: usize,
    h: usize,
    format: DepthFormat,
    p: &Projection,
    s: Settings,
) {
    let reference = frame(Isa::REFERENCE, depth, w, h, format, p, s);
    for isa in isas_under_test() {
        let fast = frame(isa, depth, w, h, format, p, s);
        // The 8-bit copy is round(255·v) of the f32 result, by a formula of its own here:
        // every path shares the copy's row tail, so equality alone would not see it slip.
        if let Some(i) = (0..w * h).find(|&i| fast.4[i] as f32 != (f32::from_bits(fast.3[i]) * 255.0).round())
        {
            panic!(
                "{what}, {isa}: 8-bit visibility at ({}, {}) is {}, not round(255·{})",
                i % w,
                i / w,
                fast.4[i],
                f32::from_bits(fast.3[i])
            );
        }
        let outputs = [
            ("raw visibility", first_difference(&fast.0, &reference.0, w)),
            ("keys", first_difference(&fast.1, &reference.1, w)),
            ("horizontal blur", first_difference(&fast.2, &reference.2, w)),
            ("final visibility", first_difference(&fast.3, &reference.3, w)),
            (
                "8-bit final visibility",
                first_difference(&fast.4, &reference.4, w),
            ),
            (
                "z pyramid",
                (fast.5 != reference.5).then(|| "somewhere".to_string()),
            ),
        ];
        for (name, diff) in outputs {
            if let Some(diff) = diff {
                panic!("{what}, {isa}: {name} differs from the reference first at {diff}");
            }
        }
    }
}

fn scene(w: usize, h: usize, p: Projection) -> Vec<f32> {
    let cam = Camera::look_at(DVec3::new(0.4, 1.5, 3.8), DVec3::new(0.0, 0.4, 0.0), p);
    let shapes = [
        floor(),
        Shape::Aabb {
            min: DVec3::new(-0.5, 0.0, -0.5),
            max: DVec3::new(0.5, 1.0, 0.5),
        },
        Shape::Aabb {
            min: DVec3::new(-2.0, 0.0, -2.5),
            max: DVec3::new(2.0, 2.5, -2.0),
        },
        Shape::Sphere {
            centre: DVec3::new(1.2, 0.4, 0.3),
            radius: 0.4,
        },
    ];
    render(&shapes, &cam, w, h)
}

#[test]
fn kernels_equal_the_reference_on_a_scene_for_every_falloff_and_sample_count() {
    let (w, h) = (131, 77); // odd: partial blocks, a last single row
    let p = perspective(w, h);
    let depth = scene(w, h, p);
    for samples in 1..=99 {
        let falloff = Falloff::ALL[samples as usize % 4];
        let s = Settings {
            samples,
            falloff,
            radius: 0.3 + samples as f32 * 0.04,
            ..Settings::pc()
        };
        assert_all_paths_equal(
            &format!("s={samples} {falloff:?}"),
            &depth,
            w,
            h,
            DepthFormat::Window,
            &p,
            s,
        );
    }
}

#[test]
fn kernels_equal_the_reference_across_settings_and_projections() {
    let (w, h) = (96, 64);
    let projections = [
        ("standard", perspective(w, h)),
        (
            "reversed",
            Projection::perspective_reversed(1.0, 1.5, 0.1, 50.0).unwrap(),
        ),
        (
            "infinite",
            Projection::perspective_infinite(1.0, 1.5, 0.1).unwrap(),
        ),
        (
            "ortho",
            Projection::orthographic(5.0, 1.5, 0.1, 50.0, false).unwrap(),
        ),
    ];
    for (name, p) in projections {
        let depth = scene(w, h, p);
        for falloff in Falloff::ALL {
            for (guard_band, blur_radius, use_mip, quad_filter) in
                [(0, 4, true, true), (5, 6, false, false), (1, 0, true, true)]
            {
                let s = Settings {
                    falloff,
                    guard_band,
                    blur_radius,
                    use_mip,
                    quad_filter,
                    blur_stride: 1 + guard_band % 3,
                    ..Settings::pc()
                };
                assert_all_paths_equal(&format!("{name} {s:?}"), &depth, w, h, DepthFormat::Window, &p, s);
            }
        }
    }
}

#[test]
fn kernels_equal_the_reference_with_the_horizon_estimator() {
    let (w, h) = (97, 66); // odd: partial blocks, a last single row
    let projections = [
        ("standard", perspective(w, h)),
        (
            "reversed",
            Projection::perspective_reversed(1.0, 1.5, 0.1, 50.0).unwrap(),
        ),
        (
            "ortho",
            Projection::orthographic(5.0, 1.5, 0.1, 50.0, false).unwrap(),
        ),
    ];
    for (name, p) in projections {
        let depth = scene(w, h, p);
        for slices in 1..=4u32 {
            for steps in [1u32, 3, 5] {
                let s = Settings {
                    slices,
                    samples: 2 * slices * steps,
                    radius: 0.4 + 0.3 * steps as f32,
                    horizon_falloff: 0.2 * slices as f32,
                    horizon_reach: 1.0 + 0.1 * steps as f32,
                    guard_band: steps % 3,
                    use_mip: steps != 5,
                    quad_filter: slices != 3,
                    ..Settings::accurate()
                };
                assert_all_paths_equal(&format!("{name} {s:?}"), &depth, w, h, DepthFormat::Window, &p, s);
            }
        }
    }
    let p = Projection::perspective(1.2, 1.0, 0.05, 80.0).unwrap();
    for (w, h, seed) in [(64, 64, 3u64), (33, 50, 11)] {
        let mut rng = Rng(seed);
        let depth: Vec<f32> = (0..w * h).map(|_| 0.5 + rng.next_f32() * 4.0).collect();
        for format in [DepthFormat::Linear, DepthFormat::Distance] {
            let s = Settings {
                radius: 0.8,
                ..Settings::accurate()
            };
            assert_all_paths_equal(&format!("random {w}x{h} {format:?}"), &depth, w, h, format, &p, s);
        }
    }
}

#[test]
fn kernels_equal_the_reference_on_random_depth() {
    let p = Projection::perspective(1.2, 1.0, 0.05, 80.0).unwrap();
    for (w, h, seed) in [(64, 64, 1u64), (50, 33, 7), (17, 90, 99)] {
        let mut rng = Rng(seed);
        let depth: Vec<f32> = (0..w * h).map(|_| 0.5 + rng.next_f32() * 4.0).collect();
        for (falloff, format) in Falloff::ALL
            .into_iter()
            .zip([DepthFormat::Linear, DepthFormat::Distance].into_iter().cycle())
        {
            let s = Settings {
                falloff,
                radius: 0.8,
                ..Settings::high()
            };
            assert_all_paths_equal(
                &format!("random {w}x{h} {falloff:?} {format:?}"),
                &depth,
                w,
                h,
                format,
                &p,
                s,
            );
        }
    }
}

#[test]
fn kernels_report_the_same_first_bad_pixel() {
    let p = perspective(40, 30);
    for (format, bad) in [
        (DepthFormat::Window, f32::NAN),
        (DepthFormat::Window, 1.5),
        (DepthFormat::Linear, -2.0),
        (DepthFormat::Distance, f32::INFINITY),
    ] {
        // The first bad pixel inside a SIMD block (x = 5) and in a row's scalar tail (x = 33).
        for first in [5, 33] {
            let mut depth = vec![0.7f32; 40 * 30];
            depth[17 * 40 + first] = bad;
            depth[23 * 40 + 3] = bad;
            let errors: Vec<String> = isas_under_test()
                .into_iter()
                .map(|isa| {
                    let mut sao = Sao::new(Settings::pc()).unwrap();
                    sao.set_isa(isa);
                    match sao.compute(&DepthImage::new(&depth, 40, 30, format).unwrap(), &p) {
                        Ok(_) => panic!("{isa} accepted {bad} at ({first}, 17) in {format:?} depth"),
                        Err(e) => e.to_string(),
                    }
                })
                .collect();
            assert!(errors[0].contains(&format!("({first}, 17)")), "{errors:?}");
            assert!(errors.iter().all(|e| e == &errors[0]), "{errors:?}");
        }
    }
}

#[test]
fn kernels_equal_the_reference_on_absurd_disks() {
    // Points a hair from the eye make disks of millions of pixels (bounded to 2^24).
    let (w, h) = (48, 40);
    let p = Projection::perspective(1.0, 1.2, 1e-35, 10.0).unwrap();
    let mut rng = Rng(3);
    let depth: Vec<f32> = (0..w * h)
        .map(|i| if i % 7 == 0 { 1e-30 } else { 0.5 + rng.next_f32() })
        .collect();
    for radius in [1.0, 1e6] {
        let s = Settings {
            radius,
            ..Settings::pc()
        };
        assert_all_paths_equal(
            &format!("absurd r={radius}"),
            &depth,
            w,
            h,
            DepthFormat::Linear,
            &p,
            s,
        );
    }
}

/// All paths equal on a `w`×`h` linear-depth image whose pixel i has a disk of `disk(i, u)`
/// pixels (u uniform in [0, 1) per pixel) at world radius `radius`.
fn assert_all_paths_equal_on_disks(
    what: &str,
    (w, h): (usize, usize),
    radius: f32,
    mut disk: impl FnMut(usize, f64) -> f64,
) {
    let p = Projection::perspective(1.0, w as f64 / h as f64, 0.01, 100.0).unwrap();
    let scale = p.proj_scale(h as u32);
    let mut rng = Rng(7 * w as u64 + h as u64);
    // Linear depth d gives a disk of scale·radius/d pixels.
    let depth: Vec<f32> = (0..w * h)
        .map(|i| (scale * radius as f64 / disk(i, rng.next_f32() as f64)) as f32)
        .collect();
    let s = Settings {
        radius,
        ..Settings::pc()
    };
    assert_all_paths_equal(
        &format!("{what} {w}x{h}"),
        &depth,
        w,
        h,
        DepthFormat::Linear,
        &p,
        s,
    );
}

#[test]
fn kernels_equal_the_reference_at_the_packed_tap_bound() {
    // The AVX-512 taps switch between 16-bit and 32-bit coordinates per block at disks of
    // 16 000 pixels and sides of 2^14: rows of disks just below that and rows from there to
    // 40 000 pixels (16-bit coordinates would wrap past 2^15), on images just inside and
    // just outside the packed size.
    for (w, h) in [(64, 40), (16384, 32), (16385, 32)] {
        assert_all_paths_equal_on_disks("packed bound", (w, h), 2.0, |i, u| {
            if (i / w) % 2 == 0 {
                15_000.0 + 990.0 * u
            } else {
                16_010.0 + 24_000.0 * u
            }
        });
    }
}

#[test]
fn kernels_equal_the_reference_on_pyramids_with_one_texel_levels() {
    // Sides under 32 give levels one texel wide or high, where the pyramid's sampling clamps
    // and the SIMD taps must not take a source pixel from the rotated-grid rule; disks of
    // 20 to 2 000 pixels reach every level.
    for (w, h) in [(64, 20), (20, 64), (48, 31), (200, 6)] {
        assert_all_paths_equal_on_disks("one-texel levels", (w, h), 1.0, |_, u| 20.0 * 100f64.powf(u));
    }
}

#[test]
fn kernels_equal_the_reference_on_small_images_with_wide_blurs() {
    // Blur reaches (radius · stride up to 48 px) as wide as or wider than the image, odd sizes,
    // and rows a SIMD block barely fits.
    let p = Projection::perspective(1.2, 1.0, 0.05, 80.0).unwrap();
    // 4133 and 4114 wide: several obscurance strips, the last one partial.
    for (w, h) in [
        (5, 7),
        (16, 3),
        (17, 17),
        (33, 40),
        (100, 9),
        (4133, 13),
        (4114, 10),
    ] {
        let mut rng = Rng(w as u64 * 31 + h as u64);
        let depth: Vec<f32> = (0..w * h).map(|_| 0.5 + rng.next_f32() * 2.0).collect();
        for (blur_radius, blur_stride) in [(6, 8), (1, 1), (3, 5)] {
            let s = Settings {
                blur_radius,
                blur_stride,
                guard_band: (w % 5).min((h - 1) / 2) as u32,
                ..Settings::pc()
            };
            assert_all_paths_equal(
                &format!("{w}x{h} blur {blur_radius}×{blur_stride}"),
                &depth,
                w,
                h,
                DepthFormat::Linear,
                &p,
                s,
            );
        }
    }
}

#[test]
fn kernels_equal_the_reference_with_bias_intensity_sharpness_key_far_and_turns() {
    let (w, h) = (83, 61);
    let p = perspective(w, h);
    let depth = scene(w, h, p);
    let base = Settings {
        radius: 0.7,
        ..Settings::pc()
    };
    let variants = [
        Settings { bias: 0.0, ..base },
        Settings { bias: 0.09, ..base },
        Settings {
            intensity: 0.0,
            ..base
        },
        Settings {
            intensity: 3.7,
            ..base
        },
        Settings {
            sharpness: 0.0,
            ..base
        },
        Settings {
            sharpness: 6.5,
            ..base
        },
        // The key's far plane inside the scene: far pixels key as 1, like background.
        Settings {
            key_far_z: -3.0,
            ..base
        },
        Settings {
            key_far_z: -1e4,
            ..base
        },
        Settings {
            spiral_turns: Some(1),
            ..base
        },
        Settings {
            spiral_turns: Some(13),
            samples: 23,
            ..base
        },
        Settings {
            bias: 0.03,
            intensity: 2.0,
            sharpness: 0.3,
            key_far_z: -6.0,
            spiral_turns: Some(4),
            samples: 7,
            falloff: Falloff::C,
            ..base
        },
    ];
    for s in variants {
        assert_all_paths_equal(&format!("{s:?}"), &depth, w, h, DepthFormat::Window, &p, s);
    }
}

#[test]
fn kernels_equal_the_reference_orthographic_with_reversed_linear_and_distance_depth() {
    let (w, h) = (72, 56);
    let standard = Projection::orthographic(5.0, w as f64 / h as f64, 0.1, 40.0, false).unwrap();
    let reversed = Projection::orthographic(5.0, w as f64 / h as f64, 0.1, 40.0, true).unwrap();
    assert!(reversed.is_reversed());
    // Camera-space z of the scene through the standard camera (orthographic: the same rays).
    let window = scene(w, h, standard);
    let z: Vec<f64> = window.iter().map(|&d| standard.z_from_depth(d as f64)).collect();
    let inputs = [
        ("standard window", standard, DepthFormat::Window, window.clone()),
        (
            "reversed window",
            reversed,
            DepthFormat::Window,
            z.iter()
                .map(|&z| reversed.depth_from_z(z).clamp(0.0, 1.0) as f32)
                .collect(),
        ),
        // Orthographic rays are parallel: distance along the ray is −z, as linear depth.
        (
            "linear",
            standard,
            DepthFormat::Linear,
            z.iter().map(|&z| (-z) as f32).collect(),
        ),
        (
            "distance",
            standard,
            DepthFormat::Distance,
            z.iter().map(|&z| (-z) as f32).collect(),
        ),
    ];
    for (name, p, format, depth) in inputs {
        for falloff in Falloff::ALL {
            let s = Settings {
                falloff,
                radius: 0.6,
                ..Settings::pc()
            };
            assert_all_paths_equal(&format!("ortho {name} {falloff:?}"), &depth, w, h, format, &p, s);
        }
    }
}

#[test]
fn an_isa_the_cpu_lacks_cannot_be_had() {
    for kind in sao::IsaKind::ALL {
        match Isa::new(kind) {
            Some(isa) => {
                assert_eq!(isa.kind(), kind);
                let mut sao = Sao::new(Settings::pc()).unwrap();
                sao.set_isa(isa);
                assert_eq!(sao.isa(), isa);
            }
            None => assert!(
                !kind.is_available(),
                "{kind} is available but Isa::new refused it"
            ),
        }
    }
    // Every Isa that exists reports an available kind, however it was obtained.
    for isa in Isa::available().into_iter().chain([Isa::best(), Isa::detected()]) {
        assert!(isa.kind().is_available(), "{isa}");
    }
}

/// `SAO_ISA=name` as a child process sees it: what `Isa::best()` and a new context pick.
fn isa_chosen_under(value: &str) -> String {
    let out = std::process::Command::new(std::env::current_exe().unwrap())
        .args([
            "fast_path::sao_isa_probe",
            "--exact",
            "--ignored",
            "--nocapture",
            "--test-threads=1",
        ])
        .env("SAO_ISA", value)
        .env("SAO_ISA_PROBE", "1")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "probe failed: {stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
        .lines()
        .find_map(|l| Some(&l[l.find("probe chose ")? + "probe chose ".len()..]))
        .unwrap_or_else(|| panic!("the probe printed no choice: {stdout}"))
        .to_string()
}

#[test]
#[ignore = "run by sao_isa_names_only_available_kernels in a child process"]
fn sao_isa_probe() {
    assert_eq!(
        std::env::var("SAO_ISA_PROBE").as_deref(),
        Ok("1"),
        "only a child runs this"
    );
    let best = Isa::best();
    assert_eq!(Sao::new(Settings::pc()).unwrap().isa(), best);
    println!("probe chose {best}");
}

#[test]
fn sao_isa_names_only_available_kernels() {
    let detected = Isa::detected().name();
    for kind in sao::IsaKind::ALL {
        let chosen = isa_chosen_under(kind.name());
        let want = if kind.is_available() {
            kind.name()
        } else {
            detected
        };
        assert_eq!(chosen, want, "SAO_ISA={kind}");
    }
    for junk in ["", "avx1024", "AVX2 please"] {
        assert_eq!(isa_chosen_under(junk), detected, "SAO_ISA={junk:?}");
    }
}

#[test]
fn every_feature_combination_gives_the_same_bits_on_tiny_images() {
    // Each preset with and without half resolution, temporal accumulation (three frames of
    // a turning camera) and a depth step, on images from one pixel up to a few blocks: the
    // sizes where edge fallbacks, partial blocks and one-texel pyramid levels meet. Every
    // output stays a visibility and every path gives the reference's bits.
    use glam::Mat4;
    use sao::quantisation::DepthStep;
    use sao::Frame as SeqFrame;
    let presets = [
        ("pc", Settings::pc()),
        ("accurate", Settings::accurate()),
        ("console", Settings::console()),
        ("future", Settings::future()),
    ];
    let isas = isas_under_test();
    for (w, h) in [
        (1, 1),
        (1, 5),
        (2, 3),
        (3, 2),
        (5, 1),
        (7, 8),
        (9, 17),
        (17, 9),
        (33, 5),
        (4, 33),
    ] {
        let p = perspective(w, h);
        let mut rng = Rng((w * 131 + h * 7) as u64 | 1);
        // A slanted plane in 1 cm steps with noise and a few holes.
        let depth: Vec<f32> = (0..w * h)
            .map(|i| {
                if rng.next_f32() < 0.05 {
                    0.0
                } else {
                    ((2.0 + (i % w) as f32 * 0.07 + 0.5 * rng.next_f32()) / 0.01).round() * 0.01
                }
            })
            .collect();
        let image = DepthImage::new(&depth, w, h, DepthFormat::Linear).unwrap();
        for (name, preset) in presets {
            for mask in 0..8u32 {
                let s = Settings {
                    half_resolution: mask & 1 != 0,
                    temporal: mask & 2 != 0,
                    depth_step: if mask & 4 != 0 {
                        DepthStep::Linear { metres: 0.01 }
                    } else {
                        DepthStep::None
                    },
                    ..preset
                };
                let case = format!(
                    "{w}x{h} {name} half {} temporal {} {:?}",
                    s.half_resolution, s.temporal, s.depth_step
                );
                let run = |isa: Isa| -> Vec<u32> {
                    let mut sao = Sao::new(s).unwrap();
                    sao.set_isa(isa);
                    let mut last = Vec::new();
                    for f in 0..3u32 {
                        let frame = SeqFrame::new(Mat4::from_rotation_y(0.01 * f as f32), f);
                        let v = sao.compute_frame(&image, &p, &frame).unwrap();
                        assert!(
                            v.iter().all(|x| (0.0..=1.0).contains(x)),
                            "{case} {isa}: out of range"
                        );
                        last = v.iter().map(|x| x.to_bits()).collect();
                    }
                    last
                };
                let want = run(Isa::REFERENCE);
                for &isa in isas.iter().filter(|&&i| i != Isa::REFERENCE) {
                    assert!(run(isa) == want, "{case}: {isa} differs from the reference");
                }
            }
        }
    }
}
