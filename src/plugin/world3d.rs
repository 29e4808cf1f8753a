//! The 3D runtime (feature `window`): leaves fall in a Bevy 3D world, each scene group in its fall plane
//! ([`FallPlane`]: origin and heading, fields of the scene), double-sided and lit by the world's lights (PBR), posed
//! on the GPU exactly as in 2D.
//!
//! It draws from the very buffers the 2D runtime ([`LeafSongWindowPlugin`](super::window::LeafSongWindowPlugin))
//! builds: the tables uploaded once per scene (kinds, templates, retargeted key postures KL*_m, products w_m A_m),
//! the looks, and the 32-byte [`GpuLeaf`](super::window::GpuLeaf) per leaf written every frame in drawing order;
//! with this plugin the window plugin spawns no 2D chunks. This plugin keeps its own chunk entities
//! ([`LeafChunk3d`], each [`CHUNK_LEAVES`] slots of the one shared chunk mesh, its first slot in its `MeshTag`)
//! drawing with one [`LeafMaterial3d`]: a `StandardMaterial` (white, rough, double-sided, blended for the fade)
//! extended by [`LeafExtension3d`] with `leaf3d.wgsl` (embedded in the crate). Its vertex shader poses a template
//! vertex in scene coordinates with eq. 7 (`posed`, in `leaf_common.wgsl`, the library `leaf.wgsl` imports too),
//! lays it into its group's plane (a storage buffer of [`GpuPlane`]s, one per group; the leaf's group and lift are in
//! its look, [`GpuLook::ids`](super::window::GpuLook::ids): a hair off the plane, `(index % 16) * 2e-3`, so no leaf
//! lies exactly in opaque geometry set in its plane) and projects
//! it with the view; its normal is the plane's. The fragment shader computes the 2D colour (the base-to-tip
//! gradient, the edge, stalk, midrib and veins, anti-aliased over a pixel measured from screen derivatives) as the
//! albedo, with the coverage times the leaf's opacity as alpha, and lights it with bevy_pbr
//! (`pbr_input_from_standard_material`: the back face's normal flipped; `apply_pbr_lighting`,
//! `main_pass_post_lighting_processing`). The CPU poses no points: a game that reads none sets
//! [`PoseDetail::Placement`](super::PoseDetail), or [`PoseDetail::Gpu`](super::PoseDetail) for the GPU to place the
//! leaves too (the 3D chunks read the buffer the placement pass writes; `examples/forest.rs` does).
//!
//! Leaves cast no shadows and have no prepass (the default prepass shader would not pose them).
//!
//! Add it after `DefaultPlugins` and [`LeafSongPlugin`](super::LeafSongPlugin), with
//! [`LeafSongWindowPlugin`](super::window::LeafSongWindowPlugin) `{ camera: false }` for the buffers, the music
//! and its clock; the game brings its own `Camera3d` and lights (`examples/forest.rs`).

use bevy::asset::{AssetPath, RenderAssetUsages, embedded_asset, embedded_path};
use bevy::camera::visibility::NoFrustumCulling;
use bevy::light::NotShadowCaster;
use bevy::mesh::MeshTag;
use bevy::pbr::{ExtendedMaterial, MaterialExtension, MaterialPlugin};
use bevy::prelude::*;
use bevy::render::render_resource::AsBindGroup;
use bevy::render::storage::ShaderBuffer;
use bevy::shader::ShaderRef;
use bytemuck::{Pod, Zeroable};

use super::window::{CHUNK_LEAVES, Draw3d, LeafGpu, draw_leaves};
use super::{ActiveScene, Leaf, LeafSongSet};
use crate::scene::FallPlane;

/// Draws the leaves in a 3D world.
#[derive(Default)]
pub struct LeafSong3dPlugin;

/// The material every 3D leaf chunk draws with: PBR (the base's roughness, metallic, ...) with the leaves' own
/// vertex and fragment shaders.
pub type LeafMaterial3d = ExtendedMaterial<StandardMaterial, LeafExtension3d>;

/// The leaves' part of [`LeafMaterial3d`] (`leaf3d.wgsl`): the 2D material's buffers at the same bindings
/// (100 to 106, `leaf_common.wgsl`'s), and the fall planes.
#[derive(Asset, TypePath, AsBindGroup, Debug, Clone)]
pub struct LeafExtension3d {
    /// Scene units per pixel of the 2D view (`x`), which the looks' line widths were made for; the rest unused.
    #[uniform(100)]
    pub view: Vec4,
    /// [`GpuLeaf`](super::window::GpuLeaf) per slot, in drawing order, written every frame.
    #[storage(101, read_only)]
    pub leaves: Handle<ShaderBuffer>,
    /// [`GpuLook`](super::window::GpuLook) per scene leaf and side.
    #[storage(102, read_only)]
    pub looks: Handle<ShaderBuffer>,
    /// [`GpuKind`](super::window::GpuKind) per drawing with its example's keys.
    #[storage(103, read_only)]
    pub kinds: Handle<ShaderBuffer>,
    /// The templates' vertices.
    #[storage(104, read_only)]
    pub templates: Handle<ShaderBuffer>,
    /// KL*_m, key after key.
    #[storage(105, read_only)]
    pub keys: Handle<ShaderBuffer>,
    /// Each posture fit's w_m A_m per frame and key.
    #[storage(106, read_only)]
    pub products: Handle<ShaderBuffer>,
    /// [`GpuPlane`] per scene group, then the default plane (for a group past the scene's).
    #[storage(107, read_only)]
    pub planes: Handle<ShaderBuffer>,
}

impl MaterialExtension for LeafExtension3d {
    fn vertex_shader() -> ShaderRef {
        ShaderRef::Path(AssetPath::from_path_buf(embedded_path!("leaf3d.wgsl")).with_source("embedded"))
    }

    fn fragment_shader() -> ShaderRef {
        ShaderRef::Path(AssetPath::from_path_buf(embedded_path!("leaf3d.wgsl")).with_source("embedded"))
    }

    // The default prepass and shadow shaders would place the chunk mesh's (slot, vertex) numbers, not leaves.
    fn enable_prepass() -> bool {
        false
    }

    fn enable_shadows() -> bool {
        false
    }
}

/// A group's fall plane as `leaf3d.wgsl` reads it (64 bytes): a scene point (x, y) lies at
/// `origin + x right + y up`, lifted along `normal`.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Pod, Zeroable)]
pub struct GpuPlane {
    /// The world point of the scene's (0, 0); `w` unused.
    pub origin: [f32; 4],
    /// The scene's x axis in the world.
    pub right: [f32; 4],
    /// The scene's y axis in the world.
    pub up: [f32; 4],
    /// The plane's normal (its front side).
    pub normal: [f32; 4],
}

impl GpuPlane {
    /// `plane` as the shader reads it.
    pub fn of(plane: &FallPlane) -> Self {
        let v = |(x, y, z): (f64, f64, f64)| [x as f32, y as f32, z as f32, 0.0];
        let (o, x, y) = (
            plane.world(glam::DVec2::ZERO),
            plane.world(glam::DVec2::X),
            plane.world(glam::DVec2::Y),
        );
        Self {
            origin: v(o),
            right: v((x.0 - o.0, x.1 - o.1, x.2 - o.2)),
            up: v((y.0 - o.0, y.1 - o.1, y.2 - o.2)),
            normal: v(plane.normal()),
        }
    }
}

/// A chunk of [`CHUNK_LEAVES`] 3D leaf slots: `MeshTag` holds its first slot.
#[derive(Component, Debug, Clone, Copy)]
pub struct LeafChunk3d;

/// The 3D chunks and what their material binds.
#[derive(Resource, Default)]
struct Leaves3d {
    planes: Option<Handle<ShaderBuffer>>,
    /// The [`LeafGpu`] generation the material binds.
    generation: Option<u64>,
    material: Handle<LeafMaterial3d>,
    chunks: Vec<Entity>,
}

impl Plugin for LeafSong3dPlugin {
    fn build(&self, app: &mut App) {
        embedded_asset!(app, "leaf3d.wgsl");
        app.add_plugins(MaterialPlugin::<LeafMaterial3d>::default())
            .init_resource::<Draw3d>()
            .init_resource::<Leaves3d>()
            .add_systems(
                Update,
                draw_leaves_3d
                    .in_set(LeafSongSet::Draw)
                    .after(draw_leaves)
                    .run_if(resource_exists::<ActiveScene>),
            );
    }
}

/// The world point of scene point `p` in `plane`, pushed `lift` along the plane's normal.
pub fn world_point(plane: &FallPlane, p: glam::DVec2, lift: f64) -> Vec3 {
    let (x, y, z) = plane.world(p);
    let (nx, ny, nz) = plane.normal();
    Vec3::new((x + lift * nx) as f32, (y + lift * ny) as f32, (z + lift * nz) as f32)
}

/// The fall plane of a leaf's group (the default plane for a group the scene does not have).
pub fn plane_of(scene: &ActiveScene, leaf: &Leaf) -> FallPlane {
    scene.planes.get(leaf.group).copied().unwrap_or_default()
}

/// Keeps one 3D chunk per [`CHUNK_LEAVES`] leaves the window plugin wrote this frame, and their material bound to
/// its buffers (made anew when a buffer or the scene's planes change).
fn draw_leaves_3d(
    scene: Res<ActiveScene>,
    gpu: Res<LeafGpu>,
    mut state: ResMut<Leaves3d>,
    mut buffers: ResMut<Assets<ShaderBuffer>>,
    mut materials: ResMut<Assets<LeafMaterial3d>>,
    mut commands: Commands,
) {
    let Some(shared) = gpu.shared() else {
        return;
    };
    let state = &mut *state;
    if scene.is_changed() || state.planes.is_none() {
        let planes: Vec<GpuPlane> = scene
            .planes
            .iter()
            .chain(std::iter::once(&FallPlane::default()))
            .map(GpuPlane::of)
            .collect();
        state.planes = Some(buffers.add(ShaderBuffer::new(
            bytemuck::cast_slice(&planes),
            RenderAssetUsages::RENDER_WORLD,
        )));
        state.generation = None;
    }
    let Some(planes) = state.planes.clone() else {
        return;
    };
    if state.generation != Some(shared.generation) {
        state.generation = Some(shared.generation);
        // White, so the leaves' colours are the albedo; both faces lit (a leaf shows either side as it turns);
        // blended for the fade and the strokes' rims. Leaves are matte: rough, not metallic, and with little
        // specular reflectance (the default 0.5 washes the dark strokes and the gradient's base out toward white).
        let base = StandardMaterial {
            base_color: Color::WHITE,
            double_sided: true,
            cull_mode: None,
            perceptual_roughness: 0.85,
            reflectance: 0.15,
            alpha_mode: AlphaMode::Blend,
            ..default()
        };
        state.material = materials.add(ExtendedMaterial {
            base,
            extension: LeafExtension3d {
                view: Vec4::new(shared.unit as f32, 0.0, 0.0, 0.0),
                leaves: shared.leaves.clone(),
                looks: shared.looks.clone(),
                kinds: shared.kinds.clone(),
                templates: shared.templates.clone(),
                keys: shared.keys.clone(),
                products: shared.products.clone(),
                planes,
            },
        });
        for &chunk in &state.chunks {
            commands
                .entity(chunk)
                .insert((Mesh3d(shared.mesh.clone()), MeshMaterial3d(state.material.clone())));
        }
    }
    let chunks = shared.chunks as usize;
    while state.chunks.len() > chunks {
        if let Some(chunk) = state.chunks.pop() {
            commands.entity(chunk).despawn();
        }
    }
    while state.chunks.len() < chunks {
        let k = state.chunks.len() as u32;
        let chunk = commands
            .spawn((
                LeafChunk3d,
                Mesh3d(shared.mesh.clone()),
                MeshMaterial3d(state.material.clone()),
                MeshTag(k * CHUNK_LEAVES),
                Transform::default(),
                // The mesh's positions are slot and vertex numbers; the shader places the leaves.
                NoFrustumCulling,
                NotShadowCaster,
            ))
            .id();
        state.chunks.push(chunk);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `leaf3d.wgsl`'s `in_plane` from a [`GpuPlane`] is [`world_point`], for planes of any heading.
    #[test]
    fn the_shaders_plane_is_the_fall_plane() {
        for heading in [0.0, 20.0, -35.0, 75.0, 180.0] {
            let plane = FallPlane {
                origin: (-4.0, 0.5, 2.0),
                heading,
            };
            let g = GpuPlane::of(&plane);
            let v = |a: [f32; 4]| Vec3::new(a[0], a[1], a[2]);
            for (p, lift) in [(glam::DVec2::new(1.5, 7.0), 0.0), (glam::DVec2::new(-3.0, 0.25), 0.03)] {
                let shader = v(g.origin) + p.x as f32 * v(g.right) + p.y as f32 * v(g.up) + lift as f32 * v(g.normal);
                let core = world_point(&plane, p, lift);
                assert!((shader - core).length() < 1e-5, "heading {heading}: {shader} vs {core}");
            }
        }
    }
}
