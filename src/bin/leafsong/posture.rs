//! `leafsong posture`: fit an example's postures (key postures, per-frame affines and weights, eq. 3), print them or
//! their JSON, and draw the sheet of a leaf retargeted onto them.

use std::path::{Path, PathBuf};

use clap::Args;
use leafsong::posture::{FitModel, KeyChoice, PostureFit, Retarget};
use leafsong::{example, leaf, plot};
use serde_json::json;

use super::{Failure, fail};

/// Options of `posture`.
#[derive(Args, Clone)]
pub struct PostureArgs {
    /// Example clip: a built-in name, or a clip file (a name with a folder or an extension).
    #[arg(long, default_value = "flutter_sketch")]
    pub example: String,
    /// Number of key postures, chosen greedily: the frame nearest the rest shape, then each time the frame the keys
    /// so far fit worst (default: as many as the residual knee asks for, at most 10).
    #[arg(long, conflicts_with = "key_frames")]
    pub keys: Option<usize>,
    /// Key postures at these frames, comma-separated.
    #[arg(long, value_delimiter = ',')]
    pub key_frames: Option<Vec<usize>>,
    /// Model: shared (Bregler's shared affine, fitted jointly) or paper (eq. 6 per key, then the QP).
    #[arg(long, value_enum, default_value_t = FitModel::default())]
    pub fit: FitModel,
    /// Print one JSON object (keys, frames with t, weights, affines, residual).
    #[arg(long)]
    pub json: bool,
    /// Leaf to retarget onto: a built-in drawing (maple, oak, ginkgo, birch, willow, elm) or a drawing file (RON or
    /// SVG).
    #[arg(long)]
    pub leaf: Option<String>,
    /// Write the posture sheet: example frames above (keys in red), the retargeted leaf below.
    #[arg(long, requires = "leaf")]
    pub sheet: Option<PathBuf>,
}

/// Runs `posture`.
pub fn run(a: PostureArgs) -> Result<(), Failure> {
    let PostureArgs {
        example,
        keys,
        key_frames,
        fit,
        json,
        leaf: leaf_name,
        sheet,
    } = a;
    let clip = example::load_named(&example, Path::new("."))?;
    let choice = match (keys, key_frames) {
        (_, Some(frames)) => KeyChoice::Frames(frames),
        (Some(m), None) if !(1..=leafsong::posture::fit::MAX_KEYS).contains(&m) => {
            return Err(fail(
                2,
                format!("--keys: must be 1 to {}, got {m}", leafsong::posture::fit::MAX_KEYS),
            ));
        }
        (Some(m), None) => KeyChoice::Count(m),
        (None, None) => KeyChoice::default(),
    };
    let result = PostureFit::fit(&clip, &choice, fit).map_err(|e| fail(2, format!("{example}: {e}")))?;
    if json {
        let frames: Vec<_> = result
            .frames
            .iter()
            .enumerate()
            .map(|(f, p)| {
                let affines: Vec<[f64; 6]> = p
                    .affines
                    .iter()
                    .map(|a| {
                        let (m, t) = (a.matrix2, a.translation);
                        [m.x_axis.x, m.y_axis.x, t.x, m.x_axis.y, m.y_axis.y, t.y]
                    })
                    .collect();
                json!({"t": f as f64 / clip.fps, "weights": p.weights, "affines": affines, "residual": p.residual})
            })
            .collect();
        println!("{}", json!({"keys": result.keys, "frames": frames}));
    } else {
        println!(
            "example `{}`: {} key postures at frames {:?} ({:?} fit); residual mean {:.2e}, max {:.2e}",
            clip.name,
            result.keys.len(),
            result.keys,
            fit,
            result.mean_residual(),
            result.max_residual()
        );
        if !result.rank_deficient_keys.is_empty() {
            println!(
                "keys with collinear points (pseudo-inverse used): {:?}",
                result.rank_deficient_keys
            );
        }
    }
    if let (Some(leaf_name), Some(sheet)) = (leaf_name, sheet) {
        let drawing = leaf::load_named(&leaf_name, Path::new("."))?;
        let retarget = Retarget::from_drawing(&drawing.points, &drawing.parts, &clip.rest, &clip.parts, &result);
        let pm = plot::posture_sheet(&clip, &result, &drawing, &retarget, 12);
        plot::save_png(&pm, &sheet).map_err(|e| fail(1, format!("{}: cannot write: {e}", sheet.display())))?;
        if !json {
            println!("wrote {}", sheet.display());
        }
    }
    Ok(())
}
