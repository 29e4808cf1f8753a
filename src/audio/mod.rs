//! Music analysis: decode, onset strength, onsets, tempo curve and beats (issue 5); beats through tempo changes
//! and breaks, downbeats and metre, loudness and band curves (issue 16).
//!
//! The pipeline, one concept a file:
//!
//! ```text
//! file bytes --blake3--> cache key ----------------------------.  (cache: a hit skips everything below)
//!    |                                                           |
//! decode (symphonia; any rate 8-192 kHz, any channel count)      |
//!    |  packets mixed to mono f32 as they arrive (streamed:      |
//!    |  no copy of the song is held); a first pass finds the     |
//!    |  peak for the normalisation, the second is analysed       |
//! stft (Hann frames of 46.4 ms every 5 ms, rustfft)              |
//!    |  magnitudes, one frame at a time                          |
//! filterbank (24 bands per octave, 30 Hz - 17 kHz)               |
//! onset (SuperFlux: log10(1 + S), maximum filter over 3 bands,   |
//!    |  positive difference 2 frames back, summed)               |
//!    v                                                           |
//! onset envelope (200 frames per second)                         |
//!    |-- peaks: adaptive peak picking  -> onsets (time, strength) |
//!    |-- tempo: tempogram (windowed autocorrelation), log-normal  |
//!    |          prior, Viterbi path -> tempo curve                |
//!    '-- dbn: joint tempo-phase Viterbi (madmom's DBN model)      |
//!             within 1.3x of the tempo curve -> beats             |
//! features (same frames): chroma, low-band flux, band levels     |
//!    '-- downbeats: beat-synchronous harmonic change and low-band |
//!        accent, Viterbi over bar positions -> downbeats, metre  v
//! MusicAnalysis (serde) ------------------------------------> cache file (JSON)
//! ```
//!
//! `docs/audio.md` explains each parameter and where it comes from; [`eval`] scores results against annotations
//! the way mir_eval does.
//!
//! ```no_run
//! use leafsong::audio::{self, AnalyzeOptions};
//!
//! let analysis = audio::analyze("song.flac".as_ref(), &AnalyzeOptions::default())?;
//! println!("{} beats, median tempo {:?} BPM", analysis.beats.len(), analysis.tempo_bpm());
//! # Ok::<(), leafsong::audio::AudioError>(())
//! ```

pub mod analysis;
pub mod beats;
pub mod cache;
pub mod dbn;
pub mod decode;
pub mod downbeats;
pub mod eval;
pub mod features;
pub mod filterbank;
pub mod onset;
pub mod params;
pub mod peaks;
pub mod phase;
pub mod sections;
pub mod stft;
pub mod tempo;
pub mod testsong;

use std::io::{Read, Seek};
use std::path::Path;
use std::sync::{Arc, Mutex};

pub use analysis::{MusicAnalysis, Onset, TempoPoint, Waveform};
pub use cache::{CacheOutcome, CachePolicy};
pub use downbeats::Meter;
pub use features::Bands;
pub use params::{AnalysisParams, BeatParams, BeatTracker, DownbeatParams, PeakParams, SpectrumParams, TempoParams};

/// Bumped whenever a change to the code changes what an analysis contains, so cached results of older code are
/// not reused (it is part of the cache key, with the parameters).
pub const ANALYSER_VERSION: u32 = 7;

/// Lowest sample rate analysed, in Hz.
pub const MIN_SAMPLE_RATE: u32 = 8_000;
/// Highest sample rate analysed, in Hz.
pub const MAX_SAMPLE_RATE: u32 = 192_000;

/// Why audio could not be analysed. None of these carries the file name: callers that know it prefix it.
#[derive(Debug, thiserror::Error)]
pub enum AudioError {
    /// The file could not be read.
    #[error("cannot read: {0}")]
    Io(#[from] std::io::Error),
    /// The file has no bytes.
    #[error("the file is empty")]
    Empty,
    /// No decoder recognises the bytes as audio (unknown or damaged container).
    #[error("not a supported audio file: {0}")]
    Unsupported(String),
    /// The container holds no audio track that a decoder supports.
    #[error("no decodable audio track: {0}")]
    NoTrack(String),
    /// The audio stream is damaged beyond what the decoder can skip.
    #[error("damaged audio stream: {0}")]
    Decode(String),
    /// The sample rate is outside what the analysis supports.
    #[error("sample rate {0} Hz is outside the supported {MIN_SAMPLE_RATE}-{MAX_SAMPLE_RATE} Hz")]
    SampleRate(u32),
    /// The sample rate changes inside the stream (a chained stream); one analysis needs one rate.
    #[error("the sample rate changes inside the stream ({0} Hz, then {1} Hz)")]
    SampleRateChange(u32, u32),
    /// A sample is NaN or infinite (possible in float files).
    #[error("sample {0} is not a finite number")]
    NonFinite(u64),
    /// The parameters are inconsistent.
    #[error("invalid analysis parameters: {0}")]
    Params(String),
}

/// How [`analyze`] runs: the parameters and where results are cached.
#[derive(Debug, Clone, Default)]
pub struct AnalyzeOptions {
    /// Analysis parameters (the defaults are the published ones; see `docs/audio.md`).
    pub params: AnalysisParams,
    /// Where the result is cached.
    pub cache: CachePolicy,
}

/// Analyses an audio file, or returns its cached analysis: the cache key is the file's content hash, the analyser
/// version and the parameters, so a renamed or moved file still hits and an edited one does not.
pub fn analyze(path: &Path, options: &AnalyzeOptions) -> Result<MusicAnalysis, AudioError> {
    analyze_cached(path, options).map(|(analysis, _)| analysis)
}

/// [`analyze`], also saying what the cache did.
pub fn analyze_cached(path: &Path, options: &AnalyzeOptions) -> Result<(MusicAnalysis, CacheOutcome), AudioError> {
    options.params.validate()?;
    let Some(dir) = options.cache.dir() else {
        return Ok((analyze_file(path, &options.params)?, CacheOutcome::Off));
    };
    let key = cache::key(path, &options.params)?;
    if let Some(hit) = cache::load(&dir, &key) {
        return Ok((hit, CacheOutcome::Hit(cache::file(&dir, &key))));
    }
    let analysis = analyze_file(path, &options.params)?;
    let outcome = match cache::store(&dir, &key, &analysis) {
        Ok(file) => CacheOutcome::Stored(file),
        Err(e) => CacheOutcome::StoreFailed(format!("{}: {e}", dir.display())),
    };
    Ok((analysis, outcome))
}

/// Analyses an audio file without the cache.
pub fn analyze_file(path: &Path, params: &AnalysisParams) -> Result<MusicAnalysis, AudioError> {
    let file = std::fs::File::open(path)?;
    if file.metadata()?.len() == 0 {
        return Err(AudioError::Empty);
    }
    let ext = path.extension().and_then(|e| e.to_str());
    analyze_media(file, ext, params)
}

/// Analyses audio from any seekable byte source (a file, or bytes in memory with [`std::io::Cursor`]);
/// `extension` (e.g. `"mp3"`) is a hint for the format probe, which also reads the bytes themselves.
pub fn analyze_media<R>(
    source: R,
    extension: Option<&str>,
    params: &AnalysisParams,
) -> Result<MusicAnalysis, AudioError>
where
    R: Read + Seek + Send + Sync + 'static,
{
    params.validate()?;
    let source = Arc::new(Mutex::new(source));
    // The normalisation needs the peak before the spectrum: a first pass finds it (decoding again costs less than
    // holding the signal; a WAV decodes at thousands of times real time).
    let peak = if params.spectrum.peak_normalize {
        let mut peak = 0.0f32;
        decode::decode(Shared(source.clone()), extension, |_, mono| {
            peak = peak_of(mono).max(peak)
        })?;
        peak
    } else {
        1.0
    };
    let mut pipeline: Option<analysis::Pipeline> = None;
    let info = decode::decode(Shared(source), extension, |rate, mono| {
        pipeline
            .get_or_insert_with(|| analysis::Pipeline::new(rate, peak, params))
            .push(mono);
    })?;
    let pipeline = pipeline.unwrap_or_else(|| analysis::Pipeline::new(info.sample_rate, peak, params));
    Ok(pipeline.finish(info.channels, params))
}

/// The largest absolute sample, in eight lanes (a fold through one accumulator runs a comparison at a time).
fn peak_of(samples: &[f32]) -> f32 {
    let max = |m: f32, x: f32| if x.abs() > m { x.abs() } else { m };
    let chunks = samples.chunks_exact(8);
    let tail = chunks.remainder().iter().fold(0.0f32, |m, x| max(m, *x));
    let mut lanes = [0.0f32; 8];
    for c in chunks {
        for i in 0..8 {
            lanes[i] = max(lanes[i], c[i]);
        }
    }
    lanes.iter().fold(tail, |m, x| max(m, *x))
}

/// The index of the first sample that is NaN or infinite, if any; checked 64 at a time, each block without a branch.
pub(crate) fn first_non_finite(samples: &[f32]) -> Option<usize> {
    let bad = |x: &f32| !x.is_finite();
    let mut at = 0;
    for block in samples.chunks(64) {
        if block.iter().fold(false, |b, x| b | bad(x)) {
            return block.iter().position(bad).map(|i| at + i);
        }
        at += block.len();
    }
    None
}

/// One byte source shared by the decoding passes (symphonia takes its source by value).
struct Shared<R>(Arc<Mutex<R>>);

impl<R: Read> Read for Shared<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        self.0
            .lock()
            .map_err(|_| std::io::Error::other("an earlier pass failed"))?
            .read(buf)
    }
}

impl<R: Seek> Seek for Shared<R> {
    fn seek(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
        self.0
            .lock()
            .map_err(|_| std::io::Error::other("an earlier pass failed"))?
            .seek(pos)
    }
}

/// Analyses mono samples in memory (the same code path as a decoded file, so the same samples give the same bits).
pub fn analyze_samples(
    samples: &[f32],
    sample_rate: u32,
    params: &AnalysisParams,
) -> Result<MusicAnalysis, AudioError> {
    params.validate()?;
    decode::check_rate(sample_rate)?;
    if let Some(i) = first_non_finite(samples) {
        return Err(AudioError::NonFinite(i as u64));
    }
    let mut pipeline = analysis::Pipeline::new(sample_rate, peak_of(samples), params);
    // Fed in blocks like a decoder's packets; the framing does not depend on the block size.
    for block in samples.chunks(4096) {
        pipeline.push(block);
    }
    Ok(pipeline.finish(1, params))
}
