//! Scores the music analysis on every annotated song in the folder given (songs with onset and beat annotations)
//! and prints the F-measures: onsets +-50 ms and beats +-70 ms, one-to-one matching as mir_eval, no beats trimmed.
//!
//! ```sh
//! cargo run --release --example audio_eval [-- DIR] [--json]
//! AUDIO_EVAL_ONSETS=superflux cargo run --release --example audio_eval   # the onsets before the slow flux
//! cargo run --release --example audio_eval -- --generated SEED [SEED ...]
//! ```
//!
//! `--generated` renders the generated songs of `audio::testsong` with each seed instead (the hard songs with tempo
//! steps, rubato, a break and texture changes, and steady songs in 3/4, 4/4 and 6/8 with and without accented
//! downbeats, and the soft-onset songs of legato strings, flute and pads; `AUDIO_EVAL_SOFT_ONLY=1` for those
//! alone, `AUDIO_EVAL_NOISE=0.03` to change their noise; `AUDIO_EVAL_FLOOR_MARGIN=0` for the onsets before the
//! noise-floor margin) and prints, per song, onset F, beat F overall and its lowest 15 s window, and downbeat F.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use leafsong::audio::{self, AnalysisParams, eval};

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let json = args.iter().any(|a| a == "--json");
    if let Some(at) = args.iter().position(|a| a == "--generated") {
        let seeds: Vec<u64> = args[at + 1..].iter().filter_map(|s| s.parse().ok()).collect();
        return generated(&seeds);
    }
    let Some(dir) = args.iter().find(|a| !a.starts_with("--")).map(PathBuf::from) else {
        eprintln!("usage: audio_eval DATA_DIR [--json] | --generated SEED...");
        return ExitCode::from(2);
    };
    let songs = eval::find_annotated(&dir);
    if songs.is_empty() {
        eprintln!("audio_eval: no annotated songs under {} (skipped)", dir.display());
        return ExitCode::SUCCESS;
    }
    let mut params = AnalysisParams::default();
    if std::env::var("AUDIO_EVAL_ONSETS").as_deref() == Ok("superflux") {
        params = superflux_onsets(params);
    }
    params = floor_margin(params);
    let mut scores = Vec::new();
    if !json {
        println!(
            "{:<40} {:>8} {:>6} {:>6} {:>6} {:>8} {:>6} {:>6} {:>6}",
            "song", "analysis", "on P", "on R", "on F", "beats", "beat F", "BPM", "meter"
        );
    }
    for song in &songs {
        let start = Instant::now();
        let analysis = match audio::analyze_file(&song.audio, &params) {
            Ok(a) => a,
            Err(e) => {
                eprintln!("audio_eval: {}: {e}", song.audio.display());
                return ExitCode::from(2);
            }
        };
        let took = start.elapsed().as_secs_f64();
        let score = match eval::score(song, &analysis) {
            Ok(s) => s,
            Err(e) => {
                eprintln!("audio_eval: {e}");
                return ExitCode::from(2);
            }
        };
        if !json {
            let name = song
                .audio
                .strip_prefix(&dir)
                .unwrap_or(&song.audio)
                .display()
                .to_string();
            let f = |s: Option<f64>| s.map_or("-".to_string(), |v| format!("{v:.3}"));
            let beats = score
                .beats
                .map_or("-".to_string(), |b| format!("{}/{}", b.estimated, b.reference));
            println!(
                "{:<40} {:>7.3}s {:>6} {:>6} {:>6} {:>8} {:>6} {:>6} {:>6}",
                name,
                took,
                f(score.onsets.map(|s| s.precision)),
                f(score.onsets.map(|s| s.recall)),
                f(score.onsets.map(|s| s.f_measure)),
                beats,
                f(score.beats.map(|s| s.f_measure)),
                analysis.tempo_bpm().map_or("-".to_string(), |b| format!("{b:.1}")),
                analysis.meter.map_or("-".to_string(), |m| m.to_string()),
            );
            if std::env::var_os("AUDIO_EVAL_DOWNBEATS").is_some() {
                let d: Vec<String> = analysis.downbeats.iter().map(|t| format!("{t:.2}")).collect();
                println!("    downbeats: {}", d.join(" "));
            }
        }
        if std::env::var_os("AUDIO_EVAL_WINDOWS").is_some()
            && let Some(Ok(truth)) = song.beats.as_deref().map(eval::read_annotations)
        {
            let far = |a: &[f64], b: &[f64]| -> Vec<String> {
                a.iter()
                    .filter(|t| b.iter().all(|u| (*t - u).abs() > eval::BEAT_WINDOW))
                    .map(|t| format!("{t:.3}"))
                    .collect()
            };
            println!("    missed beats: {:?}", far(&truth, &analysis.beats));
            println!("    extra beats: {:?}", far(&analysis.beats, &truth));
        }
        scores.push(score);
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&scores).unwrap_or_default());
    }
    ExitCode::SUCCESS
}

/// `AUDIO_EVAL_ONSETS=superflux`: onsets as before issue 16's soft-onset work, picked on SuperFlux's 2-frame
/// envelope with the fixed threshold only (for before/after figures from one build).
fn superflux_onsets(mut params: AnalysisParams) -> AnalysisParams {
    params.spectrum.slow_diff_s = 2.0 / params.spectrum.fps;
    params.peaks.noise_floor = 0.0;
    params.peaks.floor_margin_db = 0.0;
    params
}

/// `AUDIO_EVAL_FLOOR_MARGIN=DB`: the noise-floor margin of the onsets (`PeakParams::floor_margin_db`; 0 is the
/// analysis before it).
fn floor_margin(mut params: AnalysisParams) -> AnalysisParams {
    if let Some(db) = std::env::var("AUDIO_EVAL_FLOOR_MARGIN")
        .ok()
        .and_then(|v| v.parse().ok())
    {
        params.peaks.floor_margin_db = db;
    }
    params
}

/// Scores the generated songs of every seed (with `AUDIO_EVAL_TRACKER=dp`, the dynamic-programming tracker).
fn generated(seeds: &[u64]) -> ExitCode {
    use audio::testsong::{self, Meter};
    let mut params = AnalysisParams::default();
    if std::env::var("AUDIO_EVAL_TRACKER").as_deref() == Ok("dp") {
        params.beats.tracker = audio::BeatTracker::Dp;
    }
    if std::env::var("AUDIO_EVAL_ONSETS").as_deref() == Ok("superflux") {
        params = superflux_onsets(params);
    }
    params = floor_margin(params);
    println!(
        "{:<28} {:>6} {:>7} {:>7} {:>8} {:>7} {:>6} {:>8}",
        "song", "seed", "on F", "beat F", "min 15s", "down F", "meter", "analysis"
    );
    for &seed in seeds {
        let mut plans = Vec::new();
        for bpm in [92.0, 128.0] {
            plans.push((format!("hard_{bpm}"), testsong::hard_plan(seed, bpm)));
        }
        for bpm in [84.0, 116.0] {
            let mut plan = testsong::soft_plan(seed, bpm);
            if let Some(noise) = std::env::var("AUDIO_EVAL_NOISE").ok().and_then(|v| v.parse().ok()) {
                plan.noise = noise;
            }
            plans.push((format!("soft_{bpm}"), plan));
        }

        for (meter, name, bpm) in [
            (Meter::ThreeFour, "3/4", 132.0),
            (Meter::FourFour, "4/4", 104.0),
            (Meter::SixEight, "6/8", 84.0),
        ] {
            for accented in [true, false] {
                let label = format!("{name}_{}", if accented { "accented" } else { "harmony" });
                plans.push((label, testsong::meter_plan(seed, meter, bpm, accented)));
            }
        }
        for (meter, name, bpm) in [(Meter::FourFour, "4/4", 112.0), (Meter::ThreeFour, "3/4", 120.0)] {
            let plan = testsong::SongPlan {
                anticipated: true,
                ..testsong::meter_plan(seed, meter, bpm, false)
            };
            plans.push((format!("{name}_anticipated"), plan));
        }
        if std::env::var_os("AUDIO_EVAL_SOFT_ONLY").is_some() {
            plans.retain(|(label, _)| label.starts_with("soft"));
        }
        for (label, plan) in plans {
            let song = testsong::render(&plan, 44_100);
            let start = Instant::now();
            let a = match audio::analyze_samples(&song.mono, song.rate, &params) {
                Ok(a) => a,
                Err(e) => {
                    eprintln!("audio_eval: {label}: {e}");
                    return ExitCode::from(2);
                }
            };
            let took = start.elapsed().as_secs_f64();
            let on = eval::f_measure(&song.onsets, &a.onset_times(), eval::ONSET_WINDOW);
            let beat = eval::f_measure(&song.beats, &a.beats, eval::BEAT_WINDOW);
            let end = song.mono.len() as f64 / song.rate as f64;
            let windows = eval::windowed_f_measure(&song.beats, &a.beats, eval::BEAT_WINDOW, 15.0, end);
            let min = windows.iter().map(|(_, s)| s.f_measure).fold(1.0, f64::min);
            let down = eval::f_measure(&song.downbeats, &a.downbeats, eval::BEAT_WINDOW);
            let meter = a.meter.map_or("-".to_string(), |m| m.to_string());
            println!(
                "{:<28} {:>6} {:>7.3} {:>7.3} {:>8.3} {:>7.3} {:>6} {:>7.3}s",
                label, seed, on.f_measure, beat.f_measure, min, down.f_measure, meter, took
            );
            if std::env::var_os("AUDIO_EVAL_WINDOWS").is_some() {
                for (t, s) in &windows {
                    println!(
                        "    {t:>5.0} s: F {:.3} ({} est / {} ref)",
                        s.f_measure, s.estimated, s.reference
                    );
                }
            }
        }
    }
    ExitCode::SUCCESS
}
