// The conditioning of quantised depth before pass 1 (issue 19; sao::quantisation, whose
// scalar reference this follows operation for operation: ramp_pixel, Steps::risers,
// tread_values, combine; fit_pixel, LineFits, within_step). First the treads turned into
// ramps: two compute dispatches, `condition_ramp_columns` into the column estimates, then
// `condition_ramp_rows`, which combines each row estimate with the column's into the ramps'
// result. An invocation walks RAMP_SEGMENT pixels of a line (the first run's start found
// by walking back, the last run's end by walking on, each at most RAMP_REACH, all a pixel's
// estimate can depend on) and writes each run's pixels when the run ends. Then two fragment
// passes over a full-screen triangle, one invocation per pixel, each into an R32Float
// target: `condition_rows` fits a line along the row to the neighbours within
// CONDITION_RADIUS that continue the surface (fit below); then `condition_columns` fits one
// along the column to that result and keeps it within half a step of the measurement. CSZ
// reads the second target in place of the input.
//
// Bindings (@group(0)), in the order condition.rs lists them; each entry point uses its own:
//   0  c             ConditionUniforms   uniform (the step; every entry point)
//   1  src           texture_2d<f32>     the ramps: the linear depth or distance as given
//                                        (R32Float); the fits: what they fit, the ramps'
//                                        result for the rows, the row fit's for the columns
//   2  measurements  texture_2d<f32>     the depth as given (condition_columns)
//   3  column_out    texture_storage_2d  the column estimates, NaN for none
//                                        (condition_ramp_columns)
//   4  column_in     texture_2d<f32>     the same (condition_ramp_rows)
//   5  ramped        texture_storage_2d  the ramps' result (condition_ramp_rows)
//
// A pixel that is no measurement (0, NaN, ±∞, negative) passes through as it is, and no
// neighbour that is one joins a fit. Finiteness and sign are bit tests: drivers may assume
// that comparisons never see NaN.

@group(0) @binding(0) var<uniform> c: ConditionUniforms;
@group(0) @binding(1) var src: texture_2d<f32>;
@group(0) @binding(2) var measurements: texture_2d<f32>;
@group(0) @binding(3) var column_out: texture_storage_2d<r32float, write>;
@group(0) @binding(4) var column_in: texture_2d<f32>;
@group(0) @binding(5) var ramped: texture_storage_2d<r32float, write>;

// A depth that is a measurement: positive and finite (sao::quantisation::measured).
fn measured(z: f32) -> bool {
    let bits = bitcast<u32>(z);
    return (bits & 0x7f800000u) != 0x7f800000u && bitcast<i32>(bits) > 0;
}

// The size of one step in depth at depth z (sao::quantisation::uncertainties).
fn uncertainty(z: f32) -> f32 {
    if c.kind == CONDITION_DISPARITY {
        return z * z * c.disparity_scale;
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

// The end of a run: whether it is a riser, and its midpoint (sao::quantisation::ramps).
struct Riser {
    ok: bool,
    z: f32,
}

// The riser between a run of value `run` and the pixel `v` beside it (Steps::risers): both
// measurements (the CPU's sweeps never use one beside an unmeasured run), within
// CONDITION_RANGE steps at their midpoint.
fn riser(run: f32, v: f32) -> Riser {
    let mid = 0.5 * (run + v);
    let ok = measured(run) && measured(v) && abs(v - run) <= uncertainty(mid) * CONDITION_RANGE;
    return Riser(ok, mid);
}

// A tread's estimate at the pixel `kl` from its left end and `kr` from its right
// (tread_values): the line between the two risers where they go opposite ways, within
// RAMP_REACH.
fn tread(run: f32, left: Riser, kl: i32, right: Riser, kr: i32) -> Riser {
    let slope = (left.z < run && right.z > run) || (left.z > run && right.z < run);
    let near = kl <= RAMP_REACH && kr <= RAMP_REACH;
    let inverse_length = 1.0 / f32(kl + kr - 1);
    let value = left.z + (right.z - left.z) * ((f32(kl) - 0.5) * inverse_length);
    return Riser(left.ok && right.ok && slope && near && measured(run), value);
}

// What stands for no estimate in the column estimates.
fn no_estimate() -> f32 {
    return bitcast<f32>(0x7fc00000u);
}

// One pixel's result from the ramps (combine): the mean of the row's and the column's
// estimates, the one there is, or the measurement.
fn combined(z: f32, row: Riser, column: f32) -> f32 {
    let has_column = measured(column);
    let a = select(column, row.z, row.ok);
    let b = select(row.z, column, has_column);
    return select(z, 0.5 * (a + b), row.ok || has_column);
}

// A pixel's estimate along the line from its run's ends: the run's value, its left end
// (the riser and where it is: the first pixel that differs), its right end, and the pixel.
// Distances are capped at RAMP_REACH + 1, as the CPU's sweeps cap them.
fn estimate_at(run: f32, left: Riser, before: i32, right: Riser, after: i32, x: i32) -> Riser {
    let kl = min(x - before, RAMP_REACH + 1);
    let kr = min(after - x, RAMP_REACH + 1);
    return tread(run, left, kl, right, kr);
}

// The pixels [first, end) of a line of n that invocation `id` walks (line id.x, segment
// id.y). The two entry points differ only in what they write, so each spells out the walk
// around the functions below.
struct Segment {
    first: i32,
    end: i32,
}

fn segment(id: vec3<u32>, n: i32) -> Segment {
    let first = i32(id.y) * RAMP_SEGMENT;
    return Segment(first, min(first + RAMP_SEGMENT, n));
}

// The walk's state: the current run's value, the pixel before its start (so that distances
// are differences), and its left end.
struct Walk {
    run: f32,
    before: i32,
    left: Riser,
}

// The run that holds the segment's first pixel: walked back at most RAMP_REACH + 1 pixels
// (farther, no estimate can depend on where it starts).
fn walk_start(origin: vec2<i32>, axis: vec2<i32>, first: i32) -> Walk {
    let run = textureLoad(src, origin + axis * first, 0).x;
    var j = first - 1;
    var left = Riser(false, 0.0);
    loop {
        if j < 0 || first - j > RAMP_REACH + 1 {
            break;
        }
        let v = textureLoad(src, origin + axis * j, 0).x;
        if bitcast<u32>(v) != bitcast<u32>(run) {
            left = riser(run, v);
            break;
        }
        j--;
    }
    return Walk(run, j, left);
}

// The pixel at i of the line as the walk meets it: whether the current run ends before it
// (it differs, or the line ends, or the walk is RAMP_REACH past the segment), its value, and
// the riser between it and the run.
struct Next {
    ends: bool,
    v: f32,
    right: Riser,
}

fn next_pixel(walk: Walk, origin: vec2<i32>, axis: vec2<i32>, i: i32, n: i32, end: i32) -> Next {
    if i >= n || i - end >= RAMP_REACH {
        return Next(true, 0.0, Riser(false, 0.0));
    }
    let v = textureLoad(src, origin + axis * i, 0).x;
    if bitcast<u32>(v) == bitcast<u32>(walk.run) {
        // Inside the run: no riser to find (most pixels, on wide treads).
        return Next(false, v, Riser(false, 0.0));
    }
    return Next(true, v, riser(walk.run, v));
}

// The column estimates: one invocation per column and segment.
@compute @workgroup_size(WORKGROUP_SIZE * WORKGROUP_SIZE)
fn condition_ramp_columns(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = vec2<i32>(textureDimensions(src));
    let origin = vec2<i32>(i32(id.x), 0);
    let axis = vec2<i32>(0, 1);
    let seg = segment(id, size.y);
    if origin.x >= size.x || seg.first >= size.y {
        return;
    }
    var walk = walk_start(origin, axis, seg.first);
    for (var i = seg.first + 1; ; i++) {
        let next = next_pixel(walk, origin, axis, i, size.y, seg.end);
        if next.ends {
            for (var x = max(walk.before + 1, seg.first); x < min(i, seg.end); x++) {
                let e = estimate_at(walk.run, walk.left, walk.before, next.right, i, x);
                textureStore(column_out, origin + axis * x, vec4<f32>(select(no_estimate(), e.z, e.ok), 0.0, 0.0, 1.0));
            }
            if i >= seg.end {
                break;
            }
            // The next run's left end is this one's right (the same midpoint and test).
            walk = Walk(next.v, i - 1, next.right);
        }
    }
}

// The row estimates combined with the columns' into the ramps' result: one invocation per
// row and segment.
@compute @workgroup_size(WORKGROUP_SIZE * WORKGROUP_SIZE)
fn condition_ramp_rows(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = vec2<i32>(textureDimensions(src));
    let origin = vec2<i32>(0, i32(id.x));
    let axis = vec2<i32>(1, 0);
    let seg = segment(id, size.x);
    if origin.y >= size.y || seg.first >= size.x {
        return;
    }
    var walk = walk_start(origin, axis, seg.first);
    for (var i = seg.first + 1; ; i++) {
        let next = next_pixel(walk, origin, axis, i, size.x, seg.end);
        if next.ends {
            for (var x = max(walk.before + 1, seg.first); x < min(i, seg.end); x++) {
                let e = estimate_at(walk.run, walk.left, walk.before, next.right, i, x);
                let p = origin + axis * x;
                let column = textureLoad(column_in, p, 0).x;
                textureStore(ramped, p, vec4<f32>(combined(walk.run, e, column), 0.0, 0.0, 1.0));
            }
            if i >= seg.end {
                break;
            }
            walk = Walk(next.v, i - 1, next.right);
        }
    }
}
