// What leafsong's two leaf shaders share (src/plugin/window.rs loads it as a shader library): the tables' layout
// and bindings, eq. 7's pose of a template vertex, and the offline renderer's colour of a leaf's fragment.
// `leaf.wgsl` (2D, `LeafMaterial`) and `leaf3d.wgsl` (3D, `LeafExtension3d`) import it; both materials bind the
// same buffers at the same numbers (100 to 106: a StandardMaterial extension's bindings start at 100).
//
// The tables (uploaded once per scene): `kinds` (a drawing with its example's keys), `templates` (a triangle list
// per drawing; each vertex names points of the drawing), `keys` (the retargeted key postures KL*_m), `products`
// (w_m A_m per posture-fit frame and key). Written every frame: `leaves`, one per slot, in drawing order. The looks
// (`looks`, per scene leaf and side) change with the window's height and the largest scale drawn.

#define_import_path leafsong::leaf

// Vertex kinds (a template vertex's z), as window.rs writes them.
const FILL: u32 = 0u;
const CENTRE: u32 = 1u;
const EDGE: u32 = 2u;
const STALK: u32 = 3u;
const MIDRIB: u32 = 4u;
const VEIN: u32 = 5u;

// window.rs `GpuLeaf`, as written: 32 bytes.
struct PackedLeaf {
    // M's columns.
    place: vec4<f32>,
    origin: vec2<f32>,
    // Position in the posture fit's frames.
    frame: f32,
    // Bits 0-23: the look; 24-31: the opacity (0-255).
    look_opacity: u32,
};

// A slot's leaf, unpacked, with what its look holds of its scene leaf (`unpack_leaf`).
struct Leaf {
    origin: vec2<f32>,
    opacity: f32,
    // Position in the posture fit's frames.
    frame: f32,
    // M's columns.
    place: vec4<f32>,
    kind: u32,
    look: u32,
    // The leaf's group's fall plane (3D only).
    plane: u32,
    // How far off its fall plane the leaf lies, along the normal (3D only).
    lift: f32,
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
    // Its scene leaf's kind (u32 max for none), scene group, and lift off its plane in LIFT_STEPs (0-15; window.rs
    // `GpuLook::ids`).
    ids: vec4<u32>,
};

// window.rs `LIFT_STEP`.
const LIFT_STEP: f32 = 2e-3;

// x: scene units per pixel of the 2D view.
@group(#{MATERIAL_BIND_GROUP}) @binding(100) var<uniform> scene_view: vec4<f32>;
@group(#{MATERIAL_BIND_GROUP}) @binding(101) var<storage, read> leaves: array<PackedLeaf>;
@group(#{MATERIAL_BIND_GROUP}) @binding(102) var<storage, read> looks: array<Look>;
@group(#{MATERIAL_BIND_GROUP}) @binding(103) var<storage, read> kinds: array<Kind>;
@group(#{MATERIAL_BIND_GROUP}) @binding(104) var<storage, read> templates: array<vec4<f32>>;
@group(#{MATERIAL_BIND_GROUP}) @binding(105) var<storage, read> keys: array<vec2<f32>>;
@group(#{MATERIAL_BIND_GROUP}) @binding(106) var<storage, read> products: array<vec4<f32>>;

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

// The leaf in slot `slot` (which exists), unpacked; its kind, plane and lift from its look.
fn unpack_leaf(slot: u32) -> Leaf {
    let p = leaves[slot];
    var leaf: Leaf;
    leaf.origin = p.origin;
    leaf.opacity = f32(p.look_opacity >> 24u) / 255.0;
    leaf.frame = p.frame;
    leaf.place = p.place;
    leaf.look = p.look_opacity & 0xffffffu;
    leaf.kind = 0xffffffffu;
    leaf.plane = 0u;
    leaf.lift = 0.0;
    // A faded leaf or an empty slot (opacity 0) draws nothing: its look is not read.
    if (p.look_opacity >> 24u) != 0u && leaf.look < arrayLength(&looks) {
        let ids = looks[leaf.look].ids;
        leaf.kind = ids.x;
        leaf.plane = ids.y;
        leaf.lift = f32(ids.z) * LIFT_STEP;
    }
    return leaf;
}

// A slot's leaf and the vertex of its template, found.
struct Slot {
    // Whether the vertex draws anything (a slot past the last leaf, a faded leaf or a vertex past its template's
    // end does not).
    drawn: bool,
    leaf: Leaf,
    kind: Kind,
    // The template vertex: (point a, point b, vertex kind, quad corner).
    vertex: vec4<f32>,
};

// Vertex `j` of slot `slot`.
fn slot_vertex(slot: u32, j: u32) -> Slot {
    var out: Slot;
    out.drawn = false;
    if slot >= arrayLength(&leaves) {
        return out;
    }
    out.leaf = unpack_leaf(slot);
    if out.leaf.opacity <= 0.0 || out.leaf.kind >= arrayLength(&kinds) {
        return out;
    }
    out.kind = kinds[out.leaf.kind];
    if j >= out.kind.vertices {
        return out;
    }
    out.vertex = templates[out.kind.template_at + j];
    out.drawn = true;
    return out;
}

// A template vertex posed in scene coordinates, with what the fragment shader needs.
struct Posed {
    // The vertex (scene units).
    world: vec2<f32>,
    // Its segment's ends (strokes); a fill vertex's point.
    a: vec2<f32>,
    b: vec2<f32>,
    // The midrib's base and tip (the blade's gradient).
    base: vec2<f32>,
    tip: vec2<f32>,
    // The vertex kind.
    what: u32,
};

// Poses a found vertex; `px` is a pixel in scene units (a stroke's quad is one pixel wider than the line on every
// side, for the anti-aliased rim and the round caps).
fn pose_vertex(s: Slot, px: f32) -> Posed {
    let leaf = s.leaf;
    let kind = s.kind;
    let v = s.vertex;
    var out: Posed;
    let what = u32(v.z + 0.5);
    let a = posed(leaf, kind, u32(v.x + 0.5));
    // A fill vertex names one point (b is a); only the blade needs the gradient's ends. Each posed point costs a
    // pass over the keys, the most of a vertex's work.
    var b = a;
    if what != FILL {
        b = posed(leaf, kind, u32(v.y + 0.5));
    }
    out.base = vec2<f32>(0.0, 0.0);
    out.tip = vec2<f32>(0.0, 0.0);
    if what == FILL || what == CENTRE {
        out.base = posed(leaf, kind, kind.base);
        out.tip = posed(leaf, kind, kind.tip);
    }
    var world = a;
    if what == CENTRE {
        world = 0.5 * (a + b);
    } else if what != FILL {
        let corner = u32(v.w + 0.5);
        let reach = stroke(looks[leaf.look], what).w + px;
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
    out.world = world;
    out.a = a;
    out.b = b;
    out.what = what;
    return out;
}

// The sRGB colour (rgb) and coverage (a) of a fragment at scene point `world` of a leaf of look `look`, vertex
// kind `kind`, segment a-b (strokes), midrib base and tip (the blade); `px`: a pixel in scene units.
fn leaf_colour(
    look: Look,
    kind: u32,
    world: vec2<f32>,
    a: vec2<f32>,
    b: vec2<f32>,
    base: vec2<f32>,
    tip: vec2<f32>,
    px: f32,
) -> vec4<f32> {
    if kind == FILL || kind == CENTRE {
        // raster.rs: a linear gradient from the base to the tip, padded; solid where base and tip are within half a
        // pixel (tiny-skia gives no gradient there) or where its stops are equal.
        let bt = tip - base;
        if look.gradient_base.w < 0.5 || (abs(bt.x) + abs(bt.y)) < 0.5 * px {
            return vec4<f32>(look.base.rgb, 1.0);
        }
        let t = clamp(dot(world - base, bt) / dot(bt, bt), 0.0, 1.0);
        return vec4<f32>(mix(look.gradient_base.rgb, look.gradient_tip.rgb, t), 1.0);
    }
    // A line's coverage from its distance to the segment (round caps and joins, as tiny-skia's stroke): full
    // inside, falling to 0 over one pixel at the rim.
    let s = stroke(look, kind);
    let ab = b - a;
    let l2 = dot(ab, ab);
    var u = 0.0;
    if l2 > 0.0 {
        u = clamp(dot(world - a, ab) / l2, 0.0, 1.0);
    }
    let d = length(world - (a + ab * u));
    let coverage = clamp((s.w - d) / px + 0.5, 0.0, 1.0);
    return vec4<f32>(s.rgb, coverage);
}
