//! Property tests: for any finite depth and valid settings, outputs are in [0, 1].

use proptest::prelude::*;
use sao::{DepthFormat, DepthImage, Falloff, Projection, Sao, Settings};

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
