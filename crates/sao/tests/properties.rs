//! Property tests: for any finite depth and valid settings, outputs are in [0, 1].

use proptest::prelude::*;
use sao::{DepthFormat, DepthImage, Falloff, Isa, Projection, Sao, Settings};

use crate::fast_path::frame;

fn settings() -> impl Strategy<Value = Settings> {
    (
        0.01f32..8.0,
        0.0f32..0.1,
        0.0f32..4.0,
        1u32..=99,
        0usize..4,
        0u32..=6,
        1u32..=4,
        0.0f32..4.0,
        any::<bool>(),
        any::<bool>(),
        0u32..3,
    )
        .prop_map(
            |(
                radius,
                bias,
                intensity,
                samples,
                f,
                blur_radius,
                blur_stride,
                sharpness,
                quad_filter,
                use_mip,
                guard_band,
            )| Settings {
                radius,
                bias,
                intensity,
                samples,
                falloff: Falloff::ALL[f],
                blur_radius,
                blur_stride,
                sharpness,
                quad_filter,
                use_mip,
                guard_band,
                ..Settings::pc()
            },
        )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn outputs_stay_in_unit_range(
        w in 7usize..40,
        h in 7usize..40,
        seed in any::<u64>(),
        linear in any::<bool>(),
        s in settings(),
    ) {
        let mut rng = crate::common::Rng(seed | 1);
        let data: Vec<f32> = (0..w * h)
            .map(|_| {
                let r = rng.next_f32();
                if linear { r * 50.0 } else { r }
            })
            .collect();
        let format = if linear { DepthFormat::Linear } else { DepthFormat::Window };
        let p = Projection::perspective(1.2, w as f64 / h as f64, 0.05, 80.0).unwrap();
        let mut sao = Sao::new(s).unwrap();
        let v = sao.compute(&DepthImage::new(&data, w, h, format).unwrap(), &p).unwrap();
        prop_assert!(v.iter().all(|x| (0.0..=1.0).contains(x)));
        prop_assert!(sao.visibility_u8().len() == w * h);
    }
}

/// `settings()` with the spiral turns and the key's far plane varied too.
fn any_settings() -> impl Strategy<Value = Settings> {
    (settings(), proptest::option::of(1u32..40), -500f32..-0.5).prop_map(|(s, spiral_turns, key_far_z)| {
        Settings {
            spiral_turns,
            key_far_z,
            ..s
        }
    })
}

/// One of the projections SAO takes, for a `w`×`h` image.
fn projection(kind: usize, w: usize, h: usize) -> Projection {
    let aspect = w as f64 / h as f64;
    match kind {
        0 => Projection::perspective(1.2, aspect, 0.05, 80.0),
        1 => Projection::perspective_reversed(0.9, aspect, 0.05, 80.0),
        2 => Projection::perspective_infinite_reversed(1.4, aspect, 0.05),
        _ => Projection::orthographic(6.0, aspect, 0.05, 80.0, kind.is_multiple_of(2)),
    }
    .unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 40, ..ProptestConfig::default() })]

    #[test]
    fn the_fastest_kernels_equal_the_reference(
        w in 5usize..48,
        h in 5usize..48,
        seed in any::<u64>(),
        format in 0usize..3,
        kind in 0usize..5,
        s in any_settings(),
    ) {
        prop_assume!(2 * s.guard_band < w.min(h) as u32);
        let p = projection(kind, w, h);
        // A bumpy surface 1.5–6 m away (with a little background): real occlusion.
        let mut rng = crate::common::Rng(seed | 1);
        let (fx, fy) = (0.2 + rng.next_f32() as f64, 0.2 + rng.next_f32() as f64);
        let data: Vec<f32> = (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as f64, (i / w) as f64);
                let z = -(3.5 + 2.0 * (x * fx).sin() * (y * fy).cos());
                match (format, rng.next_f32() < 0.03) {
                    (0, true) => p.clear_depth(),
                    (0, false) => p.depth_from_z(z).clamp(0.0, 1.0) as f32,
                    (_, true) => 0.0,
                    (_, false) => (-z) as f32,
                }
            })
            .collect();
        let format = [DepthFormat::Window, DepthFormat::Linear, DepthFormat::Distance][format];
        // Every output, the pyramid included (fast_path's frame).
        let reference = frame(Isa::REFERENCE, &data, w, h, format, &p, s);
        let fast = frame(Isa::detected(), &data, w, h, format, &p, s);
        prop_assert!(fast == reference, "the fastest kernels differ from the reference");
    }
}
