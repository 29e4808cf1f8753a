//! Residuals of the paper and shared-affine posture fits on every built-in clip, and the keys chosen: the table
//! in `docs/posture.md`. `cargo run --release --example posture_fits`.

use leafsong::example::{builtin, builtin_names};
use leafsong::posture::{FitModel, KeyChoice, PostureFit};

fn main() {
    println!("| clip | M | paper mean | paper max | shared mean | shared max | auto M (shared) | auto mean |");
    println!("|---|---|---|---|---|---|---|---|");
    for name in builtin_names() {
        let clip = builtin(name).unwrap();
        for m in [3, 6] {
            let paper = PostureFit::fit(&clip, &KeyChoice::Count(m), FitModel::Paper).unwrap();
            let shared = PostureFit::fit(&clip, &KeyChoice::Count(m), FitModel::Shared).unwrap();
            let auto = PostureFit::fit(&clip, &KeyChoice::default(), FitModel::Shared).unwrap();
            println!(
                "| {name} | {} | {:.2e} | {:.2e} | {:.2e} | {:.2e} | {} | {:.2e} |",
                paper.keys.len(),
                paper.mean_residual(),
                paper.max_residual(),
                shared.mean_residual(),
                shared.max_residual(),
                auto.keys.len(),
                auto.mean_residual()
            );
        }
    }
}
