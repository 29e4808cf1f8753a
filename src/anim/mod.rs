//! `Animation`: one leaf's motion, the plan (trajectory T, paper section III) joined with the retargeted postures
//! (eq. 7, section IV). [`Animation::pose_at`] is the one function every renderer and the runtime call; nothing
//! downstream re-derives motion.

use std::sync::Arc;

use glam::{DAffine2, DMat2, DVec2};
use serde::{Deserialize, Serialize};

use crate::posture::fit::blend_into;
use crate::posture::{PostureFit, Retarget};
use crate::signal::frame_position;
use crate::synth::plan::UnitCache;
use crate::synth::{Plan, UnitLibrary};
use crate::trajectory::units::mirror;

/// A leaf's drawn pose at one instant, in scene units (y up).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LeafPose {
    /// Time of the pose, seconds.
    pub t: f64,
    /// O(t), the leaf's origin.
    pub origin: DVec2,
    /// The leaf drawing's points, placed.
    pub points: Vec<DVec2>,
    /// The leaf shows its back: [`PostureFit::side`] of the pose (mirrored with its unit) is negative.
    pub flipped: bool,
    /// The plan unit playing (also where the next evaluation starts looking: leaves move forward in time).
    #[serde(default)]
    pub unit: usize,
}

/// Eq. 7's inputs at one instant: the key weights w_m and affines A_m that blend the retargeted keys KL*_m
/// ([`Retarget::keys`]). A renderer that blends on its own (a GPU skinning the keys) gets the same points as
/// [`LeafPose::points`] from them: `origin + squash * (scale * mirror(sum_m w_m A_m KL*_m))`, with `mirror`
/// negating x when `mirrored`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct KeyBlend {
    /// w_m, on the simplex (w >= 0, sum w = 1), one per key; empty for a pose taken without its points (see
    /// [`Animation::frame_into`]).
    pub weights: Vec<f64>,
    /// A_m, one per key, in the leaf's canonical frame (before mirroring and scale); empty as `weights` is.
    pub affines: Vec<DAffine2>,
    /// The unit playing is mirrored (x -> -x about the origin).
    pub mirrored: bool,
    /// The squash-and-stretch matrix ([`Stretch`]), applied last, about the origin; `None` for none.
    pub squash: Option<DMat2>,
    /// Where in the posture fit's frames the weights and affines were taken: frame `floor` blended toward the next
    /// by the fraction (a renderer holding every frame's products w_m A_m interpolates them itself).
    #[serde(default)]
    pub frame: f64,
}

impl KeyBlend {
    /// M in `origin + M sum_m w_m A_m KL*_m`: the squash times the scale times the mirror. The CPU's own path
    /// applies the same factors one after another (see [`Animation::pose_into`]); the products agree to rounding.
    pub fn placement(&self, scale: f64) -> DMat2 {
        let mirror = if self.mirrored { -1.0 } else { 1.0 };
        self.squash.unwrap_or(DMat2::IDENTITY) * DMat2::from_diagonal(DVec2::new(mirror * scale, scale))
    }
}

/// Everything one leaf's motion needs. The library, posture fit and retarget are shared by every leaf of the same
/// example and drawing; the plan and placement are the leaf's own.
#[derive(Debug, Clone)]
pub struct Animation {
    /// Shared unit library of the example.
    pub library: Arc<UnitLibrary>,
    /// Shared posture fit of the example clip.
    pub posture: Arc<PostureFit>,
    /// Shared key postures KL*_m of the leaf drawing.
    pub leaf: Arc<Retarget>,
    /// The leaf's trajectory plan, in the example's units.
    pub plan: Plan,
    /// Scale of the leaf: multiplies both its drawing and its swing (the plan was made along the trend divided by it).
    pub scale: f64,
    /// Output time at which the leaf starts (its spawn time), seconds.
    pub start: f64,
    /// Squash-and-stretch along the motion, when asked for (off by default).
    pub stretch: Option<Stretch>,
}

pub use crate::example::clip::STRETCH_RANGE;

/// Squash-and-stretch (the animation principle, Thomas & Johnston, "The Illusion of Life", 1981), an explicit,
/// bounded style on a clip or scene group: the posed leaf is stretched along its direction of motion by
/// 1 + (amount - 1) min(1, speed / reference) and squashed across it by the inverse, so its area is kept and its
/// extent grows by at most `amount`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stretch {
    /// The largest stretch, within [`STRETCH_RANGE`].
    pub amount: f64,
    /// The speed at which the full stretch is reached, example units per second: the example's own 95th
    /// percentile origin speed.
    pub reference_speed: f64,
}

impl Stretch {
    /// `amount` for leaves of `library`'s example (`None` for no stretch, or an amount of 1).
    pub fn for_library(amount: Option<f64>, library: &UnitLibrary) -> Option<Self> {
        let amount = amount.filter(|a| *a > 1.0)?.min(*STRETCH_RANGE.end());
        let clip = &library.clip;
        let origins = clip.origins();
        let mut speeds: Vec<f64> = origins.windows(2).map(|w| w[0].distance(w[1]) * clip.fps).collect();
        speeds.sort_by(f64::total_cmp);
        let reference = speeds.get(speeds.len() * 95 / 100).copied().unwrap_or(0.0);
        Some(Self {
            amount,
            reference_speed: reference.max(1e-9),
        })
    }
}

impl Animation {
    /// The pose at scene time `t` (seconds). Before the start it is the first pose, after the end the last: the
    /// caller decides what a leaf does outside its plan (waits, lands, fades).
    pub fn pose_at(&self, t: f64) -> LeafPose {
        let mut out = LeafPose {
            t,
            origin: DVec2::ZERO,
            points: Vec::new(),
            flipped: false,
            unit: 0,
        };
        self.pose_into(t, &mut out);
        out
    }

    /// [`pose_at`](Self::pose_at) written into `out`, reusing its point buffer: the runtime's per-frame path, which
    /// allocates nothing once `out` has its points (for up to 8 keys, which the default key choice never exceeds).
    pub fn pose_into(&self, t: f64, out: &mut LeafPose) {
        self.pose_with(t, out, true, None, &mut UnitCache::default());
    }

    /// The pose at `t` without its points: time, origin and side only (`out.points` is left empty). This is what
    /// stepping a simulation needs; the points cost 20 times as much and only a drawing needs them.
    pub fn place_into(&self, t: f64, out: &mut LeafPose) {
        self.pose_with(t, out, false, None, &mut UnitCache::default());
    }

    /// [`pose_into`](Self::pose_into) (with `points`) or [`place_into`](Self::place_into) (without), and eq. 7's
    /// inputs written into `blend` (its buffers reused): what a renderer that blends the keys itself needs. Without
    /// `points` the blend holds the frame position, mirror and squash, and no weights or affines: those are the
    /// shared [`PostureFit::frames`]' at [`KeyBlend::frame`], which a GPU holds once per clip. The pose is the same,
    /// bit for bit, as without the blend.
    pub fn frame_into(&self, t: f64, out: &mut LeafPose, blend: &mut KeyBlend, points: bool) {
        self.pose_with(t, out, points, Some(blend), &mut UnitCache::default());
    }

    /// [`frame_into`](Self::frame_into), keeping what stays the same across a plan unit in `cache` (see
    /// [`Plan::place_cached`]): the runtime's per-frame path for a leaf stepped through its plan. The same bits.
    pub fn frame_cached(&self, t: f64, out: &mut LeafPose, blend: &mut KeyBlend, points: bool, cache: &mut UnitCache) {
        self.pose_with(t, out, points, Some(blend), cache);
    }

    fn pose_with(
        &self,
        t: f64,
        out: &mut LeafPose,
        points: bool,
        mut blend: Option<&mut KeyBlend>,
        cache: &mut UnitCache,
    ) {
        const STACK_KEYS: usize = crate::posture::fit::MAX_KEYS;
        let local = t - self.start;
        let (i, f, origin) = self.plan.place_cached(&self.library, local, out.unit, cache);
        out.unit = i;
        // (From the cache, which now holds unit i: the plan's units are not read again.)
        let mirrored = cache.mirrored();
        let origin = origin * self.scale;
        let frames = &self.posture.frames;
        let last = frames.len() - 1;
        let (k, u) = frame_position(f, last);
        if let Some(b) = blend.as_deref_mut() {
            b.frame = f.clamp(0.0, last as f64);
        }
        let (a, b) = (&frames[k], &frames[(k + 1).min(last)]);
        let m = a
            .weights
            .len()
            .min(b.weights.len())
            .min(a.affines.len())
            .min(b.affines.len());
        // Weights interpolate on the simplex (a convex combination of two points on it stays on it). Eq. (3) fixes
        // only the products w_m A_m: a key's affine is unconstrained in a frame where its weight is near zero, and
        // can be huge there. Interpolating weights and affines separately would multiply such an affine by the
        // other frame's weight between the two frames (a leaf posed between example frames, as any playback rate
        // but 1 poses it, grew to 5.4 times its drawing). So the products interpolate, and each affine is the
        // interpolated product over the interpolated weight: the pose is exactly the blend of the two frames'.
        let weight = |j: usize| a.weights[j] + (b.weights[j] - a.weights[j]) * u;
        // The two frames' shares of key j's interpolated affine (`None`: frame a's own).
        let shares = |j: usize| {
            let w = weight(j);
            (u != 0.0 && w > 1e-12).then(|| (a.weights[j] * (1.0 - u) / w, b.weights[j] * u / w))
        };
        let linear = |j: usize, share: Option<(f64, f64)>| {
            let (p, q) = (&a.affines[j].matrix2, &b.affines[j].matrix2);
            share.map_or(*p, |(sp, sq)| {
                DMat2::from_cols(p.x_axis * sp + q.x_axis * sq, p.y_axis * sp + q.y_axis * sq)
            })
        };
        let affine = |j: usize| {
            let share = shares(j);
            let (p, q) = (&a.affines[j], &b.affines[j]);
            DAffine2 {
                matrix2: linear(j, share),
                translation: share.map_or(p.translation, |(sp, sq)| p.translation * sp + q.translation * sq),
            }
        };
        if !points {
            // A placement needs only the side: each key's weight and linear part, not its affine whole.
            let det = self
                .posture
                .side_between(k, u)
                .unwrap_or_else(|| self.posture.side_of((0..m).map(|j| (weight(j), linear(j, shares(j))))));
            self.place(t, origin, mirrored, det, out, blend, None);
            return;
        }
        if m <= STACK_KEYS {
            let mut weights = [0.0f64; STACK_KEYS];
            let mut affines = [DAffine2::IDENTITY; STACK_KEYS];
            for j in 0..m {
                (weights[j], affines[j]) = (weight(j), affine(j));
            }
            self.place_points(t, origin, mirrored, &weights[..m], &affines[..m], out, blend);
        } else {
            let weights: Vec<f64> = (0..m).map(weight).collect();
            let affines: Vec<DAffine2> = (0..m).map(affine).collect();
            self.place_points(t, origin, mirrored, &weights, &affines, out, blend);
        }
    }

    /// Blends the retargeted keys (eq. 7) into `out`, placed at `origin` and mirrored with the unit, after
    /// [`Animation::place`] (with the keys' weights and affines).
    #[allow(clippy::too_many_arguments)]
    fn place_points(
        &self,
        t: f64,
        origin: DVec2,
        mirrored: bool,
        weights: &[f64],
        affines: &[DAffine2],
        out: &mut LeafPose,
        blend: Option<&mut KeyBlend>,
    ) {
        let det = self.posture.side(weights, affines);
        let squash = self.place(t, origin, mirrored, det, out, blend, Some((weights, affines)));
        blend_into(weights, affines, &self.leaf.keys, &mut out.points);
        for o in out.points.iter_mut() {
            let p = mirror(*o, mirrored) * self.scale;
            *o = origin + squash.map_or(p, |m| m * p);
        }
    }

    /// Sets the time, origin and side (from `det`, [`PostureFit::side`]) in `out`, and the blend's frame
    /// inputs, with the keys' weights and affines where `keys` has them (a pose with its points). Returns the
    /// squash, which only a drawing or a blend asked for needs (it costs two more plan lookups).
    #[allow(clippy::too_many_arguments)]
    fn place(
        &self,
        t: f64,
        origin: DVec2,
        mirrored: bool,
        det: f64,
        out: &mut LeafPose,
        blend: Option<&mut KeyBlend>,
        keys: Option<(&[f64], &[DAffine2])>,
    ) -> Option<DMat2> {
        out.t = t;
        out.origin = origin;
        out.flipped = (det < 0.0) != mirrored;
        let squash = if keys.is_some() || blend.is_some() {
            self.stretch.and_then(|s| self.squash(t, out.unit, &s))
        } else {
            None
        };
        if let Some(b) = blend {
            // Without points, the keys stay in the shared posture fit (a GPU holds every frame's products and
            // interpolates them at `b.frame`): copying them per leaf would be most of a placement's memory traffic.
            b.weights.clear();
            b.affines.clear();
            if let Some((weights, affines)) = keys {
                b.weights.extend_from_slice(weights);
                b.affines.extend_from_slice(affines);
            }
            b.mirrored = mirrored;
            b.squash = squash;
        }
        if keys.is_none() {
            out.points.clear();
        }
        squash
    }

    /// The squash-and-stretch matrix at `t` (see [`Stretch`]), from the origin's velocity over half an example frame
    /// either side; `None` where the leaf does not move.
    fn squash(&self, t: f64, unit: usize, s: &Stretch) -> Option<DMat2> {
        let h = 0.5 / self.library.trajectory.fps.max(1e-9);
        let local = t - self.start;
        let at = |x: f64| self.plan.place_near(&self.library, x, unit).2;
        let v = (at(local + h) - at(local - h)) / (2.0 * h);
        let speed = v.length();
        if speed <= 1e-12 {
            return None;
        }
        let k = 1.0 + (s.amount - 1.0) * (speed / s.reference_speed).min(1.0);
        let d = v / speed;
        let n = d.perp();
        // k along d, 1/k along n: R diag(k, 1/k) R^T.
        Some(DMat2::from_cols(
            d * (k * d.x) + n * (n.x / k),
            d * (k * d.y) + n * (n.y / k),
        ))
    }

    /// When the leaf's plan ends, scene seconds.
    pub fn end(&self) -> f64 {
        self.start + self.plan.duration
    }
}
