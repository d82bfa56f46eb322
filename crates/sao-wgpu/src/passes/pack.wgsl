// The 8-bit packing every pass shares (sao::key), after the generated prelude.

// The byte an rgba8unorm or r8unorm texel holds, from the value textureLoad returns.
fn byte_of(x: f32) -> u32 {
    return u32(round(x * 255.0));
}

// round(x) with ties away from zero, as Rust's f32::round, for x ≥ 0 (WGSL's round() ties
// to even, and floor(x + 0.5) is wrong just below ½): sao::key::round_unit_range.
fn round_half_up(x: f32) -> f32 {
    let f = floor(x);
    return select(f, f + 1.0, x - f >= 0.5);
}

// round(255·a) with ties away from zero: sao::key::pack_visibility.
fn pack_visibility(a: f32) -> u32 {
    return u32(round_half_up(clamp(a, 0.0, 1.0) * 255.0));
}

// The 16-bit key of camera-space z: sao::key::pack_key.
fn pack_key(z: f32, key_far_z: f32) -> u32 {
    let key = clamp(z / key_far_z, 0.0, 1.0);
    return u32(round_half_up(key * 65535.0));
}
