//! The offline rasterizer (tiny-skia): a scene frame as a stylized picture. Leaves are filled with a gradient from
//! base to tip, edged, with stalk, midrib and veins drawn; a leaf showing its back is paler; smaller (farther) leaves
//! are drawn first and hazed toward the background; fading leaves lose opacity. The colours and line widths are
//! [`crate::frame::look`]'s, shared with the windowed runtime's shader.

use glam::DVec2;
use tiny_skia::{
    Color, FillRule, GradientStop, LinearGradient, Paint, PathBuilder, Pixmap, Point, Shader, SpreadMode, Stroke,
    Transform,
};

use crate::frame::look::{LeafLines, LeafLook, Sky, nearness};
pub use crate::frame::side_color;
use crate::frame::{LeafFrame, by_depth, frame_at};
use crate::scene::{Canvas, Rgb, SceneLeaves};

/// One leaf to draw: what the frame layer says it shows.
pub type Sprite<'a> = LeafFrame<'a>;

/// Maps scene units to pixels for a canvas drawn at `width` x `height`.
#[derive(Debug, Clone, Copy)]
pub struct View {
    center: DVec2,
    px_per_unit: f64,
    width: f64,
    height: f64,
}

impl View {
    /// The view of `canvas` at a picture size.
    pub fn new(canvas: &Canvas, width: u32, height: u32) -> Self {
        Self {
            center: DVec2::new(canvas.center.0, canvas.center.1),
            px_per_unit: height as f64 / canvas.view_height,
            width: width as f64,
            height: height as f64,
        }
    }

    /// Pixel position of a scene point (y down in pixels).
    pub fn px(&self, p: DVec2) -> (f32, f32) {
        let q = (p - self.center) * self.px_per_unit;
        ((self.width / 2.0 + q.x) as f32, (self.height / 2.0 - q.y) as f32)
    }

    /// Pixels per scene unit.
    pub fn scale(&self) -> f64 {
        self.px_per_unit
    }
}

/// The sprites of a scene at time `t` ([`frame_at`]) in drawing order ([`by_depth`]).
pub fn sprites_at(leaves: &SceneLeaves, t: f64) -> Vec<Sprite<'_>> {
    let mut out = frame_at(leaves, t);
    by_depth(&mut out);
    out
}

fn color(c: Rgb, alpha: f64) -> Color {
    Color::from_rgba8(c.0, c.1, c.2, (alpha.clamp(0.0, 1.0) * 255.0).round() as u8)
}

fn solid(c: Rgb, alpha: f64) -> Paint<'static> {
    let mut p = Paint::default();
    p.set_color(color(c, alpha));
    p.anti_alias = true;
    p
}

/// Draws one frame: the background (unless `transparent`, for compositing), then every sprite.
pub fn draw_frame(pixmap: &mut Pixmap, canvas: &Canvas, sprites: &[Sprite], transparent: bool) {
    let (w, h) = (pixmap.width(), pixmap.height());
    let view = View::new(canvas, w, h);
    let Sky { top, bottom } = Sky::new(canvas.background);
    let sky = LinearGradient::new(
        Point::from_xy(0.0, 0.0),
        Point::from_xy(0.0, h as f32),
        vec![
            GradientStop::new(0.0, color(top, 1.0)),
            GradientStop::new(1.0, color(bottom, 1.0)),
        ],
        SpreadMode::Pad,
        Transform::identity(),
    );
    let mut bg = Paint::default();
    if let Some(shader) = sky {
        bg.shader = shader;
    }
    // The gradient is vertical, so every row is one colour: shade a one-pixel column and copy each of its pixels
    // across its row (the same pixels as filling the whole picture, at a fraction of the cost for 1080p).
    if !transparent
        && let Some(mut column) = Pixmap::new(1, h)
        && let Some(rect) = tiny_skia::Rect::from_xywh(0.0, 0.0, 1.0, h as f32)
    {
        column.fill_rect(rect, &bg, Transform::identity(), None);
        for (row, px) in pixmap.pixels_mut().chunks_exact_mut(w as usize).zip(column.pixels()) {
            row.fill(*px);
        }
    }
    let max_scale = sprites.iter().map(|s| s.scale).fold(1e-9, f64::max);
    for s in sprites {
        draw_leaf(pixmap, &view, s, bottom, nearness(s.scale, max_scale));
    }
}

fn draw_leaf(pixmap: &mut Pixmap, view: &View, s: &Sprite, haze: Rgb, nearness: f64) {
    let d = s.drawing;
    let p = d.parts;
    let pts = &s.pose.points;
    // Undersides are paler (the frame layer's shade); far leaves fade into the haze.
    let look = LeafLook::new(s.shade, haze, nearness);
    let base = look.base;
    let alpha = s.opacity;
    let outline = d.outline_of(pts);
    let mut pb = PathBuilder::new();
    for (k, q) in outline.iter().enumerate() {
        let (x, y) = view.px(*q);
        if k == 0 { pb.move_to(x, y) } else { pb.line_to(x, y) }
    }
    pb.close();
    let Some(blade) = pb.finish() else {
        return;
    };
    let (mb, mt) = (pts[p.midrib.0], pts[p.midrib.1 - 1]);
    let (bx, by) = view.px(mb);
    let (tx, ty) = view.px(mt);
    let mut fill = solid(base, alpha);
    if let Some(shader) = LinearGradient::new(
        Point::from_xy(bx, by),
        Point::from_xy(tx, ty),
        vec![
            GradientStop::new(0.0, color(look.gradient_base, alpha)),
            GradientStop::new(1.0, color(look.gradient_tip, alpha)),
        ],
        SpreadMode::Pad,
        Transform::identity(),
    ) {
        fill.shader = shader;
    }
    if matches!(fill.shader, Shader::SolidColor(_)) || (bx - tx).abs() + (by - ty).abs() < 0.5 {
        fill = solid(base, alpha);
    }
    pixmap.fill_path(&blade, &fill, FillRule::Winding, Transform::identity(), None);
    let widths = LeafLines::new(view.scale(), s.scale);
    let line = |pixmap: &mut Pixmap, points: &[DVec2], width: f32, c: Rgb| {
        let mut pb = PathBuilder::new();
        for (k, q) in points.iter().enumerate() {
            let (x, y) = view.px(*q);
            if k == 0 { pb.move_to(x, y) } else { pb.line_to(x, y) }
        }
        if let Some(path) = pb.finish() {
            let stroke = Stroke {
                width,
                line_cap: tiny_skia::LineCap::Round,
                line_join: tiny_skia::LineJoin::Round,
                ..Stroke::default()
            };
            pixmap.stroke_path(&path, &solid(c, alpha), &stroke, Transform::identity(), None);
        }
    };
    let stroke = Stroke {
        width: widths.edge,
        line_join: tiny_skia::LineJoin::Round,
        ..Stroke::default()
    };
    pixmap.stroke_path(&blade, &solid(look.edge, alpha), &stroke, Transform::identity(), None);
    let mut stalk = pts[p.stalk.0..p.stalk.1].to_vec();
    stalk.push(mb);
    line(pixmap, &stalk, widths.stalk, look.stalk);
    line(pixmap, &pts[p.midrib.0..p.midrib.1], widths.midrib, look.midrib);
    for v in &d.veins {
        line(pixmap, &pts[v.0..v.1], widths.vein, look.vein);
    }
}
