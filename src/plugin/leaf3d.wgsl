// The leaves of leafsong's 3D runtime (src/plugin/world3d.rs, `LeafExtension3d`: a StandardMaterial extension).
// The same chunks, tables and per-frame leaves as the 2D shader (leaf.wgsl; both import leaf_common.wgsl): a
// vertex's position is only its (slot, vertex) numbers, its chunk's MeshTag the first slot; the vertex is posed in
// scene coordinates with eq. 7 (leaf_common.wgsl `posed`), then laid into its leaf's group's fall plane
// (`planes`: origin, right, up and normal per group; the leaf's look names its plane and its lift off the plane).
//
// The fragment shader takes the 2D shader's colour (gradient, strokes; anti-aliased over a pixel measured with
// the scene point's screen derivatives) as the albedo, its coverage times the leaf's opacity as the alpha, and
// lights it with bevy_pbr as any StandardMaterial (its roughness, metallic, ...): the plane's normal, flipped on
// the plane's far side (the material is double-sided; seen from there a leaf shows its other side's colours), the
// scene's lights, ambient light, fog and tonemapping.

#import bevy_pbr::{
    mesh_functions,
    mesh_view_bindings::view,
    view_transformations::position_world_to_clip,
    forward_io::{VertexOutput, FragmentOutput},
    pbr_fragment::pbr_input_from_standard_material,
    pbr_functions::{apply_pbr_lighting, calculate_view, main_pass_post_lighting_processing},
    pbr_types::STANDARD_MATERIAL_FLAGS_UNLIT_BIT,
}
#import bevy_render::color_operations::srgb_to_linear
#import leafsong::leaf::{FILL, Leaf, looks, slot_vertex, pose_vertex, leaf_colour}

// world3d.rs `GpuPlane`: a group's fall plane in the world.
struct Plane {
    // The scene's (0, 0).
    origin: vec4<f32>,
    // The scene's x and y axes, world units per scene unit.
    right: vec4<f32>,
    up: vec4<f32>,
    // The front side's normal.
    normal: vec4<f32>,
};

@group(#{MATERIAL_BIND_GROUP}) @binding(107) var<storage, read> planes: array<Plane>;

struct Vertex {
    @builtin(instance_index) instance_index: u32,
    // (slot in the chunk, vertex of the slot, 0).
    @location(0) position: vec3<f32>,
};

struct LeafOutput {
    @builtin(position) position: vec4<f32>,
    @location(0) world_position: vec4<f32>,
    @location(1) world_normal: vec3<f32>,
    // The fragment's scene point (its place in the fall plane).
    @location(2) scene: vec2<f32>,
    @location(3) @interpolate(flat) a: vec2<f32>,
    @location(4) @interpolate(flat) b: vec2<f32>,
    @location(5) @interpolate(flat) base: vec2<f32>,
    @location(6) @interpolate(flat) tip: vec2<f32>,
    @location(7) @interpolate(flat) kind: u32,
    @location(8) @interpolate(flat) look: u32,
    @location(9) @interpolate(flat) opacity: f32,
    @location(10) @interpolate(flat) instance_index: u32,
};

// A leaf's plane (the last, the default plane, for a group past the scene's).
fn plane_of(leaf: Leaf) -> Plane {
    return planes[min(leaf.plane, arrayLength(&planes) - 1u)];
}

// The world point of scene point `s` in `plane`, `lift` off it along its normal (world3d.rs `world_point`).
fn in_plane(plane: Plane, s: vec2<f32>, lift: f32) -> vec3<f32> {
    return plane.origin.xyz + s.x * plane.right.xyz + s.y * plane.up.xyz + lift * plane.normal.xyz;
}

@vertex
fn vertex(vertex: Vertex) -> LeafOutput {
    var out: LeafOutput;
    // Nothing: every corner outside the clip volume (a zero-area triangle).
    out.position = vec4<f32>(2.0, 2.0, 2.0, 1.0);
    out.world_position = vec4<f32>(0.0, 0.0, 0.0, 1.0);
    out.world_normal = vec3<f32>(0.0, 0.0, 1.0);
    out.scene = vec2<f32>(0.0, 0.0);
    out.a = vec2<f32>(0.0, 0.0);
    out.b = vec2<f32>(0.0, 0.0);
    out.base = vec2<f32>(0.0, 0.0);
    out.tip = vec2<f32>(0.0, 0.0);
    out.kind = FILL;
    out.look = 0u;
    out.opacity = 0.0;
    out.instance_index = vertex.instance_index;
    let slot = mesh_functions::get_tag(vertex.instance_index) + u32(vertex.position.x + 0.5);
    let found = slot_vertex(slot, u32(vertex.position.y + 0.5));
    if !found.drawn {
        return out;
    }
    let leaf = found.leaf;
    let plane = plane_of(leaf);
    // A pixel in scene (= world) units at the leaf's distance, for the strokes' one-pixel rim: the clip w is the
    // view depth (1 in an orthographic view), clip_from_view[1][1] the projection's vertical scale.
    let at = position_world_to_clip(in_plane(plane, leaf.origin, leaf.lift));
    let px = 2.0 * max(at.w, 1e-4) / max(abs(view.clip_from_view[1][1]) * view.viewport.w, 1e-6);
    let p = pose_vertex(found, px);
    let world = in_plane(plane, p.world, leaf.lift);
    out.position = position_world_to_clip(world);
    out.world_position = vec4<f32>(world, 1.0);
    out.world_normal = plane.normal.xyz;
    out.scene = p.world;
    out.a = p.a;
    out.b = p.b;
    out.base = p.base;
    out.tip = p.tip;
    out.kind = p.what;
    out.look = leaf.look;
    out.opacity = leaf.opacity;
    return out;
}

@fragment
fn fragment(in: LeafOutput) -> FragmentOutput {
    // A pixel in scene units here, from the scene point's screen derivatives (before any branch).
    let px = max(max(length(dpdx(in.scene)), length(dpdy(in.scene))), 1e-6);
    // Which side of the plane the camera is on, from the geometry: the triangles' winding is no guide (a blade
    // keeps its drawing's winding through a mirrored unit's placement, a stroke's quad is wound in scene space), so
    // `front_facing` would light a mirrored leaf's blade from behind. The view vector is bevy_pbr's.
    let to_eye = calculate_view(in.world_position, view.clip_from_view[3].w == 1.0);
    let facing = dot(in.world_normal, to_eye) >= 0.0;
    // Seen from behind its plane, a leaf shows the other side: the look's last bit is the side (window.rs).
    let look = in.look ^ select(1u, 0u, facing);
    let c = leaf_colour(looks[look], in.kind, in.scene, in.a, in.b, in.base, in.tip, px);
    if c.a <= 0.0 {
        discard;
    }
    // bevy_pbr's input as for any mesh: the view vector, the material's fields, the normal flipped on the plane's
    // far side.
    var vo: VertexOutput;
    vo.position = in.position;
    vo.world_position = in.world_position;
    vo.world_normal = in.world_normal;
#ifdef VERTEX_UVS_A
    vo.uv = vec2<f32>(0.0, 0.0);
#endif
#ifdef VERTEX_UVS_B
    vo.uv_b = vec2<f32>(0.0, 0.0);
#endif
#ifdef VERTEX_TANGENTS
    vo.world_tangent = vec4<f32>(1.0, 0.0, 0.0, 1.0);
#endif
#ifdef VERTEX_COLORS
    vo.color = vec4<f32>(1.0, 1.0, 1.0, 1.0);
#endif
#ifdef VERTEX_OUTPUT_INSTANCE_INDEX
    vo.instance_index = in.instance_index;
#endif
#ifdef VISIBILITY_RANGE_DITHER
    vo.visibility_range_dither = 0;
#endif
    var pbr_input = pbr_input_from_standard_material(vo, facing);
    // The leaf's colour (sRGB, linearized) as the albedo, times the material's base colour; coverage and fade as alpha.
    pbr_input.material.base_color = pbr_input.material.base_color
        * vec4<f32>(srgb_to_linear(c.rgb), in.opacity * c.a);
    var out: FragmentOutput;
    if (pbr_input.material.flags & STANDARD_MATERIAL_FLAGS_UNLIT_BIT) == 0u {
        out.color = apply_pbr_lighting(pbr_input);
    } else {
        out.color = pbr_input.material.base_color;
    }
    // Fog, tonemapping (a camera without HDR), alpha premultiplication.
    out.color = main_pass_post_lighting_processing(pbr_input, out.color);
    return out;
}
