//! Legends: a colour swatch and a name for each colour that means something.

use tiny_skia::{FillRule, PathBuilder, Pixmap, Rect, Transform};

use super::text::{self, Align};
use super::{SMALL, paint, segment};

/// How an entry's colour is shown.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Swatch {
    /// A short line (a curve, a track).
    Line,
    /// A thin vertical tick (an event in time: a beat, an onset).
    Tick,
    /// A filled square (a filled shape).
    Box,
    /// A dot (a marked point).
    Dot,
}

/// One legend entry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Entry<'a> {
    /// What the colour means.
    pub name: &'a str,
    /// RGBA colour.
    pub color: [u8; 4],
    /// How it is drawn.
    pub swatch: Swatch,
}

impl<'a> Entry<'a> {
    /// An entry.
    pub const fn new(name: &'a str, color: [u8; 4], swatch: Swatch) -> Self {
        Entry { name, color, swatch }
    }
}

/// Width of a swatch and the gaps after it and after a name.
const SWATCH: f32 = 20.0;
const GAP: f32 = 5.0;
const SPACING: f32 = 16.0;
/// Height of one row.
pub const ROW: f32 = 20.0;

/// Draws the entries left to right from `(x, y)` (the top left of the first row), starting a new row where the next
/// entry would pass `max_x`; returns the bottom of the last row.
pub fn draw(pm: &mut Pixmap, entries: &[Entry], x: f32, y: f32, max_x: f32) -> f32 {
    let (mut cx, mut cy) = (x, y);
    for e in entries {
        let w = SWATCH + GAP + text::measure(e.name, SMALL.size).0;
        if cx > x && cx + w > max_x {
            cx = x;
            cy += ROW;
        }
        let mid = cy + 0.5 * ROW;
        swatch(pm, e, cx, mid);
        text::draw(pm, e.name, SMALL, (cx + SWATCH + GAP, mid), Align::Start, Align::Center);
        cx += w + SPACING;
    }
    if entries.is_empty() { y } else { cy + ROW }
}

fn swatch(pm: &mut Pixmap, e: &Entry, x: f32, mid: f32) {
    match e.swatch {
        Swatch::Line => segment(pm, (x, mid), (x + SWATCH, mid), e.color, 3.0),
        Swatch::Tick => segment(
            pm,
            (x + 0.5 * SWATCH, mid - 7.0),
            (x + 0.5 * SWATCH, mid + 7.0),
            e.color,
            2.5,
        ),
        Swatch::Box => {
            if let Some(r) = Rect::from_xywh(x + 3.0, mid - 7.0, 14.0, 14.0) {
                pm.fill_rect(r, &paint(e.color), Transform::identity(), None);
            }
        }
        Swatch::Dot => {
            if let Some(c) = PathBuilder::from_circle(x + 0.5 * SWATCH, mid, 5.0) {
                pm.fill_path(&c, &paint(e.color), FillRule::Winding, Transform::identity(), None);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::kit::{canvas, testing::ink};

    #[test]
    fn entries_wrap_to_a_new_row_and_show_their_colour() {
        let mut pm = canvas(200, 80);
        let red = [200, 30, 60, 255];
        let entries = [
            Entry::new("first entry", red, Swatch::Line),
            Entry::new("second entry", [40, 70, 200, 255], Swatch::Box),
        ];
        let bottom = draw(&mut pm, &entries, 4.0, 4.0, 150.0);
        assert_eq!(bottom, 4.0 + 2.0 * ROW, "two rows");
        assert!(ink(&pm, 0, 200, 4, 24) > 50 && ink(&pm, 0, 200, 24, 44) > 50);
        assert_eq!(ink(&pm, 0, 200, 46, 80), 0);
        let swatch = pm.pixel(14, 14).unwrap().demultiply();
        assert_eq!((swatch.red(), swatch.green(), swatch.blue()), (200, 30, 60));
    }
}
