// The sky behind leafsong's windowed leaves (src/plugin/window.rs, `SkyMaterial`), as the offline renderer paints
// it (src/render/raster.rs `draw_frame`, colours from src/frame/look.rs `Sky`): a vertical gradient, interpolated in
// sRGB, from the canvas background at the top of the view to the hazed ground colour at its bottom, each row
// sampled at its pixel centre.

#import bevy_sprite::mesh2d_vertex_output::VertexOutput
#ifndef SRGB_OUTPUT
#import bevy_render::color_operations::srgb_to_linear
#endif

struct Sky {
    // sRGB, top row.
    top: vec4<f32>,
    // sRGB, bottom row.
    bottom: vec4<f32>,
    // The view's top edge (scene y), its height (scene units).
    band: vec4<f32>,
};

@group(#{MATERIAL_BIND_GROUP}) @binding(0) var<uniform> sky: Sky;

@fragment
fn fragment(mesh: VertexOutput) -> @location(0) vec4<f32> {
    let t = clamp((sky.band.x - mesh.world_position.y) / sky.band.y, 0.0, 1.0);
    let rgb = mix(sky.top.rgb, sky.bottom.rgb, t);
#ifdef SRGB_OUTPUT
    return vec4<f32>(rgb, 1.0);
#else
    return vec4<f32>(srgb_to_linear(rgb), 1.0);
#endif
}
