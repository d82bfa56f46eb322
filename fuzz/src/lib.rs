//! What several fuzz targets share: the panic hook of the targets whose library wraps a
//! parser in `catch_unwind`, and the path from a depth file's camera to SAO that the camera
//! targets drive.

use sao_scene::depth_input::{CameraSpec, Holes, Spelling, StepChoice};

/// The library catches panics of the parsers it wraps (exr, gltf, tobj) and returns an error;
/// libFuzzer's own hook would abort on those too. This one only prints, so that a panic
/// counts as a crash only when it escapes the library.
pub fn print_panics_only() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| std::panic::set_hook(Box::new(|info| eprintln!("{info}"))));
}

/// Raw file values that each depth kind treats differently.
const RAW: [f32; 8] = [0.0, 1.0, 2.5, f32::INFINITY, f32::NAN, 1e30, -1.0, 40.0];

/// What `sao ao` does with a camera: `spec` and `spec` layered over `base` (and `base` over
/// `spec`), resolved for 8×6 and 1×1 images, [`RAW`] values prepared with either hole mode
/// (`DepthCamera::prepare`: conversion, conditioning, filling) and run through SAO. Every
/// step is `Ok` or a typed error; visibility is finite and in [0, 1].
pub fn run_depth_camera(spec: &CameraSpec, base: &CameraSpec) {
    for spec in [spec.clone(), base.overridden_by(spec), spec.overridden_by(base)] {
        for (w, h) in [(8, 6), (1, 1)] {
            let camera = match spec.resolve(w, h) {
                Ok(camera) => camera,
                Err(e) => {
                    let _ = (e.message(Spelling::Keys), e.message(Spelling::Flags));
                    continue;
                }
            };
            let raw: Vec<f32> = (0..w * h).map(|i| RAW[i % RAW.len()]).collect();
            for holes in [Holes::Background, Holes::Fill] {
                let Ok(prepared) = camera.prepare(&raw, (w, h), None, StepChoice::Auto, holes) else {
                    continue;
                };
                assert_eq!(prepared.values.len(), w * h);
                let Ok(image) = sao::DepthImage::new(&prepared.values, w, h, prepared.format) else {
                    continue;
                };
                if let Ok(v) = sao::compute(&image, &camera.projection, &sao::Settings::pc()) {
                    let mut v = v.to_vec();
                    prepared.finish(&mut v);
                    assert!(v.iter().all(|v| v.is_finite() && (0.0..=1.0).contains(v)));
                }
            }
        }
    }
}
