//! Temporal accumulation: the frame's spiral turn, reprojection, rejection and the blend.

use glam::{DMat4, DVec3, Mat4};
use sao::temporal::{accumulate, frame_turns, HistoryTexel, TemporalUniforms};
use sao::{DepthFormat, DepthImage, Error, Frame, FrameError, Isa, Projection, Sao, SaoUniforms, Settings};

use crate::common::{floor, isas_under_test, perspective, render, Camera, Shape};

fn temporal() -> Settings {
    Settings {
        temporal: true,
        ..Settings::pc()
    }
}

fn scene() -> [Shape; 3] {
    [
        floor(),
        Shape::Aabb {
            min: DVec3::new(-0.5, 0.0, -0.5),
            max: DVec3::new(0.5, 1.0, 0.5),
        },
        Shape::Sphere {
            centre: DVec3::new(1.2, 0.4, 0.3),
            radius: 0.4,
        },
    ]
}

fn frame_of(cam: &Camera, index: u32) -> Frame<'static> {
    Frame::new(cam.view.as_mat4(), index)
}

#[test]
fn each_frame_turns_the_spiral_and_frame_zero_is_the_paper() {
    assert_eq!(frame_turns(0), 0);
    assert_eq!(frame_turns(1), sao::constants::FRAME_ROTATION_TURNS);
    let (w, h) = (96usize, 64usize);
    let p = perspective(w, h);
    let cam = Camera::look_at(DVec3::new(1.0, 2.0, 3.0), DVec3::new(0.0, 0.3, 0.0), p);
    let depth = render(&scene(), &cam, w, h);
    let image = DepthImage::new(&depth, w, h, DepthFormat::Window).unwrap();
    let mut plain = Sao::new(Settings::pc()).unwrap();
    plain.compute(&image, &p).unwrap();
    // Frame 0 of a fresh history is the single-frame result (the 8-bit one: accumulation
    // reads what a GPU's blur writes).
    let mut t = Sao::new(temporal()).unwrap();
    t.compute(&image, &p).unwrap();
    assert!(t.visibility_u8() == plain.visibility_u8());
    assert!(t
        .visibility()
        .iter()
        .zip(plain.visibility_u8())
        .all(|(&v, &b)| v == b as f32 / 255.0));
    assert_eq!(t.history().len(), w * h);
    // Frame 1 turns the taps: another raw image.
    t.compute(&image, &p).unwrap();
    assert_eq!(t.uniforms().frame_turns, frame_turns(1));
    assert!(t.raw_visibility() != plain.raw_visibility());
}

#[test]
fn the_blend_weight_starts_at_one_over_n_and_floors() {
    let (w, h) = (4usize, 2usize);
    let p = perspective(w, h);
    let s = temporal();
    let u = SaoUniforms::new(&s, &p, w as u32, h as u32, DepthFormat::Linear);
    let t = TemporalUniforms::new(
        &s,
        (DMat4::IDENTITY, &p),
        DMat4::IDENTITY,
        &p,
        w as u32,
        h as u32,
        true,
        false,
    );
    let z = vec![-2.0f32; w * h];
    // alpha = 1/(n + 1) for n = 3 frames of history, the floor 0.1 for n = 50.
    for (frames, alpha) in [(3u32, 0.25f32), (50, 0.1)] {
        let history = vec![HistoryTexel::new(0.2, frames, -2.0); w * h];
        let previous = history[0].visibility();
        let (mut out, mut next) = (vec![0.0; w * h], vec![HistoryTexel::default(); w * h]);
        let mut v = vec![255u8; w * h];
        accumulate(&u, &t, &z, None, &history, &mut out, &mut v, &mut next);
        let want = previous + (1.0 - previous) * alpha;
        for (i, &o) in out.iter().enumerate() {
            assert!(
                (o - want).abs() < 1e-6,
                "{frames} frames, pixel {i}: {o} vs {want}"
            );
            assert_eq!(next[i].frames(), frames + 1);
            assert_eq!(next[i].z(), -2.0);
        }
    }
}

#[test]
fn a_still_camera_reads_each_pixels_own_history() {
    use sao::temporal::{TEMPORAL_FLAG_MOTION, TEMPORAL_FLAG_STILL};
    let (w, h) = (37usize, 5usize);
    let p = perspective(w, h);
    let s = temporal();
    let u = SaoUniforms::new(&s, &p, w as u32, h as u32, DepthFormat::Linear);
    let view = Camera::look_at(DVec3::new(1.0, 2.0, 3.0), DVec3::ZERO, p).view;
    let uniforms = |previous: DMat4, previous_p: &Projection, motion: bool| {
        TemporalUniforms::new(
            &s,
            (view, &p),
            previous,
            previous_p,
            w as u32,
            h as u32,
            true,
            motion,
        )
    };
    // Only the same view and projection, without motion vectors, is still.
    let still = uniforms(view, &p, false);
    assert_ne!(still.flags & TEMPORAL_FLAG_STILL, 0);
    assert_eq!(uniforms(view, &p, true).flags & TEMPORAL_FLAG_STILL, 0);
    assert_ne!(uniforms(view, &p, true).flags & TEMPORAL_FLAG_MOTION, 0);
    let nudged = view * DMat4::from_translation(DVec3::new(1e-9, 0.0, 0.0));
    assert_eq!(uniforms(nudged, &p, false).flags & TEMPORAL_FLAG_STILL, 0);
    let other = Projection::perspective(1.01, w as f64 / h as f64, 0.1, 100.0).unwrap();
    assert_eq!(uniforms(view, &other, false).flags & TEMPORAL_FLAG_STILL, 0);
    // Every texel its own value: a pixel blends its own alone (none of its neighbours'), and
    // one whose texel's z disagrees starts afresh.
    let z: Vec<f32> = (0..w * h).map(|i| -2.0 - 0.01 * i as f32).collect();
    let history: Vec<HistoryTexel> = (0..w * h)
        .map(|i| {
            let texel_z = if i % 7 == 3 { z[i] * 1.5 } else { z[i] };
            HistoryTexel::new((i % 11) as f32 / 10.0, 4, texel_z)
        })
        .collect();
    let current: Vec<u8> = (0..w * h).map(|i| (i * 37 % 256) as u8).collect();
    for isa in [Isa::REFERENCE].into_iter().chain(isas_under_test()) {
        let (mut out, mut next) = (vec![0.0; w * h], vec![HistoryTexel::default(); w * h]);
        let mut v = current.clone();
        sao::temporal::accumulate_with(isa, &u, &still, &z, None, &history, &mut out, &mut v, &mut next);
        for i in 0..w * h {
            let now = current[i] as f32 / 255.0;
            let (previous, frames) = if i % 7 == 3 {
                (now, 0)
            } else {
                (history[i].visibility(), 4)
            };
            let alpha = 1.0 / (frames + 1) as f32;
            let want = (previous + (now - previous) * alpha).min(1.0);
            assert_eq!(out[i], want, "{isa} pixel {i}");
            assert_eq!(next[i].frames(), frames + 1, "{isa} pixel {i}");
        }
    }
}

#[test]
fn unoccluded_history_seen_between_texels_stays_at_one() {
    // A fully lit surface (visibility 1 now and in every history texel) reprojected between
    // texels: the bilinear blend's Σ w·65535 / (Σ w·65535) rounds a ulp over 1 at about one
    // position in five, and the result must still be a visibility.
    let (w, h) = (64usize, 48usize);
    let p = perspective(w, h);
    let s = temporal();
    let u = SaoUniforms::new(&s, &p, w as u32, h as u32, DepthFormat::Linear);
    let z = vec![-2.0f32; w * h];
    let history = vec![HistoryTexel::new(1.0, 5, -2.0); w * h];
    for step in 1..8 {
        // The camera slid sideways by a fraction of a pixel between the frames.
        let previous = DMat4::from_translation(DVec3::new(0.0013 * step as f64, 0.0007, 0.0));
        let t = TemporalUniforms::new(
            &s,
            (DMat4::IDENTITY, &p),
            previous,
            &p,
            w as u32,
            h as u32,
            true,
            false,
        );
        for isa in isas_under_test() {
            let (mut out, mut next) = (vec![0.0; w * h], vec![HistoryTexel::default(); w * h]);
            let mut v = vec![255u8; w * h];
            sao::temporal::accumulate_with(isa, &u, &t, &z, None, &history, &mut out, &mut v, &mut next);
            let blended = next.iter().filter(|t| t.frames() == 6).count();
            assert!(blended > w * h / 2, "{isa} step {step}: {blended} pixels blended");
            if let Some(i) = out.iter().position(|&o| o > 1.0) {
                panic!(
                    "{isa} step {step}: pixel ({}, {}) has visibility {}",
                    i % w,
                    i / w,
                    out[i]
                );
            }
        }
    }
}

#[test]
fn a_still_camera_converges_toward_the_many_tap_image() {
    let (w, h) = (240usize, 135usize);
    let p = perspective(w, h);
    let cam = Camera::look_at(DVec3::new(1.5, 2.5, 4.0), DVec3::new(0.0, 0.5, 0.0), p);
    let depth = render(&scene(), &cam, w, h);
    let image = DepthImage::new(&depth, w, h, DepthFormat::Window).unwrap();
    let mut many = Sao::new(Settings {
        samples: 90,
        ..Settings::pc()
    })
    .unwrap();
    let target = many.compute(&image, &p).unwrap().to_vec();
    // Over the occluded pixels: elsewhere both are 1.
    let occluded: Vec<usize> = (0..w * h).filter(|&i| target[i] < 0.98).collect();
    assert!(occluded.len() > 1000, "{}", occluded.len());
    let error =
        |v: &[f32]| occluded.iter().map(|&i| (v[i] - target[i]).abs()).sum::<f32>() / occluded.len() as f32;
    let mut sao = Sao::new(temporal()).unwrap();
    let first = error(sao.compute(&image, &p).unwrap());
    for _ in 1..7 {
        sao.compute(&image, &p).unwrap();
    }
    let eighth = error(sao.compute(&image, &p).unwrap());
    eprintln!("converge: frame 1 {first}, frame 8 {eighth}");
    assert!(
        eighth < 0.8 * first,
        "frame 8's MAE against 90 taps {eighth} is not well below frame 1's {first}"
    );
    assert!(sao
        .history()
        .iter()
        .filter(|t| t.z() > -1e5)
        .all(|t| t.frames() == 8));
}

#[test]
fn a_moving_camera_reprojects_its_history() {
    let (w, h) = (160usize, 90usize);
    let p = perspective(w, h);
    let target = DVec3::new(0.0, 0.3, 0.0);
    let a = Camera::look_at(DVec3::new(1.0, 2.0, 3.0), target, p);
    let b = Camera::look_at(DVec3::new(1.6, 2.0, 2.8), target, p);
    // The uniforms map a pixel of b onto where its point was seen in a.
    let t = TemporalUniforms::new(
        &temporal(),
        (b.view, &p),
        a.view,
        &p,
        w as u32,
        h as u32,
        true,
        false,
    );
    let world = DVec3::new(0.3, 0.0, 0.4);
    let c = b.view.transform_point3(world);
    let (want, _) = p.project(a.view.transform_point3(world), w as u32, h as u32);
    let row = |r: [f32; 4]| r[0] as f64 * c.x + r[1] as f64 * c.y + r[2] as f64 * c.z + r[3] as f64;
    let cw = row(t.reprojection[2]);
    let got = [row(t.reprojection[0]) / cw, row(t.reprojection[1]) / cw];
    assert!(
        (got[0] - want[0]).abs() < 1e-3 && (got[1] - want[1]).abs() < 1e-3,
        "{got:?} vs {want:?}"
    );
    assert!((row(t.reprojection[3]) - a.view.transform_point3(world).z).abs() < 1e-5);

    let depths = [render(&scene(), &a, w, h), render(&scene(), &b, w, h)];
    let run = |views: [&Camera; 2]| {
        let mut sao = Sao::new(temporal()).unwrap();
        for (i, depth) in depths.iter().enumerate() {
            let image = DepthImage::new(depth, w, h, DepthFormat::Window).unwrap();
            sao.compute_frame(&image, &p, &frame_of(views[i], i as u32))
                .unwrap();
        }
        sao.history()
            .iter()
            .map(|t| t.frames() == 2)
            .collect::<Vec<bool>>()
    };
    // What a saw of each pixel of b's surface point, by ray casting: Some(true) seen (the same
    // z within 1 %), Some(false) off screen or hidden behind something 10 % nearer, None
    // otherwise (too far, or too close to call at a pixel's resolution).
    let to_world = b.view.inverse();
    let seen: Vec<Option<bool>> = (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            let z = p.z_from_depth(depths[1][i] as f64);
            if !(z.is_finite() && z > -150.0) {
                return None;
            }
            let world = to_world.transform_point3(p.view_position(
                [x as f64 + 0.5, y as f64 + 0.5],
                z,
                w as u32,
                h as u32,
            ));
            let in_a = a.view.transform_point3(world);
            let (s, _) = p.project(in_a, w as u32, h as u32);
            let (ax, ay) = (s[0].floor(), s[1].floor());
            if ax < 0.0 || ay < 0.0 || ax >= w as f64 || ay >= h as f64 {
                return Some(false);
            }
            let za = p.z_from_depth(depths[0][ay as usize * w + ax as usize] as f64);
            if (za - in_a.z).abs() < 0.01 * in_a.z.abs() {
                Some(true)
            } else if za > 0.9 * in_a.z {
                Some(false)
            } else {
                None
            }
        })
        .collect();
    let seen_by_a: Vec<bool> = seen.iter().map(|s| *s == Some(true)).collect();
    let both = seen_by_a.iter().filter(|&&v| v).count();
    let count = |kept: &[bool]| (0..w * h).filter(|&i| kept[i] && seen_by_a[i]).count();
    let right = run([&a, &b]);
    let wrong = run([&a, &a]);
    let (kept, kept_wrong) = (count(&right), count(&wrong));
    eprintln!("reproject: {both} pixels seen by both, history kept at {kept}, with the camera claimed still {kept_wrong}");
    assert!(both > 8000, "{both}");
    assert!(
        kept as f64 > 0.97 * both as f64,
        "history kept at {kept} of {both} pixels"
    );
    // Claiming a still camera loses some of it (where the depth test sees other surfaces; a
    // continuous floor passes it anyway, hence only some).
    assert!(kept_wrong < kept, "{kept_wrong} vs {kept}");
    // And history is never kept where a did not see the point.
    let hidden = seen.iter().filter(|s| **s == Some(false)).count();
    assert!(hidden > 500, "the move must uncover pixels: {hidden}");
    let false_kept = (0..w * h).filter(|&i| right[i] && seen[i] == Some(false)).count();
    // (a few at silhouettes, where a bilinear tap reaches the same surface beside the edge)
    assert!(
        false_kept < hidden / 20,
        "history kept at {false_kept} of {hidden} pixels a did not see"
    );
}

#[test]
fn a_disocclusion_leaves_no_ghost() {
    let (w, h) = (160usize, 90usize);
    let p = perspective(w, h);
    let cam = Camera::look_at(DVec3::new(0.0, 2.0, 4.0), DVec3::ZERO, p);
    let cube = |x: f64| Shape::Aabb {
        min: DVec3::new(x - 0.4, 0.0, -0.4),
        max: DVec3::new(x + 0.4, 0.8, 0.4),
    };
    let before = render(&[floor(), cube(-1.0)], &cam, w, h);
    let after = render(&[floor(), cube(1.2)], &cam, w, h);
    let run = |tolerance: f32| {
        let mut sao = Sao::new(Settings {
            temporal_depth_tolerance: tolerance,
            ..temporal()
        })
        .unwrap();
        for (i, depth) in [&before, &after].into_iter().enumerate() {
            let image = DepthImage::new(depth, w, h, DepthFormat::Window).unwrap();
            sao.compute_frame(&image, &p, &frame_of(&cam, i as u32)).unwrap();
        }
        sao
    };
    // Frame 1 alone, from a fresh history.
    let mut fresh = Sao::new(temporal()).unwrap();
    let image = DepthImage::new(&after, w, h, DepthFormat::Window).unwrap();
    fresh.compute_frame(&image, &p, &frame_of(&cam, 1)).unwrap();
    let uncovered: Vec<usize> = (0..w * h)
        .filter(|&i| (before[i] - after[i]).abs() > 1e-3)
        .collect();
    assert!(
        uncovered.len() > 500,
        "the cube must uncover pixels: {}",
        uncovered.len()
    );
    let sao = run(0.05);
    for &i in &uncovered {
        assert_eq!(
            sao.history()[i].frames(),
            1,
            "pixel ({}, {}) kept history",
            i % w,
            i / w
        );
        assert_eq!(sao.visibility()[i], fresh.visibility()[i]);
    }
    // Without rejection the uncovered pixels would blend the cube's history in.
    let ghost = run(1e30);
    assert!(uncovered.iter().all(|&i| ghost.history()[i].frames() == 2));
}

#[test]
fn history_resets_on_resize_settings_and_cuts() {
    let p = |w: usize, h: usize| perspective(w, h);
    let cam = |w, h| Camera::look_at(DVec3::new(1.0, 2.0, 3.0), DVec3::ZERO, p(w, h));
    let frame = |sao: &mut Sao, w: usize, h: usize, f: Frame<'_>| {
        let depth = render(&scene(), &cam(w, h), w, h);
        let image = DepthImage::new(&depth, w, h, DepthFormat::Window).unwrap();
        sao.compute_frame(&image, &p(w, h), &f).unwrap();
    };
    let max_frames = |sao: &Sao| sao.history().iter().map(HistoryTexel::frames).max().unwrap();
    let mut sao = Sao::new(temporal()).unwrap();
    for i in 0..3 {
        frame(&mut sao, 96, 64, frame_of(&cam(96, 64), i));
    }
    assert_eq!(max_frames(&sao), 3);
    frame(&mut sao, 80, 60, frame_of(&cam(80, 60), 3));
    assert_eq!(max_frames(&sao), 1, "a resize keeps history");
    frame(&mut sao, 80, 60, frame_of(&cam(80, 60), 4));
    assert_eq!(max_frames(&sao), 2);
    let cut = Frame {
        reset: true,
        ..frame_of(&cam(80, 60), 5)
    };
    frame(&mut sao, 80, 60, cut);
    assert_eq!(max_frames(&sao), 1, "a cut keeps history");
    frame(&mut sao, 80, 60, frame_of(&cam(80, 60), 6));
    sao.set_settings(Settings {
        radius: 0.5,
        ..temporal()
    })
    .unwrap();
    frame(&mut sao, 80, 60, frame_of(&cam(80, 60), 7));
    assert_eq!(max_frames(&sao), 1, "new settings keep history");
}

#[test]
fn motion_vectors_move_the_history() {
    let (w, h) = (64usize, 48usize);
    let p = Projection::perspective(1.0, w as f64 / h as f64, 0.1, 100.0).unwrap();
    let depth = vec![5.0f32; w * h]; // a wall facing the camera: one z everywhere
    let image = DepthImage::new(&depth, w, h, DepthFormat::Linear).unwrap();
    let motion = vec![[3.0f32, 0.0]; w * h];
    let mut sao = Sao::new(temporal()).unwrap();
    sao.compute_frame(&image, &p, &Frame::new(Mat4::IDENTITY, 0))
        .unwrap();
    let f = Frame {
        motion: Some(&motion),
        ..Frame::new(Mat4::IDENTITY, 1)
    };
    sao.compute_frame(&image, &p, &f).unwrap();
    for y in 0..h {
        for x in 0..w {
            // The first three columns came from off screen.
            let want = if x < 3 { 1 } else { 2 };
            assert_eq!(sao.history()[y * w + x].frames(), want, "({x}, {y})");
        }
    }
}

#[test]
fn bad_frames_are_named_errors() {
    let (w, h) = (32usize, 24usize);
    let p = perspective(w, h);
    let depth = vec![5.0f32; w * h];
    let image = DepthImage::new(&depth, w, h, DepthFormat::Linear).unwrap();
    let mut sao = Sao::new(temporal()).unwrap();
    let short = vec![[0.0f32; 2]; 10];
    let mut nan = vec![[0.0f32; 2]; w * h];
    nan[w + 2][1] = f32::NAN;
    let mut view = Mat4::IDENTITY;
    view.w_axis.x = f32::INFINITY;
    let cases: [(Frame<'_>, FrameError); 4] = [
        (
            Frame {
                motion: Some(&short),
                ..Frame::new(Mat4::IDENTITY, 0)
            },
            FrameError::MotionSize {
                width: w,
                height: h,
                actual: 10,
            },
        ),
        (
            Frame {
                motion: Some(&nan),
                ..Frame::new(Mat4::IDENTITY, 0)
            },
            FrameError::NonFiniteMotion { x: 2, y: 1 },
        ),
        (Frame::new(view, 0), FrameError::NonFiniteView { row: 0, col: 3 }),
        (Frame::new(Mat4::ZERO, 0), FrameError::SingularView),
    ];
    for (frame, want) in cases {
        match sao.compute_frame(&image, &p, &frame) {
            Err(Error::Frame(e)) => assert_eq!(e, want),
            other => panic!("{want}: got {other:?}"),
        }
    }
    assert_eq!(
        FrameError::NonFiniteMotion { x: 2, y: 1 }.to_string(),
        "motion vector at pixel (2, 1) is not finite"
    );
}

#[test]
fn every_path_gives_the_same_bits_over_a_moving_sequence() {
    let (w, h) = (97usize, 61usize);
    let p = perspective(w, h);
    for s in [
        temporal(),
        Settings {
            half_resolution: true,
            ..temporal()
        },
        Settings {
            temporal: true,
            ..Settings::accurate()
        },
    ] {
        let mut contexts: Vec<Sao> = std::iter::once(Isa::REFERENCE)
            .chain(isas_under_test())
            .map(|isa| {
                let mut sao = Sao::new(s).unwrap();
                sao.set_isa(isa);
                sao
            })
            .collect();
        for i in 0..4u32 {
            let eye = DVec3::new(1.0 + 0.05 * i as f64, 2.0, 3.0);
            let cam = Camera::look_at(eye, DVec3::new(0.0, 0.3, 0.0), p);
            let depth = render(&scene(), &cam, w, h);
            let image = DepthImage::new(&depth, w, h, DepthFormat::Window).unwrap();
            for sao in &mut contexts {
                sao.compute_frame(&image, &p, &frame_of(&cam, i)).unwrap();
            }
            let (reference, rest) = contexts.split_first().unwrap();
            for fast in rest {
                assert!(
                    reference
                        .visibility()
                        .iter()
                        .zip(fast.visibility())
                        .all(|(a, b)| a.to_bits() == b.to_bits()),
                    "{} frame {i}, half {}",
                    fast.isa(),
                    s.half_resolution
                );
                assert_eq!(reference.history(), fast.history());
            }
        }
    }
}

#[test]
fn the_accumulation_kernels_equal_the_reference_on_random_input() {
    use sao::temporal::accumulate_with;
    let mut rng = crate::common::Rng(0x7e3b_0a1c_55d2_u64);
    let orthographic = Projection::orthographic(2.4, 4.0 / 2.4, 0.1, 50.0, false).unwrap();
    // Widths that leave a tail past the vectors; a perspective and an orthographic camera;
    // reprojected or by motion vectors; with and without a history; a camera that moved
    // (taps between texels, some off the image) or stood still (taps on texel centres up to
    // rounding, so that neighbouring lanes' x0 and y0 differ by one now and then); random
    // depth, or a smooth slanted surface, whose reprojected taps run along a row pair in
    // most blocks.
    for (w, h, ortho, motion, with_history, still, smooth) in [
        (67usize, 35usize, false, false, true, false, false),
        (130, 41, false, true, true, false, false),
        (45, 23, true, false, true, false, false),
        (40, 16, false, false, false, false, false),
        (99, 37, false, false, true, true, false),
        (53, 29, true, false, true, true, false),
        (83, 31, false, false, true, false, true),
        (64, 24, true, false, true, false, true),
    ] {
        let p = if ortho { orthographic } else { perspective(w, h) };
        let s = temporal();
        let u = SaoUniforms::new(&s, &p, w as u32, h as u32, DepthFormat::Window);
        let eye = DVec3::new(1.0, 2.0, 3.0);
        let view = Camera::look_at(eye, DVec3::ZERO, p).view;
        // The previous camera a little aside, so that the taps fall between texels, some off
        // the image.
        let previous = if still {
            view
        } else {
            Camera::look_at(eye + DVec3::new(0.15, -0.05, 0.1), DVec3::ZERO, p).view
        };
        let t = TemporalUniforms::new(
            &s,
            (view, &p),
            previous,
            &p,
            w as u32,
            h as u32,
            with_history,
            motion,
        );
        let z: Vec<f32> = (0..w * h)
            .map(|i| {
                if rng.next_f32() < 0.05 {
                    -2e6
                } else if smooth {
                    -3.0 - 0.01 * (i % w) as f32 - 0.02 * (i / w) as f32
                } else {
                    -2.0 - 3.0 * rng.next_f32()
                }
            })
            .collect();
        let vectors: Vec<[f32; 2]> = (0..w * h)
            .map(|_| [8.0 * (rng.next_f32() - 0.5), 8.0 * (rng.next_f32() - 0.5)])
            .collect();
        // History depths near the current ones (so that the depth test keeps some taps and
        // rejects others), some texels without history.
        let history: Vec<HistoryTexel> = (0..w * h)
            .map(|i| {
                let frames = if rng.next_f32() < 0.1 {
                    0
                } else {
                    1 + (rng.next_f32() * 300.0) as u32
                };
                let zi = z[i].max(-5.0) * (1.0 + 0.12 * (rng.next_f32() - 0.5));
                HistoryTexel::new(rng.next_f32(), frames, zi)
            })
            .collect();
        let current: Vec<u8> = (0..w * h).map(|_| (rng.next_f32() * 255.0) as u8).collect();
        let run = |isa: Isa| {
            let (mut out, mut out_u8, mut next) = (
                vec![0.0f32; w * h],
                current.clone(),
                vec![HistoryTexel::default(); w * h],
            );
            let m = motion.then_some(&vectors[..]);
            accumulate_with(isa, &u, &t, &z, m, &history, &mut out, &mut out_u8, &mut next);
            (out.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), out_u8, next)
        };
        let want = run(Isa::REFERENCE);
        let blended = want.2.iter().filter(|t| t.frames() > 1).count();
        assert!(
            !with_history || blended > w * h / 10,
            "{blended} pixels kept history"
        );
        for isa in isas_under_test() {
            assert!(
                run(isa) == want,
                "{isa} {w}x{h}, orthographic {ortho}, motion {motion}, still {still}, smooth {smooth}"
            );
        }
    }
}
