//! A tempo sweep to evaluate music sync on: beat grids at 70-180 BPM, steady, ramped and with tempo steps, each
//! varied by a seed (tempo offsets and a few milliseconds of human timing), so a test can use grids the code was
//! not tuned on. The grids are exact (beats as played); the analyser's own accuracy is measured in `docs/audio.md`.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::grid::{Loudness, Rhythm};
use crate::audio::Onset;

/// One song of the sweep: its name and its rhythm (beats, a flat loudness, an onset on every beat).
#[derive(Debug, Clone)]
pub struct SweepSong {
    /// What it is, e.g. `steady 131` or `ramp 72-108` or `steps 95/109/95`.
    pub name: String,
    /// The rhythm.
    pub rhythm: Rhythm,
}

/// Beats from a tempo curve `bpm(t)`, from 0.5 s to `seconds`, each moved by up to `jitter` seconds.
fn beats(seconds: f64, bpm: impl Fn(f64) -> f64, jitter: f64, rng: &mut ChaCha8Rng) -> Vec<f64> {
    let mut out = Vec::new();
    let mut t = 0.5;
    while t < seconds {
        out.push(t + jitter * (2.0 * rng.random::<f64>() - 1.0));
        t += 60.0 / bpm(t);
    }
    out
}

fn song(name: String, beats: Vec<f64>, seconds: f64) -> SweepSong {
    let onsets = beats.iter().map(|&time| Onset { time, strength: 1.0 }).collect();
    SweepSong {
        name,
        rhythm: Rhythm {
            beats,
            downbeats: Vec::new(),
            markers: Vec::new(),
            onsets,
            loudness: Loudness {
                rate: 10.0,
                values: vec![0.3; (seconds * 10.0) as usize + 1],
            },
            duration: seconds,
        },
    }
}

/// The sweep for `seed`, songs `seconds` long: steady at about 70, 100, 130, 160 and 180 BPM, ramps from about 70
/// to 110 and 110 to 180, and tempo steps of +15% and -15% (about 90 -> 104 -> 90 and 150 -> 128 -> 150, the
/// tempo changing at a third and two thirds of the song). Every tempo is offset by up to 4 BPM and every beat
/// moved by up to 5 ms, both by the seed.
pub fn tempo_sweep(seed: u64, seconds: f64) -> Vec<SweepSong> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let off = |rng: &mut ChaCha8Rng| 8.0 * rng.random::<f64>() - 4.0;
    let jitter = 0.005;
    let mut out = Vec::new();
    for base in [70.0, 100.0, 130.0, 160.0, 180.0] {
        let bpm = base + off(&mut rng);
        let b = beats(seconds, |_| bpm, jitter, &mut rng);
        out.push(song(format!("steady {bpm:.0}"), b, seconds));
    }
    for (lo, hi) in [(70.0, 110.0), (110.0, 180.0)] {
        let (a, z) = (lo + off(&mut rng), hi + off(&mut rng));
        let b = beats(seconds, |t| a + (z - a) * t / seconds, jitter, &mut rng);
        out.push(song(format!("ramp {a:.0}-{z:.0}"), b, seconds));
    }
    for (base, factor) in [(90.0, 1.15), (150.0, 0.85)] {
        let a = base + off(&mut rng);
        let stepped = a * factor;
        let tempo = |t: f64| {
            if (seconds / 3.0..2.0 * seconds / 3.0).contains(&t) {
                stepped
            } else {
                a
            }
        };
        let b = beats(seconds, tempo, jitter, &mut rng);
        out.push(song(format!("steps {a:.0}/{stepped:.0}/{a:.0}"), b, seconds));
    }
    out
}
