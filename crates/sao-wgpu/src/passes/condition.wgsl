// The conditioning of quantised depth before pass 1 (issue 19; sao::quantisation, whose
// scalar reference this follows operation for operation: fit_pixel, LineFits, within_step).
// Two fragment passes over a full-screen triangle, one invocation per pixel, each into an
// R32Float target: `condition_rows` fits a line along the row to the neighbours within
// CONDITION_RADIUS whose depth is within CONDITION_RANGE steps of the pixel's; then
// `condition_columns` fits one along the column to that result and keeps it within half a
// step of the measurement. CSZ reads the second target in place of the input.
//
// Bindings (@group(0)), in the order condition.rs lists them:
//   0  c             ConditionUniforms   uniform (the step)
//   1  src           texture_2d<f32>     what the pass fits: the linear depth or distance as
//                                        given (R32Float) for the rows, the row pass's result
//                                        for the columns
//   2  measurements  texture_2d<f32>     the depth as given (condition_columns only)
//
// A pixel that is no measurement (0, NaN, ±∞, negative) passes through as it is, and no
// neighbour that is one joins a fit. Finiteness and sign are bit tests: drivers may assume
// that comparisons never see NaN.

@group(0) @binding(0) var<uniform> c: ConditionUniforms;
@group(0) @binding(1) var src: texture_2d<f32>;
@group(0) @binding(2) var measurements: texture_2d<f32>;

// A depth that is a measurement: positive and finite (sao::quantisation::measured).
fn measured(z: f32) -> bool {
    let bits = bitcast<u32>(z);
    return (bits & 0x7f800000u) != 0x7f800000u && bitcast<i32>(bits) > 0;
}

// The size of one step in depth at depth z (sao::quantisation::uncertainties).
fn uncertainty(z: f32) -> f32 {
    if c.kind == CONDITION_DISPARITY {
        return z * z * c.step / c.focal_baseline;
    }
    return c.step;
}

// The line fitted along `axis` to the neighbours of pixel p in `src`, at p:
// sao::quantisation::fit_pixel, its sums in its order (offsets −R … −1, 1 … R).
fn fit(p: vec2<i32>, axis: vec2<i32>) -> f32 {
    let size = vec2<i32>(textureDimensions(src));
    let centre = textureLoad(src, p, 0).x;
    let limit = uncertainty(centre) * CONDITION_RANGE;
    // The centre's own sums (LineFits::new): 1, and exactly 0 for the rest.
    var n = 1.0;
    var sd = 0.0;
    var sdd = 0.0;
    var sv = 0.0;
    var svd = 0.0;
    for (var i = -CONDITION_RADIUS; i <= CONDITION_RADIUS; i++) {
        let q = p + axis * i;
        if i == 0 || any(q < vec2<i32>(0)) || any(q >= size) {
            continue;
        }
        let v = textureLoad(src, q, 0).x;
        let d = f32(i);
        let dv = v - centre;
        // LineFits::add: kept if measured and within the limit, branch-free.
        let keep = measured(v) && abs(dv) <= limit;
        let k = select(0.0, 1.0, keep);
        let kept = select(0.0, dv, keep);
        n += k;
        sd += k * d;
        sdd += k * (d * d);
        sv += kept;
        svd += kept * d;
    }
    // LineFits::values: the line where the kept neighbours span one, else their mean.
    let det = n * sdd - sd * sd;
    let line = (sv * sdd - sd * svd) / det;
    let mean = sv / n;
    let at_centre = select(mean, line, det > 0.5);
    return select(centre, centre + at_centre, measured(centre));
}

@fragment
fn condition_rows(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    return vec4<f32>(fit(vec2<i32>(frag.xy), vec2<i32>(1, 0)), 0.0, 0.0, 1.0);
}

@fragment
fn condition_columns(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    let p = vec2<i32>(frag.xy);
    let v = fit(p, vec2<i32>(0, 1));
    // sao::quantisation::within_step: within half a step of the measurement z.
    let z = textureLoad(measurements, p, 0).x;
    let half = 0.5 * uncertainty(z);
    let clamped = min(max(v, z - half), z + half);
    return vec4<f32>(select(v, clamped, measured(z)), 0.0, 0.0, 1.0);
}
