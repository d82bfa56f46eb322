// The composing pass (sao_view::shade): the fragment stage of a fullscreen triangle
// (fullscreen.wgsl) that reads the pre-pass's depth and normals and SaoPass's visibility, and
// writes the view in the selected mode.

struct Shade {
    // ViewMode::index.
    mode: u32,
    // 1 for an orthographic projection.
    orthographic: u32,
    // Linear depth (metres) that the depth mode shows as mid grey.
    depth_scale: f32,
    _pad: f32,
    // Clip constants (c0, c1, c2) of sao::Projection::clip_constants, and the clear depth.
    clip: vec4<f32>,
    // Unit direction toward the sun, world space.
    sun: vec4<f32>,
}

@group(0) @binding(0) var<uniform> shade: Shade;
@group(0) @binding(1) var depth: texture_depth_2d;
@group(0) @binding(2) var normals: texture_2d<f32>;
@group(0) @binding(3) var visibility: texture_2d<f32>;
@group(0) @binding(4) var raw: texture_2d<f32>;

fn to_srgb(c: vec3<f32>) -> vec3<f32> {
    let lo = c * 12.92;
    let hi = 1.055 * pow(c, vec3<f32>(1.0 / 2.4)) - 0.055;
    return select(hi, lo, c <= vec3<f32>(0.0031308));
}

@fragment
fn fs(@builtin(position) p: vec4<f32>) -> @location(0) vec4<f32> {
    let q = vec2<i32>(p.xy);
    let d = textureLoad(depth, q, 0);
    let n = textureLoad(normals, q, 0);
    let background = n.w == 0.0;
    switch shade.mode {
        // Visibility and raw visibility: the byte SaoPass wrote, as grey.
        case 1u: {
            let v = textureLoad(visibility, q, 0).r;
            return vec4<f32>(v, v, v, 1.0);
        }
        case 2u: {
            // With half resolution the raw visibility is half size: scale the pixel down.
            let raw_size = vec2<i32>(textureDimensions(raw));
            let r = min(q * raw_size / vec2<i32>(textureDimensions(depth)), raw_size - 1);
            let v = textureLoad(raw, r, 0).r;
            return vec4<f32>(v, v, v, 1.0);
        }
        // Depth: linear −z as z_scale / (z_scale + (−z)), white at the eye; background black.
        case 3u: {
            if background {
                return vec4<f32>(0.0, 0.0, 0.0, 1.0);
            }
            var z = d * shade.clip.y + shade.clip.z;
            if shade.orthographic == 0u {
                z = shade.clip.x / z;
            }
            let g = shade.depth_scale / (shade.depth_scale - z);
            return vec4<f32>(g, g, g, 1.0);
        }
        // Normals: world n·½ + ½.
        case 4u: {
            if background {
                return vec4<f32>(0.0, 0.0, 0.0, 1.0);
            }
            return vec4<f32>(n.xyz * 0.5 + 0.5, 1.0);
        }
        // Shaded: sky ambient × visibility plus a sun, on a grey albedo.
        default: {
            let sky = vec3<f32>(0.55, 0.66, 0.85);
            if background {
                return vec4<f32>(to_srgb(sky), 1.0);
            }
            let v = textureLoad(visibility, q, 0).r;
            let albedo = vec3<f32>(0.7);
            let sun = max(dot(normalize(n.xyz), shade.sun.xyz), 0.0);
            // No shadow map: the sun too is dimmed by the visibility, so contacts read.
            let c = albedo * (sky * 0.75 * v + vec3<f32>(1.0, 0.93, 0.8) * 0.4 * sun * (0.2 + 0.8 * v));
            return vec4<f32>(to_srgb(min(c, vec3<f32>(1.0))), 1.0);
        }
    }
}
