//! A small chart kit on tiny-skia, apart from the figures that compose it: a canvas, plot areas with axes in data
//! units ([`Axes`]), 1-2-5 tick values ([`Ticks`]), text ([`text`]), legends ([`legend`]) and titles.

pub mod axes;
pub mod legend;
pub mod panel;
pub mod text;
pub mod ticks;

pub use axes::Axes;
pub use legend::{Entry, Swatch};
pub use panel::{Line, Panel};
pub use text::{Align, Style};
pub use ticks::Ticks;

use tiny_skia::{Color, Paint, PathBuilder, Pixmap, Stroke, Transform};

/// Canvas colour.
pub const BACKGROUND: [u8; 4] = [250, 248, 242, 255];
/// Text, axis lines and frames.
pub const INK: [u8; 4] = [30, 30, 30, 255];
/// Secondary text (captions, tick values).
pub const INK_SOFT: [u8; 4] = [80, 80, 80, 255];
/// Grid lines at the tick values.
pub const GRID: [u8; 4] = [225, 222, 214, 255];

/// Title text.
pub const TITLE: Style = Style { size: 20.0, color: INK };
/// Panel titles and axis labels.
pub const LABEL: Style = Style { size: 15.0, color: INK };
/// Tick values, legend names and captions.
pub const SMALL: Style = Style {
    size: 13.0,
    color: INK_SOFT,
};

/// Height of a title band: the title with room above and below.
pub const TITLE_BAND: f32 = 34.0;

/// An anti-aliased solid paint.
pub fn paint(c: [u8; 4]) -> Paint<'static> {
    let mut p = Paint::default();
    p.set_color(Color::from_rgba8(c[0], c[1], c[2], c[3]));
    p.anti_alias = true;
    p
}

/// A `w` x `h` canvas filled with the background colour.
///
/// # Panics
/// If a side is zero or the canvas is too large to allocate: chart sizes are chosen by the figures, not read.
pub fn canvas(w: u32, h: u32) -> Pixmap {
    let mut pm = Pixmap::new(w, h).unwrap_or_else(|| panic!("chart size {w}x{h} is zero or too large"));
    pm.fill(Color::from_rgba8(
        BACKGROUND[0],
        BACKGROUND[1],
        BACKGROUND[2],
        BACKGROUND[3],
    ));
    pm
}

/// A straight line in pixels.
pub fn segment(pm: &mut Pixmap, a: (f32, f32), b: (f32, f32), color: [u8; 4], width: f32) {
    let mut pb = PathBuilder::new();
    pb.move_to(a.0, a.1);
    pb.line_to(b.0, b.1);
    if let Some(path) = pb.finish() {
        let stroke = Stroke {
            width,
            ..Stroke::default()
        };
        pm.stroke_path(&path, &paint(color), &stroke, Transform::identity(), None);
    }
}

/// The chart's title, left-aligned in a [`TITLE_BAND`] whose top is `y`.
pub fn title(pm: &mut Pixmap, text: &str, x: f32, y: f32) {
    text::draw(pm, text, TITLE, (x, y + 0.5 * TITLE_BAND), Align::Start, Align::Center);
}

#[cfg(test)]
pub(crate) mod testing {
    //! Checks shared by the figures' tests: where a chart has ink.
    use tiny_skia::Pixmap;

    use super::BACKGROUND;

    /// Pixels in `x0..x1` x `y0..y1` that differ from the background.
    pub fn ink(pm: &Pixmap, x0: u32, x1: u32, y0: u32, y1: u32) -> usize {
        (y0..y1.min(pm.height()))
            .flat_map(|y| (x0..x1.min(pm.width())).map(move |x| (x, y)))
            .filter(|&(x, y)| {
                pm.pixel(x, y).is_some_and(|p| {
                    let c = p.demultiply();
                    let d = (c.red() as i32 - BACKGROUND[0] as i32).abs()
                        + (c.green() as i32 - BACKGROUND[1] as i32).abs()
                        + (c.blue() as i32 - BACKGROUND[2] as i32).abs();
                    d > 40
                })
            })
            .count()
    }
}
