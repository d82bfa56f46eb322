//! The EXR depth decoder on arbitrary bytes, with the default [`Limits`]: a depth map or a
//! typed error, never a panic, and never more memory than the limits and the input allow.
#![no_main]

use std::io::Cursor;

use libfuzzer_sys::fuzz_target;
use sao_scene::formats::{decode, Format, Limits};

/// The library catches panics of the parser it wraps (exr) and returns an error; libFuzzer's own
/// hook would abort on those too. This one only prints, so that a panic counts as a crash
/// only when it escapes the library.
fn print_panics_only() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| std::panic::set_hook(Box::new(|info| eprintln!("{info}"))));
}

fuzz_target!(|data: &[u8]| {
    print_panics_only();
    if let Ok(map) = decode(Format::Exr, &mut Cursor::new(data), &Limits::default()) {
        assert_eq!(map.data.len(), map.width * map.height);
    }
});
