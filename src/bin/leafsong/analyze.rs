//! `leafsong analyze AUDIO [--json] [--plot out.png] [--cache-dir DIR] [--no-cache]`: the music analysis of one
//! audio file (onsets, beats, tempo), printed as a summary or as the JSON contract, and charted.

use std::path::PathBuf;

use clap::Args;
use leafsong::audio::{self, AnalyzeOptions, CacheOutcome, CachePolicy, MusicAnalysis};
use serde_json::json;

use crate::{Failure, fail};

/// Arguments of `leafsong analyze`.
#[derive(Args)]
pub(crate) struct AnalyzeArgs {
    /// Audio file: WAV, FLAC, MP3 or Ogg Vorbis, 8-192 kHz, any number of channels.
    audio: PathBuf,
    /// Print one JSON object: {"duration_s", "tempo_bpm" (median over the song; null without music), "onsets_s",
    /// "beats_s"}.
    #[arg(long)]
    json: bool,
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
    let options = AnalyzeOptions {
        cache,
        ..AnalyzeOptions::default()
    };
    // Every analysis error is about the input file (unreadable, not audio, damaged): exit code 2.
    let (analysis, outcome) =
        audio::analyze_cached(&args.audio, &options).map_err(|e| fail(2, format!("{}: {e}", args.audio.display())))?;
    if let CacheOutcome::StoreFailed(why) = &outcome {
        eprintln!("leafsong: warning: the analysis was not cached: {why}");
    }
    if args.json {
        println!("{}", contract_json(&analysis));
    } else {
        print_summary(&args.audio, &analysis, &outcome);
    }
    if let Some(out) = &args.plot {
        let chart = audio::chart::render(&analysis);
        leafsong::plot::save_png(&chart, out).map_err(|e| fail(1, format!("{}: cannot write: {e}", out.display())))?;
        if !args.json {
            println!("wrote {}", out.display());
        }
    }
    Ok(())
}

/// The CLI's JSON contract (keep these keys).
fn contract_json(a: &MusicAnalysis) -> serde_json::Value {
    json!({
        "duration_s": a.duration,
        "tempo_bpm": a.tempo_bpm(),
        "onsets_s": a.onset_times(),
        "beats_s": a.beats,
    })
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
        }
        None => println!("beats: {}; no tempo (no music found)", a.beats.len()),
    }
    match outcome {
        CacheOutcome::Off => println!("cache: off"),
        CacheOutcome::Hit(p) => println!("cache: hit, {}", p.display()),
        CacheOutcome::Stored(p) => println!("cache: stored, {}", p.display()),
        CacheOutcome::StoreFailed(_) => println!("cache: not stored"),
    }
}
