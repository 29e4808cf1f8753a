//! Compares the paper's greedy matcher with the global beam search on every sketch example and built-in trend: the
//! numbers behind `docs/synthesis.md`. `cargo run --release --example compare_modes [lambda...]`.

use leafsong::example;
use leafsong::prelude::*;
use leafsong::trajectory::curve;

fn main() {
    let lambdas: Vec<f64> = std::env::args().skip(1).filter_map(|a| a.parse().ok()).collect();
    let mut defaults = SynthOptions::default();
    if let Some(b) = std::env::var("BEAM").ok().and_then(|b| b.parse().ok()) {
        defaults.beam_width = b;
    }
    let mut configs = vec![(
        "paper".to_string(),
        SynthOptions {
            mode: MatchMode::Paper,
            ..defaults.clone()
        },
    )];
    if lambdas.is_empty() {
        configs.push((format!("global (lambda {})", defaults.lambda), defaults.clone()));
    }
    for l in lambdas {
        configs.push((
            format!("global (lambda {l})"),
            SynthOptions {
                lambda: l,
                ..defaults.clone()
            },
        ));
    }
    println!(
        "| example | trend | mode | trend mean | trend max | seams flagged | seam posture | longest run | swing amp (example) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    let mut totals = vec![(0.0, 0.0, 0.0, 0usize); configs.len()];
    for name in example::SKETCH_NAMES {
        let lib = UnitLibrary::new(example::builtin(name).unwrap(), TrendOperator::default()).unwrap();
        for trend_name in curve::BUILTIN_NAMES {
            let drawn = curve::builtin(trend_name).unwrap().to_path().unwrap();
            let track = TrendTrack::new(&drawn, &lib);
            for (k, (label, opts)) in configs.iter().enumerate() {
                let plan = lib.plan(&track, opts, &Edits::default()).unwrap();
                let m = Metrics::measure(&lib, &plan, &drawn);
                println!(
                    "| {name} | {trend_name} | {label} | {:.3} | {:.3} | {:.0}% | {:.3} | {} | {:.2} ({:.2}) |",
                    m.trend_mean,
                    m.trend_max,
                    100.0 * m.seams_flagged,
                    m.seam_mean.posture,
                    m.longest_run,
                    m.detail.swing_amplitude,
                    m.example_detail.swing_amplitude
                );
                totals[k].0 += m.trend_mean;
                totals[k].1 += m.trend_max;
                totals[k].2 += m.seams_flagged;
                totals[k].3 += 1;
            }
        }
    }
    println!();
    for ((label, _), (mean, max, flagged, n)) in configs.iter().zip(totals) {
        let n = n as f64;
        println!(
            "{label}: mean trend {:.3}, mean trend max {:.3}, seams flagged {:.0}%",
            mean / n,
            max / n,
            100.0 * flagged / n
        );
    }
}
