//! The bilateral key and the 8-bit visibility, packed as the reference packs them into
//! RGBA8 (DESIGN.md §3.3; the slides' "Packing AO + Z").
//!
//! The key `clamp(z / key_far_z, 0, 1)` travels as 16-bit fixed point in two bytes; the CPU
//! keeps it as one `u16` with the same value, so CPU and GPU blur identical inputs.

use crate::constants::KEY_MAX;

/// `round(v)` (half away from zero) for v in [0, 2²³], written so that it vectorises
/// (`f32::round` is a libm call): the integer part, plus one where the fraction is ≥ ½.
/// Both parts are exact, so this equals `v.round()` bit for bit.
#[inline(always)]
pub(crate) fn round_unit_range(v: f32) -> u32 {
    // Through i32, which is exact on this range: x86 has vector conversions between f32 and
    // i32 but (before AVX-512) none for u32, which would make every lane scalar.
    let whole = v as i32;
    let fraction = v - whole as f32;
    (whole + (fraction >= 0.5) as i32) as u32
}

/// The 16-bit key of camera-space z: `round(clamp(z / key_far_z, 0, 1)·65535)`.
#[inline(always)]
pub fn pack_key(z: f32, key_far_z: f32) -> u16 {
    let key = (z / key_far_z).clamp(0.0, 1.0);
    round_unit_range(key * 65535.0) as u16
}

/// The key in [0, 1] of a packed key.
#[inline(always)]
pub fn unpack_key(k: u16) -> f32 {
    k as f32 / 65535.0
}

/// The two bytes (hi, lo) that carry a key in the G and B channels of an RGBA8 texel.
#[inline(always)]
pub fn key_bytes(k: u16) -> [u8; 2] {
    [(k >> 8) as u8, (k & 255) as u8]
}

/// True for the key of background and the guard band.
#[inline(always)]
pub fn is_background_key(k: u16) -> bool {
    k == KEY_MAX
}

/// 8-bit unorm of visibility `a` in [0, 1]: `round(255·a)`, as an rgba8unorm store rounds.
#[inline(always)]
pub fn pack_visibility(a: f32) -> u8 {
    round_unit_range(a.clamp(0.0, 1.0) * 255.0) as u8
}

/// Visibility of an 8-bit unorm.
#[inline(always)]
pub fn unpack_visibility(v: u8) -> f32 {
    v as f32 / 255.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_round_trip_and_split_into_bytes() {
        assert_eq!(pack_key(0.0, -300.0), 0);
        assert_eq!(pack_key(-300.0, -300.0), 65535);
        assert_eq!(pack_key(-1000.0, -300.0), 65535);
        assert_eq!(pack_key(-150.0, -300.0), 32768);
        let k = pack_key(-1.0, -300.0);
        assert_eq!(k, 218);
        assert!((unpack_key(k) - 1.0 / 300.0).abs() < 0.5 / 65535.0);
        assert_eq!(key_bytes(0xABCD), [0xAB, 0xCD]);
        assert!(is_background_key(KEY_MAX));
    }

    #[test]
    fn exact_rounding_equals_f32_round() {
        let mut v = 0.0f32;
        while v <= 65535.0 {
            assert_eq!(round_unit_range(v), v.round() as u32, "{v}");
            v = f32::from_bits(v.to_bits() + 977);
        }
        for v in [0.5, 1.5, 2.5, 0.49999997, 254.5, 254.49998, 65534.5] {
            assert_eq!(round_unit_range(v), v.round() as u32, "{v}");
        }
    }

    #[test]
    fn visibility_rounds_to_nearest() {
        assert_eq!(pack_visibility(1.0), 255);
        assert_eq!(pack_visibility(0.0), 0);
        assert_eq!(pack_visibility(0.5), 128);
        assert_eq!(pack_visibility(0.499 / 255.0), 0);
        assert_eq!(pack_visibility(0.501 / 255.0), 1);
        assert_eq!(unpack_visibility(255), 1.0);
    }
}
