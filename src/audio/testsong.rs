//! A synthetic song with exact ground truth, for tests, benchmarks and fuzzing seeds.
//!
//! It is defined in continuous time (every voice is a sum of decaying sinusoids, no sampled noise), so the same
//! song sampled at 44.1 kHz and at 96 kHz is the same music. Six stems: kick on every beat, snare on beats 2 and 4,
//! hi-hat on eighths, bass on every beat, a chord each bar with a soft attack, and a melody of eighths with rests.
//! Partials stay below 16 kHz, so any rate from 32 kHz up samples it without aliasing.

use std::f64::consts::TAU;

/// A rendered song.
#[derive(Debug, Clone, PartialEq)]
pub struct TestSong {
    /// Sample rate, Hz.
    pub rate: u32,
    /// The six stems (kick, snare, hi-hat, bass, chords, melody), each of the same length.
    pub stems: Vec<Vec<f32>>,
    /// Beat times, seconds.
    pub beats: Vec<f64>,
    /// Onset times (every note start, merged within 30 ms), seconds.
    pub onsets: Vec<f64>,
}

impl TestSong {
    /// The mono mix: the mean of the stems (what the analysis hears from a file holding the stems as channels).
    pub fn mono(&self) -> Vec<f32> {
        let n = self.stems.first().map_or(0, Vec::len);
        let k = self.stems.len().max(1) as f32;
        (0..n)
            .map(|i| self.stems.iter().map(|s| s[i]).sum::<f32>() / k)
            .collect()
    }
}

/// One sinusoidal partial of a note.
struct Partial {
    hz: f64,
    amp: f64,
}

/// Release of every note, seconds: a note that stopped dead would click, and a click is an onset.
const RELEASE: f64 = 0.02;

/// Adds a note: `partials` from `start` for `length` seconds (the last [`RELEASE`] of them fading out), with an
/// attack of `attack` s and exponential decay of time constant `decay` s.
fn add_note(out: &mut [f32], rate: f64, start: f64, length: f64, attack: f64, decay: f64, partials: &[Partial]) {
    // Notes that would outlast the song end (with their release) at its end.
    let length = length.min((out.len() as f64 - 1.0) / rate - start);
    let first = (start * rate).ceil().max(0.0) as usize;
    let last = (((start + length) * rate).floor() as usize).min(out.len());
    for (i, o) in out.iter_mut().enumerate().take(last).skip(first) {
        let t = i as f64 / rate - start;
        let release = ((length - t) / RELEASE).min(1.0);
        let env = (t / attack).min(1.0) * (-t / decay).exp() * release;
        let v: f64 = partials.iter().map(|p| p.amp * (TAU * p.hz * t).sin()).sum();
        *o += (env * v) as f32;
    }
}

/// A song of `seconds` at `rate` Hz whose tempo goes linearly from `bpm_start` to `bpm_end`, with 0.5 s of
/// silence before the first beat and the last notes fading out before the end.
pub fn song(rate: u32, seconds: f64, bpm_start: f64, bpm_end: f64) -> TestSong {
    let r = rate as f64;
    let n = (seconds * r).round() as usize;
    let mut stems = vec![vec![0.0f32; n]; 6];
    // Beat times: the tempo ramps linearly in time.
    let mut beats = Vec::new();
    let mut t = 0.5;
    while t < seconds - 2.0 {
        beats.push(t);
        let bpm = bpm_start + (bpm_end - bpm_start) * (t / seconds);
        t += 60.0 / bpm;
    }
    let mut onsets = Vec::new();
    // Fixed inharmonic partials stand in for noise (deterministic, rate-independent).
    let metal: Vec<Partial> = (0..12)
        .map(|k| Partial {
            hz: 6000.0 + 731.0 * k as f64 + 97.0 * ((k * k) % 7) as f64,
            amp: 0.02,
        })
        .collect();
    let snare: Vec<Partial> = [185.0, 330.0, 1220.0, 1870.0, 2650.0, 3710.0, 4430.0]
        .iter()
        .map(|hz| Partial { hz: *hz, amp: 0.08 })
        .collect();
    let roots = [110.0, 87.31, 130.81, 98.0]; // A2, F2, C3, G2
    let melody = [440.0, 523.25, 587.33, 659.25, 587.33, 523.25, 493.88, 440.0];
    for (k, &b) in beats.iter().enumerate() {
        let period = beats.get(k + 1).map_or(60.0 / bpm_end, |n| n - b);
        let bar = k / 4;
        onsets.push(b);
        add_note(
            &mut stems[0],
            r,
            b,
            0.3,
            0.002,
            0.07,
            &[
                Partial { hz: 55.0, amp: 0.6 },
                Partial { hz: 110.0, amp: 0.3 },
                Partial { hz: 2500.0, amp: 0.05 },
            ],
        );
        if k % 2 == 1 {
            add_note(&mut stems[1], r, b, 0.25, 0.001, 0.05, &snare);
        }
        for half in [0.0, 0.5] {
            let at = b + half * period;
            add_note(&mut stems[2], r, at, 0.08, 0.001, 0.02, &metal);
            if half > 0.0 {
                onsets.push(at);
            }
        }
        let root = roots[bar % roots.len()];
        add_note(
            &mut stems[3],
            r,
            b,
            period * 0.9,
            0.005,
            0.4,
            &[
                Partial { hz: root, amp: 0.3 },
                Partial {
                    hz: 2.0 * root,
                    amp: 0.15,
                },
                Partial {
                    hz: 3.0 * root,
                    amp: 0.07,
                },
            ],
        );
        if k % 4 == 0 {
            let chord: Vec<Partial> = [2.0, 2.52, 3.0]
                .iter()
                .flat_map(|m| {
                    [1.0, 2.0].map(|h| Partial {
                        hz: root * 2.0 * m * h,
                        amp: 0.05 / h,
                    })
                })
                .collect();
            add_note(&mut stems[4], r, b, 4.0 * period, 0.02, 1.5, &chord);
        }
        for half in [0.0, 0.5] {
            // A rest every third eighth.
            if (2 * k + (half > 0.0) as usize) % 3 == 2 {
                continue;
            }
            let hz = melody[(2 * k + (half > 0.0) as usize) % melody.len()];
            add_note(
                &mut stems[5],
                r,
                b + half * period,
                0.45 * period,
                0.01,
                0.3,
                &[
                    Partial { hz, amp: 0.2 },
                    Partial {
                        hz: 2.0 * hz,
                        amp: 0.05,
                    },
                ],
            );
        }
    }
    onsets.sort_by(f64::total_cmp);
    let mut merged: Vec<f64> = Vec::new();
    for o in onsets {
        if merged.last().is_none_or(|l| o - l > 0.03) {
            merged.push(o);
        }
    }
    TestSong {
        rate,
        stems,
        beats,
        onsets: merged,
    }
}
