// The vertex stage of every fullscreen pass (sao_view::shade::fullscreen_pipeline): one
// triangle that covers the target; fragment stages read their inputs with textureLoad.
@vertex
fn vs(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    return vec4<f32>(vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u)) * 2.0 - 1.0, 0.0, 1.0);
}
