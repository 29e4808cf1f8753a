//! Trajectory units T'_j: the example trajectory cut at the turning points of its detail (one swing each; for a
//! tumble, each half-turn of the leaf), and their mirror images about the Y axis (paper section III).

use std::f64::consts::PI;
use std::ops::Range;

use glam::DVec2;
use serde::{Deserialize, Serialize};

pub use crate::signal::{robust_half_range, unwrap};

/// One trajectory unit of the example.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Unit {
    /// Example frames the unit owns, half-open. Consecutive units share no frame, and together they cover every
    /// frame of the clip; a complete unit's motion runs to the first frame of the next one.
    pub frames: Range<usize>,
    /// The example frame of the accent: the turning point that ends the swing (or the flip of a half-turn).
    pub accent: usize,
    /// True when both ends are turning points; the clip's head and tail are partial swings.
    pub complete: bool,
}

impl Unit {
    /// The frames the unit's motion spans, both ends included: its own frames plus the turning point that ends it.
    pub fn span(&self, frame_count: usize) -> Range<usize> {
        self.frames.start..(self.frames.end + 1).min(frame_count)
    }
}

/// How to cut a trajectory into units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum CutRule {
    /// At lateral turning points of the detail (flutter, spiral, chaotic, none).
    LateralTurns,
    /// At each half-turn of the leaf's midrib (tumble).
    HalfTurns,
}

/// A reversal counts only once the detail has come back from its extreme by this share of the typical swing
/// half-height: small wiggles on a swing do not cut it.
const HYSTERESIS: f64 = 0.3;

/// Below this lateral detail amplitude (leaf lengths) there is no swing to cut at; fixed-length units are used.
const MIN_SWING: f64 = 0.02;

/// Turning points of the lateral detail: frames where x reaches an extreme and then reverses by more than the
/// hysteresis. Returns alternating maxima and minima, in order.
pub fn lateral_turning_points(detail: &[DVec2], leaf_length: f64) -> Vec<usize> {
    let xs: Vec<f64> = detail.iter().map(|d| d.x).collect();
    let amp = robust_half_range(&xs);
    if amp < MIN_SWING * leaf_length {
        return Vec::new();
    }
    turning_points(&xs, HYSTERESIS * amp)
}

/// Share of the offset's standard deviation by which it must retrace for an extreme to count as a visible turn.
pub const VISIBLE_RETRACE: f64 = 0.3;

/// Visible turns of a signed offset from a trend (one sample per frame): extremes after which the offset retraces
/// by at least [`VISIBLE_RETRACE`] of its standard deviation (docs/sync.md: an accent is seen only where
/// the motion really turns against the trend). Alternating maxima and minima, in order.
pub fn visible_turns(offsets: &[f64]) -> Vec<usize> {
    if offsets.len() < 3 {
        return Vec::new();
    }
    let n = offsets.len() as f64;
    let mean = offsets.iter().sum::<f64>() / n;
    let std = (offsets.iter().map(|o| (o - mean).powi(2)).sum::<f64>() / n).sqrt();
    if std <= 1e-12 {
        return Vec::new();
    }
    turning_points(offsets, VISIBLE_RETRACE * std)
}

/// Zigzag with hysteresis `h`: indices where `xs` reaches an extreme and then reverses by more than `h`.
/// Alternating maxima and minima, in order.
pub fn turning_points(xs: &[f64], h: f64) -> Vec<usize> {
    let mut turns = Vec::new();
    let Some(&x0) = xs.first() else {
        return turns;
    };
    // Follow the running extreme in the current direction until the signal has reversed by h.
    let (mut ext_i, mut ext_v) = (0usize, x0);
    let mut dir = 0i8;
    for (i, &x) in xs.iter().enumerate().skip(1) {
        match dir {
            0 => {
                if x - x0 > h {
                    dir = 1;
                    (ext_i, ext_v) = (i, x);
                } else if x0 - x > h {
                    dir = -1;
                    (ext_i, ext_v) = (i, x);
                }
            }
            1 => {
                if x > ext_v {
                    (ext_i, ext_v) = (i, x);
                } else if ext_v - x > h {
                    turns.push(ext_i);
                    dir = -1;
                    (ext_i, ext_v) = (i, x);
                }
            }
            _ => {
                if x < ext_v {
                    (ext_i, ext_v) = (i, x);
                } else if x - ext_v > h {
                    turns.push(ext_i);
                    dir = 1;
                    (ext_i, ext_v) = (i, x);
                }
            }
        }
    }
    turns
}

/// Frames where the leaf completes each half-turn: the unwrapped midrib angle crosses a multiple of pi away from its
/// first value.
pub fn half_turn_points(midrib_angles: &[f64]) -> Vec<usize> {
    let unwrapped = unwrap(midrib_angles);
    let Some(&a0) = unwrapped.first() else {
        return Vec::new();
    };
    let mut turns = Vec::new();
    let mut level = 0i64;
    for (i, a) in unwrapped.iter().enumerate() {
        let k = ((a - a0) / PI).trunc() as i64;
        if k != level {
            level = k;
            turns.push(i);
        }
    }
    turns
}

/// Cuts `frame_count` frames at the turning points into units covering every frame exactly once.
/// Without turning points the clip is cut every `fallback_len` frames (a swingless "none" clip).
pub fn cut(turns: &[usize], frame_count: usize, fallback_len: usize) -> Vec<Unit> {
    let mut bounds: Vec<usize> = turns
        .iter()
        .copied()
        .filter(|&t| t > 0 && t + 1 < frame_count)
        .collect();
    bounds.dedup();
    let complete_inside = !bounds.is_empty();
    if !complete_inside {
        let step = fallback_len.max(2);
        bounds = (1..).map(|k| k * step).take_while(|&b| b + 1 < frame_count).collect();
    }
    let mut starts = vec![0];
    starts.extend(&bounds);
    let mut units = Vec::with_capacity(starts.len());
    for (k, &s) in starts.iter().enumerate() {
        let e = starts.get(k + 1).copied().unwrap_or(frame_count);
        let is_head = k == 0;
        let is_tail = k + 1 == starts.len();
        // Without turning points the fixed cuts are all equally good, so every unit but the tail is usable.
        let complete = if complete_inside {
            !is_head && !is_tail
        } else {
            !is_tail
        };
        let accent = if is_tail { e - 1 } else { e };
        units.push(Unit {
            frames: s..e,
            accent,
            complete,
        });
    }
    units
}

/// Replaces each unit's accent by the first hand-set accent frame inside its motion (after its first frame, up to
/// the frame that ends it), where there is one.
pub fn override_accents(units: &mut [Unit], accents: &[usize], frame_count: usize) {
    for u in units {
        let span = u.span(frame_count);
        if let Some(&a) = accents.iter().find(|&&a| a > span.start && a < span.end) {
            u.accent = a;
        }
    }
}

/// Mirror of an offset about the Y axis through the unit's start: x -> -x. Negation is exact, so mirroring twice
/// gives back the same bits.
#[inline]
pub fn mirror(offset: DVec2, mirrored: bool) -> DVec2 {
    if mirrored {
        DVec2::new(-offset.x, offset.y)
    } else {
        offset
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cuts_at_swing_extremes() {
        let detail: Vec<DVec2> = (0..200).map(|i| DVec2::new((i as f64 * 0.1).sin(), 0.0)).collect();
        let turns = lateral_turning_points(&detail, 1.0);
        // Extremes of sin(0.1 i): i = 15.7 + 31.4 k.
        assert_eq!(turns, vec![16, 47, 79, 110, 141, 173]);
        let units = cut(&turns, 200, 30);
        assert_eq!(units.len(), 7);
        assert!(!units[0].complete && !units[6].complete && units[1..6].iter().all(|u| u.complete));
        assert_eq!(units[1].frames, 16..47);
        assert_eq!(units[1].accent, 47);
        assert_eq!(units[1].span(200), 16..48);
    }

    #[test]
    fn half_turns_of_a_spinning_leaf() {
        let angles: Vec<f64> = (0..100)
            .map(|i| (0.1 * i as f64 + 0.2).sin().atan2((0.1 * i as f64 + 0.2).cos()))
            .collect();
        // Angle grows 0.1 per frame from 0.2: it passes 0.2 + pi at frame 32 (31.4...), 0.2 + 2pi at 63.
        assert_eq!(half_turn_points(&angles), vec![32, 63, 95]);
    }
}
