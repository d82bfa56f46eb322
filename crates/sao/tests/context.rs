//! One `Sao` context reused across sizes, settings, formats and errors gives exactly what a
//! fresh context gives each frame.

use glam::DVec3;
use sao::{DepthFormat, DepthImage, Falloff, Projection, Sao, Settings};

use crate::common::{floor, render, Camera, Shape};

fn scene(w: usize, h: usize, p: Projection) -> Vec<f32> {
    let cam = Camera::look_at(DVec3::new(0.2, 1.3, 3.0), DVec3::new(0.0, 0.4, 0.0), p);
    let shapes = [
        floor(),
        Shape::Aabb {
            min: DVec3::new(-0.6, 0.0, -0.4),
            max: DVec3::new(0.4, 0.9, 0.3),
        },
        Shape::Sphere {
            centre: DVec3::new(0.9, 0.35, 0.4),
            radius: 0.35,
        },
    ];
    render(&shapes, &cam, w, h)
}

/// Every output of the context's last frame.
type Outputs = (Vec<u8>, Vec<u16>, Vec<u8>, Vec<u32>, Vec<u8>);

fn outputs(sao: &Sao) -> Outputs {
    (
        sao.raw_visibility().to_vec(),
        sao.keys().to_vec(),
        sao.blurred_h().to_vec(),
        sao.visibility().iter().map(|v| v.to_bits()).collect(),
        sao.visibility_u8().to_vec(),
    )
}

#[test]
fn a_reused_context_equals_a_fresh_one_across_sizes_and_settings() {
    let frames: [((usize, usize), Settings); 6] = [
        ((64, 48), Settings::pc()),
        // Smaller, then larger, then back: storage shrinks and grows.
        (
            (33, 21),
            Settings {
                samples: 30,
                falloff: Falloff::A,
                ..Settings::pc()
            },
        ),
        (
            (97, 70),
            Settings {
                radius: 0.4,
                blur_radius: 0,
                guard_band: 4,
                ..Settings::high()
            },
        ),
        (
            (97, 70),
            Settings {
                falloff: Falloff::D,
                quad_filter: false,
                use_mip: false,
                ..Settings::console()
            },
        ),
        ((64, 48), Settings::pc()),
        // 40x20 has a one-texel pyramid level: the fast taps then need the source table.
        (
            (40, 20),
            Settings {
                radius: 2.0,
                ..Settings::pc()
            },
        ),
    ];
    let mut reused = Sao::new(frames[0].1).unwrap();
    for (i, &((w, h), settings)) in frames.iter().enumerate() {
        let p = Projection::perspective(1.0, w as f64 / h as f64, 0.1, 50.0).unwrap();
        let depth = scene(w, h, p);
        let image = DepthImage::new(&depth, w, h, DepthFormat::Window).unwrap();
        reused.set_settings(settings).unwrap();
        reused.compute(&image, &p).unwrap();
        assert_eq!(reused.size(), (w, h));
        let mut fresh = Sao::new(settings).unwrap();
        fresh.compute(&image, &p).unwrap();
        assert!(
            outputs(&reused) == outputs(&fresh),
            "frame {i} ({w}x{h}) differs from a fresh context"
        );
        assert!(
            fresh.visibility().iter().any(|&v| v < 0.8),
            "frame {i} shows no occlusion"
        );
    }
}

#[test]
fn a_context_works_again_after_an_error() {
    let (w, h) = (48, 36);
    let p = Projection::perspective(1.0, w as f64 / h as f64, 0.1, 50.0).unwrap();
    let depth = scene(w, h, p);
    let image = DepthImage::new(&depth, w, h, DepthFormat::Window).unwrap();
    let mut sao = Sao::new(Settings::pc()).unwrap();
    let first = sao.compute(&image, &p).unwrap().to_vec();
    let mut bad = depth.clone();
    bad[5 * w + 7] = f32::NAN;
    let err = sao
        .compute(&DepthImage::new(&bad, w, h, DepthFormat::Window).unwrap(), &p)
        .unwrap_err();
    assert!(err.to_string().contains("(7, 5)"), "{err}");
    // Invalid settings are refused and change nothing.
    assert!(sao
        .set_settings(Settings {
            radius: -1.0,
            ..Settings::pc()
        })
        .is_err());
    assert_eq!(sao.settings(), &Settings::pc());
    let again = sao.compute(&image, &p).unwrap();
    assert!(again == first.as_slice(), "the frame after an error differs");
}
