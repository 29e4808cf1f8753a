//! [`MusicAnalysis`], the result, and the pipeline that streams samples through the STFT and onset strength into it.

use serde::{Deserialize, Serialize};

use super::downbeats::{self, Meter};
use super::features::{Bands, Features, lane_square_sum};
use super::filterbank::Filterbank;
use super::onset::{self, SuperFlux};
use super::params::AnalysisParams;
use super::params::BeatTracker;
use super::stft::Stft;
use super::{ANALYSER_VERSION, beats, dbn, peaks, phase, tempo};

/// Rate of the waveform overview, in buckets per second (enough for a plot several thousand pixels wide of a
/// long song, small enough to cache).
pub const WAVEFORM_RATE: f64 = 50.0;

/// One detected onset.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Onset {
    /// Time in seconds.
    pub time: f64,
    /// The slow flux where the onset was detected (summed log10 spectral flux 30 ms back, what the onsets are
    /// picked on; the time is placed on SuperFlux's envelope, up to 20 ms earlier).
    pub strength: f32,
}

/// The tempo at one time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TempoPoint {
    /// Time in seconds.
    pub time: f64,
    /// Tempo in beats per minute.
    pub bpm: f64,
}

/// The signal's range per bucket of 1 / [`WAVEFORM_RATE`] seconds, for plots.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Waveform {
    /// Buckets per second.
    pub rate: f64,
    /// Smallest sample of each bucket.
    pub min: Vec<f32>,
    /// Largest sample of each bucket.
    pub max: Vec<f32>,
    /// Root mean square of each bucket (linear; `MusicAnalysis::loudness_db` gives dBFS).
    #[serde(default)]
    pub rms: Vec<f32>,
}

impl Waveform {
    /// The level of steady noise alone, where the song has some: the 1st percentile of the buckets' RMS in dBFS
    /// (digital silence, below -100 dBFS, aside), if half a second of consecutive buckets stays within 1.5 dB of
    /// it, above and below (a fade passes through that band in a moment). A song without such a stretch (music
    /// everywhere, fades into digital silence) has `None`: its quietest buckets are music, and a floor there would
    /// cut its softest notes.
    fn noise_floor_db(&self) -> Option<f32> {
        let db: Vec<f32> = self.rms.iter().map(|&r| db_of(r)).collect();
        let mut sounding: Vec<f32> = db.iter().copied().filter(|&d| d > -100.0).collect();
        if sounding.is_empty() {
            return None;
        }
        let k = sounding.len() / 100;
        let floor = *sounding.select_nth_unstable_by(k, f32::total_cmp).1;
        let steady = (0.5 * self.rate).ceil() as usize;
        let (mut run, mut longest) = (0usize, 0usize);
        for &d in &db {
            run = if d > -100.0 && (d - floor).abs() <= 1.5 {
                run + 1
            } else {
                0
            };
            longest = longest.max(run);
        }
        (longest >= steady).then_some(floor)
    }

    /// The buckets' RMS in dBFS over those that overlap `[from, to]` seconds.
    fn levels_db(&self, from: f64, to: f64) -> impl Iterator<Item = f32> + '_ {
        let first = (from * self.rate).floor().max(0.0) as usize;
        let last = ((to * self.rate).floor().max(0.0) as usize).min(self.rms.len().saturating_sub(1));
        self.rms.get(first..=last).unwrap_or(&[]).iter().map(|&r| db_of(r))
    }

    /// The loudest bucket (RMS, dBFS) that overlaps `[from, to]` seconds; -120 for none.
    fn loudest_db(&self, from: f64, to: f64) -> f32 {
        self.levels_db(from, to).fold(-120.0, f32::max)
    }

    /// The quietest bucket (RMS, dBFS) that overlaps `[from, to]` seconds; `None` for none.
    fn quietest_db(&self, from: f64, to: f64) -> Option<f32> {
        self.levels_db(from, to).reduce(f32::min)
    }

    /// Whether an onset at `t` is a rise in noise alone: the sound within 250 ms of it stays below `floor +
    /// margin` dB, and it does not come out of anything quieter than the floor (a steady tone that starts from
    /// digital silence, itself the song's quietest sound, is a note).
    fn in_noise_alone(&self, t: f64, floor: f32, margin: f32) -> bool {
        let rises_from_below = self.quietest_db(t - 0.25, t - 0.02).is_some_and(|d| d < floor - margin);
        self.loudest_db(t - 0.02, t + 0.25) < floor + margin && !rises_from_below
    }
}

/// RMS to dBFS, -120 for (near) digital silence.
fn db_of(rms: f32) -> f32 {
    if rms > 1e-6 { 20.0 * rms.log10() } else { -120.0 }
}

/// What the music analysis found in one piece of audio. Times are in seconds from the first sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MusicAnalysis {
    /// [`ANALYSER_VERSION`] of the code that made it.
    pub analyser_version: u32,
    /// Duration of the decoded signal, seconds.
    pub duration: f64,
    /// Sample rate of the source, Hz.
    pub sample_rate: u32,
    /// Channels of the source (analysed as their mean).
    pub channels: u16,
    /// Seconds between onset envelope frames (frame k is at k * hop).
    pub hop: f64,
    /// Onset strength per frame (SuperFlux).
    pub onset_envelope: Vec<f32>,
    /// Onsets, in time order.
    pub onsets: Vec<Onset>,
    /// Beat times, in order.
    pub beats: Vec<f64>,
    /// Downbeat times (the first beat of each bar; a subset of `beats`), in order.
    pub downbeats: Vec<f64>,
    /// The metre (the most frequent bar length and the beat's subdivision); `None` with fewer than two bars.
    pub meter: Option<Meter>,
    /// The tempo curve over the music (between the first and last onset), one point per tempo step.
    pub tempo: Vec<TempoPoint>,
    /// Waveform overview.
    pub waveform: Waveform,
    /// Band levels (four bands, 50 per second), for editors and scenes.
    pub bands: Bands,
}

impl MusicAnalysis {
    /// The median tempo over the song, BPM; `None` where there is no music (silence, no onsets).
    pub fn tempo_bpm(&self) -> Option<f64> {
        let mut bpm: Vec<f64> = self.tempo.iter().map(|p| p.bpm).collect();
        if bpm.is_empty() {
            return None;
        }
        bpm.sort_by(f64::total_cmp);
        let m = bpm.len() / 2;
        Some(if bpm.len() % 2 == 1 {
            bpm[m]
        } else {
            0.5 * (bpm[m - 1] + bpm[m])
        })
    }

    /// Onset times in seconds.
    pub fn onset_times(&self) -> Vec<f64> {
        self.onsets.iter().map(|o| o.time).collect()
    }

    /// The tempo the beats keep: at the middle of every beat interval, 60 / the interval, median of five
    /// neighbouring intervals. Intervals across a break (longer than 60 / 50 BPM) are left out.
    pub fn beat_tempo_curve(&self) -> Vec<TempoPoint> {
        let gaps: Vec<(f64, f64)> = self
            .beats
            .windows(2)
            .map(|w| (0.5 * (w[0] + w[1]), w[1] - w[0]))
            .filter(|(_, d)| *d > 0.0 && *d <= 60.0 / 50.0)
            .collect();
        (0..gaps.len())
            .map(|i| {
                let mut near: Vec<f64> = gaps[i.saturating_sub(2)..(i + 3).min(gaps.len())]
                    .iter()
                    .filter(|(t, _)| (t - gaps[i].0).abs() < 5.0)
                    .map(|(_, d)| *d)
                    .collect();
                near.sort_by(f64::total_cmp);
                TempoPoint {
                    time: gaps[i].0,
                    bpm: 60.0 / near[near.len() / 2],
                }
            })
            .collect()
    }

    /// Loudness per waveform bucket (1 / `waveform.rate` s), dBFS (-120 for silence).
    pub fn loudness_db(&self) -> Vec<f32> {
        self.waveform.rms.iter().map(|&r| db_of(r)).collect()
    }
}

/// Whether music plays at `t`: within `edge` seconds of an onset, or between two onsets less than `silence` apart
/// (not before the first onset, after the last, or inside a break).
fn plays(onsets: &[f64], t: f64, edge: f64, silence: f64) -> bool {
    let i = onsets.partition_point(|o| *o <= t);
    let prev = i.checked_sub(1).map(|i| onsets[i]);
    let next = onsets.get(i).copied();
    let near = |o: Option<f64>| o.is_some_and(|o| (o - t).abs() <= edge);
    near(prev) || near(next) || matches!((prev, next), (Some(a), Some(b)) if b - a <= silence)
}

/// Root mean square of a bucket (0 for none). Squares of samples beyond about 1.8e19 (a float WAV's garbage is finite
/// but may be 1e30) overflow f32: those buckets sum in f64, whose root is at most the largest sample, so finite.
fn rms(bucket: &[f32]) -> f32 {
    let n = bucket.len().max(1) as f64;
    let sum = lane_square_sum(bucket);
    if sum.is_finite() {
        return (sum as f64 / n).sqrt() as f32;
    }
    (bucket.iter().map(|x| f64::from(*x).powi(2)).sum::<f64>() / n).sqrt() as f32
}

/// The streaming part of the analysis: mono blocks in, onset envelope and waveform overview out.
pub(crate) struct Pipeline {
    rate: u32,
    fps: f64,
    stft: Stft,
    flux: SuperFlux,
    features: Features,
    samples: u64,
    /// The samples of the current waveform bucket, for its RMS (summed when the bucket closes, so the sum does not
    /// depend on how the signal was cut into blocks).
    bucket: Vec<f32>,
    /// The current bucket lay whole inside one block and its RMS is already taken.
    bucket_whole: bool,
    waveform: Waveform,
    /// First sample after the waveform's current bucket.
    bucket_end: u64,
}

impl Pipeline {
    /// A pipeline for a signal at `rate` Hz whose largest absolute sample is `peak` (for the normalisation).
    pub(crate) fn new(rate: u32, peak: f32, params: &AnalysisParams) -> Self {
        let s = &params.spectrum;
        let gain = if s.peak_normalize && peak > 0.0 {
            (1.0 / peak as f64).min(10f64.powf(s.max_gain_db / 20.0))
        } else {
            1.0
        };
        let stft = Stft::new(rate, s.fps, s.frame_s, gain);
        let filterbank = Filterbank::new(stft.bins(), stft.frame_len(), rate, s.bands_per_octave, s.fmin, s.fmax);
        let lag = onset::diff_frames(stft.window(), rate as f64 / s.fps, s.diff_ratio);
        let features = Features::new(stft.bins(), stft.frame_len(), rate, s.fps, lag);
        Self {
            rate,
            fps: s.fps,
            features,
            bucket: Vec::new(),
            bucket_whole: false,
            flux: SuperFlux::new(
                filterbank,
                s.log_mul,
                s.max_bins,
                lag,
                (s.slow_diff_s * s.fps).round() as usize,
            ),
            stft,
            samples: 0,
            bucket_end: 0,
            waveform: Waveform {
                rate: WAVEFORM_RATE,
                min: vec![],
                max: vec![],
                rms: vec![],
            },
        }
    }

    pub(crate) fn push(&mut self, block: &[f32]) {
        let (flux, features) = (&mut self.flux, &mut self.features);
        self.stft.push(block, &mut |m| {
            flux.push(m);
            features.push(m);
        });
        // Waveform overview: bucket b holds samples floor(b * rate / 50) up to the next bucket's first.
        let w = &mut self.waveform;
        let per = self.rate as f64 / WAVEFORM_RATE;
        let mut i = 0;
        while i < block.len() {
            let at = self.samples + i as u64;
            if w.min.is_empty() || at >= self.bucket_end {
                if !w.min.is_empty() && !self.bucket_whole {
                    w.rms.push(rms(&self.bucket));
                }
                self.bucket.clear();
                self.bucket_whole = false;
                w.min.push(f32::INFINITY);
                w.max.push(f32::NEG_INFINITY);
                self.bucket_end = ((w.min.len() as f64 * per).floor() as u64).max(at + 1);
            }
            let run = ((self.bucket_end - at) as usize).min(block.len() - i);
            // A bucket that lies whole inside this block is summed from it; one cut by the block's edges is copied
            // until it closes. Either way its sum runs over the bucket's samples in one order, whatever the blocks.
            let first = self.bucket.is_empty() && !self.bucket_whole;
            if first && run as u64 == self.bucket_end - at {
                w.rms.push(rms(&block[i..i + run]));
                self.bucket_whole = true;
            } else if !self.bucket_whole {
                self.bucket.extend_from_slice(&block[i..i + run]);
            }
            let (lo, hi) = block[i..i + run]
                .iter()
                .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &x| {
                    // Comparisons rather than f32::min/max, which must handle NaN (there is none) and so do not
                    // vectorize.
                    (if x < lo { x } else { lo }, if x > hi { x } else { hi })
                });
            let b = w.min.len() - 1;
            w.min[b] = w.min[b].min(lo);
            w.max[b] = w.max[b].max(hi);
            i += run;
        }
        self.samples += block.len() as u64;
    }

    pub(crate) fn finish(mut self, channels: u16, params: &AnalysisParams) -> MusicAnalysis {
        let (flux, features) = (&mut self.flux, &mut self.features);
        self.stft.finish(&mut |m| {
            flux.push(m);
            features.push(m);
        });
        // The slow flux can peak up to this many frames after SuperFlux's envelope on the same rise.
        let reach = self.flux.slow_lag().saturating_sub(self.flux.lag());
        let onset::Envelopes { flux: envelope, slow } = self.flux.finish();
        if !self.waveform.min.is_empty() && !self.bucket_whole {
            let w = &mut self.waveform;
            w.rms.push(rms(&self.bucket));
        }
        let bands = self.features.finish();
        let fps = self.fps;
        // Onsets are detected on the slow flux (soft attacks) and placed on SuperFlux's envelope: at its largest
        // value over the slow difference's extra span before the detection, where the rise is steepest at the
        // finer lag (the slow flux, differencing 30 ms back, peaks up to 20 ms later on a slow rise; detection and
        // placement by two functions, as madmom's DBN places each beat at the strongest frame of its region).
        let mut onsets: Vec<Onset> = peaks::pick(&slow, fps, &params.peaks)
            .into_iter()
            .map(|f| {
                let at = (f.saturating_sub(reach)..=f).fold(f, |b, k| if envelope[k] > envelope[b] { k } else { b });
                Onset {
                    time: at as f64 / fps,
                    strength: slow[f],
                }
            })
            .collect();
        onsets.dedup_by(|b, a| b.time <= a.time);
        if params.peaks.floor_margin_db > 0.0
            && let Some(floor) = self.waveform.noise_floor_db()
        {
            let margin = params.peaks.floor_margin_db;
            onsets.retain(|o| !self.waveform.in_noise_alone(o.time, floor, margin));
        }
        // The beats and downbeats keep SuperFlux's envelope; the tempo curve reads it with the bass register added.
        let (beats, tempo): (Vec<f64>, Vec<TempoPoint>) = match (onsets.first(), onsets.last()) {
            (Some(first), Some(last)) => {
                let pulse = tempo::register_weighted(&envelope, &self.features.bass_flux, params.tempo.bass_weight);
                let curve = tempo::tempo_curve(&pulse, fps, &params.tempo);
                let frames = match params.beats.tracker {
                    BeatTracker::Dbn => dbn::track(&envelope, fps, &curve, &params.beats, &params.tempo),
                    BeatTracker::Dp => beats::track(&envelope, &curve, &params.beats),
                };
                let times: Vec<f64> = onsets.iter().map(|o| o.time).collect();
                let mut tracked: Vec<f64> = frames.into_iter().map(|f| f as f64 / fps).collect();
                // The envelope says where the beats are, the bass which of their two phases (see `phase`).
                if params.beats.bass_phase {
                    tracked = phase::choose(&tracked, &self.features.bass_flux, fps, params.beats.phase_switch_cost);
                }
                // The tracker keeps time through anything; beats are only reported where music plays.
                let beats = tracked
                    .into_iter()
                    .filter(|&t| plays(&times, t, params.beats.edge_s, params.beats.silence_s))
                    .collect();
                let tempo = curve
                    .frames
                    .iter()
                    .zip(&curve.periods)
                    .map(|(f, p)| TempoPoint {
                        time: *f as f64 / fps,
                        bpm: 60.0 * fps / p,
                    })
                    .filter(|p| (first.time..=last.time).contains(&p.time))
                    .collect();
                (beats, tempo)
            }
            _ => (vec![], vec![]),
        };
        let (downbeats, meter) = downbeats::track(
            &downbeats::Inputs {
                beats: &beats,
                envelope: &envelope,
                low_flux: &self.features.low_flux,
                fps,
                chroma: &self.features.chroma,
                chroma_s: self.features.bucket_s(),
            },
            &params.downbeats,
        );
        MusicAnalysis {
            analyser_version: ANALYSER_VERSION,
            duration: self.samples as f64 / self.rate as f64,
            sample_rate: self.rate,
            channels,
            hop: 1.0 / fps,
            onset_envelope: envelope,
            onsets,
            beats,
            downbeats,
            meter,
            tempo,
            waveform: self.waveform,
            bands,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 50 buckets a second of the given RMS levels, dBFS.
    fn waveform(levels_db: &[f32]) -> Waveform {
        Waveform {
            rate: 50.0,
            rms: levels_db.iter().map(|d| 10f32.powf(d / 20.0)).collect(),
            ..Waveform::default()
        }
    }

    /// A level that sways by `depth` dB around `centre` every few buckets, as music does.
    fn music(buckets: usize, centre: f32, depth: f32) -> Vec<f32> {
        (0..buckets)
            .map(|i| centre + depth * ((i as f32) * 0.9).sin())
            .collect()
    }

    #[test]
    fn only_steady_noise_alone_is_a_noise_floor() {
        // Music alone, its quietest buckets well below its median: no floor (they are music).
        assert_eq!(waveform(&music(1000, -25.0, 8.0)).noise_floor_db(), None);
        // The same with 0.4 s of steady noise: too short to be a floor.
        let mut short = music(1000, -25.0, 8.0);
        short.extend(std::iter::repeat_n(-50.0, 20));
        assert_eq!(waveform(&short).noise_floor_db(), None);
        // With 2 s of noise at -50 dBFS (a tail) and digital silence after it: the floor is the noise's level.
        let mut tail = music(1000, -25.0, 8.0);
        tail.extend((0..100).map(|i| -50.0 + 0.2 * ((i as f32) * 2.3).sin()));
        tail.extend(std::iter::repeat_n(-140.0, 100));
        let floor = waveform(&tail).noise_floor_db().expect("a floor");
        assert!((floor + 50.0).abs() < 0.5, "floor {floor} dBFS");
        // Digital silence alone is no floor, and nothing at all neither.
        assert_eq!(waveform(&[-140.0; 200]).noise_floor_db(), None);
        assert_eq!(waveform(&[]).noise_floor_db(), None);
    }

    #[test]
    fn the_loudest_bucket_is_taken_over_the_span() {
        let w = waveform(&[-40.0, -30.0, -20.0, -35.0]);
        // Buckets 1 and 2 (0.02-0.06 s) overlap [0.03, 0.05].
        assert!((w.loudest_db(0.03, 0.05) + 20.0).abs() < 1e-3);
        // Before the start and past the end: clamped to the buckets there are.
        assert!((w.loudest_db(-1.0, 0.01) + 40.0).abs() < 1e-3);
        assert!((w.loudest_db(0.07, 9.0) + 35.0).abs() < 1e-3);
        assert_eq!(Waveform::default().loudest_db(0.0, 1.0), -120.0);
        assert_eq!(Waveform::default().quietest_db(0.0, 1.0), None);
        assert_eq!(w.quietest_db(0.0, 0.05), Some(-40.0));
    }

    #[test]
    fn a_rise_in_noise_is_noise_and_a_tone_from_silence_is_not() {
        // Music, then 2 s of steady noise at -50 dBFS.
        let mut tail = music(1000, -25.0, 8.0);
        tail.extend(std::iter::repeat_n(-50.0, 100));
        let w = waveform(&tail);
        let floor = w.noise_floor_db().expect("a floor");
        assert!(w.in_noise_alone(21.0, floor, 3.0), "a rise 1 s into the noise");
        assert!(!w.in_noise_alone(10.0, floor, 3.0), "an onset in the music");
        // Just after the last note: the noise is what follows, so it is noise (the note's own onset came before).
        assert!(w.in_noise_alone(20.05, floor, 3.0));
        // Digital silence, then a steady quiet tone (the song's quietest sound, so its level is the "floor"), then
        // louder music: the tone's onset rises out of the silence and is kept.
        let mut tone = vec![-140.0; 50];
        tone.extend(std::iter::repeat_n(-45.0, 100));
        tone.extend(music(1000, -20.0, 6.0));
        let w = waveform(&tone);
        let floor = w.noise_floor_db().expect("the tone is steady for 2 s");
        assert!((floor + 45.0).abs() < 0.5);
        assert!(!w.in_noise_alone(1.0, floor, 3.0), "the tone's onset");
    }

    #[test]
    fn a_fade_is_no_floor() {
        // Music fading out from -25 to -90 dBFS over 3 s: every bucket passes through the floor's band quickly.
        let mut fade = music(1000, -25.0, 8.0);
        fade.extend((0..150).map(|i| -25.0 - 65.0 * i as f32 / 150.0));
        assert_eq!(waveform(&fade).noise_floor_db(), None);
    }
}
