//! The Bevy runtime: [`LeafSongPlugin`] spawns a scene's leaves as entities and poses them each frame from the
//! core's [`Animation::pose_at`](crate::anim::Animation::pose_at), on a music clock. Nothing here re-derives motion;
//! the plugin is glue over `scene` and `anim`.
//!
//! Each scene group becomes an [`Emitter`] entity that holds its spawn schedule; each leaf a [`Leaf`] entity with its
//! [`LeafState`] (pose), [`LeafShade`] (front or back side colour) and, unless [`LeafTransforms::Off`], a
//! `Transform`.
//!
//! ```no_run
//! use bevy::prelude::*;
//! use leafsong::plugin::{ActiveScene, LeafSongPlugin};
//!
//! let scene = leafsong::scene::Scene::load("scenes/calm_drift.ron".as_ref()).unwrap();
//! App::new()
//!     .add_plugins((MinimalPlugins, LeafSongPlugin))
//!     .insert_resource(ActiveScene::build(&scene, "scenes".as_ref()).unwrap())
//!     .run();
//! ```
//!
//! With an `AssetPlugin` (added before this plugin, as `DefaultPlugins` does), scenes, clips, leaf drawings and
//! cached music analyses are assets ([`assets`]); inserting a [`LeafScene`] with a scene handle spawns its leaves
//! once it has loaded, and again whenever it is reloaded.
//!
//! Scene time comes from the [`MusicClock`] ([`clock`]: Bevy's virtual time by default, an audio position when a
//! backend sets one, or one frame per update); the [`Wind`] moves leaves by its integral over scene time
//! ([`wind`]); game logic hears beats, accents and the leaves' lives as messages ([`messages`]). `docs/plugin.md`
//! is the guide.

use std::path::Path;
use std::sync::Arc;

use bevy::prelude::*;
use glam::DVec2;

use crate::anim::{Animation, KeyBlend, LeafPose};
pub use crate::frame::LeafSide;
use crate::frame::{LeafCursor, Visibility, side_color};
use crate::scene::{Canvas, FallPlane, Rgb, Scene, SceneError, SceneLeaves, SceneMusic};

pub mod assets;
pub mod clock;
pub mod messages;
#[cfg(feature = "window")]
mod place;
pub mod wind;
#[cfg(feature = "window")]
pub mod window;
#[cfg(feature = "window")]
pub mod world3d;

pub use assets::{ClipAsset, LeafDrawingAsset, LeafScene, LoadError, MusicAnalysisAsset, SceneAsset};
pub use clock::{ClockError, ClockMode, Music, MusicClock};
pub use messages::{LeafAccent, LeafDespawned, LeafLanded, LeafSpawned, OnBeat, OnDownbeat};
pub use wind::{Wind, WindChange, WindHistory};

/// The order the plugin's systems run in, each frame, in `Update`.
#[derive(SystemSet, Debug, Clone, PartialEq, Eq, Hash)]
pub enum LeafSongSet {
    /// Advance the music clock (virtual time, audio position or frame; seek, pause, speed) and note the wind.
    Clock,
    /// Spawn the leaves whose time has come.
    Spawn,
    /// Pose every leaf for the clock's time.
    Animate,
    /// Land, fade and despawn leaves whose trend has ended; send the accents, beats and downbeats.
    Lifecycle,
    /// Write what a renderer draws of the leaves (the `window` feature's GPU buffers).
    Draw,
}

/// The scene the plugin plays: its leaves, shared with the plugin, and its numbers. Only the numbers are reflected:
/// the leaves are core data. Insert one (or a [`LeafScene`] to load) and the leaves fall.
#[derive(Resource, Clone, Reflect)]
#[reflect(Resource)]
pub struct ActiveScene {
    /// Every leaf of the scene, and its music's beats.
    #[reflect(ignore)]
    pub leaves: Arc<SceneLeaves>,
    /// Frames per second of the scene.
    pub fps: f64,
    /// Scene length, seconds.
    pub duration: f64,
    /// What the camera sees (the windowed runtime frames it).
    #[reflect(ignore)]
    pub canvas: Canvas,
    /// The scene's music (played by an audio backend). Loaded as an asset, its path is the asset server's (relative
    /// to the asset root, [`assets`]' path rule); built with [`ActiveScene::build`], it is as the scene wrote it.
    #[reflect(ignore)]
    pub music: Option<SceneMusic>,
    /// Each group's fall plane in a 3D world, by group index (the 3D runtime places leaves with it).
    #[reflect(ignore)]
    pub planes: Vec<FallPlane>,
}

impl ActiveScene {
    /// Builds the leaves of a scene whose paths are relative to `base`.
    pub fn build(scene: &Scene, base: &Path) -> Result<Self, SceneError> {
        Ok(Self::new(scene, SceneLeaves::build(scene, base)?))
    }

    /// The handle of a scene whose leaves are already built.
    pub fn new(scene: &Scene, leaves: SceneLeaves) -> Self {
        Self {
            leaves: Arc::new(leaves),
            fps: scene.fps,
            duration: scene.duration,
            canvas: scene.canvas.clone(),
            music: scene.music.clone(),
            planes: scene.groups.iter().map(|g| g.plane).collect(),
        }
    }
}

/// A leaf entity: which leaf of the scene it is.
#[derive(Component, Debug, Clone, Copy, Reflect)]
#[reflect(Component)]
pub struct Leaf {
    /// Index into [`ActiveScene::leaves`].
    pub index: usize,
    /// The scene group (and so the [`Emitter`]) it came from.
    pub group: usize,
}

/// One scene group's emitter: its leaves in spawn order and how far along the schedule it is. The plugin spawns
/// one per group whenever the [`ActiveScene`] changes; a leaf spawns when the clock reaches its start, unless it is
/// already gone by then (the clock jumped past its end, or past its fade); a clock that goes back starts the
/// schedule over.
#[derive(Component, Debug, Clone, Reflect)]
#[reflect(Component)]
pub struct Emitter {
    /// The scene group.
    pub group: usize,
    /// Indices into [`ActiveScene::leaves`], ordered by spawn time.
    pub schedule: Vec<usize>,
    /// Next entry of `schedule` to spawn.
    pub next: usize,
    /// Clock time the emitter last ran at; a clock that goes back (a seek) restarts the schedule.
    pub last: f64,
}

/// How a leaf is shaded now: its side, from [`LeafPose::flipped`], and the colour that side shows (paler on the
/// back, as the offline renderer draws it).
#[derive(Component, Debug, Clone, Copy, PartialEq, Reflect)]
#[reflect(Component)]
pub struct LeafShade {
    /// The side facing the camera.
    pub side: LeafSide,
    /// The colour of that side, sRGB.
    pub color: Rgb,
}

impl LeafShade {
    /// The shade of a leaf of colour `color` in `pose`.
    pub fn of(color: Rgb, pose: &LeafPose) -> Self {
        Self {
            side: LeafSide::of(pose),
            color: side_color(color, pose.flipped),
        }
    }
}

/// How much of each leaf's pose the Animate step computes every frame.
#[derive(Resource, Debug, Clone, Copy, PartialEq, Eq, Default, Reflect)]
#[reflect(Resource)]
pub enum PoseDetail {
    /// Every point of the drawn leaf (what a CPU renderer draws, and the window feature's mesh).
    #[default]
    Points,
    /// Time, origin and side only (`LeafState::pose.points` stays empty), with where the leaf is in its posture
    /// frames, its mirror and squash in `LeafState::blend` (its weights and affines are the shared
    /// `PostureFit::frames` at `blend.frame`, not copied per leaf): a simulation that draws leaves some other way
    /// (GPU instancing, as the window feature does) or not at all. The points cost 20 times as much.
    Placement,
    /// Nothing of the pose: the CPU steps only each leaf's life (its accents, landing and fading: the messages and
    /// `LeafState::opacity` and `landed`), and the window feature places every leaf on the GPU from the plans,
    /// uploaded once per scene (`src/plugin/place.wgsl`, the same placement as [`PoseDetail::Placement`]'s to f32
    /// rounding). `LeafState::pose`, `blend` and `drift` and the [`LeafShade`] then hold what the leaf spawned with
    /// (and, once it has landed, its landing pose and side); `Animation::pose_at` gives any leaf's pose on demand.
    /// A leaf with a `Transform` ([`LeafTransforms::Follow`]) is still placed on the CPU, to move its transform.
    /// Without `window::LeafSongWindowPlugin` nothing places the leaves. A scene the GPU cannot place (a posture
    /// fit without a side table, or a table past `frame::packed::MAX_ROWS`), or a GPU that cannot run the pass (no
    /// compute shaders, or a pipeline that failed to build), sets [`PoseDetail::Placement`] instead, with a warning.
    Gpu,
}

/// Whether each leaf entity carries a `Transform` that follows its pose. Read when a leaf spawns.
#[derive(Resource, Debug, Clone, Copy, PartialEq, Eq, Default, Reflect)]
#[reflect(Resource)]
pub enum LeafTransforms {
    /// Every leaf has a `Transform` at its origin (x, y in scene units; z a small step per scene leaf, so later
    /// leaves sort in front), written every frame: game code finds a leaf with the usual queries and can parent
    /// entities to it. Bevy's transform propagation then visits every leaf every frame.
    #[default]
    Follow,
    /// Leaves carry no `Transform` (nor the `GlobalTransform` it requires): where a leaf is lives in
    /// [`LeafState`] only. The plugin's own drawing never reads a leaf's transform, so a scene of very many leaves
    /// drawn by it saves Bevy's transform pass over all of them (`docs/benchmarks.md` has the cost).
    Off,
}

/// A leaf's current drawn pose (scene units) and how visible it is, as the core's frame layer ([`crate::frame`])
/// computes it. The pose and blend are core data, not reflected. Where the leaf is in its plan (its
/// [`LeafCursor`]) is a component of its own.
#[derive(Component, Debug, Clone, Reflect)]
#[reflect(Component, from_reflect = false)]
pub struct LeafState {
    /// The pose from `Animation::pose_at`, moved by the wind.
    #[reflect(ignore)]
    pub pose: LeafPose,
    /// Eq. 7's inputs behind the pose (for renderers that blend the keys themselves).
    #[reflect(ignore)]
    pub blend: KeyBlend,
    /// 1 while falling, down to 0 while fading after landing.
    pub opacity: f64,
    /// Displacement from the wind: its integral from the leaf's spawn time to now (to its end once ended).
    pub drift: DVec2,
    /// The leaf has landed (it is fading now).
    pub landed: bool,
}

impl LeafState {
    /// A new leaf's state, posed at `t` (with every point when `points`), before any wind.
    pub fn posed(animation: &crate::anim::Animation, t: f64, points: bool) -> Self {
        Self::spawned(animation, t, points).0
    }

    /// [`LeafState::posed`], and the cursor it was posed through (the leaf entity's [`LeafCursor`]).
    pub fn spawned(animation: &crate::anim::Animation, t: f64, points: bool) -> (Self, LeafCursor) {
        let mut cursor = LeafCursor::new();
        let mut state = LeafState {
            pose: LeafPose {
                t,
                origin: DVec2::ZERO,
                points: Vec::new(),
                flipped: false,
                unit: 0,
            },
            blend: KeyBlend::default(),
            opacity: 1.0,
            drift: DVec2::ZERO,
            landed: false,
        };
        cursor.pose(animation, t, &mut state.pose, &mut state.blend, points);
        (state, cursor)
    }

    /// Whether the leaf has landed (it is fading now).
    pub fn landed(&self) -> bool {
        self.landed
    }
}

/// The plugin: add it, insert an [`ActiveScene`], and the leaves fall.
pub struct LeafSongPlugin;

impl Plugin for LeafSongPlugin {
    fn build(&self, app: &mut App) {
        app.init_resource::<Wind>()
            .init_resource::<WindHistory>()
            .init_resource::<PoseDetail>()
            .init_resource::<LeafTransforms>()
            .init_resource::<LeafFindings>()
            .init_resource::<MusicClock>()
            .init_resource::<Time<Music>>()
            // Bevy registers reflected types itself (`reflect_auto_register`, in `default_app`), except generic ones.
            .register_type::<Time<Music>>()
            .add_message::<LeafSpawned>()
            .add_message::<LeafAccent>()
            .add_message::<LeafLanded>()
            .add_message::<LeafDespawned>()
            .add_message::<OnBeat>()
            .add_message::<OnDownbeat>()
            .configure_sets(
                Update,
                (
                    LeafSongSet::Clock,
                    LeafSongSet::Spawn,
                    LeafSongSet::Animate,
                    LeafSongSet::Lifecycle,
                    LeafSongSet::Draw,
                )
                    .chain(),
            )
            .add_systems(
                Update,
                (
                    (clock::advance_clock, wind::record_wind)
                        .chain()
                        .in_set(LeafSongSet::Clock),
                    (start_emitters, emit_leaves).chain().in_set(LeafSongSet::Spawn),
                    animate_leaves.in_set(LeafSongSet::Animate),
                    (end_leaves, messages::send_beats)
                        .chain()
                        .in_set(LeafSongSet::Lifecycle),
                )
                    .run_if(resource_exists::<ActiveScene>),
            );

        // Loaders need the AssetServer, which AssetPlugin inserts; headless apps without it still run scenes.
        if app.world().contains_resource::<AssetServer>() {
            assets::register(app);
        }
    }

    fn finish(&self, app: &mut App) {
        // AssetPlugin added after this plugin: register now (an app stepped with `update` alone never gets here).
        if app.world().contains_resource::<AssetServer>() && !app.world().contains_resource::<Assets<SceneAsset>>() {
            assets::register(app);
        }
    }
}

/// Entities a new scene replaces.
type SceneEntities = Or<(With<Emitter>, With<Leaf>)>;

/// A new (or reloaded) scene replaces every emitter and leaf.
fn start_emitters(scene: Res<ActiveScene>, old: Query<Entity, SceneEntities>, mut commands: Commands) {
    if !scene.is_changed() {
        return;
    }
    for entity in &old {
        commands.entity(entity).despawn();
    }
    let leaves = &scene.leaves.leaves;
    let groups = leaves.iter().map(|l| l.group + 1).max().unwrap_or(0);
    for group in 0..groups {
        let mut schedule: Vec<usize> = (0..leaves.len()).filter(|&i| leaves[i].group == group).collect();
        // Stable: leaves spawning together keep scene order.
        schedule.sort_by(|&a, &b| leaves[a].animation.start.total_cmp(&leaves[b].animation.start));
        commands.spawn(Emitter {
            group,
            schedule,
            next: 0,
            last: f64::NEG_INFINITY,
        });
    }
}

fn emit_leaves(
    scene: Res<ActiveScene>,
    clock: Res<MusicClock>,
    (detail, transforms): (Res<PoseDetail>, Res<LeafTransforms>),
    mut emitters: Query<&mut Emitter>,
    alive: Query<(Entity, &Leaf)>,
    mut spawned: MessageWriter<LeafSpawned>,
    mut commands: Commands,
) {
    let now = clock.now();
    let leaves = &scene.leaves.leaves;
    for mut emitter in &mut emitters {
        if now < emitter.last {
            // The clock went back: the group starts over from the new time.
            for (entity, leaf) in &alive {
                if leaf.group == emitter.group {
                    commands.entity(entity).despawn();
                }
            }
            emitter.next = 0;
        }
        emitter.last = now;
        while let Some(&index) = emitter.schedule.get(emitter.next) {
            let Some(leaf) = leaves.get(index) else {
                emitter.next += 1;
                continue;
            };
            if leaf.animation.start > now {
                break;
            }
            emitter.next += 1;
            if Visibility::at(&leaf.animation, &leaf.at_end, now) == Visibility::Gone {
                // Already gone by now (the clock jumped past its end): a landed leaf still fading does spawn, so
                // the leaves shown are the scene's at any time, however the clock got there.
                continue;
            }
            let (state, cursor) = LeafState::spawned(&leaf.animation, now, *detail == PoseDetail::Points);
            let at = state.pose.origin;
            let mut spawning = commands.spawn((
                Leaf {
                    index,
                    group: emitter.group,
                },
                LeafShade::of(leaf.color, &state.pose),
                state,
                cursor,
            ));
            if *transforms == LeafTransforms::Follow {
                spawning.insert(Transform::from_xyz(at.x as f32, at.y as f32, index as f32 * 1e-3));
            }
            let entity = spawning.id();
            spawned.write(LeafSpawned { entity, index });
        }
    }
}

/// What the Animate step found while it posed the leaves (accents crossed, landings, departures), each thread's
/// batch apart: the Lifecycle step sends it in order. One pass over the leaves does both, so the leaves' memory is
/// read once a frame.
#[derive(Resource, Default)]
struct LeafFindings(bevy::utils::Parallel<LeafEvents>);

/// What the Animate step reads and writes of a leaf.
type AnimatedLeaf = (
    Entity,
    &'static Leaf,
    &'static mut LeafState,
    &'static mut LeafCursor,
    &'static mut LeafShade,
    Option<&'static mut Transform>,
);

fn animate_leaves(
    scene: Res<ActiveScene>,
    clock: Res<MusicClock>,
    wind: Res<WindHistory>,
    detail: Res<PoseDetail>,
    findings: ResMut<LeafFindings>,
    mut leaves: Query<AnimatedLeaf>,
) {
    let points = *detail == PoseDetail::Points;
    let posed = *detail != PoseDetail::Gpu;
    let now = clock.now();
    let (after, upto) = clock.crossing();
    let instances = &scene.leaves.leaves;
    let found = &findings.0;
    // Leaves are independent: posed in parallel batches, each into its own buffer (no allocation per frame).
    leaves
        .par_iter_mut()
        .for_each(|(entity, leaf, mut state, mut cursor, mut shade, mut transform)| {
            // Not posed and nothing to step (no accent crossed, not ended): the cursor alone says so.
            if !posed && transform.is_none() && cursor.quiet(after, upto, now) {
                return;
            }
            let Some(instance) = instances.get(leaf.index) else {
                return;
            };
            let anim = &instance.animation;
            let cursor = &mut *cursor;
            // With the GPU placing the leaves the CPU poses only a leaf with a transform to move.
            if posed || transform.is_some() {
                let state = &mut *state;
                pose_leaf(anim, &wind, now, cursor, state, points);
                if let Some(transform) = transform.as_mut() {
                    transform.translation.x = state.pose.origin.x as f32;
                    transform.translation.y = state.pose.origin.y as f32;
                }
                // The shade changes only with the side (the colour is the instance's, fixed): its colour is not
                // read (another cache line of the instance) while the leaf shows the same side.
                if shade.side != LeafSide::of(&state.pose) {
                    *shade = LeafShade::of(instance.color, &state.pose);
                }
            }
            // Its life: the accents this update crossed, landing and fading.
            let mut crossed = false;
            cursor.accents(anim, after, upto, |accent, time| {
                crossed = true;
                found.scope(|events| {
                    events.accents.push(LeafAccent {
                        entity,
                        index: leaf.index,
                        accent,
                        time,
                    })
                });
            });
            let step = cursor.step(instance, now);
            if step.landed || state.landed != cursor.landed() {
                state.landed = cursor.landed();
            }
            if let Visibility::Fading(opacity) = step.visibility {
                state.opacity = opacity;
            }
            if step.landed && !posed && transform.is_none() {
                // The pose it landed in (and the side it shows there), for the message and the state.
                pose_leaf(anim, &wind, now, cursor, &mut state, points);
                if shade.side != LeafSide::of(&state.pose) {
                    *shade = LeafShade::of(instance.color, &state.pose);
                }
            }
            if !crossed && !step.landed && step.visibility != Visibility::Gone {
                return;
            }
            found.scope(|events| {
                if step.landed {
                    events.landed.push(LeafLanded {
                        entity,
                        index: leaf.index,
                        at: state.pose.origin,
                    });
                }
                if step.visibility == Visibility::Gone {
                    events.gone.push(LeafDespawned {
                        entity,
                        index: leaf.index,
                    });
                }
            });
        });
}

/// Poses a leaf at scene time `now` through its cursor, moved by the wind's drift (a function of scene time alone: the
/// same drift at t however many updates led there).
fn pose_leaf(
    anim: &Animation,
    wind: &WindHistory,
    now: f64,
    cursor: &mut LeafCursor,
    state: &mut LeafState,
    points: bool,
) {
    state.drift = wind.displacement(anim.start, now.min(anim.end()));
    cursor.pose(anim, now, &mut state.pose, &mut state.blend, points);
    let drift = state.drift;
    if drift != DVec2::ZERO {
        for p in state.pose.points.iter_mut() {
            *p += drift;
        }
        state.pose.origin += drift;
    }
}

/// What one leaf's lifecycle step found (computed in parallel, sent in order).
#[derive(Default)]
struct LeafEvents {
    accents: Vec<LeafAccent>,
    landed: Vec<LeafLanded>,
    gone: Vec<LeafDespawned>,
}

/// Sends what the Animate step found, in an order that does not depend on threads or frame rate, and despawns the
/// leaves that are gone.
fn end_leaves(
    mut findings: ResMut<LeafFindings>,
    mut accents: MessageWriter<LeafAccent>,
    mut landed: MessageWriter<LeafLanded>,
    mut gone: MessageWriter<LeafDespawned>,
    mut commands: Commands,
) {
    let found = &mut findings.0;
    let mut all = LeafEvents::default();
    for events in found.iter_mut() {
        all.accents.append(&mut events.accents);
        all.landed.append(&mut events.landed);
        all.gone.append(&mut events.gone);
    }
    // In time order (an update may cross several leaves' accents), ties in scene order; landings and departures in
    // scene order: the same at any frame rate and on any number of threads.
    all.accents.sort_by(|a, b| {
        a.time
            .total_cmp(&b.time)
            .then(a.index.cmp(&b.index))
            .then(a.accent.cmp(&b.accent))
    });
    all.landed.sort_by_key(|m| m.index);
    all.gone.sort_by_key(|m| m.index);
    for departed in &all.gone {
        commands.entity(departed.entity).despawn();
    }
    landed.write_batch(all.landed);
    gone.write_batch(all.gone);
    accents.write_batch(all.accents);
}
