//! What a built scene shows at time t, for any renderer: each visible leaf's pose, eq. 7's inputs
//! ([`KeyBlend`]), the side it shows and that side's colour, its scale, opacity and drawing. The rules of a leaf's
//! life (it appears at its spawn time, falls along its plan, then lands and fades or disappears, as its group's
//! [`AtEnd`] says) live here once; the offline rasterizer, the pose export and the Bevy plugin are adapters that
//! draw or store what this module computes.
//!
//! [`frame_at`] is a function of time alone (a render farm evaluates any frame in any order). A runtime stepping
//! forward keeps a [`LeafCursor`] per leaf instead: it starts each lookup from the unit the leaf was in and
//! remembers that the leaf has landed, and gives the same poses, bit for bit.
//!
//! [`look`] says how a frame is drawn (sky, leaf colours, line widths), for every renderer alike.

use crate::anim::{Animation, KeyBlend, LeafPose};
use crate::leaf::LeafDrawing;

pub mod look;
pub mod packed;
use crate::scene::{AtEnd, LeafInstance, Rgb, SceneLeaves};
use crate::synth::plan::UnitCache;

/// Which side of a leaf faces the camera.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect))]
pub enum LeafSide {
    /// The front (the drawing as drawn).
    #[default]
    Front,
    /// The back: the pose is flipped (the blended affine has a negative determinant, mirrored with its unit).
    Back,
}

impl LeafSide {
    /// The side a pose shows.
    pub fn of(pose: &LeafPose) -> Self {
        if pose.flipped { Self::Back } else { Self::Front }
    }
}

/// The colour a leaf of colour `c` shows: its own on the front, paler on its back (`flipped`). Every renderer
/// shades with this one function, so a window and a video agree.
pub fn side_color(c: Rgb, flipped: bool) -> Rgb {
    if flipped { mix(c, (236, 226, 196), 0.4) } else { c }
}

/// `a` moved toward `b` by `u` in sRGB, rounded.
pub fn mix(a: Rgb, b: Rgb, u: f64) -> Rgb {
    let m = |x: u8, y: u8| (x as f64 + (y as f64 - x as f64) * u).round().clamp(0.0, 255.0) as u8;
    (m(a.0, b.0), m(a.1, b.1), m(a.2, b.2))
}

/// Where a leaf is in its life at some time, from its spawn time, its plan's end and its group's [`AtEnd`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Visibility {
    /// Before its spawn time: not shown yet.
    Waiting,
    /// Between its spawn time and its plan's end: shown at full opacity.
    Falling,
    /// Landed ([`AtEnd::LandAndFade`]) and fading: shown at this opacity, in (0, 1].
    Fading(f64),
    /// Despawned at its end, or faded out.
    Gone,
}

impl Visibility {
    /// The visibility of a leaf with `animation` and `at_end` at scene time `t`.
    pub fn at(animation: &Animation, at_end: &AtEnd, t: f64) -> Self {
        if t < animation.start {
            return Self::Waiting;
        }
        let end = animation.end();
        if t < end {
            return Self::Falling;
        }
        match *at_end {
            AtEnd::Despawn => Self::Gone,
            AtEnd::LandAndFade(seconds) => {
                let f = if seconds > 0.0 { 1.0 - (t - end) / seconds } else { 0.0 };
                if f <= 0.0 { Self::Gone } else { Self::Fading(f) }
            }
        }
    }

    /// The opacity a shown leaf has (1 falling, toward 0 fading); `None` when it is not shown.
    pub fn opacity(self) -> Option<f64> {
        match self {
            Self::Falling => Some(1.0),
            Self::Fading(f) => Some(f),
            Self::Waiting | Self::Gone => None,
        }
    }
}

/// What one leaf shows at one time.
#[derive(Debug, Clone)]
pub struct LeafFrame<'a> {
    /// Index of the leaf in [`SceneLeaves::leaves`].
    pub index: usize,
    /// The pose ([`Animation::pose_at`]).
    pub pose: LeafPose,
    /// Eq. 7's inputs behind the pose, for renderers that blend the keys themselves.
    pub blend: KeyBlend,
    /// The side facing the camera.
    pub side: LeafSide,
    /// The leaf's own colour (its front).
    pub color: Rgb,
    /// The colour of the side shown ([`side_color`]).
    pub shade: Rgb,
    /// The leaf's scale (larger is nearer).
    pub scale: f64,
    /// 1 falling, toward 0 fading.
    pub opacity: f64,
    /// Its drawing's layout (outline order, veins).
    pub drawing: &'a LeafDrawing,
}

impl<'a> LeafFrame<'a> {
    /// What leaf `index` of `leaves` shows at `t`; `None` when it is not shown then.
    pub fn at(leaves: &'a SceneLeaves, index: usize, t: f64) -> Option<Self> {
        let leaf = leaves.leaves.get(index)?;
        let opacity = Visibility::at(&leaf.animation, &leaf.at_end, t).opacity()?;
        let mut pose = LeafPose {
            t,
            origin: glam::DVec2::ZERO,
            points: Vec::new(),
            flipped: false,
            unit: 0,
        };
        let mut blend = KeyBlend::default();
        leaf.animation.frame_into(t, &mut pose, &mut blend, true);
        Some(Self {
            index,
            side: LeafSide::of(&pose),
            shade: side_color(leaf.color, pose.flipped),
            pose,
            blend,
            color: leaf.color,
            scale: leaf.animation.scale,
            opacity,
            drawing: &leaf.drawing,
        })
    }
}

/// The scene times at which a leaf's swings land: each unit's planned accent after the music's time warp
/// ([`planned_accents`](crate::sync::detect::planned_accents)), from its spawn time; increasing.
pub fn accents(animation: &Animation) -> Vec<f64> {
    crate::sync::detect::planned_accents(&animation.library, &animation.plan)
        .into_iter()
        .map(|a| a + animation.start)
        .collect()
}

/// Every leaf shown at scene time `t`, in scene order. A function of `t` alone.
pub fn frame_at(leaves: &SceneLeaves, t: f64) -> Vec<LeafFrame<'_>> {
    (0..leaves.leaves.len())
        .filter_map(|i| LeafFrame::at(leaves, i, t))
        .collect()
}

/// Sorts `frames` far (small) leaves first, the order a painter's-algorithm renderer draws them in; ties keep
/// their order (scene order from [`frame_at`]), so the order never depends on anything but the scene.
pub fn by_depth(frames: &mut [LeafFrame]) {
    frames.sort_by(|a, b| a.scale.total_cmp(&b.scale));
}

/// What a [`LeafCursor`] step reports about the leaf's life.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// Where the leaf is in its life now.
    pub visibility: Visibility,
    /// The leaf landed on this step (the first step at or after the end of a [`AtEnd::LandAndFade`] leaf).
    pub landed: bool,
}

/// One leaf's state while a runtime steps time forward: the plan unit it was last in (where the next pose lookup
/// starts, so a step costs O(1) instead of a search from the first unit), whether it has landed, and its next
/// accent (so finding the accents an update crossed costs two comparisons, not a search of the leaf's accents), and
/// what stays the same across the unit it is in ([`UnitCache`]). A cursor follows one leaf's animation. In the Bevy
/// plugin it is a component of its own, beside `LeafState`, so what only the stepping reads stays out of the memory
/// a renderer or game logic reads.
// In declared order (`repr(C)`): what an update with nothing to do reads first, in one cache line.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "bevy", derive(bevy::ecs::component::Component))]
#[repr(C)]
pub struct LeafCursor {
    /// The next accent to report: the scene times of the one before it (-inf for none) and of it (+inf for none),
    /// its unit and its number among the leaf's accents. NaN until the first look.
    before: f64,
    next: f64,
    next_unit: u32,
    next_number: u32,
    /// When the leaf's plan ends (NaN until the first step).
    end: f64,
    landed: bool,
    unit: usize,
    cache: UnitCache,
}

impl Default for LeafCursor {
    fn default() -> Self {
        Self {
            unit: 0,
            cache: UnitCache::EMPTY,
            landed: false,
            next_unit: 0,
            next_number: 0,
            before: f64::NAN,
            next: f64::NAN,
            end: f64::NAN,
        }
    }
}

impl LeafCursor {
    /// A cursor at the first unit, not landed.
    pub fn new() -> Self {
        Self::default()
    }

    /// Calls `found(number, time)` for each of the leaf's accents ([`accents`]) at scene times in `(after, upto]`,
    /// in order: the accents a clock update that crossed that span passed. Stepping forward it costs O(1) plus
    /// the accents found; after a seek the next accent is found again by bisection.
    pub fn accents(&mut self, animation: &Animation, after: f64, upto: f64, mut found: impl FnMut(usize, f64)) {
        let (plan, lib) = (&animation.plan, &*animation.library);
        let time = |i: usize| plan.accent_time(lib, i).map_or(f64::INFINITY, |a| a + animation.start);
        // Not where the last update left it (first look, seek, or a clock that went back): find it again.
        if !(self.before <= after && after < self.next) {
            // The first unit whose accent is after `after` (accent times increase with the unit).
            let (mut i, mut hi) = (0, plan.unit_count());
            while i < hi {
                let mid = (i + hi) / 2;
                if time(mid) <= after { i = mid + 1 } else { hi = mid }
            }
            self.next_unit = i as u32;
            self.next_number = (0..i).filter(|&k| plan.has_accent(lib, k)).count() as u32;
            self.before = if i == 0 { f64::NEG_INFINITY } else { time(i - 1) };
            self.next = time(i);
        }
        while self.next <= upto {
            found(self.next_number as usize, self.next);
            self.next_number += 1;
            self.next_unit += 1;
            self.before = self.next;
            self.next = time(self.next_unit as usize);
        }
    }

    /// Whether an update that crossed `(after, upto]` to `now` has nothing to do for the leaf: no accent crossed
    /// (the cursor is where the last update left it) and its plan not ended (so it neither lands nor fades). Then
    /// [`accents`](Self::accents) would find none and [`step`](Self::step) would say it is falling (or waiting), and
    /// a runtime that does not pose the leaf skips it, reading nothing but this cursor.
    #[inline]
    pub fn quiet(&self, after: f64, upto: f64, now: f64) -> bool {
        self.before <= after && after < self.next && upto < self.next && now < self.end
    }

    /// The plan unit the leaf was last posed in.
    pub fn unit(&self) -> usize {
        self.unit
    }

    /// Whether the leaf has landed (its plan ended and it lands, per [`AtEnd::LandAndFade`]).
    pub fn landed(&self) -> bool {
        self.landed
    }

    /// Poses `animation` at `t` into `out` and eq. 7's inputs into `blend`, starting from the unit the leaf was
    /// in; with `points` false only time, origin and side (see [`Animation::place_into`]). The same bits as
    /// [`Animation::pose_at`].
    pub fn pose(&mut self, animation: &Animation, t: f64, out: &mut LeafPose, blend: &mut KeyBlend, points: bool) {
        out.unit = self.unit;
        animation.frame_cached(t, out, blend, points, &mut self.cache);
        self.unit = out.unit;
    }

    /// The life of `leaf` at `t`, noting the landing the first time a landing leaf is at or past its end.
    pub fn step(&mut self, leaf: &LeafInstance, t: f64) -> Step {
        self.end = leaf.animation.end();
        let visibility = Visibility::at(&leaf.animation, &leaf.at_end, t);
        let ended = matches!(visibility, Visibility::Fading(_) | Visibility::Gone);
        let landed = ended && !self.landed && matches!(leaf.at_end, AtEnd::LandAndFade(_));
        self.landed |= landed;
        Step { visibility, landed }
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;
    use crate::scene::Scene;

    /// Two landing leaves (one fading half a second, one at once) and one that despawns.
    fn leaves() -> SceneLeaves {
        let scene = Scene::parse(
            r#"(
                fps: 24.0,
                duration: 8.0,
                groups: [
                    (example: "flutter_gentle", leaf: "birch", count: 1, at_end: LandAndFade(0.5),
                     trend: (kind: Polyline, points: [(0.0, 0.0), (0.0, -3.0)])),
                    (example: "tumble_steady", leaf: "maple", count: 1, spawn: Times([0.5]), at_end: Despawn,
                     trend: (kind: Polyline, points: [(3.0, 0.0), (3.0, -3.0)])),
                    (example: "flutter_gentle", leaf: "oak", count: 1, at_end: LandAndFade(0.0),
                     trend: (kind: Polyline, points: [(6.0, 0.0), (6.0, -3.0)])),
                ],
            )"#,
            Path::new("frame.ron"),
        )
        .unwrap();
        SceneLeaves::build(&scene, Path::new(".")).unwrap()
    }

    #[test]
    fn the_accent_cursor_reports_what_each_update_crossed() {
        // Forward at an uneven pace, a seek back, a clock standing still, and a jump ahead: each span (after, upto]
        // gets exactly the accents inside it, numbered as in the leaf's list.
        let scene = Scene::parse(
            r#"(
                duration: 30.0,
                groups: [
                    (example: "flutter_gentle", leaf: "birch", count: 2, spawn: Rate(2.0),
                     trend: (kind: Polyline, points: [(0.0, 0.0), (0.0, -9.0)])),
                    (example: "tumble_steady", leaf: "maple", count: 1, spawn: Times([0.5]),
                     trend: (kind: Polyline, points: [(3.0, 0.0), (3.0, -9.0)])),
                ],
            )"#,
            Path::new("accents.ron"),
        )
        .unwrap();
        let leaves = SceneLeaves::build(&scene, Path::new(".")).unwrap();
        let (mut checked, mut quiets) = (0, 0);
        for leaf in &leaves.leaves {
            let all = accents(&leaf.animation);
            assert!(!all.is_empty(), "a leaf with no accent checks nothing");
            checked += all.len();
            let mut spans = Vec::new();
            let mut t = -0.3;
            for k in 0..60 {
                let next = t + 0.013 + 0.11 * ((k * 7 % 5) as f64 / 4.0);
                spans.push((t, next));
                t = next;
            }
            spans.extend([(1.2, 1.2), (1.2, 1.9), (1.9, 1.9), (1.9, 2.4), (6.0, 7.5), (7.5, 30.0)]);
            let mut cursor = LeafCursor::new();
            for &(after, upto) in &spans {
                let mut found = Vec::new();
                // A quiet update (the cursor alone says nothing happens) finds no accent and no end.
                let quiet = cursor.quiet(after, upto, upto);
                cursor.accents(&leaf.animation, after, upto, |k, time| found.push((k, time)));
                let step = cursor.step(leaf, upto);
                if quiet {
                    quiets += 1;
                    assert!(found.is_empty(), "quiet, yet accents {found:?} in ({after}, {upto}]");
                    assert!(
                        matches!(step.visibility, Visibility::Falling | Visibility::Waiting) && !step.landed,
                        "quiet, yet {step:?} at {upto}"
                    );
                }
                let expected: Vec<(usize, f64)> = all
                    .iter()
                    .copied()
                    .enumerate()
                    .filter(|(_, a)| after < *a && *a <= upto)
                    .collect();
                assert_eq!(found, expected, "span ({after}, {upto}]");
            }
        }
        assert!(checked >= 5, "{checked} accents");
        assert!(quiets >= 20, "{quiets} quiet updates");
    }

    #[test]
    fn visibility_follows_spawn_end_and_fade() {
        let leaves = leaves();
        let [fade, despawn, instant] = [0, 1, 2].map(|i| &leaves.leaves[i]);
        let at = |l: &LeafInstance, t: f64| Visibility::at(&l.animation, &l.at_end, t);
        assert_eq!(at(despawn, 0.25), Visibility::Waiting);
        assert_eq!(at(despawn, 0.5), Visibility::Falling);
        assert_eq!(at(despawn, despawn.animation.end()), Visibility::Gone);
        let end = fade.animation.end();
        assert_eq!(at(fade, end), Visibility::Fading(1.0));
        assert_eq!(at(fade, end + 0.25), Visibility::Fading(0.5));
        assert_eq!(at(fade, end + 0.5), Visibility::Gone);
        assert_eq!(at(instant, instant.animation.end()), Visibility::Gone);
        assert_eq!(Visibility::Fading(0.5).opacity(), Some(0.5));
        assert_eq!(Visibility::Waiting.opacity(), None);
    }

    #[test]
    fn a_cursor_lands_a_leaf_once_and_poses_it_as_pose_at() {
        let leaves = leaves();
        for leaf in &leaves.leaves {
            let a = &leaf.animation;
            let mut cursor = LeafCursor::new();
            let (mut pose, mut blend) = (a.pose_at(a.start), KeyBlend::default());
            let mut landings = 0;
            for k in 0..=((a.end() + 1.0) * 24.0) as usize {
                let t = k as f64 / 24.0;
                if t < a.start {
                    continue;
                }
                cursor.pose(a, t, &mut pose, &mut blend, true);
                assert_eq!(pose, a.pose_at(t), "t = {t}");
                let step = cursor.step(leaf, t);
                landings += usize::from(step.landed);
                assert_eq!(
                    cursor.landed(),
                    t >= a.end() && matches!(leaf.at_end, AtEnd::LandAndFade(_))
                );
            }
            assert_eq!(landings, usize::from(matches!(leaf.at_end, AtEnd::LandAndFade(_))));
        }
    }

    #[test]
    fn a_cursor_keeps_each_units_values_and_poses_the_same_bits_in_every_placement_and_with_music() {
        // Every placement, a synced group (swing gain and gusts from the music) and squash-and-stretch; stepped
        // forward at an uneven pace, then back through the plan (every unit found again), then one cursor handed to
        // another leaf: each pose the same bits as `pose_at`, which keeps nothing.
        let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
        let scene = Scene::parse(
            r#"(
                fps: 24.0,
                duration: 10.0,
                seed: 12,
                music: Some((path: "../assets/music/falling_light.ogg")),
                groups: [
                    (example: "flutter_gentle", leaf: "birch", count: 1, placement: Trend,
                     trend: (kind: Polyline, points: [(0.0, 0.0), (4.0, -12.0), (0.0, -24.0)])),
                    (example: "spiral_slow", leaf: "maple", count: 1, placement: Upright, stretch: Some(1.4),
                     trend: (kind: Polyline, points: [(3.0, 0.0), (9.0, -24.0)])),
                    (example: "chaotic_gusty", leaf: "oak", count: 1, placement: Rigid,
                     trend: (kind: Polyline, points: [(6.0, 0.0), (6.0, -24.0)])),
                ],
            )"#,
            &base.join("cursor.ron"),
        )
        .unwrap();
        let leaves = SceneLeaves::build(&scene, &base).unwrap();
        assert!(
            leaves.leaves.iter().any(|l| l.animation.plan.intensity.is_some()),
            "a leaf moves with the music"
        );
        let mut handed = LeafCursor::new();
        for leaf in &leaves.leaves {
            let a = &leaf.animation;
            assert!(
                a.plan.unit_count() > 3,
                "a plan of several units: {}",
                a.plan.unit_count()
            );
            let mut cursor = LeafCursor::new();
            let (mut pose, mut blend) = (a.pose_at(a.start), KeyBlend::default());
            let forward = (0..).map(|k| a.start + 0.013 * k as f64 + 0.02 * (k % 3) as f64);
            let times: Vec<f64> = forward.take_while(|t| *t <= a.end() + 0.5).collect();
            let back: Vec<f64> = times.iter().rev().step_by(7).copied().collect();
            let mut check = |cursor: &mut LeafCursor, t: f64| {
                let (mut expected, mut expected_blend) = (a.pose_at(t), KeyBlend::default());
                a.frame_into(t, &mut expected, &mut expected_blend, true);
                cursor.pose(a, t, &mut pose, &mut blend, true);
                assert_eq!(pose, expected, "t = {t}");
                assert_eq!(blend, expected_blend, "t = {t}");
            };
            for &t in times.iter().chain(&back) {
                check(&mut cursor, t);
            }
            for &t in times.iter().step_by(5) {
                check(&mut handed, t);
            }
        }
    }

    #[test]
    fn the_blend_gives_back_the_points() {
        let leaves = leaves();
        let mut shown = 0;
        for k in 0..8 * 24 {
            for f in frame_at(&leaves, k as f64 / 24.0) {
                let a = &leaves.leaves[f.index].animation;
                let mut blended = Vec::new();
                crate::posture::fit::blend_into(&f.blend.weights, &f.blend.affines, &a.leaf.keys, &mut blended);
                assert_eq!(blended.len(), f.pose.points.len());
                for (q, p) in blended.iter().zip(&f.pose.points) {
                    let m = crate::trajectory::units::mirror(*q, f.blend.mirrored) * a.scale;
                    let m = f.blend.squash.map_or(m, |s| s * m);
                    assert!((f.pose.origin + m).distance(*p) < 1e-12);
                }
                let w: f64 = f.blend.weights.iter().sum();
                assert!((w - 1.0).abs() < 1e-9, "weights sum to {w}");
                assert_eq!(f.side, LeafSide::of(&f.pose));
                assert_eq!(f.shade, side_color(f.color, f.pose.flipped));
                shown += 1;
            }
        }
        assert!(shown > 100, "{shown} leaf-frames");
    }
}
