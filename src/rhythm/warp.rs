//! The time warp: a smooth, monotone map from output time t to nominal time u (the plan's time at playback rate 1),
//! through knots (t_k, u_k) that put each synced accent on its beat.
//!
//! Between knots the rate du/dt is a quadratic in the segment's normalised time s = (t - t_k) / h_k:
//! `rate(s) = r_k (1 - s) + r_{k+1} s + 6 c_k s (1 - s)`, whose integral over the segment is the segment's mean rate
//! m_k = (u_{k+1} - u_k) / h_k exactly when `c_k = m_k - (r_k + r_{k+1}) / 2`. The knot rates r_k are shared by the
//! two segments that meet there, so the rate is continuous (C1 warp: no speed jump, only a change of acceleration),
//! and u(t) is the closed-form cubic integral, so a pose depends on t alone, never on a running sum.

use serde::{Deserialize, Serialize};

/// A monotone C1 time warp.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TimeWarp {
    /// Output times of the knots, strictly increasing, from 0.
    t: Vec<f64>,
    /// Nominal times of the knots, strictly increasing, from 0.
    u: Vec<f64>,
    /// Rate at the start and at the end of each segment; equal across a knot wherever the bounds allow it.
    ends: Vec<(f64, f64)>,
}

/// Rounds of pulling shared knot rates toward the segment means.
const SHRINK_ROUNDS: usize = 40;

impl TimeWarp {
    /// The warp through `knots` (output time, nominal time), both strictly increasing and starting at (0, 0), with
    /// the rate kept inside `[lo, hi]` (or at a segment's own mean where that mean is outside). Past the last knot
    /// the warp runs on at the last rate. Returns `None` for fewer than two knots or knots that do not increase.
    pub fn new(knots: &[(f64, f64)], lo: f64, hi: f64) -> Option<Self> {
        if knots.len() < 2 || knots[0] != (0.0, 0.0) {
            return None;
        }
        if knots.windows(2).any(|w| !(w[1].0 > w[0].0 && w[1].1 > w[0].1)) {
            return None;
        }
        let t: Vec<f64> = knots.iter().map(|k| k.0).collect();
        let u: Vec<f64> = knots.iter().map(|k| k.1).collect();
        let m: Vec<f64> = (0..t.len() - 1)
            .map(|k| (u[k + 1] - u[k]) / (t[k + 1] - t[k]))
            .collect();
        let fits = |k: usize, a: f64, b: f64| {
            let (min, max) = quad_range(a, b, m[k]);
            min > 0.0 && min >= lo.min(m[k]) * (1.0 - 1e-9) && max <= hi.max(m[k]) * (1.0 + 1e-9)
        };
        // Knot rates: the geometric mean of the two segment means that meet there (rates are ratios).
        let mut r = Vec::with_capacity(t.len());
        r.push(m[0]);
        for k in 1..m.len() {
            r.push((m[k - 1] * m[k]).sqrt());
        }
        r.push(m[m.len() - 1]);
        // Where a segment's quadratic leaves the bounds, pull both its knot rates toward its mean. A knot shared
        // with a neighbour moves for both, so repeat until every segment fits.
        for _ in 0..SHRINK_ROUNDS {
            let mut changed = false;
            for k in 0..m.len() {
                if !fits(k, r[k], r[k + 1]) {
                    r[k] = m[k] + 0.5 * (r[k] - m[k]);
                    r[k + 1] = m[k] + 0.5 * (r[k + 1] - m[k]);
                    changed = true;
                }
            }
            if !changed {
                break;
            }
        }
        // Bounds win over continuity where both cannot hold (neighbouring means at opposite bounds): such a
        // segment alone is pulled toward its constant mean, which always fits.
        let ends = (0..m.len())
            .map(|k| {
                let (mut a, mut b) = (r[k], r[k + 1]);
                let mut shrink = 0;
                while !fits(k, a, b) && shrink < 60 {
                    a = m[k] + 0.5 * (a - m[k]);
                    b = m[k] + 0.5 * (b - m[k]);
                    shrink += 1;
                }
                if fits(k, a, b) { (a, b) } else { (m[k], m[k]) }
            })
            .collect();
        Some(Self { t, u, ends })
    }

    /// The segment at output time `t` (inside the knots) and its normalised time, length and cubic's coefficient.
    #[inline]
    fn segment(&self, t: f64) -> (usize, f64, f64, f64) {
        let k = self.t.partition_point(|&tk| tk <= t) - 1;
        let h = self.t[k + 1] - self.t[k];
        let (a, b) = self.ends[k];
        let c = (self.u[k + 1] - self.u[k]) / h - 0.5 * (a + b);
        (k, (t - self.t[k]) / h, h, c)
    }

    fn first_rate(&self) -> f64 {
        self.ends[0].0
    }

    fn last_rate(&self) -> f64 {
        self.ends[self.ends.len() - 1].1
    }

    /// The knots (output time, nominal time) and each segment's rates at its two ends (one fewer than the knots):
    /// everything [`TimeWarp::nominal`] evaluates, for a GPU that evaluates it itself.
    pub fn segments(&self) -> (&[f64], &[f64], &[(f64, f64)]) {
        (&self.t, &self.u, &self.ends)
    }

    /// Nominal time at output time `t` (t < 0 maps linearly at the first rate).
    pub fn nominal(&self, t: f64) -> f64 {
        let n = self.t.len();
        if t <= 0.0 {
            return t * self.first_rate();
        }
        if t >= self.t[n - 1] {
            return self.u[n - 1] + (t - self.t[n - 1]) * self.last_rate();
        }
        let (k, s, h, c) = self.segment(t);
        let (a, b) = self.ends[k];
        self.u[k] + h * (a * (s - 0.5 * s * s) + 0.5 * b * s * s + c * s * s * (3.0 - 2.0 * s))
    }

    /// Playback rate du/dt at output time `t`.
    pub fn rate(&self, t: f64) -> f64 {
        let n = self.t.len();
        if t <= 0.0 {
            return self.first_rate();
        }
        if t >= self.t[n - 1] {
            return self.last_rate();
        }
        let (k, s, _, c) = self.segment(t);
        let (a, b) = self.ends[k];
        a * (1.0 - s) + b * s + 6.0 * c * s * (1.0 - s)
    }

    /// Output time at nominal time `u`: the inverse, by bisection on the monotone map (exact to 1e-12 s).
    pub fn output(&self, u: f64) -> f64 {
        let n = self.t.len();
        if u <= 0.0 {
            return u / self.first_rate();
        }
        if u >= self.u[n - 1] {
            return self.t[n - 1] + (u - self.u[n - 1]) / self.last_rate();
        }
        let k = self.u.partition_point(|&uk| uk <= u) - 1;
        let (mut a, mut b) = (self.t[k], self.t[k + 1]);
        for _ in 0..64 {
            let mid = 0.5 * (a + b);
            if self.nominal(mid) < u {
                a = mid;
            } else {
                b = mid;
            }
            if b - a < 1e-12 {
                break;
            }
        }
        0.5 * (a + b)
    }

    /// Heap bytes its knots hold, for memory reports.
    pub fn heap_bytes(&self) -> usize {
        (self.t.capacity() + self.u.capacity()) * std::mem::size_of::<f64>()
            + self.ends.capacity() * std::mem::size_of::<(f64, f64)>()
    }

    /// The knots (output time, nominal time).
    pub fn knots(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.t.iter().copied().zip(self.u.iter().copied())
    }

    /// Smallest and largest rate anywhere on the warp (sampled finely between knots).
    pub fn rate_range(&self) -> (f64, f64) {
        let mut lo = f64::INFINITY;
        let mut hi: f64 = 0.0;
        for k in 0..self.t.len() - 1 {
            let m = (self.u[k + 1] - self.u[k]) / (self.t[k + 1] - self.t[k]);
            let (a, b) = quad_range(self.ends[k].0, self.ends[k].1, m);
            lo = lo.min(a);
            hi = hi.max(b);
        }
        (lo, hi)
    }
}

/// Smallest and largest value on [0, 1] of the segment rate with end rates `a`, `b` and mean `m`.
fn quad_range(a: f64, b: f64, m: f64) -> (f64, f64) {
    let c = m - 0.5 * (a + b);
    let f = |s: f64| a * (1.0 - s) + b * s + 6.0 * c * s * (1.0 - s);
    let (mut lo, mut hi) = (a.min(b), a.max(b));
    if c.abs() > 1e-15 {
        // rate'(s) = b - a + 6c (1 - 2s) = 0.
        let s = 0.5 + (b - a) / (12.0 * c);
        if (0.0..=1.0).contains(&s) {
            lo = lo.min(f(s));
            hi = hi.max(f(s));
        }
    }
    (lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn warp() -> TimeWarp {
        TimeWarp::new(&[(0.0, 0.0), (1.0, 0.9), (2.0, 2.1), (2.6, 2.7), (4.0, 4.1)], 0.7, 1.4).unwrap()
    }

    #[test]
    fn passes_through_its_knots() {
        let w = warp();
        for (t, u) in w.knots().collect::<Vec<_>>() {
            assert!((w.nominal(t) - u).abs() < 1e-12, "{t} -> {} not {u}", w.nominal(t));
            assert!((w.output(u) - t).abs() < 1e-9);
        }
    }

    #[test]
    fn rate_is_continuous_positive_and_is_the_derivative() {
        let w = warp();
        let h = 1e-6;
        let mut prev = w.rate(0.0);
        for i in 1..4000 {
            let t = i as f64 * 0.001;
            let r = w.rate(t);
            assert!(r > 0.0);
            assert!((r - prev).abs() < 0.01, "rate jumps at {t}: {prev} -> {r}");
            let numeric = (w.nominal(t + h) - w.nominal(t - h)) / (2.0 * h);
            assert!((numeric - r).abs() < 1e-5, "at {t}: {numeric} vs {r}");
            prev = r;
        }
        let (lo, hi) = w.rate_range();
        assert!(lo >= 0.7 - 1e-9 && hi <= 1.4 + 1e-9, "{lo} {hi}");
    }

    #[test]
    fn identity_knots_give_the_identity() {
        let w = TimeWarp::new(&[(0.0, 0.0), (1.5, 1.5), (3.0, 3.0)], 0.7, 1.4).unwrap();
        for i in 0..40 {
            let t = i as f64 * 0.1;
            assert!((w.nominal(t) - t).abs() < 1e-12);
        }
    }

    #[test]
    fn rejects_bad_knots() {
        assert!(TimeWarp::new(&[(0.0, 0.0)], 0.7, 1.4).is_none());
        assert!(TimeWarp::new(&[(0.0, 0.0), (1.0, 0.0)], 0.7, 1.4).is_none());
        assert!(TimeWarp::new(&[(0.1, 0.0), (1.0, 1.0)], 0.7, 1.4).is_none());
    }

    #[test]
    fn a_sharp_change_of_mean_rate_stays_in_bounds() {
        // Means 0.7 then 1.4 then 0.7: the knot rates are pulled in until each quadratic fits.
        let w = TimeWarp::new(&[(0.0, 0.0), (1.0, 0.7), (2.0, 2.1), (3.0, 2.8)], 0.7, 1.4).unwrap();
        let (lo, hi) = w.rate_range();
        assert!(lo >= 0.7 - 1e-6 && hi <= 1.4 + 1e-6, "{lo} {hi}");
        assert!((w.nominal(2.0) - 2.1).abs() < 1e-12);
    }
}
