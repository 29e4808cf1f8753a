//! Posture sheets for `docs/posture.md` (issue 13): all six built-in leaves on one example of each detail kind.
//! The top row is the example's own frames (key postures red); each row below is one leaf posed from one drawing at
//! the same frames, placed at its origin and drawn at the size it is drawn. The last column is the frame where some
//! leaf poses largest. `cargo run --release --example posture_sheets -- DIR` writes `DIR/posture-<example>.png`.

use leafsong::example::builtin;
use leafsong::plot::{posture_grid, save_png};
use leafsong::posture::plausible::extent;
use leafsong::posture::{FitModel, KeyChoice, PostureFit, Retarget};

fn main() {
    let dir = std::path::PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "docs/images".into()));
    let leaves = ["maple", "oak", "ginkgo", "birch", "willow", "elm"];
    for example in [
        "flutter_swoop",
        "tumble_cartoon",
        "spiral_slow",
        "chaotic_wild",
        "none_drift",
    ] {
        let clip = builtin(example).expect("built-in clip");
        let fit = PostureFit::fit(&clip, &KeyChoice::default(), FitModel::Shared).expect("fit");
        let drawings: Vec<_> = leaves
            .iter()
            .map(|l| leafsong::leaf::builtin(l).expect("leaf"))
            .collect();
        let targets: Vec<Retarget> = drawings
            .iter()
            .map(|d| Retarget::from_drawing(&d.points, &d.parts, &clip.rest, &clip.parts, &fit))
            .collect();
        let n = clip.frame_count();
        let columns = 9;
        let mut frames: Vec<usize> = (0..columns).map(|k| k * (n - 1) / (columns - 1)).collect();
        // The frame where some leaf is largest against its drawing.
        let worst = (0..n)
            .max_by(|&a, &b| {
                let g = |f: usize| {
                    drawings
                        .iter()
                        .zip(&targets)
                        .map(|(d, t)| extent(&t.pose(&fit.frames[f])) / extent(&d.points))
                        .fold(0.0, f64::max)
                };
                g(a).total_cmp(&g(b))
            })
            .unwrap_or(0);
        frames.push(worst);
        let rows: Vec<_> = drawings.iter().zip(&targets).collect();
        let title = format!(
            "{example} ({}): {} keys, six leaves posed from one drawing each; last column: largest pose",
            clip.kind.name(),
            fit.keys.len()
        );
        let path = dir.join(format!("posture-{example}.png"));
        save_png(&posture_grid(&title, &clip, &fit, &rows, &frames), &path).expect("write sheet");
        println!(
            "wrote {} (keys {:?}, largest pose at frame {worst})",
            path.display(),
            fit.keys
        );
    }
}
