//! The APW 2005 plate's regimes across I*: omega reversals, their spacing and regularity, net turns.
//! `cargo run --release --example plate_regimes` (the table in docs/library.md).

use leafsong::example::physics::{Plate, PlateState, omega_reversals};

fn main() {
    let h = 0.005;
    println!("| I* | omega reversals (t 150-300) | mean gap | gap spread | turns | regime |");
    println!("|---|---|---|---|---|---|");
    for inertia in [0.2, 0.6, 1.0, 1.1, 1.2, 1.3, 1.35, 1.4, 1.6, 2.0, 2.4] {
        let states = Plate { inertia }.simulate(PlateState::released(0.2), h, 60_000);
        let late = &states[30_000..];
        let rev = omega_reversals(late, h);
        let gaps: Vec<f64> = rev.windows(2).map(|w| w[1] - w[0]).collect();
        let n = gaps.len().max(1) as f64;
        let mean = gaps.iter().sum::<f64>() / n;
        let sd = (gaps.iter().map(|g| (g - mean).powi(2)).sum::<f64>() / n).sqrt();
        let turns = (late[late.len() - 1].theta - late[0].theta) / std::f64::consts::TAU;
        let regime = if rev.is_empty() {
            "tumble"
        } else if sd / mean < 0.01 {
            "periodic flutter"
        } else {
            "irregular"
        };
        println!(
            "| {inertia} | {} | {mean:.2} | {:.1}% | {turns:.1} | {regime} |",
            rev.len(),
            100.0 * sd / mean.max(1e-12)
        );
    }
}
