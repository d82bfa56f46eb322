//! The WGSL prelude every pass is compiled with: constants from [`sao::constants`] and the
//! layouts of [`SaoUniforms`], [`TemporalUniforms`], [`ConditionUniforms`] and [`SpiralTap`], written from the Rust definitions so that no
//! shader re-declares a value (DESIGN.md §1, STYLE.md "Shaders never re-declare a value").
//!
//! Floating-point constants are written as hexadecimal WGSL literals, so the shader holds
//! exactly the f32 the CPU reference uses, with no decimal rounding in between.

use std::mem::{offset_of, size_of};

use sao::constants::{
    ACOS_COEFFICIENTS, BACKGROUND_Z, BLUR_EDGE_SCALE, BLUR_GAUSSIAN, BLUR_WEIGHT_EPSILON, BLUR_WEIGHT_FLOOR,
    CONDITION_RADIUS, CONDITION_RANGE, EPSILON, FALLOFF_A_SCALE, FALLOFF_C_SCALE, FALLOFF_D_SCALE,
    HASH_MULTIPLIER, HORIZON_KERNEL, KEY_MAX, LOG_MAX_OFFSET, MAX_BLUR_RADIUS, MAX_DISK_RADIUS,
    MAX_MIP_LEVEL, MAX_SAMPLES, MAX_SLICES, QUAD_FILTER_MAX_DZ, RAMP_REACH, RAMP_SEGMENT,
    ROTATION_COS_COEFFICIENTS, ROTATION_SIN_COEFFICIENTS, TEMPORAL_MAX_FRAMES, WORKGROUP_SIZE,
};
use sao::obscurance::SpiralTap;
use sao::quantisation::{ConditionUniforms, CONDITION_KIND_DISPARITY, CONDITION_KIND_LINEAR};
use sao::temporal::{
    TemporalUniforms, MIN_HISTORY_WEIGHT, TEMPORAL_FLAG_HISTORY, TEMPORAL_FLAG_MOTION, TEMPORAL_FLAG_STILL,
};
use sao::uniforms::{FLAG_ORTHOGRAPHIC, FLAG_QUAD_FILTER, FLAG_USE_MIP};
use sao::{DepthFormat, Falloff, SaoUniforms};

pub use sao::constants::TURN_TO_RADIANS;

/// Coefficients of the rotation's cos/sin polynomial (`sao::pixel::obscurance::cos_sin_turns`),
/// named for the WGSL prelude: (name, value), from [`ROTATION_SIN_COEFFICIENTS`] and
/// [`ROTATION_COS_COEFFICIENTS`].
pub fn cos_sin_coefficients() -> [(&'static str, f32); 8] {
    let [s3, s5, s7, s9] = ROTATION_SIN_COEFFICIENTS;
    let [c2, c4, c6, c8] = ROTATION_COS_COEFFICIENTS;
    [
        ("SIN_C3", s3),
        ("SIN_C5", s5),
        ("SIN_C7", s7),
        ("SIN_C9", s9),
        ("COS_C2", c2),
        ("COS_C4", c4),
        ("COS_C6", c6),
        ("COS_C8", c8),
    ]
}

/// A WGSL scalar or vector type that a uniform struct field can have.
#[derive(Clone, Copy)]
enum FieldType {
    F32,
    U32,
    Vec2U32,
    Vec4F32,
    /// `array<vec4<f32>, 4>`: four rows of a matrix.
    Rows4,
}

impl FieldType {
    fn wgsl(self) -> &'static str {
        match self {
            FieldType::F32 => "f32",
            FieldType::U32 => "u32",
            FieldType::Vec2U32 => "vec2<u32>",
            FieldType::Vec4F32 => "vec4<f32>",
            FieldType::Rows4 => "array<vec4<f32>, 4>",
        }
    }

    /// (size, alignment) under WGSL's layout rules.
    fn layout(self) -> (usize, usize) {
        match self {
            FieldType::F32 | FieldType::U32 => (4, 4),
            FieldType::Vec2U32 => (8, 8),
            FieldType::Vec4F32 => (16, 16),
            FieldType::Rows4 => (64, 16),
        }
    }
}

/// The fields of [`SaoUniforms`] in declaration order, with their Rust offsets (the Rust
/// `_pad: [u32; 2]` as two `u32`s). The WGSL struct is written from this table, and [`check_layouts`] proves that WGSL's layout rules
/// place every field at the offset `#[repr(C)]` gives it.
fn uniform_fields() -> [(&'static str, FieldType, usize); 26] {
    use FieldType::*;
    macro_rules! field {
        ($name:ident, $ty:expr) => {
            (stringify!($name), $ty, offset_of!(SaoUniforms, $name))
        };
    }
    [
        field!(proj_info, Vec4F32),
        field!(clip_info, Vec4F32),
        field!(size, Vec2U32),
        field!(guard_band, U32),
        field!(flags, U32),
        field!(proj_scale, F32),
        field!(radius, F32),
        field!(radius_sq, F32),
        field!(inv_radius_sq, F32),
        field!(bias, F32),
        field!(obscurance_scale, F32),
        field!(key_far_z, F32),
        field!(samples, U32),
        field!(falloff, U32),
        field!(blur_radius, U32),
        field!(blur_stride, U32),
        field!(depth_format, U32),
        field!(blur_edge_per_key, F32),
        field!(estimator, U32),
        field!(arms, U32),
        field!(horizon_fade_add, F32),
        field!(horizon_neg_fade_mul, F32),
        field!(frame_turns, U32),
        ("_pad0", U32, offset_of!(SaoUniforms, _pad)),
        ("_pad1", U32, offset_of!(SaoUniforms, _pad) + 4),
        // Sentinel: the struct's end, checked against its size.
        ("", F32, size_of::<SaoUniforms>()),
    ]
}

/// The fields of [`TemporalUniforms`], as [`uniform_fields`] lists [`SaoUniforms`]'s. The
/// Rust `_pad: [u32; 3]` becomes three `u32`s (a uniform array needs 16-byte elements).
fn temporal_fields() -> [(&'static str, FieldType, usize); 9] {
    use FieldType::*;
    let pad = offset_of!(TemporalUniforms, _pad);
    [
        ("reprojection", Rows4, offset_of!(TemporalUniforms, reprojection)),
        ("size", Vec2U32, offset_of!(TemporalUniforms, size)),
        ("floor", F32, offset_of!(TemporalUniforms, floor)),
        (
            "depth_tolerance",
            F32,
            offset_of!(TemporalUniforms, depth_tolerance),
        ),
        ("flags", U32, offset_of!(TemporalUniforms, flags)),
        ("_pad0", U32, pad),
        ("_pad1", U32, pad + 4),
        ("_pad2", U32, pad + 8),
        ("", F32, size_of::<TemporalUniforms>()),
    ]
}

/// The fields of [`ConditionUniforms`], as [`uniform_fields`] lists [`SaoUniforms`]'s.
fn condition_fields() -> [(&'static str, FieldType, usize); 5] {
    use FieldType::*;
    [
        ("kind", U32, offset_of!(ConditionUniforms, kind)),
        ("step", F32, offset_of!(ConditionUniforms, step)),
        (
            "disparity_scale",
            F32,
            offset_of!(ConditionUniforms, disparity_scale),
        ),
        ("_pad0", U32, offset_of!(ConditionUniforms, _pad)),
        ("", F32, size_of::<ConditionUniforms>()),
    ]
}

/// Checks one struct's table against WGSL's layout rules (`align` is the struct's alignment).
fn check_fields(
    fields: &[(&'static str, FieldType, usize)],
    align: usize,
) -> Result<(), (&'static str, usize, usize)> {
    let mut offset = 0usize;
    for &(name, ty, rust) in fields {
        let (size, field_align) = ty.layout();
        offset = offset.div_ceil(field_align) * field_align;
        if name.is_empty() {
            offset = offset.div_ceil(align) * align;
        }
        if offset != rust {
            return Err((if name.is_empty() { "<size>" } else { name }, offset, rust));
        }
        offset += size;
    }
    Ok(())
}

fn spiral_tap_fields() -> [(&'static str, FieldType, usize); 4] {
    [
        ("x", FieldType::F32, offset_of!(SpiralTap, x)),
        ("y", FieldType::F32, offset_of!(SpiralTap, y)),
        ("alpha", FieldType::F32, offset_of!(SpiralTap, alpha)),
        ("_pad", FieldType::F32, offset_of!(SpiralTap, _pad)),
    ]
}

/// Checks that WGSL's struct layout rules reproduce the `#[repr(C)]` offsets of
/// [`SaoUniforms`], [`TemporalUniforms`] and [`SpiralTap`], so the blocks can be uploaded verbatim.
///
/// Returns the first field whose offsets differ (a bug in this crate or a changed core
/// struct), as `(field, wgsl_offset, rust_offset)`.
pub fn check_layouts() -> Result<(), (&'static str, usize, usize)> {
    // Each struct's size rounds up to its alignment (16, from the vec4 fields).
    check_fields(&uniform_fields(), 16)?;
    check_fields(&temporal_fields(), 16)?;
    check_fields(&condition_fields(), 4)?;
    let mut offset = 0;
    for (name, ty, rust) in spiral_tap_fields() {
        if offset != rust {
            return Err((name, offset, rust));
        }
        offset += ty.layout().0;
    }
    if offset != size_of::<SpiralTap>() || offset != 16 {
        return Err(("<SpiralTap size>", offset, size_of::<SpiralTap>()));
    }
    Ok(())
}

/// A WGSL hexadecimal f32 literal holding exactly `x` (finite values only).
pub fn wgsl_f32(x: f32) -> String {
    assert!(x.is_finite(), "only finite constants go into WGSL, got {x}");
    if x == 0.0 {
        return if x.is_sign_negative() {
            "-0.0f".into()
        } else {
            "0.0f".into()
        };
    }
    let bits = x.to_bits();
    let sign = if bits >> 31 != 0 { "-" } else { "" };
    let exponent = ((bits >> 23) & 0xff) as i32;
    let mantissa = bits & 0x7f_ffff;
    if exponent == 0 {
        // Subnormal: 0.m × 2^-126.
        return format!("{sign}0x0.{:06x}p-126f", mantissa << 1);
    }
    format!("{sign}0x1.{:06x}p{}f", mantissa << 1, exponent - 127)
}

/// The WGSL source prepended to every pass, generated from `sao`'s Rust definitions.
pub fn wgsl_prelude() -> String {
    let mut s = String::new();
    let mut line = |text: String| {
        s.push_str(&text);
        s.push('\n');
    };
    line("// generated — edit sao::constants (and sao::SaoUniforms, sao::temporal::TemporalUniforms,".into());
    line("// sao::quantisation::ConditionUniforms, sao::obscurance::SpiralTap);".into());
    line("// written by sao_wgpu::prelude::wgsl_prelude(). Do not edit by hand.".into());
    line(format!("const MAX_MIP_LEVEL: u32 = {MAX_MIP_LEVEL}u;"));
    line(format!("const LOG_MAX_OFFSET: i32 = {LOG_MAX_OFFSET}i;"));
    line(format!(
        "const BACKGROUND_Z: f32 = {}; // {BACKGROUND_Z:e}",
        wgsl_f32(BACKGROUND_Z)
    ));
    line(format!(
        "const MAX_DISK_RADIUS: f32 = {}; // {MAX_DISK_RADIUS:e} px",
        wgsl_f32(MAX_DISK_RADIUS)
    ));
    line(format!(
        "const EPSILON: f32 = {}; // {EPSILON}",
        wgsl_f32(EPSILON)
    ));
    for (name, value) in [
        ("FALLOFF_A_SCALE", FALLOFF_A_SCALE),
        ("FALLOFF_C_SCALE", FALLOFF_C_SCALE),
        ("FALLOFF_D_SCALE", FALLOFF_D_SCALE),
    ] {
        line(format!("const {name}: f32 = {}; // {value}", wgsl_f32(value)));
    }
    line(format!(
        "const QUAD_FILTER_MAX_DZ: f32 = {}; // {QUAD_FILTER_MAX_DZ}",
        wgsl_f32(QUAD_FILTER_MAX_DZ)
    ));
    line(format!("const HASH_MULTIPLIER: u32 = {HASH_MULTIPLIER:#x}u;"));
    line(format!(
        "const TURN_TO_RADIANS: f32 = {}; // 2π / 2^32",
        wgsl_f32(TURN_TO_RADIANS)
    ));
    for (name, value) in cos_sin_coefficients() {
        line(format!("const {name}: f32 = {}; // {value:e}", wgsl_f32(value)));
    }
    line(format!("const MAX_SAMPLES: u32 = {MAX_SAMPLES}u;"));
    line(format!("const MAX_BLUR_RADIUS: u32 = {MAX_BLUR_RADIUS}u;"));
    let gauss: Vec<String> = BLUR_GAUSSIAN.iter().map(|&g| wgsl_f32(g)).collect();
    line(format!(
        "const BLUR_GAUSSIAN = array<f32, {}>({}); // {BLUR_GAUSSIAN:?}",
        BLUR_GAUSSIAN.len(),
        gauss.join(", ")
    ));
    line(format!(
        "const BLUR_WEIGHT_FLOOR: f32 = {}; // {BLUR_WEIGHT_FLOOR}",
        wgsl_f32(BLUR_WEIGHT_FLOOR)
    ));
    line(format!(
        "const BLUR_EDGE_SCALE: f32 = {}; // {BLUR_EDGE_SCALE}",
        wgsl_f32(BLUR_EDGE_SCALE)
    ));
    line(format!(
        "const BLUR_WEIGHT_EPSILON: f32 = {}; // {BLUR_WEIGHT_EPSILON}",
        wgsl_f32(BLUR_WEIGHT_EPSILON)
    ));
    line(format!("const KEY_MAX: u32 = {KEY_MAX}u;"));
    line(format!("const WORKGROUP_SIZE: u32 = {WORKGROUP_SIZE}u;"));
    line(format!("const FLAG_QUAD_FILTER: u32 = {FLAG_QUAD_FILTER}u;"));
    line(format!("const FLAG_USE_MIP: u32 = {FLAG_USE_MIP}u;"));
    line(format!("const FLAG_ORTHOGRAPHIC: u32 = {FLAG_ORTHOGRAPHIC}u;"));
    for (name, format) in [
        ("WINDOW", DepthFormat::Window),
        ("LINEAR", DepthFormat::Linear),
        ("DISTANCE", DepthFormat::Distance),
    ] {
        line(format!("const DEPTH_{name}: u32 = {}u;", format.index()));
    }
    for (name, falloff) in ["A", "B", "C", "D"].iter().zip(Falloff::ALL) {
        line(format!("const FALLOFF_{name}: u32 = {}u;", falloff.index()));
    }
    line(format!("const HORIZON_KERNEL: u32 = {HORIZON_KERNEL}u;"));
    line(format!("const MAX_SLICES: u32 = {MAX_SLICES}u;"));
    line(format!(
        "const PI: f32 = {}; // π",
        wgsl_f32(std::f32::consts::PI)
    ));
    for (i, value) in ACOS_COEFFICIENTS.iter().enumerate() {
        line(format!(
            "const ACOS_A{i}: f32 = {}; // {value:e}",
            wgsl_f32(*value)
        ));
    }
    line(format!(
        "const TEMPORAL_MAX_FRAMES: u32 = {TEMPORAL_MAX_FRAMES}u;"
    ));
    line(format!(
        "const TEMPORAL_FLAG_HISTORY: u32 = {TEMPORAL_FLAG_HISTORY}u;"
    ));
    line(format!(
        "const TEMPORAL_FLAG_MOTION: u32 = {TEMPORAL_FLAG_MOTION}u;"
    ));
    line(format!(
        "const TEMPORAL_FLAG_STILL: u32 = {TEMPORAL_FLAG_STILL}u;"
    ));
    line(format!(
        "const MIN_HISTORY_WEIGHT: f32 = {}; // {MIN_HISTORY_WEIGHT}",
        wgsl_f32(MIN_HISTORY_WEIGHT)
    ));
    line(format!("const CONDITION_RADIUS: i32 = {CONDITION_RADIUS}i;"));
    line(format!("const RAMP_REACH: i32 = {RAMP_REACH}i;"));
    line(format!("const RAMP_SEGMENT: i32 = {RAMP_SEGMENT}i;"));
    line(format!(
        "const CONDITION_RANGE: f32 = {}; // {CONDITION_RANGE}",
        wgsl_f32(CONDITION_RANGE)
    ));
    line(format!("const CONDITION_LINEAR: u32 = {CONDITION_KIND_LINEAR}u;"));
    line(format!(
        "const CONDITION_DISPARITY: u32 = {CONDITION_KIND_DISPARITY}u;"
    ));
    for (name, fields) in [
        ("SaoUniforms", &uniform_fields()[..]),
        ("TemporalUniforms", &temporal_fields()[..]),
        ("ConditionUniforms", &condition_fields()[..]),
    ] {
        line(format!("struct {name} {{"));
        for &(field, ty, offset) in fields {
            if !field.is_empty() {
                line(format!("    {field}: {}, // offset {offset}", ty.wgsl()));
            }
        }
        line("}".into());
    }
    line("struct SpiralTap {".into());
    for (name, ty, _) in spiral_tap_fields() {
        line(format!("    {name}: {},", ty.wgsl()));
    }
    line("}".into());
    s
}

/// `wgsl_prelude()` followed by a pass's own source.
pub(crate) fn with_prelude(source: &str) -> String {
    let mut s = wgsl_prelude();
    s.push_str(include_str!("passes/pack.wgsl"));
    s.push_str(source);
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layouts_match_repr_c() {
        assert_eq!(check_layouts(), Ok(()));
    }

    #[test]
    fn hex_literals_are_exact() {
        assert_eq!(wgsl_f32(1.0), "0x1.000000p0f");
        assert_eq!(wgsl_f32(-1.0e6), "-0x1.e84800p19f");
        assert_eq!(wgsl_f32(0.5), "0x1.000000p-1f");
        assert_eq!(wgsl_f32(0.0), "0.0f");
        // Parse back by hand: mantissa and exponent reproduce the bits.
        for x in [0.01f32, 0.153170, 2000.0, 1e-4, f32::MIN_POSITIVE / 4.0, -3.5e-7] {
            let text = wgsl_f32(x);
            let neg = text.starts_with('-');
            let body = text.trim_start_matches('-').trim_end_matches('f');
            let (lead, rest) = body.split_at(4); // "0x1." or "0x0."
            let (frac, exp) = rest.split_once('p').unwrap();
            let m = u64::from_str_radix(frac, 16).unwrap() as f64 / (1u64 << 24) as f64;
            let v = (if lead == "0x1." { 1.0 } else { 0.0 } + m) * 2f64.powi(exp.parse().unwrap());
            assert_eq!(if neg { -v } else { v } as f32, x, "{text}");
        }
    }

    // The rotation's WGSL (hash and cos/sin, with this prelude in front) runs on the GPU
    // against the CPU in passes::obscurance::tests.

    #[test]
    fn prelude_is_marked_generated_and_declares_the_structs() {
        let p = wgsl_prelude();
        assert!(p.starts_with("// generated — edit sao::constants"));
        assert!(p.contains("struct SaoUniforms {"));
        assert!(p.contains("    depth_format: u32, // offset 92"));
        assert!(p.contains("    _pad1: u32, // offset 124"));
        assert!(
            !p.contains("sharpness") && !p.contains("spiral_turns: u32"),
            "unread fields"
        );
        assert!(p.contains("const HASH_MULTIPLIER: u32 = 0x976fc894u;"));
    }
}
