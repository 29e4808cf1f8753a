//! Makes the project's bundled music, `assets/music/falling_light.ogg`: "Falling Light", 16 bars at 112 BPM in
//! A minor (34.3 s of music and a 1.2 s tail), drums, bass, a pad and a melody, synthesized here from sines and a
//! seeded noise generator, so the same program always makes the same song (no sampled or third-party audio).
//!
//! ```sh
//! cargo run --release --example make_music            # writes assets/music/falling_light.ogg (needs oggenc)
//! cargo run --release --example make_music -- out.wav # the 16-bit stereo WAV only
//! ```
//!
//! The Ogg Vorbis file is encoded by `oggenc -q 3` (Debian's vorbis-tools): small (about half a megabyte) and
//! decoded by symphonia. Sections: bars 0-3 intro (pad, hats, bass), 4-11 full (kick, snare, melody), 12-15 outro
//! (the melody's answer, drums thinning out), then the last chord rings.

use std::f64::consts::TAU;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Output sample rate, Hz.
const RATE: u32 = 44_100;
/// Tempo, beats per minute: steady, so the beats are easy to hear and to find.
const BPM: f64 = 112.0;
/// Bars of 4 beats.
const BARS: usize = 16;
/// Seconds after the last bar for the final chord to ring out.
const TAIL: f64 = 1.2;

/// Seeded white noise (xorshift64*): the same values on every machine.
struct Noise(u64);

impl Noise {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let x = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
        (x >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

/// A stereo mix being built.
struct Mix {
    left: Vec<f64>,
    right: Vec<f64>,
}

impl Mix {
    fn new(seconds: f64) -> Self {
        let n = (seconds * RATE as f64).round() as usize;
        Self {
            left: vec![0.0; n],
            right: vec![0.0; n],
        }
    }

    /// Adds `voice(t)` for `length` seconds from `start`, panned (-1 left .. 1 right) at equal power. A 10 ms fade
    /// at the end keeps notes from clicking.
    fn add(&mut self, start: f64, length: f64, pan: f64, mut voice: impl FnMut(f64) -> f64) {
        let r = RATE as f64;
        let first = (start * r).round() as usize;
        let count = (length * r).round() as usize;
        let angle = (pan.clamp(-1.0, 1.0) + 1.0) * std::f64::consts::FRAC_PI_4;
        let (gl, gr) = (angle.cos(), angle.sin());
        for i in 0..count {
            let Some(idx) = first.checked_add(i).filter(|&j| j < self.left.len()) else {
                break;
            };
            let t = i as f64 / r;
            let fade = ((length - t) / 0.01).min(1.0);
            let v = voice(t) * fade;
            self.left[idx] += v * gl;
            self.right[idx] += v * gr;
        }
    }
}

/// Frequency of a MIDI note number.
fn hz(note: i32) -> f64 {
    440.0 * 2f64.powf((note - 69) as f64 / 12.0)
}

fn main() {
    let beat = 60.0 / BPM;
    let bar = 4.0 * beat;
    let seconds = BARS as f64 * bar + TAIL;
    let mut mix = Mix::new(seconds);
    let mut noise = Noise(0x1eaf_5019);
    // A minor: Am, F, C, G (roots as MIDI notes, then the chord's other notes above the root).
    let chords: [(i32, [i32; 3]); 4] = [(57, [0, 3, 7]), (53, [0, 4, 7]), (48, [0, 4, 7]), (55, [0, 4, 7])];
    // Melody, one bar per row: (beat in the bar, length in beats, MIDI note); A minor pentatonic and chord tones.
    let phrase: [&[(f64, f64, i32)]; 4] = [
        &[
            (0.0, 1.0, 76),
            (1.0, 0.5, 74),
            (1.5, 0.5, 72),
            (2.0, 1.5, 69),
            (3.5, 0.5, 72),
        ],
        &[(0.0, 1.5, 72), (1.5, 0.5, 69), (2.0, 1.0, 65), (3.0, 1.0, 69)],
        &[
            (0.0, 0.5, 67),
            (0.5, 0.5, 69),
            (1.0, 1.0, 72),
            (2.0, 0.5, 76),
            (2.5, 0.5, 74),
            (3.0, 1.0, 72),
        ],
        &[(0.0, 1.5, 74), (1.5, 0.5, 71), (2.0, 2.0, 67)],
    ];
    let answer: [&[(f64, f64, i32)]; 4] = [
        &[(0.0, 1.5, 69), (1.5, 0.5, 72), (2.0, 1.0, 76), (3.0, 1.0, 79)],
        &[(0.0, 2.0, 77), (2.0, 1.0, 76), (3.0, 1.0, 72)],
        &[(0.0, 1.0, 76), (1.0, 1.0, 72), (2.0, 1.0, 67), (3.0, 1.0, 72)],
        &[(0.0, 1.0, 71), (1.0, 1.0, 74), (2.0, 2.0, 76)],
    ];
    for b in 0..BARS {
        let t0 = b as f64 * bar;
        let (root, shape) = chords[b % 4];
        let full = (4..12).contains(&b);
        let outro = b >= 12;
        // Pad: the chord an octave up, detuned sine pairs with a slow swell, a bar long (the last one rings on).
        let length = if b == BARS - 1 { bar + TAIL } else { bar };
        for (i, step) in shape.iter().enumerate() {
            let f = hz(root + 12 + step);
            let pan = [-0.5, 0.0, 0.5][i];
            mix.add(t0, length, pan, |t| {
                let env = (t / 0.4).min(1.0) * (-t / 3.0).exp();
                0.045
                    * env
                    * ((TAU * f * 0.998 * t).sin() + (TAU * f * 1.002 * t).sin() + 0.3 * (TAU * 2.0 * f * t).sin())
            });
        }
        for q in 0..4 {
            let tb = t0 + q as f64 * beat;
            let last_bar = b == BARS - 1;
            // Kick on every beat (full and outro; only beat 1 in the last bar), a falling sine with a click.
            if (full || outro) && (!last_bar || q == 0) || (b == 3 && q == 3) {
                mix.add(tb, 0.35, 0.0, |t| {
                    let phase = TAU * (45.0 * t + 75.0 * 0.035 * (1.0 - (-t / 0.035).exp()));
                    0.55 * (-t / 0.16).exp() * phase.sin()
                });
            }
            // Snare on 2 and 4: a tone and seeded noise.
            if (full || (outro && !last_bar)) && q % 2 == 1 {
                let burst: Vec<f64> = (0..(0.2 * RATE as f64) as usize).map(|_| noise.next()).collect();
                mix.add(tb, 0.2, 0.1, |t| {
                    let n = burst[((t * RATE as f64) as usize).min(burst.len() - 1)];
                    0.18 * (-t / 0.06).exp() * n + 0.15 * (-t / 0.04).exp() * (TAU * 190.0 * t).sin()
                });
            }
            // Hi-hat on eighths, offbeats louder: high-passed noise (a first difference), very short.
            if !last_bar {
                for half in 0..2 {
                    let burst: Vec<f64> = (0..(0.06 * RATE as f64) as usize + 1).map(|_| noise.next()).collect();
                    let amp = if half == 1 { 0.11 } else { 0.06 };
                    mix.add(tb + half as f64 * beat / 2.0, 0.06, -0.35, |t| {
                        let i = ((t * RATE as f64) as usize).min(burst.len() - 2);
                        amp * (-t / 0.015).exp() * (burst[i + 1] - burst[i])
                    });
                }
            }
            // Bass: the root on eighths (root, root, octave, root), a few harmonics of a saw.
            if !last_bar || q == 0 {
                for half in 0..2 {
                    let note = if q == 2 && half == 1 { root - 12 } else { root - 24 };
                    let f = hz(note);
                    let len = if last_bar { 2.0 * bar } else { beat / 2.0 * 0.9 };
                    mix.add(tb + half as f64 * beat / 2.0, len, 0.0, |t| {
                        let env = (t / 0.005).min(1.0) * (-t / 0.5).exp();
                        let saw: f64 = (1..6).map(|k| (TAU * k as f64 * f * t).sin() / k as f64).sum();
                        0.16 * env * saw
                    });
                    if last_bar {
                        break;
                    }
                }
            }
        }
        // Melody in the full section (the phrase twice) and the outro (its answer), with a quieter echo a
        // dotted eighth later on the other side.
        let notes = if full {
            phrase[(b - 4) % 4]
        } else if outro {
            answer[b - 12]
        } else {
            &[]
        };
        for &(at, len, note) in notes {
            let f = hz(note);
            for (delay, gain, pan) in [(0.0, 1.0, 0.3), (0.75 * beat, 0.35, -0.6)] {
                mix.add(t0 + at * beat + delay, len * beat + 0.3, pan, |t| {
                    let env = (t / 0.008).min(1.0) * (-t / 0.45).exp();
                    // Odd harmonics falling off fast: a soft, flute-like square.
                    let tone = (TAU * f * t).sin() + (TAU * 3.0 * f * t).sin() / 9.0 + (TAU * 5.0 * f * t).sin() / 25.0;
                    0.16 * gain * env * tone
                });
            }
        }
    }
    // Master: a gentle tanh limiter, then 16-bit.
    let to_i16 = |x: f64| ((x * 1.2).tanh() * 0.9 * i16::MAX as f64).round() as i16;
    let args: Vec<String> = std::env::args().skip(1).collect();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let wav = match args.first() {
        Some(p) => PathBuf::from(p),
        None => std::env::temp_dir().join(format!("falling_light_{}.wav", std::process::id())),
    };
    let spec = hound::WavSpec {
        channels: 2,
        sample_rate: RATE,
        bits_per_sample: 16,
        sample_format: hound::SampleFormat::Int,
    };
    let mut w = hound::WavWriter::create(&wav, spec).unwrap_or_else(|e| panic!("{}: {e}", wav.display()));
    for (l, r) in mix.left.iter().zip(&mix.right) {
        w.write_sample(to_i16(*l))
            .and_then(|()| w.write_sample(to_i16(*r)))
            .expect("write WAV");
    }
    w.finalize().expect("finish WAV");
    if !args.is_empty() {
        println!("wrote {} ({seconds:.2} s)", wav.display());
        return;
    }
    let ogg = root.join("assets/music/falling_light.ogg");
    std::fs::create_dir_all(ogg.parent().expect("assets/music")).expect("create assets/music");
    let status = Command::new("oggenc")
        .args([
            "-Q",
            "-q",
            "3",
            "--serial",
            "112",
            "-t",
            "Falling Light",
            "-a",
            "leafsong",
            "-o",
        ])
        .arg(&ogg)
        .arg(&wav)
        .status();
    let _ = std::fs::remove_file(&wav);
    match status {
        Ok(s) if s.success() => {
            let size = std::fs::metadata(&ogg).map(|m| m.len()).unwrap_or(0);
            println!("wrote {} ({seconds:.2} s, {} kB)", ogg.display(), size / 1000);
        }
        Ok(s) => panic!("oggenc failed: {s}"),
        Err(e) => panic!("oggenc not found ({e}): apt-get install vorbis-tools"),
    }
}
