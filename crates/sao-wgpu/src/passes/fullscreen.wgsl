
// The vertex stage of every fragment pass (blur V, upsample, temporal), appended to its
// source by passes::fullscreen_shader: one triangle covering the viewport, (-1, -1), (3, -1),
// (-1, 3), so each fragment is one pixel of the target at @builtin(position).xy = (x + ½, y + ½).
@vertex
fn fullscreen(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let xy = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u)) * 2.0 - 1.0;
    return vec4<f32>(xy, 0.0, 1.0);
}
