// One leaf of leafsong's windowed runtime (src/plugin/window.rs, `LeafMaterial`), drawn as the offline renderer
// draws it (src/render/raster.rs `draw_leaf`, colours and widths from src/frame/look.rs): the blade filled with a
// gradient from the midrib's base to its tip, then the edge, stalk, midrib and veins stroked over it, all at the
// leaf's opacity.
//
// The mesh is the drawing's, shared by every leaf with the same drawing and keys; each vertex names points of the
// drawing, not positions. The vertex shader poses them with eq. 7 of the paper: p_i = origin + M sum_m (w_m A_m)
// KL*_m[i], the retargeted key postures KL*_m in the `keys` storage buffer (uploaded once per drawing), the products
// w_m A_m and the placement M (mirror, scale, squash) in the leaf's uniform (written each frame).
//
// Colours are sRGB and interpolated in sRGB, as tiny-skia does; the camera composites in sRGB
// (`CompositingSpace::Srgb`: SRGB_OUTPUT), so blending matches too. Elsewhere the colour is linearized.

#import bevy_sprite::{
    mesh2d_functions as mesh_functions,
}
#ifndef SRGB_OUTPUT
#import bevy_render::color_operations::srgb_to_linear
#endif

// Vertex kinds (`position.z`), as window.rs writes them.
const FILL: u32 = 0u;
const CENTRE: u32 = 1u;
const EDGE: u32 = 2u;
const STALK: u32 = 3u;
const MIDRIB: u32 = 4u;
const VEIN: u32 = 5u;

struct Leaf {
    // Per key m: (w_m A_m)'s matrix columns (x_axis.x, x_axis.y, y_axis.x, y_axis.y), then its translation.
    blend: array<vec4<f32>, 32>,
    // M's columns: mirror and scale, then the squash (anim::KeyBlend's formula).
    place: vec4<f32>,
    // origin.xy (scene units, wind drift included), scene units per pixel, opacity.
    origin: vec4<f32>,
    // Points per key, key count, midrib base point, midrib tip point.
    counts: vec4<u32>,
    // sRGB colours; .w: the half line width in scene units (strokes), 1 for a gradient blade (fills).
    base: vec4<f32>,
    gradient_base: vec4<f32>,
    gradient_tip: vec4<f32>,
    edge: vec4<f32>,
    stalk: vec4<f32>,
    midrib: vec4<f32>,
    vein: vec4<f32>,
};

@group(#{MATERIAL_BIND_GROUP}) @binding(0) var<uniform> leaf: Leaf;
@group(#{MATERIAL_BIND_GROUP}) @binding(1) var<storage, read> keys: array<vec2<f32>>;

struct Vertex {
    @builtin(instance_index) instance_index: u32,
    // (point a, point b, kind): a fill vertex is point a; the centre is the middle of a and b; a stroke vertex is a
    // corner of the quad around the segment a -> b.
    @location(0) position: vec3<f32>,
    // Strokes: (0 at a's end, 1 at b's; -1 or 1: which side of the segment).
    @location(2) uv: vec2<f32>,
};

struct VertexOutput {
    @builtin(position) position: vec4<f32>,
    @location(0) world: vec2<f32>,
    @location(1) @interpolate(flat) a: vec2<f32>,
    @location(2) @interpolate(flat) b: vec2<f32>,
    @location(3) @interpolate(flat) base: vec2<f32>,
    @location(4) @interpolate(flat) tip: vec2<f32>,
    @location(5) @interpolate(flat) kind: u32,
};

// Eq. 7: point i of the posed leaf.
fn posed(i: u32) -> vec2<f32> {
    let n = leaf.counts.x;
    var s = vec2<f32>(0.0, 0.0);
    for (var m = 0u; m < leaf.counts.y; m = m + 1u) {
        let l = leaf.blend[2u * m];
        let t = leaf.blend[2u * m + 1u];
        let k = keys[m * n + i];
        s = s + vec2<f32>(l.x * k.x + l.z * k.y + t.x, l.y * k.x + l.w * k.y + t.y);
    }
    let p = leaf.place;
    return leaf.origin.xy + vec2<f32>(p.x * s.x + p.z * s.y, p.y * s.x + p.w * s.y);
}

// The stroke of a vertex kind: sRGB colour and half width.
fn stroke(kind: u32) -> vec4<f32> {
    if kind == EDGE {
        return leaf.edge;
    } else if kind == STALK {
        return leaf.stalk;
    } else if kind == MIDRIB {
        return leaf.midrib;
    }
    return leaf.vein;
}

@vertex
fn vertex(vertex: Vertex) -> VertexOutput {
    let kind = u32(vertex.position.z + 0.5);
    let a = posed(u32(vertex.position.x + 0.5));
    let b = posed(u32(vertex.position.y + 0.5));
    var world = a;
    if kind == CENTRE {
        world = 0.5 * (a + b);
    } else if kind != FILL {
        // A quad one pixel wider than the line on every side, for the anti-aliased rim and the round caps.
        let reach = stroke(kind).w + leaf.origin.z;
        let along = b - a;
        let len = length(along);
        var d = vec2<f32>(1.0, 0.0);
        if len > 1e-12 {
            d = along / len;
        }
        let n = vec2<f32>(-d.y, d.x);
        var end = a - d * reach;
        if vertex.uv.x > 0.5 {
            end = b + d * reach;
        }
        world = end + n * (vertex.uv.y * reach);
    }
    let world_from_local = mesh_functions::get_world_from_local(vertex.instance_index);
    var out: VertexOutput;
    // Depth from the entity (the leaf's), so the depth test orders it against the sky and the game's sprites.
    out.position = mesh_functions::mesh2d_position_world_to_clip(vec4<f32>(world, world_from_local[3].z, 1.0));
    out.world = world;
    out.a = a;
    out.b = b;
    out.base = posed(leaf.counts.z);
    out.tip = posed(leaf.counts.w);
    out.kind = kind;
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
    let px = leaf.origin.z;
    let opacity = leaf.origin.w;
    if in.kind == FILL || in.kind == CENTRE {
        // raster.rs: a linear gradient from the base to the tip, padded; solid where base and tip are within half a
        // pixel (tiny-skia gives no gradient there) or where its stops are equal.
        let bt = in.tip - in.base;
        if leaf.gradient_base.w < 0.5 || (abs(bt.x) + abs(bt.y)) < 0.5 * px {
            return output(leaf.base.rgb, opacity);
        }
        let t = clamp(dot(in.world - in.base, bt) / dot(bt, bt), 0.0, 1.0);
        return output(mix(leaf.gradient_base.rgb, leaf.gradient_tip.rgb, t), opacity);
    }
    // A line's coverage from its distance to the segment (round caps and joins, as tiny-skia's stroke): full
    // inside, falling to 0 over one pixel at the rim.
    let s = stroke(in.kind);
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
