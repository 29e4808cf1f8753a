//! The Bevy runtime: [`LeafSongPlugin`] spawns a scene's leaves as entities and poses them each frame from the
//! core's [`Animation::pose_at`](crate::anim::Animation::pose_at), on a music clock. Nothing here re-derives motion;
//! the plugin is glue over `scene` and `anim`.
//!
//! Each scene group becomes an [`Emitter`] entity that holds its spawn schedule; each leaf a [`Leaf`] entity with its
//! [`LeafState`] (pose), [`LeafShade`] (front or back side colour) and a `Transform`.
//!
//! ```no_run
//! use bevy::prelude::*;
//! use leafsong::plugin::{LeafSongPlugin, SceneHandle};
//!
//! let scene = leafsong::scene::Scene::load("scenes/calm_drift.ron".as_ref()).unwrap();
//! App::new()
//!     .add_plugins((MinimalPlugins, LeafSongPlugin))
//!     .insert_resource(SceneHandle::build(&scene, "scenes".as_ref()).unwrap())
//!     .run();
//! ```
//!
//! With an `AssetPlugin` (added before this plugin, as `DefaultPlugins` does), scenes, clips, leaf drawings and
//! cached music analyses are assets ([`assets`]); inserting a [`LeafScene`] with a scene handle spawns its leaves
//! once it has loaded, and again whenever it is reloaded.

use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

use bevy::prelude::*;
use glam::DVec2;

use crate::anim::{KeyBlend, LeafPose};
pub use crate::frame::LeafSide;
use crate::frame::{LeafCursor, Visibility, side_color};
use crate::scene::{Canvas, Rgb, Scene, SceneError, SceneLeaves, SceneMusic};

pub mod assets;
#[cfg(feature = "window")]
pub mod window;

pub use assets::{ClipAsset, LeafDrawingAsset, LeafScene, LoadError, MusicAnalysisAsset, SceneAsset};

/// The order the plugin's systems run in, each frame, in `Update`.
#[derive(SystemSet, Debug, Clone, PartialEq, Eq, Hash)]
pub enum LeafSongSet {
    /// Advance the music clock (frame counter, seek, pause, rate).
    Clock,
    /// Spawn the leaves whose time has come.
    Spawn,
    /// Pose every leaf for the clock's time.
    Animate,
    /// Land, fade and despawn leaves whose trend has ended; send the messages.
    Lifecycle,
}

/// The music clock's marker for `Time<Music>`: scene time, seconds.
#[derive(Debug, Default, Clone, Copy)]
pub struct Music;

/// Drives `Time<Music>`. Headless, scene time is always `frame / fps` (never a sum of frame durations), so a
/// run poses every leaf exactly as the offline renderer does; a windowed app can set `position` from its audio
/// sink each frame instead.
#[derive(Resource, Debug, Clone)]
pub struct MusicClock {
    /// Frames advanced since the start (or the last seek).
    pub frame: u64,
    /// Frames per second of the clock.
    pub fps: f64,
    /// Scene time of frame 0 (a seek moves it).
    pub origin: f64,
    /// Playback position from an audio sink, seconds; overrides the frame counter when set.
    pub position: Option<f64>,
    /// Seconds added to the audio position: the output latency of the audio device.
    pub latency: f64,
    /// While paused the clock stands still.
    pub paused: bool,
    /// Whether the current frame 0 has been shown (a seek clears it).
    started: bool,
    /// Seeks so far.
    seeks: u64,
}

impl Default for MusicClock {
    fn default() -> Self {
        Self::new(30.0)
    }
}

impl MusicClock {
    /// A clock at `fps`, at time zero.
    pub fn new(fps: f64) -> Self {
        Self {
            frame: 0,
            fps,
            origin: 0.0,
            position: None,
            latency: 0.0,
            paused: false,
            started: false,
            seeks: 0,
        }
    }

    /// Scene time now, seconds.
    pub fn now(&self) -> f64 {
        match self.position {
            Some(p) => p + self.latency,
            None => self.origin + self.frame as f64 / self.fps,
        }
    }

    /// Jump to scene time `t`.
    pub fn seek(&mut self, t: f64) {
        self.origin = t;
        self.frame = 0;
        self.started = false;
        self.seeks += 1;
    }

    /// How many seeks there have been (a windowed runtime seeks its music when this changes).
    pub fn seek_count(&self) -> u64 {
        self.seeks
    }
}

/// The scene's leaves, shared with the plugin.
#[derive(Resource, Clone)]
pub struct SceneHandle {
    /// Every leaf of the scene.
    pub leaves: Arc<SceneLeaves>,
    /// Frames per second of the scene.
    pub fps: f64,
    /// Scene length, seconds.
    pub duration: f64,
    /// What the camera sees (the windowed runtime frames it).
    pub canvas: Canvas,
    /// The scene's music (played by the windowed runtime), path relative to the asset root.
    pub music: Option<SceneMusic>,
}

impl SceneHandle {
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
        }
    }
}

/// A sideways wind the game controls: scene units per second, added to every leaf's drift each frame.
#[derive(Resource, Debug, Clone, Copy, Default)]
pub struct Wind(pub DVec2);

/// A leaf entity: which leaf of the scene it is.
#[derive(Component, Debug, Clone, Copy)]
pub struct Leaf {
    /// Index into [`SceneHandle::leaves`].
    pub index: usize,
    /// The scene group (and so the [`Emitter`]) it came from.
    pub group: usize,
}

/// One scene group's emitter: its leaves in spawn order and how far along the schedule it is. The plugin spawns
/// one per group whenever the [`SceneHandle`] changes; a leaf spawns when the clock reaches its start, unless its
/// trend has already ended by then (after a seek forward).
#[derive(Component, Debug, Clone)]
pub struct Emitter {
    /// The scene group.
    pub group: usize,
    /// Indices into [`SceneHandle::leaves`], ordered by spawn time.
    pub schedule: Vec<usize>,
    /// Next entry of `schedule` to spawn.
    pub next: usize,
    /// Clock time the emitter last ran at; a clock that goes back (a seek) restarts the schedule.
    pub last: f64,
}

/// How a leaf is shaded now: its side, from [`LeafPose::flipped`], and the colour that side shows (paler on the
/// back, as the offline renderer draws it).
#[derive(Component, Debug, Clone, Copy, PartialEq)]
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
#[derive(Resource, Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PoseDetail {
    /// Every point of the drawn leaf (what a CPU renderer draws, and the window feature's mesh).
    #[default]
    Points,
    /// Time, origin and side only (`LeafState::pose.points` stays empty), with the key weights and affines in
    /// `LeafState::blend`: a simulation that draws leaves some other way (GPU instancing with the key weights) or
    /// not at all. The points cost 20 times as much.
    Placement,
}

/// A leaf's current drawn pose (scene units) and how visible it is, as the core's frame layer ([`crate::frame`])
/// computes it.
#[derive(Component, Debug, Clone)]
pub struct LeafState {
    /// The pose from `Animation::pose_at`, moved by the wind.
    pub pose: LeafPose,
    /// Eq. 7's inputs behind the pose (for renderers that blend the keys themselves).
    pub blend: KeyBlend,
    /// 1 while falling, down to 0 while fading after landing.
    pub opacity: f64,
    /// Displacement from the wind so far.
    pub drift: DVec2,
    /// The unit the leaf is in and whether it has landed.
    pub cursor: LeafCursor,
}

impl LeafState {
    /// Whether the leaf has landed (it is fading now).
    pub fn landed(&self) -> bool {
        self.cursor.landed()
    }
}

/// Sent when a leaf's trend ends and it lands (it then fades).
#[derive(Message, Debug, Clone, Copy, PartialEq)]
pub struct LeafLanded {
    /// The leaf entity.
    pub entity: Entity,
    /// Its scene index.
    pub index: usize,
    /// Where it landed.
    pub at: DVec2,
}

/// Sent when a leaf leaves the scene (despawned at its end, or after fading).
#[derive(Message, Debug, Clone, Copy, PartialEq)]
pub struct LeafDespawned {
    /// The leaf entity.
    pub entity: Entity,
    /// Its scene index.
    pub index: usize,
}

/// The plugin: add it, insert a [`SceneHandle`], and the leaves fall.
pub struct LeafSongPlugin;

impl Plugin for LeafSongPlugin {
    fn build(&self, app: &mut App) {
        app.init_resource::<Wind>()
            .init_resource::<PoseDetail>()
            .init_resource::<MusicClock>()
            .init_resource::<Time<Music>>()
            .add_message::<LeafLanded>()
            .add_message::<LeafDespawned>()
            .configure_sets(
                Update,
                (
                    LeafSongSet::Clock,
                    LeafSongSet::Spawn,
                    LeafSongSet::Animate,
                    LeafSongSet::Lifecycle,
                )
                    .chain(),
            )
            .add_systems(
                Update,
                (
                    advance_clock.in_set(LeafSongSet::Clock),
                    (start_emitters, emit_leaves).chain().in_set(LeafSongSet::Spawn),
                    animate_leaves.in_set(LeafSongSet::Animate),
                    end_leaves.in_set(LeafSongSet::Lifecycle),
                )
                    .run_if(resource_exists::<SceneHandle>),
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

fn advance_clock(scene: Res<SceneHandle>, mut clock: ResMut<MusicClock>, mut time: ResMut<Time<Music>>) {
    // The first update after a start or a seek poses its frame 0; every later one advances a frame.
    if !clock.started {
        clock.started = true;
        clock.fps = scene.fps;
    } else if scene.is_changed() && clock.fps != scene.fps {
        // A reloaded scene with another frame rate: keep the time, count frames at the new rate from here.
        clock.origin = clock.now();
        clock.frame = 0;
        clock.fps = scene.fps;
    } else if !clock.paused {
        clock.frame += 1;
    }
    let now = Duration::from_secs_f64(clock.now().max(0.0));
    if now < time.elapsed() {
        // A seek backwards: the clock starts over at the new time.
        *time = Time::default();
    }
    time.advance_to(now);
}

/// Entities a new scene replaces.
type SceneEntities = Or<(With<Emitter>, With<Leaf>)>;

/// A new (or reloaded) scene replaces every emitter and leaf.
fn start_emitters(scene: Res<SceneHandle>, old: Query<Entity, SceneEntities>, mut commands: Commands) {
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
    scene: Res<SceneHandle>,
    clock: Res<MusicClock>,
    detail: Res<PoseDetail>,
    mut emitters: Query<&mut Emitter>,
    alive: Query<(Entity, &Leaf)>,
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
            if now >= leaf.animation.end() {
                continue;
            }
            let mut state = LeafState {
                pose: LeafPose {
                    t: now,
                    origin: DVec2::ZERO,
                    points: Vec::new(),
                    flipped: false,
                    unit: 0,
                },
                blend: KeyBlend::default(),
                opacity: 1.0,
                drift: DVec2::ZERO,
                cursor: LeafCursor::new(),
            };
            let points = *detail == PoseDetail::Points;
            state
                .cursor
                .pose(&leaf.animation, now, &mut state.pose, &mut state.blend, points);
            let at = state.pose.origin;
            commands.spawn((
                Leaf {
                    index,
                    group: emitter.group,
                },
                LeafShade::of(leaf.color, &state.pose),
                state,
                Transform::from_xyz(at.x as f32, at.y as f32, index as f32 * 1e-3),
            ));
        }
    }
}

fn animate_leaves(
    scene: Res<SceneHandle>,
    clock: Res<MusicClock>,
    wind: Res<Wind>,
    detail: Res<PoseDetail>,
    mut leaves: Query<(&Leaf, &mut LeafState, &mut LeafShade, &mut Transform)>,
) {
    let points = *detail == PoseDetail::Points;
    let now = clock.now();
    let dt = if clock.paused { 0.0 } else { 1.0 / clock.fps };
    let wind = wind.0;
    let instances = &scene.leaves.leaves;
    // Leaves are independent: posed in parallel batches, each into its own buffer (no allocation per frame).
    leaves
        .par_iter_mut()
        .for_each(|(leaf, mut state, mut shade, mut transform)| {
            let Some(instance) = instances.get(leaf.index) else {
                return;
            };
            let anim = &instance.animation;
            let state = &mut *state;
            if now < anim.end() {
                state.drift += wind * dt;
            }
            state.cursor.pose(anim, now, &mut state.pose, &mut state.blend, points);
            let drift = state.drift;
            if drift != DVec2::ZERO {
                for p in state.pose.points.iter_mut() {
                    *p += drift;
                }
                state.pose.origin += drift;
            }
            transform.translation.x = state.pose.origin.x as f32;
            transform.translation.y = state.pose.origin.y as f32;
            shade.set_if_neq(LeafShade::of(instance.color, &state.pose));
        });
}

fn end_leaves(
    scene: Res<SceneHandle>,
    clock: Res<MusicClock>,
    mut leaves: Query<(Entity, &Leaf, &mut LeafState)>,
    mut landed: MessageWriter<LeafLanded>,
    mut gone: MessageWriter<LeafDespawned>,
    mut commands: Commands,
) {
    let now = clock.now();
    for (entity, leaf, mut state) in &mut leaves {
        let Some(instance) = scene.leaves.leaves.get(leaf.index) else {
            continue;
        };
        let step = state.cursor.step(instance, now);
        if step.landed {
            landed.write(LeafLanded {
                entity,
                index: leaf.index,
                at: state.pose.origin,
            });
        }
        match step.visibility {
            Visibility::Waiting | Visibility::Falling => {}
            Visibility::Fading(opacity) => state.opacity = opacity,
            Visibility::Gone => {
                commands.entity(entity).despawn();
                gone.write(LeafDespawned {
                    entity,
                    index: leaf.index,
                });
            }
        }
    }
}
