//! Music sync on a seeded tempo sweep (`leafsong::sync::sweep::tempo_sweep`): every example with swings, on every
//! song, on a vertical and a slanted trend. For each: visible turns on the beat grid (beat or half beat) and on
//! beats, visible turns per planned accent, mean |ln rate| and the rate range.
//!
//! With `--audio` the songs are the sweep's tempos rendered as generated music and analysed
//! (`sweep::audio_sweep`): sync plans on the analyser's beats and is scored on the beats as played.
//!
//! ```sh
//! cargo run --release --example sync_sweep [-- --seed N] [--examples a,b] [--seconds S] [--audio]
//! ```

use leafsong::example::{self, DetailKind};
use leafsong::prelude::*;
use leafsong::sync::{MusicSync, SyncOptions, detect, sweep};
use leafsong::synth::eval::trend_set;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let value = |flag: &str| {
        args.iter()
            .position(|a| a == flag)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let seed: u64 = value("--seed").and_then(|v| v.parse().ok()).unwrap_or(1);
    let seconds: f64 = value("--seconds").and_then(|v| v.parse().ok()).unwrap_or(40.0);
    let only = value("--examples");
    // (name, the rhythm sync plans on, the beats it is scored on)
    let songs: Vec<(String, leafsong::sync::Rhythm, Vec<f64>)> = if args.iter().any(|a| a == "--audio") {
        sweep::audio_sweep(seed, seconds, 22_050)
            .expect("generated songs analyse")
            .into_iter()
            .map(|s| {
                // The tempo the analyser heard, beside the name: a tracker locked to twice or half the tempo puts
                // the leaves' accents on half beats (or every other beat) of the music as played.
                let heard = 60.0 / s.rhythm.beat_period();
                (format!("{} (heard {heard:.0})", s.name), s.rhythm, s.played)
            })
            .collect()
    } else {
        sweep::tempo_sweep(seed, seconds)
            .into_iter()
            .map(|s| {
                let beats = s.rhythm.beats.clone();
                (s.name, s.rhythm, beats)
            })
            .collect()
    };
    println!("| example | trend | song | on grid | on beats | visible / planned | mean abs ln r | rates |");
    println!("|---|---|---|---|---|---|---|---|");
    let (mut total, mut passed) = (0, 0);
    for name in example::builtin_names() {
        if only.as_ref().is_some_and(|o| !o.split(',').any(|n| n == name)) {
            continue;
        }
        let clip = example::builtin(name).expect("built-in");
        if clip.kind == DetailKind::None {
            continue;
        }
        let lib = UnitLibrary::new(clip, TrendOperator::default()).expect("built-in clips plan");
        let trends = trend_set(lib.leaf_length(), 40.0, seed);
        for t in trends.iter().filter(|t| t.name == "vertical" || t.name == "slant") {
            let drawn = t.curve.to_path().expect("valid trend");
            for (song, rhythm, beats) in &songs {
                let sync = MusicSync::new(rhythm.clone(), SyncOptions::default());
                let starts: Vec<f64> = (0..)
                    .map(|k| k as f64 * 2.0)
                    .take_while(|&x| x < 0.5 * seconds)
                    .collect();
                let options = SynthOptions {
                    seed,
                    ..SynthOptions::default()
                };
                let e = detect::evaluate_on(&lib, &drawn, &sync, &options, &starts, 30.0, beats).expect("plans");
                let r = &e.synced;
                let ok = r.grid_share() >= 0.9
                    && r.share() >= 0.6
                    && r.visible_per_planned() >= 0.7
                    && r.mean_abs_ln_rate <= 0.15
                    && r.rate_min >= 0.7 - 1e-9
                    && r.rate_max <= 1.4 + 1e-9;
                total += 1;
                passed += ok as usize;
                println!(
                    "| {name} | {} | {} | {:.0}% | {:.0}% | {:.2} | {:.3} | {:.2}-{:.2} |{}",
                    t.name,
                    song,
                    100.0 * r.grid_share(),
                    100.0 * r.share(),
                    r.visible_per_planned(),
                    r.mean_abs_ln_rate,
                    r.rate_min,
                    r.rate_max,
                    if ok { "" } else { " MISS" }
                );
            }
        }
    }
    println!("\n{passed} of {total} pass (seed {seed}, {seconds} s songs)");
}
