//! The trend D' of a trajectory T' (paper section III, "through iterative operation"), and its dominant period.
//!
//! The paper leaves the operator open. We implement the candidates and chose the default by measuring them on clips
//! whose true drift is known (`docs/trend-extraction.md`, `examples/trend_operators.rs`): one pass of a
//! one-period moving average wins, because a boxcar exactly one period wide has a spectral zero at the swing
//! frequency and its harmonics, while iterating it only adds low-pass bias on a curved drift.

use glam::DVec2;
use serde::{Deserialize, Serialize};

/// A way to separate the trend (macro-movement) from the detail (micro-movement).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum TrendOperator {
    /// A centred moving average `window` periods wide, applied `passes` times. Near the ends the window is clipped
    /// and a local line is fitted instead of a mean, so a drifting trend is not pulled toward the ends' detail.
    MovingAverage {
        /// Window width in dominant periods.
        window: f64,
        /// Times the smoother is applied.
        passes: u32,
    },
    /// The EMD-style local mean: the average of the envelopes through the detail's maxima and minima (per axis,
    /// linear envelopes), repeated `passes` times (sifting).
    EnvelopeMean {
        /// Sifting passes.
        passes: u32,
    },
}

impl Default for TrendOperator {
    fn default() -> Self {
        TrendOperator::MovingAverage { window: 1.0, passes: 1 }
    }
}

impl TrendOperator {
    /// The candidates compared in `docs/trend-extraction.md`, with their names.
    pub fn candidates() -> Vec<(&'static str, TrendOperator)> {
        vec![
            (
                "moving average, 1 period, 1 pass",
                TrendOperator::MovingAverage { window: 1.0, passes: 1 },
            ),
            (
                "moving average, 1 period, 3 passes",
                TrendOperator::MovingAverage { window: 1.0, passes: 3 },
            ),
            (
                "moving average, 1 period, 10 passes",
                TrendOperator::MovingAverage {
                    window: 1.0,
                    passes: 10,
                },
            ),
            (
                "moving average, 1/2 period, 10 passes",
                TrendOperator::MovingAverage {
                    window: 0.5,
                    passes: 10,
                },
            ),
            ("envelope mean (EMD), 1 pass", TrendOperator::EnvelopeMean { passes: 1 }),
            (
                "envelope mean (EMD), 3 passes",
                TrendOperator::EnvelopeMean { passes: 3 },
            ),
        ]
    }

    /// The trend of `path` (one point per frame), given its dominant period in frames.
    pub fn extract(&self, path: &[DVec2], period_frames: f64) -> Vec<DVec2> {
        match *self {
            TrendOperator::MovingAverage { window, passes } => {
                let mut cur = path.to_vec();
                for _ in 0..passes.max(1) {
                    cur = local_linear_smooth(&cur, window * period_frames);
                }
                cur
            }
            TrendOperator::EnvelopeMean { passes } => {
                let mut detail: Vec<DVec2> = path.to_vec();
                let mut trend = vec![DVec2::ZERO; path.len()];
                for _ in 0..passes.max(1) {
                    let mean = envelope_mean(&detail);
                    for i in 0..path.len() {
                        trend[i] += mean[i];
                        detail[i] -= mean[i];
                    }
                }
                trend
            }
        }
    }
}

/// A boxcar of real width `width` frames (fractional weight on the two edge samples). Where the whole window fits,
/// this is the plain centred moving average. Within half a window of either end it is not: a clipped window keeps
/// part of a swing and bends the trend toward it. There the trend is the line of a least-squares fit of
/// line + first two harmonics of the period over the first (or last) 1.5 windows, evaluated at the frame: exact for
/// a linear drift plus a periodic swing, and continuous with the interior where the drift is smooth.
fn local_linear_smooth(path: &[DVec2], width: f64) -> Vec<DVec2> {
    let n = path.len();
    let half = width.max(1.0) / 2.0;
    let reach = half.ceil() as usize;
    if n < 2 * reach + 2 {
        // Shorter than a window: nothing oscillates inside it to remove; a straight line is the best trend.
        return fit_end(path, 0..n, None, 0..n);
    }
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        if i < reach || i + reach >= n {
            out.push(DVec2::ZERO);
            continue;
        }
        let (mut sw, mut sp) = (0.0, DVec2::ZERO);
        for (j, p) in path.iter().enumerate().take(i + reach + 1).skip(i - reach) {
            let d = (j as f64 - i as f64).abs();
            let w = (half + 0.5 - d).clamp(0.0, 1.0);
            sw += w;
            sp += *p * w;
        }
        out.push(sp / sw);
    }
    let span = ((1.5 * width).ceil() as usize).clamp(2, n);
    let head = fit_end(path, 0..span, Some(width), 0..reach);
    out[..reach].copy_from_slice(&head);
    let tail = fit_end(path, n - span..n, Some(width), n - reach..n);
    out[n - reach..].copy_from_slice(&tail);
    out
}

/// Least-squares fit of a + b t (+ harmonics of `period` when given) to `path[fit]`; the line a + b t at `eval`.
fn fit_end(
    path: &[DVec2],
    fit: std::ops::Range<usize>,
    period: Option<f64>,
    eval: std::ops::Range<usize>,
) -> Vec<DVec2> {
    let terms = if period.is_some() { 6 } else { 2 };
    let center = (fit.start + fit.end) as f64 / 2.0;
    let scale = (fit.len() as f64 / 2.0).max(1.0);
    let basis = |i: usize| -> [f64; 6] {
        let t = (i as f64 - center) / scale;
        let mut b = [1.0, t, 0.0, 0.0, 0.0, 0.0];
        if let Some(p) = period {
            let w = std::f64::consts::TAU * i as f64 / p;
            b[2..].copy_from_slice(&[w.sin(), w.cos(), (2.0 * w).sin(), (2.0 * w).cos()]);
        }
        b
    };
    let mut m = nalgebra::DMatrix::<f64>::zeros(terms, terms);
    let mut rx = nalgebra::DVector::<f64>::zeros(terms);
    let mut ry = nalgebra::DVector::<f64>::zeros(terms);
    for i in fit.clone() {
        let b = basis(i);
        for r in 0..terms {
            rx[r] += b[r] * path[i].x;
            ry[r] += b[r] * path[i].y;
            for c in 0..terms {
                m[(r, c)] += b[r] * b[c];
            }
        }
    }
    // Pseudo-inverse: a window too short to separate the harmonics from the line degrades to fewer terms, not NaN.
    let pinv = m
        .pseudo_inverse(1e-10)
        .unwrap_or_else(|_| nalgebra::DMatrix::zeros(terms, terms));
    let (cx, cy) = (&pinv * rx, &pinv * ry);
    eval.map(|i| {
        let b = basis(i);
        DVec2::new(cx[0] + cx[1] * b[1], cy[0] + cy[1] * b[1])
    })
    .collect()
}

/// The mean of linear envelopes through local maxima and minima, per axis.
fn envelope_mean(path: &[DVec2]) -> Vec<DVec2> {
    let xs: Vec<f64> = path.iter().map(|p| p.x).collect();
    let ys: Vec<f64> = path.iter().map(|p| p.y).collect();
    let mx = envelope_mean_1d(&xs);
    let my = envelope_mean_1d(&ys);
    mx.into_iter().zip(my).map(|(x, y)| DVec2::new(x, y)).collect()
}

fn envelope_mean_1d(v: &[f64]) -> Vec<f64> {
    let n = v.len();
    let mut maxima = Vec::new();
    let mut minima = Vec::new();
    for i in 1..n.saturating_sub(1) {
        if v[i] > v[i - 1] && v[i] >= v[i + 1] {
            maxima.push(i);
        }
        if v[i] < v[i - 1] && v[i] <= v[i + 1] {
            minima.push(i);
        }
    }
    if maxima.len() < 2 || minima.len() < 2 {
        // Monotone (no oscillation on this axis): the whole signal is trend.
        return v.to_vec();
    }
    let upper = interpolate(&maxima, v);
    let lower = interpolate(&minima, v);
    upper.iter().zip(&lower).map(|(a, b)| 0.5 * (a + b)).collect()
}

/// Linear interpolation of `v` through the knots, extended linearly from the first and last two knots.
fn interpolate(knots: &[usize], v: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(v.len());
    let mut k = 0;
    for i in 0..v.len() {
        while k + 2 < knots.len() && knots[k + 1] < i {
            k += 1;
        }
        let (a, b) = (knots[k], knots[k + 1]);
        let u = (i as f64 - a as f64) / (b - a) as f64;
        out.push(v[a] + (v[b] - v[a]) * u);
    }
    out
}

/// The dominant oscillation period of `path` in frames: the first autocorrelation peak of its residual after a
/// quadratic fit (which removes a drift, curved or not). `None` when the path does not oscillate.
pub fn dominant_period(path: &[DVec2]) -> Option<f64> {
    let n = path.len();
    if n < 8 {
        return None;
    }
    let residual = quadratic_residual(path);
    let max_lag = n / 2;
    let r: Vec<f64> = (0..=max_lag)
        .map(|k| (0..n - k).map(|i| residual[i].dot(residual[i + k])).sum::<f64>() / (n - k) as f64)
        .collect();
    if r[0] <= 1e-18 {
        return None;
    }
    // The first peak after the autocorrelation has gone negative.
    let first_negative = r.iter().position(|&x| x < 0.0)?;
    let mut best: Option<usize> = None;
    for k in first_negative.max(1)..max_lag {
        if r[k] > r[k - 1] && r[k] >= r[k + 1] && r[k] > 0.0 {
            best = Some(k);
            break;
        }
    }
    let k = best?;
    // Parabolic refinement of the peak.
    let (a, b, c) = (r[k - 1], r[k], r[k + 1]);
    let denom = a - 2.0 * b + c;
    let shift = if denom.abs() > 1e-18 {
        0.5 * (a - c) / denom
    } else {
        0.0
    };
    Some(k as f64 + shift.clamp(-0.5, 0.5))
}

/// `path` minus its least-squares quadratic in the frame index.
fn quadratic_residual(path: &[DVec2]) -> Vec<DVec2> {
    let n = path.len();
    let mid = (n - 1) as f64 / 2.0;
    let scale = mid.max(1.0);
    // Normal equations of p = c0 + c1 u + c2 u^2 over u in [-1, 1].
    let mut m = nalgebra::Matrix3::<f64>::zeros();
    let mut rhs_x = nalgebra::Vector3::<f64>::zeros();
    let mut rhs_y = nalgebra::Vector3::<f64>::zeros();
    for (i, p) in path.iter().enumerate() {
        let u = (i as f64 - mid) / scale;
        let basis = nalgebra::Vector3::new(1.0, u, u * u);
        m += basis * basis.transpose();
        rhs_x += basis * p.x;
        rhs_y += basis * p.y;
    }
    let Some(inv) = m.try_inverse() else {
        return path.to_vec();
    };
    let (cx, cy) = (inv * rhs_x, inv * rhs_y);
    path.iter()
        .enumerate()
        .map(|(i, p)| {
            let u = (i as f64 - mid) / scale;
            let basis = nalgebra::Vector3::new(1.0, u, u * u);
            *p - DVec2::new(cx.dot(&basis), cy.dot(&basis))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::TAU;

    fn swing(n: usize, period: f64) -> Vec<DVec2> {
        (0..n)
            .map(|i| {
                let t = i as f64;
                DVec2::new(0.01 * t + 0.5 * (TAU * t / period).sin(), -0.05 * t)
            })
            .collect()
    }

    #[test]
    fn default_operator_is_the_best_measured_on_known_drifts() {
        use crate::example::{DetailKind, Sketch};
        let mean = |op: TrendOperator| {
            DetailKind::ALL
                .iter()
                .map(|k| crate::example::sketch::score_on_sketch(&Sketch::of_kind(*k), op))
                .sum::<f64>()
                / 5.0
        };
        let default = mean(TrendOperator::default());
        for (name, op) in TrendOperator::candidates() {
            assert!(
                default <= mean(op) + 1e-12,
                "{name} beats the default: {} < {default}",
                mean(op)
            );
        }
        // And in absolute terms: within a tenth of a leaf length of the true drift.
        assert!(default < 0.1, "{default}");
    }

    #[test]
    fn period_of_a_swing() {
        let p = dominant_period(&swing(400, 37.5)).unwrap();
        assert!((p - 37.5).abs() < 0.6, "{p}");
        let line: Vec<DVec2> = (0..100).map(|i| DVec2::new(0.0, -(i as f64))).collect();
        assert_eq!(dominant_period(&line), None);
    }

    #[test]
    fn one_period_average_recovers_a_linear_drift() {
        let path = swing(400, 40.0);
        let trend = TrendOperator::default().extract(&path, 40.0);
        for (i, p) in trend.iter().enumerate() {
            let truth = DVec2::new(0.01 * i as f64, -0.05 * i as f64);
            // Interior: exact cancellation of the sine; ends: the harmonic fit is exact for this signal too.
            let tol = 1e-6;
            assert!(p.distance(truth) < tol, "frame {i}: {p} vs {truth}");
        }
    }
}
