// Pass 3, raw obscurance (DESIGN.md §3.3; sao::obscurance, whose scalar reference this
// follows operation for operation: same f32 formulas in the same order).
//
// Bindings (@group(0)), in the order obscurance.rs lists them:
//   0  u          SaoUniforms                         uniform
//   1  taps       array<SpiralTap, MAX_SAMPLES>       uniform (the first u.samples are used)
//   2  z_pyramid  texture_2d<f32>                     all levels of the z pyramid
// Output: location 0, the rgba8unorm target: R = visibility, G/B = key hi/lo bytes.
//
// A fragment pass over a full-screen triangle, one invocation per pixel, as the reference
// shader. The normal and the quad filter need the 2×2 quad's values (quads start at even x
// and y), and a fragment quad is exactly that quad: the fine derivatives dpdxFine/dpdyFine
// are C(x|1) − C(x&!1) and C(y|1) − C(y&!1), the differences the CPU reference takes, and
// every GPU computes them with a quad shuffle and no memory. One pixel per invocation (not a
// quad per invocation) keeps four times the threads in flight to hide the taps' latency,
// with a quarter of the registers each, and no per-pixel arrays; the render target write
// replaces a storage-texture store. No shared memory: the spiral's taps land up to hundreds
// of pixels away, and the z pyramid exists precisely to keep those fetches cache-local, so
// the texture cache serves them better than any tile we could stage.
//
// The falloff kernel is an override constant (one pipeline per kernel), so the tap loop
// carries no kernel switch; FALLOFF = HORIZON_KERNEL is the accurate preset's horizon
// estimator (sao::pixel::horizon, followed operation for operation below).

override FALLOFF: u32 = FALLOFF_B;

@group(0) @binding(0) var<uniform> u: SaoUniforms;
@group(0) @binding(1) var<uniform> taps: array<SpiralTap, MAX_SAMPLES>;
@group(0) @binding(2) var z_pyramid: texture_2d<f32>;

// Size of pyramid level m: max(1, size >> m) per axis, as sao::pyramid sizes its levels.
fn level_size(m: u32) -> vec2<i32> {
    return max(vec2<i32>(1), vec2<i32>(u.size >> vec2<u32>(m)));
}

// A z read from the pyramid and the level-0 pixel it came from.
struct Tap {
    z: f32,
    source: vec2<i32>,
}

// z at texel p of pyramid level m, the coordinates clamped to that level, and the level-0
// pixel that texel copies (sao::pyramid::ZPyramid::fetch and source_pixel): the rotated-grid
// offsets and edge clamps of the minify pass followed down the levels. A pyramid texture
// with fewer than MAX_MIP_LEVEL + 1 mips (images under 32 px on their long side) ends in a
// 1×1 level, which every higher level of the CPU pyramid equals, texel and source alike.
fn fetch_tap(m: u32, p: vec2<i32>, last_level: u32) -> Tap {
    let level = min(m, last_level);
    var s = clamp(p, vec2<i32>(0), level_size(level) - 1);
    let z = textureLoad(z_pyramid, s, level).x;
    // Level l + 1's texel q copies level l's 2q + (q.y & 1, q.x & 1), whose parities are q's
    // swapped, so the offsets alternate: from level m down, the source is
    // (s << m) + (b·kb + a·ka, a·kb + b·ka) with (a, b) = s's parities, kb = 0b…10101 and
    // ka = 0b…01010 (m bits; sao::pixel::pyramid::SOURCE_OFFSETS). No edge clamp binds where
    // (s + 1) << m fits the image, i.e. everywhere but a level's last column or row; there
    // the levels are followed one at a time. The closed form replaces up to MAX_MIP_LEVEL
    // dependent steps per tap with a handful of independent operations.
    var l = i32(level) - 1;
    if all((s + 1) << vec2<u32>(level) <= vec2<i32>(u.size)) {
        let kb = i32((0xaaaaaaaau >> (31u - level)) >> 1u);
        let ka = i32((0x55555555u >> (31u - level)) >> 1u);
        let a = s.x & 1;
        let b = s.y & 1;
        s = (s << vec2<u32>(level)) + vec2<i32>(b * kb + a * ka, a * kb + b * ka);
        l = -1;
    }
    for (; l >= 0; l--) {
        let size = level_size(u32(l));
        s = min(2 * s + vec2<i32>(s.y & 1, s.x & 1), size - 1);
    }
    return Tap(z, s);
}

// z of level-0 pixel p, clamped to the image.
fn fetch_z0(p: vec2<i32>) -> f32 {
    return textureLoad(z_pyramid, clamp(p, vec2<i32>(0), vec2<i32>(u.size) - 1), 0).x;
}

// View-space position of screen point s at camera-space z, a pixel's C (SaoUniforms::position,
// unfused: the normal comes from its derivatives).
fn position(sx: f32, sy: f32, z: f32) -> vec3<f32> {
    let x = sx * u.proj_info.x + u.proj_info.z;
    let y = sy * u.proj_info.y + u.proj_info.w;
    if (u.flags & FLAG_ORTHOGRAPHIC) != 0u {
        return vec3<f32>(x, y, z);
    }
    return vec3<f32>(z * x, z * y, z);
}

// v = Q − C for the tap at screen point s and z, in fused multiply-adds
// (SaoUniforms::tap_vector). Vulkan does not promise that `fma` fuses (lavapipe's does
// not), so only continuous terms use it: a GPU that rounds them apart stays within a step.
fn tap_vector(sx: f32, sy: f32, z: f32, c: vec3<f32>) -> vec3<f32> {
    let a = vec2<f32>(fma(sx, u.proj_info.x, u.proj_info.z), fma(sy, u.proj_info.y, u.proj_info.w));
    var scale = z;
    if (u.flags & FLAG_ORTHOGRAPHIC) != 0u {
        scale = 1.0;
    }
    return vec3<f32>(fma(a.x, scale, -c.x), fma(a.y, scale, -c.y), z - c.z);
}

fn dot3(a: vec3<f32>, b: vec3<f32>) -> f32 {
    // Left to right, as the CPU's dot; the builtin may reorder.
    return a.x * b.x + a.y * b.y + a.z * b.z;
}

// normalize(cross(dy, dx)), facing the camera (obscurance::normal_from_derivatives).
fn normal_from_derivatives(dy: vec3<f32>, dx: vec3<f32>) -> vec3<f32> {
    let c = vec3<f32>(
        dy.y * dx.z - dy.z * dx.y,
        dy.z * dx.x - dy.x * dx.z,
        dy.x * dx.y - dy.y * dx.x,
    );
    let len = sqrt(dot3(c, c));
    if len > 0.0 {
        return vec3<f32>(c.x / len, c.y / len, c.z / len);
    }
    return vec3<f32>(0.0, 0.0, 1.0);
}

// clamp(⌊log2(ssR)⌋ − LOG_MAX_OFFSET, 0, MAX_MIP_LEVEL) with ⌊log2⌋ the float's exponent,
// exactly as sao::pixel::obscurance::mip_level (0 below one pixel).
fn mip_level(ss_r: f32) -> u32 {
    let exponent = i32((bitcast<u32>(ss_r) >> 23u) & 0xffu) - 127;
    return u32(clamp(exponent - LOG_MAX_OFFSET, 0i, i32(MAX_MIP_LEVEL)));
}

// The per-pixel rotation φ as a 32-bit fraction of a turn: the HPG12 hash (3x) XOR (y + x·y),
// wrapping, times HASH_MULTIPLIER, so φ = 2π·(h·HASH_MULTIPLIER mod 2³²)/2³² = 10·h mod 2π
// (sao::obscurance::rotation_angle; DESIGN.md §3.3).
fn rotation_turns(x: u32, y: u32) -> u32 {
    return ((3u * x) ^ (y + x * y)) * HASH_MULTIPLIER;
}

// (cos φ, sin φ) of an angle given as a 32-bit fraction of a turn: the core's branch-free
// polynomial (sao::pixel::obscurance::cos_sin_turns), not the GPU's sin/cos, so both sides run
// the same operations (bit-identical on lavapipe; the rotation test allows 3e-7, for GPUs
// that fuse or round otherwise). Quadrant from the top bits, offset in [−π/4, π/4), degree-8/9 Taylor terms
// with sao::constants::ROTATION_{SIN,COS}_COEFFICIENTS from the prelude.
fn cos_sin_turns(turns: u32) -> vec2<f32> {
    let shifted = turns + (1u << 29u);
    let quadrant = shifted >> 30u;
    let offset = i32(shifted & 0x3fffffffu) - (1i << 29u);
    let a = f32(offset) * TURN_TO_RADIANS;
    let a2 = a * a;
    let s = a * (1.0 + a2 * (SIN_C3 + a2 * (SIN_C5 + a2 * (SIN_C7 + a2 * SIN_C9))));
    let c = 1.0 + a2 * (COS_C2 + a2 * (COS_C4 + a2 * (COS_C6 + a2 * COS_C8)));
    switch quadrant {
        case 0u: { return vec2<f32>(c, s); }
        case 1u: { return vec2<f32>(-s, c); }
        case 2u: { return vec2<f32>(-c, -s); }
        default: { return vec2<f32>(s, -c); }
    }
}

// The falloff kernel with vv = v·v and vn_b = v·n − β as two factors whose product is the
// term, fused into the sum (sao::pixel::obscurance::falloff_kernel).
fn falloff(vv: f32, vn_b: f32) -> vec2<f32> {
    switch FALLOFF {
        case FALLOFF_A: {
            let inside = select(0.0, 1.0, vv < u.radius_sq);
            return vec2<f32>(inside * max(vn_b / (EPSILON + vv), 0.0) * u.radius_sq, FALLOFF_A_SCALE);
        }
        case FALLOFF_B: {
            let f = max(u.radius_sq - vv, 0.0);
            return vec2<f32>(f * f * f, max(vn_b / (EPSILON + vv), 0.0));
        }
        case FALLOFF_C: {
            return vec2<f32>(FALLOFF_C_SCALE * max(1.0 - vv * u.inv_radius_sq, 0.0), max(vn_b, 0.0));
        }
        default: {
            let inside = select(0.0, 1.0, vv < u.radius_sq);
            return vec2<f32>(FALLOFF_D_SCALE * inside, max(vn_b, 0.0));
        }
    }
}

// A tap's pixel offset trunc(ssR·unit), toward zero, bounded to ±2²⁴ so that adding it to a
// pixel coordinate cannot overflow (sao::pixel::obscurance::tap_offset).
fn tap_offset(offset: f32) -> i32 {
    return i32(clamp(offset, -MAX_DISK_RADIUS, MAX_DISK_RADIUS));
}

// acos(x) to within 7e-5 rad: Abramowitz and Stegun 4.4.45 (sao::pixel::horizon::acos_poly).
fn acos_poly(x: f32) -> f32 {
    let ax = abs(x);
    let p = fma(ax, fma(ax, fma(ax, ACOS_A3, ACOS_A2), ACOS_A1), ACOS_A0);
    let r = sqrt(max(1.0 - ax, 0.0)) * p;
    return select(r, PI - r, x < 0.0);
}

// A slice's frame: |projected normal|, cos γ, sin γ (sao::pixel::horizon::slice_frame).
struct SliceFrame {
    len: f32,
    inv_len_sq: f32,
    cos: f32,
    sin: f32,
}

fn slice_frame(n: vec3<f32>, view: vec3<f32>, dir: vec2<f32>) -> SliceFrame {
    var sign = -1.0;
    if (u.flags & FLAG_ORTHOGRAPHIC) != 0u {
        sign = 1.0;
    }
    let d = vec2<f32>(dir.x * u.proj_info.x * sign, dir.y * u.proj_info.y * sign);
    let ax = d.y * view.z;
    let ay = -(d.x * view.z);
    let az = d.x * view.y - d.y * view.x;
    let aa = fma(ax, ax, fma(ay, ay, az * az));
    let k = fma(n.x, ax, fma(n.y, ay, n.z * az)) / aa;
    let p = vec3<f32>(n.x - ax * k, n.y - ay * k, n.z - az * k);
    let len_sq = fma(p.x, p.x, fma(p.y, p.y, p.z * p.z));
    let len = sqrt(len_sq);
    let inv_len_sq = 1.0 / len_sq;
    let inv_len = len * inv_len_sq;
    let pv = fma(p.x, view.x, fma(p.y, view.y, p.z * view.z));
    var cos_g = 1.0;
    if len > 0.0 {
        cos_g = min(max(pv * inv_len, 0.0), 1.0);
    }
    let dv = fma(d.x, view.x, d.y * view.y);
    let side = fma(d.x, p.x, d.y * p.y) - dv * pv;
    let s = sqrt(max(1.0 - cos_g * cos_g, 0.0));
    return SliceFrame(len, inv_len_sq, cos_g, select(s, -s, side < 0.0));
}

// One side's arc (cos γ + 2h·sin γ − cos(2h − γ))/4 (sao::pixel::horizon::arc).
fn arc(f: SliceFrame, h: f32, cos_2h_g: f32) -> f32 {
    return (fma(2.0 * h, f.sin, f.cos) - cos_2h_g) * 0.25;
}

// A slice's (visible, open) integrals (sao::pixel::horizon::slice_integrals).
fn slice_integrals(f: SliceFrame, first: f32, second: f32) -> vec2<f32> {
    // From q = s²: cos 2A = 2q − 1, sin 2A = 2√(q(1 − q)), A = ½·acos(2q − 1).
    let q1 = min(first * f.inv_len_sq, 1.0);
    let q0 = min(second * f.inv_len_sq, 1.0);
    let c1 = fma(q1, 2.0, -1.0);
    let c0 = fma(q0, 2.0, -1.0);
    let a1 = 0.5 * acos_poly(c1);
    let a0 = 0.5 * acos_poly(c0);
    var gamma = acos_poly(f.cos);
    if f.sin < 0.0 {
        gamma = -gamma;
    }
    let t1 = 2.0 * sqrt(max(q1 * (1.0 - q1), 0.0));
    let t0 = 2.0 * sqrt(max(q0 * (1.0 - q0), 0.0));
    let cos_first = fma(f.cos, c1, -(f.sin * t1));
    let cos_second = fma(f.cos, c0, f.sin * t0);
    let visible = f.len * (arc(f, gamma - a0, cos_second) + arc(f, gamma + a1, cos_first));
    let open = f.len * fma(gamma, f.sin, f.cos);
    return vec2<f32>(visible, open);
}

// What every tap of pixel (x, y) needs: the pixel, its position and normal, its disk radius,
// the rotation scaled by it, and the pyramid's last level.
struct TapFrame {
    x: i32,
    y: i32,
    c: vec3<f32>,
    n: vec3<f32>,
    disk: f32,
    disk_cs: vec2<f32>,
    last_level: u32,
}

// (v·v, v·n − β) of tap i (the loop body of sao::pixel::obscurance::pixel_visibility).
fn tap_dots(f: TapFrame, i: u32) -> vec2<f32> {
    let t = taps[i];
    let px = f.x + tap_offset(t.x * f.disk_cs.x - t.y * f.disk_cs.y);
    let py = f.y + tap_offset(t.y * f.disk_cs.x + t.x * f.disk_cs.y);
    let ss_r = t.alpha * f.disk;
    var m = 0u;
    if (u.flags & FLAG_USE_MIP) != 0u {
        m = mip_level(ss_r);
    }
    let tap = fetch_tap(m, vec2<i32>(px >> m, py >> m), f.last_level);
    // Q is rebuilt at the centre of the level-0 pixel whose z was read, so every tap is
    // a real surface point (DESIGN §3.3's rule, where the reference shader differs;
    // sao::obscurance explains why).
    let v = tap_vector(f32(tap.source.x) + 0.5, f32(tap.source.y) + 0.5, tap.z, f.c);
    // sao::pixel::obscurance::tap_dots: fused chains from z inwards.
    let vv = fma(v.x, v.x, fma(v.y, v.y, v.z * v.z));
    let vn_b = fma(v.x, f.n.x, fma(v.y, f.n.y, fma(v.z, f.n.z, -u.bias)));
    return vec2<f32>(vv, vn_b);
}

// The highest squared horizon sine of arm a: horizon_candidate and raise over its taps
// a, a + arms, … (the maximum does not depend on the order, so an arm at a time keeps
// everything in registers). A NaN candidate (v = 0) leaves the horizon.
fn arm_horizon(f: TapFrame, a: u32) -> f32 {
    var highest = 0.0;
    for (var i = a; i < u.samples; i += u.arms) {
        let d = tap_dots(f, i);
        let w = min(max(fma(d.x, u.horizon_neg_fade_mul, u.horizon_fade_add), 0.0), 1.0);
        let candidate = (w * w) * ((d.y * abs(d.y)) / d.x);
        if candidate > highest {
            highest = candidate;
        }
    }
    return highest;
}

// The horizon estimator's visibility (sao::pixel::horizon::pixel_visibility), a slice at a
// time: its frame, its two arms' horizons, its integrals.
fn horizon_visibility(f: TapFrame, rotation: vec2<f32>) -> f32 {
    var view = vec3<f32>(0.0, 0.0, 1.0);
    if (u.flags & FLAG_ORTHOGRAPHIC) == 0u {
        let inv = -1.0 / sqrt(fma(f.c.x, f.c.x, fma(f.c.y, f.c.y, f.c.z * f.c.z)));
        view = vec3<f32>(f.c.x * inv, f.c.y * inv, f.c.z * inv);
    }
    let slices = u.arms / 2u;
    var seen = 0.0;
    var open = 0.0;
    for (var j = 0u; j < slices; j++) {
        let t = taps[j];
        let dx = t.x / t.alpha;
        let dy = t.y / t.alpha;
        let d = vec2<f32>(dx * rotation.x - dy * rotation.y, dy * rotation.x + dx * rotation.y);
        let frame = slice_frame(f.n, view, d);
        let o = slice_integrals(frame, arm_horizon(f, j), arm_horizon(f, j + slices));
        seen += o.x;
        open += o.y;
    }
    var ratio = 1.0;
    if open > 0.0 {
        ratio = seen / open;
    }
    return min(max(fma(1.0 - ratio, -u.obscurance_scale, 1.0), 0.0), 1.0);
}

// Unfiltered visibility of pixel (x, y) with position c and normal n (pixel_visibility).
fn pixel_visibility(x: i32, y: i32, c: vec3<f32>, n: vec3<f32>, last_level: u32) -> f32 {
    // ssDiskRadius, at most MAX_DISK_RADIUS (SaoUniforms::disk_radius).
    var disk: f32;
    if (u.flags & FLAG_ORTHOGRAPHIC) != 0u {
        disk = u.proj_scale * u.radius;
    } else {
        disk = -u.proj_scale * u.radius / c.z;
    }
    disk = min(disk, MAX_DISK_RADIUS);
    // The rotation (the hash's plus this frame's turn) scaled by the disk once per pixel;
    // unfused, as the CPU.
    let rotation = cos_sin_turns(rotation_turns(u32(x), u32(y)) + u.frame_turns);
    let f = TapFrame(x, y, c, n, disk, disk * rotation, last_level);
    if FALLOFF == HORIZON_KERNEL {
        return horizon_visibility(f, rotation);
    }
    var sum = 0.0;
    for (var i = 0u; i < u.samples; i++) {
        let d = tap_dots(f, i);
        let k = falloff(d.x, d.y);
        sum = fma(k.x, k.y, sum);
    }
    return max(1.0 - sum * u.obscurance_scale, 0.0);
}

// The rgba8unorm texel of a visibility byte and a 16-bit key: each channel holds an exact
// k/255, so the unorm conversion keeps the byte exactly.
fn texel(visibility: u32, key: u32) -> vec4<f32> {
    return vec4<f32>(f32(visibility), f32(key >> 8u), f32(key & 255u), 255.0) / 255.0;
}

fn in_interior(p: vec2<i32>) -> bool {
    let g = i32(u.guard_band);
    let size = vec2<i32>(u.size);
    return p.x >= g && p.y >= g && p.x < size.x - g && p.y < size.y - g;
}

// The position of pixel p's centre at its (clamped) z: what the quad partner at p holds.
fn pixel_position(p: vec2<i32>) -> vec3<f32> {
    return position(f32(p.x) + 0.5, f32(p.y) + 0.5, fetch_z0(p));
}

// No early return before the derivatives: they need every pixel of the quad (WGSL's
// uniformity rule), so the branches below only select.
@fragment
fn obscurance(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    let w = i32(u.size.x);
    let h = i32(u.size.y);
    let pixel = vec2<i32>(frag.xy);
    let quad = pixel & vec2<i32>(~1);
    // The CPU computes a whole quad when any of its pixels inside the image is interior:
    // guard-band pixels of such a quad feed the quad filter.
    var any_interior = false;
    for (var i = 0; i < 4; i++) {
        let q = quad + vec2<i32>(i & 1, i >> 1u);
        if q.x < w && q.y < h && in_interior(q) {
            any_interior = true;
        }
    }
    // Positions of the pixel centres; z reads clamp, positions do not.
    let c = pixel_position(pixel);
    var dx = dpdxFine(c); // C(x|1, y) − C(x&!1, y)
    var dy = dpdyFine(c); // C(x, y|1) − C(x, y&!1)
    // A partner past the image's right or bottom edge (odd sizes) is rebuilt here, as the
    // CPU does, rather than trusting a helper invocation outside the target: its z read
    // clamps to this very pixel, so it needs no fetch.
    let partner = pixel | vec2<i32>(1);
    if partner.x >= w {
        dx = position(f32(partner.x) + 0.5, f32(pixel.y) + 0.5, c.z) - c;
    }
    if partner.y >= h {
        dy = position(f32(pixel.x) + 0.5, f32(partner.y) + 0.5, c.z) - c;
    }
    let inside = pixel.x < w && pixel.y < h;
    var a = 1.0;
    if any_interior && inside && c.z > BACKGROUND_Z {
        let last_level = textureNumLevels(z_pyramid) - 1u;
        let n = normal_from_derivatives(dy, dx);
        a = pixel_visibility(pixel.x, pixel.y, c, n, last_level);
    }
    if (u.flags & FLAG_QUAD_FILTER) != 0u {
        // A −= dA·((x & 1) − ½) per pair whose |dz| < QUAD_FILTER_MAX_DZ and whose partner
        // lies inside the image; horizontal pairs first, then vertical on those results.
        let da_x = dpdxFine(a);
        if partner.x < w && abs(dx.z) < QUAD_FILTER_MAX_DZ {
            a -= da_x * select(-0.5, 0.5, (pixel.x & 1) != 0);
        }
        let da_y = dpdyFine(a);
        if partner.y < h && abs(dy.z) < QUAD_FILTER_MAX_DZ {
            a -= da_y * select(-0.5, 0.5, (pixel.y & 1) != 0);
        }
    }
    if !in_interior(pixel) || c.z <= BACKGROUND_Z {
        // Guard band and background: unoccluded, background key, so the blur never draws
        // from them.
        return texel(255u, KEY_MAX);
    }
    return texel(pack_visibility(a), pack_key(c.z, u.key_far_z));
}
