//! Accents found again in the output motion, not read back from the plan: the output is sampled into a clip and
//! analysed like an example (turning points of its detail, or half-turns of a tumble), refined to sub-frame time.
//! [`SyncReport`] then says how many sit on a beat and what playback rates it took.

use glam::DVec2;
use serde::{Deserialize, Serialize};

use crate::example::ExampleClip;
use crate::synth::{Plan, UnitLibrary};
use crate::trajectory::units::{half_turn_points, lateral_turning_points, unwrap};
use crate::trajectory::{CutRule, trend};

/// Accent times (plan time, seconds) in the output motion of `plan`, sampled at `fps`.
pub fn output_accents(lib: &UnitLibrary, plan: &Plan, fps: f64) -> Vec<f64> {
    let n = plan.frame_count(fps);
    let frames: Vec<Vec<DVec2>> = (0..n)
        .map(|k| {
            let (i, f, o) = plan.place(lib, Plan::frame_time(k, fps));
            lib.shape_at(f, plan.units[i].mirrored)
                .into_iter()
                .map(|p| o + p)
                .collect()
        })
        .collect();
    let clip = ExampleClip {
        name: "output".into(),
        kind: lib.clip.kind,
        fps,
        parts: lib.clip.parts,
        rest: lib.clip.rest.clone(),
        frames,
        accents: None,
    };
    if clip.frames.len() < 3 {
        return Vec::new();
    }
    if lib.trajectory.cut_rule == CutRule::HalfTurns {
        let angles = unwrap(&clip.midrib_angles());
        let a0 = angles[0];
        let level = |a: f64| ((a - a0) / std::f64::consts::PI).trunc();
        half_turn_points(&clip.midrib_angles())
            .into_iter()
            .filter(|&i| i > 0)
            .map(|i| {
                // Sub-frame: where the angle crosses the multiple of pi between frames i - 1 and i.
                let (k0, k1) = (level(angles[i - 1]), level(angles[i]));
                let k = if k1.abs() > k0.abs() { k1 } else { k0 };
                let c = a0 + k * std::f64::consts::PI;
                let d = angles[i] - angles[i - 1];
                let u = if d.abs() > 1e-12 {
                    ((c - angles[i - 1]) / d).clamp(0.0, 1.0)
                } else {
                    1.0
                };
                (i as f64 - 1.0 + u) / fps
            })
            .collect()
    } else {
        let origins = clip.origins();
        let period =
            trend::dominant_period(&origins).unwrap_or(lib.trajectory.period_frames * fps / lib.trajectory.fps);
        let d = lib.trajectory.operator.extract(&origins, period);
        // Lateral is x, as in the example's own analysis: units are placed by translation, so their swings keep
        // the example's orientation whatever the trend's direction.
        let detail: Vec<DVec2> = origins.iter().zip(&d).map(|(o, t)| *o - *t).collect();
        lateral_turning_points(&detail, lib.leaf_length())
            .into_iter()
            .filter(|&i| i > 0 && i + 1 < detail.len())
            .map(|i| {
                // Sub-frame: the vertex of the parabola through the three samples around the extreme.
                let (a, b, c) = (detail[i - 1].x, detail[i].x, detail[i + 1].x);
                let den = a - 2.0 * b + c;
                let delta = if den.abs() > 1e-15 {
                    (0.5 * (a - c) / den).clamp(-0.5, 0.5)
                } else {
                    0.0
                };
                (i as f64 + delta) / fps
            })
            .collect()
    }
}

/// How well accents sit on the beats, and the playback rates used, over any number of leaves.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SyncReport {
    /// Accents inside the music (between its first and last beat).
    pub accents: usize,
    /// Of those, within the tolerance of a beat.
    pub on_beat: usize,
    /// Mean |ln rate| over the units, weighted by output duration.
    pub mean_abs_ln_rate: f64,
    /// Slowest instantaneous rate.
    pub rate_min: f64,
    /// Fastest instantaneous rate.
    pub rate_max: f64,
    /// Output seconds the rate mean covers.
    seconds: f64,
}

impl SyncReport {
    /// An empty report.
    pub fn new() -> Self {
        Self {
            rate_min: f64::INFINITY,
            ..Self::default()
        }
    }

    /// Adds one leaf: its output accents (music time), the beats (music time), and its plan.
    pub fn add(&mut self, accents: &[f64], beats: &[f64], tolerance: f64, plan: &Plan) {
        if let (Some(&first), Some(&last)) = (beats.first(), beats.last()) {
            for &a in accents
                .iter()
                .filter(|&&a| a >= first - tolerance && a <= last + tolerance)
            {
                self.accents += 1;
                let i = beats.partition_point(|&b| b < a);
                let near = [i.checked_sub(1), (i < beats.len()).then_some(i)]
                    .into_iter()
                    .flatten()
                    .map(|j| (beats[j] - a).abs())
                    .fold(f64::INFINITY, f64::min);
                if near <= tolerance {
                    self.on_beat += 1;
                }
            }
        }
        let mut weighted = self.mean_abs_ln_rate * self.seconds;
        for u in &plan.units {
            let d = u.duration(plan.example_fps);
            weighted += u.rate.ln().abs() * d;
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

    /// Share of accents on a beat (1 when there are none).
    pub fn share(&self) -> f64 {
        if self.accents == 0 {
            1.0
        } else {
            self.on_beat as f64 / self.accents as f64
        }
    }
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

/// Plans one leaf per start time (music seconds; seed = its index) along `drawn`, with and without `sync`, and
/// measures both on the output motion sampled at `fps`, with accents within one frame of a beat counted on it.
pub fn evaluate(
    lib: &UnitLibrary,
    drawn: &crate::trajectory::ArcPath,
    sync: &super::MusicSync,
    options: &crate::synth::SynthOptions,
    starts: &[f64],
    fps: f64,
) -> Result<Evaluation, crate::synth::SynthError> {
    use crate::synth::{Edits, Metrics, TrendTrack};
    let track = TrendTrack::new(drawn, lib);
    let beats = &sync.rhythm.beats;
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
            report.add(&accents, beats, 1.0 / fps, plan);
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
