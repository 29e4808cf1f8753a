//! `leafsong render`: a scene to PNG frames (and the main job on the embedded default scene).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use clap::Args;
use leafsong::render;
use leafsong::scene::{Scene, SceneLeaves};

use super::{Failure, fail};

/// The default scene, embedded so the main job runs from any folder.
pub const DEFAULT_SCENE: &str = include_str!("../../../scenes/calm_drift.ron");

/// Options of `render`.
#[derive(Args, Clone, Default)]
pub struct RenderArgs {
    /// Scene file (default: the embedded calm_drift scene).
    pub scene: Option<PathBuf>,
    /// Output folder for the frames.
    #[arg(short, long, default_value = "out/render")]
    pub output: PathBuf,
    /// Frames to render, half-open `A..B` (default: all).
    #[arg(long)]
    pub frames: Option<String>,
    /// Picture size `WxH` (default: the scene's canvas).
    #[arg(long)]
    pub size: Option<String>,
    /// Frames per second (default: the scene's).
    #[arg(long)]
    pub fps: Option<f64>,
    /// Replace frames already in the output folder.
    #[arg(long)]
    pub force: bool,
    /// Fast look: a quarter of the pixels.
    #[arg(long)]
    pub preview: bool,
    /// No background: PNGs with alpha, for compositing.
    #[arg(long)]
    pub transparent: bool,
}

fn parse_size(s: &str) -> Result<(u64, u64), Failure> {
    let (a, b) = s
        .split_once('x')
        .ok_or_else(|| fail(2, format!("--size: expected WxH, got `{s}`")))?;
    let p = |x: &str| {
        x.trim()
            .parse::<u64>()
            .map_err(|_| fail(2, format!("--size: `{x}` is not a whole number")))
    };
    Ok((p(a)?, p(b)?))
}

/// The scene named on the command line, or the embedded default: the scene, the folder its paths are relative to,
/// and a name for messages.
fn load_scene(path: Option<&Path>) -> Result<(Scene, PathBuf, String), Failure> {
    Ok(match path {
        Some(path) => {
            let scene = Scene::load(path)?;
            let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
            (scene, base, path.display().to_string())
        }
        None => (
            Scene::parse(DEFAULT_SCENE, Path::new("calm_drift.ron"))?,
            PathBuf::from("."),
            "the default scene (calm_drift)".into(),
        ),
    })
}

/// The frames `A..B` (half-open, as Rust ranges) of a scene at `fps`, or all of them.
fn frame_range(frames: Option<&str>, scene: &Scene, fps: f64) -> Result<std::ops::Range<usize>, Failure> {
    let total = (scene.duration * fps).round() as usize;
    let Some(r) = frames else {
        return Ok(0..total);
    };
    let (s, e) = r
        .split_once("..")
        .ok_or_else(|| fail(2, format!("--frames: expected A..B, got `{r}`")))?;
    let p = |x: &str| {
        x.trim()
            .parse::<usize>()
            .map_err(|_| fail(2, format!("--frames: `{x}` is not a whole number")))
    };
    let (s, e) = (p(s)?, p(e)?);
    if s >= e || e > total {
        return Err(fail(
            2,
            format!("--frames: {r} is empty or past the last frame ({total} frames)"),
        ));
    }
    Ok(s..e)
}

/// Options of `export`.
#[derive(Args, Clone)]
pub struct ExportArgs {
    /// Scene file (default: the embedded calm_drift scene).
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
pub fn export(a: ExportArgs) -> Result<(), Failure> {
    let (scene, base, name) = load_scene(a.scene.as_deref())?;
    let fps = a.fps.unwrap_or(scene.fps);
    if !(fps.is_finite() && fps > 0.0) {
        return Err(fail(2, format!("--fps: must be a positive number, got {fps}")));
    }
    let range = frame_range(a.frames.as_deref(), &scene, fps)?;
    let leaves = SceneLeaves::build(&scene, &base).map_err(|e| fail(2, format!("{name}: {e}")))?;
    let frames: Vec<serde_json::Value> = range
        .clone()
        .map(|k| {
            let t = k as f64 / fps;
            let sprites: Vec<serde_json::Value> = leafsong::render::raster::sprites_at(&leaves, t)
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

/// Renders a scene's frames as PNGs.
pub fn run(a: RenderArgs) -> Result<(), Failure> {
    let (scene, base, name) = load_scene(a.scene.as_deref())?;
    let fps = a.fps.unwrap_or(scene.fps);
    if !(fps.is_finite() && fps > 0.0) {
        return Err(fail(2, format!("--fps: must be a positive number, got {fps}")));
    }
    let mut size = scene.canvas.size;
    if let Some(s) = &a.size {
        let (w, h) = parse_size(s)?;
        if w == 0 || h == 0 || w > 16384 || h > 16384 {
            return Err(fail(2, format!("--size: 1 to 16384 pixels each way, got {s}")));
        }
        size = (w as u32, h as u32);
    }
    if a.preview {
        size = ((size.0 / 2).max(1), (size.1 / 2).max(1));
    }
    let range = frame_range(a.frames.as_deref(), &scene, fps)?;
    if !a.force {
        let clash = range.clone().find(|k| a.output.join(render::frame_name(*k)).exists());
        if let Some(k) = clash {
            return Err(fail(
                2,
                format!(
                    "{}: frame {k} exists already (use --force to replace)",
                    a.output.display()
                ),
            ));
        }
    }
    let start = Instant::now();
    let leaves = SceneLeaves::build(&scene, &base).map_err(|e| fail(2, format!("{name}: {e}")))?;
    let done = AtomicUsize::new(0);
    let count = range.len();
    let settings = render::FrameSettings {
        size,
        fps,
        transparent: a.transparent,
    };
    let files = render::render_pngs(&leaves, &scene.canvas, &settings, range.clone(), &a.output, &|| {
        let n = done.fetch_add(1, Ordering::Relaxed) + 1;
        if n.is_multiple_of(60) || n == count {
            eprint!("\rrendered {n}/{count} frames");
        }
    })
    .map_err(|e| fail(1, format!("{}: cannot write: {e}", a.output.display())))?;
    eprintln!();
    let secs = start.elapsed().as_secs_f64();
    println!(
        "rendered {name}: {} leaves, frames {}..{} at {}x{}, {fps} fps -> {} ({} PNG files, {:.1} frames/s)",
        leaves.leaves.len(),
        range.start,
        range.end,
        size.0,
        size.1,
        a.output.display(),
        files.len(),
        files.len() as f64 / secs.max(1e-9)
    );
    Ok(())
}
