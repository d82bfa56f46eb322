// The conditioning of quantised depth before pass 1 (issue 19; sao::quantisation, whose
// scalar reference this follows operation for operation: fit_pixel, LineFits, within_step).
// Two fragment passes over a full-screen triangle, one invocation per pixel, each into an
// R32Float target: `condition_rows` fits a line along the row to the neighbours within
// CONDITION_RADIUS that continue the surface (fit below); then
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

// A nearest neighbour's difference where there is none: f32::MAX where the CPU has +∞ (WGSL
// has no infinite literal); no difference of two measurements reaches it.
const NO_NEIGHBOUR: f32 = 0x1.fffffep+127f;

// |v − centre| of the neighbour at offset d along `axis`, or +∞ where it is off the image or
// no measurement (the nearest neighbours' differences give the slack).
fn nearest(p: vec2<i32>, axis: vec2<i32>, d: i32, centre: f32, size: vec2<i32>) -> f32 {
    let q = p + axis * d;
    if any(q < vec2<i32>(0)) || any(q >= size) {
        return NO_NEIGHBOUR;
    }
    let v = textureLoad(src, q, 0).x;
    return select(NO_NEIGHBOUR, abs(v - centre), measured(v));
}

// The line fitted along `axis` to the neighbours of pixel p in `src`, at p
// (sao::quantisation::fit_lanes, its sums in its order): each side walked outward, left
// then right, until a neighbour that is no measurement, off the image, or farther than the
// slack from the last one kept.
fn fit(p: vec2<i32>, axis: vec2<i32>) -> f32 {
    let size = vec2<i32>(textureDimensions(src));
    let centre = textureLoad(src, p, 0).x;
    let limit = uncertainty(centre) * CONDITION_RANGE;
    let g = min(nearest(p, axis, -1, centre, size), nearest(p, axis, 1, centre, size));
    let slack = limit + select(0.0, g, g < NO_NEIGHBOUR);
    // The centre's own sums (LineFits::new): 1, and exactly 0 for the rest.
    var n = 1.0;
    var sd = 0.0;
    var sdd = 0.0;
    var sv = 0.0;
    var svd = 0.0;
    for (var side = -1; side <= 1; side += 2) {
        var alive = true;
        var prev = centre;
        for (var k = 1; k <= CONDITION_RADIUS; k++) {
            let q = p + axis * (side * k);
            if any(q < vec2<i32>(0)) || any(q >= size) {
                break;
            }
            let v = textureLoad(src, q, 0).x;
            let d = f32(side * k);
            // LineFits::add_chained, branch-free.
            let keep = alive && measured(v) && abs(v - prev) <= slack;
            alive = keep;
            prev = select(prev, v, keep);
            let k_f = select(0.0, 1.0, keep);
            let kept = select(0.0, v - centre, keep);
            n += k_f;
            sd += k_f * d;
            sdd += k_f * (d * d);
            sv += kept;
            svd += kept * d;
        }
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
