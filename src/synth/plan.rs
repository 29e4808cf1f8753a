//! The plan: which unit goes where, and how output time maps to example time. Evaluating it gives the synthesized
//! trajectory T at any time, so any output frame rate works.

use glam::DVec2;
use serde::{Deserialize, Serialize};

use super::library::UnitLibrary;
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
    /// Playback rate (example seconds per output second).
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
}

impl Plan {
    /// Builds the timing of a chain of units: each starts where the previous ends, at playback rate 1. Start times
    /// come from integer frame counts divided once, never from a running sum of float durations.
    pub(crate) fn chain(lib: &UnitLibrary, picks: &[(usize, f64)], start: DVec2) -> Self {
        let fps = lib.trajectory.fps;
        let mut units = Vec::with_capacity(picks.len());
        let mut position = start;
        let mut frames_before = 0usize;
        for &(c, arc_start) in picks {
            let cand = &lib.candidates[c];
            units.push(PlannedUnit {
                candidate: c,
                source: cand.source,
                mirrored: cand.mirrored,
                example_start: cand.start_frame,
                example_frames: cand.len_frames,
                position,
                start_time: frames_before as f64 / fps,
                rate: 1.0,
                arc_start,
            });
            position += cand.end_offset;
            frames_before += cand.len_frames;
        }
        Self {
            units,
            example_fps: fps,
            duration: frames_before as f64 / fps,
        }
    }

    /// The unit playing at output time `t` (clamped to the plan) and the example frame position there.
    pub fn locate(&self, t: f64) -> (usize, f64) {
        let t = t.clamp(0.0, self.duration);
        let i = self.units.partition_point(|u| u.start_time <= t).saturating_sub(1);
        let u = &self.units[i];
        let local = ((t - u.start_time) * u.rate * self.example_fps).clamp(0.0, u.example_frames as f64);
        (i, u.example_start as f64 + local)
    }

    /// T at output time `t`: the example origin within the unit, mirrored and placed.
    pub fn origin_at(&self, lib: &UnitLibrary, t: f64) -> DVec2 {
        let (i, f) = self.locate(t);
        self.unit_origin_at(lib, i, f)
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
