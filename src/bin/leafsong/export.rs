//! `leafsong export`: every leaf's pose per frame as JSON, for other tools.

use std::path::PathBuf;

use clap::Args;
use leafsong::scene::SceneLeaves;

use super::input::{frame_range, load_scene};
use super::{Failure, fail, positive_fps};

/// Options of `export`.
#[derive(Args, Clone)]
pub struct ExportArgs {
    /// Scene file (default: the embedded music_dance scene).
    pub scene: Option<PathBuf>,
    /// Output JSON file.
    #[arg(short, long, default_value = "out/poses.json")]
    pub output: PathBuf,
    /// Frames to export, half-open `A..B` (default: all).
    #[arg(long)]
    pub frames: Option<String>,
    /// Frames per second (default: the scene's).
    #[arg(long)]
    pub fps: Option<f64>,
}

/// Writes every leaf's pose per frame as JSON, for other tools.
pub fn run(a: ExportArgs) -> Result<(), Failure> {
    // Held to the end: dropping it removes the default scene's temporary music file, which `build` checks.
    let loaded = load_scene(a.scene.as_deref())?;
    let (scene, base, name) = (&loaded.scene, &loaded.base, &loaded.name);
    let fps = positive_fps(a.fps, scene.fps)?;
    let range = frame_range(a.frames.as_deref(), scene, fps)?;
    let leaves = SceneLeaves::build(scene, base).map_err(|e| fail(2, format!("{name}: {e}")))?;
    let frames: Vec<serde_json::Value> = range
        .clone()
        .map(|k| {
            let t = k as f64 / fps;
            let mut shown = leafsong::frame::frame_at(&leaves, t);
            leafsong::frame::by_depth(&mut shown);
            let sprites: Vec<serde_json::Value> = shown
                .iter()
                .map(|s| {
                    serde_json::json!({
                        "origin": [s.pose.origin.x, s.pose.origin.y],
                        "points": s.pose.points.iter().map(|p| [p.x, p.y]).collect::<Vec<_>>(),
                        "flipped": s.pose.flipped,
                        "opacity": s.opacity,
                        "scale": s.scale,
                        "color": [s.color.0, s.color.1, s.color.2],
                        "leaf": s.drawing.name,
                    })
                })
                .collect();
            serde_json::json!({"frame": k, "t": t, "leaves": sprites})
        })
        .collect();
    let doc = serde_json::json!({"fps": fps, "frames": frames});
    leafsong::files::write_atomic(&a.output, doc.to_string().as_bytes())
        .map_err(|e| fail(1, format!("{}: cannot write: {e}", a.output.display())))?;
    println!("exported {} frames of {name} -> {}", range.len(), a.output.display());
    Ok(())
}
