//! Accents found again in the output motion, not read back from the plan: the leaf's signed distance from its drawn
//! trend D is sampled per frame, and its visible turns (extremes after which it retraces by at least 0.3 of its
//! standard deviation) are refined to sub-frame time. Every kind is counted the same way, a tumble too: an accent
//! is where the path visibly turns against the trend (docs/sync.md). [`SyncReport`] then says how many
//! sit on a beat or on the half-beat grid, and what playback rates it took.

use serde::{Deserialize, Serialize};

use crate::path::project_onto_polyline;
use crate::signal::vertex_offset;
use crate::synth::{Plan, UnitLibrary};
use crate::trajectory::units::visible_turns;

/// Accent times (plan time, seconds) in the output motion of `plan`, sampled at `fps`.
pub fn output_accents(lib: &UnitLibrary, plan: &Plan, fps: f64) -> Vec<f64> {
    let d = plan.trend.points();
    let offsets: Vec<f64> = (0..plan.frame_count(fps))
        .map(|k| project_onto_polyline(d, plan.origin_at(lib, Plan::frame_time(k, fps))).1)
        .collect();
    visible_turns(&offsets)
        .into_iter()
        .filter(|&i| i > 0 && i + 1 < offsets.len())
        // Sub-frame: the vertex of the parabola through the three samples around the extreme.
        .map(|i| (i as f64 + vertex_offset(offsets[i - 1], offsets[i], offsets[i + 1])) / fps)
        .collect()
}

/// Planned accent times of `plan` (plan time, seconds): where each unit's accent falls after the time warp.
pub fn planned_accents(lib: &UnitLibrary, plan: &Plan) -> Vec<f64> {
    (0..plan.unit_count())
        .filter_map(|i| plan.accent_time(lib, i))
        .collect()
}

/// How well accents sit on the beats, and the playback rates used, over any number of leaves.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SyncReport {
    /// Visible accents inside the music (between its first and last beat).
    pub accents: usize,
    /// Of those, within the tolerance of a beat.
    pub on_beat: usize,
    /// Of those, within the tolerance of a beat or of the half beat between two beats.
    #[serde(default)]
    pub on_grid: usize,
    /// Planned accents inside the music.
    #[serde(default)]
    pub planned: usize,
    /// Mean |ln rate| over the units, weighted by output duration.
    pub mean_abs_ln_rate: f64,
    /// Slowest instantaneous rate.
    pub rate_min: f64,
    /// Fastest instantaneous rate.
    pub rate_max: f64,
    /// Output seconds the rate mean covers.
    seconds: f64,
}

/// Distance from `a` to the nearest of the sorted times `v`.
fn nearest(v: &[f64], a: f64) -> f64 {
    let i = v.partition_point(|&b| b < a);
    [i.checked_sub(1), (i < v.len()).then_some(i)]
        .into_iter()
        .flatten()
        .map(|j| (v[j] - a).abs())
        .fold(f64::INFINITY, f64::min)
}

impl SyncReport {
    /// An empty report.
    pub fn new() -> Self {
        Self {
            rate_min: f64::INFINITY,
            ..Self::default()
        }
    }

    /// Adds one leaf: its visible output accents and its planned accents (music time), the beats (music time,
    /// sorted), and its plan.
    pub fn add(&mut self, accents: &[f64], planned: &[f64], beats: &[f64], tolerance: f64, plan: &Plan) {
        if let (Some(&first), Some(&last)) = (beats.first(), beats.last()) {
            let inside = |a: &&f64| **a >= first - tolerance && **a <= last + tolerance;
            let halves: Vec<f64> = beats.windows(2).map(|w| 0.5 * (w[0] + w[1])).collect();
            for &a in accents.iter().filter(inside) {
                self.accents += 1;
                let on_beat = nearest(beats, a) <= tolerance;
                self.on_beat += on_beat as usize;
                self.on_grid += (on_beat || nearest(&halves, a) <= tolerance) as usize;
            }
            self.planned += planned.iter().filter(inside).count();
        }
        let mut weighted = self.mean_abs_ln_rate * self.seconds;
        for i in 0..plan.unit_count() {
            let d = plan.start_time(i + 1) - plan.start_time(i);
            weighted += plan.unit_rate(i).ln().abs() * d;
            self.seconds += d;
        }
        self.mean_abs_ln_rate = if self.seconds > 0.0 {
            weighted / self.seconds
        } else {
            0.0
        };
        let (lo, hi) = match &plan.warp {
            Some(w) => w.rate_range(),
            None => (1.0, 1.0),
        };
        self.rate_min = self.rate_min.min(lo);
        self.rate_max = self.rate_max.max(hi);
    }

    /// Share of visible accents on a beat; 0 when there are none (nothing scored is a failure, not a pass).
    pub fn share(&self) -> f64 {
        ratio(self.on_beat, self.accents)
    }

    /// Share of visible accents on the grid of beats and half beats; 0 when there are none.
    pub fn grid_share(&self) -> f64 {
        ratio(self.on_grid, self.accents)
    }

    /// Visible accents per planned accent; 0 when none were planned.
    pub fn visible_per_planned(&self) -> f64 {
        ratio(self.accents, self.planned)
    }
}

fn ratio(a: usize, b: usize) -> f64 {
    if b == 0 { 0.0 } else { a as f64 / b as f64 }
}

/// Style statistics of a set of leaves (means over leaves), from [`crate::synth::Metrics`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct StyleStats {
    /// Mean distance of T's re-extracted trend to D, leaf lengths.
    pub trend_mean: f64,
    /// Mean half peak-to-peak swing, leaf lengths.
    pub swing_amplitude: f64,
    /// Lateral turning points per leaf length of descent.
    pub swings_per_length: f64,
}

/// The same leaves planned with and without music sync, measured alike.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// Accents and rates with sync.
    pub synced: SyncReport,
    /// Accents (against the same beats) and rates without.
    pub plain: SyncReport,
    /// Style with sync.
    pub synced_style: StyleStats,
    /// Style without.
    pub plain_style: StyleStats,
}

/// What a viewer tolerates beyond one frame between a turn and its beat, seconds (docs/sync.md: one
/// frame at 30 fps plus 10 ms, about where sound and picture start to be seen apart).
pub const TOLERANCE_EXTRA: f64 = 0.010;

/// Plans one leaf per start time (music seconds; seed = its index) along `drawn`, with and without `sync`, and
/// measures both on the output motion sampled at `fps`, with accents within one frame + 10 ms of a beat counted
/// on it.
pub fn evaluate(
    lib: &UnitLibrary,
    drawn: &crate::trajectory::ArcPath,
    sync: &super::MusicSync,
    options: &crate::synth::SynthOptions,
    starts: &[f64],
    fps: f64,
) -> Result<Evaluation, crate::synth::SynthError> {
    evaluate_on(lib, drawn, sync, options, starts, fps, &sync.rhythm.beats)
}

/// [`evaluate`], with the accents scored against `beats` (music seconds, sorted) rather than the beats sync
/// planned on: the beats as played, where sync hears the analyser's.
pub fn evaluate_on(
    lib: &UnitLibrary,
    drawn: &crate::trajectory::ArcPath,
    sync: &super::MusicSync,
    options: &crate::synth::SynthOptions,
    starts: &[f64],
    fps: f64,
    beats: &[f64],
) -> Result<Evaluation, crate::synth::SynthError> {
    use crate::synth::{Edits, Metrics, TrendTrack};
    let track = TrendTrack::new(drawn, lib);
    let mut synced = SyncReport::new();
    let mut plain = SyncReport::new();
    let mut styles = [StyleStats::default(); 2];
    for (i, &start) in starts.iter().enumerate() {
        let o = crate::synth::SynthOptions {
            seed: options.seed.wrapping_add(i as u64),
            ..options.clone()
        };
        let with = sync.plan(lib, &track, &o, &Edits::default(), start)?;
        let without = lib.plan(&track, &o, &Edits::default())?;
        for (k, (plan, report)) in [(&with, &mut synced), (&without, &mut plain)].into_iter().enumerate() {
            let accents: Vec<f64> = output_accents(lib, plan, fps).into_iter().map(|a| a + start).collect();
            let planned: Vec<f64> = planned_accents(lib, plan).into_iter().map(|a| a + start).collect();
            report.add(&accents, &planned, beats, 1.0 / fps + TOLERANCE_EXTRA, plan);
            let m = Metrics::measure(lib, plan, drawn);
            styles[k].trend_mean += m.trend_mean / starts.len() as f64;
            styles[k].swing_amplitude += m.detail.swing_amplitude / starts.len() as f64;
            styles[k].swings_per_length += m.detail.swings_per_length / starts.len() as f64;
        }
    }
    Ok(Evaluation {
        synced,
        plain,
        synced_style: styles[0],
        plain_style: styles[1],
    })
}
