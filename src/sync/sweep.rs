//! A tempo sweep to evaluate music sync on: beat grids at 70-180 BPM, steady, ramped and with tempo steps, each
//! varied by a seed (tempo offsets and a few milliseconds of human timing), so a test can use grids the code was
//! not tuned on. The grids are exact (beats as played); the analyser's own accuracy is measured in `docs/audio.md`.
//! [`audio_sweep`] renders the same tempos as music and analyses it, so sync can also run on the beats the
//! analyser hears and be scored on the beats as played.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::audio::testsong::{self, Meter, Section, SongPlan, Texture};
use crate::audio::{AnalysisParams, AudioError, Onset};
use crate::rhythm::grid::{Loudness, Rhythm};

/// The tempo of a sweep song over time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TempoShape {
    /// One tempo, BPM.
    Steady(f64),
    /// Linear in time from the first to the second, BPM.
    Ramp(f64, f64),
    /// The first tempo, the second over the middle third, then the first again, BPM.
    Steps(f64, f64),
}

/// One song of the sweep: its name and its rhythm (beats, a flat loudness, an onset on every beat).
#[derive(Debug, Clone)]
pub struct SweepSong {
    /// What it is, e.g. `steady 131` or `ramp 72-108` or `steps 95/109/95`.
    pub name: String,
    /// Its tempo.
    pub shape: TempoShape,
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

fn song(name: String, shape: TempoShape, beats: Vec<f64>, seconds: f64) -> SweepSong {
    let onsets = beats.iter().map(|&time| Onset { time, strength: 1.0 }).collect();
    SweepSong {
        name,
        shape,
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
        out.push(song(format!("steady {bpm:.0}"), TempoShape::Steady(bpm), b, seconds));
    }
    for (lo, hi) in [(70.0, 110.0), (110.0, 180.0)] {
        let (a, z) = (lo + off(&mut rng), hi + off(&mut rng));
        let b = beats(seconds, |t| a + (z - a) * t / seconds, jitter, &mut rng);
        out.push(song(format!("ramp {a:.0}-{z:.0}"), TempoShape::Ramp(a, z), b, seconds));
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
        out.push(song(
            format!("steps {a:.0}/{stepped:.0}/{a:.0}"),
            TempoShape::Steps(a, stepped),
            b,
            seconds,
        ));
    }
    out
}

/// A sweep song as music: the rhythm the analyser hears in it, and the beats as played.
#[derive(Debug, Clone)]
pub struct AudioSweepSong {
    /// The sweep song's name.
    pub name: String,
    /// What the analyser found (beats, onsets, loudness, downbeats).
    pub rhythm: Rhythm,
    /// The beats as played, seconds: what sync is scored on.
    pub played: Vec<f64>,
}

/// The songs of [`tempo_sweep`] for `seed` rendered as generated music (`audio::testsong`: 4/4 with drums, bass,
/// chords and melody, accented downbeats, a little noise; 0.5 s of silence first) at `rate` Hz and analysed with
/// the default analysis. The tempos are the sweep's; the beats are the generator's own (its timing, not the
/// sweep's jitter).
pub fn audio_sweep(seed: u64, seconds: f64, rate: u32) -> Result<Vec<AudioSweepSong>, AudioError> {
    // Music to about 2.5 s before the end: 0.5 s of lead-in and 2 s for the last notes to ring.
    let playing = (seconds - 2.5).max(1.0);
    let bars = |bpm: f64, secs: f64| ((secs * bpm / 240.0).floor() as usize).max(1);
    let section = |bars, bpm_start, bpm_end| Section {
        bars,
        bpm_start,
        bpm_end,
        rubato: 0.0,
        meter: Meter::FourFour,
        texture: Texture::Full,
        break_after: 0.0,
    };
    tempo_sweep(seed, seconds)
        .into_iter()
        .enumerate()
        .map(|(i, s)| {
            let sections = match s.shape {
                TempoShape::Steady(bpm) => vec![section(bars(bpm, playing), bpm, bpm)],
                TempoShape::Ramp(a, z) => vec![section(bars(0.5 * (a + z), playing), a, z)],
                TempoShape::Steps(a, b) => vec![
                    section(bars(a, playing / 3.0), a, a),
                    section(bars(b, playing / 3.0), b, b),
                    section(bars(a, playing / 3.0), a, a),
                ],
            };
            let plan = SongPlan {
                sections,
                accented: true,
                anticipated: false,
                soft: false,
                seed: seed.wrapping_mul(31).wrapping_add(i as u64),
                noise: 0.005,
            };
            let music = testsong::render(&plan, rate);
            let analysis = crate::audio::analyze_samples(&music.mono, music.rate, &AnalysisParams::default())?;
            Ok(AudioSweepSong {
                name: s.name,
                rhythm: Rhythm::from_analysis(&analysis),
                played: music.beats,
            })
        })
        .collect()
}
