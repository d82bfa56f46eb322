//! The PFM depth decoder on arbitrary bytes, with the default [`Limits`]: a depth map or a
//! typed error, never a panic, and never more memory than the limits and the input allow.
#![no_main]

use std::io::Cursor;

use libfuzzer_sys::fuzz_target;
use sao_scene::formats::{decode, Format, Limits};

fuzz_target!(|data: &[u8]| {
    if let Ok(map) = decode(Format::Pfm, &mut Cursor::new(data), &Limits::default()) {
        assert_eq!(map.data.len(), map.width * map.height);
    }
});
