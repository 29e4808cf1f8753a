//! Scores the music analysis on every annotated song in `../shared/data` (or the folder given) and prints the
//! F-measures: onsets +-50 ms and beats +-70 ms, one-to-one matching as mir_eval, no beats trimmed.
//!
//! ```sh
//! cargo run --release --example audio_eval [-- DIR] [--json]
//! ```

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use leafsong::audio::{self, AnalysisParams, eval};

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let json = args.iter().any(|a| a == "--json");
    let dir = args
        .iter()
        .find(|a| !a.starts_with("--"))
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data"));
    let songs = eval::find_annotated(&dir);
    if songs.is_empty() {
        eprintln!("audio_eval: no annotated songs under {} (skipped)", dir.display());
        return ExitCode::SUCCESS;
    }
    let params = AnalysisParams::default();
    let mut scores = Vec::new();
    if !json {
        println!(
            "{:<40} {:>8} {:>6} {:>6} {:>6} {:>8} {:>6} {:>6}",
            "song", "analysis", "on P", "on R", "on F", "beats", "beat F", "BPM"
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
                "{:<40} {:>7.3}s {:>6} {:>6} {:>6} {:>8} {:>6} {:>6}",
                name,
                took,
                f(score.onsets.map(|s| s.precision)),
                f(score.onsets.map(|s| s.recall)),
                f(score.onsets.map(|s| s.f_measure)),
                beats,
                f(score.beats.map(|s| s.f_measure)),
                analysis.tempo_bpm().map_or("-".to_string(), |b| format!("{b:.1}")),
            );
        }
        scores.push(score);
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&scores).unwrap_or_default());
    }
    ExitCode::SUCCESS
}
