//! The windowed runtime (feature `window`): every leaf drawn on the GPU with the offline renderer's look, the
//! scene's music played with bevy_audio, and the music clock driven by the playback position
//! ([`MusicClock::set_audio_position`]). Without an audio device bevy_audio only warns; the clock then follows
//! virtual time (its [`ClockMode`](super::ClockMode)).
//!
//! The leaves are drawn instanced: a few chunk entities ([`LeafChunk`]), each [`CHUNK_LEAVES`] leaf slots of one
//! shared mesh and one [`LeafMaterial`], batch into instanced draws whatever the number of leaves. When the scene
//! changes, the tables every leaf shares go up once: each drawing's template (the rest outline ear-clipped, then a
//! quad per segment of the edge, stalk, midrib and veins; each vertex names points of the drawing, not positions),
//! the retargeted key postures KL*_m, and each posture fit's products w_m A_m for every example frame. Each frame the
//! CPU writes only a [`GpuLeaf`] per drawn leaf (32 bytes, in drawing order): origin, its place in its clip's frames
//! ([`KeyBlend::frame`](crate::anim::KeyBlend::frame)), the placement M (mirror, scale, squash), which side-look it
//! shows and its opacity; the look holds what stays the same for its scene leaf (its kind, and for 3D its fall
//! plane and lift). The vertex shader (`leaf.wgsl`, embedded
//! in the crate) interpolates the products and blends the keys into the posed points (eq. 7). The fragment shader
//! draws what `render::raster` draws: the base-to-tip gradient, the edge, stalk, midrib and veins, the back side's
//! colour, the haze of far leaves and the fade, with the colours and widths of [`crate::frame::look`] ([`GpuLook`],
//! per scene leaf and side). Leaves are ordered far (small) first, as the offline renderer orders them.
//!
//! The tables' bindings, the pose and the colour are in `leaf_common.wgsl`, a shader library the 3D runtime's
//! `leaf3d.wgsl` imports too; with [`LeafSong3dPlugin`](super::world3d::LeafSong3dPlugin) these buffers are built
//! as here but drawn by its 3D chunks (and no 2D chunks are spawned).
//!
//! The GPU needs no points from the CPU: a game that reads none sets [`PoseDetail::Placement`] and the CPU poses
//! nothing but each leaf's placement; with [`PoseDetail::Gpu`] the GPU places the leaves too (`plugin::place`:
//! a compute pass over the scene's plans, uploaded once), and the CPU writes no `GpuLeaf` at all.
//!
//! Add it after `DefaultPlugins` and [`LeafSongPlugin`](super::LeafSongPlugin); with `camera: true` it spawns a
//! 2D camera that frames the scene's canvas and composites in sRGB (as tiny-skia does), and paints the sky behind
//! the leaves (a [`SkyMaterial`] quad: the offline renderer's vertical gradient). A game with its own camera passes
//! `false` and maps scene units itself: one scene unit is one world unit, y up.

use std::collections::HashMap;
use std::sync::Arc;
use std::time::Duration;

use bevy::asset::{AssetPath, RenderAssetUsages, embedded_asset, embedded_path};
use bevy::camera::visibility::NoFrustumCulling;
use bevy::camera::{CompositingSpace, ScalingMode};
use bevy::core_pipeline::tonemapping::DebandDither;
use bevy::ecs::system::SystemParam;
use bevy::mesh::{MeshTag, PrimitiveTopology};
use bevy::prelude::*;
use bevy::render::render_asset::RenderAssets;
use bevy::render::render_resource::{AsBindGroup, ShaderType};
use bevy::render::renderer::RenderQueue;
use bevy::render::storage::{GpuShaderBuffer, ShaderBuffer};
use bevy::render::{ExtractSchedule, MainWorld, Render, RenderApp, RenderSystems};
use bevy::shader::{ShaderRef, load_shader_library};
use bevy::sprite_render::{AlphaMode2d, Material2d, Material2dPlugin};
use bevy::utils::Parallel;
use bevy::window::PrimaryWindow;
use bytemuck::{Pod, Zeroable};
use glam::{DAffine2, DVec2};

use super::{ActiveScene, Leaf, LeafShade, LeafSongSet, LeafState, MusicClock, PoseDetail, WindHistory};
use crate::frame::look::{LeafLines, LeafLook, Sky, nearness};
use crate::frame::side_color;
use crate::leaf::LeafDrawing;
use crate::posture::retarget::Retarget;
use crate::scene::{Canvas, Rgb, SceneMusic};

pub use super::place::LeafPlacePass;

/// Leaf slots per chunk entity: every chunk draws the same mesh of this many slots, its first slot in its
/// `MeshTag`, so all of them batch into instanced draws of one mesh with one material.
pub const CHUNK_LEAVES: u32 = 256;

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

/// One leaf's data for `leaf.wgsl`, written every frame (32 bytes): what changes per leaf. What stays the same for a
/// scene leaf (its kind, its fall plane and its lift off it) is in its looks ([`GpuLook::ids`]). Slots past the last
/// leaf are zero, and a zero opacity draws nothing.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Pod, Zeroable)]
pub struct GpuLeaf {
    /// M's columns ([`KeyBlend::placement`](crate::anim::KeyBlend::placement)): the squash times the scale times the unit's mirror.
    pub place: [f32; 4],
    /// The origin (x, y, scene units, with the wind's drift).
    pub origin: [f32; 2],
    /// Where in its posture fit's frames the leaf is ([`KeyBlend::frame`](crate::anim::KeyBlend::frame)): the shader interpolates the products
    /// w_m A_m of the frames either side, as `Animation::pose_at` does.
    pub frame: f32,
    /// Bits 0-23: index into the looks table, its scene leaf's front (2 i) or back (2 i + 1) side; bits 24-31: the
    /// opacity, 255 while falling, down to 0 while fading ([`GpuLeaf::look_and_opacity`]).
    pub look: u32,
}

/// Scene leaves a [`GpuLeaf`]'s look can name: two looks each in 24 bits. Leaves past it are not drawn (a warning
/// says so once).
pub const GPU_LEAF_LIMIT: usize = 1 << 23;

// The layouts `leaf_common.wgsl` reads (`PackedLeaf`: vec4, vec2, f32, u32; `Look`: seven vec4<f32>, a vec4<u32>).
const _: () = assert!(std::mem::size_of::<GpuLeaf>() == 32 && std::mem::size_of::<GpuLook>() == 128);

impl GpuLeaf {
    /// The look (front 2 i, back 2 i + 1) and the opacity (0 to 1, in 255 steps, rounded) packed as `look`.
    pub fn look_and_opacity(look: u32, opacity: f64) -> u32 {
        debug_assert!((look as usize) < 2 * GPU_LEAF_LIMIT, "look {look} past the limit");
        // Adding a half and truncating rounds (the value is not negative); `as` saturates.
        let alpha = (opacity.clamp(0.0, 1.0) * 255.0 + 0.5) as u32;
        (look & 0x00ff_ffff) | (alpha.min(255) << 24)
    }
}

/// What the leaves of one drawing with one example's keys share, as `leaf.wgsl` reads it: where its mesh template,
/// key postures KL*_m and per-frame products w_m A_m lie in their tables.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct GpuKind {
    /// First vertex of its template.
    pub template_at: u32,
    /// Vertices in its template (a triangle list).
    pub vertices: u32,
    /// Points per key.
    pub points: u32,
    /// First point of its first key.
    pub keys_at: u32,
    /// Keys M.
    pub keys: u32,
    /// The midrib's base point (the gradient's start).
    pub base: u32,
    /// The midrib's tip point (the gradient's end).
    pub tip: u32,
    /// First entry of its posture fit's products: frame after frame, key after key, two `vec4`s each.
    pub products_at: u32,
    /// Frames of its posture fit.
    pub frames: u32,
    /// Keys per frame in the products table (the fit's key count, at least `keys`).
    pub stride: u32,
    _pad: [u32; 2],
}

/// One side of one leaf as `leaf.wgsl` shades it (128 bytes): the colours of [`LeafLook`] (sRGB, 0 to 1) and the
/// half widths of [`LeafLines`] in scene units.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Pod, Zeroable)]
pub struct GpuLook {
    /// The blade's colour without a gradient; `w` unused.
    pub base: [f32; 4],
    /// The gradient's colour at the base; `w`: 1 when there is a gradient (its stops differ), 0 for a solid blade.
    pub gradient_base: [f32; 4],
    /// The gradient's colour at the tip.
    pub gradient_tip: [f32; 4],
    /// The edge's colour; `w`: its half width, scene units.
    pub edge: [f32; 4],
    /// The stalk's colour and half width.
    pub stalk: [f32; 4],
    /// The midrib's colour and half width.
    pub midrib: [f32; 4],
    /// The veins' colour and half width.
    pub vein: [f32; 4],
    /// What stays the same for its scene leaf: its kind (index into the kinds table, `u32::MAX` for one not drawn),
    /// its scene group (the fall plane the 3D runtime, [`super::world3d`], lays it in), and how far off that plane
    /// it lies along the normal, in [`LIFT_STEP`]s (`index % 16`, so no leaf lies exactly in opaque geometry set in
    /// its plane); the last unused. 2D reads only the kind.
    pub ids: [u32; 4],
}

/// The 3D runtime's lift step off a fall plane (world units): a leaf lies `(index % 16) * LIFT_STEP` off it.
pub const LIFT_STEP: f32 = 2e-3;

/// The one material every leaf chunk draws with: the per-frame leaves, and the tables they index. Its bindings are
/// `leaf_common.wgsl`'s, 100 to 106, shared with the 3D material ([`super::world3d::LeafExtension3d`]).
#[derive(Asset, TypePath, AsBindGroup, Debug, Clone)]
pub struct LeafMaterial {
    /// Scene units per pixel (`x`); the rest unused.
    #[uniform(100)]
    pub view: Vec4,
    /// [`GpuLeaf`] per slot, in drawing order, written every frame.
    #[storage(101, read_only)]
    pub leaves: Handle<ShaderBuffer>,
    /// [`GpuLook`] per scene leaf and side.
    #[storage(102, read_only)]
    pub looks: Handle<ShaderBuffer>,
    /// [`GpuKind`] per drawing with its example's keys.
    #[storage(103, read_only)]
    pub kinds: Handle<ShaderBuffer>,
    /// The templates' vertices: (point a, point b, vertex kind, quad corner), `vec4<f32>`.
    #[storage(104, read_only)]
    pub templates: Handle<ShaderBuffer>,
    /// KL*_m, key after key, each the drawing's points (`vec2<f32>`).
    #[storage(105, read_only)]
    pub keys: Handle<ShaderBuffer>,
    /// Each posture fit's w_m A_m per frame and key: the matrix's columns, then the translation (`vec4<f32>` each).
    /// The products, not w_m and A_m: a key's affine is unbounded where its weight is near zero (see
    /// `Animation::pose_at`), the product is not.
    #[storage(106, read_only)]
    pub products: Handle<ShaderBuffer>,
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

/// The leaves' GPU data: the tables built when the scene changes, the per-frame leaf buffer, and the chunks that
/// draw them.
#[derive(Resource, Default)]
pub(super) struct LeafGpu {
    /// Per scene leaf: what drawing it needs besides its state, `None` where its keys do not fit its drawing (not
    /// drawn). One compact entry a leaf, so the per-frame pass reads no `LeafInstance`.
    slots: Vec<Option<LeafSlot>>,
    /// The tables (none before the first scene).
    tables: Option<Tables>,
    /// What the looks were last built for: units per pixel and the largest scale drawn.
    looks_for: Option<(f64, f64)>,
    looks: Handle<ShaderBuffer>,
    /// The per-frame leaf buffer and its size in slots (a multiple of [`CHUNK_LEAVES`]).
    leaves: Handle<ShaderBuffer>,
    capacity: u32,
    material: Handle<LeafMaterial>,
    mesh: Handle<Mesh>,
    chunks: Vec<Entity>,
    /// Chunks this frame's leaves fill.
    drawn_chunks: u32,
    /// Scene units per pixel the looks were built for.
    unit: f64,
    /// Counts the changes of any buffer handle or the mesh: a material binding them must be made anew.
    generation: u64,
    /// Scratch, by rank: this frame's leaves and the frame stamp that says a rank is drawn.
    staged: Vec<GpuLeaf>,
    stamp: Vec<u32>,
    frame: u32,
    /// This frame's bytes for the leaf buffer (the drawn chunks' slots, in drawing order), and whether they are
    /// new since the render world last took them ([`LeafUpload`]).
    upload: Vec<u8>,
    upload_ready: bool,
    /// With [`PoseDetail::Gpu`]: the placement pass's side (the CPU then writes no `GpuLeaf`), scratch for the
    /// scene leaf out at each rank (index + 1, 0 for none), the largest scale out and the earliest start.
    place: Option<super::place::GpuPlace>,
    by_rank: Vec<u32>,
    largest_out: f64,
    earliest_out: f64,
}

/// The render world's side of the leaf buffer: the bytes handed over at extraction and the buffer they go to. The
/// two worlds swap their byte buffers, so neither allocates a frame, and only the slots of the chunks drawn are
/// written (the buffer grows by doubling; the rest of it is never drawn).
#[derive(Resource, Default)]
struct LeafUpload {
    buffer: AssetId<ShaderBuffer>,
    bytes: Vec<u8>,
}

/// Takes this frame's leaf bytes from the main world (and gives it last frame's buffer to fill next).
fn extract_leaf_upload(mut main: ResMut<MainWorld>, mut upload: ResMut<LeafUpload>) {
    let upload = &mut *upload;
    match main.get_resource_mut::<LeafGpu>() {
        Some(mut gpu) if gpu.upload_ready => {
            gpu.upload_ready = false;
            upload.buffer = gpu.leaves.id();
            std::mem::swap(&mut gpu.upload, &mut upload.bytes);
        }
        _ => upload.bytes.clear(),
    }
}

/// Writes the leaf bytes into the leaf buffer, once its asset is on the GPU (the frame it is made, after the
/// render assets are prepared).
fn write_leaf_upload(upload: Res<LeafUpload>, buffers: Res<RenderAssets<GpuShaderBuffer>>, queue: Res<RenderQueue>) {
    if upload.bytes.is_empty() {
        return;
    }
    if let Some(gpu) = buffers.get(upload.buffer)
        && upload.bytes.len() as u64 <= gpu.buffer.size()
    {
        queue.write_buffer(&gpu.buffer, 0, &upload.bytes);
    }
}

/// A drawn scene leaf's fixed part: its kind, its place in the drawing order (`render::raster`'s: far, small leaves
/// first, ties in scene order) and its scale.
#[derive(Debug, Clone, Copy)]
struct LeafSlot {
    kind: u32,
    rank: u32,
    scale: f64,
}

/// Set by the 3D runtime ([`super::world3d::LeafSong3dPlugin`]): it draws the leaves from [`LeafGpu`]'s buffers,
/// so `draw_leaves` writes them but spawns no 2D chunks.
#[derive(Resource, Debug, Default)]
pub(super) struct Draw3d;

/// What the 3D runtime binds of [`LeafGpu`]: the same buffers and chunk mesh the 2D material binds.
pub(super) struct SharedGpu<'a> {
    pub leaves: &'a Handle<ShaderBuffer>,
    pub looks: &'a Handle<ShaderBuffer>,
    pub kinds: &'a Handle<ShaderBuffer>,
    pub templates: &'a Handle<ShaderBuffer>,
    pub keys: &'a Handle<ShaderBuffer>,
    pub products: &'a Handle<ShaderBuffer>,
    pub mesh: &'a Handle<Mesh>,
    /// Scene units per pixel of the 2D view (the looks' line widths were made for it).
    pub unit: f64,
    /// Chunks of [`CHUNK_LEAVES`] slots this frame's leaves fill.
    pub chunks: u32,
    /// Changes whenever a handle above does.
    pub generation: u64,
}

impl LeafGpu {
    /// The leaf buffer the drawn chunks read.
    pub(super) fn leaf_buffer(&self) -> AssetId<ShaderBuffer> {
        self.leaves.id()
    }

    /// The leaf buffer's handle.
    #[cfg(test)]
    pub(super) fn leaf_handle(&self) -> Handle<ShaderBuffer> {
        self.leaves.clone()
    }

    /// The placement pass's side, with [`PoseDetail::Gpu`].
    pub(super) fn place_mut(&mut self) -> Option<&mut super::place::GpuPlace> {
        self.place.as_mut()
    }

    /// The buffers and mesh, once a scene's tables are built.
    pub(super) fn shared(&self) -> Option<SharedGpu<'_>> {
        let t = self.tables.as_ref()?;
        Some(SharedGpu {
            leaves: &self.leaves,
            looks: &self.looks,
            kinds: &t.kinds,
            templates: &t.templates,
            keys: &t.keys,
            products: &t.products,
            mesh: &self.mesh,
            unit: self.unit,
            chunks: self.drawn_chunks,
            generation: self.generation,
        })
    }
}

/// The tables shared by every leaf of a scene, uploaded once.
struct Tables {
    kinds: Handle<ShaderBuffer>,
    templates: Handle<ShaderBuffer>,
    keys: Handle<ShaderBuffer>,
    products: Handle<ShaderBuffer>,
}

impl Plugin for LeafSongWindowPlugin {
    fn build(&self, app: &mut App) {
        // The tables' bindings, the pose and the colour, which leaf.wgsl and leaf3d.wgsl import.
        load_shader_library!(app, "leaf_common.wgsl");
        embedded_asset!(app, "leaf.wgsl");
        embedded_asset!(app, "sky.wgsl");
        embedded_asset!(app, "place.wgsl");
        super::place::add_render_systems(app);
        app.add_plugins((
            Material2dPlugin::<LeafMaterial>::default(),
            Material2dPlugin::<SkyMaterial>::default(),
        ))
        .init_resource::<Playback>()
        .init_resource::<LeafGpu>()
        .add_systems(
            Update,
            (
                play_music.run_if(resource_exists_and_changed::<ActiveScene>),
                drive_clock,
            )
                .chain()
                .before(LeafSongSet::Clock)
                .run_if(resource_exists::<ActiveScene>),
        )
        .add_systems(
            Update,
            draw_leaves
                .in_set(LeafSongSet::Draw)
                .run_if(resource_exists::<ActiveScene>),
        );
        if self.camera {
            app.add_systems(
                Update,
                fit_camera
                    .before(LeafSongSet::Clock)
                    .run_if(resource_exists_and_changed::<ActiveScene>),
            );
        }
        if let Some(render_app) = app.get_sub_app_mut(RenderApp) {
            render_app
                .init_resource::<LeafUpload>()
                .add_systems(ExtractSchedule, extract_leaf_upload)
                .add_systems(Render, write_leaf_upload.in_set(RenderSystems::PrepareResources));
        }
    }
}

/// sRGB 0-255 to 0-1, with `w` in the fourth channel.
fn srgb(c: Rgb, w: f32) -> Vec4 {
    Vec4::new(c.0 as f32 / 255.0, c.1 as f32 / 255.0, c.2 as f32 / 255.0, w)
}

/// Frames the canvas and paints its sky (`render::raster::draw_frame`'s gradient) on a quad behind the leaves.
fn fit_camera(
    scene: Res<ActiveScene>,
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
    scene: Res<ActiveScene>,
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

/// A drawing's template, in `render::raster::draw_leaf`'s order (later triangles blend over earlier ones): the
/// blade (its rest outline triangulated by ear clipping, or where that fails a fan from the midrib's middle), then
/// a quad per segment of the edge (closed), the stalk (its points, then the midrib's base), the midrib and each
/// vein. A triangle list; each vertex names points of the drawing, not positions: (point a, point b, vertex kind,
/// quad corner: 2 x along + side), which `leaf.wgsl` poses.
fn leaf_template(drawing: &LeafDrawing) -> Vec<[f32; 4]> {
    let parts = drawing.parts;
    let mut out: Vec<[f32; 4]> = Vec::new();
    let (base, tip) = (parts.midrib.0, parts.midrib.1.saturating_sub(1));
    let outline = crate::leaf::outline_indices(&parts);
    let n = outline.len();
    let fill = |i: usize| [i as f32, i as f32, FILL, 0.0];
    let rest: Vec<DVec2> = outline.iter().map(|&i| drawing.points[i]).collect();
    match ear_clip(&rest) {
        Some(triangles) => {
            for t in triangles {
                out.extend(t.map(|k| fill(outline[k])));
            }
        }
        None => {
            for k in 0..n {
                out.extend([
                    [base as f32, tip as f32, CENTRE, 0.0],
                    fill(outline[k]),
                    fill(outline[(k + 1) % n]),
                ]);
            }
        }
    }
    let mut segment = |a: usize, b: usize, kind: f32| {
        // Corners 0 (a, right), 1 (a, left), 2 (b, right), 3 (b, left): two triangles.
        out.extend([0.0, 2.0, 1.0, 1.0, 2.0, 3.0].map(|corner| [a as f32, b as f32, kind, corner]));
    };
    for k in 0..n {
        segment(outline[k], outline[(k + 1) % n], EDGE);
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
    out
}

/// The mesh every chunk draws: [`CHUNK_LEAVES`] slots of `vertices` each, a vertex's position its (slot, vertex)
/// and nothing else (`leaf.wgsl` pulls the rest from the tables).
fn chunk_mesh(vertices: u32) -> Mesh {
    let positions: Vec<[f32; 3]> = (0..CHUNK_LEAVES)
        .flat_map(|slot| (0..vertices).map(move |j| [slot as f32, j as f32, 0.0]))
        .collect();
    let mut mesh = Mesh::new(PrimitiveTopology::TriangleList, RenderAssetUsages::RENDER_WORLD);
    mesh.insert_attribute(Mesh::ATTRIBUTE_POSITION, positions);
    mesh
}

/// A storage buffer holding `items` (at least one, zeroed: an empty binding is not valid).
fn storage<T: Pod + Zeroable>(items: &[T], usage: RenderAssetUsages) -> ShaderBuffer {
    let one = [T::zeroed()];
    let items = if items.is_empty() { &one[..] } else { items };
    ShaderBuffer::new(bytemuck::cast_slice(items), usage)
}

/// Whether `retarget`'s keys fit `drawing`: every point the template names exists in every key.
fn keys_fit(retarget: &Retarget, drawing: &LeafDrawing) -> bool {
    let points = retarget.keys.first().map_or(0, Vec::len);
    let parts = drawing.parts;
    let needed = parts.margin.1.max(drawing.veins.iter().map(|v| v.1).max().unwrap_or(0));
    points >= needed
        && drawing.points.len() >= needed
        && parts.midrib.1 > parts.midrib.0
        && !retarget.keys.is_empty()
        && retarget.keys.iter().all(|k| k.len() == points)
}

/// The tables of a scene's leaves, as they go up to the GPU.
#[derive(Debug, Default)]
struct TableData {
    kinds: Vec<GpuKind>,
    templates: Vec<[f32; 4]>,
    keys: Vec<[f32; 2]>,
    products: Vec<[f32; 4]>,
    /// Per scene leaf: its kind, `None` where its keys do not fit its drawing.
    kind_of: Vec<Option<u32>>,
    /// Per scene leaf: its place in the drawing order.
    rank: Vec<u32>,
}

impl TableData {
    /// One kind per drawing with its example's keys: each kind's template, keys and its posture fit's products,
    /// and the drawing order (`render::raster`'s: far, small leaves first, ties in scene order).
    fn of(scene: &ActiveScene) -> Self {
        let leaves = &scene.leaves.leaves;
        let mut t = TableData::default();
        // Kinds by (retarget, posture fit), and fits by posture fit: shared by pointer, as the scene shares them.
        let mut kind_index: HashMap<(usize, usize), Option<u32>> = HashMap::new();
        let mut fit_at: HashMap<usize, (u32, u32, u32)> = HashMap::new();
        for (index, instance) in leaves.iter().enumerate() {
            let animation = &instance.animation;
            let id = (
                Arc::as_ptr(&animation.leaf) as usize,
                Arc::as_ptr(&animation.posture) as usize,
            );
            let kind = *kind_index.entry(id).or_insert_with(|| {
                let retarget = &animation.leaf;
                if !keys_fit(retarget, &instance.drawing) {
                    warn_once!(
                        "leafsong: a leaf's keys do not fit its drawing {:?}; not drawn",
                        instance.drawing.name
                    );
                    return None;
                }
                let products = &mut t.products;
                let (products_at, frames, stride) = *fit_at.entry(id.1).or_insert_with(|| {
                    let at = products.len() as u32 / 2;
                    let frames = &animation.posture.frames;
                    // Every frame gets the fit's key count: a frame with fewer keys (none the fit makes) blends zeros.
                    let m = frames
                        .iter()
                        .map(|f| f.weights.len().min(f.affines.len()))
                        .max()
                        .unwrap_or(0);
                    for f in frames {
                        for j in 0..m {
                            let (w, a) = match (f.weights.get(j), f.affines.get(j)) {
                                (Some(&w), Some(a)) => (w, *a),
                                _ => (0.0, DAffine2::ZERO),
                            };
                            let (x, y, p) = (a.matrix2.x_axis * w, a.matrix2.y_axis * w, a.translation * w);
                            products.push([x.x as f32, x.y as f32, y.x as f32, y.y as f32]);
                            products.push([p.x as f32, p.y as f32, 0.0, 0.0]);
                        }
                    }
                    (at, frames.len() as u32, m as u32)
                });
                let template = leaf_template(&instance.drawing);
                let parts = instance.drawing.parts;
                t.kinds.push(GpuKind {
                    template_at: t.templates.len() as u32,
                    vertices: template.len() as u32,
                    points: retarget.keys[0].len() as u32,
                    keys_at: t.keys.len() as u32,
                    keys: (retarget.keys.len() as u32).min(stride),
                    base: parts.midrib.0 as u32,
                    tip: parts.midrib.1.saturating_sub(1) as u32,
                    products_at,
                    frames,
                    stride,
                    _pad: [0; 2],
                });
                t.templates.extend(template);
                t.keys
                    .extend(retarget.keys.iter().flatten().map(|p| [p.x as f32, p.y as f32]));
                Some(t.kinds.len() as u32 - 1)
            });
            // A GpuLeaf's look names at most GPU_LEAF_LIMIT scene leaves: the rest are not drawn (said once).
            if index == GPU_LEAF_LIMIT {
                warn_once!("leafsong: the window draws at most {GPU_LEAF_LIMIT} scene leaves; the rest are not drawn");
            }
            t.kind_of.push(kind.filter(|_| index < GPU_LEAF_LIMIT));
        }
        let mut order: Vec<usize> = (0..leaves.len()).collect();
        order.sort_by(|&a, &b| {
            leaves[a]
                .animation
                .scale
                .total_cmp(&leaves[b].animation.scale)
                .then(a.cmp(&b))
        });
        t.rank = vec![0; leaves.len()];
        for (rank, &i) in order.iter().enumerate() {
            t.rank[i] = rank as u32;
        }
        t
    }
}

/// What a leaf writes each frame: its state and side as the GPU reads them.
fn gpu_leaf(leaf: &Leaf, scale: f64, state: &LeafState, shade: &LeafShade) -> GpuLeaf {
    let place = state.blend.placement(scale);
    let origin = state.pose.origin;
    let look = 2 * leaf.index as u32 + u32::from(shade.side == super::LeafSide::Back);
    GpuLeaf {
        place: [
            place.x_axis.x as f32,
            place.x_axis.y as f32,
            place.y_axis.x as f32,
            place.y_axis.y as f32,
        ],
        origin: [origin.x as f32, origin.y as f32],
        frame: state.blend.frame as f32,
        look: GpuLeaf::look_and_opacity(look, state.opacity),
    }
}

impl LeafGpu {
    /// Builds and uploads the tables of a scene's leaves, and the chunks' mesh.
    fn build(&mut self, scene: &ActiveScene, buffers: &mut Assets<ShaderBuffer>, meshes: &mut Assets<Mesh>) {
        let t = TableData::of(scene);
        let n = scene.leaves.leaves.len();
        self.staged = vec![GpuLeaf::default(); n];
        self.stamp = vec![0; n];
        // Every slot holds the largest template.
        let slot_vertices = t.kinds.iter().map(|k| k.vertices).max().unwrap_or(0);
        let statics = RenderAssetUsages::RENDER_WORLD;
        self.tables = Some(Tables {
            kinds: buffers.add(storage(&t.kinds, statics)),
            templates: buffers.add(storage(&t.templates, statics)),
            keys: buffers.add(storage(&t.keys, statics)),
            products: buffers.add(storage(&t.products, statics)),
        });
        self.slots = LeafGpu::slots_of(&t, scene);
        self.mesh = meshes.add(chunk_mesh(slot_vertices));
        self.looks_for = None;
        self.capacity = 0;
    }

    /// Each scene leaf's slot: its kind, rank and scale (`None` where it is not drawn).
    fn slots_of(t: &TableData, scene: &ActiveScene) -> Vec<Option<LeafSlot>> {
        let leaves = &scene.leaves.leaves;
        (0..leaves.len())
            .map(|i| {
                t.kind_of[i].map(|kind| LeafSlot {
                    kind,
                    rank: t.rank[i],
                    scale: leaves[i].animation.scale,
                })
            })
            .collect()
    }

    /// Both sides' looks of every scene leaf, for `unit` scene units per pixel and the largest scale drawn; with
    /// `hazed` false none is hazed by its scale (in 3D distance is the world's: every leaf is as near as the largest).
    fn looks(&self, scene: &ActiveScene, unit: f64, max_scale: f64, hazed: bool) -> Vec<GpuLook> {
        let haze = Sky::new(scene.canvas.background).bottom;
        let half = |px: f32| px * 0.5 * unit as f32;
        let mut looks = Vec::with_capacity(2 * scene.leaves.leaves.len());
        for (index, instance) in scene.leaves.leaves.iter().enumerate() {
            let kind = self
                .slots
                .get(index)
                .copied()
                .flatten()
                .map_or(u32::MAX, |slot| slot.kind);
            let ids = [kind, instance.group as u32, (index % 16) as u32, 0];
            let scale = instance.animation.scale;
            let lines = LeafLines::new(1.0 / unit, scale);
            for flipped in [false, true] {
                let near = if hazed { nearness(scale, max_scale) } else { 1.0 };
                let look = LeafLook::new(side_color(instance.color, flipped), haze, near);
                let gradient = if look.gradient_base == look.gradient_tip {
                    0.0
                } else {
                    1.0
                };
                looks.push(GpuLook {
                    base: srgb(look.base, 0.0).to_array(),
                    gradient_base: srgb(look.gradient_base, gradient).to_array(),
                    gradient_tip: srgb(look.gradient_tip, 0.0).to_array(),
                    edge: srgb(look.edge, half(lines.edge)).to_array(),
                    stalk: srgb(look.stalk, half(lines.stalk)).to_array(),
                    midrib: srgb(look.midrib, half(lines.midrib)).to_array(),
                    vein: srgb(look.vein, half(lines.vein)).to_array(),
                    ids,
                });
            }
        }
        looks
    }
}

/// Scene units per pixel of the window showing `canvas` (the camera fits its height to the view).
fn units_per_pixel(canvas: &Canvas, window: Option<&Window>) -> f64 {
    let rows = window.map_or(canvas.size.1, |w| w.resolution.physical_height()).max(1);
    canvas.view_height / rows as f64
}

/// What `draw_leaves` reads to place the leaves on the GPU ([`PoseDetail::Gpu`]): the clock, the wind, and whether
/// leaves came, went or changed.
#[derive(SystemParam)]
pub(super) struct PlacedOnGpu<'w, 's> {
    detail: ResMut<'w, PoseDetail>,
    clock: Res<'w, MusicClock>,
    wind: Res<'w, WindHistory>,
    added: Query<'w, 's, (), Changed<Leaf>>,
    removed: RemovedComponents<'w, 's, Leaf>,
    /// Whether the GPU can run the placement pass (the app without a render world has no such flag).
    health: Option<Res<'w, super::place::PlaceHealth>>,
}

/// What `draw_leaves` reads of a leaf entity.
type DrawnLeaf = (&'static Leaf, &'static LeafState, &'static LeafShade);

/// One thread's share of a frame's leaves: each leaf's rank and `GpuLeaf`, and the largest scale among them.
type DrawBatch = (Vec<(u32, GpuLeaf)>, f64);

/// A chunk of leaf slots: `MeshTag` holds its first slot.
#[derive(Component, Debug, Clone, Copy)]
pub struct LeafChunk;

/// Writes every drawn leaf's [`GpuLeaf`], in drawing order, into the one leaf buffer, and keeps one chunk entity
/// per [`CHUNK_LEAVES`] of them.
#[allow(clippy::too_many_arguments)]
pub(super) fn draw_leaves(
    scene: Res<ActiveScene>,
    draw3d: Option<Res<Draw3d>>,
    leaves: Query<DrawnLeaf>,
    placed: PlacedOnGpu,
    windows: Query<&Window, With<PrimaryWindow>>,
    mut gpu: ResMut<LeafGpu>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut buffers: ResMut<Assets<ShaderBuffer>>,
    mut materials: ResMut<Assets<LeafMaterial>>,
    mut batches: Local<Parallel<DrawBatch>>,
    mut commands: Commands,
) {
    let gpu = &mut *gpu;
    let mut rebuilt = false;
    let PlacedOnGpu {
        mut detail,
        clock,
        wind,
        added,
        mut removed,
        health,
    } = placed;
    if scene.is_changed() || gpu.tables.is_none() {
        gpu.build(&scene, &mut buffers, &mut meshes);
        rebuilt = true;
    }
    if *detail == PoseDetail::Gpu && health.is_some_and(|h| h.failed()) {
        warn!("leafsong: this GPU cannot run the placement pass; the CPU places the leaves");
        *detail = PoseDetail::Placement;
    }
    if *detail != PoseDetail::Gpu {
        gpu.place = None;
    } else if rebuilt || gpu.place.is_none() {
        match super::place::GpuPlace::build(&scene.leaves, &mut buffers) {
            Ok(place) => gpu.place = Some(place),
            Err(e) => {
                warn!("leafsong: the GPU cannot place this scene's leaves ({e}); the CPU places them");
                *detail = PoseDetail::Placement;
                gpu.place = None;
            }
        }
    }
    gpu.frame = gpu.frame.wrapping_add(1).max(1);
    let (frame, mut drawn, mut max_scale) = (gpu.frame, 0u32, 1e-9f64);
    if let Some(place) = gpu.place.as_mut() {
        // The leaves out, by rank (drawing order): found again only when leaves came, went or changed.
        let leaves_changed = !added.is_empty() || removed.read().count() > 0;
        if rebuilt || leaves_changed || place.count() == 0 {
            let (slots, by_rank) = (&gpu.slots, &mut gpu.by_rank);
            by_rank.clear();
            by_rank.resize(slots.len(), 0);
            let (mut largest, mut earliest) = (1e-9f64, f64::INFINITY);
            for (leaf, _, _) in &leaves {
                if let Some(&Some(slot)) = slots.get(leaf.index) {
                    by_rank[slot.rank as usize] = leaf.index as u32 + 1;
                    largest = largest.max(slot.scale);
                    if let Some(instance) = scene.leaves.leaves.get(leaf.index) {
                        earliest = earliest.min(instance.animation.start);
                    }
                }
            }
            gpu.largest_out = largest;
            gpu.earliest_out = earliest;
            place.set_slots(by_rank.iter().filter(|i| **i != 0).map(|i| i - 1), &mut buffers);
        }
        drawn = place.count() as u32;
        max_scale = gpu.largest_out;
    } else {
        let slots = &gpu.slots;
        // Each leaf's GpuLeaf in parallel batches, then put in drawing order by rank. The thread's batch is looked
        // up once per batch of leaves, not once a leaf.
        leaves.par_iter().for_each_init(
            || batches.borrow_local_mut(),
            |batch, (leaf, state, shade)| {
                let Some(&Some(slot)) = slots.get(leaf.index) else {
                    return;
                };
                let (batch, max_scale) = &mut **batch;
                batch.push((slot.rank, gpu_leaf(leaf, slot.scale, state, shade)));
                *max_scale = max_scale.max(slot.scale);
            },
        );
        for (batch, batch_max) in batches.iter_mut() {
            max_scale = max_scale.max(std::mem::take(batch_max));
            drawn += batch.len() as u32;
            for (rank, written) in batch.drain(..) {
                gpu.staged[rank as usize] = written;
                gpu.stamp[rank as usize] = frame;
            }
        }
    }
    let unit = units_per_pixel(&scene.canvas, windows.single().ok());
    let mut new_material = rebuilt;
    // The looks depend on the largest leaf only through the 2D haze: in 3D a leaf spawning or landing must not
    // rebuild them (and every chunk's material with them).
    let hazed = draw3d.is_none();
    let looks_for = (unit, if hazed { max_scale } else { 0.0 });
    if gpu.looks_for != Some(looks_for) {
        gpu.looks_for = Some(looks_for);
        let looks = gpu.looks(&scene, unit, max_scale, hazed);
        gpu.looks = buffers.add(storage(&looks, RenderAssetUsages::RENDER_WORLD));
        new_material = true;
    }
    // Room for every drawn leaf in whole chunks, grown by doubling: a buffer of a new size is a new binding.
    let chunks = drawn.div_ceil(CHUNK_LEAVES);
    if chunks * CHUNK_LEAVES > gpu.capacity {
        gpu.capacity = (chunks * CHUNK_LEAVES).next_power_of_two().max(CHUNK_LEAVES);
        // Zeroed on the GPU (wgpu clears new buffers): an empty slot.
        let size = gpu.capacity as usize * std::mem::size_of::<GpuLeaf>();
        gpu.leaves = buffers.add(ShaderBuffer::with_size(size, RenderAssetUsages::RENDER_WORLD));
        new_material = true;
    }
    if let Some(place) = gpu.place.as_mut() {
        // The pass writes the drawn chunks' slots itself, empty past the leaves out.
        place.set_time(
            clock.now(),
            &wind,
            gpu.earliest_out,
            chunks * CHUNK_LEAVES,
            &mut buffers,
        );
    } else {
        let size = std::mem::size_of::<GpuLeaf>();
        // The drawn chunks' slots: the drawn leaves in drawing order, then zeros (an empty slot) to the chunk's
        // end. Each run of ranks drawn this frame in one copy (with every leaf out, one run).
        let data = &mut gpu.upload;
        data.clear();
        let mut rank = 0;
        while rank < gpu.stamp.len() {
            let start = rank + gpu.stamp[rank..].iter().take_while(|s| **s != frame).count();
            let end = start + gpu.stamp[start..].iter().take_while(|s| **s == frame).count();
            data.extend_from_slice(bytemuck::cast_slice(&gpu.staged[start..end]));
            rank = end;
        }
        data.resize((chunks * CHUNK_LEAVES) as usize * size, 0);
        gpu.upload_ready = true;
    }
    gpu.drawn_chunks = chunks;
    gpu.unit = unit;
    if new_material {
        gpu.generation += 1;
    }
    if draw3d.is_some() {
        // The 3D runtime draws these buffers with its own chunks.
        return;
    }
    if new_material && let Some(tables) = &gpu.tables {
        gpu.material = materials.add(LeafMaterial {
            view: Vec4::new(unit as f32, 0.0, 0.0, 0.0),
            leaves: gpu.leaves.clone(),
            looks: gpu.looks.clone(),
            kinds: tables.kinds.clone(),
            templates: tables.templates.clone(),
            keys: tables.keys.clone(),
            products: tables.products.clone(),
        });
        for &chunk in &gpu.chunks {
            commands
                .entity(chunk)
                .insert((Mesh2d(gpu.mesh.clone()), MeshMaterial2d(gpu.material.clone())));
        }
    }
    while gpu.chunks.len() > chunks as usize {
        if let Some(chunk) = gpu.chunks.pop() {
            commands.entity(chunk).despawn();
        }
    }
    while gpu.chunks.len() < chunks as usize {
        let k = gpu.chunks.len() as u32;
        let chunk = commands
            .spawn((
                LeafChunk,
                Mesh2d(gpu.mesh.clone()),
                MeshMaterial2d(gpu.material.clone()),
                MeshTag(k * CHUNK_LEAVES),
                // Chunks in slot order; the sky is far behind.
                Transform::from_xyz(0.0, 0.0, k as f32 * 1e-3),
                // The mesh's positions are slot and vertex numbers; the shader places the leaves.
                NoFrustumCulling,
            ))
            .id();
        gpu.chunks.push(chunk);
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;
    use crate::scene::Scene;

    /// `leaf.wgsl`'s `posed`, in the same f32 arithmetic: point `i` of a slot's leaf from the tables.
    fn shader_point(t: &TableData, kind: u32, leaf: &GpuLeaf, i: u32) -> Vec2 {
        let kind = t.kinds[kind as usize];
        let last = kind.frames.max(1) - 1;
        let f = leaf.frame.clamp(0.0, last as f32);
        let k = (f.floor() as u32).min(last.max(1) - 1);
        let u = f - k as f32;
        let k1 = (k + 1).min(last);
        let mut s = Vec2::ZERO;
        for m in 0..kind.keys {
            let p = (2 * (kind.products_at + k * kind.stride + m)) as usize;
            let q = (2 * (kind.products_at + k1 * kind.stride + m)) as usize;
            let mix = |a: [f32; 4], b: [f32; 4]| Vec4::from(a).lerp(Vec4::from(b), u);
            let (l, tr) = (
                mix(t.products[p], t.products[q]),
                mix(t.products[p + 1], t.products[q + 1]),
            );
            let key = Vec2::from(t.keys[(kind.keys_at + m * kind.points + i) as usize]);
            s += Vec2::new(l.x * key.x + l.z * key.y + tr.x, l.y * key.x + l.w * key.y + tr.y);
        }
        let pl = leaf.place;
        Vec2::from(leaf.origin) + Vec2::new(pl[0] * s.x + pl[2] * s.y, pl[1] * s.x + pl[3] * s.y)
    }

    /// `leaf_common.wgsl`'s `unpack_leaf`: the leaf's look, opacity and its look's kind, group and lift.
    fn unpack(leaf: &GpuLeaf, looks: &[GpuLook]) -> (u32, f32, Option<(u32, u32, f32)>) {
        let (look, opacity) = (leaf.look & 0xff_ffff, (leaf.look >> 24) as f32 / 255.0);
        let ids = (opacity > 0.0)
            .then(|| looks.get(look as usize))
            .flatten()
            .map(|l| (l.ids[0], l.ids[1], l.ids[2] as f32 * LIFT_STEP));
        (look, opacity, ids)
    }

    #[test]
    fn a_leaf_packs_its_look_with_its_opacity() {
        for look in [0u32, 1, 2, 77, 199_999, (2 * GPU_LEAF_LIMIT - 1) as u32] {
            for k in 0..=1000 {
                let opacity = k as f64 / 1000.0;
                let packed = GpuLeaf::look_and_opacity(look, opacity);
                assert_eq!(packed & 0xff_ffff, look);
                let back = (packed >> 24) as f64 / 255.0;
                assert!(
                    (back - opacity).abs() <= 0.5 / 255.0 + 1e-12,
                    "{opacity} came back as {back}"
                );
                // Only a leaf faded all but out draws nothing.
                assert_eq!(packed >> 24 == 0, opacity < 0.5 / 255.0, "{opacity}");
            }
            assert_eq!(GpuLeaf::look_and_opacity(look, 7.0) >> 24, 255);
            assert_eq!(GpuLeaf::look_and_opacity(look, -1.0) >> 24, 0);
            assert_eq!(GpuLeaf::look_and_opacity(look, f64::NAN) >> 24, 0);
        }
        // The shader's lift step is this one.
        let shader = include_str!("leaf_common.wgsl");
        assert_eq!(LIFT_STEP, 2e-3);
        assert!(
            shader.contains("const LIFT_STEP: f32 = 2e-3;"),
            "leaf_common.wgsl's LIFT_STEP"
        );
    }

    fn handle(text: &str, name: &str) -> ActiveScene {
        let scene = Scene::parse(text, Path::new(name)).expect("scene parses");
        ActiveScene::build(&scene, Path::new("scenes")).expect("scene builds")
    }

    /// Every point a template names, posed from the tables as the shader poses it, is the core's point
    /// (`Animation::pose_into`), for every leaf of two scenes (one with squash-and-stretch) at times between frames.
    #[test]
    fn the_tables_pose_every_leaf_as_the_core_does() {
        let dense = include_str!("../../tests/common/dense_500.ron");
        let stretched = dense.replace("scale: (0.6, 1.2)),", "scale: (0.6, 1.2), stretch: Some(1.4)),");
        assert_ne!(dense, stretched, "the stretch reached the scene");
        for (text, name) in [(dense.to_string(), "dense"), (stretched, "stretched")] {
            let scene = handle(&text, name);
            let t = TableData::of(&scene);
            assert_eq!(t.kinds.len(), 3, "{name}: one kind per drawing with its example's keys");
            let gpu = LeafGpu {
                slots: LeafGpu::slots_of(&t, &scene),
                ..default()
            };
            let looks = gpu.looks(&scene, 1.0 / 60.0, 1.2, true);
            let mut worst = 0.0f32;
            let mut checked = 0usize;
            for (index, instance) in scene.leaves.leaves.iter().enumerate() {
                let kind = t.kind_of[index].expect("every built-in leaf's keys fit its drawing");
                let k = t.kinds[kind as usize];
                let animation = &instance.animation;
                for time in [0.37, 2.9, 7.77, animation.end() - 0.01] {
                    let state = LeafState::posed(animation, time, true);
                    let shade = LeafShade::of(instance.color, &state.pose);
                    let leaf = gpu_leaf(&Leaf { index, group: 0 }, animation.scale, &state, &shade);
                    // The kind, group and lift the shader finds through the leaf's look.
                    let (look, opacity, ids) = unpack(&leaf, &looks);
                    let back = u32::from(shade.side == crate::plugin::LeafSide::Back);
                    assert_eq!((look, opacity), (2 * index as u32 + back, 1.0), "{name}: leaf {index}");
                    let lift = (index % 16) as f32 * LIFT_STEP;
                    assert_eq!(
                        ids,
                        Some((kind, instance.group as u32, lift)),
                        "{name}: leaf {index}'s look"
                    );
                    let size = animation.scale as f32;
                    for v in &t.templates[k.template_at as usize..(k.template_at + k.vertices) as usize] {
                        for i in [v[0], v[1]] {
                            let i = i as u32;
                            assert!(i < k.points, "{name}: a template names point {i} of {}", k.points);
                            let core = state.pose.points[i as usize].as_vec2();
                            let gpu = shader_point(&t, kind, &leaf, i);
                            worst = worst.max((gpu - core).length() / size);
                            checked += 1;
                        }
                    }
                }
            }
            // f32 against f64 on points a few units from the origin: far below a pixel (1/60 of a unit here).
            assert!(
                worst < 1e-4,
                "{name}: the GPU's points are off the core's by {worst} leaf lengths"
            );
            assert!(checked > 100_000, "{name}: {checked} points checked");
        }
    }

    /// A template is whole triangles whose blade covers the drawing's rest outline exactly once.
    #[test]
    fn every_template_fills_its_outline() {
        let scene = handle(include_str!("../../tests/common/dense_500.ron"), "dense");
        let mut seen = std::collections::HashSet::new();
        for instance in &scene.leaves.leaves {
            let drawing = &instance.drawing;
            if !seen.insert(Arc::as_ptr(drawing)) {
                continue;
            }
            let template = leaf_template(drawing);
            assert_eq!(template.len() % 3, 0, "{}: whole triangles", drawing.name);
            let point = |v: &[f32; 4]| drawing.points[v[0] as usize];
            let fill: f64 = template
                .chunks(3)
                .filter(|t| t.iter().all(|v| v[2] == FILL))
                .map(|t| {
                    0.5 * (point(&t[1]) - point(&t[0]))
                        .perp_dot(point(&t[2]) - point(&t[0]))
                        .abs()
                })
                .sum();
            let outline: Vec<DVec2> = crate::leaf::outline_indices(&drawing.parts)
                .iter()
                .map(|&i| drawing.points[i])
                .collect();
            let area = 0.5
                * (0..outline.len())
                    .map(|k| outline[k].perp_dot(outline[(k + 1) % outline.len()]))
                    .sum::<f64>()
                    .abs();
            assert!(
                (fill - area).abs() <= 1e-9 * area.max(1.0),
                "{}: the blade's triangles cover {fill}, the outline {area}",
                drawing.name
            );
        }
    }
}
