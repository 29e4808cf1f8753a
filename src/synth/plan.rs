//! The plan: which unit goes where, and how output time maps to example time. Evaluating it gives the synthesized
//! trajectory T at any time, so any output frame rate works.

use glam::DVec2;
use serde::{Deserialize, Serialize};

use super::library::UnitLibrary;
use super::matching::Pick;
use crate::sync::intensity::LeafIntensity;
use crate::sync::warp::TimeWarp;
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
    /// Where the example's start point is placed: T at the unit's start.
    pub position: DVec2,
    /// Output time at which the unit starts, seconds.
    pub start_time: f64,
    /// Time at which the unit starts at playback rate 1 (the plan's nominal time), seconds.
    pub nominal_start: f64,
    /// Mean playback rate over the unit (example seconds per output second).
    pub rate: f64,
    /// Arc length along the drawn trend D where the unit's trend starts.
    pub arc_start: f64,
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
}

impl Plan {
    /// Builds the timing of a chain of units: each starts where the previous ends, at playback rate 1. Start times
    /// come from integer frame counts divided once, never from a running sum of float durations.
    pub(crate) fn chain(lib: &UnitLibrary, picks: &[Pick], start: DVec2) -> Self {
        let fps = lib.trajectory.fps;
        let mut units = Vec::with_capacity(picks.len());
        let mut position = start;
        let mut frames_before = 0usize;
        for p in picks {
            let c = p.candidate;
            let cand = &lib.candidates[c];
            let start_time = frames_before as f64 / fps;
            units.push(PlannedUnit {
                candidate: c,
                source: cand.source,
                mirrored: cand.mirrored,
                example_start: cand.start_frame,
                example_frames: cand.len_frames,
                position,
                start_time,
                nominal_start: start_time,
                rate: 1.0,
                arc_start: p.arc_start,
            });
            position += cand.end_offset;
            frames_before += cand.len_frames;
        }
        Self {
            units,
            example_fps: fps,
            duration: frames_before as f64 / fps,
            nominal_duration: frames_before as f64 / fps,
            warp: None,
            intensity: None,
        }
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
        let o = self.unit_origin_at(lib, i, f);
        let Some(x) = &self.intensity else {
            return (i, f, o);
        };
        // The gain scales the detail about D at the arc length reached (see `sync::intensity`); a gust pushes
        // along x. Both are taken at the unit's ends (its accents) and eased between them with a smoothstep, so
        // they change mid-swing and never move a turning point off its beat.
        let u = &self.units[i];
        let arc = u.arc_start + lib.trend_arc_at(f) - lib.trend_arc_at(u.example_start as f64);
        let d = x.trend.at_extended(arc);
        let end = self.units.get(i + 1).map_or(self.duration, |n| n.start_time);
        let (m0, m1) = (x.music_start + u.start_time, x.music_start + end);
        let s = ((f - u.example_start as f64) / u.example_frames.max(1) as f64).clamp(0.0, 1.0);
        let w = s * s * (3.0 - 2.0 * s);
        let ease = |a: f64, b: f64| a + (b - a) * w;
        let g = ease(x.dynamics.gain_at(m0), x.dynamics.gain_at(m1));
        let push = ease(x.dynamics.gust_at(m0), x.dynamics.gust_at(m1)) * lib.leaf_length();
        (i, f, d + g * (o - d) + DVec2::new(push, 0.0))
    }

    /// T of unit `i` at example frame position `f` (which may be the unit's last frame, shared with the next unit).
    pub fn unit_origin_at(&self, lib: &UnitLibrary, i: usize, f: f64) -> DVec2 {
        let u = &self.units[i];
        let (lo, hi) = (u.example_start, u.example_start + u.example_frames);
        let start = lib.trajectory.origins[lo];
        u.position + mirror(lib.origin_at(f, lo, hi) - start, u.mirrored)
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
