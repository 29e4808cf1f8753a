//! The beats' phase: on the beat or on the off-beat, chosen by where the bass falls.
//!
//! The trackers follow SuperFlux's envelope, a sum over 141 quarter-tone bands of which all but about a dozen lie
//! above 250 Hz: a hi-hat, a guitar chop or a country "chick" on every off-beat outweighs the kick and bass on the
//! beat, and at the right tempo the path then sits on the off-beats. By the usual convention the beat is where the
//! kick and the bass notes fall: Goto ("An audio-based real-time beat tracking system for music with or without
//! drum-sounds", JNMR 30(2), 2001) chooses among beat hypotheses by the drum pattern (the bass drum on the beats,
//! the snare on the back beats), and Klapuri, Eronen & Astola ("Analysis of the meter of acoustic musical
//! signals", IEEE TASLP 2006) measure accents register by register rather than summed over the spectrum.
//!
//! For every beat interval [b(k), b(k+1)) with midpoint m(k), let B(t) be the largest bass-band flux (30-250 Hz,
//! [`super::features::BASS_HZ`]) within 30 ms of t (as the downbeats' low-band accent). The cue is the contrast
//! c(k) = (B(m) - B(b)) / (B(m) + B(b) + mean over the song of (B(m) + B(b))): in -1..1, unitless, large only where
//! the bass clearly falls on one phase and not the other (the ratio's floor, the song's own level, keeps noise in a
//! quiet passage from reading as a contrast). A two-state hidden Markov model (Rabiner, "A tutorial on hidden
//! Markov models", Proc. IEEE 1989) over the intervals, states "as tracked" and "shifted half a beat", scores
//! -c(k) and +c(k) (the log-odds of the two) and pays `switch_cost` for a change of state; its Viterbi path is the
//! phase of every beat. The tracker's timing and tempo are kept, and only a run of beats whose contrast sums to
//! about twice the cost moves a stretch, so an even bass (on both phases) or none (pads, strings) leaves the beats
//! as they were.

/// Half the width of the window in which the bass flux is read around a beat or a midpoint, seconds (the
/// downbeats' low-band accent uses the same).
const NEAR_S: f64 = 0.03;

/// Fewer beats than this are left as they are: too few for the evidence to outweigh a switch.
const MIN_BEATS: usize = 8;

/// The beats `beats` (seconds, ascending), each moved to its interval's midpoint where the bass says the tracker
/// sits on the off-beats. `bass` is the bass-band flux at `fps` frames per second.
pub(crate) fn choose(beats: &[f64], bass: &[f32], fps: f64, switch_cost: f64) -> Vec<f64> {
    let n = beats.len();
    if n < MIN_BEATS || bass.is_empty() || !fps.is_finite() || fps <= 0.0 {
        return beats.to_vec();
    }
    let near = |t: f64| -> f64 {
        let a = ((t - NEAR_S) * fps).floor().max(0.0) as usize;
        let b = (((t + NEAR_S) * fps).ceil().max(0.0) as usize + 1).min(bass.len());
        bass.get(a..b.max(a))
            .unwrap_or(&[])
            .iter()
            .fold(0.0f64, |m, v| m.max(*v as f64))
    };
    let mids: Vec<f64> = beats.windows(2).map(|w| 0.5 * (w[0] + w[1])).collect();
    let pairs: Vec<(f64, f64)> = beats.iter().zip(&mids).map(|(b, m)| (near(*b), near(*m))).collect();
    let level = pairs.iter().map(|(b, m)| b + m).sum::<f64>() / pairs.len() as f64;
    if !level.is_finite() || level <= 0.0 {
        return beats.to_vec();
    }
    let cue: Vec<f64> = pairs.iter().map(|(b, m)| (m - b) / (m + b + level)).collect();

    // Viterbi over (as tracked, shifted): back[k][s] = the state at interval k - 1 on the best path to s at k.
    let mut score = [0.0f64; 2];
    let mut back: Vec<[u8; 2]> = Vec::with_capacity(cue.len());
    for e in &cue {
        let mut next = [0.0; 2];
        let mut from = [0u8; 2];
        for s in 0..2 {
            let (stay, switch) = (score[s], score[1 - s] - switch_cost);
            (next[s], from[s]) = if stay >= switch {
                (stay, s as u8)
            } else {
                (switch, 1 - s as u8)
            };
            next[s] += if s == 1 { *e } else { -*e };
        }
        score = next;
        back.push(from);
    }
    let mut state = vec![0u8; cue.len()];
    let mut s = if score[1] > score[0] { 1 } else { 0 };
    for k in (0..cue.len()).rev() {
        state[k] = s;
        s = back[k][s as usize];
    }

    let mut out: Vec<f64> = beats
        .iter()
        .zip(&mids)
        .zip(&state)
        .map(|((b, m), s)| if *s == 1 { *m } else { *b })
        .collect();
    // The last beat has no interval after it: shifted with the one before, by half that interval.
    let last = beats[n - 1];
    out.push(if state[n - 2] == 1 {
        last + 0.5 * (last - beats[n - 2])
    } else {
        last
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A bass flux with a hit of `v` at each of `times` (seconds), at 200 fps.
    fn flux(times: &[f64], v: f32, n: usize) -> Vec<f32> {
        let mut f = vec![0.0f32; n];
        for t in times {
            let k = (t * 200.0).round() as usize;
            if k < n {
                f[k] = v;
            }
        }
        f
    }

    #[test]
    fn beats_on_the_bass_stay() {
        let beats: Vec<f64> = (0..40).map(|k| 1.0 + 0.5 * k as f64).collect();
        let bass = flux(&beats, 3.0, 5000);
        assert_eq!(choose(&beats, &bass, 200.0, 6.0), beats);
    }

    #[test]
    fn beats_between_the_bass_notes_move_onto_them() {
        // The tracker on the off-beats (0.25 s after each bass note) for all but the first ten beats.
        let notes: Vec<f64> = (0..40).map(|k| 1.0 + 0.5 * k as f64).collect();
        let beats: Vec<f64> = notes
            .iter()
            .enumerate()
            .map(|(k, t)| if k < 10 { *t } else { t + 0.25 })
            .collect();
        let bass = flux(&notes, 3.0, 5000);
        let out = choose(&beats, &bass, 200.0, 6.0);
        assert_eq!(out.len(), beats.len());
        // The beats after the switch (and its transition beat) are on the notes again; the last moves to where the
        // next note would be.
        for (k, t) in out.iter().enumerate().take(beats.len() - 1).skip(11) {
            assert!(notes.iter().any(|n| (n - t).abs() < 0.01), "beat {k} at {t}");
        }
        assert_eq!(out[..9], beats[..9]);
        assert!((out[39] - 21.0).abs() < 1e-9, "{}", out[39]);
    }

    #[test]
    fn an_even_or_missing_bass_changes_nothing() {
        let beats: Vec<f64> = (0..40).map(|k| 1.0 + 0.5 * k as f64).collect();
        let eighths: Vec<f64> = (0..80).map(|k| 1.0 + 0.25 * k as f64).collect();
        assert_eq!(choose(&beats, &flux(&eighths, 2.0, 5000), 200.0, 6.0), beats);
        assert_eq!(choose(&beats, &vec![0.0; 5000], 200.0, 6.0), beats);
        assert_eq!(choose(&beats[..5], &vec![1.0; 5000], 200.0, 6.0), beats[..5].to_vec());
        assert!(choose(&[], &[], 200.0, 6.0).is_empty());
    }
}
