// The leaves placed on the GPU (`PoseDetail::Gpu`): one invocation per drawn slot writes the slot's `PackedLeaf`
// (leaf_common.wgsl) from the scene's placement table (src/frame/packed.rs documents its rows), as
// `Animation::frame_into` places a leaf on the CPU without its points, plus the plugin's wind drift and fade
// (src/plugin/mod.rs `animate_leaves`). Every step names the Rust function it follows.

#import leafsong::leaf::PackedLeaf

struct Params {
    // Scene time, split in two f32 (hi + lo) as the leaves' starts are.
    time_hi: f32,
    time_lo: f32,
    // Slots to write.
    count: u32,
    // Wind changes (two rows each).
    wind_count: u32,
    // Slots written: the leaves out, then empty slots to the last drawn chunk's end.
    padded: u32,
    // The wind's epoch (its first change uploaded), split as the time is: the changes' times are from it.
    epoch_hi: f32,
    epoch_lo: f32,
    pad: u32,
};

@group(0) @binding(0) var<storage, read> params: Params;
// The table's rows as bits: an index, count or flag is read as the u32 it is (as f32 it would be a subnormal, which
// an implementation may flush), a value through `row`.
@group(0) @binding(1) var<storage, read> table: array<vec4<u32>>;
// The scene leaf shown in each slot, in drawing order.
@group(0) @binding(2) var<storage, read> slots: array<u32>;
// plugin::wind::WindHistory: per change [at, velocity, 0], [displacement before it, 0, 0], the time and the
// displacement from the first change uploaded (`Params::epoch_hi`, `epoch_lo`).
@group(0) @binding(3) var<storage, read> wind: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> out: array<PackedLeaf>;

const LEAF_ROWS: u32 = 3u;
const UNIT_ROWS: u32 = 4u;

// Row i's values.
fn row(i: u32) -> vec4<f32> {
    return bitcast<vec4<f32>>(table[i]);
}

// What placement reads of a plan (its record's four rows).
struct PlanRec {
    duration: f32,
    nominal_duration: f32,
    fps: f32,
    flags: u32,
    units_at: u32,
    units: u32,
    trend_at: u32,
    points: u32,
    warp_at: u32,
    knots: u32,
    example_at: u32,
    frames: u32,
    window: f32,
    leaf_length: f32,
};

fn plan_at(at: u32) -> PlanRec {
    let a = row(at);
    let b = table[at + 1u];
    let c = table[at + 2u];
    let d = row(at + 3u);
    return PlanRec(a.x, a.y, a.z, table[at].w, b.x, b.y, b.z, b.w, c.x, c.y, c.z, c.w, d.x, d.y);
}

// signal::frame_position: the frame before f (clamped to [0, last]) and the share past it.
fn frame_position(f: f32, last: u32) -> vec2<f32> {
    let g = clamp(f, 0.0, f32(last));
    let k = min(u32(g), max(last, 1u) - 1u);
    return vec2<f32>(f32(k), g - f32(k));
}

fn smoothstep01(s: f32) -> f32 {
    let x = clamp(s, 0.0, 1.0);
    return x * x * (3.0 - 2.0 * x);
}

// TimeWarp::nominal.
fn warp_nominal(p: PlanRec, t: f32) -> f32 {
    let first = row(p.warp_at);
    let last = row(p.warp_at + p.knots - 1u);
    if t <= 0.0 {
        return t * first.z;
    }
    if t >= last.x {
        return last.y + (t - last.x) * last.w;
    }
    // The last knot at or before t.
    var lo = 0u;
    var hi = p.knots - 1u;
    while hi - lo > 1u {
        let mid = (lo + hi) / 2u;
        if row(p.warp_at + mid).x <= t {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let k0 = row(p.warp_at + lo);
    let k1 = row(p.warp_at + lo + 1u);
    let h = k1.x - k0.x;
    let a = k0.z;
    let b = k0.w;
    let c = (k1.y - k0.y) / h - 0.5 * (a + b);
    let s = (t - k0.x) / h;
    return k0.y + h * (a * (s - 0.5 * s * s) + 0.5 * b * s * s + c * s * s * (3.0 - 2.0 * s));
}

// UniformPath::at_extended: the trend at arc length s, continued along its end tangents.
fn trend_at(p: PlanRec, s: f32) -> vec2<f32> {
    let n = p.points;
    if n == 0u {
        return vec2<f32>(0.0);
    }
    let first = row(p.trend_at);
    if n < 2u {
        return first.xy;
    }
    let last = row(p.trend_at + n - 1u);
    if s < 0.0 {
        let second = row(p.trend_at + 1u);
        return first.xy + normalize_or_zero(first.xy - second.xy) * (-s);
    }
    if s > last.z {
        let before = row(p.trend_at + n - 2u);
        return last.xy + normalize_or_zero(last.xy - before.xy) * (s - last.z);
    }
    // The segment holding s: the last vertex at or before it.
    var lo = 0u;
    var hi = n - 1u;
    while hi - lo > 1u {
        let mid = (lo + hi) / 2u;
        if row(p.trend_at + mid).z <= s {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let a = row(p.trend_at + lo);
    let b = row(p.trend_at + lo + 1u);
    var share = 0.0;
    if b.z > a.z {
        share = (s - a.z) / (b.z - a.z);
    }
    return mix(a.xy, b.xy, share);
}

fn normalize_or_zero(v: vec2<f32>) -> vec2<f32> {
    let l = length(v);
    if l > 0.0 {
        return v / l;
    }
    return vec2<f32>(0.0);
}

fn mirror(v: vec2<f32>, mirrored: bool) -> vec2<f32> {
    if mirrored {
        return vec2<f32>(-v.x, v.y);
    }
    return v;
}

// Plan::place_cached's T (unscaled) at local time `local`, and the unit's frame position and mirror:
// (T.x, T.y, f, mirrored).
fn place(p: PlanRec, local: f32) -> vec4<f32> {
    // Plan::nominal_clamped.
    let tc = clamp(local, 0.0, p.duration);
    var un = tc;
    if (p.flags & 4u) != 0u {
        un = warp_nominal(p, tc);
    }
    un = clamp(un, 0.0, p.nominal_duration);
    // Plan::unit_holding: the last unit whose nominal start is at or before un.
    var lo = 0u;
    var hi = p.units;
    while hi - lo > 1u {
        let mid = (lo + hi) / 2u;
        if row(p.units_at + UNIT_ROWS * mid).x <= un {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let row_at = p.units_at + UNIT_ROWS * lo;
    let r0 = row(row_at);
    let r1 = row(row_at + 1u);
    let r2 = row(row_at + 2u);
    let r3 = row(row_at + 3u);
    let bits0 = table[row_at];
    let f_lo = f32(bits0.y);
    let f_hi = f32(bits0.z);
    let flags = bits0.w;
    let mirrored = (flags & 1u) != 0u;
    // Plan::frame_in.
    let f = f_lo + clamp((un - r0.x) * p.fps, 0.0, f_hi - f_lo);
    // Plan::arc_in.
    let fc = clamp(f, f_lo, f_hi);
    var covered = fc - f_lo;
    let last = p.frames - 1u;
    if (flags & 2u) != 0u {
        let q = frame_position(fc, last);
        let i = u32(q.x);
        let j = min(i + 1u, last);
        let arc_i = row(p.example_at + 2u * i + 1u).z;
        let arc_j = row(p.example_at + 2u * j + 1u).z;
        covered = arc_i + (arc_j - arc_i) * q.y - r1.z;
    }
    let s = r1.x + covered * r1.y;
    let d = trend_at(p, s);
    let placement = p.flags & 3u;
    var o: vec2<f32>;
    let w = smoothstep01((f - f_lo) * r1.w);
    if placement == 2u {
        // Rigid: UnitLibrary::origin_at less the unit's first origin, mirrored, from the unit's start.
        let lo_i = u32(f_lo);
        let hi_i = u32(f_hi);
        let g = clamp(f, f_lo, f_hi);
        let i = max(min(u32(floor(g)), max(hi_i, 1u) - 1u), lo_i);
        var at = row(p.example_at + 2u * hi_i + 1u).xy;
        if i < hi_i {
            let a = row(p.example_at + 2u * i + 1u).xy;
            let b = row(p.example_at + 2u * (i + 1u) + 1u).xy;
            at = mix(a, b, g - f32(i));
        }
        let start = row(p.example_at + 2u * lo_i + 1u).xy;
        o = r2.zw + mirror(at - start, mirrored);
    } else {
        // UnitLibrary::detail_at, plus the unit's joining shift eased out.
        let q = frame_position(f, last);
        let i = u32(q.x);
        let j = min(i + 1u, last);
        let a = row(p.example_at + 2u * i);
        let b = row(p.example_at + 2u * j);
        var detail: vec2<f32>;
        if placement == 0u {
            detail = mix(a.xy, b.xy, q.y);
            if mirrored {
                detail.y = -detail.y;
            }
        } else {
            detail = mirror(mix(a.zw, b.zw, q.y), mirrored);
        }
        detail += r2.xy * (1.0 - w);
        if placement == 0u {
            // Plan::tangent_at: the chord over the window either side.
            var t = trend_at(p, s + p.window) - trend_at(p, s - p.window);
            let l = length(t);
            if l > 0.0 {
                t = t / l;
            } else {
                t = vec2<f32>(0.0, -1.0);
            }
            o = d + t * detail.x + vec2<f32>(-t.y, t.x) * detail.y;
        } else {
            o = d + detail;
        }
    }
    if (p.flags & 8u) != 0u {
        // Plan::place_cached's intensity: the gain about D, the gust along x, eased across the unit.
        let g = r3.x + (r3.y - r3.x) * w;
        let push = (r3.z + (r3.w - r3.z) * w) * p.leaf_length;
        o = d + g * (o - d) + vec2<f32>(push, 0.0);
    }
    var m = 0.0;
    if mirrored {
        m = 1.0;
    }
    return vec4<f32>(o, f, m);
}

// PostureFit::side_between.
fn side(fit_at: u32, keys: u32, frames: u32, f: f32) -> f32 {
    let last = frames - 1u;
    let q = frame_position(f, last);
    let k = u32(q.x);
    let share = q.y;
    let k1 = min(k + 1u, last);
    var sum = 0.0;
    for (var j = 0u; j < keys; j++) {
        let a = row(fit_at + k * keys + j);
        let b = row(fit_at + k1 * keys + j);
        let w = a.x + (b.x - a.x) * share;
        if share != 0.0 && w > 1e-12 {
            let x = a.x * (1.0 - share);
            let y = b.x * share;
            sum += (x * (x * a.y + y * a.z) + y * y * b.y) / w;
        } else {
            sum += w * a.y;
        }
    }
    return sum;
}

// WindHistory's integral from its first change to t, from the last change at or before t (the changes uploaded
// start at or before every drawn leaf's start).
fn wind_integral(t: f32) -> vec2<f32> {
    let n = params.wind_count;
    if n == 0u || wind[0].x > t {
        return vec2<f32>(0.0);
    }
    var lo = 0u;
    var hi = n;
    while hi - lo > 1u {
        let mid = (lo + hi) / 2u;
        if wind[2u * mid].x <= t {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let c = wind[2u * lo];
    return wind[2u * lo + 1u].xy + c.yz * (t - c.x);
}

@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let slot = id.x;
    if slot >= params.padded {
        return;
    }
    if slot >= params.count {
        out[slot] = PackedLeaf(vec4<f32>(0.0), vec2<f32>(0.0), 0.0, 0u);
        return;
    }
    let index = slots[slot];
    let l0 = row(LEAF_ROWS * index);
    let l1 = row(LEAF_ROWS * index + 1u);
    let l2 = row(LEAF_ROWS * index + 2u);
    let p = plan_at(table[LEAF_ROWS * index].w);
    let scale = l0.z;
    let local = (params.time_hi - l0.x) + (params.time_lo - l0.y);
    let placed = place(p, local);
    let mirrored = placed.w > 0.5;
    var origin = placed.xy * scale;
    // Animation::pose_with: the frame position in the posture fit and the side.
    let fit = table[LEAF_ROWS * index + 1u];
    let frames = fit.w;
    let frame = clamp(placed.z, 0.0, f32(frames - 1u));
    let det = side(fit.y, fit.z, frames, placed.z);
    let flipped = (det < 0.0) != mirrored;
    // Animation::squash: stretched along the velocity over half an example frame either side.
    var squash = mat2x2<f32>(1.0, 0.0, 0.0, 1.0);
    if l2.x > 0.0 {
        let h = l2.z;
        let v = (place(p, local + h).xy - place(p, local - h).xy) / (2.0 * h);
        let speed = length(v);
        if speed > 1e-12 {
            let k = 1.0 + (l2.x - 1.0) * min(speed / l2.y, 1.0);
            let dir = v / speed;
            let n = vec2<f32>(-dir.y, dir.x);
            squash = mat2x2<f32>(dir * (k * dir.x) + n * (n.x / k), dir * (k * dir.y) + n * (n.y / k));
        }
    }
    var sign = 1.0;
    if mirrored {
        sign = -1.0;
    }
    let x_axis = squash[0] * (sign * scale);
    let y_axis = squash[1] * scale;
    // The wind: its displacement from the leaf's start to now (to its end once it has ended).
    let start = (l0.x - params.epoch_hi) + (l0.y - params.epoch_lo);
    let until = start + min(local, p.duration);
    if params.wind_count > 0u {
        origin += wind_integral(until) - wind_integral(start);
    }
    // frame::Visibility::at: full while falling, fading after the end.
    var opacity = 1.0;
    if local >= p.duration {
        if l1.x > 0.0 {
            opacity = 1.0 - (local - p.duration) / l1.x;
        } else {
            opacity = 0.0;
        }
    }
    let alpha = min(u32(clamp(opacity, 0.0, 1.0) * 255.0 + 0.5), 255u);
    var look = 2u * index;
    if flipped {
        look += 1u;
    }
    out[slot] = PackedLeaf(vec4<f32>(x_axis, y_axis), origin, frame, (look & 0x00ffffffu) | (alpha << 24u));
}
