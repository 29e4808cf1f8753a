// The leaves of leafsong's windowed runtime (src/plugin/window.rs, `LeafMaterial`), drawn as the offline renderer
// draws them (src/render/raster.rs `draw_leaf`, colours and widths from src/frame/look.rs): the blade filled with a
// gradient from the midrib's base to its tip, then the edge, stalk, midrib and veins stroked over it, all at the
// leaf's opacity.
//
// Every chunk entity draws the same mesh: CHUNK_LEAVES slots, each as many vertices as the largest template, a
// vertex's position only its (slot, vertex) numbers. The chunk's MeshTag is its first slot. A slot's leaf
// (`leaves`, written every frame in drawing order) names its look, and the look its kind (`kinds`: its drawing
// with its example's keys); the vertex is read from the kind's template, which names points of the drawing, and posed with eq. 7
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
#import leafsong::leaf::{FILL, looks, scene_view, slot_vertex, pose_vertex, leaf_colour}
#ifndef SRGB_OUTPUT
#import bevy_render::color_operations::srgb_to_linear
#endif

// The tables, their bindings, the pose (eq. 7) and the colour are leaf_common.wgsl's, shared with leaf3d.wgsl.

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
    let found = slot_vertex(slot, u32(vertex.position.y + 0.5));
    if !found.drawn {
        return out;
    }
    let p = pose_vertex(found, scene_view.x);
    let world_from_local = mesh_functions::get_world_from_local(vertex.instance_index);
    // Depth from the chunk entity, so the depth test orders the leaves against the sky and the game's sprites.
    out.position = mesh_functions::mesh2d_position_world_to_clip(vec4<f32>(p.world, world_from_local[3].z, 1.0));
    out.world = p.world;
    out.a = p.a;
    out.b = p.b;
    out.base = p.base;
    out.tip = p.tip;
    out.kind = p.what;
    out.look = found.leaf.look;
    out.opacity = found.leaf.opacity;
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
    let c = leaf_colour(looks[in.look], in.kind, in.world, in.a, in.b, in.base, in.tip, scene_view.x);
    if c.a <= 0.0 {
        discard;
    }
    return output(c.rgb, in.opacity * c.a);
}
