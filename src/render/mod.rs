//! Offline rendering: scene frames rasterized with tiny-skia ([`raster`]) and written as PNG frames.

pub mod raster;

use std::path::{Path, PathBuf};

use rayon::prelude::*;
use tiny_skia::Pixmap;

use crate::scene::{Canvas, SceneLeaves};

/// How frames are rendered.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameSettings {
    /// Picture size, pixels.
    pub size: (u32, u32),
    /// Frames per second: frame k is at t = k / fps.
    pub fps: f64,
    /// No background: leaves over transparent pixels, for compositing.
    pub transparent: bool,
}

/// Renders frame `k` to a new pixmap.
pub fn frame(leaves: &SceneLeaves, canvas: &Canvas, settings: &FrameSettings, k: usize) -> Pixmap {
    let (w, h) = settings.size;
    let mut pm = Pixmap::new(w, h).unwrap_or_else(|| panic!("frame size {w}x{h} is checked by the caller"));
    let sprites = raster::sprites_at(leaves, k as f64 / settings.fps);
    raster::draw_frame(&mut pm, canvas, &sprites, settings.transparent);
    pm
}

/// The PNG file name of frame `k`.
pub fn frame_name(k: usize) -> String {
    format!("frame_{k:05}.png")
}

/// Renders frames `range` into `dir` as PNGs, in parallel: each frame is computed from its own time alone, so the
/// files are the same whatever the thread count or the split of the range. Each file is written atomically.
/// Returns the files written, in frame order.
pub fn render_pngs(
    leaves: &SceneLeaves,
    canvas: &Canvas,
    settings: &FrameSettings,
    range: std::ops::Range<usize>,
    dir: &Path,
    progress: &(dyn Fn() + Sync),
) -> std::io::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)?;
    range
        .into_par_iter()
        .map(|k| {
            let pm = frame(leaves, canvas, settings, k);
            let path = dir.join(frame_name(k));
            crate::plot::save_png(&pm, &path)?;
            progress();
            Ok(path)
        })
        .collect()
}
