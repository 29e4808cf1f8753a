//! The plan: which unit goes where, and how output time maps to example time. Evaluating it gives the synthesized
//! trajectory T at any time, so any output frame rate works.

use std::sync::Arc;

use glam::DVec2;
use serde::{Deserialize, Serialize};

use super::library::{Placement, UnitLibrary};
use super::matching::{Pick, TrendTrack};
use crate::rhythm::intensity::LeafIntensity;
use crate::rhythm::warp::TimeWarp;
use crate::trajectory::UniformPath;
use crate::trajectory::units::mirror;

/// One unit of the synthesized trajectory T_i.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlannedUnit {
    /// Index into the library's candidates.
    pub candidate: usize,
    /// The example unit it comes from.
    pub source: usize,
    /// Mirrored about the Y axis.
    pub mirrored: bool,
    /// First example frame of its motion.
    pub example_start: usize,
    /// Its length in example frames.
    pub example_frames: usize,
    /// T at the unit's start (for rigid placement, where the example's start point is placed).
    pub position: DVec2,
    /// Output time at which the unit starts, seconds.
    pub start_time: f64,
    /// Time at which the unit starts at playback rate 1 (the plan's nominal time), seconds.
    pub nominal_start: f64,
    /// Mean playback rate over the unit (example seconds per output second).
    pub rate: f64,
    /// Arc length along the drawn trend D where the unit's trend starts.
    pub arc_start: f64,
    /// Arc length of D the unit covers (its example trend's length, scaled so the chain ends at D's end).
    #[serde(default)]
    pub arc_len: f64,
    /// Detail offset at the unit's start that joins it to the end of the unit before (placement along the trend),
    /// eased out to zero over the unit with a smoothstep, so T stays continuous and the turning points at both
    /// ends keep their timing.
    #[serde(default)]
    pub shift: DVec2,
}

impl PlannedUnit {
    /// Output duration, seconds.
    pub fn duration(&self, example_fps: f64) -> f64 {
        self.example_frames as f64 / example_fps / self.rate
    }
}

/// A synthesized trajectory: units in order, chained end to start.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// The units.
    pub units: Vec<PlannedUnit>,
    /// Frames per second of the example the units come from.
    pub example_fps: f64,
    /// Total output duration, seconds.
    pub duration: f64,
    /// Output time -> nominal time (music sync); none plays every unit at rate 1.
    pub warp: Option<TimeWarp>,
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
        for (k, p) in picks.iter().enumerate() {
            let c = p.candidate;
            let cand = &lib.candidates[c];
            let start_time = frames_before as f64 / fps;
            let shift = match k.checked_sub(1).map(|j| &lib.candidates[picks[j].candidate]) {
                Some(prev) if placement.along_trend() => {
                    lib.detail_at((prev.start_frame + prev.len_frames) as f64, prev.mirrored, placement)
                        - lib.detail_at(cand.start_frame as f64, cand.mirrored, placement)
                }
                _ => DVec2::ZERO,
            };
            let frames = frames_of(k);
            units.push(PlannedUnit {
                candidate: c,
                source: cand.source,
                mirrored: cand.mirrored,
                example_start: cand.start_frame,
                example_frames: frames,
                position,
                start_time,
                nominal_start: start_time,
                rate: 1.0,
                arc_start: if placement.along_trend() { arc } else { p.arc_start },
                arc_len: arc_of(k) * scale,
                shift,
            });
            arc += arc_of(k) * scale;
            position += cand.end_offset;
            frames_before += frames;
        }
        let mut plan = Self {
            units,
            example_fps: fps,
            duration: frames_before as f64 / fps,
            nominal_duration: frames_before as f64 / fps,
            warp: None,
            intensity: None,
            placement,
            trend: track.shared(),
        };
        if placement.along_trend() {
            for i in 0..plan.units.len() {
                let f = plan.units[i].example_start as f64;
                plan.units[i].position = plan.unit_point(lib, i, f).1;
            }
        }
        plan
    }

    /// Retimes the plan through warp knots (output time, nominal time), rates kept within `bounds`: unit start
    /// times, mean rates and the duration follow the warp. Knots that cannot make a warp leave the plan as it is.
    pub(crate) fn retime(&mut self, knots: &[(f64, f64)], bounds: (f64, f64)) {
        let Some(warp) = TimeWarp::new(knots, bounds.0, bounds.1) else {
            return;
        };
        let fps = self.example_fps;
        let ends: Vec<f64> = self
            .units
            .iter()
            .map(|u| warp.output(u.nominal_start + u.example_frames as f64 / fps))
            .collect();
        for (i, u) in self.units.iter_mut().enumerate() {
            u.start_time = if i == 0 { 0.0 } else { ends[i - 1] };
            u.rate = (u.example_frames as f64 / fps) / (ends[i] - u.start_time).max(1e-12);
        }
        self.duration = ends.last().copied().unwrap_or(0.0);
        self.warp = Some(warp);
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
    pub fn locate(&self, t: f64) -> (usize, f64) {
        self.locate_near(t, 0)
    }

    /// [`Plan::locate`], looking first at unit `hint` and the one after it (a leaf stepped forward in time is
    /// almost always still there): the same answer, without a search through the plan's memory.
    pub fn locate_near(&self, t: f64, hint: usize) -> (usize, f64) {
        let u = self
            .nominal_time(t.clamp(0.0, self.duration))
            .clamp(0.0, self.nominal_duration);
        // The last unit whose nominal start is at or before u (unit 0 starts at 0).
        let holds =
            |i: usize| self.units[i].nominal_start <= u && self.units.get(i + 1).is_none_or(|n| n.nominal_start > u);
        let i = if hint < self.units.len() && holds(hint) {
            hint
        } else if hint + 1 < self.units.len() && holds(hint + 1) {
            hint + 1
        } else {
            self.units.partition_point(|p| p.nominal_start <= u).saturating_sub(1)
        };
        let p = &self.units[i];
        let local = ((u - p.nominal_start) * self.example_fps).clamp(0.0, p.example_frames as f64);
        (i, p.example_start as f64 + local)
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
        let (i, f) = self.locate_near(t, hint);
        let (d, o) = self.unit_point(lib, i, f);
        let Some(x) = &self.intensity else {
            return (i, f, o);
        };
        // The gain scales the detail about D at the arc length reached (see `rhythm::intensity`); a gust pushes
        // along x. Both are taken at the unit's ends (its accents) and eased between them with a smoothstep, so
        // they change mid-swing and never move a turning point off its beat.
        let u = &self.units[i];
        let end = self.units.get(i + 1).map_or(self.duration, |n| n.start_time);
        let (m0, m1) = (x.music_start + u.start_time, x.music_start + end);
        let w = smoothstep((f - u.example_start as f64) / u.example_frames.max(1) as f64);
        let ease = |a: f64, b: f64| a + (b - a) * w;
        let g = ease(x.dynamics.gain_at(m0), x.dynamics.gain_at(m1));
        let push = ease(x.dynamics.gust_at(m0), x.dynamics.gust_at(m1)) * lib.leaf_length();
        (i, f, d + g * (o - d) + DVec2::new(push, 0.0))
    }

    /// Arc length along D reached in unit `i` at example frame position `f`: the unit's arc start plus its share
    /// of the example trend's arc length covered so far, so s(t) advances at the example trend's own speed.
    pub fn arc_at(&self, lib: &UnitLibrary, i: usize, f: f64) -> f64 {
        let u = &self.units[i];
        let (lo, hi) = (u.example_start as f64, (u.example_start + u.example_frames) as f64);
        let f = f.clamp(lo, hi);
        let (a0, a1) = (lib.trend_arc_at(lo), lib.trend_arc_at(hi));
        let share = if a1 - a0 > 1e-12 {
            (lib.trend_arc_at(f) - a0) / (a1 - a0)
        } else {
            (f - lo) / (hi - lo).max(1e-12)
        };
        u.arc_start + u.arc_len * share
    }

    /// D at the arc length reached and T, for unit `i` at example frame position `f` (which may be the unit's
    /// last frame, shared with the next unit).
    pub fn unit_point(&self, lib: &UnitLibrary, i: usize, f: f64) -> (DVec2, DVec2) {
        let u = &self.units[i];
        let s = self.arc_at(lib, i, f);
        let d = self.trend.at_extended(s);
        let (lo, hi) = (u.example_start, u.example_start + u.example_frames);
        match self.placement {
            Placement::Rigid => {
                let start = lib.trajectory.origins[lo];
                (d, u.position + mirror(lib.origin_at(f, lo, hi) - start, u.mirrored))
            }
            placement => {
                let w = smoothstep((f - lo as f64) / u.example_frames.max(1) as f64);
                let detail = lib.detail_at(f, u.mirrored, placement) + u.shift * (1.0 - w);
                let offset = if placement == Placement::Trend {
                    let t = self.tangent_at(lib, s);
                    t * detail.x + t.perp() * detail.y
                } else {
                    detail
                };
                (d, d + offset)
            }
        }
    }

    /// Unit tangent of D at arc length `s`, taken over a window of a leaf length or half a unit either side so the
    /// detail frame turns smoothly through a polyline's corners.
    pub fn tangent_at(&self, lib: &UnitLibrary, s: f64) -> DVec2 {
        self.trend
            .tangent_at(s, lib.leaf_length().max(0.5 * lib.median_trend_len))
    }

    /// T of unit `i` at example frame position `f` (which may be the unit's last frame, shared with the next unit).
    pub fn unit_origin_at(&self, lib: &UnitLibrary, i: usize, f: f64) -> DVec2 {
        self.unit_point(lib, i, f).1
    }

    /// The example's drawn leaf at output time `t`, relative to T(t).
    pub fn shape_at(&self, lib: &UnitLibrary, t: f64) -> Vec<DVec2> {
        let (i, f) = self.locate(t);
        lib.shape_at(f, self.units[i].mirrored)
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
                let s = first(self.units[i].start_time);
                let e = self.units.get(i + 1).map_or(n, |u| first(u.start_time));
                s..e
            })
            .collect()
    }
}
