//! The music's rhythm as sync uses it: beats (from the beat tracker, a beat file, or a tempo and offset), downbeats,
//! markers that trigger gestures, and the dynamics (onsets, loudness) that shape intensity. All times are music
//! seconds; a leaf sees them through [`Rhythm::local_grid`].

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::audio::{AudioError, MusicAnalysis, Onset};
use crate::files::FileError;

/// A labelled point in the music: a gesture trigger (`gust`, `burst`, or any label a scene listens for).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Marker {
    /// Music time, seconds.
    pub time: f64,
    /// Its label (empty for a plain time).
    pub label: String,
}

/// How strong a grid point is: where an accent may land and how much it is worth there.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Level {
    /// The first beat of a bar.
    Downbeat,
    /// A beat.
    Beat,
    /// Midway between two beats (used only where whole beats cannot fit a unit).
    HalfBeat,
}

/// One point of a leaf's grid, in the leaf's own time (0 = its spawn).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GridPoint {
    /// Leaf time, seconds.
    pub time: f64,
    /// Its strength.
    pub level: Level,
    /// Index of the beat (at or before it) in the music's beat list: gives bar phase and parity.
    pub beat: usize,
}

/// Loudness over time: the waveform's peak envelope.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Loudness {
    /// Values per second.
    pub rate: f64,
    /// Envelope values, linear amplitude in 0..1.
    pub values: Vec<f32>,
}

/// Everything sync needs from the music.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Rhythm {
    /// Beat times, increasing.
    pub beats: Vec<f64>,
    /// Indices into `beats` of the downbeats (empty: unknown).
    pub downbeats: Vec<usize>,
    /// Gesture markers.
    pub markers: Vec<Marker>,
    /// Onsets with their strengths.
    pub onsets: Vec<Onset>,
    /// Loudness envelope.
    pub loudness: Loudness,
    /// Length of the music, seconds.
    pub duration: f64,
}

/// The tempos a fixed tempo override (a scene's `music.tempo`, `synth --tempo`) may give, beats per minute.
pub const TEMPO_RANGE: std::ops::RangeInclusive<f64> = 20.0..=400.0;

/// Why a rhythm override is unusable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GridError {
    /// A tempo outside [`TEMPO_RANGE`].
    #[error(
        "tempo: must be {lo} to {hi} beats per minute, got {0}",
        lo = TEMPO_RANGE.start(),
        hi = TEMPO_RANGE.end()
    )]
    BadTempo(f64),
    /// Fewer than two beats: no grid to land on.
    #[error("beats: need at least 2 beats, got {0}")]
    TooFewBeats(usize),
    /// A bar of zero beats.
    #[error("beats_per_bar: must be at least 1")]
    BadBar,
}

impl Rhythm {
    /// The rhythm the analyser found.
    pub fn from_analysis(a: &MusicAnalysis) -> Self {
        let values = a
            .waveform
            .min
            .iter()
            .zip(&a.waveform.max)
            .map(|(lo, hi)| 0.5 * (hi - lo))
            .collect();
        // The analysed downbeats are beats; their indices (an override such as `bar` replaces them).
        let downbeats = a
            .downbeats
            .iter()
            .filter_map(|d| a.beats.iter().position(|b| b == d))
            .collect();
        Self {
            beats: a.beats.clone(),
            downbeats,
            markers: Vec::new(),
            onsets: a.onsets.clone(),
            loudness: Loudness {
                rate: a.waveform.rate,
                values,
            },
            duration: a.duration,
        }
    }

    /// Replaces the beats by a fixed tempo from `offset` to the end of the music (and forgets the analysed
    /// downbeats, which were indices into the old beats).
    pub fn with_tempo(mut self, bpm: f64, offset: f64) -> Result<Self, GridError> {
        // Bounded: a tempo of 1e12 would ask for a beat list larger than memory, and 1e7 takes minutes to plan.
        if !TEMPO_RANGE.contains(&bpm) || !offset.is_finite() {
            return Err(GridError::BadTempo(bpm));
        }
        let period = 60.0 / bpm;
        let first = offset.rem_euclid(period);
        let n = ((self.duration - first) / period).floor().max(0.0) as usize + 1;
        // Beat k from its index, never by adding periods up.
        self.beats = (0..n).map(|k| first + k as f64 * period).collect();
        self.downbeats.clear();
        self.check()?;
        Ok(self)
    }

    /// Replaces the beats by given times (sorted; duplicates dropped), forgetting the analysed downbeats.
    pub fn with_beats(mut self, mut beats: Vec<f64>) -> Result<Self, GridError> {
        beats.retain(|t| t.is_finite());
        beats.sort_by(f64::total_cmp);
        beats.dedup_by(|a, b| (*a - *b).abs() < 1e-6);
        self.beats = beats;
        self.downbeats.clear();
        self.check()?;
        Ok(self)
    }

    /// Marks every `beats_per_bar`-th beat from beat `first` as a downbeat.
    pub fn with_bar(mut self, beats_per_bar: usize, first: usize) -> Result<Self, GridError> {
        if beats_per_bar == 0 {
            return Err(GridError::BadBar);
        }
        self.downbeats = (first % beats_per_bar..self.beats.len())
            .step_by(beats_per_bar)
            .collect();
        Ok(self)
    }

    /// Marks the beats nearest to the given times as downbeats.
    pub fn with_downbeat_times(mut self, times: &[f64]) -> Self {
        let mut d: Vec<usize> = times.iter().filter_map(|&t| self.nearest_beat(t)).collect();
        d.sort_unstable();
        d.dedup();
        self.downbeats = d;
        self
    }

    /// Adds gesture markers.
    pub fn with_markers(mut self, markers: Vec<Marker>) -> Self {
        self.markers.extend(markers);
        self.markers.sort_by(|a, b| a.time.total_cmp(&b.time));
        self
    }

    fn check(&self) -> Result<(), GridError> {
        if self.beats.len() < 2 {
            return Err(GridError::TooFewBeats(self.beats.len()));
        }
        Ok(())
    }

    fn nearest_beat(&self, t: f64) -> Option<usize> {
        let i = self.beats.partition_point(|&b| b < t);
        [i.checked_sub(1), (i < self.beats.len()).then_some(i)]
            .into_iter()
            .flatten()
            .min_by(|&a, &b| (self.beats[a] - t).abs().total_cmp(&(self.beats[b] - t).abs()))
    }

    /// The grid a leaf that starts at music time `start` sees: beats (and half-beats) after its start, in its own
    /// time. Half-beats are offered only with `half_beats`.
    pub fn local_grid(&self, start: f64, half_beats: bool) -> Vec<GridPoint> {
        let mut out = Vec::new();
        let first = self.beats.partition_point(|&b| b <= start);
        for i in first.saturating_sub(1)..self.beats.len() {
            let level = if self.downbeats.binary_search(&i).is_ok() {
                Level::Downbeat
            } else {
                Level::Beat
            };
            if self.beats[i] > start {
                out.push(GridPoint {
                    time: self.beats[i] - start,
                    level,
                    beat: i,
                });
            }
            if half_beats && let Some(&next) = self.beats.get(i + 1) {
                let mid = 0.5 * (self.beats[i] + next);
                if mid > start {
                    out.push(GridPoint {
                        time: mid - start,
                        level: Level::HalfBeat,
                        beat: i,
                    });
                }
            }
        }
        out
    }

    /// Median beat period, seconds (0.5 without two beats).
    pub fn beat_period(&self) -> f64 {
        median_step(&self.beats).unwrap_or(0.5)
    }

    /// Loudness at music time `t`, linearly interpolated.
    pub fn loudness_at(&self, t: f64) -> f64 {
        sample_at(&self.loudness.values, self.loudness.rate, t)
    }

    /// The rhythm of the audio file at `audio` (analysed, through the cache), with `overrides` applied.
    pub fn load(audio: &Path, overrides: &Overrides) -> Result<Self, RhythmError> {
        let (analysis, _) =
            crate::audio::analyze_cached(audio, &crate::audio::AnalyzeOptions::default()).map_err(|source| {
                RhythmError::Audio {
                    path: audio.to_path_buf(),
                    source,
                }
            })?;
        let mut rhythm = Self::from_analysis(&analysis);
        let grid = |what: String| move |source| RhythmError::Grid { what, source };
        if let Some(file) = &overrides.beats {
            let times = read_markers(file)?;
            rhythm = rhythm
                .with_beats(times.iter().map(|t| t.time).collect())
                .map_err(grid(file.display().to_string()))?;
        }
        if let Some((bpm, first)) = overrides.tempo {
            rhythm = rhythm.with_tempo(bpm, first).map_err(grid("tempo".into()))?;
        }
        if let Some((per_bar, first)) = overrides.bar {
            rhythm = rhythm.with_bar(per_bar, first).map_err(grid("bar".into()))?;
        }
        if let Some(file) = &overrides.markers {
            rhythm = rhythm.with_markers(read_markers(file)?);
        }
        Ok(rhythm)
    }
}

/// What a user sets instead of (or on top of) the analysis: see [`Rhythm::load`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Overrides {
    /// A beat file replacing the detected beats.
    pub beats: Option<PathBuf>,
    /// A fixed tempo replacing them: (bpm, first beat, seconds).
    pub tempo: Option<(f64, f64)>,
    /// Beats per bar and the index of the first downbeat.
    pub bar: Option<(usize, usize)>,
    /// A marker file.
    pub markers: Option<PathBuf>,
}

/// Why a rhythm cannot be loaded.
#[derive(Debug, thiserror::Error)]
pub enum RhythmError {
    /// The audio cannot be decoded or analysed.
    #[error("{}: {source}", path.display())]
    Audio {
        /// The audio file.
        path: PathBuf,
        /// The failure.
        source: AudioError,
    },
    /// A beat or marker file cannot be read.
    #[error(transparent)]
    File(#[from] FileError),
    /// An override makes no grid.
    #[error("{what}: {source}")]
    Grid {
        /// Which override.
        what: String,
        /// The failure.
        source: GridError,
    },
}

/// Median of the steps between consecutive times; `None` for fewer than two.
pub(crate) fn median_step(times: &[f64]) -> Option<f64> {
    let mut d: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
    if d.is_empty() {
        return None;
    }
    d.sort_by(f64::total_cmp);
    Some(d[d.len() / 2])
}

/// A curve sampled `rate` times a second, at time `t`: linearly interpolated, clamped to its ends (0 when empty).
pub(crate) fn sample_at(values: &[f32], rate: f64, t: f64) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    let x = (t * rate).clamp(0.0, (values.len() - 1) as f64);
    let i = (x.floor() as usize).min(values.len().saturating_sub(2));
    let j = (i + 1).min(values.len() - 1);
    let u = x - i as f64;
    f64::from(values[i]) * (1.0 - u) + f64::from(values[j]) * u
}

/// Reads a beat or marker file: one time (seconds) a line, optionally followed by a label, or Audacity labels
/// (`start<TAB>end<TAB>label`). Blank lines and lines starting with `#` are skipped. Errors name the line.
pub fn read_markers(path: &Path) -> Result<Vec<Marker>, FileError> {
    let text = std::fs::read_to_string(path).map_err(|e| FileError::new(path, format!("cannot read: {e}")))?;
    parse_markers(&text).map_err(|(line, msg)| FileError::new(path, format!("line {line}: {msg}")))
}

/// Parses marker text (see [`read_markers`]); an error gives the 1-based line and what is wrong.
pub fn parse_markers(text: &str) -> Result<Vec<Marker>, (usize, String)> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let mut fields = line.split(['\t', ' ', ',']).filter(|f| !f.is_empty());
        let first = fields.next().unwrap_or_default();
        let time: f64 = first
            .parse()
            .map_err(|_| (i + 1, format!("`{first}` is not a time in seconds")))?;
        if !(time.is_finite() && time >= 0.0) {
            return Err((
                i + 1,
                format!("time {time} must be a finite number of seconds, 0 or more"),
            ));
        }
        let rest: Vec<&str> = fields.collect();
        // Audacity: a second number is the label's end time; the label follows it.
        let label = match rest.split_first() {
            Some((end, label)) if end.parse::<f64>().is_ok() => label.join(" "),
            _ => rest.join(" "),
        };
        out.push(Marker { time, label });
    }
    out.sort_by(|a, b| a.time.total_cmp(&b.time));
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rhythm(beats: Vec<f64>) -> Rhythm {
        Rhythm {
            beats,
            downbeats: Vec::new(),
            markers: Vec::new(),
            onsets: Vec::new(),
            loudness: Loudness {
                rate: 10.0,
                values: vec![0.0, 1.0],
            },
            duration: 10.0,
        }
    }

    #[test]
    fn markers_plain_labelled_and_audacity() {
        let m = parse_markers("# beats\n0.5\n1.0 gust\n\n2.25\t2.25\tburst now\n").unwrap();
        assert_eq!(m.len(), 3);
        assert_eq!((m[0].time, m[0].label.as_str()), (0.5, ""));
        assert_eq!((m[1].time, m[1].label.as_str()), (1.0, "gust"));
        assert_eq!((m[2].time, m[2].label.as_str()), (2.25, "burst now"));
        assert_eq!(parse_markers("0.5\nabc\n").unwrap_err().0, 2);
        assert_eq!(parse_markers("-1\n").unwrap_err().0, 1);
    }

    #[test]
    fn tempo_grid_from_index() {
        let r = rhythm(vec![0.0, 1.0]).with_tempo(120.0, 0.25).unwrap();
        assert_eq!(r.beats.len(), 20);
        assert!((r.beats[7] - (0.25 + 3.5)).abs() < 1e-12);
        assert!(matches!(
            rhythm(vec![]).with_tempo(0.0, 0.0),
            Err(GridError::BadTempo(_))
        ));
    }

    #[test]
    fn local_grid_with_bars_and_half_beats() {
        let r = rhythm((0..8).map(|k| k as f64 * 0.5).collect()).with_bar(4, 1).unwrap();
        assert_eq!(r.downbeats, vec![1, 5]);
        let g = r.local_grid(0.6, true);
        // Beats after 0.6: 1.0 (index 2) ...; half-beats from the beat before the start: 0.75, 1.25, ...
        assert!((g[0].time - 0.15).abs() < 1e-12 && g[0].level == Level::HalfBeat);
        assert!((g[1].time - 0.4).abs() < 1e-12 && g[1].level == Level::Beat && g[1].beat == 2);
        let down: Vec<f64> = g
            .iter()
            .filter(|p| p.level == Level::Downbeat)
            .map(|p| p.time)
            .collect();
        assert_eq!(down.len(), 1);
        assert!((down[0] - 1.9).abs() < 1e-12);
        assert!(r.local_grid(0.6, false).iter().all(|p| p.level != Level::HalfBeat));
    }

    #[test]
    fn analysed_downbeats_fill_the_grid_and_bar_overrides_them() {
        let song = crate::audio::testsong::render(
            &crate::audio::testsong::meter_plan(11, crate::audio::testsong::Meter::ThreeFour, 120.0, false),
            16_000,
        );
        let a = crate::audio::analyze_samples(&song.mono, song.rate, &Default::default()).unwrap();
        let r = Rhythm::from_analysis(&a);
        let times: Vec<f64> = r.downbeats.iter().map(|&i| r.beats[i]).collect();
        assert_eq!(times, a.downbeats);
        assert!(r.downbeats.len() * 3 >= r.beats.len() - 3, "{:?}", r.downbeats);
        let barred = r.clone().with_bar(4, 0).unwrap();
        assert_eq!(barred.downbeats[1], 4);
        assert!(r.with_tempo(100.0, 0.0).unwrap().downbeats.is_empty());
    }

    #[test]
    fn loudness_interpolates() {
        let r = rhythm(vec![0.0, 1.0]);
        assert!((r.loudness_at(0.05) - 0.5).abs() < 1e-9);
        assert_eq!(r.loudness_at(5.0), 1.0);
    }
}
