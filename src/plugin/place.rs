//! The leaves placed on the GPU ([`PoseDetail::Gpu`](super::PoseDetail::Gpu), feature `window`): a compute pass
//! (`place.wgsl`) writes every drawn slot's [`GpuLeaf`](super::window::GpuLeaf) from the scene's placement table
//! ([`PackedPlacement`]), which goes up once per scene. Each frame the CPU hands over only the scene time and,
//! when they change, which leaves are out (in drawing order) and the wind's changes; the pass runs before the frame
//! is drawn, in the render world's `Prepare` step. The vertex and fragment shaders are those of
//! [`PoseDetail::Placement`](super::PoseDetail::Placement): only who writes the leaf buffer differs.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use bevy::asset::{AssetPath, RenderAssetUsages, embedded_path};
use bevy::prelude::*;
use bevy::render::render_asset::RenderAssets;
use bevy::render::render_resource::binding_types::{storage_buffer_read_only_sized, storage_buffer_sized};
use bevy::render::render_resource::{
    BindGroupEntries, BindGroupLayoutDescriptor, BindGroupLayoutEntries, CachedComputePipelineId, CachedPipelineState,
    CommandEncoderDescriptor, ComputePassDescriptor, ComputePipelineDescriptor, DownlevelFlags, PipelineCache,
    ShaderStages,
};
use bevy::render::renderer::{RenderAdapter, RenderDevice, RenderQueue};
use bevy::render::storage::{GpuShaderBuffer, ShaderBuffer};
use bevy::render::{ExtractSchedule, MainWorld, Render, RenderApp, RenderStartup, RenderSystems};
use bevy::shader::ShaderDefVal;

use super::WindHistory;
use glam::DVec2;

use crate::frame::packed::{PackError, PackedPlacement, split};
use crate::scene::SceneLeaves;

/// Invocations per workgroup (`place.wgsl`'s `@workgroup_size`): 65,535 workgroups, wgpu's most in one dimension,
/// then cover 16.7 million slots, past `scene::MAX_LEAVES`.
const WORKGROUP: u32 = 256;

/// The main world's side: the scene's table, the buffers the CPU writes, and what goes up this frame.
#[derive(Default)]
pub(super) struct GpuPlace {
    table: Handle<ShaderBuffer>,
    slots: Handle<ShaderBuffer>,
    slot_capacity: usize,
    wind: Handle<ShaderBuffer>,
    wind_capacity: usize,
    params: Handle<ShaderBuffer>,
    /// The wind changes last uploaded, their epoch (the first one's time), and what they were made from: the
    /// first change uploaded, the history's length and its last change.
    wind_sent: Vec<[f32; 4]>,
    wind_epoch: f64,
    wind_key: Option<WindKey>,
    /// The slots' scene leaves, in drawing order, and how many times the list and the wind rows changed: the
    /// render world writes a buffer again until it has written the latest (its asset may not be on the GPU yet).
    slot_list: Vec<u32>,
    slots_version: u64,
    wind_version: u64,
    /// This frame's parameters (`place.wgsl`'s `Params`).
    params_now: [u32; 8],
}

impl GpuPlace {
    /// The table of `leaves`, uploaded (`None` and the reason where the GPU cannot place them).
    pub(super) fn build(leaves: &SceneLeaves, buffers: &mut Assets<ShaderBuffer>) -> Result<Self, PackError> {
        let table = PackedPlacement::of(leaves)?;
        let statics = RenderAssetUsages::RENDER_WORLD;
        let mut rows = table.rows;
        // A binding is never empty.
        if rows.is_empty() {
            rows.push([0.0; 4]);
        }
        Ok(Self {
            table: buffers.add(ShaderBuffer::new(bytemuck::cast_slice(&rows), statics)),
            params: buffers.add(ShaderBuffer::with_size(32, statics)),
            slots_version: 1,
            wind_version: 1,
            ..default()
        })
    }

    /// Sets the leaves out this frame, in drawing order (scene leaf indices).
    pub(super) fn set_slots(&mut self, slots: impl Iterator<Item = u32>, buffers: &mut Assets<ShaderBuffer>) {
        let before = std::mem::take(&mut self.slot_list);
        self.slot_list.extend(slots);
        if self.slot_list != before || self.slot_capacity == 0 {
            self.slots_version += 1;
            if self.slot_list.len() > self.slot_capacity || self.slot_capacity == 0 {
                self.slot_capacity = self.slot_list.len().next_power_of_two().max(256);
                self.slots = buffers.add(ShaderBuffer::with_size(
                    4 * self.slot_capacity,
                    RenderAssetUsages::RENDER_WORLD,
                ));
            }
        }
    }

    /// Sets the scene time and the wind for this frame, and the slots to write (`padded`: the leaves out, then
    /// empty slots to the last drawn chunk's end). Of the wind's changes only those a leaf out can still meet go
    /// up: from the last one at or before `earliest`, the earliest start among them (the history only grows).
    pub(super) fn set_time(
        &mut self,
        now: f64,
        wind: &WindHistory,
        earliest: f64,
        padded: u32,
        buffers: &mut Assets<ShaderBuffer>,
    ) {
        let changes = wind.changes();
        let from = changes.partition_point(|c| c.at <= earliest).saturating_sub(1);
        // The history changes only by dropping its last changes and adding one: the changes uploaded are the same
        // while the first uploaded, their number and the last are, and are not rebuilt every frame.
        let key = (
            from,
            changes.len(),
            changes
                .last()
                .map(|c| [c.at.to_bits(), c.velocity.x.to_bits(), c.velocity.y.to_bits()]),
        );
        if self.wind_key != Some(key) || self.wind_capacity == 0 {
            self.wind_key = Some(key);
            // Times and displacements from the first change uploaded (the epoch), so they keep their precision
            // however late in a long session the wind changed: a leaf's drift is a difference of two of them.
            let (epoch, base) = changes
                .get(from)
                .map_or((0.0, DVec2::ZERO), |c| (c.at, c.displacement_before()));
            self.wind_epoch = epoch;
            self.wind_sent = changes[from..]
                .iter()
                .flat_map(|c| {
                    let b = c.displacement_before() - base;
                    [
                        [(c.at - epoch) as f32, c.velocity.x as f32, c.velocity.y as f32, 0.0],
                        [b.x as f32, b.y as f32, 0.0, 0.0],
                    ]
                })
                .collect();
            self.wind_version += 1;
            if self.wind_sent.len() > self.wind_capacity || self.wind_capacity == 0 {
                self.wind_capacity = self.wind_sent.len().next_power_of_two().max(2);
                self.wind = buffers.add(ShaderBuffer::with_size(
                    16 * self.wind_capacity,
                    RenderAssetUsages::RENDER_WORLD,
                ));
            }
        }
        let (hi, lo) = split(now);
        let (epoch_hi, epoch_lo) = split(self.wind_epoch);
        self.params_now = [
            hi.to_bits(),
            lo.to_bits(),
            self.slot_list.len() as u32,
            (self.wind_sent.len() / 2) as u32,
            padded.max(self.slot_list.len() as u32),
            epoch_hi.to_bits(),
            epoch_lo.to_bits(),
            0,
        ];
    }

    /// Leaves out this frame.
    pub(super) fn count(&self) -> usize {
        self.slot_list.len()
    }
}

/// The first wind change uploaded, the history's length and its last change (time and velocity, as bits).
type WindKey = (usize, usize, Option<[u64; 3]>);

/// The render world's side: the buffers' ids, the leaf buffer the pass writes, and this frame's bytes.
#[derive(Resource, Default)]
struct PlaceUpload {
    active: bool,
    table: AssetId<ShaderBuffer>,
    slots: AssetId<ShaderBuffer>,
    wind: AssetId<ShaderBuffer>,
    params: AssetId<ShaderBuffer>,
    leaves: AssetId<ShaderBuffer>,
    /// Slots the pass writes.
    padded: u32,
    params_bytes: [u32; 8],
    /// The slots' and the wind's bytes, where the render world has not yet written their latest version (by
    /// buffer and version), with the version they are and the version last written.
    slot_bytes: Vec<u8>,
    wind_bytes: Vec<u8>,
    slots_pending: (AssetId<ShaderBuffer>, u64),
    wind_pending: (AssetId<ShaderBuffer>, u64),
    slots_written: (AssetId<ShaderBuffer>, u64),
    wind_written: (AssetId<ShaderBuffer>, u64),
}

/// The compute pipeline and its layout.
#[derive(Resource)]
struct PlacePipeline {
    layout: BindGroupLayoutDescriptor,
    id: CachedComputePipelineId,
}

/// The render world's system that runs the placement pass ([`PoseDetail::Gpu`](super::PoseDetail::Gpu)), in
/// [`RenderSystems::PrepareBindGroups`]: order GPU work that reads the placed leaves after it.
#[derive(SystemSet, Debug, Clone, PartialEq, Eq, Hash)]
pub struct LeafPlacePass;

/// Set by the render world when the placement pass cannot run (a device without compute shaders, or a pipeline
/// that failed to build); the main world then has the CPU place the leaves (`PoseDetail::Placement`).
#[derive(Resource, Clone, Default)]
pub(super) struct PlaceHealth(Arc<AtomicBool>);

impl PlaceHealth {
    /// Whether the pass cannot run.
    pub(super) fn failed(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }

    fn fail(&self) {
        self.0.store(true, Ordering::Relaxed);
    }
}

/// Adds the render world's systems (called by the window plugin), and the health flag both worlds share.
pub(super) fn add_render_systems(app: &mut App) {
    let health = PlaceHealth::default();
    app.insert_resource(health.clone());
    if let Some(render_app) = app.get_sub_app_mut(RenderApp) {
        render_app
            .insert_resource(health)
            .init_resource::<PlaceUpload>()
            .add_systems(RenderStartup, init_pipeline)
            .add_systems(ExtractSchedule, extract_place)
            .add_systems(
                Render,
                (
                    write_place.in_set(RenderSystems::PrepareResources),
                    dispatch_place
                        .in_set(RenderSystems::PrepareBindGroups)
                        .in_set(LeafPlacePass),
                ),
            );
    }
}

fn init_pipeline(
    mut commands: Commands,
    cache: Res<PipelineCache>,
    assets: Res<AssetServer>,
    adapter: Res<RenderAdapter>,
    health: Res<PlaceHealth>,
) {
    // WebGL2 and some downlevel devices have no compute shaders.
    if !adapter
        .get_downlevel_capabilities()
        .flags
        .contains(DownlevelFlags::COMPUTE_SHADERS)
    {
        health.fail();
        return;
    }
    let layout = BindGroupLayoutDescriptor::new(
        "leafsong_place",
        &BindGroupLayoutEntries::sequential(
            ShaderStages::COMPUTE,
            (
                storage_buffer_read_only_sized(false, None),
                storage_buffer_read_only_sized(false, None),
                storage_buffer_read_only_sized(false, None),
                storage_buffer_read_only_sized(false, None),
                storage_buffer_sized(false, None),
            ),
        ),
    );
    let shader = assets.load(AssetPath::from_path_buf(embedded_path!("place.wgsl")).with_source("embedded"));
    let id = cache.queue_compute_pipeline(ComputePipelineDescriptor {
        label: Some("leafsong_place".into()),
        layout: vec![layout.clone()],
        immediate_size: 0,
        shader,
        // leaf_common.wgsl, imported for `PackedLeaf`, also declares the materials' bindings in their group; this
        // pass uses none of them.
        shader_defs: vec![ShaderDefVal::UInt("MATERIAL_BIND_GROUP".into(), 1)],
        entry_point: Some("main".into()),
        zero_initialize_workgroup_memory: false,
    });
    commands.insert_resource(PlacePipeline { layout, id });
}

/// Takes this frame's placement from the main world.
fn extract_place(mut main: ResMut<MainWorld>, mut upload: ResMut<PlaceUpload>) {
    let upload = &mut *upload;
    upload.slot_bytes.clear();
    upload.wind_bytes.clear();
    upload.active = false;
    let Some(mut gpu) = main.get_resource_mut::<super::window::LeafGpu>() else {
        return;
    };
    let leaves = gpu.leaf_buffer();
    let Some(place) = gpu.place_mut() else {
        return;
    };
    upload.active = true;
    upload.table = place.table.id();
    upload.slots = place.slots.id();
    upload.wind = place.wind.id();
    upload.params = place.params.id();
    upload.leaves = leaves;
    upload.padded = place.params_now[4];
    upload.params_bytes = place.params_now;
    upload.slots_pending = (upload.slots, place.slots_version);
    if upload.slots_pending != upload.slots_written {
        upload
            .slot_bytes
            .extend_from_slice(bytemuck::cast_slice(&place.slot_list));
    }
    upload.wind_pending = (upload.wind, place.wind_version);
    if upload.wind_pending != upload.wind_written {
        upload
            .wind_bytes
            .extend_from_slice(bytemuck::cast_slice(&place.wind_sent));
    }
}

/// Writes the parameters, and the slots and wind where their latest version is not written yet.
fn write_place(mut upload: ResMut<PlaceUpload>, buffers: Res<RenderAssets<GpuShaderBuffer>>, queue: Res<RenderQueue>) {
    if !upload.active {
        return;
    }
    // Whether the bytes went into the buffer (false while its asset is not on the GPU).
    let write = |id: AssetId<ShaderBuffer>, bytes: &[u8]| match buffers.get(id) {
        Some(gpu) if bytes.len() as u64 <= gpu.buffer.size() => {
            if !bytes.is_empty() {
                queue.write_buffer(&gpu.buffer, 0, bytes);
            }
            true
        }
        _ => false,
    };
    write(upload.params, bytemuck::cast_slice(&upload.params_bytes));
    if upload.slots_pending != upload.slots_written && write(upload.slots, &upload.slot_bytes) {
        upload.slots_written = upload.slots_pending;
    }
    if upload.wind_pending != upload.wind_written && write(upload.wind, &upload.wind_bytes) {
        upload.wind_written = upload.wind_pending;
    }
}

/// Runs the placement pass into the leaf buffer (submitted before the frame's own commands, so its draws read it).
fn dispatch_place(
    upload: Res<PlaceUpload>,
    pipeline: Option<Res<PlacePipeline>>,
    cache: Res<PipelineCache>,
    buffers: Res<RenderAssets<GpuShaderBuffer>>,
    device: Res<RenderDevice>,
    queue: Res<RenderQueue>,
    health: Res<PlaceHealth>,
) {
    if !upload.active || upload.padded == 0 {
        return;
    }
    let Some(pipeline) = pipeline else {
        return;
    };
    let Some(compute) = cache.get_compute_pipeline(pipeline.id) else {
        if matches!(
            cache.get_compute_pipeline_state(pipeline.id),
            CachedPipelineState::Err(_)
        ) {
            health.fail();
        }
        return;
    };
    let get = |id: AssetId<ShaderBuffer>| buffers.get(id).map(|b| &b.buffer);
    let (Some(params), Some(table), Some(slots), Some(wind), Some(leaves)) = (
        get(upload.params),
        get(upload.table),
        get(upload.slots),
        get(upload.wind),
        get(upload.leaves),
    ) else {
        return;
    };
    let layout = cache.get_bind_group_layout(&pipeline.layout);
    let group = device.create_bind_group(
        "leafsong_place",
        &layout,
        &BindGroupEntries::sequential((
            params.as_entire_binding(),
            table.as_entire_binding(),
            slots.as_entire_binding(),
            wind.as_entire_binding(),
            leaves.as_entire_binding(),
        )),
    );
    let mut encoder = device.create_command_encoder(&CommandEncoderDescriptor {
        label: Some("leafsong_place"),
    });
    {
        let mut pass = encoder.begin_compute_pass(&ComputePassDescriptor {
            label: Some("leafsong_place"),
            timestamp_writes: None,
        });
        pass.set_pipeline(compute);
        pass.set_bind_group(0, &group, &[]);
        pass.dispatch_workgroups(upload.padded.div_ceil(WORKGROUP), 1, 1);
    }
    queue.submit([encoder.finish()]);
}

#[cfg(test)]
mod tests {
    use std::path::Path;
    use std::sync::{Arc, Mutex};

    use bevy::app::PluginsState;
    use bevy::prelude::*;
    use bevy::render::gpu_readback::{Readback, ReadbackComplete};
    use bevy::render::pipelined_rendering::PipelinedRenderingPlugin;
    use bevy::window::ExitCondition;
    use bevy::winit::WinitPlugin;
    use glam::DVec2;

    use super::super::window::{GpuLeaf, LeafGpu, LeafSongWindowPlugin};
    use super::super::{ActiveScene, LeafSongPlugin, MusicClock, PoseDetail, Wind, WindHistory};
    use crate::anim::{KeyBlend, LeafPose};
    use crate::frame::Visibility;
    use crate::scene::{Scene, SceneLeaves};
    use crate::signal::frame_position;

    /// Synced groups (time warp, swing gain and gusts from the music) in every placement, a stretched group, leaves
    /// that land and fade and leaves still falling, under a wind that changed three times.
    const SCENE: &str = r#"(
        fps: 30.0,
        duration: 14.0,
        seed: 31,
        music: Some((path: "../assets/music/falling_light.ogg")),
        groups: [
            (example: "flutter_gentle", leaf: "birch", spawn: Times([1.2, 1.4, 1.6, 1.8, 2.0]), placement: Trend,
             at_end: LandAndFade(6.0), trend: (kind: Polyline, points: [(-6.0, 3.0), (-3.0, -0.5), (-6.0, -2.0)])),
            (example: "spiral_slow", leaf: "maple", spawn: Times([1.2, 1.5, 1.8, 2.1, 2.4]), placement: Upright,
             stretch: Some(1.4), trend: (kind: Polyline, points: [(0.0, 4.0), (3.0, -12.0)])),
            (example: "chaotic_gusty", leaf: "oak", spawn: Times([1.3, 1.6, 1.9, 2.2, 2.5]), placement: Rigid,
             trend: (kind: Polyline, points: [(5.0, 4.0), (5.0, -12.0)])),
            (example: "tumble_steady", leaf: "maple", spawn: Times([1.5, 2.5, 3.5, 4.5, 5.5]),
             trend: (kind: Polyline, points: [(-2.0, 5.0), (2.0, 0.0), (-1.0, -12.0)])),
        ],
    )"#;

    /// The leaf buffer as read back, once a readback arrives.
    #[derive(Resource, Default, Clone)]
    struct ReadBack(Arc<Mutex<Option<Vec<u8>>>>);

    /// A headless app (no window: the render world runs, nothing is presented) with the GPU placing the leaves.
    fn app(scene: &Scene, leaves: SceneLeaves) -> Option<App> {
        let mut app = App::new();
        app.add_plugins((
            DefaultPlugins
                .set(WindowPlugin {
                    primary_window: None,
                    exit_condition: ExitCondition::DontExit,
                    close_when_requested: false,
                    ..default()
                })
                .disable::<WinitPlugin>()
                // The render world stays a sub-app, updated in step with the main world.
                .disable::<PipelinedRenderingPlugin>(),
            LeafSongPlugin,
            LeafSongWindowPlugin { camera: false },
        ))
        .insert_resource(MusicClock::stepped())
        .insert_resource(PoseDetail::Gpu)
        .insert_resource(ActiveScene::new(scene, leaves));
        while app.plugins_state() == PluginsState::Adding {
            bevy::tasks::tick_global_task_pools_on_main_thread();
        }
        app.finish();
        app.cleanup();
        // No GPU adapter: the render world is missing.
        let rendered = app.get_sub_app(bevy::render::RenderApp).is_some();
        rendered.then_some(app)
    }

    #[test]
    fn the_gpu_places_every_leaf_as_the_core_does() {
        let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
        let scene = Scene::parse(SCENE, &base.join("gpu_place.ron")).unwrap();
        let leaves = SceneLeaves::build(&scene, &base).unwrap();
        assert!(
            leaves.leaves.iter().all(|l| l.animation.plan.intensity.is_some()),
            "every leaf synced"
        );
        let Some(mut app) = app(&scene, leaves.clone()) else {
            assert!(std::env::var_os("CI").is_none(), "no GPU adapter under CI");
            eprintln!("skipped: no GPU adapter");
            return;
        };
        // Frame k shows k / 30 s. The wind changes at 0.5 s, 1 s and 3 s (every leaf spawns after 1 s, so the first
        // change does not go up); the leaves are read at 6 s (frame 180), the clock held there until the readback
        // arrives.
        let held = 180u64;
        let read = ReadBack::default();
        let mut asked = false;
        for frame in 0..held + 240 {
            let now = app.world().resource::<MusicClock>().now();
            match frame {
                15 => app.world_mut().resource_mut::<Wind>().0 = DVec2::new(0.5, -0.1),
                30 => app.world_mut().resource_mut::<Wind>().0 = DVec2::new(0.35, 0.05),
                90 => app.world_mut().resource_mut::<Wind>().0 = DVec2::new(-0.2, 0.0),
                _ => {}
            }
            if frame > held {
                app.world_mut().resource_mut::<MusicClock>().seek(held as f64 / 30.0);
            }
            if frame == held + 3 && !asked {
                asked = true;
                let buffer = app.world().resource::<LeafGpu>().leaf_handle();
                let sink = read.0.clone();
                app.world_mut()
                    .spawn(Readback::buffer(buffer))
                    .observe(move |event: On<ReadbackComplete>| {
                        let mut sink = sink.lock().unwrap();
                        if sink.is_none() {
                            *sink = Some(event.data.clone());
                        }
                    });
            }
            app.update();
            if read.0.lock().unwrap().is_some() {
                assert!(frame > held, "frame {frame}, clock at {now}");
                break;
            }
        }
        let bytes = read.0.lock().unwrap().take().expect("the leaf buffer was read back");
        let t = held as f64 / 30.0;
        assert_eq!(app.world().resource::<MusicClock>().now(), t);
        let wind = app.world().resource::<WindHistory>().clone();
        assert_eq!(wind.changes().len(), 3, "the wind changed three times");
        let slots: &[GpuLeaf] = bytemuck::cast_slice(&bytes);
        // Every leaf out now (spawned, not gone), each once, in drawing order (scale, then scene order).
        let mut out: Vec<usize> = (0..leaves.leaves.len())
            .filter(|&i| {
                let l = &leaves.leaves[i];
                Visibility::at(&l.animation, &l.at_end, t).opacity().is_some()
            })
            .collect();
        out.sort_by(|&a, &b| {
            let s = |i: usize| leaves.leaves[i].animation.scale;
            s(a).total_cmp(&s(b)).then(a.cmp(&b))
        });
        let fading = out.iter().filter(|&&i| t >= leaves.leaves[i].animation.end()).count();
        assert!(
            out.len() >= 12 && fading >= 3,
            "{} leaves out, {fading} fading",
            out.len()
        );
        assert!(slots.len() >= out.len());
        let (mut worst_origin, mut worst_place) = (0.0f64, 0.0f64);
        for (slot, &index) in out.iter().enumerate() {
            let g = &slots[slot];
            let look = g.look & 0x00ff_ffff;
            assert_eq!(look as usize / 2, index, "slot {slot}");
            let l = &leaves.leaves[index];
            let a = &l.animation;
            let (mut pose, mut blend) = (
                LeafPose {
                    t,
                    origin: DVec2::ZERO,
                    points: Vec::new(),
                    flipped: false,
                    unit: 0,
                },
                KeyBlend::default(),
            );
            a.frame_into(t, &mut pose, &mut blend, false);
            let origin = pose.origin + wind.displacement(a.start, t.min(a.end()));
            let got = DVec2::new(g.origin[0] as f64, g.origin[1] as f64);
            worst_origin = worst_origin.max(got.distance(origin));
            assert!(
                got.distance(origin) < 2e-3,
                "leaf {index}: origin {got} against {origin}"
            );
            assert!(
                (g.frame as f64 - blend.frame).abs() < 2e-3,
                "leaf {index}: frame {} against {}",
                g.frame,
                blend.frame
            );
            let m = blend.placement(a.scale);
            let want = [m.x_axis.x, m.x_axis.y, m.y_axis.x, m.y_axis.y];
            for (x, w) in g.place.iter().zip(want) {
                worst_place = worst_place.max((*x as f64 - w).abs());
                assert!(
                    (*x as f64 - w).abs() < 1e-3 * (1.0 + w.abs()),
                    "leaf {index}: M {:?} against {want:?}",
                    g.place
                );
            }
            // The side: the same unless the blended determinant is within rounding of zero.
            let last = a.posture.frames.len() - 1;
            let (k, u) = frame_position(blend.frame, last);
            let det = a.posture.side_between(k, u).unwrap_or(1.0);
            if det.abs() > 1e-4 {
                assert_eq!(look % 2 == 1, pose.flipped, "leaf {index}: side (det {det})");
            }
            let opacity = Visibility::at(a, &l.at_end, t).opacity().unwrap_or(0.0);
            let alpha = (g.look >> 24) as f64;
            assert!(
                (alpha - opacity * 255.0).abs() <= 1.0,
                "leaf {index}: alpha {alpha} against {opacity}"
            );
        }
        // Past the leaves out, empty slots.
        assert!(
            slots[out.len()..].iter().all(|g| g.look == 0),
            "empty slots after the leaves out"
        );
        eprintln!(
            "{} leaves ({fading} fading): origin within {worst_origin:.2e}, M within {worst_place:.2e}",
            out.len()
        );
    }

    #[test]
    fn where_the_pass_cannot_run_the_cpu_places_the_leaves() {
        let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
        let scene = Scene::parse(SCENE, &base.join("gpu_place.ron")).unwrap();
        let leaves = SceneLeaves::build(&scene, &base).unwrap();
        let Some(mut app) = app(&scene, leaves.clone()) else {
            assert!(std::env::var_os("CI").is_none(), "no GPU adapter under CI");
            eprintln!("skipped: no GPU adapter");
            return;
        };
        for _ in 0..90 {
            app.update();
        }
        assert_eq!(*app.world().resource::<PoseDetail>(), PoseDetail::Gpu);
        // As the render world says of a device without compute shaders or a pipeline that failed to build.
        app.world().resource::<super::PlaceHealth>().fail();
        app.update();
        assert_eq!(*app.world().resource::<PoseDetail>(), PoseDetail::Placement);
        app.update();
        // Posed on the CPU again: each leaf out where the core puts it (with the wind, none here).
        let t = app.world().resource::<MusicClock>().now();
        let mut q = app
            .world_mut()
            .query::<(&super::super::Leaf, &super::super::LeafState)>();
        let mut posed = 0;
        for (leaf, state) in q.iter(app.world()) {
            let a = &leaves.leaves[leaf.index].animation;
            assert!(
                state.pose.origin.distance(a.pose_at(t).origin) < 1e-9,
                "leaf {}",
                leaf.index
            );
            posed += 1;
        }
        assert!(posed > 5, "{posed} leaves out");
    }
}
