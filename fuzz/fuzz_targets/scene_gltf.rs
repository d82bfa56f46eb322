//! glTF 2.0 scene loading from bytes (`Scene::load_gltf_slice`, JSON or GLB, no base
//! directory, so no file is read): a scene of finite triangles or a typed error, never a
//! panic.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use sao_fuzz::print_panics_only;
use sao_scene::{LoadOptions, Scene};

fuzz_target!(|data: &[u8]| {
    print_panics_only();
    let options = LoadOptions::scaled(0.5).excluding("skip");
    if let Ok(scene) = Scene::load_gltf_slice(data, None, Path::new("fuzz.glb"), &options) {
        assert!(scene.triangle_count() > 0);
        assert!(scene.triangles().iter().flatten().all(|v| v.is_finite()));
    }
});
