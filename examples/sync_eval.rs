//! Music sync against the same leaves without it, on every song in the folder given:
//! share of output accents within one frame (30 fps) of a detected beat, playback rates, and the style statistics.
//!
//! ```sh
//! cargo run --release --example sync_eval [-- DIR] [--clips a,b] [--trend NAME] [--no-intensity] [--no-gusts] [--plot DIR] [--json]
//! ```

use std::path::PathBuf;
use std::process::ExitCode;

use leafsong::audio::{self, AnalysisParams};
use leafsong::sync::{MusicSync, Rhythm, SyncOptions, detect};
use leafsong::synth::{SynthOptions, UnitLibrary};
use leafsong::trajectory::{TrendOperator, curve};

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let value = |flag: &str| {
        args.iter()
            .position(|a| a == flag)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let json = args.iter().any(|a| a == "--json");
    let dir = args
        .iter()
        .enumerate()
        .find(|(i, a)| !a.starts_with("--") && (*i == 0 || !args[i - 1].starts_with("--")))
        .map(|(_, a)| PathBuf::from(a));
    let Some(dir) = dir else {
        eprintln!("usage: sync_eval SONGS_DIR [--json] [--clips A,B] [--trend NAME] ...");
        return ExitCode::from(2);
    };
    let clips = value("--clips").unwrap_or_else(|| "flutter_gentle,flutter_sketch,flutter_swoop".into());
    let trend_name = value("--trend").unwrap_or_else(|| "straight".into());
    let Some(trend) = curve::builtin(&trend_name) else {
        eprintln!("sync_eval: no built-in trend `{trend_name}`");
        return ExitCode::FAILURE;
    };
    let drawn = trend.to_path().expect("built-in trends are valid");
    let songs: Vec<PathBuf> = audio::eval::find_annotated(&dir).into_iter().map(|s| s.audio).collect();
    if songs.is_empty() {
        eprintln!("sync_eval: no songs under {} (skipped)", dir.display());
        return ExitCode::SUCCESS;
    }
    let mut rows = Vec::new();
    for song in &songs {
        let analysis = match audio::analyze_file(song, &AnalysisParams::default()) {
            Ok(a) => a,
            Err(e) => {
                eprintln!("sync_eval: {}: {e}", song.display());
                return ExitCode::FAILURE;
            }
        };
        let mut options = SyncOptions::default();
        if args.iter().any(|a| a == "--no-intensity") {
            options.intensity.swing = 0.0;
            options.intensity.gust = 0.0;
        }
        if args.iter().any(|a| a == "--no-gusts") {
            options.intensity.gust = 0.0;
        }
        let sync = MusicSync::new(Rhythm::from_analysis(&analysis), options);
        // Leaves spawned every 1.5 s over the first half of the song, so their plans cover it.
        let starts: Vec<f64> = (0..)
            .map(|k| k as f64 * 1.5)
            .take_while(|t| *t < 0.5 * analysis.duration)
            .collect();
        for name in clips.split(',') {
            let Some(clip) = leafsong::example::builtin(name) else {
                eprintln!("sync_eval: no built-in clip `{name}`");
                return ExitCode::FAILURE;
            };
            let lib = UnitLibrary::new(clip, TrendOperator::default()).expect("built-in clips plan");
            let e = detect::evaluate(&lib, &drawn, &sync, &SynthOptions::default(), &starts, 30.0).expect("plans");
            if let Some(dir) = value("--plot") {
                // The first leaf with and without sync, on the same chart layout.
                let track = leafsong::synth::TrendTrack::new(&drawn, &lib);
                let edits = leafsong::synth::Edits::default();
                let o = SynthOptions::default();
                let synced = sync.plan(&lib, &track, &o, &edits, 0.0).expect("plans");
                let plain = lib.plan(&track, &o, &edits).expect("plans");
                let stem = song
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_default();
                for (tag, plan) in [("sync", &synced), ("plain", &plain)] {
                    let found = detect::output_accents(&lib, plan, 30.0);
                    let pm = leafsong::plot::sync_chart(&lib, plan, &sync.rhythm, 0.0, &found, 1.0 / 30.0);
                    let out = PathBuf::from(&dir).join(format!("sync-{stem}-{name}-{tag}.png"));
                    if let Err(e) = leafsong::plot::save_png(&pm, &out) {
                        eprintln!("sync_eval: {}: {e}", out.display());
                        return ExitCode::FAILURE;
                    }
                }
            }
            let song_name = song
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            rows.push((song_name, name.to_string(), e));
        }
    }
    if json {
        let v: Vec<_> = rows
            .iter()
            .map(|(s, c, e)| serde_json::json!({"song": s, "clip": c, "evaluation": e}))
            .collect();
        println!("{}", serde_json::to_string_pretty(&v).unwrap_or_default());
        return ExitCode::SUCCESS;
    }
    println!(
        "{:<18} {:<15} {:>7} {:>7} {:>6} {:>11} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8}",
        "song",
        "clip",
        "accents",
        "on beat",
        "plain",
        "|ln r|",
        "rate lo",
        "rate hi",
        "trend",
        "plain",
        "swing",
        "plain"
    );
    for (s, c, e) in &rows {
        println!(
            "{:<18} {:<15} {:>7} {:>6.1}% {:>5.1}% {:>11.3} {:>8.3} {:>8.3} {:>8.3} {:>8.3} {:>8.3} {:>8.3}  swings/len {:.3} vs {:.3}",
            s,
            c,
            e.synced.accents,
            100.0 * e.synced.share(),
            100.0 * e.plain.share(),
            e.synced.mean_abs_ln_rate,
            e.synced.rate_min,
            e.synced.rate_max,
            e.synced_style.trend_mean,
            e.plain_style.trend_mean,
            e.synced_style.swing_amplitude,
            e.plain_style.swing_amplitude,
            e.synced_style.swings_per_length,
            e.plain_style.swings_per_length,
        );
    }
    ExitCode::SUCCESS
}
