// Half resolution's last pass, the depth-aware bilateral upsample (sao::upsample, followed
// operation for operation: upsample_pixel), as a full-screen triangle (fullscreen.wgsl) into
// a full-size R8Unorm target: the output, or the frame's visibility that the temporal pass
// reads.
//
// Bindings (@group(0)), in the order upsample.rs lists them:
//   0  u                SaoUniforms        uniform, the full-size uniforms
//   1  half_visibility  texture_2d<f32>    R8Unorm, half size: the vertical blur's output
//   2  half_ao_key      texture_2d<f32>    RGBA8, half size: the raw obscurance (G/B = key)
//   3  full_z           texture_2d<f32>    R32Float, full size: camera-space z from CSZ
//
// Full pixel (x, y) reads the four half samples (x/2, y/2) .. (x/2 + 1, y/2 + 1), clamped to
// the half image, each weighted by its bilinear weight (0, ½ or 1 per axis, so exact) times
// the blur's edge test on the 16-bit keys; where all four fail it, the sample with the
// nearest key. Background and the full-size guard band are 1.

@group(0) @binding(0) var<uniform> u: SaoUniforms;
@group(0) @binding(1) var half_visibility: texture_2d<f32>;
@group(0) @binding(2) var half_ao_key: texture_2d<f32>;
@group(0) @binding(3) var full_z: texture_2d<f32>;

fn upsample_pixel(x: u32, y: u32) -> f32 {
    let w = u.size.x;
    let h = u.size.y;
    let g = u.guard_band;
    let z = textureLoad(full_z, vec2<u32>(x, y), 0).x;
    if z <= BACKGROUND_Z || x < g || x >= w - g || y < g || y >= h - g {
        return 1.0;
    }
    let half_size = (u.size + 1u) / 2u;
    let key = f32(pack_key(z, u.key_far_z));
    let i0 = x / 2u;
    let j0 = y / 2u;
    let i1 = min(i0 + 1u, half_size.x - 1u);
    let j1 = min(j0 + 1u, half_size.y - 1u);
    let fx = select(0.0, 0.5, (x & 1u) == 1u);
    let fy = select(0.0, 0.5, (y & 1u) == 1u);
    var taps = array<vec2<u32>, 4>(vec2<u32>(i0, j0), vec2<u32>(i1, j0), vec2<u32>(i0, j1), vec2<u32>(i1, j1));
    var bilinear = array<f32, 4>((1.0 - fx) * (1.0 - fy), fx * (1.0 - fy), (1.0 - fx) * fy, fx * fy);
    var sum = 0.0;
    var total = 0.0;
    var nearest = byte_of(textureLoad(half_visibility, taps[0], 0).x);
    // Above any |ΔK| (≤ 65535): the first tap that is not background is taken.
    var nearest_dk = 65536.0;
    for (var i = 0; i < 4; i++) {
        let t = textureLoad(half_ao_key, taps[i], 0);
        let k = byte_of(t.y) * 256u + byte_of(t.z);
        if k == KEY_MAX {
            continue;
        }
        let v = byte_of(textureLoad(half_visibility, taps[i], 0).x);
        let dk = abs(f32(k) - key);
        if dk < nearest_dk {
            nearest = v;
            nearest_dk = dk;
        }
        // Fused as the CPU's mul_adds: 1 − edge·|ΔK| and the weighted sum.
        let weight = bilinear[i] * max(fma(-u.blur_edge_per_key, dk, 1.0), 0.0);
        sum = fma(weight, f32(v), sum);
        total += weight;
    }
    if total > 0.0 {
        return sum / (total * 255.0);
    }
    return f32(nearest) / 255.0;
}

@fragment
fn upsample(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    let p = vec2<u32>(frag.xy);
    // The byte the CPU stores, written exactly (k/255 round-trips through r8unorm).
    let v = pack_visibility(upsample_pixel(p.x, p.y));
    return vec4<f32>(f32(v) / 255.0, 0.0, 0.0, 1.0);
}
