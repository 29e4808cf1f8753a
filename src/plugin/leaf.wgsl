// The leaves of leafsong's windowed runtime (src/plugin/window.rs, `LeafMaterial`), drawn as the offline renderer
// draws them (src/render/raster.rs `draw_leaf`, colours and widths from src/frame/look.rs): the blade filled with a
// gradient from the midrib's base to its tip, then the edge, stalk, midrib and veins stroked over it, all at the
// leaf's opacity.
//
// Every chunk entity draws the same mesh: CHUNK_LEAVES slots, each as many vertices as the largest template, a
// vertex's position only its (slot, vertex) numbers. The chunk's MeshTag is its first slot. A slot's leaf
// (`leaves`, written every frame in drawing order) names its kind (`kinds`: its drawing with its example's keys)
// and look; the vertex is read from the kind's template, which names points of the drawing, and posed with eq. 7
// of the paper: p_i = origin + M sum_m (w_m A_m) KL*_m[i], the retargeted key postures KL*_m in `keys`, the
// products w_m A_m of the leaf's frame interpolated from its posture fit's frames in `products` (uploaded once),
// the placement M (mirror, scale, squash) and the origin in the leaf's slot. A template shorter than the slot, and
// a slot past the last leaf (zero opacity), draws nothing.
//
// Colours are sRGB and interpolated in sRGB, as tiny-skia does; the camera composites in sRGB
// (`CompositingSpace::Srgb`: SRGB_OUTPUT), so blending matches too. Elsewhere the colour is linearized.

#import bevy_sprite::{
    mesh2d_functions as mesh_functions,
}
#ifndef SRGB_OUTPUT
#import bevy_render::color_operations::srgb_to_linear
#endif

// Vertex kinds (a template vertex's z), as window.rs writes them.
const FILL: u32 = 0u;
const CENTRE: u32 = 1u;
const EDGE: u32 = 2u;
const STALK: u32 = 3u;
const MIDRIB: u32 = 4u;
const VEIN: u32 = 5u;

// window.rs `GpuLeaf`.
struct Leaf {
    origin: vec2<f32>,
    opacity: f32,
    // Position in the posture fit's frames.
    frame: f32,
    // M's columns.
    place: vec4<f32>,
    kind: u32,
    look: u32,
    pad: vec2<u32>,
};

// window.rs `GpuKind`.
struct Kind {
    template_at: u32,
    vertices: u32,
    points: u32,
    keys_at: u32,
    keys: u32,
    base: u32,
    tip: u32,
    products_at: u32,
    frames: u32,
    stride: u32,
    pad: vec2<u32>,
};

// window.rs `GpuLook`: sRGB colours; .w: the half line width in scene units (strokes), 1 for a gradient blade.
struct Look {
    base: vec4<f32>,
    gradient_base: vec4<f32>,
    gradient_tip: vec4<f32>,
    edge: vec4<f32>,
    stalk: vec4<f32>,
    midrib: vec4<f32>,
    vein: vec4<f32>,
};

// x: scene units per pixel.
@group(#{MATERIAL_BIND_GROUP}) @binding(0) var<uniform> view: vec4<f32>;
@group(#{MATERIAL_BIND_GROUP}) @binding(1) var<storage, read> leaves: array<Leaf>;
@group(#{MATERIAL_BIND_GROUP}) @binding(2) var<storage, read> looks: array<Look>;
@group(#{MATERIAL_BIND_GROUP}) @binding(3) var<storage, read> kinds: array<Kind>;
@group(#{MATERIAL_BIND_GROUP}) @binding(4) var<storage, read> templates: array<vec4<f32>>;
@group(#{MATERIAL_BIND_GROUP}) @binding(5) var<storage, read> keys: array<vec2<f32>>;
@group(#{MATERIAL_BIND_GROUP}) @binding(6) var<storage, read> products: array<vec4<f32>>;

struct Vertex {
    @builtin(instance_index) instance_index: u32,
    // (slot in the chunk, vertex of the slot, 0).
    @location(0) position: vec3<f32>,
};

struct VertexOutput {
    @builtin(position) position: vec4<f32>,
    @location(0) world: vec2<f32>,
    @location(1) @interpolate(flat) a: vec2<f32>,
    @location(2) @interpolate(flat) b: vec2<f32>,
    @location(3) @interpolate(flat) base: vec2<f32>,
    @location(4) @interpolate(flat) tip: vec2<f32>,
    @location(5) @interpolate(flat) kind: u32,
    @location(6) @interpolate(flat) look: u32,
    @location(7) @interpolate(flat) opacity: f32,
};

// Eq. 7: point i of the posed leaf. The products w_m A_m at the leaf's frame are those of the two fit frames
// either side, interpolated (anim::Animation::pose_at: exactly the blend of the two frames' poses).
fn posed(leaf: Leaf, kind: Kind, i: u32) -> vec2<f32> {
    let last = max(kind.frames, 1u) - 1u;
    let f = clamp(leaf.frame, 0.0, f32(last));
    let k = min(u32(floor(f)), max(last, 1u) - 1u);
    let u = f - f32(k);
    let k1 = min(k + 1u, last);
    var s = vec2<f32>(0.0, 0.0);
    for (var m = 0u; m < kind.keys; m = m + 1u) {
        let p = 2u * (kind.products_at + k * kind.stride + m);
        let q = 2u * (kind.products_at + k1 * kind.stride + m);
        let l = mix(products[p], products[q], u);
        let t = mix(products[p + 1u], products[q + 1u], u);
        let key = keys[kind.keys_at + m * kind.points + i];
        s = s + vec2<f32>(l.x * key.x + l.z * key.y + t.x, l.y * key.x + l.w * key.y + t.y);
    }
    let pl = leaf.place;
    return leaf.origin + vec2<f32>(pl.x * s.x + pl.z * s.y, pl.y * s.x + pl.w * s.y);
}

// The stroke of a vertex kind: sRGB colour and half width.
fn stroke(look: Look, kind: u32) -> vec4<f32> {
    if kind == EDGE {
        return look.edge;
    } else if kind == STALK {
        return look.stalk;
    } else if kind == MIDRIB {
        return look.midrib;
    }
    return look.vein;
}

@vertex
fn vertex(vertex: Vertex) -> VertexOutput {
    var out: VertexOutput;
    // Nothing: every corner outside the clip volume (a zero-area triangle).
    out.position = vec4<f32>(2.0, 2.0, 2.0, 1.0);
    out.world = vec2<f32>(0.0, 0.0);
    out.a = vec2<f32>(0.0, 0.0);
    out.b = vec2<f32>(0.0, 0.0);
    out.base = vec2<f32>(0.0, 0.0);
    out.tip = vec2<f32>(0.0, 0.0);
    out.kind = FILL;
    out.look = 0u;
    out.opacity = 0.0;
    let slot = mesh_functions::get_tag(vertex.instance_index) + u32(vertex.position.x + 0.5);
    if slot >= arrayLength(&leaves) {
        return out;
    }
    let leaf = leaves[slot];
    if leaf.opacity <= 0.0 || leaf.kind >= arrayLength(&kinds) {
        return out;
    }
    let kind = kinds[leaf.kind];
    let j = u32(vertex.position.y + 0.5);
    if j >= kind.vertices {
        return out;
    }
    let v = templates[kind.template_at + j];
    let what = u32(v.z + 0.5);
    let a = posed(leaf, kind, u32(v.x + 0.5));
    // A fill vertex names one point (b is a); only the blade needs the gradient's ends. Each posed point costs a
    // pass over the keys, the most of a vertex's work.
    var b = a;
    if what != FILL {
        b = posed(leaf, kind, u32(v.y + 0.5));
    }
    if what == FILL || what == CENTRE {
        out.base = posed(leaf, kind, kind.base);
        out.tip = posed(leaf, kind, kind.tip);
    }
    var world = a;
    if what == CENTRE {
        world = 0.5 * (a + b);
    } else if what != FILL {
        // A quad one pixel wider than the line on every side, for the anti-aliased rim and the round caps.
        let corner = u32(v.w + 0.5);
        let reach = stroke(looks[leaf.look], what).w + view.x;
        let along = b - a;
        let len = length(along);
        var d = vec2<f32>(1.0, 0.0);
        if len > 1e-12 {
            d = along / len;
        }
        let n = vec2<f32>(-d.y, d.x);
        var end = a - d * reach;
        if corner >= 2u {
            end = b + d * reach;
        }
        var side = -1.0;
        if (corner & 1u) == 1u {
            side = 1.0;
        }
        world = end + n * (side * reach);
    }
    let world_from_local = mesh_functions::get_world_from_local(vertex.instance_index);
    // Depth from the chunk entity, so the depth test orders the leaves against the sky and the game's sprites.
    out.position = mesh_functions::mesh2d_position_world_to_clip(vec4<f32>(world, world_from_local[3].z, 1.0));
    out.world = world;
    out.a = a;
    out.b = b;
    out.kind = what;
    out.look = leaf.look;
    out.opacity = leaf.opacity;
    return out;
}

fn output(rgb: vec3<f32>, alpha: f32) -> vec4<f32> {
#ifdef SRGB_OUTPUT
    return vec4<f32>(rgb, alpha);
#else
    return vec4<f32>(srgb_to_linear(rgb), alpha);
#endif
}

@fragment
fn fragment(in: VertexOutput) -> @location(0) vec4<f32> {
    let px = view.x;
    let opacity = in.opacity;
    let look = looks[in.look];
    if in.kind == FILL || in.kind == CENTRE {
        // raster.rs: a linear gradient from the base to the tip, padded; solid where base and tip are within half a
        // pixel (tiny-skia gives no gradient there) or where its stops are equal.
        let bt = in.tip - in.base;
        if look.gradient_base.w < 0.5 || (abs(bt.x) + abs(bt.y)) < 0.5 * px {
            return output(look.base.rgb, opacity);
        }
        let t = clamp(dot(in.world - in.base, bt) / dot(bt, bt), 0.0, 1.0);
        return output(mix(look.gradient_base.rgb, look.gradient_tip.rgb, t), opacity);
    }
    // A line's coverage from its distance to the segment (round caps and joins, as tiny-skia's stroke): full
    // inside, falling to 0 over one pixel at the rim.
    let s = stroke(look, in.kind);
    let ab = in.b - in.a;
    let l2 = dot(ab, ab);
    var u = 0.0;
    if l2 > 0.0 {
        u = clamp(dot(in.world - in.a, ab) / l2, 0.0, 1.0);
    }
    let d = length(in.world - (in.a + ab * u));
    let coverage = clamp((s.w - d) / px + 0.5, 0.0, 1.0);
    if coverage <= 0.0 {
        discard;
    }
    return output(s.rgb, opacity * coverage);
}
