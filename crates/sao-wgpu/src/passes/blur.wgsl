// Passes 4 and 5, the separable bilateral blur (DESIGN.md §3.4; sao::blur, followed
// operation for operation).
//
// Bindings (@group(0)), in the order blur.rs lists them:
//   0  u        SaoUniforms                       uniform
//   1  src      texture_2d<f32>                   RGBA8 AO + key: R = visibility, G/B = key
//
// Both passes are fragment passes over a full-screen triangle (fullscreen.wgsl), one
// invocation per pixel: blur_h into the RGBA8 AO + key intermediate, blur_v into an R8Unorm
// target (the output, or the intermediate that the upsample or the temporal pass reads;
// r8unorm is not a storage format in core WebGPU, but it is always a render target). With no
// workgroup memory to share a per-pixel pass gains nothing from compute, and a render
// target write is what GPUs compress and what every adapter has. Each pixel reads
// 2·blur_radius + 1 taps along one row or column, which the texture cache serves: staging a
// row segment and its apron in workgroup memory was slower on lavapipe (the barrier) and
// saves a real GPU little at radius 4, stride 2.
// The blur radius is an override constant (one pipeline per radius, blur.rs), not the
// uniform: with a known trip count the compiler unrolls the tap loop, so the Gaussian
// weights become constants instead of a private array indexed per tap (which GPU compilers
// put in scratch memory and lavapipe lowers to a chain of selects), and the clamps and
// offsets fold. On lavapipe this halved both passes (docs/PERFORMANCE.md). The reference
// shader's R is a compile-time constant too.
// A blur radius of 0 copies its input; background and guard-band pixels (key = KEY_MAX) pass
// through; taps outside the image clamp to its edge; the key travels with the value.

override BLUR_RADIUS: u32 = 4u;

@group(0) @binding(0) var<uniform> u: SaoUniforms;
@group(0) @binding(1) var src: texture_2d<f32>;

// (visibility byte, 16-bit key) of the AO + key texel at p as exact f32 integers: the bytes
// the texel holds (sao::key), read without a round trip through integers, since every tap
// uses them as floats.
fn load_texel(p: vec2<i32>) -> vec2<f32> {
    return decode(textureLoad(src, p, 0));
}

fn decode(t: vec4<f32>) -> vec2<f32> {
    return vec2<f32>(round(t.x * 255.0), round(t.y * 255.0) * 256.0 + round(t.z * 255.0));
}

// The blurred visibility of pixel p along `axis` ((1, 0) or (0, 1)), before rounding, in the
// core's arrangement of DESIGN's sums (sao::pixel::blur::blur_pixel): the edge test on the integer
// keys, `blur_edge_per_key·|K_r − K|`, and the 8-bit values summed as integers with one
// division: Σ w·v / ((Σ w + BLUR_WEIGHT_EPSILON)·255). `c` is p's decoded texel.
fn blur_pixel(p: vec2<i32>, axis: vec2<i32>, c: vec2<f32>) -> f32 {
    if c.y == f32(KEY_MAX) || BLUR_RADIUS == 0u {
        // sao::key::unpack_visibility.
        return c.x / 255.0;
    }
    let key_c = c.y;
    let edge = u.blur_edge_per_key;
    let radius = i32(BLUR_RADIUS);
    let stride = i32(u.blur_stride);
    let last = vec2<i32>(u.size) - 1;
    var gauss = BLUR_GAUSSIAN;
    var sum = 0.0;
    var total = 0.0;
    for (var r = -radius; r <= radius; r++) {
        let tap = load_texel(clamp(p + axis * (r * stride), vec2<i32>(0), last));
        // Fused as the CPU's: 1 − edge·|ΔK| and the weighted sum.
        // The centre weighs g[0] alone (sao::pixel::blur::tap_weight), the others 0.3 + g[|r|].
        let g = select(BLUR_WEIGHT_FLOOR + gauss[abs(r)], gauss[0], r == 0);
        let weight = g * max(fma(-edge, abs(tap.y - key_c), 1.0), 0.0);
        sum = fma(weight, tap.x, sum);
        total += weight;
    }
    return sum / ((total + BLUR_WEIGHT_EPSILON) * 255.0);
}

@fragment
fn blur_h(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    let p = vec2<i32>(frag.xy);
    let t = textureLoad(src, p, 0);
    let v = pack_visibility(blur_pixel(p, vec2<i32>(1, 0), decode(t)));
    // The key's two bytes pass through as loaded: the unorm store gives the same bytes back.
    return vec4<f32>(f32(v) / 255.0, t.y, t.z, 1.0);
}

@fragment
fn blur_v(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    let p = vec2<i32>(frag.xy);
    let v = pack_visibility(blur_pixel(p, vec2<i32>(0, 1), load_texel(p)));
    return vec4<f32>(f32(v) / 255.0, 0.0, 0.0, 1.0);
}
