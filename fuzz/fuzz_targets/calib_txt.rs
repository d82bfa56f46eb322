//! Middlebury `calib.txt` parsing (`sao ao --calib`, the Python package's `read_calib`) on
//! arbitrary text, then what `sao ao` does with it ([`sao_fuzz::run_depth_camera`]): resolve
//! the disparity camera, alone and with a JSON camera's settings, prepare raw disparities
//! (including NaN, infinities and negatives) and run SAO on them. Every step is `Ok` or a
//! typed error, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sao_fuzz::run_depth_camera;
use sao_scene::depth_input::{CameraSpec, Spelling};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let calib = match CameraSpec::from_calib(text) {
        Ok(spec) => spec,
        Err(e) => {
            let _ = (e.message(Spelling::Keys), e.message(Spelling::Flags));
            return;
        }
    };
    let json = CameraSpec::from_json_with_warnings(r#"{"depth_scale": 0.5, "near": 0.2}"#)
        .unwrap()
        .0;
    run_depth_camera(&calib, &json);
});
