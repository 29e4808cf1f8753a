//! From a scene to its leaves: every leaf's own trend, scale, colour and spawn time (seeded), and its animation,
//! with libraries, posture fits and retargets shared across leaves.

use std::collections::HashMap;
use std::collections::hash_map::Entry;
use std::path::Path;
use std::sync::Arc;

use glam::DVec2;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::{AtEnd, MAX_LEAVES, Problem, Rgb, Scene, Spawn};
use crate::anim::{Animation, Stretch};
use crate::example::ExampleClip;
use crate::files::FileError;
use crate::files::resolve;
use crate::leaf::LeafDrawing;
use crate::posture::{FitModel, KeyChoice, PostureFit, Retarget};
use crate::sync::{MusicSync, Rhythm};
use crate::synth::{SynthError, SynthOptions, TrendTrack, UnitLibrary};
use crate::trajectory::{TrendCurve, TrendOperator};

/// Why a scene's leaves cannot be built.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The scene has semantic problems (all of them listed).
    #[error("{}", .0.iter().map(|p| p.to_string()).collect::<Vec<_>>().join("\n"))]
    Problems(Vec<Problem>),
    /// A file the scene names cannot be read.
    #[error(transparent)]
    File(#[from] FileError),
    /// The music cannot be read or its rhythm overrides are unusable.
    #[error("music: {0}")]
    Music(String),
    /// A group's example cannot be planned.
    #[error("groups[{group}]: {source}")]
    Synth {
        /// Group index.
        group: usize,
        /// The failure.
        source: SynthError,
    },
}

/// One leaf of a scene.
#[derive(Debug, Clone)]
pub struct LeafInstance {
    /// Its group.
    pub group: usize,
    /// Its index in the group.
    pub index: usize,
    /// Its motion.
    pub animation: Animation,
    /// Its colour.
    pub color: Rgb,
    /// What it does when its trend ends.
    pub at_end: AtEnd,
    /// The drawing it is (for outlines and veins).
    pub drawing: Arc<LeafDrawing>,
}

impl LeafInstance {
    /// Bytes of scene data the leaf holds as its own: the instance, its plan's units and warp, and its trend D
    /// (each leaf of a scene has its own, jittered and scaled). The library, posture fit, retarget, drawing and
    /// the music's curves are shared by many leaves and not counted.
    pub fn scene_bytes(&self) -> usize {
        let plan = &self.animation.plan;
        std::mem::size_of::<Self>() + plan.heap_bytes() + plan.trend.heap_bytes()
    }
}

/// Every leaf of a scene, and the beats of its music.
#[derive(Debug, Clone, Default)]
pub struct SceneLeaves {
    /// The leaves, in group then spawn order.
    pub leaves: Vec<LeafInstance>,
    /// Every beat of the scene's music (the beats sync planned on), in scene time; empty without music.
    pub beats: Vec<Beat>,
}

/// One beat of a scene's music.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Beat {
    /// Scene time (music time less the scene's music offset; negative before the scene starts), seconds.
    pub time: f64,
    /// For a downbeat, the index of the bar it starts among the music's downbeats (from the analysis, or the
    /// scene's `bar` override); `None` for other beats and when the downbeats are unknown.
    pub bar: Option<usize>,
}

impl Beat {
    /// Whether the beat starts a bar.
    pub fn downbeat(&self) -> bool {
        self.bar.is_some()
    }
}

/// The beats of `rhythm` in scene time, for music that starts `offset` seconds into its file.
fn scene_beats(rhythm: &Rhythm, offset: f64) -> Vec<Beat> {
    rhythm
        .beats
        .iter()
        .enumerate()
        .map(|(i, &t)| Beat {
            time: t - offset,
            bar: rhythm.downbeats.binary_search(&i).ok(),
        })
        .collect()
}

/// A leaf's seeded choices, before planning.
struct Spec {
    group: usize,
    index: usize,
    trend: TrendCurve,
    scale: f64,
    color: Rgb,
    spawn: f64,
    seed: u64,
}

/// Clips and leaf drawings already read, by the name the scene gives them (as an asset loader reads them, through
/// its own reader): [`SceneLeaves::build_with`] takes these instead of reading the files again.
#[derive(Debug, Clone, Default)]
pub struct ReadFiles {
    /// Example clips, by a group's `example`.
    pub clips: HashMap<String, ExampleClip>,
    /// Leaf drawings, by a group's `leaf`.
    pub drawings: HashMap<String, LeafDrawing>,
}

impl SceneLeaves {
    /// `n` leaves cycling through these ones, with no beats: many leaves for a benchmark without planning each.
    pub fn repeated(&self, n: usize) -> Self {
        Self {
            leaves: (0..n).map(|i| self.leaves[i % self.leaves.len()].clone()).collect(),
            beats: Vec::new(),
        }
    }

    /// Mean [`LeafInstance::scene_bytes`] over the leaves (every leaf counted with its own trend, as a built scene
    /// has it, also where [`repeated`](Self::repeated) leaves share one); 0 for none.
    pub fn bytes_per_leaf(&self) -> f64 {
        let total: usize = self.leaves.iter().map(LeafInstance::scene_bytes).sum();
        total as f64 / self.leaves.len().max(1) as f64
    }

    /// Builds every leaf of a scene; `base` is the folder its paths are relative to. Same scene, same leaves, on
    /// any number of threads.
    pub fn build(scene: &Scene, base: &Path) -> Result<Self, SceneError> {
        Self::build_with(scene, base, &ReadFiles::default())
    }

    /// [`build`](Self::build), with the clips and drawings in `read` taken as read; the rest is read from `base`.
    pub fn build_with(scene: &Scene, base: &Path, read: &ReadFiles) -> Result<Self, SceneError> {
        let problems = scene.problems(base);
        if !problems.is_empty() {
            return Err(SceneError::Problems(problems));
        }
        let music = load_music(scene, base)?;
        let sync = music.as_ref().filter(|_| scene.music.as_ref().is_some_and(|m| m.sync));
        let offset = scene.music.as_ref().map_or(0.0, |m| m.offset);
        let mut motion: HashMap<String, (Arc<UnitLibrary>, Arc<PostureFit>)> = HashMap::new();
        let mut drawings: HashMap<String, Arc<LeafDrawing>> = HashMap::new();
        let mut retargets: HashMap<(String, String), Arc<Retarget>> = HashMap::new();
        let mut specs = Vec::new();
        for (gi, g) in scene.groups.iter().enumerate() {
            if let Entry::Vacant(slot) = motion.entry(g.example.clone()) {
                let clip = match read.clips.get(&g.example) {
                    Some(clip) => clip.clone(),
                    None => crate::example::load_named(&g.example, base)?,
                };
                let posture = PostureFit::fit(&clip, &KeyChoice::default(), FitModel::Shared)
                    .map_err(|e| FileError::new(&g.example, e.to_string()))?;
                let lib = UnitLibrary::new(clip, TrendOperator::default())
                    .map_err(|source| SceneError::Synth { group: gi, source })?;
                slot.insert((Arc::new(lib), Arc::new(posture)));
            }
            let leaf_key = g.drawing_key(gi);
            if let Entry::Vacant(slot) = drawings.entry(leaf_key.clone()) {
                let drawing = match &g.drawing {
                    Some(d) => d.clone(),
                    None => match read.drawings.get(&g.leaf) {
                        Some(drawing) => drawing.clone(),
                        None => crate::leaf::load_named(&g.leaf, base)?,
                    },
                };
                slot.insert(Arc::new(drawing));
            }
            if let Entry::Vacant(slot) = retargets.entry((g.example.clone(), leaf_key.clone())) {
                let (lib, posture) = &motion[&g.example];
                let d = &drawings[&leaf_key];
                slot.insert(Arc::new(Retarget::from_drawing(
                    &d.points,
                    &d.parts,
                    &lib.clip.rest,
                    &lib.clip.parts,
                    posture,
                )));
            }
            let trend = g.trend_curve(base)?;
            let times = spawn_times(scene, gi, music.as_ref().map(|m| m.rhythm.as_ref()))
                .map_err(|n| too_many(n.saturating_add(specs.len())))?;
            if specs.len() + times.len() > MAX_LEAVES {
                return Err(too_many(specs.len() + times.len()));
            }
            specs.extend(group_specs(scene, gi, &trend, times));
        }
        let leaves: Result<Vec<LeafInstance>, SceneError> = specs
            .into_par_iter()
            .map(|s| {
                let g = &scene.groups[s.group];
                let (lib, posture) = &motion[&g.example];
                let scaled = TrendCurve {
                    kind: s.trend.kind,
                    points: s.trend.points.iter().map(|p| *p / s.scale).collect(),
                };
                let path = scaled
                    .to_path()
                    .map_err(|e| FileError::new(format!("groups[{}].trend", s.group), e.to_string()))?;
                let options = SynthOptions {
                    mode: g.mode,
                    seed: s.seed,
                    placement: g.placement,
                    ..SynthOptions::default()
                };
                let track = TrendTrack::new(&path, lib);
                let edits = g.edits();
                let plan = match sync {
                    Some(m) => m.plan(lib, &track, &options, &edits, offset + s.spawn),
                    None => lib.plan(&track, &options, &edits),
                }
                .map_err(|source| SceneError::Synth { group: s.group, source })?;
                Ok(LeafInstance {
                    group: s.group,
                    index: s.index,
                    animation: Animation {
                        library: lib.clone(),
                        posture: posture.clone(),
                        leaf: retargets[&(g.example.clone(), g.drawing_key(s.group))].clone(),
                        plan,
                        scale: s.scale,
                        start: s.spawn,
                        stretch: Stretch::for_library(g.stretch.or(lib.clip.stretch), lib),
                    },
                    color: s.color,
                    at_end: g.at_end.clone(),
                    drawing: drawings[&g.drawing_key(s.group)].clone(),
                })
            })
            .collect();
        let beats = music.as_ref().map_or_else(Vec::new, |m| scene_beats(&m.rhythm, offset));
        Ok(Self { leaves: leaves?, beats })
    }
}

/// The scene asks for `n` leaves: more than [`MAX_LEAVES`].
fn too_many(n: usize) -> SceneError {
    SceneError::Problems(vec![Problem::too_many_leaves(n)])
}

/// The scene's music, analysed (cached) with its overrides applied, ready for sync; `None` without music.
pub fn load_music(scene: &Scene, base: &Path) -> Result<Option<MusicSync>, SceneError> {
    let Some(m) = &scene.music else {
        return Ok(None);
    };
    let overrides = crate::sync::Overrides {
        beats: m.beats.as_ref().map(|f| resolve(base, f)),
        tempo: m.tempo,
        bar: m.bar,
        markers: m.markers.as_ref().map(|f| resolve(base, f)),
    };
    let rhythm = Rhythm::load(&resolve(base, &m.path), &overrides).map_err(|e| match e {
        crate::sync::RhythmError::File(f) => SceneError::File(f),
        other => SceneError::Music(other.to_string()),
    })?;
    Ok(Some(MusicSync::new(rhythm, m.settings.clone())))
}

/// When group `gi`'s leaves spawn, scene seconds, looping included; `Err` with the count when that is more than
/// [`MAX_LEAVES`] (a looping group of a day's scene at a high rate), counted before any is made.
pub(crate) fn spawn_times(scene: &Scene, gi: usize, rhythm: Option<&Rhythm>) -> Result<Vec<f64>, usize> {
    let g = &scene.groups[gi];
    let offset = scene.music.as_ref().map_or(0.0, |m| m.offset);
    // Music times in scene time, from the scene's start to its end.
    let in_scene = |music: &mut dyn Iterator<Item = f64>| -> Vec<f64> {
        music
            .map(|t| t - offset)
            .filter(|t| (0.0..scene.duration).contains(t))
            .collect()
    };
    let bursts = |at: usize| at.saturating_mul(g.count);
    let burst = |at: Vec<f64>| -> Vec<f64> { at.iter().flat_map(|t| std::iter::repeat_n(*t, g.count)).collect() };
    let times: Vec<f64> = match &g.spawn {
        Spawn::AtStart => vec![0.0; g.count],
        Spawn::Rate(r) => (0..g.count).map(|k| k as f64 / r).collect(),
        Spawn::Times(ts) => ts.clone(),
        Spawn::Beats { every, first } => {
            let beats = in_scene(&mut rhythm.map_or(&[][..], |r| &r.beats[..]).iter().copied());
            let at: Vec<f64> = beats.into_iter().skip(*first).step_by((*every).max(1)).collect();
            if bursts(at.len()) > MAX_LEAVES {
                return Err(bursts(at.len()));
            }
            burst(at)
        }
        Spawn::Markers(label) => {
            let at = in_scene(
                &mut rhythm
                    .map_or(&[][..], |r| &r.markers[..])
                    .iter()
                    .filter(|m| &m.label == label)
                    .map(|m| m.time),
            );
            if bursts(at.len()) > MAX_LEAVES {
                return Err(bursts(at.len()));
            }
            burst(at)
        }
    };
    // A looping group starts over after its last spawn (one spawn interval later) until the scene ends; groups
    // spawned by the music follow it instead.
    let period = match (&g.spawn, times.last()) {
        (Spawn::Beats { .. } | Spawn::Markers(_), _) => scene.duration,
        (Spawn::Rate(r), Some(last)) => last + 1.0 / r,
        (_, Some(last)) if *last > 0.0 => *last + times.first().copied().unwrap_or(0.0).max(0.5),
        _ => scene.duration,
    };
    // A time at or past the scene's end would be planned and never shown (the period above still counts it, so a
    // looping group loops as it always did).
    let times: Vec<f64> = times.into_iter().filter(|t| *t < scene.duration).collect();
    let loops = if g.looping && period > 0.0 {
        (scene.duration / period).ceil().max(1.0)
    } else {
        1.0
    };
    // At most this many (each loop keeps the times inside the scene).
    let most = times.len() as f64 * loops;
    if most > MAX_LEAVES as f64 {
        return Err(most.min(usize::MAX as f64) as usize);
    }
    let mut all = times.clone();
    if g.looping && period > 0.0 {
        let mut k = 1.0;
        while k * period < scene.duration {
            all.extend(times.iter().map(|t| t + k * period).filter(|t| *t < scene.duration));
            k += 1.0;
        }
    }
    Ok(all)
}

/// The seeded choices of one group's leaves, spawning at `all` (its [`spawn_times`]).
fn group_specs(scene: &Scene, gi: usize, trend: &TrendCurve, all: Vec<f64>) -> Vec<Spec> {
    let g = &scene.groups[gi];
    let mut rng = ChaCha8Rng::seed_from_u64(
        scene.seed ^ g.seed.rotate_left(17) ^ (gi as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15),
    );
    all.into_iter()
        .enumerate()
        .map(|(index, spawn)| {
            let offset = DVec2::new(spread(&mut rng, g.spread.0), spread(&mut rng, g.spread.1));
            let points = trend
                .points
                .iter()
                .map(|p| *p + offset + DVec2::new(spread(&mut rng, g.jitter), spread(&mut rng, g.jitter)))
                .collect();
            let scale = if g.scale.1 > g.scale.0 {
                rng.random_range(g.scale.0..=g.scale.1)
            } else {
                g.scale.0
            };
            let color = g.palette[rng.random_range(0..g.palette.len())];
            let seed = rng.random::<u64>();
            Spec {
                group: gi,
                index,
                trend: TrendCurve {
                    kind: trend.kind,
                    points,
                },
                scale,
                color,
                spawn,
                seed,
            }
        })
        .collect()
}

fn spread(rng: &mut ChaCha8Rng, half: f64) -> f64 {
    if half > 0.0 {
        rng.random_range(-half..=half)
    } else {
        0.0
    }
}
