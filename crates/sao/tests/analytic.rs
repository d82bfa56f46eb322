//! Scenes whose answer is known: planes are unoccluded, creases and contacts darken.

use glam::DVec3;
use sao::{Falloff, Projection, Settings};

use crate::common::{column_mean, floor, perspective, render, run, Camera, Shape};

const W: usize = 160;
const H: usize = 120;
const UNOCCLUDED: f32 = 254.0 / 255.0;

/// Minimum visibility over the image inset by `border` pixels.
fn interior_min(v: &[f32], w: usize, h: usize, border: usize) -> f32 {
    let mut m = 1.0f32;
    for y in border..h - border {
        for x in border..w - border {
            m = m.min(v[y * w + x]);
        }
    }
    m
}

#[test]
fn head_on_plane_is_unoccluded_for_every_falloff() {
    let p = perspective(W, H);
    let cam = Camera::identity(p);
    let wall = Shape::Plane {
        point: DVec3::new(0.0, 0.0, -4.0),
        normal: DVec3::Z,
    };
    let depth = render(&[wall], &cam, W, H);
    for falloff in Falloff::ALL {
        for radius in [0.15, 1.0, 4.0] {
            let sao = run(
                &depth,
                W,
                H,
                &p,
                Settings {
                    falloff,
                    radius,
                    ..Settings::pc()
                },
            );
            let min = interior_min(sao.visibility(), W, H, 0);
            assert!(min >= UNOCCLUDED, "{falloff:?} r={radius}: min {min}");
        }
    }
}

#[test]
fn tilted_plane_is_unoccluded_away_from_borders() {
    const W: usize = 640;
    const H: usize = 360;
    let p = perspective(W, H);
    for (eye, what) in [
        (DVec3::new(0.0, 3.0, 3.0), "45°"),
        (DVec3::new(0.0, 1.5, 5.0), "grazing"),
        (DVec3::new(0.7, 4.0, 1.0), "steep, rotated"),
    ] {
        let cam = Camera::look_at(eye, DVec3::new(0.0, 0.0, -1.0), p);
        let depth = render(&[floor()], &cam, W, H);
        for falloff in Falloff::ALL {
            for use_mip in [true, false] {
                let sao = run(
                    &depth,
                    W,
                    H,
                    &p,
                    Settings {
                        falloff,
                        use_mip,
                        ..Settings::pc()
                    },
                );
                let min = interior_min(sao.visibility(), W, H, 8);
                assert!(min >= UNOCCLUDED, "{what} {falloff:?} mip {use_mip}: min {min}");
            }
        }
    }
}

/// Two walls meeting at 90° in a vertical line 5 m ahead, the camera on the bisector.
fn vertical_crease(projection: Projection, distance: f64) -> Vec<f32> {
    let cam = Camera::identity(projection);
    let apex = DVec3::new(0.0, 0.0, -distance);
    let s = std::f64::consts::FRAC_1_SQRT_2;
    let walls = [
        Shape::Plane {
            point: apex,
            normal: DVec3::new(s, 0.0, s),
        },
        Shape::Plane {
            point: apex,
            normal: DVec3::new(-s, 0.0, s),
        },
    ];
    render(&walls, &cam, 2 * W, H)
}

/// Column means of the visibility, in bins of 4 columns, from the left edge to the centre.
fn half_profile(v: &[f32], w: usize, h: usize, mirrored: bool) -> Vec<f32> {
    let bins = w / 2 / 4;
    (0..bins)
        .map(|b| {
            let m: f32 = (0..4)
                .map(|i| {
                    let x = b * 4 + i;
                    column_mean(v, w, if mirrored { w - 1 - x } else { x }, 8..h - 8)
                })
                .sum();
            m / 4.0
        })
        .collect()
}

#[test]
fn crease_darkens_monotonically_toward_the_edge_and_is_symmetric() {
    let w = 2 * W;
    let p = perspective(w, H);
    let depth = vertical_crease(p, 5.0);
    for falloff in Falloff::ALL {
        let sao = run(
            &depth,
            w,
            H,
            &p,
            Settings {
                falloff,
                ..Settings::high()
            },
        );
        let v = sao.visibility();
        let left = half_profile(v, w, H, false);
        let right = half_profile(v, w, H, true);
        // Toward the crease (increasing bin index) visibility never rises beyond noise.
        for pair in left.windows(2).chain(right.windows(2)) {
            assert!(pair[1] <= pair[0] + 0.004, "{falloff:?}: {left:?}");
        }
        let (edge, centre) = (left[2], *left.last().unwrap());
        assert!(
            edge >= UNOCCLUDED - 0.01,
            "{falloff:?}: far from the crease {edge}"
        );
        assert!(centre < 0.9, "{falloff:?}: at the crease {centre}");
        for (a, b) in left.iter().zip(&right) {
            assert!(
                (a - b).abs() < 0.02,
                "{falloff:?}: asymmetric {left:?} vs {right:?}"
            );
        }
    }
}

#[test]
fn orthographic_crease_has_the_same_profile_at_every_distance() {
    let w = 2 * W;
    let profiles: Vec<Vec<f32>> = [5.0, 12.0, 60.0]
        .iter()
        .map(|&distance| {
            let p = Projection::orthographic(4.0, w as f64 / H as f64, 0.5, 100.0, false).unwrap();
            let depth = vertical_crease(p, distance);
            let sao = run(&depth, w, H, &p, Settings::pc());
            half_profile(sao.visibility(), w, H, false)
        })
        .collect();
    assert!(
        *profiles[0].last().unwrap() < 0.9,
        "the crease darkens: {:?}",
        profiles[0]
    );
    for other in &profiles[1..] {
        for (a, b) in profiles[0].iter().zip(other) {
            assert!((a - b).abs() <= 2.0 / 255.0, "{:?} vs {:?}", profiles[0], other);
        }
    }
}

#[test]
fn box_on_a_floor_darkens_at_the_contact() {
    let p = perspective(W, H);
    let cam = Camera::look_at(DVec3::new(0.0, 1.6, 4.0), DVec3::new(0.0, 0.3, 0.0), p);
    let cube = Shape::Aabb {
        min: DVec3::new(-0.5, 0.0, -0.5),
        max: DVec3::new(0.5, 1.0, 0.5),
    };
    let depth = render(&[floor(), cube], &cam, W, H);
    let sao = run(&depth, W, H, &p, Settings::pc());
    let v = sao.visibility();
    let at = |world: DVec3| {
        let (x, y) = cam.pixel_of(world, W, H);
        v[y * W + x]
    };
    let contact = at(DVec3::new(0.0, 0.0, 0.55));
    let open = at(DVec3::new(1.8, 0.0, 1.5));
    let box_face = at(DVec3::new(0.0, 0.6, 0.5));
    assert!(contact < 0.8, "contact {contact}");
    assert!(open >= UNOCCLUDED, "open floor {open}");
    assert!(box_face > contact, "box face {box_face} vs contact {contact}");
}

#[test]
fn background_stays_one_and_occludes_nothing() {
    let p = perspective(W, H);
    let cam = Camera::look_at(DVec3::new(0.0, 0.0, 3.2), DVec3::ZERO, p);
    let ball = Shape::Sphere {
        centre: DVec3::ZERO,
        radius: 1.0,
    };
    let depth = render(&[ball], &cam, W, H);
    let sao = run(&depth, W, H, &p, Settings::pc());
    let mut background = 0;
    for (i, &d) in depth.iter().enumerate() {
        if d == p.clear_depth() {
            background += 1;
            assert_eq!(sao.visibility()[i], 1.0);
            assert_eq!(sao.keys()[i], u16::MAX);
            assert_eq!(sao.pyramid().level(0)[i], sao::constants::BACKGROUND_Z);
        }
    }
    assert!(background > W * H / 2);
    // A convex sphere against the sky is not occluded by anything (nor by the sky).
    // A convex sphere is not occluded by itself nor by the sky. Pixels whose quad straddles
    // the silhouette get a normal bent by the background's depth (as on a GPU), and the blur
    // spreads them over its 8-pixel reach, so look 10 pixels inside the silhouette.
    let near_sky = |x: usize, y: usize| {
        let (x0, y0) = (x.saturating_sub(10), y.saturating_sub(10));
        (y0..(y + 11).min(H)).any(|yy| (x0..(x + 11).min(W)).any(|xx| depth[yy * W + xx] == p.clear_depth()))
    };
    let mut inside = 0;
    for y in 0..H {
        for x in 0..W {
            if !near_sky(x, y) {
                inside += 1;
                let v = sao.visibility()[y * W + x];
                assert!(v >= UNOCCLUDED, "sphere ({x}, {y}): {v}");
            }
        }
    }
    assert!(inside > 1000, "{inside} pixels inside the silhouette");
}

#[test]
fn guard_band_is_one_and_background_keyed() {
    let p = perspective(W, H);
    let cam = Camera::look_at(DVec3::new(0.0, 1.6, 4.0), DVec3::new(0.0, 0.3, 0.0), p);
    let cube = Shape::Aabb {
        min: DVec3::new(-0.5, 0.0, -0.5),
        max: DVec3::new(0.5, 1.0, 0.5),
    };
    let depth = render(&[floor(), cube], &cam, W, H);
    let g = 9;
    let sao = run(
        &depth,
        W,
        H,
        &p,
        Settings {
            guard_band: g,
            ..Settings::pc()
        },
    );
    let g = g as usize;
    let mut inside_dark = false;
    for y in 0..H {
        for x in 0..W {
            let i = y * W + x;
            let band = x < g || y < g || x >= W - g || y >= H - g;
            if band {
                assert_eq!(
                    (sao.raw_visibility()[i], sao.keys()[i]),
                    (255, u16::MAX),
                    "({x},{y})"
                );
                assert_eq!(sao.visibility()[i], 1.0, "({x},{y})");
            } else if sao.visibility()[i] < 0.9 {
                inside_dark = true;
            }
        }
    }
    assert!(inside_dark, "the interior is still computed");
}

/// Cosine-weighted visibility within r of a point on one of two perpendicular infinite planes,
/// at distance d from the other: the rays that reach it within r are those whose component
/// toward it exceeds c = d/r, and cosine-weighted directions are uniform on the unit disk, so
/// the hidden fraction is the disk's segment beyond c over π.
fn crease_truth(d: f64, r: f64) -> f64 {
    let c = (d / r).min(1.0);
    1.0 - (c.acos() - c * (1.0 - c * c).sqrt()) / std::f64::consts::PI
}

/// The horizon estimator alone (intensity 1, no blur, 10 taps per arm) on a floor meeting a
/// wall, against [`crease_truth`]: within 0.06 on both planes from 5 cm to 1.2 m off the
/// crease (measured: within 0.05).
#[test]
fn horizon_estimator_matches_the_crease_in_closed_form() {
    const W: usize = 480;
    const H: usize = 360;
    let p = perspective(W, H);
    let cam = Camera::look_at(DVec3::new(0.4, 1.6, 1.0), DVec3::new(0.0, 0.4, -3.0), p);
    let wall = Shape::Plane {
        point: DVec3::new(0.0, 0.0, -3.0),
        normal: DVec3::Z,
    };
    let depth = render(&[floor(), wall], &cam, W, H);
    let r = 1.0;
    let sao = run(
        &depth,
        W,
        H,
        &p,
        Settings {
            radius: r as f32,
            intensity: 1.0,
            samples: 40,
            blur_radius: 0,
            ..Settings::accurate()
        },
    );
    let v = sao.visibility();
    // The mean over 7×7 pixels: the per-pixel rotation's two slices are noisy alone.
    let mean_at = |world: DVec3| {
        let (x, y) = cam.pixel_of(world, W, H);
        let mut s = 0.0;
        for dy in -3..=3i32 {
            for dx in -3..=3i32 {
                s += v[(y as i32 + dy) as usize * W + (x as i32 + dx) as usize];
            }
        }
        (s / 49.0) as f64
    };
    for d in [0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 0.9, 1.2] {
        let truth = crease_truth(d, r);
        for (what, got) in [
            ("floor", mean_at(DVec3::new(0.0, 0.0, -3.0 + d))),
            ("wall", mean_at(DVec3::new(0.0, d, -3.0))),
        ] {
            assert!(
                (got - truth).abs() < 0.06,
                "{what} {d} m from the crease: {got:.3}, truth {truth:.3}"
            );
        }
    }
}

#[test]
fn horizon_estimator_leaves_planes_unoccluded_at_any_tilt() {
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
        for slices in 1..=4 {
            let s = Settings {
                slices,
                samples: 6 * slices,
                ..Settings::accurate()
            };
            let min = interior_min(run(&depth, W, H, &p, s).visibility(), W, H, 8);
            assert!(min >= UNOCCLUDED, "eye {eye} {slices} slices: min {min}");
        }
    }
}
