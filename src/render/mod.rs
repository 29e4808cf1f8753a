//! Offline rendering: scene frames rasterized with tiny-skia ([`raster`]) and written as PNG frames.

pub mod raster;

use std::path::{Path, PathBuf};

use rayon::prelude::*;
use tiny_skia::Pixmap;

use crate::scene::{Canvas, SceneLeaves};

/// Renders frame `k` at `fps` to a new pixmap of `size`.
pub fn frame(leaves: &SceneLeaves, canvas: &Canvas, size: (u32, u32), fps: f64, k: usize) -> Pixmap {
    let mut pm = Pixmap::new(size.0, size.1).unwrap_or_else(|| panic!("frame size {size:?} is checked by the scene"));
    let sprites = raster::sprites_at(leaves, k as f64 / fps);
    raster::draw_frame(&mut pm, canvas, &sprites);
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
    size: (u32, u32),
    fps: f64,
    range: std::ops::Range<usize>,
    dir: &Path,
    progress: &(dyn Fn() + Sync),
) -> std::io::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)?;
    range
        .into_par_iter()
        .map(|k| {
            let pm = frame(leaves, canvas, size, fps, k);
            let path = dir.join(frame_name(k));
            crate::plot::save_png(&pm, &path)?;
            progress();
            Ok(path)
        })
        .collect()
}
