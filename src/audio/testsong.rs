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

/// Adds a note with vibrato: as [`add_note`], every partial's frequency times 1 + `depth` sin(2 pi `vibrato_hz` t)
/// (the phase is that frequency's integral, so the partials stay continuous).
#[allow(clippy::too_many_arguments)]
fn add_vibrato_note(
    out: &mut [f32],
    rate: f64,
    start: f64,
    length: f64,
    attack: f64,
    decay: f64,
    partials: &[Partial],
    vibrato_hz: f64,
    depth: f64,
) {
    let length = length.min((out.len() as f64 - 1.0) / rate - start);
    let first = (start * rate).ceil().max(0.0) as usize;
    let last = (((start + length) * rate).floor() as usize).min(out.len());
    for (i, o) in out.iter_mut().enumerate().take(last).skip(first) {
        let t = i as f64 / rate - start;
        let release = ((length - t) / RELEASE).min(1.0);
        let env = (t / attack).min(1.0) * (-t / decay).exp() * release;
        // The integral of depth sin(2 pi fv t) over [0, t], in cycles per hertz of the partial.
        let wobble = depth * (1.0 - (TAU * vibrato_hz * t).cos()) / (TAU * vibrato_hz);
        let v: f64 = partials.iter().map(|p| p.amp * (TAU * p.hz * (t + wobble)).sin()).sum();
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

/// A bar's metre in the generated songs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Meter {
    /// Three quarter-note beats a bar, each split in two eighths.
    ThreeFour,
    /// Four quarter-note beats a bar, each split in two eighths.
    FourFour,
    /// Two dotted-quarter beats a bar, each split in three eighths (the beat is the dotted quarter).
    SixEight,
}

impl Meter {
    /// Beats per bar (6/8: 2, the dotted quarters).
    pub fn beats_per_bar(self) -> usize {
        match self {
            Meter::ThreeFour => 3,
            Meter::FourFour => 4,
            Meter::SixEight => 2,
        }
    }

    /// Subdivisions of one beat (6/8: 3 eighths).
    pub fn subdivisions(self) -> usize {
        match self {
            Meter::SixEight => 3,
            _ => 2,
        }
    }
}

/// Which instruments play in a section.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Texture {
    /// Kick, snare (where downbeats are accented), hi-hat on every subdivision, bass, pad and melody.
    Full,
    /// The drums drop out: bass, pad and melody.
    NoDrums,
    /// Only the pad, re-bowed softly on every beat (a 60 ms attack), its chord changing each bar.
    PadsOnly,
}

/// One section of a [`SongPlan`].
#[derive(Debug, Clone, PartialEq)]
pub struct Section {
    /// Bars in the section.
    pub bars: usize,
    /// Tempo at the section's first beat, BPM (of the beat: the dotted quarter in 6/8).
    pub bpm_start: f64,
    /// Tempo at its end (linear in time between): equal to `bpm_start` for a steady section. A step is a section
    /// whose start differs from the previous one's end.
    pub bpm_end: f64,
    /// Rubato: the tempo is also multiplied by 1 + `rubato` sin(2 pi t / 7 s) (0 for none).
    pub rubato: f64,
    /// Its metre.
    pub meter: Meter,
    /// Its instruments.
    pub texture: Texture,
    /// Seconds of silence after the section (a break): the next section starts afresh after it, on a new phase.
    pub break_after: f64,
}

/// A generated song: sections of given tempo, metre and texture, rendered with [`render`].
#[derive(Debug, Clone, PartialEq)]
pub struct SongPlan {
    /// The sections, in order.
    pub sections: Vec<Section>,
    /// Accented downbeats (a louder kick on beat 1, snare on the back beats). Without, every beat has the same
    /// percussion and only the harmony (bass root and chord, which change every bar) marks the downbeat.
    pub accented: bool,
    /// The pad anticipates each bar's chord by half a beat (struck on the "and" of the bar's last beat, as pop
    /// piano often is), so the chord change comes before the downbeat; the bass still changes on it.
    pub anticipated: bool,
    /// Seed of the chord progression, the melody and the timing jitter.
    pub seed: u64,
    /// Amplitude of the seeded background noise (0 for none; 0.01 is about -40 dB against the mix).
    pub noise: f64,
    /// Soft voices (the onsets of issue 16's "hard songs"): the melody is bowed strings (80-200 ms attacks,
    /// vibrato, legato, each note still sounding when the next starts) or flute (40-100 ms attacks, vibrato), one
    /// or two notes a beat with +-15 ms of timing jitter; the pad swells in over 150-300 ms (pads-only sections
    /// re-bow it over 120-250 ms); without drums the bass is bowed too (30-60 ms). Off: the voices above.
    pub soft: bool,
}

/// What [`render`] made: the mono mix and its exact ground truth.
#[derive(Debug, Clone, PartialEq)]
pub struct GeneratedSong {
    /// Sample rate, Hz.
    pub rate: u32,
    /// The mix, peak 0.9.
    pub mono: Vec<f32>,
    /// Beat times, seconds (none in breaks).
    pub beats: Vec<f64>,
    /// The first beat of every bar, seconds.
    pub downbeats: Vec<f64>,
    /// Every note start (merged within 30 ms), seconds.
    pub onsets: Vec<f64>,
    /// The breaks, (start, end) in seconds.
    pub breaks: Vec<(f64, f64)>,
    /// Where each section of the plan starts (its first downbeat), seconds.
    pub section_starts: Vec<f64>,
}

/// splitmix64: a tiny seeded generator, so the songs are the same on every machine.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n.max(1) as u64) as usize
    }
}

/// Renders a [`SongPlan`] at `rate` Hz: 0.5 s of silence, the sections, and 2 s for the last notes to ring.
pub fn render(plan: &SongPlan, rate: u32) -> GeneratedSong {
    let r = rate as f64;
    let mut rng = Rng(plan.seed);
    // Beat grid, section by section.
    struct Bar {
        beats: Vec<f64>,
        end: f64,
        meter: Meter,
        texture: Texture,
    }
    let mut bars: Vec<Bar> = Vec::new();
    let mut breaks = Vec::new();
    let mut section_starts = Vec::new();
    let mut t = 0.5;
    for s in &plan.sections {
        let start = t;
        section_starts.push(start);
        let beats_total = (s.bars * s.meter.beats_per_bar()).max(1);
        // Tempo linear in the section's beat index (a ramp), times the rubato.
        for bar in 0..s.bars {
            let mut beats = Vec::new();
            for _ in 0..s.meter.beats_per_bar() {
                beats.push(t);
                let k = (bar * s.meter.beats_per_bar() + beats.len() - 1) as f64 / beats_total as f64;
                let bpm =
                    (s.bpm_start + (s.bpm_end - s.bpm_start) * k) * (1.0 + s.rubato * (TAU * (t - start) / 7.0).sin());
                t += 60.0 / bpm.max(10.0);
            }
            bars.push(Bar {
                beats,
                end: t,
                meter: s.meter,
                texture: s.texture,
            });
        }
        if s.break_after > 0.0 {
            breaks.push((t, t + s.break_after));
            t += s.break_after;
        }
    }
    let seconds = t + 2.0;
    let n = (seconds * r).round() as usize;
    let mut mix = vec![0.0f32; n];
    let mut onsets = Vec::new();
    let mut beats = Vec::new();
    let mut downbeats = Vec::new();
    let roots = [110.0, 87.31, 130.81, 98.0, 146.83, 82.41]; // A2, F2, C3, G2, D3, E2
    let scale = [440.0, 493.88, 523.25, 587.33, 659.25, 698.46, 783.99, 880.0];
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
    // Where each bar's pad chord starts: on the downbeat, or half a beat early where anticipated (and the bar
    // follows on from the last, not after a break).
    let follows = |j: usize| j > 0 && j < bars.len() && (bars[j - 1].end - bars[j].beats[0]).abs() < 1e-9;
    let chord_start: Vec<f64> = (0..bars.len())
        .map(|j| {
            let b = &bars[j];
            if plan.anticipated && follows(j) {
                let last = bars[j - 1].beats.last().copied().unwrap_or(b.beats[0]);
                b.beats[0] - 0.5 * (b.beats[0] - last)
            } else {
                b.beats[0]
            }
        })
        .collect();
    let mut root_index = 0;
    // The soft voices draw from their own generator, so songs without them are what they were.
    let mut soft = Rng(plan.seed ^ 0x50F7);
    for (j, bar) in bars.iter().enumerate() {
        // Soft voices: strings or flute for the bar's melody.
        let strings = plan.soft && soft.unit() < 0.6;
        // A new chord every bar, never the same as the last.
        root_index = (root_index + 1 + rng.below(roots.len() - 1)) % roots.len();
        let root = roots[root_index];
        downbeats.push(bar.beats[0]);
        let chord: Vec<Partial> = [2.0, 2.52, 3.0]
            .iter()
            .flat_map(|m| {
                [1.0, 2.0].map(|h| Partial {
                    hz: root * 2.0 * m * h,
                    amp: 0.05 / h,
                })
            })
            .collect();
        if bar.texture != Texture::PadsOnly {
            let end = if follows(j + 1) { chord_start[j + 1] } else { bar.end };
            let attack = if plan.soft { 0.15 + 0.15 * soft.unit() } else { 0.03 };
            add_note(&mut mix, r, chord_start[j], end - chord_start[j], attack, 1.5, &chord);
            onsets.push(chord_start[j]);
        }
        let sub = bar.meter.subdivisions();
        for (k, &b) in bar.beats.iter().enumerate() {
            let period = bar.beats.get(k + 1).copied().unwrap_or(bar.end) - b;
            beats.push(b);
            let down = k == 0;
            if bar.texture == Texture::PadsOnly {
                let swell: Vec<Partial> = chord
                    .iter()
                    .map(|p| Partial {
                        hz: p.hz,
                        amp: p.amp * 1.6,
                    })
                    .collect();
                let attack = if plan.soft { 0.12 + 0.13 * soft.unit() } else { 0.06 };
                add_note(&mut mix, r, b, period, attack, 2.0, &swell);
                onsets.push(b);
                continue;
            }
            let bowed = plan.soft && bar.texture == Texture::NoDrums;
            add_note(
                &mut mix,
                r,
                b,
                period * 0.9,
                if bowed { 0.03 + 0.03 * soft.unit() } else { 0.005 },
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
            onsets.push(b);
            if bar.texture == Texture::Full {
                let kick = if plan.accented && !down { 0.6 } else { 1.0 };
                add_note(
                    &mut mix,
                    r,
                    b,
                    0.3,
                    0.002,
                    0.07,
                    &[
                        Partial {
                            hz: 55.0,
                            amp: 0.6 * kick,
                        },
                        Partial {
                            hz: 110.0,
                            amp: 0.3 * kick,
                        },
                        Partial {
                            hz: 2500.0,
                            amp: 0.05 * kick,
                        },
                    ],
                );
                let backbeat = match bar.meter {
                    Meter::FourFour => k % 2 == 1,
                    Meter::ThreeFour => k > 0,
                    Meter::SixEight => k == 1,
                };
                if plan.accented && backbeat {
                    add_note(&mut mix, r, b, 0.25, 0.001, 0.05, &snare);
                }
                for j in 0..sub {
                    let at = b + period * j as f64 / sub as f64;
                    add_note(&mut mix, r, at, 0.08, 0.001, 0.02, &metal);
                    onsets.push(at);
                }
            }
            if plan.soft {
                // One note a beat or one a subdivision, a quarter of them rests, +-15 ms of timing jitter.
                let notes = if soft.unit() < 0.5 { 1 } else { sub };
                let slot = period / notes as f64;
                for j in 0..notes {
                    if soft.unit() < 0.25 {
                        continue;
                    }
                    let at = b + slot * j as f64 + (soft.unit() - 0.5) * 0.03;
                    let hz = scale[soft.below(scale.len())];
                    if strings {
                        // Bowed: a sawtooth's partials, 80-200 ms attack, legato (60 ms into the next note).
                        let partials: Vec<Partial> = (1..=6)
                            .map(|k| Partial {
                                hz: hz * k as f64,
                                amp: 0.09 / k as f64,
                            })
                            .collect();
                        let attack = 0.08 + 0.12 * soft.unit();
                        add_vibrato_note(&mut mix, r, at, slot + 0.06, attack, 4.0, &partials, 5.5, 0.004);
                    } else {
                        let partials =
                            [(1.0, 0.16), (2.0, 0.05), (3.0, 0.02)].map(|(k, amp)| Partial { hz: hz * k, amp });
                        let attack = 0.04 + 0.06 * soft.unit();
                        add_vibrato_note(&mut mix, r, at, 0.85 * slot, attack, 3.0, &partials, 4.8, 0.003);
                    }
                    onsets.push(at);
                }
                continue;
            }
            // The melody: subdivisions with rests, soft attacks, +-10 ms of timing jitter.
            for j in 0..sub {
                if rng.unit() < 0.35 {
                    continue;
                }
                let at = b + period * j as f64 / sub as f64 + (rng.unit() - 0.5) * 0.02;
                let hz = scale[rng.below(scale.len())];
                let attack = 0.01 + 0.03 * rng.unit();
                add_note(
                    &mut mix,
                    r,
                    at,
                    0.9 * period / sub as f64,
                    attack,
                    0.3,
                    &[
                        Partial { hz, amp: 0.2 },
                        Partial {
                            hz: 2.0 * hz,
                            amp: 0.05,
                        },
                    ],
                );
                onsets.push(at);
            }
        }
    }
    if plan.noise > 0.0 {
        let mut noise = Rng(plan.seed ^ 0x5EED);
        for x in mix.iter_mut() {
            *x += ((noise.unit() * 2.0 - 1.0) * plan.noise) as f32;
        }
    }
    let peak = mix.iter().fold(0.0f32, |m, x| m.max(x.abs()));
    if peak > 0.0 {
        for x in mix.iter_mut() {
            *x *= 0.9 / peak;
        }
    }
    onsets.sort_by(f64::total_cmp);
    let mut merged: Vec<f64> = Vec::new();
    for o in onsets {
        if merged.last().is_none_or(|l| o - l > 0.03) {
            merged.push(o);
        }
    }
    GeneratedSong {
        rate,
        mono: mix,
        beats,
        downbeats,
        onsets: merged,
        breaks,
        section_starts,
    }
}

/// The hard songs of the beat tests: a tempo step up and one down (+-15%), rubato, a ramp, a 4 s break after
/// which the music comes back on a new phase, and texture changes (drums out, pads only), in 4/4 with accents.
pub fn hard_plan(seed: u64, bpm: f64) -> SongPlan {
    let sec = |bars, a: f64, b: f64, rubato, texture, break_after| Section {
        bars,
        bpm_start: a,
        bpm_end: b,
        rubato,
        meter: Meter::FourFour,
        texture,
        break_after,
    };
    SongPlan {
        sections: vec![
            sec(8, bpm, bpm, 0.0, Texture::Full, 0.0),
            sec(8, bpm * 1.15, bpm * 1.15, 0.0, Texture::Full, 0.0),
            sec(6, bpm * 1.15, bpm * 1.15, 0.0, Texture::NoDrums, 4.0),
            sec(8, bpm, bpm, 0.05, Texture::Full, 0.0),
            sec(6, bpm, bpm, 0.05, Texture::PadsOnly, 0.0),
            sec(8, bpm * 0.85, bpm * 0.85, 0.0, Texture::Full, 0.0),
            sec(8, bpm * 0.85, bpm * 1.1, 0.03, Texture::NoDrums, 0.0),
            sec(6, bpm * 1.1, bpm * 1.1, 0.0, Texture::Full, 0.0),
        ],
        accented: true,
        anticipated: false,
        seed,
        noise: 0.01,
        soft: false,
    }
}

/// A song in one metre, steady apart from a little rubato, with or without accented downbeats.
pub fn meter_plan(seed: u64, meter: Meter, bpm: f64, accented: bool) -> SongPlan {
    let sec = |bars, texture| Section {
        bars,
        bpm_start: bpm,
        bpm_end: bpm,
        rubato: 0.02,
        meter,
        texture,
        break_after: 0.0,
    };
    SongPlan {
        sections: vec![sec(8, Texture::Full), sec(6, Texture::NoDrums), sec(8, Texture::Full)],
        accented,
        anticipated: false,
        seed,
        noise: 0.005,
        soft: false,
    }
}

/// The soft-onset songs (issue 16's "hard songs" for onsets): soft voices ([`SongPlan::soft`]: legato strings
/// and flute with vibrato, swelling pads, a bowed bass) in 4/4, about 100-130 s: 8 bars at `bpm` with drums; 8
/// without, with 3% rubato; 6 of pads only; 8 at 1.1 `bpm` with drums; a ramp from 1.1 to 0.95 `bpm` without
/// drums, with 3% rubato. Noise at 0.015.
pub fn soft_plan(seed: u64, bpm: f64) -> SongPlan {
    let sec = |bars, a: f64, b: f64, rubato, texture| Section {
        bars,
        bpm_start: a,
        bpm_end: b,
        rubato,
        meter: Meter::FourFour,
        texture,
        break_after: 0.0,
    };
    SongPlan {
        sections: vec![
            sec(8, bpm, bpm, 0.0, Texture::Full),
            sec(8, bpm, bpm, 0.03, Texture::NoDrums),
            sec(6, bpm, bpm, 0.03, Texture::PadsOnly),
            sec(8, bpm * 1.1, bpm * 1.1, 0.0, Texture::Full),
            sec(8, bpm * 1.1, bpm * 0.95, 0.03, Texture::NoDrums),
        ],
        accented: true,
        anticipated: false,
        seed,
        noise: 0.015,
        soft: true,
    }
}

/// A song in sections of different loudness, for the section finder: an intro of pads (4 bars), a verse without
/// drums (6), a chorus with them (6), a 3 s break, a verse (4), a chorus (6) and an outro of pads (4), in 4/4 at
/// `bpm`, steady, accented. Its true boundaries are `section_starts` after the first, and each break's start.
pub fn sections_plan(seed: u64, bpm: f64) -> SongPlan {
    let sec = |bars, texture, break_after| Section {
        bars,
        bpm_start: bpm,
        bpm_end: bpm,
        rubato: 0.0,
        meter: Meter::FourFour,
        texture,
        break_after,
    };
    SongPlan {
        sections: vec![
            sec(4, Texture::PadsOnly, 0.0),
            sec(6, Texture::NoDrums, 0.0),
            sec(6, Texture::Full, 3.0),
            sec(4, Texture::NoDrums, 0.0),
            sec(6, Texture::Full, 0.0),
            sec(4, Texture::PadsOnly, 0.0),
        ],
        accented: true,
        anticipated: false,
        seed,
        noise: 0.005,
        soft: false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn generated_ground_truth_is_consistent() {
        for meter in [Meter::ThreeFour, Meter::FourFour, Meter::SixEight] {
            let plan = meter_plan(3, meter, 120.0, false);
            let song = render(&plan, 16_000);
            let bars: usize = plan.sections.iter().map(|s| s.bars).sum();
            assert_eq!(song.downbeats.len(), bars);
            assert_eq!(song.beats.len(), bars * meter.beats_per_bar());
            assert!(song.downbeats.iter().all(|d| song.beats.contains(d)));
            assert!(song.beats.windows(2).all(|w| w[1] - w[0] > 0.3 && w[1] - w[0] < 0.7));
            assert!(song.mono.iter().all(|x| x.is_finite() && x.abs() <= 0.9 + 1e-6));
            let accented = render(&meter_plan(3, meter, 120.0, true), 16_000);
            assert_eq!(accented.beats, song.beats);
            assert_ne!(accented.mono, song.mono);
        }
    }

    #[test]
    fn a_break_is_silent_and_has_no_beats() {
        let plan = hard_plan(5, 120.0);
        let song = render(&plan, 16_000);
        assert_eq!(song.breaks.len(), 1);
        let (from, to) = song.breaks[0];
        assert!((to - from - 4.0).abs() < 1e-9);
        assert!(!song.beats.iter().any(|b| *b > from && *b < to));
        // Quiet once the last notes have rung out (noise only).
        let r = song.rate as f64;
        let quiet = &song.mono[((from + 1.0) * r) as usize..((to - 0.01) * r) as usize];
        let loud = song.mono.iter().fold(0.0f32, |m, x| m.max(x.abs()));
        assert!(quiet.iter().all(|x| x.abs() < 0.05 * loud));
        // The tempo steps: the second section is 15% faster.
        let gap = |t: f64| {
            let i = song.beats.partition_point(|b| *b < t);
            song.beats[i + 1] - song.beats[i]
        };
        assert!((gap(5.0) / gap(20.0) - 1.15).abs() < 0.01);
    }
}
