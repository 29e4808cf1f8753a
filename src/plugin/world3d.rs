//! The 3D runtime (feature `window`): leaves fall in a Bevy 3D world, each scene group in its fall plane
//! ([`FallPlane`]: origin and heading, fields of the scene), double-sided and lit by the world's lights (PBR,
//! `StandardMaterial`). Every leaf is drawn into one mesh (one draw call): a triangle fan per leaf outline, vertex
//! colours for the side's shade and the fade, the plane's normal for lighting; rebuilt each frame from the poses
//! the core gives ([`LeafState`]), so 3D shows exactly the leaves and poses of 2D and of the video.
//!
//! Add it after `DefaultPlugins` and [`LeafSongPlugin`](super::LeafSongPlugin), with
//! [`LeafSongWindowPlugin`](super::window::LeafSongWindowPlugin) `{ camera: false }` for the music and its clock;
//! the game brings its own `Camera3d` and lights (`examples/forest.rs`).

use bevy::asset::RenderAssetUsages;
use bevy::camera::visibility::NoFrustumCulling;
use bevy::mesh::{Indices, PrimitiveTopology};
use bevy::prelude::*;

use super::{ActiveScene, Leaf, LeafShade, LeafSongSet, LeafState};
use crate::scene::FallPlane;

/// Draws the leaves in a 3D world.
#[derive(Default)]
pub struct LeafSong3dPlugin;

/// The entity holding the one mesh every leaf is drawn into, in world space.
#[derive(Component, Debug, Clone, Copy)]
pub struct LeafMesh3d;

impl Plugin for LeafSong3dPlugin {
    fn build(&self, app: &mut App) {
        app.add_systems(Startup, spawn_leaf_mesh).add_systems(
            Update,
            draw_leaves
                .after(LeafSongSet::Lifecycle)
                .run_if(resource_exists::<ActiveScene>),
        );
    }
}

fn spawn_leaf_mesh(
    mut commands: Commands,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    let mut mesh = Mesh::new(PrimitiveTopology::TriangleList, RenderAssetUsages::default());
    fill(&mut mesh, Vec::new(), Vec::new(), Vec::new(), Vec::new());
    // White, so the vertex colours are the leaves' albedo; both faces lit (a leaf shows either side as it turns);
    // blended for the fade. Leaves are matte: rough, not metallic.
    let material = StandardMaterial {
        base_color: Color::WHITE,
        double_sided: true,
        cull_mode: None,
        perceptual_roughness: 0.85,
        alpha_mode: AlphaMode::Blend,
        ..default()
    };
    commands.spawn((
        LeafMesh3d,
        Mesh3d(meshes.add(mesh)),
        MeshMaterial3d(materials.add(material)),
        Transform::default(),
        // The mesh changes every frame; its first bounds would cull leaves that move out of them.
        NoFrustumCulling,
    ));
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

/// Rebuilds the leaf mesh from this frame's poses.
fn draw_leaves(
    scene: Res<ActiveScene>,
    leaves: Query<(&Leaf, &LeafState, &LeafShade)>,
    target: Query<&Mesh3d, With<LeafMesh3d>>,
    mut meshes: ResMut<Assets<Mesh>>,
) {
    let Ok(handle) = target.single() else {
        return;
    };
    let Some(mut mesh) = meshes.get_mut(&handle.0) else {
        return;
    };
    let instances = &scene.leaves.leaves;
    // Scene order, so the mesh is the same whatever order the query yields.
    let mut order: Vec<(&Leaf, &LeafState, &LeafShade)> = leaves.iter().collect();
    order.sort_by_key(|(leaf, _, _)| leaf.index);
    let mut positions: Vec<[f32; 3]> = Vec::new();
    let mut normals: Vec<[f32; 3]> = Vec::new();
    let mut colors: Vec<[f32; 4]> = Vec::new();
    let mut indices: Vec<u32> = Vec::new();
    for (leaf, state, shade) in order {
        let Some(instance) = instances.get(leaf.index) else {
            continue;
        };
        let drawing = &instance.drawing;
        let outline = drawing.outline_of(&state.pose.points);
        let midrib = drawing.parts.midrib;
        let (Some(base), Some(tip)) = (
            state.pose.points.get(midrib.0),
            state.pose.points.get(midrib.1.saturating_sub(1)),
        ) else {
            continue;
        };
        if outline.len() < 3 {
            continue;
        }
        let plane = plane_of(&scene, leaf);
        let (nx, ny, nz) = plane.normal();
        let normal = [nx as f32, ny as f32, nz as f32];
        let (r, g, b) = shade.color;
        let color = Color::srgba_u8(r, g, b, (state.opacity.clamp(0.0, 1.0) * 255.0).round() as u8)
            .to_linear()
            .to_f32_array();
        // Leaves of one plane overlap: each sits a hair off the plane (0.2 % of a unit per index step, 16 steps) so
        // the depth test orders them instead of fighting.
        let lift = (leaf.index % 16) as f64 * 2e-3;
        // A fan from the midrib's middle: leaf outlines are star-shaped around it.
        let centre = (*base + *tip) * 0.5;
        let first = positions.len() as u32;
        for p in std::iter::once(centre).chain(outline.iter().copied()) {
            positions.push(world_point(&plane, p, lift).to_array());
            normals.push(normal);
            colors.push(color);
        }
        let n = outline.len() as u32;
        for i in 0..n {
            indices.extend([first, first + 1 + i, first + 1 + (i + 1) % n]);
        }
    }
    fill(&mut mesh, positions, normals, colors, indices);
}

/// Sets the leaf mesh's vertices. With no leaves it holds one invisible, zero-area triangle: Bevy's mesh allocator
/// logs errors for empty vertex buffers.
fn fill(
    mesh: &mut Mesh,
    mut positions: Vec<[f32; 3]>,
    mut normals: Vec<[f32; 3]>,
    mut colors: Vec<[f32; 4]>,
    mut indices: Vec<u32>,
) {
    if indices.is_empty() {
        positions = vec![[0.0; 3]; 3];
        normals = vec![[0.0, 0.0, 1.0]; 3];
        colors = vec![[0.0; 4]; 3];
        indices = vec![0, 1, 2];
    }
    mesh.insert_attribute(Mesh::ATTRIBUTE_POSITION, positions);
    mesh.insert_attribute(Mesh::ATTRIBUTE_NORMAL, normals);
    mesh.insert_attribute(Mesh::ATTRIBUTE_COLOR, colors);
    mesh.insert_indices(Indices::U32(indices));
}
