//! The windowed runtime (feature `window`): every leaf drawn into one dynamic `Mesh2d` (one draw call for the whole
//! scene: a triangle fan per leaf outline, vertex colours for the side's shade and the fade), the scene's music
//! played with bevy_audio, and the music clock driven by the playback position
//! ([`MusicClock::set_audio_position`]). Without an audio device bevy_audio only warns; the clock then follows
//! virtual time (its [`ClockMode`](super::ClockMode)).
//!
//! Add it after `DefaultPlugins` and [`LeafSongPlugin`](super::LeafSongPlugin); with `camera: true` it spawns a
//! 2D camera that frames the scene's canvas (a game with its own camera passes `false` and maps scene units itself:
//! one scene unit is one world unit, y up).

use std::time::Duration;

use bevy::asset::RenderAssetUsages;
use bevy::camera::ScalingMode;
use bevy::camera::visibility::NoFrustumCulling;
use bevy::mesh::{Indices, PrimitiveTopology};
use bevy::prelude::*;
use bevy::sprite_render::AlphaMode2d;

use super::{Leaf, LeafShade, LeafSongSet, LeafState, MusicClock, SceneHandle};
use crate::scene::SceneMusic;

/// Draws the leaves and plays the music.
pub struct LeafSongWindowPlugin {
    /// Spawn a [`LeafCamera`] framing the scene's canvas, and set the clear colour to its background.
    pub camera: bool,
}

impl Default for LeafSongWindowPlugin {
    fn default() -> Self {
        Self { camera: true }
    }
}

/// The camera the plugin spawns (with `camera: true`), refitted whenever the scene changes.
#[derive(Component, Debug, Clone, Copy)]
pub struct LeafCamera;

/// The entity holding the one mesh every leaf is drawn into.
#[derive(Component, Debug, Clone, Copy)]
pub struct LeafMesh;

/// The music entity the plugin plays for the scene.
#[derive(Component, Debug, Clone)]
pub struct LeafMusic(pub SceneMusic);

/// The clock's seeks the music has followed.
#[derive(Resource, Debug, Default)]
struct Playback {
    seeks: u64,
}

impl Plugin for LeafSongWindowPlugin {
    fn build(&self, app: &mut App) {
        app.init_resource::<Playback>()
            .add_systems(Startup, spawn_leaf_mesh)
            .add_systems(
                Update,
                (
                    play_music.run_if(resource_exists_and_changed::<SceneHandle>),
                    drive_clock,
                )
                    .chain()
                    .before(LeafSongSet::Clock)
                    .run_if(resource_exists::<SceneHandle>),
            )
            .add_systems(
                Update,
                draw_leaves
                    .after(LeafSongSet::Lifecycle)
                    .run_if(resource_exists::<SceneHandle>),
            );
        if self.camera {
            app.add_systems(
                Update,
                fit_camera
                    .before(LeafSongSet::Clock)
                    .run_if(resource_exists_and_changed::<SceneHandle>),
            );
        }
    }
}

fn spawn_leaf_mesh(
    mut commands: Commands,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<ColorMaterial>>,
) {
    let mut mesh = Mesh::new(PrimitiveTopology::TriangleList, RenderAssetUsages::default());
    fill(&mut mesh, Vec::new(), Vec::new(), Vec::new());
    // White, so the vertex colours (leaf shade and fade) are what shows; blended for the fade.
    let material = ColorMaterial {
        color: Color::WHITE,
        alpha_mode: AlphaMode2d::Blend,
        ..default()
    };
    commands.spawn((
        LeafMesh,
        Mesh2d(meshes.add(mesh)),
        MeshMaterial2d(materials.add(material)),
        Transform::default(),
        // The mesh changes every frame; its first bounds would cull leaves that move out of them.
        NoFrustumCulling,
    ));
}

fn fit_camera(
    scene: Res<SceneHandle>,
    mut cameras: Query<(&mut Transform, &mut Projection), With<LeafCamera>>,
    mut commands: Commands,
) {
    let canvas = &scene.canvas;
    let (r, g, b) = canvas.background;
    commands.insert_resource(ClearColor(Color::srgb_u8(r, g, b)));
    let projection = Projection::Orthographic(OrthographicProjection {
        scaling_mode: ScalingMode::FixedVertical {
            viewport_height: canvas.view_height as f32,
        },
        ..OrthographicProjection::default_2d()
    });
    let at = Transform::from_xyz(canvas.center.0 as f32, canvas.center.1 as f32, 0.0);
    match cameras.single_mut() {
        Ok((mut transform, mut proj)) => {
            *transform = at;
            *proj = projection;
        }
        Err(_) => {
            commands.spawn((LeafCamera, Camera2d, projection, at));
        }
    }
}

/// (Re)starts the scene's music when the scene changes and its music is another.
fn play_music(
    scene: Res<SceneHandle>,
    playing: Query<(Entity, &LeafMusic)>,
    server: Res<AssetServer>,
    mut commands: Commands,
) {
    let wanted = scene.music.clone();
    let current = playing.iter().next().map(|(_, m)| m.0.clone());
    if wanted == current {
        return;
    }
    for (entity, _) in &playing {
        commands.entity(entity).despawn();
    }
    if let Some(music) = wanted {
        let settings = PlaybackSettings {
            start_position: Some(Duration::from_secs_f64(music.offset.max(0.0))),
            ..PlaybackSettings::ONCE
        };
        commands.spawn((
            LeafMusic(music.clone()),
            AudioPlayer::<AudioSource>(server.load(music.path.clone())),
            settings,
        ));
    }
}

/// The clock follows the music's playback position while it plays, and its own mode otherwise (no music, no audio
/// device, or the music has ended); pause and seek act on the music too.
fn drive_clock(mut clock: ResMut<MusicClock>, sinks: Query<(&AudioSink, &LeafMusic)>, mut playback: ResMut<Playback>) {
    let sink = sinks.iter().next();
    if clock.seek_count() != playback.seeks {
        playback.seeks = clock.seek_count();
        if let Some((sink, music)) = sink {
            let at = Duration::from_secs_f64((clock.seek_target() + music.0.offset).max(0.0));
            if let Err(e) = sink.try_seek(at) {
                warn!("leafsong: cannot seek the music: {e}");
            }
        }
    }
    match sink {
        Some((sink, music)) if !sink.empty() => {
            match (clock.paused, sink.is_paused()) {
                (true, false) => sink.pause(),
                (false, true) => sink.play(),
                _ => {}
            }
            if let Err(e) = clock.set_audio_position(sink.position().as_secs_f64() - music.0.offset) {
                warn!("leafsong: {e}");
            }
        }
        _ => clock.clear_audio_position(),
    }
}

/// Rebuilds the leaf mesh: far (small) leaves first, as the offline renderer orders them.
fn draw_leaves(
    scene: Res<SceneHandle>,
    leaves: Query<(&Leaf, &LeafState, &LeafShade)>,
    target: Query<&Mesh2d, With<LeafMesh>>,
    mut meshes: ResMut<Assets<Mesh>>,
) {
    let Ok(handle) = target.single() else {
        return;
    };
    let Some(mut mesh) = meshes.get_mut(&handle.0) else {
        return;
    };
    let instances = &scene.leaves.leaves;
    let mut order: Vec<(f64, usize, &LeafState, &LeafShade)> = leaves
        .iter()
        .filter_map(|(leaf, state, shade)| {
            instances
                .get(leaf.index)
                .map(|i| (i.animation.scale, leaf.index, state, shade))
        })
        .collect();
    order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let mut positions: Vec<[f32; 3]> = Vec::new();
    let mut colors: Vec<[f32; 4]> = Vec::new();
    let mut indices: Vec<u32> = Vec::new();
    for (k, (_, index, state, shade)) in order.iter().enumerate() {
        let drawing = &instances[*index].drawing;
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
        let (r, g, b) = shade.color;
        let color = Color::srgba_u8(r, g, b, (state.opacity.clamp(0.0, 1.0) * 255.0).round() as u8)
            .to_linear()
            .to_f32_array();
        // A fan from the midrib's middle: leaf outlines are star-shaped around it. Later leaves sit in front.
        let z = k as f32 * 1e-4;
        let centre = (*base + *tip) * 0.5;
        let first = positions.len() as u32;
        positions.push([centre.x as f32, centre.y as f32, z]);
        colors.push(color);
        for q in &outline {
            positions.push([q.x as f32, q.y as f32, z]);
            colors.push(color);
        }
        let n = outline.len() as u32;
        for i in 0..n {
            indices.extend([first, first + 1 + i, first + 1 + (i + 1) % n]);
        }
    }
    fill(&mut mesh, positions, colors, indices);
}

/// Sets the leaf mesh's vertices. With no leaves it holds one invisible, zero-area triangle: Bevy's mesh allocator
/// logs errors for empty vertex buffers.
fn fill(mesh: &mut Mesh, mut positions: Vec<[f32; 3]>, mut colors: Vec<[f32; 4]>, mut indices: Vec<u32>) {
    if indices.is_empty() {
        positions = vec![[0.0; 3]; 3];
        colors = vec![[0.0; 4]; 3];
        indices = vec![0, 1, 2];
    }
    let normals = vec![[0.0, 0.0, 1.0]; positions.len()];
    mesh.insert_attribute(Mesh::ATTRIBUTE_POSITION, positions);
    mesh.insert_attribute(Mesh::ATTRIBUTE_NORMAL, normals);
    mesh.insert_attribute(Mesh::ATTRIBUTE_COLOR, colors);
    mesh.insert_indices(Indices::U32(indices));
}
