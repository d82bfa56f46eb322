// Pass 2, one level of the z pyramid by rotated-grid subsampling (DESIGN.md §3.2;
// sao::pyramid). Dispatched once per level 1..=5, one invocation per destination texel. The
// second entry point, half_depth, is half resolution's point subsample of the full-size z
// into the half-size level 0 (the same bindings).
//
// Bindings (@group(0)), in the order minify.rs lists them:
//   0  src  texture_2d<f32>                  level i (a single-mip view); half_depth: full z
//   1  dst  texture_storage_2d<r32float>     level i + 1; half_depth: half-size level 0
//
// Workgroup WORKGROUP_SIZE²; a point fetch per texel, so no shared memory. The level sizes
// come from the views themselves (max(1, ⌊size/2⌋), as wgpu sizes mips).

@group(0) @binding(0) var src: texture_2d<f32>;
@group(0) @binding(1) var dst: texture_storage_2d<r32float, write>;

@compute @workgroup_size(WORKGROUP_SIZE, WORKGROUP_SIZE)
fn minify(@builtin(global_invocation_id) gid: vec3<u32>) {
    let p = gid.xy;
    let dst_size = textureDimensions(dst);
    if p.x >= dst_size.x || p.y >= dst_size.y {
        return;
    }
    let src_size = textureDimensions(src);
    let s = min(2u * p + vec2<u32>(p.y & 1u, p.x & 1u), src_size - 1u);
    textureStore(dst, vec2<i32>(p), textureLoad(src, vec2<i32>(s), 0));
}

// Half resolution's level 0 (sao::upsample::half_depth): dst is the ⌈w/2⌉ × ⌈h/2⌉ level 0 of
// the half-size pyramid, src the full-size camera-space z; half pixel p is full pixel 2p (a
// real sample of the surface, never an average across an edge). 2p lies inside src because
// the half size rounds up.
@compute @workgroup_size(WORKGROUP_SIZE, WORKGROUP_SIZE)
fn half_depth(@builtin(global_invocation_id) gid: vec3<u32>) {
    let p = gid.xy;
    let dst_size = textureDimensions(dst);
    if p.x >= dst_size.x || p.y >= dst_size.y {
        return;
    }
    textureStore(dst, vec2<i32>(p), textureLoad(src, vec2<i32>(2u * p), 0));
}
