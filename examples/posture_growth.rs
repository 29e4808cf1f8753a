//! Plausibility of the posture fits on every built-in clip and every built-in leaf (issue 13): the fit's residual and
//! key count, the example's own growth over its rest shape, the fitted affine's largest stretch, the frame-to-frame
//! jump of weights and affines, and each leaf's largest posed extent over its drawing against the bound
//! max(1.2, 1.05 x the example's own growth). The table in `docs/posture.md`.
//! `cargo run --release --example posture_growth`.

use leafsong::example::{builtin, builtin_names};
use leafsong::posture::plausible::{PostureReport, report};
use leafsong::posture::{FitModel, KeyChoice, PostureFit, Retarget};

fn main() {
    let leaves = ["maple", "oak", "ginkgo", "birch", "willow", "elm"];
    println!(
        "| clip | M | mean residual | max residual | own growth | bound | stretch (max sigma) | weight jump (median / max) | pose jump (fit / data) | worst leaf | leaf growth | midrib | width/length |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut failures = 0;
    for name in builtin_names() {
        let clip = builtin(name).expect("built-in clip");
        let fit = PostureFit::fit(&clip, &KeyChoice::default(), FitModel::Shared).expect("fit");
        let mut worst: Option<(&str, PostureReport)> = None;
        for leaf in leaves {
            let drawing = leafsong::leaf::builtin(leaf).expect("built-in leaf");
            let target = Retarget::from_drawing(&drawing.points, &drawing.parts, &clip.rest, &clip.parts, &fit);
            let r = report(&clip, &fit, &target, &drawing.points, &drawing.parts);
            if r.growth > r.bound || (r.midrib_ratio - 1.0).abs() > 0.1 || (r.aspect_ratio - 1.0).abs() > 0.1 {
                failures += 1;
                eprintln!("{name} x {leaf}: {r:?}");
            }
            if worst
                .as_ref()
                .is_none_or(|(_, w)| r.growth / r.bound > w.growth / w.bound)
            {
                worst = Some((leaf, r));
            }
        }
        let Some((leaf, r)) = worst else { continue };
        println!(
            "| {name} | {} | {:.4} | {:.4} | {:.2} | {:.2} | {:.2} | {:.3} / {:.3} | {:.3} / {:.3} | {leaf} | {:.2} | {:.3} | {:.3} |",
            fit.keys.len(),
            fit.mean_residual(),
            fit.max_residual(),
            r.own_growth,
            r.bound,
            r.stretch,
            r.jump_weights_median,
            r.jump_weights,
            r.jump_pose,
            r.jump_data,
            r.growth,
            r.midrib_ratio,
            r.aspect_ratio,
        );
    }
    println!("\n{failures} clip x leaf pairs outside a goal");
}
