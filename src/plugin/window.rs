//! The windowed runtime (feature `window`): every leaf drawn on the GPU with the offline renderer's look, the
//! scene's music played with bevy_audio, and the music clock driven by the playback position
//! ([`MusicClock::set_audio_position`]). Without an audio device bevy_audio only warns; the clock then follows
//! virtual time (its [`ClockMode`](super::ClockMode)).
//!
//! Each leaf entity gets a `Mesh2d` shared by every leaf of the same drawing and keys (built once: the rest outline
//! as a triangle fan, then a quad per segment of the edge, stalk, midrib and veins; each vertex names points of the
//! drawing, not positions) and its own [`LeafMaterial`]. The retargeted key postures KL*_m are uploaded once per
//! drawing into a storage buffer; each frame the CPU writes only the leaf's eq. 7 inputs (the products w_m A_m of
//! its [`KeyBlend`](crate::anim::KeyBlend), its origin, mirror, scale and squash) and its colours, and the vertex
//! shader (`leaf.wgsl`, embedded in the crate) blends the keys into the posed points. The fragment shader draws
//! what `render::raster` draws: the base-to-tip gradient, the edge, stalk, midrib and veins, the back side's
//! colour, the haze of far leaves and the fade, with the colours and widths of [`crate::frame::look`]. Leaves are
//! ordered far (small) first, as the offline renderer orders them.
//!
//! Add it after `DefaultPlugins` and [`LeafSongPlugin`](super::LeafSongPlugin); with `camera: true` it spawns a
//! 2D camera that frames the scene's canvas and composites in sRGB (as tiny-skia does), and paints the sky behind
//! the leaves (a [`SkyMaterial`] quad: the offline renderer's vertical gradient). A game with its own camera passes
//! `false` and maps scene units itself: one scene unit is one world unit, y up.

use std::collections::HashMap;
use std::collections::hash_map::Entry;
use std::sync::Arc;
use std::time::Duration;

use bevy::asset::{AssetPath, RenderAssetUsages, embedded_asset, embedded_path};
use bevy::camera::visibility::NoFrustumCulling;
use bevy::camera::{CompositingSpace, ScalingMode};
use bevy::core_pipeline::tonemapping::DebandDither;
use bevy::mesh::{Indices, PrimitiveTopology};
use bevy::prelude::*;
use bevy::render::render_resource::{AsBindGroup, ShaderType};
use bevy::render::storage::ShaderBuffer;
use bevy::shader::ShaderRef;
use bevy::sprite_render::{AlphaMode2d, Material2d, Material2dPlugin};
use bevy::window::PrimaryWindow;
use glam::{DMat2, DVec2};

use super::{Leaf, LeafShade, LeafSongSet, LeafState, MusicClock, SceneHandle};
use crate::frame::look::{LeafLines, LeafLook, Sky, nearness};
use crate::leaf::LeafDrawing;
use crate::posture::retarget::Retarget;
use crate::scene::{Canvas, Rgb, SceneMusic};

/// The most keys a leaf's uniform holds ([`LeafUniform::blend`]); the automatic key choice picks at most 10.
pub const MAX_GPU_KEYS: usize = 16;

/// Draws the leaves and plays the music.
pub struct LeafSongWindowPlugin {
    /// Spawn a [`LeafCamera`] framing the scene's canvas, with the scene's sky ([`LeafSky`]) behind the leaves.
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

/// The quad the sky is painted on (with `camera: true`), behind the leaves.
#[derive(Component, Debug, Clone, Copy)]
pub struct LeafSky;

/// The music entity the plugin plays for the scene.
#[derive(Component, Debug, Clone)]
pub struct LeafMusic(pub SceneMusic);

/// The clock's seeks the music has followed.
#[derive(Resource, Debug, Default)]
struct Playback {
    seeks: u64,
}

/// One leaf's data for `leaf.wgsl`, written each frame: eq. 7's inputs and the leaf's colours (sRGB, 0 to 1).
#[derive(Debug, Clone, Copy, Default, ShaderType)]
pub struct LeafUniform {
    /// Per key m, two entries: the columns of w_m A_m's matrix (x_axis.x, x_axis.y, y_axis.x, y_axis.y), then its
    /// translation (x, y, 0, 0). The products, not w_m and A_m: a key's affine is unbounded where its weight is
    /// near zero (see `Animation::pose_at`), the product is not.
    pub blend: [Vec4; 2 * MAX_GPU_KEYS],
    /// The placement M after the blend, columns: squash times the scale times the unit's mirror.
    pub place: Vec4,
    /// The origin (x, y, scene units, with the wind's drift), scene units per pixel, opacity.
    pub origin: Vec4,
    /// Points per key, key count, the midrib's base point, its tip point.
    pub counts: UVec4,
    /// The blade's colour without a gradient; `w` unused.
    pub base: Vec4,
    /// The gradient's colour at the base; `w`: 1 when there is a gradient (its stops differ), 0 for a solid blade.
    pub gradient_base: Vec4,
    /// The gradient's colour at the tip.
    pub gradient_tip: Vec4,
    /// The edge's colour; `w`: its half width, scene units.
    pub edge: Vec4,
    /// The stalk's colour and half width.
    pub stalk: Vec4,
    /// The midrib's colour and half width.
    pub midrib: Vec4,
    /// The veins' colour and half width.
    pub vein: Vec4,
}

/// One leaf's material: its [`LeafUniform`] and its drawing's key postures.
#[derive(Asset, TypePath, AsBindGroup, Debug, Clone)]
pub struct LeafMaterial {
    /// Written every frame.
    #[uniform(0)]
    pub leaf: LeafUniform,
    /// KL*_m, key after key, each the drawing's points (`vec2<f32>`), shared by the leaves of one drawing.
    #[storage(1, read_only)]
    pub keys: Handle<ShaderBuffer>,
    /// Added to the entity's z to sort the transparent leaves: far (small) leaves first, as `render::raster`.
    pub depth: f32,
}

fn shader(path: AssetPath<'static>) -> ShaderRef {
    ShaderRef::Path(path.with_source("embedded"))
}

impl Material2d for LeafMaterial {
    fn vertex_shader() -> ShaderRef {
        shader(AssetPath::from_path_buf(embedded_path!("leaf.wgsl")))
    }

    fn fragment_shader() -> ShaderRef {
        shader(AssetPath::from_path_buf(embedded_path!("leaf.wgsl")))
    }

    fn depth_bias(&self) -> f32 {
        self.depth
    }

    fn alpha_mode(&self) -> AlphaMode2d {
        AlphaMode2d::Blend
    }
}

/// The sky's material (`sky.wgsl`): the offline renderer's background gradient ([`Sky`]).
#[derive(Asset, TypePath, AsBindGroup, Debug, Clone, Default)]
pub struct SkyMaterial {
    /// The gradient and where it lies.
    #[uniform(0)]
    pub sky: SkyUniform,
}

/// The sky's data for `sky.wgsl`.
#[derive(Debug, Clone, Copy, Default, ShaderType)]
pub struct SkyUniform {
    /// sRGB (0 to 1) at the view's top edge.
    pub top: Vec4,
    /// sRGB at the view's bottom edge.
    pub bottom: Vec4,
    /// The view's top edge (scene y) and height (scene units).
    pub band: Vec4,
}

impl Material2d for SkyMaterial {
    fn fragment_shader() -> ShaderRef {
        shader(AssetPath::from_path_buf(embedded_path!("sky.wgsl")))
    }
}

/// The meshes and key buffers built so far, one per shared retarget (a drawing with an example's keys).
#[derive(Resource, Default)]
struct LeafGpu {
    drawings: HashMap<usize, GpuDrawing>,
}

struct GpuDrawing {
    /// Held so the pointer the map is keyed by stays this retarget's.
    _keys_of: Arc<Retarget>,
    mesh: Handle<Mesh>,
    keys: Handle<ShaderBuffer>,
    points: u32,
    key_count: usize,
}

impl Plugin for LeafSongWindowPlugin {
    fn build(&self, app: &mut App) {
        embedded_asset!(app, "leaf.wgsl");
        embedded_asset!(app, "sky.wgsl");
        app.add_plugins((
            Material2dPlugin::<LeafMaterial>::default(),
            Material2dPlugin::<SkyMaterial>::default(),
        ))
        .init_resource::<Playback>()
        .init_resource::<LeafGpu>()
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

/// sRGB 0-255 to 0-1, with `w` in the fourth channel.
fn srgb(c: Rgb, w: f32) -> Vec4 {
    Vec4::new(c.0 as f32 / 255.0, c.1 as f32 / 255.0, c.2 as f32 / 255.0, w)
}

/// Frames the canvas and paints its sky (`render::raster::draw_frame`'s gradient) on a quad behind the leaves.
fn fit_camera(
    scene: Res<SceneHandle>,
    mut cameras: Query<(&mut Transform, &mut Projection), With<LeafCamera>>,
    skies: Query<Entity, With<LeafSky>>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<SkyMaterial>>,
    mut commands: Commands,
) {
    let canvas = &scene.canvas;
    let sky = Sky::new(canvas.background);
    let (r, g, b) = sky.top;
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
            commands.spawn((
                LeafCamera,
                Camera2d,
                projection,
                at,
                // Blending in sRGB, as tiny-skia blends: fading leaves and anti-aliased rims match the video.
                CompositingSpace::Srgb,
                // The exact colours of the video: no dither noise.
                DebandDither::Disabled,
            ));
        }
    }
    for entity in &skies {
        commands.entity(entity).despawn();
    }
    let h = canvas.view_height as f32;
    let material = SkyMaterial {
        sky: SkyUniform {
            top: srgb(sky.top, 1.0),
            bottom: srgb(sky.bottom, 1.0),
            band: Vec4::new(canvas.center.1 as f32 + h / 2.0, h, 0.0, 0.0),
        },
    };
    // Wider than any window's aspect, and taller than the view (the gradient holds its end colours beyond it).
    let quad = Rectangle::new(h * 40.0, h * 2.0);
    commands.spawn((
        LeafSky,
        Mesh2d(meshes.add(quad)),
        MeshMaterial2d(materials.add(material)),
        // Behind everything the 2D camera sees (its far plane is 1000 units away).
        Transform::from_xyz(canvas.center.0 as f32, canvas.center.1 as f32, -999.0),
    ));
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

/// Vertex kinds, as `leaf.wgsl` reads them from `position.z`.
const FILL: f32 = 0.0;
const CENTRE: f32 = 1.0;
const EDGE: f32 = 2.0;
const STALK: f32 = 3.0;
const MIDRIB: f32 = 4.0;
const VEIN: f32 = 5.0;

/// Triangles of a simple polygon (`ring`: its corners in order, either winding) by ear clipping, as index triples
/// into `ring`; `None` when it is not simple (no ear left).
fn ear_clip(ring: &[DVec2]) -> Option<Vec<[usize; 3]>> {
    let cross = |a: DVec2, b: DVec2, c: DVec2| (b - a).perp_dot(c - a);
    let area: f64 = (0..ring.len())
        .map(|k| ring[k].perp_dot(ring[(k + 1) % ring.len()]))
        .sum();
    if ring.len() < 3 || area.abs() < 1e-12 {
        return None;
    }
    let sign = area.signum();
    let mut left: Vec<usize> = (0..ring.len()).collect();
    let mut triangles = Vec::with_capacity(ring.len() - 2);
    while left.len() > 3 {
        let n = left.len();
        let corner = |k: usize| (left[(k + n - 1) % n], left[k], left[(k + 1) % n]);
        let ear = (0..n).find(|&k| {
            let (i, j, l) = corner(k);
            let (a, b, c) = (ring[i], ring[j], ring[l]);
            cross(a, b, c) * sign > 0.0
                && !left.iter().any(|&m| {
                    m != i
                        && m != j
                        && m != l
                        && cross(a, b, ring[m]) * sign >= 0.0
                        && cross(b, c, ring[m]) * sign >= 0.0
                        && cross(c, a, ring[m]) * sign >= 0.0
                })
        });
        match ear {
            Some(k) => {
                let (i, j, l) = corner(k);
                triangles.push([i, j, l]);
                left.remove(k);
            }
            // A corner on a straight line between its neighbours covers nothing: drop it.
            None => {
                let k = (0..n).find(|&k| {
                    let (i, j, l) = corner(k);
                    cross(ring[i], ring[j], ring[l]).abs() <= 1e-12
                })?;
                left.remove(k);
            }
        }
    }
    triangles.push([left[0], left[1], left[2]]);
    Some(triangles)
}

/// The mesh of a drawing, in `render::raster::draw_leaf`'s order (later triangles blend over earlier ones): the
/// blade (its rest outline triangulated by ear clipping, or where that fails a fan from the midrib's middle), then
/// a quad per segment of the edge (closed), the stalk (its points, then the midrib's base), the midrib and each
/// vein. Positions hold point indices and the kind, UVs the quad corner; `leaf.wgsl` poses them.
fn leaf_mesh(drawing: &LeafDrawing) -> Mesh {
    let parts = drawing.parts;
    let mut positions: Vec<[f32; 3]> = Vec::new();
    let mut uvs: Vec<[f32; 2]> = Vec::new();
    let mut indices: Vec<u32> = Vec::new();
    let (base, tip) = (parts.midrib.0, parts.midrib.1.saturating_sub(1));
    let outline = crate::leaf::outline_indices(&parts);
    let n = outline.len() as u32;
    positions.push([base as f32, tip as f32, CENTRE]);
    uvs.push([0.0, 0.0]);
    for &i in &outline {
        positions.push([i as f32, i as f32, FILL]);
        uvs.push([0.0, 0.0]);
    }
    let rest: Vec<DVec2> = outline.iter().map(|&i| drawing.points[i]).collect();
    match ear_clip(&rest) {
        Some(triangles) => {
            for t in triangles {
                indices.extend(t.map(|k| 1 + k as u32));
            }
        }
        None => {
            for k in 0..n {
                indices.extend([0, 1 + k, 1 + (k + 1) % n]);
            }
        }
    }
    let mut segment = |a: usize, b: usize, kind: f32| {
        let first = positions.len() as u32;
        for (along, side) in [(0.0, -1.0), (0.0, 1.0), (1.0, -1.0), (1.0, 1.0)] {
            positions.push([a as f32, b as f32, kind]);
            uvs.push([along, side]);
        }
        indices.extend([first, first + 2, first + 1, first + 1, first + 2, first + 3]);
    };
    for k in 0..outline.len() {
        segment(outline[k], outline[(k + 1) % outline.len()], EDGE);
    }
    let stalk: Vec<usize> = (parts.stalk.0..parts.stalk.1).chain([base]).collect();
    for w in stalk.windows(2) {
        segment(w[0], w[1], STALK);
    }
    for i in parts.midrib.0..tip {
        segment(i, i + 1, MIDRIB);
    }
    for v in &drawing.veins {
        for i in v.0..v.1.saturating_sub(1) {
            segment(i, i + 1, VEIN);
        }
    }
    let mut mesh = Mesh::new(PrimitiveTopology::TriangleList, RenderAssetUsages::default());
    mesh.insert_attribute(Mesh::ATTRIBUTE_POSITION, positions);
    mesh.insert_attribute(Mesh::ATTRIBUTE_UV_0, uvs);
    mesh.insert_indices(Indices::U32(indices));
    mesh
}

/// The key postures KL*_m as `leaf.wgsl` reads them: key after key, each point an `f32` pair.
fn key_buffer(keys: &[Vec<DVec2>]) -> ShaderBuffer {
    let bytes: Vec<u8> = keys
        .iter()
        .flatten()
        .flat_map(|p| [p.x as f32, p.y as f32])
        .flat_map(f32::to_le_bytes)
        .collect();
    ShaderBuffer::new(&bytes, RenderAssetUsages::default())
}

impl LeafGpu {
    /// The mesh and keys of a leaf's drawing, built the first time it is seen.
    fn drawing(
        &mut self,
        keys_of: &Arc<Retarget>,
        drawing: &LeafDrawing,
        meshes: &mut Assets<Mesh>,
        buffers: &mut Assets<ShaderBuffer>,
    ) -> Option<&GpuDrawing> {
        let vacant = match self.drawings.entry(Arc::as_ptr(keys_of) as usize) {
            Entry::Occupied(built) => return Some(&*built.into_mut()),
            Entry::Vacant(vacant) => vacant,
        };
        let points = keys_of.keys.first().map_or(0, Vec::len);
        let parts = drawing.parts;
        let needed = parts.margin.1.max(drawing.veins.iter().map(|v| v.1).max().unwrap_or(0));
        let fits = points >= needed
            && drawing.points.len() >= needed
            && parts.midrib.1 > parts.midrib.0
            && keys_of.keys.iter().all(|k| k.len() == points);
        if !fits {
            warn_once!(
                "leafsong: a leaf's keys do not fit its drawing {:?}; not drawn",
                drawing.name
            );
            return None;
        }
        Some(&*vacant.insert(GpuDrawing {
            _keys_of: keys_of.clone(),
            mesh: meshes.add(leaf_mesh(drawing)),
            keys: buffers.add(key_buffer(&keys_of.keys)),
            points: points as u32,
            key_count: keys_of.keys.len(),
        }))
    }
}

/// Scene units per pixel of the window showing `canvas` (the camera fits its height to the view).
fn units_per_pixel(canvas: &Canvas, window: Option<&Window>) -> f64 {
    let rows = window.map_or(canvas.size.1, |w| w.resolution.physical_height()).max(1);
    canvas.view_height / rows as f64
}

/// What `draw_leaves` reads of a leaf entity.
type DrawnLeaf = (
    Entity,
    &'static Leaf,
    &'static LeafState,
    &'static LeafShade,
    &'static Transform,
    Option<&'static MeshMaterial2d<LeafMaterial>>,
);

/// Writes each leaf's material: eq. 7's inputs and the look of `render::raster::draw_leaf`.
#[allow(clippy::too_many_arguments)]
fn draw_leaves(
    scene: Res<SceneHandle>,
    leaves: Query<DrawnLeaf>,
    windows: Query<&Window, With<PrimaryWindow>>,
    mut gpu: ResMut<LeafGpu>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut buffers: ResMut<Assets<ShaderBuffer>>,
    mut materials: ResMut<Assets<LeafMaterial>>,
    mut commands: Commands,
) {
    if scene.is_changed() {
        // A new scene has new drawings; the old ones' meshes go with their handles.
        gpu.drawings.clear();
    }
    let instances = &scene.leaves.leaves;
    let mut order: Vec<_> = leaves
        .iter()
        .filter_map(|(entity, leaf, state, shade, transform, material)| {
            let instance = instances.get(leaf.index)?;
            Some((instance, entity, leaf.index, state, shade, transform, material))
        })
        .collect();
    // render::raster: far (small) leaves first, ties in scene order; near leaves are the least hazed.
    order.sort_by(|a, b| a.0.animation.scale.total_cmp(&b.0.animation.scale).then(a.2.cmp(&b.2)));
    let max_scale = order.iter().map(|o| o.0.animation.scale).fold(1e-9, f64::max);
    let haze = Sky::new(scene.canvas.background).bottom;
    let unit = units_per_pixel(&scene.canvas, windows.single().ok());
    for (rank, (instance, entity, _, state, shade, transform, material)) in order.into_iter().enumerate() {
        let animation = &instance.animation;
        let Some(drawing) = gpu.drawing(&animation.leaf, &instance.drawing, &mut meshes, &mut buffers) else {
            continue;
        };
        let blend = &state.blend;
        let keys = blend.weights.len().min(blend.affines.len()).min(drawing.key_count);
        if keys > MAX_GPU_KEYS {
            warn_once!("leafsong: a leaf with more than {MAX_GPU_KEYS} key postures is drawn with the first ones");
        }
        let mut uniform = LeafUniform::default();
        for m in 0..keys.min(MAX_GPU_KEYS) {
            let (w, a) = (blend.weights[m], blend.affines[m]);
            let (x, y, t) = (a.matrix2.x_axis * w, a.matrix2.y_axis * w, a.translation * w);
            uniform.blend[2 * m] = Vec4::new(x.x as f32, x.y as f32, y.x as f32, y.y as f32);
            uniform.blend[2 * m + 1] = Vec4::new(t.x as f32, t.y as f32, 0.0, 0.0);
        }
        // KeyBlend's formula: origin + squash * (scale * mirror(blend)).
        let mirror = if blend.mirrored { -1.0 } else { 1.0 };
        let place = blend.squash.unwrap_or(DMat2::IDENTITY)
            * DMat2::from_diagonal(DVec2::new(mirror * animation.scale, animation.scale));
        uniform.place = Vec4::new(
            place.x_axis.x as f32,
            place.x_axis.y as f32,
            place.y_axis.x as f32,
            place.y_axis.y as f32,
        );
        let origin = state.pose.origin;
        uniform.origin = Vec4::new(
            origin.x as f32,
            origin.y as f32,
            unit as f32,
            state.opacity.clamp(0.0, 1.0) as f32,
        );
        let parts = instance.drawing.parts;
        uniform.counts = UVec4::new(
            drawing.points,
            keys.min(MAX_GPU_KEYS) as u32,
            parts.midrib.0 as u32,
            parts.midrib.1.saturating_sub(1) as u32,
        );
        let look = LeafLook::new(shade.color, haze, nearness(animation.scale, max_scale));
        let lines = LeafLines::new(1.0 / unit, animation.scale);
        let half = |px: f32| px * 0.5 * unit as f32;
        let gradient = if look.gradient_base == look.gradient_tip {
            0.0
        } else {
            1.0
        };
        uniform.base = srgb(look.base, 0.0);
        uniform.gradient_base = srgb(look.gradient_base, gradient);
        uniform.gradient_tip = srgb(look.gradient_tip, 0.0);
        uniform.edge = srgb(look.edge, half(lines.edge));
        uniform.stalk = srgb(look.stalk, half(lines.stalk));
        uniform.midrib = srgb(look.midrib, half(lines.midrib));
        uniform.vein = srgb(look.vein, half(lines.vein));
        let leaf = LeafMaterial {
            leaf: uniform,
            keys: drawing.keys.clone(),
            // The sort key is z + depth: the rank alone decides the order.
            depth: rank as f32 - transform.translation.z,
        };
        if let Some(mut current) = material.and_then(|m| materials.get_mut(&m.0)) {
            *current = leaf;
        } else {
            commands.entity(entity).insert((
                Mesh2d(drawing.mesh.clone()),
                MeshMaterial2d(materials.add(leaf)),
                // The mesh's positions are point indices; the shader places the leaf.
                NoFrustumCulling,
            ));
        }
    }
}
