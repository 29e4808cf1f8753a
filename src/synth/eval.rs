//! Evaluation sets for synthesis: families of drawn trends a user might ask for (vertical, slants, a bend, an S, a
//! hook), each drawn with seeded variation so a test can use shapes the code was not tuned on, and the pass/fail
//! check of one plan against the goals of `docs/synthesis.md`.

use std::f64::consts::PI;

use glam::DVec2;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::metrics::Metrics;
use crate::trajectory::TrendCurve;

/// One drawn trend of an evaluation set.
#[derive(Debug, Clone)]
pub struct EvalTrend {
    /// Family name (`vertical`, `slant`, `diagonal`, `bend`, `s`, `hook`).
    pub name: &'static str,
    /// The curve, in the units of the leaf it was made for, starting at the origin.
    pub curve: TrendCurve,
}

/// Samples a polyline of `n` segments from `f` on [0, 1].
fn sampled(n: usize, f: impl Fn(f64) -> DVec2) -> TrendCurve {
    TrendCurve::polyline((0..=n).map(|k| f(k as f64 / n as f64)).collect())
}

/// Six trend families, each `height` leaf lengths `leaf` tall (or long, for the hook), varied by `seed`: a
/// vertical fall, a slant of 15-25 degrees, a 45 degree diagonal (+-3), a bend from vertical to 35-50 degrees, an
/// S of 4-7 leaf lengths' sway, and a hook that falls and then curls sideways to horizontal. Directions alternate
/// left and right with the seed.
pub fn trend_set(leaf: f64, height: f64, seed: u64) -> Vec<EvalTrend> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut uniform = |lo: f64, hi: f64| lo + (hi - lo) * rng.random::<f64>();
    let side = if seed.is_multiple_of(2) { 1.0 } else { -1.0 };
    let h = height * leaf;
    let slant = uniform(15.0, 25.0).to_radians();
    let diagonal = uniform(42.0, 48.0).to_radians();
    let bend = uniform(35.0, 50.0).to_radians();
    let sway = uniform(4.0, 7.0) * leaf;
    let radius = uniform(6.0, 10.0) * leaf;
    let drop = h - radius;
    let run = uniform(4.0, 8.0) * leaf;
    vec![
        EvalTrend {
            name: "vertical",
            curve: TrendCurve::polyline(vec![DVec2::ZERO, DVec2::new(0.0, -h)]),
        },
        EvalTrend {
            name: "slant",
            curve: TrendCurve::polyline(vec![DVec2::ZERO, DVec2::new(side * h * slant.tan(), -h)]),
        },
        EvalTrend {
            name: "diagonal",
            curve: TrendCurve::polyline(vec![DVec2::ZERO, DVec2::new(-side * h * diagonal.tan(), -h)]),
        },
        EvalTrend {
            name: "bend",
            // Heading turns linearly with arc length from straight down to `bend` from vertical.
            curve: {
                let n = 64;
                let mut p = DVec2::ZERO;
                let mut pts = vec![p];
                let len = h / (bend.sin() / bend).max(0.5);
                for k in 0..n {
                    let a = bend * (k as f64 + 0.5) / n as f64;
                    p += DVec2::new(side * a.sin(), -a.cos()) * (len / n as f64);
                    pts.push(p);
                }
                // Scale so it is `height` tall.
                let scale = h / -p.y;
                TrendCurve::polyline(pts.into_iter().map(|q| q * scale).collect())
            },
        },
        EvalTrend {
            name: "s",
            curve: sampled(64, |u| DVec2::new(-side * sway * (2.0 * PI * u).sin(), -h * u)),
        },
        EvalTrend {
            name: "hook",
            // Straight down, a quarter circle, then along the ground.
            curve: {
                let mut pts = vec![DVec2::ZERO, DVec2::new(0.0, -drop)];
                for k in 1..=24 {
                    let a = 0.5 * PI * k as f64 / 24.0;
                    pts.push(DVec2::new(side * radius * (1.0 - a.cos()), -drop - radius * a.sin()));
                }
                pts.push(DVec2::new(side * (radius + run), -h));
                TrendCurve::polyline(pts)
            },
        },
    ]
}

/// The goals a plan is checked against (issue "any example follows any drawn trend").
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrendGoals {
    /// Mean distance of the smoothed path from D, leaf lengths.
    pub trend_mean: f64,
    /// Distance of the smoothed path's end from D's end, leaf lengths.
    pub end_gap: f64,
    /// Relative tolerance on swing amplitude and swings per leaf length against the example's.
    pub detail: f64,
    /// Absolute tolerance on the swing amplitude of a clip with almost no swing, leaf lengths.
    pub small_swing: f64,
}

impl Default for TrendGoals {
    fn default() -> Self {
        Self {
            trend_mean: 0.3,
            end_gap: 1.0,
            detail: 0.25,
            small_swing: 0.1,
        }
    }
}

/// Below this swing amplitude (leaf lengths) an example counts as swingless: only its amplitude is held, absolutely.
pub const SWINGLESS: f64 = 0.15;

impl TrendGoals {
    /// Which goals `m` misses, named; empty when it meets them all.
    pub fn misses(&self, m: &Metrics) -> Vec<String> {
        let mut out = Vec::new();
        if m.trend_mean.is_nan() || m.trend_mean > self.trend_mean {
            out.push(format!("trend mean {:.3} > {}", m.trend_mean, self.trend_mean));
        }
        if m.end_gap.is_nan() || m.end_gap > self.end_gap {
            out.push(format!("end gap {:.3} > {}", m.end_gap, self.end_gap));
        }
        let (t, e) = (&m.detail, &m.example_detail);
        if e.swing_amplitude < SWINGLESS {
            let d = (t.swing_amplitude - e.swing_amplitude).abs();
            if d.is_nan() || d > self.small_swing {
                out.push(format!(
                    "swing {:.3} vs example {:.3}: off by more than {}",
                    t.swing_amplitude, e.swing_amplitude, self.small_swing
                ));
            }
        } else {
            // NaN counts as a miss.
            let off = |a: f64, b: f64| {
                let r = (a / b - 1.0).abs();
                r.is_nan() || r > self.detail
            };
            if off(t.swing_amplitude, e.swing_amplitude) {
                out.push(format!(
                    "swing {:.3} vs example {:.3}",
                    t.swing_amplitude, e.swing_amplitude
                ));
            }
            if off(t.swings_per_length, e.swings_per_length) {
                out.push(format!(
                    "swings per length {:.3} vs example {:.3}",
                    t.swings_per_length, e.swings_per_length
                ));
            }
        }
        out
    }
}
