//! `leafsong analyze AUDIO [--json | --format json|csv|audacity] [--fps N] [--tempo-hint BPM] [--meter N]
//! [--plot out.png] [--cache-dir DIR] [--no-cache]`: the music analysis of one audio file (onsets, beats,
//! downbeats, metre, tempo, loudness and band curves), printed as a summary, as the JSON contract, as per-frame CSV
//! or as an Audacity label track, and charted.

use std::fmt::Write as _;
use std::path::PathBuf;

use clap::{Args, ValueEnum};
use leafsong::audio::{self, AnalyzeOptions, CacheOutcome, CachePolicy, MusicAnalysis};
use serde_json::json;

/// What `--format` prints.
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum OutputFormat {
    /// The JSON contract (as `--json`).
    Json,
    /// One row per video frame (`--fps`): time, loudness, bands, onset strength, and whether a beat, downbeat or
    /// onset falls in the frame.
    Csv,
    /// An Audacity label track (start, end, label; tab-separated) of the events `--labels` names.
    Audacity,
}

/// Which events an Audacity label track holds.
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum Labels {
    /// Beats, labelled with their position in the bar (1 = downbeat) where the downbeats are known.
    Beats,
    /// Downbeats, labelled with their bar number from 1.
    Downbeats,
    /// Onsets, labelled with their strength.
    Onsets,
}

use crate::{Failure, fail};

/// Arguments of `leafsong analyze`.
#[derive(Args)]
pub(crate) struct AnalyzeArgs {
    /// Audio file: WAV, FLAC, MP3, Ogg Vorbis or AAC (M4A/MP4), 8-192 kHz, any number of channels.
    audio: PathBuf,
    /// Print one JSON object: {"duration_s", "tempo_bpm" (median over the song; null without music), "onsets_s",
    /// "beats_s", "downbeats_s", "meter" ("4/4", "3/4", "6/8", ...; null), "tempo_curve" ([[t, bpm], ...] at every
    /// beat interval), "fps", and per video frame "loudness" (dBFS), "bands" and "onset_strength"}.
    #[arg(long, conflicts_with = "format")]
    json: bool,
    /// Output format: json (as --json), csv (one row per video frame) or audacity (a label track).
    #[arg(long, value_enum)]
    format: Option<OutputFormat>,
    /// Events of the Audacity label track.
    #[arg(long, value_enum, default_value = "beats")]
    labels: Labels,
    /// Video frames per second of the curves (loudness, bands, onset strength) in JSON and CSV.
    #[arg(long, value_name = "N", default_value_t = 30.0)]
    fps: f64,
    /// The tempo, where you know it better than the tracker: the tempo prior is centred here, a quarter octave wide,
    /// and the beats keep within 1.15x of the tempo curve (instead of 1.3x).
    #[arg(long, value_name = "BPM")]
    tempo_hint: Option<f64>,
    /// Beats per bar, where you know it (the downbeats then use only this bar length).
    #[arg(long, value_name = "N")]
    meter: Option<usize>,
    /// Write a chart: waveform, onset envelope with onsets, beats, tempo curve.
    #[arg(long, value_name = "OUT.png")]
    plot: Option<PathBuf>,
    /// Cache analyses in this folder (default: the platform cache folder, e.g. ~/.cache/leafsong/audio).
    #[arg(long, value_name = "DIR", conflicts_with = "no_cache")]
    cache_dir: Option<PathBuf>,
    /// Analyse afresh; neither read nor write the cache.
    #[arg(long)]
    no_cache: bool,
}

/// Runs `leafsong analyze`.
pub(crate) fn run(args: AnalyzeArgs) -> Result<(), Failure> {
    let cache = match (&args.cache_dir, args.no_cache) {
        (_, true) => CachePolicy::Off,
        (Some(dir), false) => CachePolicy::Dir(dir.clone()),
        (None, false) => CachePolicy::Platform,
    };
    if !(args.fps.is_finite() && (1.0..=1000.0).contains(&args.fps)) {
        return Err(fail(2, format!("--fps: must be 1-1000, got {}", args.fps)));
    }
    let mut options = AnalyzeOptions {
        cache,
        ..AnalyzeOptions::default()
    };
    if let Some(bpm) = args.tempo_hint {
        options.params = options
            .params
            .with_tempo_hint(bpm)
            .map_err(|e| fail(2, format!("--tempo-hint: {e}")))?;
    }
    if let Some(n) = args.meter {
        if !(1..=16).contains(&n) {
            return Err(fail(2, format!("--meter: must be 1-16 beats per bar, got {n}")));
        }
        options.params.downbeats.beats_per_bar = Some(n);
    }
    // Every analysis error is about the input file (unreadable, not audio, damaged): exit code 2.
    let (analysis, outcome) =
        audio::analyze_cached(&args.audio, &options).map_err(|e| fail(2, format!("{}: {e}", args.audio.display())))?;
    if let CacheOutcome::StoreFailed(why) = &outcome {
        eprintln!("leafsong: warning: the analysis was not cached: {why}");
    }
    let format = if args.json {
        Some(OutputFormat::Json)
    } else {
        args.format
    };
    match format {
        Some(OutputFormat::Json) => println!("{}", contract_json(&analysis, args.fps)),
        Some(OutputFormat::Csv) => print!("{}", frames_csv(&analysis, args.fps)),
        Some(OutputFormat::Audacity) => print!("{}", audacity_labels(&analysis, args.labels)),
        None => print_summary(&args.audio, &analysis, &outcome),
    }
    if let Some(out) = &args.plot {
        let chart = leafsong::plot::analysis::render(&analysis);
        leafsong::plot::save_png(&chart, out).map_err(|e| fail(1, format!("{}: cannot write: {e}", out.display())))?;
        if format.is_none() {
            println!("wrote {}", out.display());
        }
    }
    Ok(())
}

/// The CLI's JSON contract (keep these keys).
fn contract_json(a: &MusicAnalysis, fps: f64) -> serde_json::Value {
    let f = Frames::new(a, fps);
    let bands: Vec<serde_json::Value> = (0..a.bands.values.len())
        .map(|b| {
            json!({
                "from_hz": a.bands.edges_hz[b],
                "to_hz": a.bands.edges_hz.get(b + 1).copied().unwrap_or(a.sample_rate as f64 / 2.0),
                "values": f.band(b),
            })
        })
        .collect();
    json!({
        "duration_s": a.duration,
        "tempo_bpm": a.tempo_bpm(),
        "onsets_s": a.onset_times(),
        "beats_s": a.beats,
        "downbeats_s": a.downbeats,
        "meter": a.meter.map(|m| m.to_string()),
        "tempo_curve": a.beat_tempo_curve().iter().map(|p| [p.time, p.bpm]).collect::<Vec<_>>(),
        "fps": fps,
        "loudness": f.loudness(),
        "bands": bands,
        "onset_strength": f.onset_strength(),
        "sections": audio::sections::find(a, &audio::sections::SectionParams::default()),
    })
}

/// The analysis sampled per video frame: frame k spans [k / fps, (k + 1) / fps).
struct Frames<'a> {
    a: &'a MusicAnalysis,
    fps: f64,
    count: usize,
}

impl<'a> Frames<'a> {
    fn new(a: &'a MusicAnalysis, fps: f64) -> Self {
        Self {
            a,
            fps,
            count: (a.duration * fps).ceil() as usize,
        }
    }

    /// The indices of a series at `rate` per second that fall in frame k (at least the nearest one).
    fn span(&self, k: usize, rate: f64, len: usize) -> std::ops::Range<usize> {
        let lo = ((k as f64 / self.fps * rate).floor() as usize).min(len.saturating_sub(1));
        let hi = (((k + 1) as f64 / self.fps * rate).floor() as usize).clamp(lo + 1, len.max(lo + 1));
        lo..hi.min(len)
    }

    /// Loudness per frame, dBFS, rounded to 0.1 dB (the power mean of the waveform buckets in the frame).
    fn loudness(&self) -> Vec<f64> {
        let rms = &self.a.waveform.rms;
        (0..self.count)
            .map(|k| {
                let s = &rms[self.span(k, self.a.waveform.rate, rms.len())];
                let power = s.iter().map(|r| (*r as f64).powi(2)).sum::<f64>() / s.len().max(1) as f64;
                let db = if power > 1e-12 { 10.0 * power.log10() } else { -120.0 };
                (db * 10.0).round() / 10.0
            })
            .collect()
    }

    /// Band b's level per frame (0..1, the mean of the buckets in the frame), rounded to 0.001.
    fn band(&self, b: usize) -> Vec<f64> {
        let v = &self.a.bands.values[b];
        (0..self.count)
            .map(|k| {
                let s = &v[self.span(k, self.a.bands.rate, v.len())];
                let mean = s.iter().map(|x| *x as f64).sum::<f64>() / s.len().max(1) as f64;
                (mean * 1000.0).round() / 1000.0
            })
            .collect()
    }

    /// Onset strength per frame: the largest envelope value in the frame (so a hit between frames is kept),
    /// rounded to 0.001.
    fn onset_strength(&self) -> Vec<f64> {
        let e = &self.a.onset_envelope;
        (0..self.count)
            .map(|k| {
                let s = &e[self.span(k, 1.0 / self.a.hop, e.len())];
                (s.iter().fold(0.0f64, |m, x| m.max(*x as f64)) * 1000.0).round() / 1000.0
            })
            .collect()
    }

    /// For each frame, whether one of `times` falls in it.
    fn marks(&self, times: &[f64]) -> Vec<bool> {
        let mut out = vec![false; self.count];
        for t in times {
            let k = (t * self.fps).floor();
            if k >= 0.0 && (k as usize) < self.count {
                out[k as usize] = true;
            }
        }
        out
    }
}

/// One CSV row per video frame.
fn frames_csv(a: &MusicAnalysis, fps: f64) -> String {
    let f = Frames::new(a, fps);
    let bands: Vec<Vec<f64>> = (0..a.bands.values.len()).map(|b| f.band(b)).collect();
    let (loud, onset) = (f.loudness(), f.onset_strength());
    let (beats, downs, onsets) = (f.marks(&a.beats), f.marks(&a.downbeats), f.marks(&a.onset_times()));
    let mut out = String::from("frame,time_s,loudness_db");
    for b in 0..bands.len() {
        let to = a
            .bands
            .edges_hz
            .get(b + 1)
            .map_or("nyquist".to_string(), |h| format!("{h:.0}"));
        let _ = write!(out, ",band_{:.0}_{to}_hz", a.bands.edges_hz[b]);
    }
    out.push_str(",onset_strength,beat,downbeat,onset\n");
    for k in 0..f.count {
        let _ = write!(out, "{k},{:.6},{}", k as f64 / fps, loud[k]);
        for b in &bands {
            let _ = write!(out, ",{}", b[k]);
        }
        let flag = |v: bool| if v { 1 } else { 0 };
        let _ = writeln!(
            out,
            ",{},{},{},{}",
            onset[k],
            flag(beats[k]),
            flag(downs[k]),
            flag(onsets[k])
        );
    }
    out
}

/// An Audacity label track: "start<TAB>end<TAB>label" a line, point labels (start = end).
fn audacity_labels(a: &MusicAnalysis, labels: Labels) -> String {
    let mut out = String::new();
    match labels {
        Labels::Beats => {
            // Position in the bar, counted from the last downbeat; "-" before the first one or without downbeats.
            let mut position: Option<usize> = None;
            for b in &a.beats {
                if a.downbeats.contains(b) {
                    position = Some(1);
                } else if let Some(p) = position.as_mut() {
                    *p += 1;
                }
                let label = position.map_or("beat".to_string(), |p| p.to_string());
                let _ = writeln!(out, "{b:.6}\t{b:.6}\t{label}");
            }
        }
        Labels::Downbeats => {
            for (i, d) in a.downbeats.iter().enumerate() {
                let _ = writeln!(out, "{d:.6}\t{d:.6}\tbar {}", i + 1);
            }
        }
        Labels::Onsets => {
            for o in &a.onsets {
                let _ = writeln!(out, "{:.6}\t{:.6}\t{:.3}", o.time, o.time, o.strength);
            }
        }
    }
    out
}

fn print_summary(path: &std::path::Path, a: &MusicAnalysis, outcome: &CacheOutcome) {
    let channels = if a.channels == 1 { "channel" } else { "channels" };
    println!(
        "{}: {:.2} s, {} Hz, {} {channels}",
        path.display(),
        a.duration,
        a.sample_rate,
        a.channels
    );
    println!("onsets: {}", a.onsets.len());
    match a.tempo_bpm() {
        Some(bpm) => {
            let (lo, hi) = a.tempo.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p.bpm), hi.max(p.bpm))
            });
            println!(
                "beats: {}; tempo {bpm:.1} BPM (median; {lo:.1} to {hi:.1} over the song)",
                a.beats.len()
            );
            match a.meter {
                Some(m) => println!("downbeats: {}; meter {m}", a.downbeats.len()),
                None => println!("downbeats: none (fewer than two bars)"),
            }
        }
        None => println!("beats: {}; no tempo (no music found)", a.beats.len()),
    }
    let sections = audio::sections::find(a, &audio::sections::SectionParams::default());
    let list: Vec<String> = sections
        .iter()
        .map(|s| format!("{} {:.1}-{:.1} s", s.label.name(), s.start_s, s.end_s))
        .collect();
    println!("sections: {}", list.join(", "));
    match outcome {
        CacheOutcome::Off => println!("cache: off"),
        CacheOutcome::Hit(p) => println!("cache: hit, {}", p.display()),
        CacheOutcome::Stored(p) => println!("cache: stored, {}", p.display()),
        CacheOutcome::StoreFailed(_) => println!("cache: not stored"),
    }
}
