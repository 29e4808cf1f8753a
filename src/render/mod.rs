//! Offline rendering: scene frames rasterized with tiny-skia ([`raster`]) and written as PNG frames, or piped to
//! ffmpeg as a video with the scene's music ([`video`]).

pub mod raster;
pub mod video;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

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
    frame_at(leaves, canvas, settings, k as f64 / settings.fps)
}

/// Renders the scene at time `t` seconds.
fn frame_at(leaves: &SceneLeaves, canvas: &Canvas, settings: &FrameSettings, t: f64) -> Pixmap {
    let (w, h) = settings.size;
    let mut pm = Pixmap::new(w, h).unwrap_or_else(|| panic!("frame size {w}x{h} is checked by the caller"));
    let sprites = raster::sprites_at(leaves, t);
    raster::draw_frame(&mut pm, canvas, &sprites, settings.transparent);
    pm
}

/// Renders frame `k` with motion blur: the mean of `samples` renders spread evenly over a half-frame shutter
/// centred on the frame's time (a film camera's 180-degree shutter). `samples <= 1` is [`frame`]. Each frame
/// still depends on its index alone, so ranges and full runs agree.
pub fn frame_blurred(
    leaves: &SceneLeaves,
    canvas: &Canvas,
    settings: &FrameSettings,
    k: usize,
    samples: u32,
) -> Pixmap {
    if samples <= 1 {
        return frame(leaves, canvas, settings, k);
    }
    let (w, h) = settings.size;
    let mut sum = vec![0u32; w as usize * h as usize * 4];
    for i in 0..samples {
        let shift = 0.5 * ((i as f64 + 0.5) / samples as f64 - 0.5);
        let pm = frame_at(leaves, canvas, settings, (k as f64 + shift) / settings.fps);
        for (s, v) in sum.iter_mut().zip(pm.data()) {
            *s += *v as u32;
        }
    }
    let mut out = Pixmap::new(w, h).unwrap_or_else(|| panic!("frame size {w}x{h} is checked by the caller"));
    // Premultiplied channels average to a valid premultiplied pixel (each channel stays <= the mean alpha).
    for (o, s) in out.data_mut().iter_mut().zip(&sum) {
        *o = ((*s + samples / 2) / samples) as u8;
    }
    out
}

/// The PNG file name of frame `k`.
pub fn frame_name(k: usize) -> String {
    format!("frame_{k:05}.png")
}

/// What to render: a scene's leaves on its canvas, at some frame settings, with or without motion blur.
#[derive(Debug, Clone, Copy)]
pub struct Shot<'a> {
    /// The scene's leaves.
    pub leaves: &'a SceneLeaves,
    /// The scene's canvas.
    pub canvas: &'a Canvas,
    /// Size, rate, background.
    pub settings: FrameSettings,
    /// Motion-blur samples per frame ([`frame_blurred`]; 0 or 1: none).
    pub motion_blur: u32,
}

impl Shot<'_> {
    /// Renders frame `k`.
    pub fn frame(&self, k: usize) -> Pixmap {
        frame_blurred(self.leaves, self.canvas, &self.settings, k, self.motion_blur)
    }
}

/// Renders frames `range` into `dir` as PNGs, in parallel: each frame is computed from its own time alone, so the
/// files are the same whatever the thread count or the split of the range. Each file is written atomically.
/// Stops with `ErrorKind::Interrupted` soon after `cancel` is set. Returns the files written, in frame order.
pub fn render_pngs(
    shot: &Shot,
    range: std::ops::Range<usize>,
    dir: &Path,
    progress: &(dyn Fn() + Sync),
    cancel: &AtomicBool,
) -> std::io::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)?;
    range
        .into_par_iter()
        .map(|k| {
            if cancel.load(Ordering::Relaxed) {
                return Err(std::io::ErrorKind::Interrupted.into());
            }
            let pm = shot.frame(k);
            let path = dir.join(frame_name(k));
            crate::plot::save_png(&pm, &path)?;
            progress();
            Ok(path)
        })
        .collect()
}
