//! The EXR depth decoder on arbitrary bytes, with the default [`Limits`]: a depth map or a
//! typed error, never a panic, and never more memory than the limits and the input allow.
#![no_main]

use std::io::Cursor;

use libfuzzer_sys::fuzz_target;
use sao_fuzz::print_panics_only;
use sao_scene::formats::{decode, Format, Limits};

fuzz_target!(|data: &[u8]| {
    print_panics_only();
    if let Ok(map) = decode(Format::Exr, &mut Cursor::new(data), &Limits::default()) {
        assert_eq!(map.data.len(), map.width * map.height);
    }
});
