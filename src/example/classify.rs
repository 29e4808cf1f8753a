//! Telling the kind of a fall from its motion alone (after Howison & Iida 2020, who separate falling-paper regimes
//! by oscillation frequency, the spread of vertical speed and the net rotation count): so a library can be checked,
//! an imported clip labelled, and a synthesized trajectory shown to keep its example's style.

use std::f64::consts::PI;

use glam::DVec2;
use serde::{Deserialize, Serialize};

use super::clip::DetailKind;
use crate::signal::{robust_half_range, unwrap};
use crate::trend::TrendOperator;
use crate::trend::dominant_period;

/// Motion features of a fall.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FallFeatures {
    /// Dominant oscillation frequency of the trajectory, Hz.
    pub frequency: f64,
    /// Normalized autocorrelation of the lateral detail one dominant period apart (1 = perfectly periodic).
    pub regularity: f64,
    /// Standard deviation of the vertical speed over the mean descent speed.
    pub vertical_speed_spread: f64,
    /// Largest swing of the midrib angle within any two-second window, radians (over pi: the leaf turns over).
    pub max_turn: f64,
    /// Total absolute midrib rotation per second, turns.
    pub rotation_rate: f64,
    /// Robust lateral detail half-range, leaf lengths.
    pub swing: f64,
    /// Share of the vertical detail's power at the swing frequency against twice it: a helix seen from a tilted
    /// camera bobs once per turn (near 1), a flutter rises at both ends of every swing (near 0).
    pub vertical_harmonic: f64,
    /// |net rotation| / total rotation of the midrib within two-second windows, averaged: 1 for a leaf that keeps
    /// turning one way, 0 for one that rocks.
    pub turn_consistency: f64,
}

/// Below this lateral detail (leaf lengths) and without turning over, a fall has no detail to speak of.
const NONE_SWING: f64 = 0.35;
/// Below this regularity a swinging fall is irregular.
const CHAOTIC_REGULARITY: f64 = 0.55;
/// Above this share of vertical bobbing at the swing frequency (rather than twice it) the swing is a helix's.
const SPIRAL_HARMONIC: f64 = 0.7;
/// Swings per leaf turn below which a turning leaf is a helix (one swing a turn) rather than a tumble (two).
const SPIRAL_TURN_RATIO: f64 = 1.5;
/// A tumbling leaf keeps turning one way; one that turns over now and then both ways is chaotic.
const TUMBLE_CONSISTENCY: f64 = 0.75;
/// A spiral descends at an even pace; a flutter speeds through the bottom of each swing and stalls at its ends.
const SPIRAL_SPREAD: f64 = 0.3;

impl FallFeatures {
    /// Features of a motion given per frame: the origin O(t) and the midrib direction angle, at `fps`.
    pub fn measure(origins: &[DVec2], midrib_angles: &[f64], fps: f64, leaf_length: f64) -> Self {
        let n = origins.len();
        let period = dominant_period(origins).unwrap_or(fps);
        let trend = TrendOperator::default().extract(origins, period);
        let lateral: Vec<f64> = origins.iter().zip(&trend).map(|(o, d)| o.x - d.x).collect();
        let regularity = {
            let k = period.round() as usize;
            if k == 0 || k >= n {
                0.0
            } else {
                let r0: f64 = lateral.iter().map(|x| x * x).sum::<f64>() / n as f64;
                let rk: f64 = (0..n - k).map(|i| lateral[i] * lateral[i + k]).sum::<f64>() / (n - k) as f64;
                if r0 > 1e-18 { rk / r0 } else { 0.0 }
            }
        };
        let vy: Vec<f64> = origins.windows(2).map(|w| (w[1].y - w[0].y) * fps).collect();
        let mean_vy = vy.iter().sum::<f64>() / vy.len().max(1) as f64;
        let sd_vy = (vy.iter().map(|v| (v - mean_vy).powi(2)).sum::<f64>() / vy.len().max(1) as f64).sqrt();
        let angles = unwrap(midrib_angles);
        let window = ((2.0 * fps).round() as usize).max(2);
        let max_turn = angles
            .windows(window.min(angles.len()).max(1))
            .map(|w| {
                let (lo, hi) = w.iter().fold((f64::MAX, f64::MIN), |(a, b), x| (a.min(*x), b.max(*x)));
                hi - lo
            })
            .fold(0.0, f64::max);
        let total: f64 = angles.windows(2).map(|w| (w[1] - w[0]).abs()).sum();
        let vertical_harmonic = {
            // Power of the vertical detail at frequency k / period, by projection on sine and cosine.
            let power = |k: f64| {
                let (mut c, mut sn) = (0.0, 0.0);
                for (i, (o, d)) in origins.iter().zip(&trend).enumerate() {
                    let phase = std::f64::consts::TAU * k * i as f64 / period;
                    c += (o.y - d.y) * phase.cos();
                    sn += (o.y - d.y) * phase.sin();
                }
                c * c + sn * sn
            };
            let (p1, p2) = (power(1.0), power(2.0));
            if p1 + p2 > 1e-18 { p1 / (p1 + p2) } else { 0.0 }
        };
        let turn_consistency = {
            let w = (2.0 * fps).round().max(2.0) as usize;
            let chunks: Vec<f64> = angles
                .windows(w.min(angles.len()).max(2))
                .step_by((w / 2).max(1))
                .map(|c| {
                    let net = (c[c.len() - 1] - c[0]).abs();
                    let tot: f64 = c.windows(2).map(|p| (p[1] - p[0]).abs()).sum();
                    if tot > 1e-9 { net / tot } else { 0.0 }
                })
                .collect();
            chunks.iter().sum::<f64>() / chunks.len().max(1) as f64
        };
        let seconds = (n.max(2) - 1) as f64 / fps;
        Self {
            frequency: fps / period,
            regularity,
            vertical_speed_spread: sd_vy / mean_vy.abs().max(1e-9),
            max_turn,
            rotation_rate: total / (2.0 * PI) / seconds,
            swing: robust_half_range(&lateral) / leaf_length,
            vertical_harmonic,
            turn_consistency,
        }
    }

    /// The detail kind these features point to.
    pub fn kind(&self) -> DetailKind {
        let turns_over = self.max_turn > PI;
        if !turns_over && self.swing < NONE_SWING {
            DetailKind::None
        } else if turns_over {
            if self.turn_consistency < TUMBLE_CONSISTENCY {
                DetailKind::Chaotic
            } else if self.frequency < SPIRAL_TURN_RATIO * self.rotation_rate {
                // One turn of the leaf per swing is a helix seen from the side; a tumble's path repeats every
                // half-turn, so it swings twice per turn.
                DetailKind::Spiral
            } else {
                DetailKind::Tumble
            }
        } else if self.regularity < CHAOTIC_REGULARITY {
            DetailKind::Chaotic
        } else if self.vertical_harmonic > SPIRAL_HARMONIC || self.vertical_speed_spread < SPIRAL_SPREAD {
            // A helix bobs once per turn in a tilted view, or descends evenly seen side-on.
            DetailKind::Spiral
        } else {
            DetailKind::Flutter
        }
    }
}

/// Features of an example clip.
pub fn clip_features(clip: &super::ExampleClip) -> FallFeatures {
    FallFeatures::measure(&clip.origins(), &clip.midrib_angles(), clip.fps, clip.leaf_length())
}
