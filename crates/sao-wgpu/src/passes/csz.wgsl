// Pass 1, camera-space z (DESIGN.md §3.1; sao::csz). A fragment pass over a full-screen
// triangle, one invocation per pixel, into level 0 of the z pyramid (an R32Float target):
// a pure streaming pass, one load and one write per pixel, so no workgroup memory for a
// compute pass to share, and a render-target write is what GPUs compress and what every
// adapter has.
//
// Bindings (@group(0)), in the order csz.rs lists them:
//   0  u         SaoUniforms                     uniform
//   1  depth_in  texture_depth_2d | texture_2d<f32>, declared with load_depth() by csz.rs
// Output: location 0, camera-space z (level 0 of the z pyramid).
//
// Values the CPU reference rejects as errors (window depth outside [0, 1], negative or
// infinite linear depth) are written as background here; GpuSao validates on the CPU first.

@group(0) @binding(0) var<uniform> u: SaoUniforms;

fn is_finite(x: f32) -> bool {
    // Bit test rather than comparisons: drivers may assume comparisons never see NaN.
    return (bitcast<u32>(x) & 0x7f800000u) != 0x7f800000u;
}

fn camera_z(value: f32, p: vec2<u32>) -> f32 {
    var z: f32;
    if u.depth_format == DEPTH_WINDOW {
        if !is_finite(value) || !(value >= 0.0 && value <= 1.0) || value == u.clip_info.w {
            return BACKGROUND_Z;
        }
        if (u.flags & FLAG_ORTHOGRAPHIC) != 0u {
            z = value * u.clip_info.y + u.clip_info.z;
        } else {
            z = u.clip_info.x / (value * u.clip_info.y + u.clip_info.z);
        }
    } else {
        if !is_finite(value) || !(value > 0.0) {
            // NaN and 0 mean "no measurement"; negative and infinite are errors on the CPU.
            return BACKGROUND_Z;
        }
        if u.depth_format == DEPTH_DISTANCE && (u.flags & FLAG_ORTHOGRAPHIC) == 0u {
            // z = −t / √(1 + a² + b²), (a, b) the ray's slope at the pixel centre.
            let a = (f32(p.x) + 0.5) * u.proj_info.x + u.proj_info.z;
            let b = (f32(p.y) + 0.5) * u.proj_info.y + u.proj_info.w;
            z = -value / sqrt(1.0 + a * a + b * b);
        } else {
            z = -value;
        }
    }
    if !is_finite(z) || z >= 0.0 || z <= BACKGROUND_Z {
        return BACKGROUND_Z;
    }
    return z;
}

@fragment
fn csz(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    let p = vec2<u32>(frag.xy);
    return vec4<f32>(camera_z(load_depth(vec2<i32>(p)), p), 0.0, 0.0, 1.0);
}
