//! Scores the trend operators on sketch clips whose true drift is known: RMS distance, in leaf lengths, between
//! the extracted trend and the drift the clip was built on. `cargo run --release --example trend_operators`.

use leafsong::example::{DetailKind, Sketch};
use leafsong::trend::{TrendOperator, dominant_period};

fn main() {
    let kinds = DetailKind::ALL;
    print!("| operator |");
    for k in kinds {
        print!(" {} |", k.name());
    }
    println!(" mean |");
    println!("|---|{}---|", "---|".repeat(kinds.len()));
    for (name, op) in TrendOperator::candidates() {
        print!("| {name} |");
        let mut sum = 0.0;
        for kind in kinds {
            let e = leafsong::example::sketch::score_on_sketch(&Sketch::of_kind(kind), op);
            sum += e;
            print!(" {e:.3} |");
        }
        println!(" {:.3} |", sum / kinds.len() as f64);
    }
    let periods: Vec<String> = kinds
        .iter()
        .map(|k| {
            let s = Sketch::of_kind(*k);
            let p = dominant_period(&s.build().clip.origins()).map_or(f64::NAN, |p| p / s.fps);
            format!("{} {:.2} s (built {:.2} s)", k.name(), p, s.period)
        })
        .collect();
    println!("\ndominant periods found: {}", periods.join(", "));
}
