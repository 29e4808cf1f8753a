//! Beat tracking by dynamic programming (Ellis, "Beat tracking by dynamic programming", JNMR 2007), with the
//! period taken from the tempo curve at each frame instead of one global tempo, so the beats follow a ramp.
//!
//! With the onset envelope scaled to unit standard deviation and smoothed by a Gaussian of a 32nd of the period
//! (librosa's local score), the best score of a beat sequence ending at frame t is (Ellis eq. 3)
//!
//! ```text
//! C(t) = O(t) + max_{t - 2 tau <= p <= t - tau / 2} [ C(p) - alpha (ln((t - p) / tau(t)))^2 ],
//! ```
//!
//! a sequence starting afresh at t where no predecessor improves on it. The last beat is the last local maximum of
//! C above half the median of C's local maxima (librosa's rule), and the beats are read back through the
//! predecessors.

use super::params::BeatParams;
use super::tempo::TempoCurve;

/// Beat frames of `envelope` along `tempo`. Empty when the envelope is flat (silence).
pub fn track(envelope: &[f32], tempo: &TempoCurve, p: &BeatParams) -> Vec<usize> {
    let n = envelope.len();
    if n < 2 || tempo.frames.is_empty() {
        return vec![];
    }
    let Some(local) = local_score(envelope, tempo) else {
        return vec![];
    };
    let period: Vec<f64> = (0..n).map(|t| tempo.period_at(t).max(1.0)).collect();

    // ln of every gap the search can meet, so the inner loop has no logarithm.
    let max_gap = period.iter().cloned().fold(0.0, f64::max) * 2.0 + 2.0;
    let ln_gap: Vec<f64> = (0..=max_gap as usize).map(|g| (g.max(1) as f64).ln()).collect();

    let mut score = vec![0.0f64; n];
    let mut back: Vec<Option<usize>> = vec![None; n];
    for t in 0..n {
        let tau = period[t];
        let ln_tau = tau.ln();
        let lo = t as f64 - (2.0 * tau).round();
        let hi = t as f64 - (tau / 2.0).round();
        let mut best: Option<(f64, usize)> = None;
        if hi >= 0.0 {
            for q in (lo.max(0.0) as usize)..=(hi as usize) {
                let v = score[q] - p.tightness * (ln_gap[t - q] - ln_tau).powi(2);
                if best.is_none_or(|(b, _)| v > b) {
                    best = Some((v, q));
                }
            }
        }
        match best {
            Some((v, q)) if v > 0.0 => {
                score[t] = local[t] + v;
                back[t] = Some(q);
            }
            _ => score[t] = local[t],
        }
    }

    // librosa's last beat: the last local maximum of C that reaches half the median local maximum.
    let is_max = |t: usize| {
        let left = if t == 0 { f64::NEG_INFINITY } else { score[t - 1] };
        let right = if t + 1 == n { f64::NEG_INFINITY } else { score[t + 1] };
        score[t] > left && score[t] >= right
    };
    let mut maxima: Vec<f64> = (0..n).filter(|t| is_max(*t)).map(|t| score[t]).collect();
    if maxima.is_empty() {
        return vec![];
    }
    maxima.sort_by(f64::total_cmp);
    let median = maxima[maxima.len() / 2];
    let Some(last) = (0..n).rev().find(|t| is_max(*t) && 2.0 * score[*t] > median) else {
        return vec![];
    };
    let mut beats = vec![last];
    let mut at = last;
    while let Some(q) = back[at] {
        beats.push(q);
        at = q;
    }
    beats.reverse();
    beats
}

/// The envelope scaled to unit standard deviation and smoothed by a Gaussian of sigma = period / 32 (librosa's beat
/// local score), with the period of the tempo step each frame is in (the kernel changes once a step, not every
/// frame). `None` when the envelope is flat (silence) or there is no tempo.
pub(crate) fn local_score(envelope: &[f32], tempo: &TempoCurve) -> Option<Vec<f64>> {
    let n = envelope.len();
    if n < 2 || tempo.frames.is_empty() {
        return None;
    }
    let mean = envelope.iter().map(|v| *v as f64).sum::<f64>() / n as f64;
    let var = envelope.iter().map(|v| (*v as f64 - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    if var <= 0.0 || !var.is_finite() {
        return None;
    }
    let scale = 1.0 / var.sqrt();

    // Local score: the envelope smoothed by a Gaussian of sigma = period / 32 (librosa's beat local score), with
    // the period of the tempo step the frame is in (the kernel changes once a step, not every frame).
    let mut kernel: (f64, Vec<f64>) = (f64::NAN, vec![]);
    let local: Vec<f64> = (0..n)
        .map(|t| {
            let step = tempo.frames.partition_point(|f| *f <= t).saturating_sub(1);
            let sigma = (tempo.periods[step] / 32.0).max(0.5);
            if kernel.0 != sigma {
                let reach = (4.0 * sigma).ceil() as i64;
                kernel = (
                    sigma,
                    (-reach..=reach)
                        .map(|k| (-0.5 * (k as f64 / sigma).powi(2)).exp())
                        .collect(),
                );
            }
            let reach = (kernel.1.len() / 2) as i64;
            let mut s = 0.0;
            for (j, w) in kernel.1.iter().enumerate() {
                let at = t as i64 + j as i64 - reach;
                if at >= 0 && (at as usize) < n {
                    s += envelope[at as usize] as f64 * w;
                }
            }
            s * scale
        })
        .collect();
    Some(local)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curve(period: f64, n: usize) -> TempoCurve {
        TempoCurve {
            frames: (0..n).step_by(100).collect(),
            periods: vec![period; n.div_ceil(100)],
        }
    }

    #[test]
    fn clicks_are_the_beats() {
        let n = 4000;
        let mut env = vec![0.0f32; n];
        for k in (150..n).step_by(100) {
            env[k] = 4.0;
        }
        let beats = track(&env, &curve(100.0, n), &BeatParams::default());
        let want: Vec<usize> = (150..n).step_by(100).collect();
        assert_eq!(beats, want);
    }

    #[test]
    fn beats_keep_time_through_a_gap() {
        let n = 4000;
        let mut env = vec![0.0f32; n];
        for k in (100..n).step_by(100) {
            if !(1500..2500).contains(&k) {
                env[k] = 4.0;
            }
        }
        let beats = track(&env, &curve(100.0, n), &BeatParams::default());
        assert!(beats.contains(&2000), "{beats:?}");
    }

    #[test]
    fn silence_has_no_beats() {
        let n = 1000;
        assert!(track(&vec![0.0; n], &curve(100.0, n), &BeatParams::default()).is_empty());
        assert!(track(&[], &curve(100.0, 0), &BeatParams::default()).is_empty());
    }
}
