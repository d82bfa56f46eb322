//! The depth-file camera JSON (`--camera FILE.json`, a sidecar `INPUT.json`, the Python
//! package's keyword arguments) on arbitrary text, then what `sao ao` does with it: resolve
//! it for two image sizes, convert raw values (including NaN, infinities and negatives) and
//! run SAO on them. Every step is `Ok` or a typed error, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sao_scene::depth_input::{CameraSpec, Spelling, StepChoice};

/// Raw file values that each depth kind treats differently.
const RAW: [f32; 8] = [0.0, 1.0, 2.5, f32::INFINITY, f32::NAN, 1e30, -1.0, 40.0];

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let spec = match CameraSpec::from_json_with_warnings(text) {
        Ok((spec, _warnings)) => spec,
        Err(e) => {
            let _ = (e.message(Spelling::Keys), e.message(Spelling::Flags));
            return;
        }
    };
    run(&spec);
});

/// Resolves `spec` (and `spec` layered over a plain camera) and runs the conversion and
/// SAO on an 8×6 image of [`RAW`] values.
fn run(spec: &CameraSpec) {
    let base = CameraSpec::from_json_with_warnings(r#"{"fovy": 60, "depth": "linear"}"#)
        .unwrap()
        .0;
    for spec in [spec.clone(), base.overridden_by(spec)] {
        for (w, h) in [(8, 6), (1, 1)] {
            let camera = match spec.resolve(w, h) {
                Ok(camera) => camera,
                Err(e) => {
                    let _ = e.message(Spelling::Flags);
                    continue;
                }
            };
            let raw: Vec<f32> = (0..w * h).map(|i| RAW[i % RAW.len()]).collect();
            let _ = camera.step(StepChoice::Auto, &raw);
            let Ok(values) = camera.convert(&raw, w, None) else {
                continue;
            };
            assert_eq!(values.len(), w * h);
            let Ok(image) = sao::DepthImage::new(&values, w, h, camera.depth_format()) else {
                continue;
            };
            if let Ok(v) = sao::compute(&image, &camera.projection, &sao::Settings::pc()) {
                assert!(v.iter().all(|v| v.is_finite() && (0.0..=1.0).contains(v)));
            }
        }
    }
}
