//! The depth-file camera JSON (`--camera FILE.json`, a sidecar `INPUT.json`, the Python
//! package's keyword arguments) on arbitrary text, then what `sao ao` does with it
//! ([`sao_fuzz::run_depth_camera`]): resolve it, prepare raw values (including NaN,
//! infinities and negatives) and run SAO on them. Every step is `Ok` or a typed error, never
//! a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sao_fuzz::run_depth_camera;
use sao_scene::depth_input::{CameraSpec, Spelling};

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
    // Under a plain camera, as flags and a sidecar layer over each other.
    let base = CameraSpec::from_json_with_warnings(r#"{"fovy": 60, "depth": "linear"}"#)
        .unwrap()
        .0;
    run_depth_camera(&spec, &base);
});
