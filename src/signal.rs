//! Helpers on sampled signals that the clip analyses below the trajectory (fall-kind features) and above it
//! (units, metrics) share: angle unwrapping and a robust swing amplitude.

use std::f64::consts::PI;

/// Angles with 2pi jumps removed.
pub fn unwrap(angles: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(angles.len());
    let mut offset = 0.0;
    for (i, &a) in angles.iter().enumerate() {
        if i > 0 {
            let d = a + offset - out[i - 1];
            if d > PI {
                offset -= 2.0 * PI;
            } else if d < -PI {
                offset += 2.0 * PI;
            }
        }
        out.push(a + offset);
    }
    out
}

/// Half the 5th-95th percentile range: a swing amplitude that ignores a few outliers.
pub fn robust_half_range(v: &[f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let at = |q: f64| s[((s.len() - 1) as f64 * q).round() as usize];
    0.5 * (at(0.95) - at(0.05))
}

/// The offset in [-0.5, 0.5] of the vertex of the parabola through three equally spaced samples `a`, `b`, `c`
/// around an extreme at `b` (a maximum or a minimum): where between the samples the sampled curve turns. 0 where
/// the three lie on a line.
#[inline]
pub fn vertex_offset(a: f64, b: f64, c: f64) -> f64 {
    let den = a - 2.0 * b + c;
    if den.abs() > 1e-15 {
        (0.5 * (a - c) / den).clamp(-0.5, 0.5)
    } else {
        0.0
    }
}

/// Frame `k` below fractional frame position `f` in `0..=last` and the fraction past it: `f` clamped to
/// `[0, last]`, `k` at most `last - 1` (so frame `k + 1` exists), the fraction in `[0, 1]`. The one rule every
/// per-frame curve is interpolated by. (A clamped `f` is not negative, so truncation is its floor, without libm's
/// call: this runs for every leaf, every frame.)
#[inline]
pub fn frame_position(f: f64, last: usize) -> (usize, f64) {
    let f = f.clamp(0.0, last as f64);
    let k = (f as usize).min(last.saturating_sub(1));
    (k, f - k as f64)
}
