//! Downbeats and metre from beat-synchronous features, decoded by Viterbi over bar positions.
//!
//! For every beat i two features, each a cue the downbeat literature relies on (Durand, Bello, David & Richard,
//! "Robust downbeat tracking using an ensemble of convolutional networks", IEEE/ACM TASLP 2017: harmony and
//! low-frequency content; Peeters & Papadopoulos, "Simultaneous beat and downbeat-tracking using a probabilistic
//! framework", IEEE TASLP 2011: chroma change at bar starts):
//!
//! - harmonic change: 1 - cos between the summed chroma of beats i-2, i-1 and of beats i, i+1 (a chord changes at
//!   a bar line far more often than inside a bar), the chroma of a beat taken over its first half: a chord struck
//!   on the beat sounds there, while one anticipated on the "and" of the bar's last beat (common in pop) does not
//!   yet colour that beat, so the change still reads on the downbeat;
//! - low-band accent: the largest low-band (< 120 Hz) flux within 30 ms of the beat (kick and bass on beat 1).
//!
//! Each is z-scored over the song and weighted by its own bar periodicity (the largest autocorrelation of the
//! beat sequence at lags 2, 3 and 4, floored at 0), so a cue that does not repeat with the bar (an even kick, a
//! steady bass) adds no noise; the harmonic change, the primary cue (Papadopoulos & Peeters use chroma alone),
//! counts twice, so a kick on beats 1 and 3 does not make a 4/4 bar two bars of 2/4. Their weighted sum d(i) is the downbeat evidence. A Viterbi path over states (bar
//! length M in 2, 3, 4 beats, position k in 0..M) collects d(i) at every position 0; positions advance one a beat,
//! and a jump to any bar start costs `reset_cost` (a bar of another length or a lost beat), which is the bar-pointer
//! idea of Krebs, Böck & Widmer (ISMIR 2015) at beat rather than frame level, as in Krebs, Böck & Widmer,
//! "Downbeat tracking using beat-synchronous features and recurrent neural networks" (ISMIR 2016).
//!
//! The metre is the most frequent bar length on that path, with the beat's subdivision: ternary (6/8, 9/8, 12/8)
//! where the onset envelope at 1/3 and 2/3 of the beats is stronger than at 1/2. The downbeats are then placed by a
//! second path of that bar length alone: a metre is the piece's, not a passage's.

use serde::{Deserialize, Serialize};

use super::params::DownbeatParams;

/// A metre: beats per bar and the subdivision of the beat.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Meter {
    /// Beats per bar (6/8: 2, the dotted quarters).
    pub beats_per_bar: u8,
    /// 2 (simple metre: 2/4, 3/4, 4/4) or 3 (compound: 6/8, 9/8, 12/8).
    pub subdivision: u8,
}

impl std::fmt::Display for Meter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.subdivision == 3 {
            write!(f, "{}/8", 3 * self.beats_per_bar as u32)
        } else {
            write!(f, "{}/4", self.beats_per_bar)
        }
    }
}

/// The inputs: beat times and frame features.
pub(crate) struct Inputs<'a> {
    pub beats: &'a [f64],
    /// Onset envelope at `fps`.
    pub envelope: &'a [f32],
    /// Low-band flux at `fps`.
    pub low_flux: &'a [f32],
    pub fps: f64,
    /// Chroma buckets, `chroma_s` seconds each.
    pub chroma: &'a [[f32; 12]],
    pub chroma_s: f64,
}

/// Downbeat times (a subset of the beats) and the metre; none without at least two bars' worth of beats.
pub(crate) fn track(x: &Inputs, p: &DownbeatParams) -> (Vec<f64>, Option<Meter>) {
    let n = x.beats.len();
    let lengths: Vec<usize> = match p.beats_per_bar {
        Some(m) => vec![m.max(1)],
        None => vec![2, 3, 4],
    };
    let longest = lengths.iter().copied().max().unwrap_or(4);
    if n < 2 * longest.max(2) {
        return (vec![], None);
    }
    let period = |i: usize| {
        if i + 1 < n {
            x.beats[i + 1] - x.beats[i]
        } else {
            x.beats[i] - x.beats[i - 1]
        }
    };
    // Summed chroma over the first half of each beat.
    let chroma: Vec<[f64; 12]> = (0..n)
        .map(|i| {
            let a = (x.beats[i] / x.chroma_s).floor().max(0.0) as usize;
            let b = (((x.beats[i] + 0.5 * period(i)) / x.chroma_s).ceil() as usize).min(x.chroma.len());
            let mut c = [0.0f64; 12];
            for bucket in x.chroma.get(a..b.max(a)).unwrap_or(&[]) {
                for (c, v) in c.iter_mut().zip(bucket) {
                    *c += *v as f64;
                }
            }
            c
        })
        .collect();
    let cos = |a: &[f64; 12], b: &[f64; 12]| {
        let dot: f64 = a.iter().zip(b).map(|(x, y)| x * y).sum();
        let na = a.iter().map(|v| v * v).sum::<f64>().sqrt();
        let nb = b.iter().map(|v| v * v).sum::<f64>().sqrt();
        if na > 0.0 && nb > 0.0 { dot / (na * nb) } else { 1.0 }
    };
    let sum2 = |i: usize, j: usize| -> [f64; 12] {
        let mut c = chroma[i];
        for (c, v) in c.iter_mut().zip(&chroma[j]) {
            *c += v;
        }
        c
    };
    let harmonic: Vec<f64> = (0..n)
        .map(|i| {
            if i < 2 || i + 2 > n {
                return f64::NAN;
            }
            1.0 - cos(&sum2(i - 2, i - 1), &sum2(i, (i + 1).min(n - 1)))
        })
        .collect();
    let near_max = |v: &[f32], t: f64| {
        let a = ((t - 0.03) * x.fps).floor().max(0.0) as usize;
        let b = (((t + 0.03) * x.fps).ceil() as usize + 1).min(v.len());
        v.get(a..b.max(a))
            .unwrap_or(&[])
            .iter()
            .fold(0.0f64, |m, v| m.max(*v as f64))
    };
    let low: Vec<f64> = x.beats.iter().map(|t| near_max(x.low_flux, *t)).collect();

    let mut evidence = vec![0.0; n];
    let cues: Vec<(Vec<f64>, f64)> = [(harmonic, 2.0), (low, 1.0)]
        .into_iter()
        .map(|(feature, weight)| {
            let z = zscore(&feature);
            let p = periodicity(&z);
            (z, weight * p)
        })
        .collect();
    // A cue counts by how far its bar periodicity stands above what chance gives: the sample autocorrelation of
    // white noise has a standard error of about 1 / sqrt(n) (Bartlett 1946; the +-1.96 / sqrt(n) bound of Box &
    // Jenkins, "Time Series Analysis", section 2.1.6), so a cue whose periodicity is within that (legato strings
    // whose chroma barely changes with the bar) is noise and would otherwise pull the bar length its way. Where no
    // cue clears the bound (a short clip), each counts by its periodicity as it is.
    let chance = 1.96 / (n as f64).sqrt();
    let significant: Vec<f64> = cues
        .iter()
        .zip([2.0, 1.0])
        .map(|((_, w), weight)| weight * (w / weight - chance).max(0.0))
        .collect();
    let use_significant = significant.iter().any(|w| *w > 0.0);
    for ((z, w), s) in cues.iter().zip(&significant) {
        let w = if use_significant { *s } else { *w };
        for (e, v) in evidence.iter_mut().zip(z) {
            *e += w * v;
        }
    }

    // The bar length is the piece's: the most frequent length along a first path free to change it, then the bars
    // are placed by a path of that length alone (a jump in phase, a lost beat, still costs `reset_cost`). A free
    // path takes a passage whose kick falls on beats 1 and 3 and whose harmony barely moves for bars of two beats.
    let free = bar_path(&evidence, &lengths, p.reset_cost);
    let beats_per_bar = lengths
        .iter()
        .copied()
        .max_by_key(|&m| free.iter().filter(|&&(len, _)| len == m).count())
        .unwrap_or(4);
    let path = if lengths.len() > 1 {
        bar_path(&evidence, &[beats_per_bar], p.reset_cost)
    } else {
        free
    };
    let downbeats: Vec<f64> = (0..n).filter(|&i| path[i].1 == 0).map(|i| x.beats[i]).collect();
    let meter = Meter {
        beats_per_bar: beats_per_bar.min(u8::MAX as usize) as u8,
        subdivision: subdivision(x),
    };
    (downbeats, Some(meter))
}

/// The Viterbi path over (bar length, position in the bar) that collects `evidence` at every bar start: positions
/// advance one a beat, and a jump to any bar start costs `reset_cost`. One state per beat.
fn bar_path(evidence: &[f64], lengths: &[usize], reset_cost: f64) -> Vec<(usize, usize)> {
    let n = evidence.len();
    let states: Vec<(usize, usize)> = lengths.iter().flat_map(|&m| (0..m).map(move |k| (m, k))).collect();
    let s = states.len();
    if n == 0 || s == 0 {
        return vec![];
    }
    let mut score: Vec<f64> = states
        .iter()
        .map(|&(_, k)| if k == 0 { evidence[0] } else { 0.0 })
        .collect();
    let mut back = vec![0u16; n * s];
    for i in 1..n {
        let (best_any, arg_any) = argmax(&score);
        let mut next = vec![f64::NEG_INFINITY; s];
        for (to, &(m, k)) in states.iter().enumerate() {
            // The previous position of the same bar length.
            let from = states
                .iter()
                .position(|&(m2, k2)| m2 == m && k2 == (k + m - 1) % m)
                .unwrap_or(to);
            let (mut v, mut arg) = (score[from], from);
            if k == 0 && best_any - reset_cost > v {
                (v, arg) = (best_any - reset_cost, arg_any);
            }
            next[to] = v + if k == 0 { evidence[i] } else { 0.0 };
            back[i * s + to] = arg as u16;
        }
        score = next;
    }
    let (_, mut state) = argmax(&score);
    let mut path = vec![(0, 0); n];
    for i in (0..n).rev() {
        path[i] = states[state];
        state = back[i * s + state] as usize;
    }
    path
}

/// 3 where the onset envelope at 1/3 and 2/3 of the beats (median over the song) outweighs that at 1/2, else 2.
fn subdivision(x: &Inputs) -> u8 {
    let at = |t: f64| {
        let k = (t * x.fps).round() as i64;
        let a = (k - 4).max(0) as usize;
        let b = ((k + 5).max(0) as usize).min(x.envelope.len());
        x.envelope
            .get(a..b.max(a))
            .unwrap_or(&[])
            .iter()
            .fold(0.0f64, |m, v| m.max(*v as f64))
    };
    let (mut half, mut thirds) = (Vec::new(), Vec::new());
    for w in x.beats.windows(2) {
        let d = w[1] - w[0];
        half.push(at(w[0] + d / 2.0));
        thirds.push(0.5 * (at(w[0] + d / 3.0) + at(w[0] + 2.0 * d / 3.0)));
    }
    if median(&mut thirds) > median(&mut half) { 3 } else { 2 }
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Zero mean, unit deviation over the finite values; NaN and a constant feature become 0.
fn zscore(v: &[f64]) -> Vec<f64> {
    let finite: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if finite.len() < 2 {
        return vec![0.0; v.len()];
    }
    let mean = finite.iter().sum::<f64>() / finite.len() as f64;
    let sd = (finite.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (finite.len() - 1) as f64).sqrt();
    v.iter()
        .map(|x| {
            if x.is_finite() && sd > 1e-12 {
                (x - mean) / sd
            } else {
                0.0
            }
        })
        .collect()
}

/// The largest normalised autocorrelation of a z-scored sequence at lags 2, 3 and 4 (bar lengths), floored at 0.
fn periodicity(z: &[f64]) -> f64 {
    let n = z.len();
    let energy: f64 = z.iter().map(|v| v * v).sum();
    if energy <= 0.0 {
        return 0.0;
    }
    (2..=4)
        .filter(|&l| l < n)
        .map(|l| (0..n - l).map(|i| z[i] * z[i + l]).sum::<f64>() / energy * n as f64 / (n - l) as f64)
        .fold(0.0, f64::max)
}

fn argmax(v: &[f64]) -> (f64, usize) {
    v.iter().enumerate().fold(
        (f64::NEG_INFINITY, 0),
        |(bv, bi), (i, x)| if *x > bv { (*x, i) } else { (bv, bi) },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn meters_print_as_time_signatures() {
        let m = |beats_per_bar, subdivision| Meter {
            beats_per_bar,
            subdivision,
        };
        assert_eq!(m(4, 2).to_string(), "4/4");
        assert_eq!(m(3, 2).to_string(), "3/4");
        assert_eq!(m(2, 3).to_string(), "6/8");
    }

    #[test]
    fn a_cue_that_repeats_by_chance_does_not_set_the_bar() {
        // A kick on every fourth beat, and a chroma that changes at random (pseudo-random pitch classes per beat):
        // the chroma's periodicity is chance, the bars are the kick's.
        let fps = 200.0;
        let beats: Vec<f64> = (0..64).map(|i| 0.5 + 0.5 * i as f64).collect();
        let frames = (34.0 * fps) as usize;
        let (mut low, mut env) = (vec![0.0f32; frames], vec![0.0f32; frames]);
        let mut chroma = vec![[0.0f32; 12]; (34.0 * 50.0) as usize];
        let mut state = 7u64;
        for (i, b) in beats.iter().enumerate() {
            let k = (b * fps).round() as usize;
            low[k] = if i % 4 == 2 { 5.0 } else { 1.0 };
            env[k] = 3.0;
            env[k + 50] = 1.0;
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let class = (state >> 33) as usize % 12;
            for bucket in &mut chroma[(b * 50.0) as usize..((b + 0.5) * 50.0) as usize] {
                bucket[class] = 1.0;
                bucket[(class + 7) % 12] = 0.5;
            }
        }
        let x = Inputs {
            beats: &beats,
            envelope: &env,
            low_flux: &low,
            fps,
            chroma: &chroma,
            chroma_s: 0.02,
        };
        let (down, meter) = track(&x, &DownbeatParams::default());
        assert_eq!(meter.map(|m| m.to_string()).as_deref(), Some("4/4"));
        let want: Vec<f64> = beats.iter().skip(2).step_by(4).copied().collect();
        assert_eq!(down, want);
    }

    #[test]
    fn a_low_accent_every_third_beat_is_a_three_beat_bar() {
        let fps = 200.0;
        let beats: Vec<f64> = (0..60).map(|i| 0.5 + 0.5 * i as f64).collect();
        let frames = (32.0 * fps) as usize;
        let mut low = vec![0.0f32; frames];
        let mut env = vec![0.0f32; frames];
        for (i, b) in beats.iter().enumerate() {
            let k = (b * fps).round() as usize;
            low[k] = if i % 3 == 1 { 5.0 } else { 1.0 };
            env[k] = 3.0;
            env[k + 50] = 1.0;
        }
        let chroma = vec![[1.0f32; 12]; (32.0 * 50.0) as usize];
        let x = Inputs {
            beats: &beats,
            envelope: &env,
            low_flux: &low,
            fps,
            chroma: &chroma,
            chroma_s: 0.02,
        };
        let (down, meter) = track(&x, &DownbeatParams::default());
        assert_eq!(meter.map(|m| m.to_string()).as_deref(), Some("3/4"));
        let want: Vec<f64> = beats.iter().skip(1).step_by(3).copied().collect();
        assert_eq!(down, want);
        // Too few beats: nothing.
        let short = Inputs {
            beats: &beats[..5],
            ..x
        };
        assert_eq!(track(&short, &DownbeatParams::default()), (vec![], None));
    }
}
