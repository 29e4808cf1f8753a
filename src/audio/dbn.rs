//! Beat tracking by Viterbi decoding of a joint tempo-phase state space: the beat-period model behind madmom's DBN
//! beat tracker (Böck, Krebs & Widmer, "A multi-model approach to beat tracking considering heterogeneous music
//! styles", ISMIR 2014; the efficient state space of Krebs, Böck & Widmer, "An efficient state-space model for joint
//! tempo and meter inference", ISMIR 2015), observing the onset-strength envelope instead of a neural network's
//! beat activation.
//!
//! A state is a beat period tau (an integer number of frames at about 100 frames per second) and a position phi in
//! 0..tau inside the beat. Within a beat the position advances one frame a frame; at the end of a beat the next beat
//! may take another period, with probability proportional to exp(-lambda |tau' / tau - 1|) (lambda =
//! `transition_lambda`, madmom's 100): a tempo change costs once, where it happens, and the tempo after it is then
//! free, which is what lets the tracker follow a step or recover a new phase after a break. The observation is
//! madmom's: the first tau / `observation_lambda` positions of a beat expect the beat, with likelihood a(t), the
//! others (1 - a(t)) / (observation_lambda - 1); a(t) is the local beat score (the envelope smoothed as in Ellis
//! 2007 / librosa) over its moving maximum of +-2 s, so quiet passages (drums out, pads only) count as much as loud
//! ones.
//!
//! An onset envelope, unlike a beat activation, peaks on off-beats and subdivisions too, so on its own the model
//! would as happily lock to eighth notes. The periods each frame may take are therefore limited to within
//! `tempo_band` (1.3) of the tempogram's period there ([`super::tempo`], which weighs the metrical levels with
//! Ellis's TPS2 and a log-normal prior): the metrical level is the tempogram's, the exact period and phase the
//! state space's. A +-15% step is inside the band even while the tempogram (an 8 s window) still lags.
//!
//! Only one position of each period changes by transition in any frame (the one ending its beat), and the
//! observation is the same for every position outside the beat region, so a frame costs O(periods^2 + beat-region
//! positions) rather than O(states): positions are kept in one ring buffer a period, indexed by beat start modulo
//! the period.

use super::beats::local_score;
use super::params::{BeatParams, TempoParams};
use super::tempo::TempoCurve;

/// Frames per second the state space runs at (madmom's 100); the envelope is reduced to it by its maximum over
/// each group of frames.
const DBN_FPS: f64 = 100.0;

/// Half the width of the moving maximum that normalises the beat score, seconds.
const NORM_S: f64 = 2.0;

/// Beat frames (of `envelope`, at `fps`) along the tempogram's `tempo`. Empty for silence or no tempo.
pub fn track(envelope: &[f32], fps: f64, tempo: &TempoCurve, p: &BeatParams, tp: &TempoParams) -> Vec<usize> {
    let Some(local) = local_score(envelope, tempo) else {
        return vec![];
    };
    let d = ((fps / DBN_FPS).round() as usize).max(1);
    let rate = fps / d as f64;
    // The reduced beat score and, per reduced frame, the envelope frame where its maximum is.
    let (obs_frames, coarse): (Vec<usize>, Vec<f64>) = local
        .chunks(d)
        .enumerate()
        .map(|(k, c)| {
            let (j, v) = c.iter().enumerate().fold(
                (0, f64::NEG_INFINITY),
                |(bj, bv), (j, v)| if *v > bv { (j, *v) } else { (bj, bv) },
            );
            (k * d + j, v)
        })
        .unzip();
    let n = coarse.len();
    if n < 2 {
        return vec![];
    }
    let observation = beat_log_odds(&coarse, rate, p.observation_lambda);

    // The periods: every integer number of reduced frames between the fastest and slowest tempo.
    let tau_min = ((60.0 * rate / tp.max_bpm).floor() as usize).max(2);
    let tau_max = ((60.0 * rate / tp.min_bpm).ceil() as usize).max(tau_min + 1);
    let taus: Vec<usize> = (tau_min..=tau_max).collect();
    let m = taus.len();
    // log P(next beat has period i | this beat has period j), normalised over i (madmom's transition model).
    let mut trans = vec![0.0f64; m * m];
    for j in 0..m {
        let row: Vec<f64> = (0..m)
            .map(|i| -p.transition_lambda * (taus[i] as f64 / taus[j] as f64 - 1.0).abs())
            .collect();
        let top = row.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let z = top + row.iter().map(|v| (v - top).exp()).sum::<f64>().ln();
        for i in 0..m {
            trans[j * m + i] = row[i] - z;
        }
    }
    // The same, transposed (trans_to[i * m + j] = from j to i), so the search over predecessors reads a row.
    let trans_to: Vec<f64> = (0..m * m).map(|x| trans[(x % m) * m + x / m]).collect();
    let region: Vec<usize> = taus
        .iter()
        .map(|t| ((*t as f64 / p.observation_lambda).ceil() as usize).clamp(1, *t))
        .collect();

    // The band of periods open at each reduced frame: within tempo_band of the tempogram's period.
    let band = |k: usize| -> (usize, usize) {
        let pc = tempo.period_at(k * d) / d as f64;
        let lo = (pc / p.tempo_band).ceil() as usize;
        let hi = (pc * p.tempo_band).floor() as usize;
        let a = taus.partition_point(|t| *t < lo).min(m - 1);
        let b = taus.partition_point(|t| *t <= hi).saturating_sub(1).max(a);
        (a, b)
    };

    let mut score: Vec<Vec<f64>> = taus.iter().map(|t| vec![f64::NEG_INFINITY; *t]).collect();
    let (a0, b0) = band(0);
    for s in &mut score[a0..=b0] {
        s.fill(0.0);
    }
    // back[offsets[k] + (i - open[k].0)] = the period index of the beat before a beat of period i starting at k.
    let mut open: Vec<(usize, usize)> = Vec::with_capacity(n);
    let mut offsets: Vec<usize> = Vec::with_capacity(n);
    let mut back: Vec<u16> = Vec::new();
    let mut ending = vec![f64::NEG_INFINITY; m];
    let mut starting = vec![f64::NEG_INFINITY; m];
    // pos[i] = k mod tau_i, kept by increments (a division per period and frame would cost more than the rest).
    let mut pos = vec![0usize; m];
    let mut prev = (a0, b0);
    for (k, o) in observation.iter().enumerate() {
        let (a, b) = band(k);
        // Periods that leave the band lose their paths; those that enter start without one.
        for (i, s) in score.iter_mut().enumerate() {
            if (prev.0..=prev.1).contains(&i) && !(a..=b).contains(&i) {
                s.fill(f64::NEG_INFINITY);
            }
        }
        prev = (a, b);
        for i in a..=b {
            ending[i] = score[i][pos[i]];
        }
        offsets.push(back.len());
        open.push((a, b));
        for i in a..=b {
            let row = &trans_to[i * m + a..=i * m + b];
            let (mut best, mut arg) = (f64::NEG_INFINITY, i);
            for (j, (e, t)) in ending[a..=b].iter().zip(row).enumerate() {
                let v = e + t;
                if v > best {
                    best = v;
                    arg = a + j;
                }
            }
            starting[i] = best;
            back.push(arg as u16);
        }
        for i in a..=b {
            let (tau, at) = (taus[i], pos[i]);
            let s = &mut score[i];
            s[at] = starting[i];
            // The beat region: positions 0..region of the beats that started at k, k - 1, ...
            for phi in 0..region[i] {
                let slot = if at >= phi { at - phi } else { at + tau - phi };
                s[slot] += o;
            }
        }
        for (p, tau) in pos.iter_mut().zip(&taus) {
            *p += 1;
            if *p == *tau {
                *p = 0;
            }
        }
    }

    // The best final state, then back through the beats.
    let (a, b) = prev;
    let mut best: Option<(f64, usize, usize)> = None;
    for (i, s) in score.iter().enumerate().take(b + 1).skip(a) {
        for (slot, v) in s.iter().enumerate() {
            if v.is_finite() && best.is_none_or(|(bv, _, _)| *v > bv) {
                best = Some((*v, i, slot));
            }
        }
    }
    let Some((_, mut i, slot)) = best else {
        return vec![];
    };
    let last = n - 1;
    // The last beat's start: `slot` frames into its period at the last frame. A signal shorter than that period
    // has no beat in it.
    let Some(mut start) = last.checked_sub((last + taus[i] - slot % taus[i]) % taus[i]) else {
        return vec![];
    };
    let mut starts = Vec::new();
    loop {
        starts.push((start, i));
        let (oa, ob) = open[start];
        if !(oa..=ob).contains(&i) {
            break;
        }
        let j = back[offsets[start] + i - oa] as usize;
        if start < taus[j] {
            break;
        }
        start -= taus[j];
        i = j;
    }
    starts.reverse();
    // Each beat at the strongest frame of its beat region (madmom's `correct`), in envelope frames.
    let mut beats: Vec<usize> = starts
        .iter()
        .map(|&(s, i)| {
            let end = (s + region[i]).min(n);
            let k = (s..end).fold(s, |bk, k| if coarse[k] > coarse[bk] { k } else { bk });
            obs_frames[k]
        })
        .collect();
    beats.dedup();
    beats
}

/// log(a (lambda - 1) / (1 - a)) per frame: how much more likely the frame's beat score is in a beat region than
/// outside one, a(t) being the score over its moving maximum (+-[`NORM_S`]) and a floor of a twentieth of the
/// song's largest score (so noise in near-silence stays near 0).
fn beat_log_odds(score: &[f64], rate: f64, lambda: f64) -> Vec<f64> {
    let n = score.len();
    let reach = (NORM_S * rate).round() as usize;
    let top = score.iter().cloned().fold(0.0, f64::max);
    let floor = 0.05 * top + 1e-12;
    let local_max = moving_max(score, reach);
    score
        .iter()
        .zip(&local_max)
        .map(|(v, mx)| {
            let a = (v / (mx + floor)).clamp(1e-3, 1.0 - 1e-3);
            (a * (lambda - 1.0) / (1.0 - a)).ln()
        })
        .take(n)
        .collect()
}

/// The maximum of `v` over [i - reach, i + reach] for every i (a monotone deque, O(n)).
fn moving_max(v: &[f64], reach: usize) -> Vec<f64> {
    let n = v.len();
    let mut out = vec![0.0; n];
    let mut q: std::collections::VecDeque<usize> = std::collections::VecDeque::new();
    let mut next = 0;
    for (i, o) in out.iter_mut().enumerate() {
        while next < n && next <= i + reach {
            while q.back().is_some_and(|&b| v[b] <= v[next]) {
                q.pop_back();
            }
            q.push_back(next);
            next += 1;
        }
        while q.front().is_some_and(|&f| f + reach < i) {
            q.pop_front();
        }
        *o = q.front().map_or(0.0, |&f| v[f]);
    }
    out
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

    fn clicks(times: &[usize], n: usize) -> Vec<f32> {
        let mut env = vec![0.0f32; n];
        for &k in times {
            if k < n {
                env[k] = 4.0;
            }
        }
        env
    }

    #[test]
    fn clicks_are_the_beats() {
        let n = 4000;
        let want: Vec<usize> = (150..n).step_by(100).collect();
        let mut beats = track(
            &clicks(&want, n),
            200.0,
            &curve(100.0, n),
            &BeatParams::default(),
            &TempoParams::default(),
        );
        // The tracker keeps time before the music too; the analysis drops those beats.
        beats.retain(|b| *b >= 145);
        assert_eq!(beats, want);
    }

    #[test]
    fn a_tempo_step_is_followed_at_once() {
        // 120 BPM, then 138 BPM (+15%) from frame 3000, while the tempogram still says 120 BPM throughout.
        let n = 6000;
        let mut want: Vec<usize> = (100..3000).step_by(100).collect();
        want.extend((3000..n).step_by(87));
        let beats = track(
            &clicks(&want, n),
            200.0,
            &curve(100.0, n),
            &BeatParams::default(),
            &TempoParams::default(),
        );
        let near = want
            .iter()
            .filter(|w| beats.iter().any(|b| b.abs_diff(**w) <= 3))
            .count();
        assert!(near + 2 >= want.len(), "{near} of {}: {beats:?}", want.len());
        assert!(beats.len() <= want.len() + 1, "{beats:?}");
    }

    #[test]
    fn a_new_phase_after_a_break_is_found() {
        // Clicks every 100 frames, a silence of 730 frames, then clicks every 100 frames on a new phase.
        let n = 5000;
        let mut want: Vec<usize> = (100..2000).step_by(100).collect();
        want.extend((2630..n).step_by(100));
        let beats = track(
            &clicks(&want, n),
            200.0,
            &curve(100.0, n),
            &BeatParams::default(),
            &TempoParams::default(),
        );
        for w in want.iter().filter(|w| **w >= 3000) {
            assert!(beats.iter().any(|b| b.abs_diff(*w) <= 2), "{w}: {beats:?}");
        }
    }

    #[test]
    fn silence_has_no_beats() {
        let n = 1000;
        assert!(
            track(
                &vec![0.0; n],
                200.0,
                &curve(100.0, n),
                &BeatParams::default(),
                &TempoParams::default()
            )
            .is_empty()
        );
        assert!(
            track(
                &[],
                200.0,
                &curve(100.0, 0),
                &BeatParams::default(),
                &TempoParams::default()
            )
            .is_empty()
        );
    }

    #[test]
    fn moving_max_is_the_window_maximum() {
        let v = [1.0, 3.0, 2.0, 0.0, 0.0, 5.0, 1.0];
        assert_eq!(moving_max(&v, 1), vec![3.0, 3.0, 3.0, 2.0, 5.0, 5.0, 5.0]);
    }
}
