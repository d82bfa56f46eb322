// The depth pre-pass (sao_view::raster): the scene into Depth32Float, and beside it the
// world-space normal of each pixel's surface turned toward the eye (alpha 1 where there is
// geometry, 0 for background).

struct Camera {
    view_proj: mat4x4<f32>,
    // The eye in world space (w unused).
    eye: vec4<f32>,
}

@group(0) @binding(0) var<uniform> camera: Camera;

struct Varyings {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
}

@vertex
fn vs(@location(0) position: vec3<f32>, @location(1) normal: vec3<f32>) -> Varyings {
    return Varyings(camera.view_proj * vec4<f32>(position, 1.0), position, normal);
}

@fragment
fn fs(v: Varyings) -> @location(0) vec4<f32> {
    var n = v.normal;
    if dot(n, camera.eye.xyz - v.world) < 0.0 {
        n = -n;
    }
    return vec4<f32>(n, 1.0);
}
