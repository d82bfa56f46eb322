//! Every bad input is a typed error naming the problem, never a panic.

use sao::{DepthError, DepthFormat, DepthImage, Error, Projection, Sao, Settings};

use crate::common::perspective;

fn compute(data: &[f32], w: usize, h: usize, format: DepthFormat, p: &Projection) -> Result<(), Error> {
    let image = DepthImage {
        data,
        width: w,
        height: h,
        format,
    };
    Sao::new(Settings::pc())?.compute(&image, p).map(|_| ())
}

#[test]
fn sizes_are_checked() {
    let p = perspective(4, 4);
    let e = compute(&[], 0, 4, DepthFormat::Window, &p).unwrap_err();
    assert_eq!(e.to_string(), "depth image has zero size (0x4)");
    let e = compute(&[0.5; 15], 4, 4, DepthFormat::Window, &p).unwrap_err();
    assert_eq!(
        e.to_string(),
        "depth image is 4x4 = 16 pixels but holds 15 values"
    );
    assert!(matches!(
        DepthImage::new(&[0.5; 3], 2, 2, DepthFormat::Window),
        Err(DepthError::LengthMismatch { .. })
    ));
}

#[test]
fn window_depth_outside_unit_range_or_nan_names_the_pixel() {
    let p = perspective(4, 3);
    for bad in [f32::NAN, -0.1, 1.5, f32::INFINITY] {
        let mut d = vec![0.5; 12];
        d[2 * 4 + 1] = bad;
        let e = compute(&d, 4, 3, DepthFormat::Window, &p).unwrap_err();
        assert_eq!(
            e.to_string(),
            format!("window depth at pixel (1, 2) is {bad}, outside [0, 1]")
        );
    }
}

#[test]
fn negative_or_infinite_linear_depth_names_the_pixel() {
    let p = perspective(4, 3);
    for format in [DepthFormat::Linear, DepthFormat::Distance] {
        let mut d = vec![2.0; 12];
        d[5] = -1.0;
        d[9] = f32::INFINITY; // later in row-major order: the first error wins
        let e = compute(&d, 4, 3, format, &p).unwrap_err();
        assert_eq!(
            e.to_string(),
            format!("{} depth at pixel (1, 1) is negative: -1", format.name())
        );
        d[5] = 2.0;
        let e = compute(&d, 4, 3, format, &p).unwrap_err();
        assert_eq!(
            e.to_string(),
            format!("{} depth at pixel (1, 2) is infinite", format.name())
        );
    }
}

#[test]
fn a_failed_frame_is_not_presented_as_a_result() {
    let p = perspective(4, 4);
    let mut sao = Sao::new(Settings::pc()).unwrap();
    let good = vec![0.5; 16];
    sao.compute(&DepthImage::new(&good, 4, 4, DepthFormat::Window).unwrap(), &p)
        .unwrap();
    let mut bad = good.clone();
    bad[3] = f32::NAN;
    assert!(sao
        .compute(&DepthImage::new(&bad, 4, 4, DepthFormat::Window).unwrap(), &p)
        .is_err());
    assert_eq!(sao.size(), (4, 4));
    // Nothing half-computed is left to read: level 0 was partly written before the bad pixel.
    assert!(sao.pyramid().level(0).iter().all(|&z| z == 0.0));
    assert!(sao.visibility().iter().all(|&v| v == 0.0));
    // The context still works afterwards.
    sao.compute(&DepthImage::new(&good, 4, 4, DepthFormat::Window).unwrap(), &p)
        .unwrap();
}

#[test]
fn guard_band_must_leave_an_interior() {
    let p = perspective(10, 10);
    let mut sao = Sao::new(Settings {
        guard_band: 5,
        ..Settings::pc()
    })
    .unwrap();
    let d = vec![0.5; 100];
    let e = sao
        .compute(&DepthImage::new(&d, 10, 10, DepthFormat::Window).unwrap(), &p)
        .unwrap_err();
    assert_eq!(
        e.to_string(),
        "guard band of 5 px leaves nothing of a 10x10 image"
    );
}

#[test]
fn invalid_settings_are_refused_by_the_context() {
    let e = Sao::new(Settings {
        radius: 0.0,
        ..Settings::pc()
    })
    .unwrap_err();
    assert_eq!(e.to_string(), "radius must be > 0 and finite, got 0");
    let mut sao = Sao::new(Settings::pc()).unwrap();
    assert!(sao
        .set_settings(Settings {
            samples: 0,
            ..Settings::pc()
        })
        .is_err());
    assert_eq!(sao.settings().samples, 11, "a refused change changes nothing");
}
