//! Intensity: the music's dynamics shaping the motion within bounds that keep the example's style.
//!
//! - Swing gain g(t) in [1 - s, 1 + s] from loudness: `g = 1 + s tanh(log2(L(t) / L_ref))`, L smoothed over half a
//!   second and L_ref its median over the non-silent music. The detail about the drawn trend is scaled by g:
//!   `T_g(t) = D(a(t)) + g(t) (T(t) - D(a(t)))`, a(t) the arc length of D the plan has reached, so the trend is kept
//!   and T stays continuous (D and a(t) are).
//! - Gusts on the strongest onsets (and on `gust` markers): a sideways push `p_k h((t - t_k) / tau)` with the
//!   impulse response `h(x) = x e^(1 - x)` (peak 1 at x = 1), which lifts the leaf off its path and lets it settle
//!   back, so trend fidelity holds between gusts.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::grid::Rhythm;

/// Settings of the intensity.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IntensityOptions {
    /// Largest swing gain change, as a share (0.15: from 0.85 to 1.15 times the example's swing).
    pub swing: f64,
    /// Push of the strongest gust, leaf lengths (0 turns gusts off).
    pub gust: f64,
    /// Onsets at or above this quantile of onset strength make gusts.
    pub gust_quantile: f64,
    /// Time from a gust's onset to its largest push, seconds.
    pub gust_rise: f64,
    /// Least time between two gusts, seconds.
    pub gust_gap: f64,
    /// Direction of the push along x: +1 blows to the right, -1 to the left.
    pub gust_direction: f64,
}

impl Default for IntensityOptions {
    fn default() -> Self {
        Self {
            swing: 0.15,
            gust: 0.0,
            gust_quantile: 0.97,
            gust_rise: 0.8,
            gust_gap: 3.0,
            gust_direction: 1.0,
        }
    }
}

/// One gust.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Gust {
    /// Music time of its onset, seconds.
    pub time: f64,
    /// Its largest push along x, leaf lengths (signed).
    pub push: f64,
}

/// The dynamics of one piece of music, shared by every leaf that hears it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Dynamics {
    /// Gain samples per second.
    rate: f64,
    /// g at music time k / rate.
    gain: Vec<f32>,
    /// The gusts, by time.
    gusts: Vec<Gust>,
    /// Time to a gust's peak, seconds.
    rise: f64,
}

/// Gain samples per second: loudness changes slower than this.
const GAIN_RATE: f64 = 20.0;
/// Loudness smoothing window, seconds.
const SMOOTH_S: f64 = 0.5;
/// Loudness below this share of the peak is silence and does not set the reference.
const SILENCE: f64 = 0.02;
/// A gust's push is negligible after this many rise times (h(12) < 1e-3).
const GUST_SPAN: f64 = 12.0;

impl Dynamics {
    /// The gain curve and the gusts of `rhythm` (its onsets, loudness and `gust` markers).
    pub fn new(rhythm: &Rhythm, o: &IntensityOptions) -> Self {
        let n = (rhythm.duration * GAIN_RATE).ceil().max(1.0) as usize + 1;
        let raw: Vec<f64> = (0..n).map(|k| rhythm.loudness_at(k as f64 / GAIN_RATE)).collect();
        let half = ((SMOOTH_S * GAIN_RATE) / 2.0).round() as usize;
        let smooth: Vec<f64> = (0..n)
            .map(|k| {
                let (a, b) = (k.saturating_sub(half), (k + half + 1).min(n));
                raw[a..b].iter().sum::<f64>() / (b - a) as f64
            })
            .collect();
        let peak = smooth.iter().copied().fold(0.0, f64::max);
        let mut loud: Vec<f64> = smooth.iter().copied().filter(|&l| l > SILENCE * peak).collect();
        loud.sort_by(f64::total_cmp);
        let reference = loud.get(loud.len() / 2).copied().unwrap_or(peak).max(1e-9);
        let gain = smooth
            .iter()
            .map(|&l| (1.0 + o.swing * (l.max(1e-9) / reference).log2().tanh()) as f32)
            .collect();

        let mut gusts: Vec<Gust> = Vec::new();
        if o.gust > 0.0 {
            let mut strengths: Vec<f32> = rhythm.onsets.iter().map(|x| x.strength).collect();
            strengths.sort_by(f32::total_cmp);
            let max = strengths.last().copied().unwrap_or(1.0).max(1e-9);
            let q = o.gust_quantile.clamp(0.0, 1.0);
            let threshold = strengths
                .get(((strengths.len().saturating_sub(1)) as f64 * q).round() as usize)
                .copied()
                .unwrap_or(f32::INFINITY);
            let mut events: Vec<(f64, f64)> = rhythm
                .onsets
                .iter()
                .filter(|x| x.strength >= threshold)
                .map(|x| (x.time, f64::from(x.strength / max)))
                .chain(
                    rhythm
                        .markers
                        .iter()
                        .filter(|m| m.label == "gust")
                        .map(|m| (m.time, 1.0)),
                )
                .collect();
            events.sort_by(|a, b| a.0.total_cmp(&b.0));
            for (time, strength) in events {
                if gusts.last().is_none_or(|g| time - g.time >= o.gust_gap) {
                    gusts.push(Gust {
                        time,
                        push: o.gust * o.gust_direction.signum() * strength,
                    });
                }
            }
        }
        Self {
            rate: GAIN_RATE,
            gain,
            gusts,
            rise: o.gust_rise.max(1e-3),
        }
    }

    /// Swing gain at music time `t`.
    pub fn gain_at(&self, t: f64) -> f64 {
        super::grid::sample_at(&self.gain, self.rate, t)
    }

    /// Sideways push at music time `t`, leaf lengths.
    pub fn gust_at(&self, t: f64) -> f64 {
        let from = self.gusts.partition_point(|g| g.time < t - GUST_SPAN * self.rise);
        self.gusts[from..]
            .iter()
            .take_while(|g| g.time <= t)
            .map(|g| {
                let x = (t - g.time) / self.rise;
                g.push * x * (1.0 - x).exp()
            })
            .sum()
    }

    /// The gusts.
    pub fn gusts(&self) -> &[Gust] {
        &self.gusts
    }
}

/// One leaf's view of the dynamics: the shared curves and where the leaf starts in the music. The swing gain scales
/// the detail about the plan's own trend D.
#[derive(Debug, Clone, PartialEq)]
pub struct LeafIntensity {
    /// The music's dynamics.
    pub dynamics: Arc<Dynamics>,
    /// Music time at the plan's t = 0, seconds.
    pub music_start: f64,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::audio::Onset;
    use crate::rhythm::grid::Loudness;

    fn rhythm() -> Rhythm {
        // Quiet for 5 s, loud for 5 s; one strong onset at 6 s among weak ones.
        let values = (0..500).map(|k| if k < 250 { 0.1 } else { 0.4 }).collect();
        let mut onsets: Vec<Onset> = (0..20)
            .map(|k| Onset {
                time: k as f64 * 0.5,
                strength: 0.2,
            })
            .collect();
        onsets[12].strength = 1.0;
        Rhythm {
            beats: (0..20).map(|k| k as f64 * 0.5).collect(),
            downbeats: Vec::new(),
            markers: Vec::new(),
            onsets,
            loudness: Loudness { rate: 50.0, values },
            duration: 10.0,
        }
    }

    #[test]
    fn gain_follows_loudness_within_bounds() {
        let d = Dynamics::new(&rhythm(), &IntensityOptions::default());
        let (quiet, loud) = (d.gain_at(2.0), d.gain_at(8.0));
        assert!(quiet < 1.0 && loud >= 1.0, "{quiet} {loud}");
        for k in 0..200 {
            let g = d.gain_at(k as f64 * 0.05);
            assert!((0.85 - 1e-6..=1.15 + 1e-6).contains(&g), "{g}");
        }
    }

    #[test]
    fn a_gust_on_the_strong_onset_rises_and_settles() {
        let o = IntensityOptions {
            gust: 0.3,
            gust_quantile: 0.99,
            ..IntensityOptions::default()
        };
        let d = Dynamics::new(&rhythm(), &o);
        assert_eq!(d.gusts().len(), 1);
        assert_eq!(d.gusts()[0].time, 6.0);
        assert_eq!(d.gust_at(5.9), 0.0);
        assert!((d.gust_at(6.0 + o.gust_rise) - o.gust).abs() < 1e-9);
        assert!(d.gust_at(6.0 + 10.0 * o.gust_rise) < 0.01 * o.gust);
    }
}
