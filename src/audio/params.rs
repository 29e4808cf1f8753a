//! The analysis parameters, with the published defaults they come from (`docs/audio.md` has the reasoning).

use serde::{Deserialize, Serialize};

use super::AudioError;

/// Every parameter of the analysis. The defaults are the anchors' published ones; nothing here was fitted to the
/// evaluation songs.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct AnalysisParams {
    /// Framing, spectrum and onset strength.
    pub spectrum: SpectrumParams,
    /// Onset peak picking.
    pub peaks: PeakParams,
    /// Tempo curve.
    pub tempo: TempoParams,
    /// Beat tracking.
    pub beats: BeatParams,
    /// Downbeats and metre.
    pub downbeats: DownbeatParams,
}

/// Downbeats and metre ([`super::downbeats`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DownbeatParams {
    /// Beats per bar where the user knows it (`--meter N`); `None` chooses among 2 (2/4, 6/8), 3 and 4.
    pub beats_per_bar: Option<usize>,
    /// Cost of a bar that does not follow on from the last (another length, a lost beat), in units of the z-scored
    /// downbeat evidence: about the evidence of three clear downbeats.
    pub reset_cost: f64,
}

impl Default for DownbeatParams {
    fn default() -> Self {
        Self {
            beats_per_bar: None,
            reset_cost: 5.0,
        }
    }
}

/// Framing, spectrum and onset strength: SuperFlux (Böck & Widmer, "Maximum filter vibrato suppression for onset
/// detection", DAFx 2013), with madmom's defaults.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpectrumParams {
    /// Envelope frames per second (SuperFlux: 200).
    pub fps: f64,
    /// Frame length in seconds (SuperFlux: 2048 samples at 44.1 kHz = 46.4 ms); at other rates the frame keeps
    /// this duration, so every rate sees the same time-frequency tiling.
    pub frame_s: f64,
    /// Filterbank bands per octave (SuperFlux: 24, quarter tones, which the 3-band maximum filter needs).
    pub bands_per_octave: f64,
    /// Lowest filterbank frequency in Hz (30).
    pub fmin: f64,
    /// Highest filterbank frequency in Hz (17 000, or the Nyquist frequency if lower).
    pub fmax: f64,
    /// Multiplier inside the logarithm, log10(mul * S + 1) (madmom: 1, on magnitudes of a signal in [-1, 1]).
    pub log_mul: f32,
    /// Width of the maximum filter across frequency, in bands (SuperFlux: 3).
    pub max_bins: usize,
    /// The difference is taken to the frame where the window has fallen to this ratio of its peak (0.5: 2 frames
    /// back at 200 fps).
    pub diff_ratio: f64,
    /// The slow flux, on which onsets are picked, differences this many seconds back (0.03: 6 frames at 200 fps,
    /// the span over which a soft attack has risen clearly above the noise; [`super::onset`] has the reasoning).
    pub slow_diff_s: f64,
    /// Scale the signal so its peak is at full scale before the spectrum (madmom's `--norm`), so the threshold
    /// means the same for a quietly and a loudly mastered song. Costs a second decoding pass over a file.
    pub peak_normalize: bool,
    /// The most the normalisation amplifies, dB: it levels mastering, it does not turn hiss into music.
    pub max_gain_db: f64,
}

impl Default for SpectrumParams {
    fn default() -> Self {
        Self {
            fps: 200.0,
            frame_s: 2048.0 / 44_100.0,
            bands_per_octave: 24.0,
            fmin: 30.0,
            fmax: 17_000.0,
            log_mul: 1.0,
            max_bins: 3,
            diff_ratio: 0.5,
            slow_diff_s: 0.03,
            peak_normalize: true,
            max_gain_db: 30.0,
        }
    }
}

/// Onset peak picking (Böck, Krebs & Schedl, "Evaluating the online capabilities of onset detection methods",
/// ISMIR 2012), with SuperFlux's defaults.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PeakParams {
    /// A peak must exceed the moving average by this much (SuperFlux: 1.1, in units of summed log10 flux).
    pub threshold: f32,
    /// The peak is the maximum over this many seconds before it (0.01) ...
    pub pre_max: f64,
    /// ... and this many after it (0.05).
    pub post_max: f64,
    /// The moving average runs over this many seconds before the frame (0.15) ...
    pub pre_avg: f64,
    /// ... and this many after it (0).
    pub post_avg: f64,
    /// A detection within this many seconds of the previous one is dropped (0.03).
    pub combine: f64,
    /// The adaptive part of the threshold: a peak must also exceed the moving average by this many times the
    /// envelope's median over +-`noise_window` s, the local noise floor (Bello et al., "A tutorial on onset detection
    /// in music signals", IEEE TSAP 2005, section V-A: a median threshold; here a floor under the fixed one, so it
    /// only rises where noise makes flux). 1: no lower than the floor; 0: off.
    pub noise_floor: f32,
    /// Half the width of the median's window, seconds (0.5).
    pub noise_window: f64,
    /// In a song with stretches of steady noise alone (a noise floor: half a second or more within 1.5 dB of its
    /// 1st-percentile level, above and below), an onset is dropped where the sound within 250 ms of it stays below
    /// that floor plus this many dB and it does not rise out of anything quieter than the floor: a "rise" in the
    /// noise, as the last notes have died away, is not a note, and a note, however soft, sounds above the noise it
    /// starts in. 3 dB is far above the bucket-to-bucket spread of steady noise (a fraction of a dB). Songs without
    /// such a stretch keep every onset. 0: off.
    pub floor_margin_db: f32,
}

impl Default for PeakParams {
    fn default() -> Self {
        Self {
            threshold: 1.1,
            pre_max: 0.01,
            post_max: 0.05,
            pre_avg: 0.15,
            post_avg: 0.0,
            combine: 0.03,
            noise_floor: 1.0,
            noise_window: 0.5,
            floor_margin_db: 3.0,
        }
    }
}

/// Tempo curve: a tempogram (Grosche & Müller, "Extracting predominant local pulse information from music
/// recordings", IEEE TASLP 2011) weighted by a log-normal tempo prior (Ellis, "Beat tracking by dynamic
/// programming", JNMR 2007), followed by a Viterbi path so the tempo can drift and ramp but not jitter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TempoParams {
    /// Slowest tempo considered, BPM (madmom's DBN beat tracker: 55).
    pub min_bpm: f64,
    /// Fastest tempo considered, BPM (madmom: 215).
    pub max_bpm: f64,
    /// Centre of the log-normal tempo prior, BPM (Ellis 2007, librosa: 120).
    pub prior_bpm: f64,
    /// Width of the prior, octaves (librosa: 1.0).
    pub prior_octaves: f64,
    /// Autocorrelation window, seconds (8 s: several beats at the slowest tempo, short enough to follow a ramp).
    pub window_s: f64,
    /// Step of the tempo curve, seconds.
    pub hop_s: f64,
    /// Standard deviation of the tempo change per step, octaves (0.1: about 7% per half second).
    pub change_octaves: f64,
    /// Weight of the bass register (30-250 Hz: kick and bass notes) in the envelope the tempogram reads, against
    /// the whole spectrum's SuperFlux at 1, each scaled to its mean over the song (see [`super::tempo::register_weighted`]).
    /// 0 for the spectrum alone.
    #[serde(default = "default_bass_weight")]
    pub bass_weight: f64,
}

fn default_bass_weight() -> f64 {
    1.0
}

impl Default for TempoParams {
    fn default() -> Self {
        Self {
            min_bpm: 55.0,
            max_bpm: 215.0,
            prior_bpm: 120.0,
            prior_octaves: 1.0,
            window_s: 8.0,
            hop_s: 0.5,
            change_octaves: 0.1,
            bass_weight: default_bass_weight(),
        }
    }
}

/// Which beat tracker runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum BeatTracker {
    /// Viterbi decoding of the joint tempo-phase state space (madmom's DBN model: Böck, Krebs & Widmer 2014;
    /// Krebs, Böck & Widmer 2015), periods limited to the tempogram's metrical level: follows tempo steps and
    /// finds a new phase after a break.
    #[default]
    Dbn,
    /// Ellis (2007) dynamic programming along the tempo curve (the tracker before issue 16).
    Dp,
}

/// Beat tracking: the joint tempo-phase Viterbi ([`BeatTracker::Dbn`], the default) or Ellis (2007) dynamic
/// programming along the tempo curve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BeatParams {
    /// Which tracker.
    pub tracker: BeatTracker,
    /// DBN: weight of a tempo change between consecutive beats, P ~ exp(-lambda |tau2 / tau1 - 1|) (madmom: 100).
    pub transition_lambda: f64,
    /// DBN: the first 1 / lambda of every beat expects the beat (madmom: 16).
    pub observation_lambda: f64,
    /// DBN: periods within this factor of the tempogram's period are open (1.3: a +-15% step fits while the
    /// tempogram lags, a 3:2 or 2:1 level does not).
    pub tempo_band: f64,
    /// No beats are reported inside a silence (a gap between onsets) longer than this, seconds: a break.
    pub silence_s: f64,
    /// Weight of the squared log deviation of each beat interval from the local period (librosa: 100, on an
    /// envelope scaled to unit standard deviation).
    pub tightness: f64,
    /// Beats more than this many seconds before the first onset or after the last are dropped: the tracker would
    /// otherwise keep time through leading noise and the reverb tail.
    pub edge_s: f64,
    /// Choose each stretch's phase (on the beat or half a beat later) by where the bass falls ([`super::phase`]).
    pub bass_phase: bool,
    /// The phase choice's cost of a change of phase, in units of one beat's bass contrast (-1..1): a stretch moves
    /// only where its contrast, summed over its beats, outweighs the two changes (a dozen beats of a clear bass).
    pub phase_switch_cost: f64,
}

impl Default for BeatParams {
    fn default() -> Self {
        Self {
            tracker: BeatTracker::Dbn,
            transition_lambda: 100.0,
            observation_lambda: 16.0,
            tempo_band: 1.3,
            silence_s: 3.0,
            tightness: 100.0,
            edge_s: 0.05,
            bass_phase: true,
            phase_switch_cost: 6.0,
        }
    }
}

impl AnalysisParams {
    /// These parameters for a user who knows the tempo (`leafsong analyze --tempo-hint`): the tempo prior centred on
    /// `bpm`, a quarter octave wide (instead of 120 BPM and an octave), and the beats kept within 1.15x of the tempo
    /// curve (instead of 1.3x), which rules out the 4:3 and 3:4 levels too while a +-15% step still fits. An error
    /// where `bpm` is outside the tempo range.
    pub fn with_tempo_hint(mut self, bpm: f64) -> Result<Self, AudioError> {
        let t = &mut self.tempo;
        if !(bpm.is_finite() && (t.min_bpm..=t.max_bpm).contains(&bpm)) {
            return Err(AudioError::Params(format!(
                "the tempo hint must be {}-{} BPM, got {bpm}",
                t.min_bpm, t.max_bpm
            )));
        }
        (t.prior_bpm, t.prior_octaves) = (bpm, 0.25);
        self.beats.tempo_band = 1.15;
        Ok(self)
    }

    /// Checks that every parameter is in range, so the analysis itself never meets a degenerate value.
    pub fn validate(&self) -> Result<(), AudioError> {
        let s = &self.spectrum;
        let p = &self.peaks;
        let t = &self.tempo;
        let b = &self.beats;
        let checks: [(bool, &str); 25] = [
            (
                s.fps.is_finite() && (10.0..=1000.0).contains(&s.fps),
                "spectrum.fps must be 10-1000",
            ),
            (
                s.frame_s.is_finite() && (0.005..=0.5).contains(&s.frame_s),
                "spectrum.frame_s must be 0.005-0.5 s",
            ),
            (
                s.bands_per_octave.is_finite() && (1.0..=96.0).contains(&s.bands_per_octave),
                "spectrum.bands_per_octave must be 1-96",
            ),
            (
                s.fmin.is_finite() && s.fmin > 0.0 && s.fmax > s.fmin,
                "spectrum needs 0 < fmin < fmax",
            ),
            (
                s.log_mul.is_finite() && s.log_mul > 0.0,
                "spectrum.log_mul must be positive",
            ),
            ((1..=15).contains(&s.max_bins), "spectrum.max_bins must be 1-15"),
            (
                s.diff_ratio.is_finite() && (0.0..1.0).contains(&s.diff_ratio),
                "spectrum.diff_ratio must be in [0, 1)",
            ),
            (
                s.max_gain_db.is_finite() && (0.0..=120.0).contains(&s.max_gain_db),
                "spectrum.max_gain_db must be 0-120",
            ),
            (
                p.threshold.is_finite() && p.threshold >= 0.0,
                "peaks.threshold must be >= 0",
            ),
            (
                p.noise_floor.is_finite()
                    && p.noise_floor >= 0.0
                    && p.noise_window.is_finite()
                    && (0.0..=30.0).contains(&p.noise_window),
                "peaks.noise_floor must be >= 0 and peaks.noise_window 0-30 s",
            ),
            (
                p.floor_margin_db.is_finite() && (0.0..=60.0).contains(&p.floor_margin_db),
                "peaks.floor_margin_db must be 0-60",
            ),
            (
                s.slow_diff_s.is_finite() && (0.0..=0.5).contains(&s.slow_diff_s),
                "spectrum.slow_diff_s must be 0-0.5 s",
            ),
            (
                [p.pre_max, p.post_max, p.pre_avg, p.post_avg, p.combine]
                    .iter()
                    .all(|v| v.is_finite() && (0.0..=5.0).contains(v)),
                "peaks windows must be 0-5 s",
            ),
            (
                t.min_bpm.is_finite() && t.min_bpm >= 10.0,
                "tempo.min_bpm must be >= 10",
            ),
            (
                t.max_bpm.is_finite() && t.max_bpm <= 1000.0 && t.max_bpm > t.min_bpm,
                "tempo needs min_bpm < max_bpm <= 1000",
            ),
            (
                // The Viterbi path is quadratic in the number of periods it weighs.
                60.0 * s.fps / t.min_bpm.max(1.0) - 60.0 * s.fps / t.max_bpm.max(1.0) <= 4000.0,
                "tempo range too wide for the frame rate (more than 4000 periods)",
            ),
            (
                t.prior_bpm.is_finite() && t.prior_bpm > 0.0,
                "tempo.prior_bpm must be positive",
            ),
            (
                t.prior_octaves.is_finite() && t.prior_octaves > 0.0,
                "tempo.prior_octaves must be positive",
            ),
            (
                t.window_s.is_finite() && (1.0..=60.0).contains(&t.window_s),
                "tempo.window_s must be 1-60 s",
            ),
            (
                t.hop_s.is_finite() && t.hop_s > 0.0 && t.hop_s <= t.window_s,
                "tempo.hop_s must be positive and at most window_s",
            ),
            (
                t.change_octaves.is_finite() && t.change_octaves > 0.0,
                "tempo.change_octaves must be positive",
            ),
            (
                t.bass_weight.is_finite() && t.bass_weight >= 0.0,
                "tempo.bass_weight must be 0 or more",
            ),
            (
                b.tightness.is_finite() && b.tightness >= 0.0 && b.edge_s.is_finite() && b.edge_s >= 0.0,
                "beats.tightness and beats.edge_s must be >= 0",
            ),
            (
                b.transition_lambda.is_finite()
                    && b.transition_lambda >= 0.0
                    && b.observation_lambda.is_finite()
                    && b.observation_lambda > 1.0
                    && b.tempo_band.is_finite()
                    && b.tempo_band >= 1.0
                    && b.silence_s.is_finite()
                    && b.silence_s > 0.0,
                "beats needs transition_lambda >= 0, observation_lambda > 1, tempo_band >= 1, silence_s > 0",
            ),
            (
                self.downbeats.beats_per_bar.is_none_or(|m| (1..=16).contains(&m))
                    && self.downbeats.reset_cost.is_finite()
                    && self.downbeats.reset_cost >= 0.0,
                "downbeats.beats_per_bar must be 1-16 and reset_cost >= 0",
            ),
        ];
        match checks.iter().find(|(ok, _)| !ok) {
            Some((_, why)) => Err(AudioError::Params((*why).to_string())),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_nonsense_is_not() {
        assert!(AnalysisParams::default().validate().is_ok());
        let mut p = AnalysisParams::default();
        p.spectrum.fps = f64::NAN;
        assert!(p.validate().is_err());
        let mut p = AnalysisParams::default();
        p.tempo.min_bpm = 300.0;
        assert!(p.validate().unwrap_err().to_string().contains("min_bpm < max_bpm"));
        let mut p = AnalysisParams::default();
        (p.spectrum.fps, p.tempo.min_bpm) = (1000.0, 10.0);
        assert!(p.validate().unwrap_err().to_string().contains("too wide"));
        for margin in [f32::NAN, -1.0, 61.0] {
            let mut p = AnalysisParams::default();
            p.peaks.floor_margin_db = margin;
            assert!(
                p.validate().unwrap_err().to_string().contains("floor_margin_db"),
                "{margin}"
            );
        }
    }

    #[test]
    fn a_tempo_hint_centres_the_prior_and_narrows_the_band() {
        let p = AnalysisParams::default().with_tempo_hint(88.0).unwrap();
        assert_eq!(
            (p.tempo.prior_bpm, p.tempo.prior_octaves, p.beats.tempo_band),
            (88.0, 0.25, 1.15)
        );
        assert!(p.validate().is_ok());
        assert!(AnalysisParams::default().with_tempo_hint(20.0).is_err());
        assert!(AnalysisParams::default().with_tempo_hint(f64::NAN).is_err());
    }
}
