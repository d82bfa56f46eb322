//! glTF 2.0 scene loading from bytes (`Scene::load_gltf_slice`, JSON or GLB, no base
//! directory, so no file is read): a scene of finite triangles or a typed error, never a
//! panic.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use sao_scene::{LoadOptions, Scene};

/// The library catches panics of the parser it wraps (gltf) and returns an error; libFuzzer's own
/// hook would abort on those too. This one only prints, so that a panic counts as a crash
/// only when it escapes the library.
fn print_panics_only() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| std::panic::set_hook(Box::new(|info| eprintln!("{info}"))));
}

fuzz_target!(|data: &[u8]| {
    print_panics_only();
    let options = LoadOptions::scaled(0.5).excluding("skip");
    if let Ok(scene) = Scene::load_gltf_slice(data, None, Path::new("fuzz.glb"), &options) {
        assert!(scene.triangle_count() > 0);
        assert!(scene.triangles().iter().flatten().all(|v| v.is_finite()));
    }
});
