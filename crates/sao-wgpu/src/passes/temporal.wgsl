// Temporal accumulation, the last pass (sao::temporal, followed operation for operation:
// accumulate_pixel), as a full-screen triangle (fullscreen.wgsl) with two colour targets:
// location 0 the R8Unorm output, location 1 the rg32uint history of the next frame (r8unorm
// is not a core storage format; both are render targets).
//
// Bindings, in the order temporal.rs lists them:
//   @group(0)
//   0  u                   SaoUniforms        uniform, the full-size uniforms
//   1  t                   TemporalUniforms   uniform, the reprojection rows and the blend
//   2  full_z              texture_2d<f32>    R32Float, full size: this frame's camera-space z
//   3  current_visibility  texture_2d<f32>    R8Unorm, full size: this frame's visibility
//   4  history             texture_2d<u32>    rg32uint, full size: the previous history
//   @group(1)
//   0  motion              texture_2d<f32>    RG float, full size: the caller's motion vectors
//                                             in pixels (a 1×1 dummy, never read, without)
//
// A history texel (sao::HistoryTexel) is (visibility·65535 rounded | frames << 16, z bits).
// The arithmetic is plain f32, as the CPU's (no fma here): dot products left to right.

// A still camera (TEMPORAL_FLAG_STILL) has its own pipeline (temporal.rs): the branch it
// takes is known when the pipeline is built, so the reprojection's code, registers and its
// loop over four taps are not in the still camera's shader (a uniform branch still costs a
// GPU the worst path's registers; llvmpipe paid for the whole reprojection, docs/PERFORMANCE.md).
override STILL: bool = false;

@group(0) @binding(0) var<uniform> u: SaoUniforms;
@group(0) @binding(1) var<uniform> t: TemporalUniforms;
@group(0) @binding(2) var full_z: texture_2d<f32>;
@group(0) @binding(3) var current_visibility: texture_2d<f32>;
@group(0) @binding(4) var history: texture_2d<u32>;
@group(1) @binding(0) var motion: texture_2d<f32>;


// SaoUniforms::position: the view-space point of screen point (sx, sy) at camera-space z.
fn position(sx: f32, sy: f32, z: f32) -> vec3<f32> {
    let x = sx * u.proj_info.x + u.proj_info.z;
    let y = sy * u.proj_info.y + u.proj_info.w;
    if (u.flags & FLAG_ORTHOGRAPHIC) != 0u {
        return vec3<f32>(x, y, z);
    }
    return vec3<f32>(z * x, z * y, z);
}

// r · (c, 1), left to right as sao::temporal's dot.
fn dot_row(r: vec4<f32>, c: vec3<f32>) -> f32 {
    return r.x * c.x + r.y * c.y + r.z * c.z + r.w;
}

// HistoryTexel::new.
fn history_texel(visibility: f32, frames: u32, z: f32) -> vec4<u32> {
    let v = u32(round_half_up(clamp(visibility, 0.0, 1.0) * 65535.0));
    return vec4<u32>(v | (min(frames, TEMPORAL_MAX_FRAMES) << 16u), bitcast<u32>(z), 0u, 0u);
}

struct Accumulated {
    @location(0) visibility: vec4<f32>,
    @location(1) history: vec4<u32>,
}

fn accumulated(v: f32, texel: vec4<u32>) -> Accumulated {
    // The byte the CPU stores, written exactly (k/255 round-trips through r8unorm).
    return Accumulated(vec4<f32>(f32(pack_visibility(v)) / 255.0, 0.0, 0.0, 1.0), texel);
}

@fragment
fn temporal(@builtin(position) frag: vec4<f32>) -> Accumulated {
    let p = vec2<i32>(frag.xy);
    let z = textureLoad(full_z, p, 0).x;
    let current = f32(byte_of(textureLoad(current_visibility, p, 0).x)) / 255.0;
    if z <= BACKGROUND_Z {
        return accumulated(current, history_texel(current, 0u, z));
    }
    let size = vec2<i32>(t.size);
    let sx = f32(p.x) + 0.5;
    let sy = f32(p.y) + 0.5;
    let c = position(sx, sy, z);
    let expected_z = dot_row(t.reprojection[3], c);
    var sum = 0.0;
    var total = 0.0;
    var frames = TEMPORAL_MAX_FRAMES;
    if STILL {
        // A still camera: the pixel's own texel, weight 1, against its own z.
        let texel = textureLoad(history, p, 0);
        let texel_frames = texel.x >> 16u;
        let rejected = texel_frames == 0u || abs(bitcast<f32>(texel.y) - z) > t.depth_tolerance * abs(z);
        if !rejected {
            sum = f32(texel.x & 0xffffu);
            total = 1.0;
            frames = texel_frames;
        }
    } else if (t.flags & TEMPORAL_FLAG_HISTORY) != 0u {
        let clip_w = dot_row(t.reprojection[2], c);
        var px: f32;
        var py: f32;
        if (t.flags & TEMPORAL_FLAG_MOTION) != 0u {
            let m = textureLoad(motion, p, 0).xy;
            px = sx - m.x;
            py = sy - m.y;
        } else {
            px = dot_row(t.reprojection[0], c) / clip_w;
            py = dot_row(t.reprojection[1], c) / clip_w;
        }
        let on_screen = clip_w > 0.0 && px >= 0.0 && px <= f32(size.x) && py >= 0.0 && py <= f32(size.y);
        if on_screen {
            // px, py ≥ 0, so fx, fy ≥ −½ and their floor is −1 or the truncation.
            let fx = px - 0.5;
            let fy = py - 0.5;
            let x0 = select(i32(fx), -1, fx < 0.0);
            let y0 = select(i32(fy), -1, fy < 0.0);
            let ax = fx - f32(x0);
            let ay = fy - f32(y0);
            let limit = t.depth_tolerance * abs(expected_z);
            var offsets = array<vec2<i32>, 4>(vec2<i32>(0, 0), vec2<i32>(1, 0), vec2<i32>(0, 1), vec2<i32>(1, 1));
            var weights = array<f32, 4>((1.0 - ax) * (1.0 - ay), ax * (1.0 - ay), (1.0 - ax) * ay, ax * ay);
            for (var i = 0; i < 4; i++) {
                let q = vec2<i32>(x0, y0) + offsets[i];
                let weight = weights[i];
                if weight <= 0.0 || q.x < 0 || q.y < 0 || q.x >= size.x || q.y >= size.y {
                    continue;
                }
                let texel = textureLoad(history, q, 0);
                let texel_frames = texel.x >> 16u;
                if texel_frames == 0u || abs(bitcast<f32>(texel.y) - expected_z) > limit {
                    continue;
                }
                sum += weight * f32(texel.x & 0xffffu); // in 16-bit steps, as sao::temporal
                total += weight;
                frames = min(frames, texel_frames);
            }
        }
    }
    var previous = current;
    var kept = 0u;
    if total >= MIN_HISTORY_WEIGHT {
        previous = sum / (total * 65535.0);
        kept = frames;
    }
    let n = min(kept + 1u, TEMPORAL_MAX_FRAMES);
    let alpha = max(1.0 / f32(n), t.floor);
    // Σ w·v / (Σ w·65535) can round a ulp over 1: keep it a visibility, as the CPU does.
    let v = min(previous + (current - previous) * alpha, 1.0);
    return accumulated(v, history_texel(v, n, z));
}
