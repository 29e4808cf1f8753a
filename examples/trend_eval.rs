//! Every example (library clips and sketches) on every trend of a seeded evaluation set
//! (`leafsong::synth::eval::trend_set`): trend fidelity, end gap and detail kept, against the goals.
//!
//! ```sh
//! cargo run --release --example trend_eval [-- --seed N] [--placement trend|upright|rigid] [--height H]
//! ```

use leafsong::example;
use leafsong::prelude::*;
use leafsong::synth::eval::{TrendGoals, trend_set};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let value = |flag: &str| {
        args.iter()
            .position(|a| a == flag)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let seed: u64 = value("--seed").and_then(|v| v.parse().ok()).unwrap_or(1);
    let height: f64 = value("--height").and_then(|v| v.parse().ok()).unwrap_or(40.0);
    let placement = match value("--placement").as_deref() {
        Some("upright") => Placement::Upright,
        Some("rigid") => Placement::Rigid,
        _ => Placement::Trend,
    };
    let only = value("--examples");
    let goals = TrendGoals::default();
    println!("| example | trend | trend mean | end gap | swing (example) | swings/leaf (example) | misses |");
    println!("|---|---|---|---|---|---|---|");
    let (mut total, mut passed) = (0, 0);
    for name in example::builtin_names() {
        if only.as_ref().is_some_and(|o| !o.split(',').any(|n| n == name)) {
            continue;
        }
        let clip = example::builtin(name).expect("built-in");
        let lib = UnitLibrary::new(clip, TrendOperator::default()).expect("built-in clips plan");
        for t in trend_set(lib.leaf_length(), height, seed) {
            let drawn = t.curve.to_path().expect("valid trend");
            let track = TrendTrack::new(&drawn, &lib);
            let options = SynthOptions {
                placement,
                seed,
                lambda: value("--lambda").and_then(|v| v.parse().ok()).unwrap_or(0.02),
                variety: value("--variety").and_then(|v| v.parse().ok()).unwrap_or(0.01),
                ..SynthOptions::default()
            };
            let plan = lib.plan(&track, &options, &Edits::default()).expect("plans");
            let m = Metrics::measure(&lib, &plan, &drawn);
            if std::env::var("DEBUG").is_ok_and(|d| d == format!("{name}/{}", t.name)) {
                for (i, u) in plan.units(&lib).enumerate() {
                    let (d0, o0) = plan.unit_point(&lib, i, u.example_start as f64);
                    eprintln!(
                        "src {} m {} arc {:.2}+{:.2} shift {:.2?} start {:.2?} d0 {:.2?} detail {:.2?}",
                        u.source,
                        u.mirrored,
                        u.arc_start,
                        u.arc_len,
                        u.shift,
                        o0,
                        d0,
                        o0 - d0
                    );
                }
                eprintln!("track len {:.2} leaf {:.3}", track.length(), lib.leaf_length());
            }
            let misses = goals.misses(&m);
            // The smoothing's own bias: D itself, sampled where the leaf is along it, smoothed the same way.
            let fps = lib.trajectory.fps;
            let n = (plan.nominal_duration * fps) as usize + 1;
            let on_d: Vec<DVec2> = (0..n)
                .map(|k| {
                    let (i, f) = plan.locate(&lib, plan.output_time(k as f64 / fps));
                    plan.unit_point(&lib, i, f).0
                })
                .collect();
            let sm = lib.trajectory.operator.extract(&on_d, lib.swing_frames);
            let floor = sm.iter().map(|p| drawn.distance_to(*p)).sum::<f64>() / sm.len() as f64 / lib.leaf_length();
            total += 1;
            passed += misses.is_empty() as usize;
            println!(
                "| {name} | {} | {:.3} (floor {floor:.3}) | {:.2} | {:.2} ({:.2}) | {:.3} ({:.3}) | {} |",
                t.name,
                m.trend_mean,
                m.end_gap,
                m.detail.swing_amplitude,
                m.example_detail.swing_amplitude,
                m.detail.swings_per_length,
                m.example_detail.swings_per_length,
                if misses.is_empty() {
                    "-".to_string()
                } else {
                    misses.join("; ")
                }
            );
        }
    }
    println!("\n{passed} of {total} pass (placement {placement:?}, seed {seed}, height {height})");
}

#[allow(dead_code)]
fn debug() {}
