//! The plan: which unit goes where, and how output time maps to example time. Evaluating it gives the synthesized
//! trajectory T at any time, so any output frame rate works.

use std::sync::Arc;

use glam::DVec2;
use serde::{Deserialize, Serialize};

use super::library::{Placement, UnitLibrary};
use super::matching::{Pick, TrendTrack};
use crate::path::PathPiece;
use crate::rhythm::intensity::LeafIntensity;
use crate::rhythm::warp::TimeWarp;
use crate::trajectory::UniformPath;
use crate::trajectory::units::mirror;

/// One unit of the synthesized trajectory T_i, as a plan stores it: the candidate that plays and where it starts in
/// the chain, 12 bytes. Everything else about the unit (its example frames, mirror, output timing, rate, arc of D and
/// detail shift) follows from the library, its neighbours and the plan's warp: [`Plan::unit`] gives it whole. A
/// leaf keeps only this per unit, so 100,000 leaves of 50 units hold 60 MB of plans, not 560 MB.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlannedUnit {
    /// Index into the library's candidates.
    pub candidate: u32,
    /// Example frames the plan plays before this unit: its nominal start is this over the example's fps.
    pub frames_before: u32,
    /// Arc length along the drawn trend D where the unit's trend starts. Along the trend a unit's arc ends where the
    /// next one's starts, so the chain is continuous at any precision.
    pub arc_start: f32,
}

/// A planned unit whole, as [`Plan::unit`] derives it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnitSpan {
    /// Index into the library's candidates.
    pub candidate: usize,
    /// The example unit it comes from.
    pub source: usize,
    /// Mirrored about the Y axis.
    pub mirrored: bool,
    /// First example frame of its motion.
    pub example_start: usize,
    /// Its length in example frames (the last unit along the trend stops where the leaf comes to rest).
    pub example_frames: usize,
    /// Output time at which the unit starts, seconds.
    pub start_time: f64,
    /// Time at which the unit starts at playback rate 1 (the plan's nominal time), seconds.
    pub nominal_start: f64,
    /// Mean playback rate over the unit (example seconds per output second).
    pub rate: f64,
    /// Arc length along the drawn trend D where the unit's trend starts.
    pub arc_start: f64,
    /// Arc length of D the unit covers (its example trend's length, scaled so the chain ends at D's end).
    pub arc_len: f64,
    /// Detail offset at the unit's start that joins it to the end of the unit before (placement along the trend),
    /// eased out to zero over the unit with a smoothstep, so T stays continuous and the turning points at both
    /// ends keep their timing.
    pub shift: DVec2,
}

impl UnitSpan {
    /// Output duration, seconds.
    pub fn duration(&self, example_fps: f64) -> f64 {
        self.example_frames as f64 / example_fps / self.rate
    }
}

/// What placing T in one unit needs that stays the same across the unit: its example frames, mirror, arc of D and
/// the trend's arc at its ends, its start shift, and the music's gain and gust at its ends. [`Plan::place_cached`]
/// finds it once when a leaf enters the unit, so each later evaluation in the unit costs only what moves; every
/// value is computed as the uncached path computes it, so the poses are the same bits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnitCache {
    /// The plan (its units' address), the library (its address) and the unit the values are for; `usize::MAX`
    /// for none. Addresses tell apart the plans and libraries alive together; a cursor follows one leaf, so a plan
    /// freed and another made at its address never meets a cache of the old one.
    plan: usize,
    lib: usize,
    unit: usize,
    /// The unit's example frames `[lo, hi]`.
    lo: usize,
    hi: usize,
    /// The unit's nominal span, seconds: `[start, end)` (`end` infinite for the last unit), so a leaf still inside
    /// it is found without reading the plan's units.
    start: f64,
    end: f64,
    mirrored: bool,
    /// The example trend's arc length at `lo`, and whether it grows across the unit (then D's arc follows it;
    /// otherwise D's arc follows the frames).
    trend_arc_start: f64,
    by_trend: bool,
    /// The unit's arc start along D, and D's arc per unit of the example trend's arc (or per frame): the unit's
    /// arc length over the example trend's across it (or over its frames), divided once when the leaf enters it.
    arc_start: f64,
    arc_scale: f64,
    /// One over the unit's frames (at least one): the share of the unit a frame position has reached.
    per_frame: f64,
    /// [`UnitSpan::shift`].
    shift: DVec2,
    /// Rigid placement: T at the unit's start.
    rigid_start: DVec2,
    /// The swing gain and gust at the unit's start and end (1 and 0 without music).
    gain: (f64, f64),
    gust: (f64, f64),
    /// The one segment of D that the unit's arc and its tangent window lie on, where there is one (every unit of a
    /// straight trend, most of a gently drawn one): D is then its lerp and the tangent its direction, with no search.
    piece: Option<PathPiece>,
}

impl Default for UnitCache {
    fn default() -> Self {
        Self::EMPTY
    }
}

impl UnitCache {
    /// Whether the cache holds a unit of `plan` with `lib`.
    #[inline]
    fn holds(&self, plan: &Plan, lib: &UnitLibrary) -> bool {
        self.plan == plan.units.as_ptr() as usize && self.lib == lib as *const UnitLibrary as usize
    }

    /// Whether the unit held is mirrored.
    #[inline]
    pub(crate) fn mirrored(&self) -> bool {
        self.mirrored
    }

    /// A cache holding no unit.
    pub const EMPTY: Self = Self {
        plan: usize::MAX,
        lib: usize::MAX,
        unit: usize::MAX,
        lo: 0,
        hi: 0,
        start: 0.0,
        end: 0.0,
        mirrored: false,
        trend_arc_start: 0.0,
        by_trend: false,
        arc_start: 0.0,
        arc_scale: 0.0,
        per_frame: 1.0,
        shift: DVec2::ZERO,
        rigid_start: DVec2::ZERO,
        gain: (1.0, 1.0),
        gust: (0.0, 0.0),
        piece: None,
    };
}

/// One unit of a plan as placement reads it ([`Plan::unit_places`]); the fields are [`Plan::place`]'s terms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnitPlace {
    /// Nominal start, seconds.
    pub start: f64,
    /// Example frames `[lo, hi]`.
    pub lo: usize,
    /// See `lo`.
    pub hi: usize,
    /// The unit plays mirrored.
    pub mirrored: bool,
    /// The example trend's arc length at `lo`.
    pub trend_arc_start: f64,
    /// D's arc follows the example trend's (else the frames).
    pub by_trend: bool,
    /// Arc length along D where the unit starts.
    pub arc_start: f64,
    /// D's arc per unit of the example trend's arc (or per frame).
    pub arc_scale: f64,
    /// One over the unit's frames (at least one).
    pub per_frame: f64,
    /// The detail shift that joins the unit to the one before, eased out across it.
    pub shift: DVec2,
    /// Rigid placement: T at the unit's start.
    pub rigid_start: DVec2,
    /// The swing gain at the unit's start and end (1 without music).
    pub gain: (f64, f64),
    /// The gust at the unit's start and end, leaf lengths (0 without music).
    pub gust: (f64, f64),
}

/// A synthesized trajectory: units in order, chained end to start.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// The units, as stored ([`Plan::unit`] derives the rest).
    units: Vec<PlannedUnit>,
    /// Example frames the units play in all.
    total_frames: u32,
    /// Arc length along D where the last unit's trend ends.
    arc_end: f64,
    /// Rigid placement only: T at each unit's start, where the example's start point is placed (empty otherwise).
    #[serde(default)]
    rigid_starts: Vec<DVec2>,
    /// Per unit, in 1/[`NUDGE_STEPS`] example frames: how far from its example accent frame the unit's accent shows
    /// in the chain as placed ([`Plan::settle_accents`]); empty for none (a plan made without music).
    #[serde(default, skip_serializing_if = "no_nudges")]
    accent_nudges: Box<[i8]>,
    /// Frames per second of the example the units come from.
    pub example_fps: f64,
    /// Total output duration, seconds.
    pub duration: f64,
    /// Output time -> nominal time (music sync); none plays every unit at rate 1. Boxed: most of a leaf's size is
    /// its units, and a plan without music pays one pointer for it.
    pub warp: Option<Box<TimeWarp>>,
    /// Length at playback rate 1, seconds (the units' nominal span).
    pub nominal_duration: f64,
    /// Swing gain and gusts from the music (music sync); not serialized, it refers to shared curves.
    #[serde(skip)]
    pub intensity: Option<LeafIntensity>,
    /// How units are placed along D.
    #[serde(default)]
    pub placement: Placement,
    /// The drawn trend D the plan was made along (shared, not serialized).
    #[serde(skip)]
    pub trend: Arc<UniformPath>,
}

/// Steps per example frame of an accent's nudge ([`Plan::settle_accents`]): 1/16 frame, 2 ms at 30 fps.
const NUDGE_STEPS: f64 = 16.0;

/// Whole example frames either side of an accent sampled for where the placed path turns (the turn itself must
/// lie inside them, so at most `NUDGE_REACH - 1` frames away before the sub-frame refinement).
const NUDGE_REACH: i32 = 3;

// A nudge fits its byte: `NUDGE_REACH` frames of `NUDGE_STEPS` steps, with room to spare.
const _: () = assert!((NUDGE_REACH as f64) * NUDGE_STEPS < i8::MAX as f64);

fn no_nudges(n: &[i8]) -> bool {
    n.is_empty()
}

/// Smoothstep 3s^2 - 2s^3 on [0, 1]: eases with zero slope at both ends.
#[inline]
fn smoothstep(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * (3.0 - 2.0 * s)
}

impl Plan {
    /// Builds the timing of a chain of units: each starts where the previous ends, at playback rate 1. Start times
    /// come from integer frame counts divided once, never from a running sum of float durations. Along the trend,
    /// the units' arc lengths are scaled by one factor so the chain ends at D's end, and each unit's start detail
    /// is joined to the end of the one before.
    pub(crate) fn chain(lib: &UnitLibrary, picks: &[Pick], track: &TrendTrack, placement: Placement) -> Self {
        let fps = lib.trajectory.fps;
        let mut units = Vec::with_capacity(picks.len());
        let mut position = track.at(0.0) + lib.candidates[picks[0].candidate].start_detail;
        let mut frames_before = 0usize;
        // Along the trend the last unit ends where its detail crosses D, so the leaf comes to rest on D's end.
        let frames_of = |k: usize| {
            let c = picks[k].candidate;
            if placement.along_trend() && k + 1 == picks.len() {
                lib.settle_frames(c)
            } else {
                lib.candidates[c].len_frames
            }
        };
        let arc_of = |k: usize| {
            let cand = &lib.candidates[picks[k].candidate];
            if placement.along_trend() {
                lib.trend_arc_between(cand.start_frame, cand.start_frame + frames_of(k))
            } else {
                cand.trend_len
            }
        };
        let covered: f64 = (0..picks.len()).map(arc_of).sum();
        // One factor for the whole chain keeps the speed along D uniform; the matcher stops within half a unit of
        // D's end, so it is close to 1 on any trend longer than a few units.
        // The leaf ends on D's end: the chain's arc stops short of it (or runs past it) by the last frame's detail
        // along D.
        let along_end = picks.last().map_or(0.0, |p| {
            let c = &lib.candidates[p.candidate];
            let d = lib.detail_at(
                (c.start_frame + frames_of(picks.len() - 1)) as f64,
                c.mirrored,
                placement,
            );
            match placement {
                Placement::Trend => d.x,
                Placement::Upright => d.dot(track.path().tangent_at(track.length(), lib.leaf_length())),
                Placement::Rigid => 0.0,
            }
        });
        let target = (track.length() - along_end).max(0.5 * track.length());
        let scale = if placement.along_trend() && covered > 0.0 {
            (target / covered).clamp(0.75, 4.0 / 3.0)
        } else {
            1.0
        };
        let mut arc = 0.0;
        let mut rigid_starts = Vec::new();
        for (k, p) in picks.iter().enumerate() {
            let c = p.candidate;
            let cand = &lib.candidates[c];
            let frames = frames_of(k);
            units.push(PlannedUnit {
                candidate: c as u32,
                frames_before: frames_before as u32,
                arc_start: if placement.along_trend() { arc } else { p.arc_start } as f32,
            });
            if !placement.along_trend() {
                rigid_starts.push(position);
            }
            arc += arc_of(k) * scale;
            position += cand.end_offset;
            frames_before += frames;
        }
        Self {
            units,
            total_frames: frames_before as u32,
            arc_end: arc,
            rigid_starts,
            accent_nudges: Box::default(),
            example_fps: fps,
            duration: frames_before as f64 / fps,
            nominal_duration: frames_before as f64 / fps,
            warp: None,
            intensity: None,
            placement,
            trend: track.shared(),
        }
    }

    /// Retimes the plan through warp knots (output time, nominal time), rates kept within `bounds`: unit start
    /// times, mean rates and the duration follow the warp. Knots that cannot make a warp leave the plan as it is.
    pub(crate) fn retime(&mut self, knots: &[(f64, f64)], bounds: (f64, f64)) {
        let Some(warp) = TimeWarp::new(knots, bounds.0, bounds.1) else {
            return;
        };
        self.duration = warp.output(self.nominal_duration);
        self.warp = Some(Box::new(warp));
    }

    /// Number of units.
    pub fn unit_count(&self) -> usize {
        self.units.len()
    }

    /// The units as stored.
    pub fn stored_units(&self) -> &[PlannedUnit] {
        &self.units
    }

    /// Heap bytes the plan itself holds (its units, rigid starts, accent nudges and warp; the trend and intensity
    /// are shared or counted apart), for memory reports.
    pub fn heap_bytes(&self) -> usize {
        self.units.capacity() * std::mem::size_of::<PlannedUnit>()
            + self.rigid_starts.capacity() * std::mem::size_of::<DVec2>()
            + self.accent_nudges.len()
            + self
                .warp
                .as_ref()
                .map_or(0, |w| std::mem::size_of::<TimeWarp>() + w.heap_bytes())
    }

    /// Candidate of unit `i`.
    #[inline]
    pub fn candidate(&self, i: usize) -> usize {
        self.units[i].candidate as usize
    }

    /// Example frames unit `i` plays.
    #[inline]
    fn frames_of(&self, i: usize) -> usize {
        let end = self.units.get(i + 1).map_or(self.total_frames, |n| n.frames_before);
        (end - self.units[i].frames_before) as usize
    }

    /// Nominal start of unit `i`, seconds.
    #[inline]
    pub fn nominal_start(&self, i: usize) -> f64 {
        self.units[i].frames_before as f64 / self.example_fps
    }

    /// Output time at which unit `i` starts, seconds (the plan's duration for `i` = the unit count).
    #[inline]
    pub fn start_time(&self, i: usize) -> f64 {
        if i >= self.units.len() {
            return self.duration;
        }
        match &self.warp {
            Some(w) if i > 0 => w.output(self.nominal_start(i)),
            _ => self.nominal_start(i),
        }
    }

    /// Mean playback rate over unit `i` (example seconds per output second).
    #[inline]
    pub fn unit_rate(&self, i: usize) -> f64 {
        (self.frames_of(i) as f64 / self.example_fps) / (self.start_time(i + 1) - self.start_time(i)).max(1e-12)
    }

    /// Arc length of D unit `i` covers.
    #[inline]
    fn arc_len(&self, lib: &UnitLibrary, i: usize) -> f64 {
        if self.placement.along_trend() {
            let end = self.units.get(i + 1).map_or(self.arc_end, |n| n.arc_start as f64);
            end - self.units[i].arc_start as f64
        } else {
            lib.candidates[self.candidate(i)].trend_len
        }
    }

    /// The detail offset that joins unit `i`'s start to the end of the unit before, along the trend (zero for the
    /// first unit and for rigid placement).
    #[inline]
    fn shift(&self, lib: &UnitLibrary, i: usize) -> DVec2 {
        if i == 0 || !self.placement.along_trend() {
            return DVec2::ZERO;
        }
        let (prev, cand) = (
            &lib.candidates[self.candidate(i - 1)],
            &lib.candidates[self.candidate(i)],
        );
        lib.detail_at(
            (prev.start_frame + prev.len_frames) as f64,
            prev.mirrored,
            self.placement,
        ) - lib.detail_at(cand.start_frame as f64, cand.mirrored, self.placement)
    }

    /// Plan time of unit `i`'s accent (the turning point that ends its swing), after the time warp; `None` for a
    /// unit cut short before it (the last, where the leaf comes to rest along the trend) or past the last unit.
    /// Increasing in `i`.
    pub fn accent_time(&self, lib: &UnitLibrary, i: usize) -> Option<f64> {
        self.accent_nominal(lib, i).map(|u| self.output_time(u))
    }

    /// Nominal time of unit `i`'s accent: its example accent frame, nudged to where the chain as placed turns
    /// (`Plan::settle_accents`); `None` as for [`Plan::accent_time`].
    pub fn accent_nominal(&self, lib: &UnitLibrary, i: usize) -> Option<f64> {
        let c = &lib.candidates[self.units.get(i)?.candidate as usize];
        let nudge = self.accent_nudges.get(i).map_or(0.0, |&n| n as f64 / NUDGE_STEPS);
        self.has_accent(lib, i)
            .then(|| self.nominal_start(i) + (c.accent_frames as f64 + nudge) / self.example_fps)
    }

    /// Moves each unit's accent to where the path as placed visibly turns: the extreme of T's signed distance from D
    /// (as `sync::detect` finds turns, measured against the stretch of D near D(s): [`UniformPath::project_near`]) at
    /// most 2 example frames from the example's accent frame, refined to a
    /// [`NUDGE_STEPS`]th of a frame by halving steps (so at most 3 frames off in all). An example's turn can be flat
    /// for a few frames (a leaf that hovers before it swings back), and then the seam's easing and the next unit's
    /// start decide which of those frames shows as the turn: on a 30 fps clip the eye's tolerance (one frame plus 10
    /// ms) is smaller than that spread. Every kind is settled alike, a tumble's flip and an accent set by hand too:
    /// what is seen, and counted, is where the path turns against the trend. An accent with no such extreme inside the
    /// reach keeps its frame, and none moves onto or past the accent before it (accent times stay increasing). Call it
    /// before the plan is retimed and given its intensity.
    pub(crate) fn settle_accents(&mut self, lib: &UnitLibrary) {
        debug_assert!(
            self.warp.is_none() && self.intensity.is_none(),
            "accents settle on nominal time, before the music shapes the path"
        );
        // Measured from the example's frames, not from an earlier settling.
        self.accent_nudges = Box::default();
        let fps = self.example_fps;
        // Samples go forward through a unit or two, so the cache holds their unit most of the time.
        let (mut cache, mut hint) = (UnitCache::default(), 0);
        let mut offset = |u: f64| {
            let (i, _, s, d, o) = self.placed(lib, u.clamp(0.0, self.nominal_duration), hint, &mut cache);
            hint = i;
            // T's nearest point on D lies near D(s): only that stretch is searched (see `project_near`).
            self.trend.project_near(o, s, 4.0 * o.distance(d)).1
        };
        let inside = |u: f64| (0.0..=self.nominal_duration).contains(&u);
        let mut nudges = vec![0i8; self.units.len()];
        let mut before = f64::NEG_INFINITY;
        for (i, nudge) in nudges.iter_mut().enumerate() {
            let Some(a) = self.accent_nominal(lib, i) else {
                continue;
            };
            // Which way the swing ends: a maximum where the accent stands above the swing's middle (half the way
            // back to the unit's start), else a minimum.
            let frames = lib.candidates[self.candidate(i)].accent_frames as f64;
            let middle = offset(a - 0.5 * frames / fps);
            let at_accent = offset(a);
            let sign = if at_accent >= middle { 1.0 } else { -1.0 };
            // Samples outside the plan never count as its turn.
            let mut value = |x: f64| {
                let u = a + x / fps;
                if inside(u) { sign * offset(u) } else { f64::NEG_INFINITY }
            };
            // (The accent itself, inside the plan, is already sampled.)
            let o: Vec<f64> = (-NUDGE_REACH..=NUDGE_REACH)
                .map(|k| if k == 0 { sign * at_accent } else { value(k as f64) })
                .collect();
            let last = o.len() - 1;
            let best = (0..=last).max_by(|&x, &y| o[x].total_cmp(&o[y])).unwrap_or(last / 2);
            if best == 0 || best == last {
                continue;
            }
            // Between frames the path is an interpolation with kinks at the example's frames, where a parabola
            // through three frames can miss the turn by half a frame: halving steps either side of the best frame
            // find it to a nudge step.
            let (mut x, mut v) = (best as f64 - (last / 2) as f64, o[best]);
            let mut step = 0.5;
            while step >= 0.5 / NUDGE_STEPS {
                for y in [x - step, x + step] {
                    let w = value(y);
                    if w > v {
                        (x, v) = (y, w);
                        break;
                    }
                }
                step *= 0.5;
            }
            // Strictly after the accent before, by a nudge step at least.
            let floor = ((before - a) * fps * NUDGE_STEPS).floor() + 1.0;
            let steps = (x * NUDGE_STEPS).round().max(floor);
            *nudge = steps as i8;
            before = a + steps / NUDGE_STEPS / fps;
        }
        if nudges.iter().any(|&n| n != 0) {
            self.accent_nudges = nudges.into_boxed_slice();
        }
    }

    /// Whether unit `i` reaches its accent (see [`accent_time`](Self::accent_time)).
    pub fn has_accent(&self, lib: &UnitLibrary, i: usize) -> bool {
        self.units
            .get(i)
            .is_some_and(|u| lib.candidates[u.candidate as usize].accent_frames <= self.frames_of(i))
    }

    /// Unit `i` whole.
    pub fn unit(&self, lib: &UnitLibrary, i: usize) -> UnitSpan {
        let c = self.candidate(i);
        let cand = &lib.candidates[c];
        let frames = self.frames_of(i);
        let start_time = self.start_time(i);
        UnitSpan {
            candidate: c,
            source: cand.source,
            mirrored: cand.mirrored,
            example_start: cand.start_frame,
            example_frames: frames,
            start_time,
            nominal_start: self.nominal_start(i),
            rate: self.unit_rate(i),
            arc_start: self.units[i].arc_start as f64,
            arc_len: self.arc_len(lib, i),
            shift: self.shift(lib, i),
        }
    }

    /// Every unit whole, in order.
    pub fn units<'a>(&'a self, lib: &'a UnitLibrary) -> impl ExactSizeIterator<Item = UnitSpan> + 'a {
        (0..self.units.len()).map(move |i| self.unit(lib, i))
    }

    /// T at unit `i`'s start.
    pub fn unit_start(&self, lib: &UnitLibrary, i: usize) -> DVec2 {
        let f = lib.candidates[self.candidate(i)].start_frame as f64;
        self.unit_point(lib, i, f).1
    }

    /// Nominal time at output time `t`.
    #[inline]
    pub fn nominal_time(&self, t: f64) -> f64 {
        match &self.warp {
            Some(w) => w.nominal(t),
            None => t,
        }
    }

    /// Output time at nominal time `u`.
    pub fn output_time(&self, u: f64) -> f64 {
        match &self.warp {
            Some(w) => w.output(u),
            None => u,
        }
    }

    /// Playback rate at output time `t`.
    pub fn rate_at(&self, t: f64) -> f64 {
        match &self.warp {
            Some(w) => w.rate(t),
            None => 1.0,
        }
    }

    /// The unit playing at output time `t` (clamped to the plan) and the example frame position there.
    pub fn locate(&self, lib: &UnitLibrary, t: f64) -> (usize, f64) {
        self.locate_near(lib, t, 0)
    }

    /// [`Plan::locate`], looking first at unit `hint` and the one after it (a leaf stepped forward in time is
    /// almost always still there): the same answer, without a search through the plan's memory.
    pub fn locate_near(&self, lib: &UnitLibrary, t: f64, hint: usize) -> (usize, f64) {
        let u = self.nominal_clamped(t);
        let i = self.unit_holding(u, hint);
        (
            i,
            self.frame_in(
                lib.candidates[self.candidate(i)].start_frame,
                self.nominal_start(i),
                self.frames_of(i),
                u,
            ),
        )
    }

    /// Nominal time at output time `t`, both clamped to the plan.
    #[inline]
    fn nominal_clamped(&self, t: f64) -> f64 {
        self.nominal_time(t.clamp(0.0, self.duration))
            .clamp(0.0, self.nominal_duration)
    }

    /// The last unit whose nominal start is at or before `u` (unit 0 starts at 0), looking first at `hint` and the
    /// one after it.
    fn unit_holding(&self, u: f64, hint: usize) -> usize {
        let fps = self.example_fps;
        let starts = |p: &PlannedUnit| p.frames_before as f64 / fps <= u;
        let holds = |i: usize| starts(&self.units[i]) && self.units.get(i + 1).is_none_or(|n| !starts(n));
        if hint < self.units.len() && holds(hint) {
            hint
        } else if hint + 1 < self.units.len() && holds(hint + 1) {
            hint + 1
        } else {
            self.units.partition_point(starts).saturating_sub(1)
        }
    }

    /// The example frame position at nominal time `u` in a unit starting at example frame `start_frame` and nominal
    /// time `start`, `frames` long.
    #[inline]
    fn frame_in(&self, start_frame: usize, start: f64, frames: usize, u: f64) -> f64 {
        start_frame as f64 + ((u - start) * self.example_fps).clamp(0.0, frames as f64)
    }

    /// T at output time `t`: the example origin within the unit, mirrored and placed, then shaped by the music's
    /// intensity where the plan has one.
    pub fn origin_at(&self, lib: &UnitLibrary, t: f64) -> DVec2 {
        self.place(lib, t).2
    }

    /// The unit playing at output time `t`, the example frame position there, and T(t).
    pub fn place(&self, lib: &UnitLibrary, t: f64) -> (usize, f64, DVec2) {
        self.place_near(lib, t, 0)
    }

    /// [`Plan::place`], with the search for the unit starting at `hint` (see [`Plan::locate_near`]).
    pub fn place_near(&self, lib: &UnitLibrary, t: f64, hint: usize) -> (usize, f64, DVec2) {
        self.place_cached(lib, t, hint, &mut UnitCache::default())
    }

    /// [`Plan::place_near`], keeping in `cache` what stays the same across the unit found (a leaf stepped forward in
    /// time stays in one unit for many frames). The same bits as without the cache.
    pub fn place_cached(&self, lib: &UnitLibrary, t: f64, hint: usize, cache: &mut UnitCache) -> (usize, f64, DVec2) {
        let (i, f, _, d, o) = self.placed(lib, t, hint, cache);
        if self.intensity.is_none() {
            return (i, f, o);
        }
        // The gain scales the detail about D at the arc length reached (see `rhythm::intensity`); a gust pushes
        // along x. Both are taken at the unit's ends (its accents) and eased between them with a smoothstep, so
        // they change mid-swing and never move a turning point off its beat.
        let c = &*cache;
        let w = smoothstep((f - c.lo as f64) * c.per_frame);
        let ease = |(a, b): (f64, f64)| a + (b - a) * w;
        let (g, push) = (ease(c.gain), ease(c.gust) * lib.leaf_length());
        (i, f, d + g * (o - d) + DVec2::new(push, 0.0))
    }

    /// The unit playing at output time `t`, the example frame position there, the arc length of D reached, D there
    /// and T before the music's intensity shapes it; `cache` holds the unit afterwards.
    #[inline(always)]
    fn placed(&self, lib: &UnitLibrary, t: f64, hint: usize, cache: &mut UnitCache) -> (usize, f64, f64, DVec2, DVec2) {
        let u = self.nominal_clamped(t);
        // Still in the unit the cache holds (a leaf stepped forward almost always is): no look at the units.
        let c = if cache.holds(self, lib) && cache.unit == hint && cache.start <= u && u < cache.end {
            &*cache
        } else {
            let i = self.unit_holding(u, hint);
            self.cached(lib, i, cache)
        };
        let (i, f) = (c.unit, self.frame_in(c.lo, c.start, c.hi - c.lo, u));
        let (s, d, o) = self.point_in(lib, c, f);
        (i, f, s, d, o)
    }

    /// `cache`, holding unit `i` of this plan (found again if it held another).
    fn cached<'c>(&self, lib: &UnitLibrary, i: usize, cache: &'c mut UnitCache) -> &'c UnitCache {
        if cache.unit != i || !cache.holds(self, lib) {
            *cache = self.unit_cache(lib, i, true);
        }
        cache
    }

    /// Unit `i`'s [`UnitCache`]; the music's gain and gust only `with_music` (only a placement uses them: the
    /// point and arc queries leave them at 1 and 0 and skip their four lookups).
    fn unit_cache(&self, lib: &UnitLibrary, i: usize, with_music: bool) -> UnitCache {
        let cand = &lib.candidates[self.candidate(i)];
        let (lo, hi) = (cand.start_frame, cand.start_frame + self.frames_of(i));
        let (gain, gust) = match self.intensity.as_ref().filter(|_| with_music) {
            Some(x) => {
                let (m0, m1) = (
                    x.music_start + self.start_time(i),
                    x.music_start + self.start_time(i + 1),
                );
                (
                    (x.dynamics.gain_at(m0), x.dynamics.gain_at(m1)),
                    (x.dynamics.gust_at(m0), x.dynamics.gust_at(m1)),
                )
            }
            None => ((1.0, 1.0), (0.0, 0.0)),
        };
        let (arc_start, arc_len) = (self.units[i].arc_start as f64, self.arc_len(lib, i));
        let piece = match self.placement {
            Placement::Rigid => None,
            _ => {
                // The tangent window either side, and a margin for the share's rounding.
                let h = self.tangent_window(lib);
                let (a, b) = (arc_start.min(arc_start + arc_len), arc_start.max(arc_start + arc_len));
                let margin = 1e-9 * (1.0 + b.abs());
                self.trend.piece(a - h - margin, b + h + margin)
            }
        };
        let (trend_arc_start, trend_arc_end) = (lib.trend_arc_at(lo as f64), lib.trend_arc_at(hi as f64));
        let by_trend = trend_arc_end - trend_arc_start > 1e-12;
        let arc_scale = if by_trend {
            arc_len / (trend_arc_end - trend_arc_start)
        } else {
            arc_len / ((hi - lo) as f64).max(1e-12)
        };
        UnitCache {
            plan: self.units.as_ptr() as usize,
            lib: lib as *const UnitLibrary as usize,
            unit: i,
            lo,
            hi,
            start: self.nominal_start(i),
            end: if i + 1 < self.units.len() {
                self.nominal_start(i + 1)
            } else {
                f64::INFINITY
            },
            mirrored: cand.mirrored,
            trend_arc_start,
            by_trend,
            arc_start,
            arc_scale,
            per_frame: 1.0 / (hi - lo).max(1) as f64,
            shift: self.shift(lib, i),
            rigid_start: self.rigid_starts.get(i).copied().unwrap_or(DVec2::ZERO),
            gain,
            gust,
            piece,
        }
    }

    /// What stays the same across each unit as [`Plan::place`] evaluates it, in unit order: for a GPU that places
    /// leaves itself from these and the library's [`UnitLibrary::frame_rows`].
    pub fn unit_places<'a>(&'a self, lib: &'a UnitLibrary) -> impl Iterator<Item = UnitPlace> + 'a {
        (0..self.units.len()).map(move |i| {
            let c = self.unit_cache(lib, i, true);
            UnitPlace {
                start: c.start,
                lo: c.lo,
                hi: c.hi,
                mirrored: c.mirrored,
                trend_arc_start: c.trend_arc_start,
                by_trend: c.by_trend,
                arc_start: c.arc_start,
                arc_scale: c.arc_scale,
                per_frame: c.per_frame,
                shift: c.shift,
                rigid_start: c.rigid_start,
                gain: c.gain,
                gust: c.gust,
            }
        })
    }

    /// Arc length along D reached in unit `i` at example frame position `f`: the unit's arc start plus its share
    /// of the example trend's arc length covered so far, so s(t) advances at the example trend's own speed.
    pub fn arc_at(&self, lib: &UnitLibrary, i: usize, f: f64) -> f64 {
        Self::arc_in(lib, &self.unit_cache(lib, i, false), f)
    }

    /// [`Plan::arc_at`] in the unit `c` holds.
    fn arc_in(lib: &UnitLibrary, c: &UnitCache, f: f64) -> f64 {
        let (lo, hi) = (c.lo as f64, c.hi as f64);
        let f = f.clamp(lo, hi);
        let covered = if c.by_trend {
            lib.trend_arc_at(f) - c.trend_arc_start
        } else {
            f - lo
        };
        c.arc_start + covered * c.arc_scale
    }

    /// D at the arc length reached and T, for unit `i` at example frame position `f` (which may be the unit's
    /// last frame, shared with the next unit).
    pub fn unit_point(&self, lib: &UnitLibrary, i: usize, f: f64) -> (DVec2, DVec2) {
        let (_, d, o) = self.point_in(lib, &self.unit_cache(lib, i, false), f);
        (d, o)
    }

    /// [`Plan::unit_point`] in the unit `c` holds, after the arc length of D it is taken at.
    fn point_in(&self, lib: &UnitLibrary, c: &UnitCache, f: f64) -> (f64, DVec2, DVec2) {
        let s = Self::arc_in(lib, c, f);
        let d = match &c.piece {
            Some(piece) => piece.at(s),
            None => self.trend.at_extended(s),
        };
        match self.placement {
            Placement::Rigid => {
                let start = lib.trajectory.origins[c.lo];
                (
                    s,
                    d,
                    c.rigid_start + mirror(lib.origin_at(f, c.lo, c.hi) - start, c.mirrored),
                )
            }
            placement => {
                let w = smoothstep((f - c.lo as f64) * c.per_frame);
                let detail = lib.detail_at(f, c.mirrored, placement) + c.shift * (1.0 - w);
                let offset = if placement == Placement::Trend {
                    // Inside one segment the window's chord is the segment's direction.
                    let t = c.piece.map_or_else(|| self.tangent_at(lib, s), |p| p.direction());
                    t * detail.x + t.perp() * detail.y
                } else {
                    detail
                };
                (s, d, d + offset)
            }
        }
    }

    /// Unit tangent of D at arc length `s`, taken over a window of a leaf length or half a unit either side so the
    /// detail frame turns smoothly through a polyline's corners.
    pub fn tangent_at(&self, lib: &UnitLibrary, s: f64) -> DVec2 {
        self.trend.tangent_at(s, self.tangent_window(lib))
    }

    /// Half the window [`Plan::tangent_at`] takes the tangent over.
    pub fn tangent_window(&self, lib: &UnitLibrary) -> f64 {
        lib.leaf_length().max(0.5 * lib.median_trend_len)
    }

    /// T of unit `i` at example frame position `f` (which may be the unit's last frame, shared with the next unit).
    pub fn unit_origin_at(&self, lib: &UnitLibrary, i: usize, f: f64) -> DVec2 {
        self.unit_point(lib, i, f).1
    }

    /// The example's drawn leaf at output time `t`, relative to T(t).
    pub fn shape_at(&self, lib: &UnitLibrary, t: f64) -> Vec<DVec2> {
        let (i, f) = self.locate(lib, t);
        lib.shape_at(f, lib.candidates[self.candidate(i)].mirrored)
    }

    /// Number of output frames at `fps`: frame k is at t = k / fps, for every t in [0, duration].
    pub fn frame_count(&self, fps: f64) -> usize {
        (self.duration * fps + 1e-9).floor() as usize + 1
    }

    /// Output time of frame `k` at `fps`: always k / fps.
    pub fn frame_time(k: usize, fps: f64) -> f64 {
        k as f64 / fps
    }

    /// T sampled at every output frame.
    pub fn sample(&self, lib: &UnitLibrary, fps: f64) -> Vec<DVec2> {
        (0..self.frame_count(fps))
            .map(|k| self.origin_at(lib, Self::frame_time(k, fps)))
            .collect()
    }

    /// T sampled at nominal times k / fps: the places the example's own frames would put it, whatever the time
    /// warp. Without a warp it is [`Plan::sample`].
    pub fn sample_nominal(&self, lib: &UnitLibrary, fps: f64) -> Vec<DVec2> {
        if self.warp.is_none() {
            return self.sample(lib, fps);
        }
        let n = (self.nominal_duration * fps + 1e-9).floor() as usize + 1;
        (0..n)
            .map(|k| self.origin_at(lib, self.output_time(Self::frame_time(k, fps))))
            .collect()
    }

    /// The output frames each unit covers, half-open: the frames whose time falls in the unit.
    pub fn unit_frames(&self, fps: f64) -> Vec<std::ops::Range<usize>> {
        let n = self.frame_count(fps);
        let first = |t: f64| ((t * fps - 1e-9).ceil().max(0.0) as usize).min(n);
        (0..self.units.len())
            .map(|i| {
                let s = first(self.start_time(i));
                let e = if i + 1 < self.units.len() {
                    first(self.start_time(i + 1))
                } else {
                    n
                };
                s..e
            })
            .collect()
    }
}
