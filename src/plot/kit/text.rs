//! Text: Noto Sans (SIL Open Font License, `assets/fonts/OFL.txt`) embedded in the binary, so charts need no
//! system font; glyphs are rasterized with anti-aliasing by ab_glyph.

use std::sync::OnceLock;

use ab_glyph::{Font, FontRef, PxScale, ScaleFont, point};
use tiny_skia::{Pixmap, PixmapPaint, PremultipliedColorU8, Transform};

static FONT_DATA: &[u8] = include_bytes!("../../../assets/fonts/NotoSans-Regular.ttf");

/// The embedded font, parsed once.
fn font() -> &'static FontRef<'static> {
    static FONT: OnceLock<FontRef<'static>> = OnceLock::new();
    // The bytes are part of the build, not input: a font that does not parse is caught by the tests.
    FONT.get_or_init(|| FontRef::try_from_slice(FONT_DATA).expect("the embedded Noto Sans parses"))
}

/// Where the anchor point lies on the text's box, along one direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Align {
    /// The left (or top) edge.
    Start,
    /// The middle.
    Center,
    /// The right (or bottom) edge.
    End,
}

impl Align {
    fn fraction(self) -> f32 {
        match self {
            Align::Start => 0.0,
            Align::Center => 0.5,
            Align::End => 1.0,
        }
    }
}

/// Size and colour of a piece of text.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Style {
    /// Line height in pixels (ascent to descent).
    pub size: f32,
    /// RGBA colour.
    pub color: [u8; 4],
}

/// Width and height in pixels of `text` set in one line at `size`.
pub fn measure(text: &str, size: f32) -> (f32, f32) {
    let scaled = font().as_scaled(PxScale::from(size));
    let mut width = 0.0;
    let mut prev = None;
    for c in text.chars() {
        let id = font().glyph_id(c);
        if let Some(p) = prev {
            width += scaled.kern(p, id);
        }
        width += scaled.h_advance(id);
        prev = Some(id);
    }
    (width, scaled.ascent() - scaled.descent())
}

/// Draws `text` horizontally with its box anchored at `at` (`h` across, `v` down); returns the box (x, y, w, h).
pub fn draw(pm: &mut Pixmap, text: &str, style: Style, at: (f32, f32), h: Align, v: Align) -> [f32; 4] {
    let (w, ht) = measure(text, style.size);
    let x = (at.0 - h.fraction() * w).round();
    let y = (at.1 - v.fraction() * ht).round();
    if let Some(img) = raster(text, style) {
        // The raster has a one-pixel border so anti-aliased edges are not cut.
        let t = Transform::from_translate(x - 1.0, y - 1.0);
        pm.draw_pixmap(0, 0, img.as_ref(), &PixmapPaint::default(), t, None);
    }
    [x, y, w, ht]
}

/// Draws `text` reading bottom to top (a y-axis label), anchored at `at`: `along` places it along its reading
/// direction (Start: it begins at `at`), `across` across it (Start: its top, which faces left, is at `at`).
pub fn draw_vertical(pm: &mut Pixmap, text: &str, style: Style, at: (f32, f32), along: Align, across: Align) {
    let (w, ht) = measure(text, style.size);
    if let Some(img) = raster(text, style) {
        // Turned a quarter left: the raster's x runs up the page, its y runs right.
        let t = Transform::from_translate(at.0.round(), at.1.round())
            .pre_rotate(-90.0)
            .pre_translate(
                -(along.fraction() * w).round() - 1.0,
                -(across.fraction() * ht).round() - 1.0,
            );
        pm.draw_pixmap(0, 0, img.as_ref(), &PixmapPaint::default(), t, None);
    }
}

/// The text in its colour on a transparent pixmap, with a one-pixel border; None for empty text.
fn raster(text: &str, style: Style) -> Option<Pixmap> {
    let (w, h) = measure(text, style.size);
    let (pw, ph) = (w.ceil() as u32 + 2, h.ceil() as u32 + 2);
    if text.trim().is_empty() {
        return None;
    }
    let mut img = Pixmap::new(pw, ph)?;
    let mut coverage = vec![0.0f32; (pw * ph) as usize];
    let scaled = font().as_scaled(PxScale::from(style.size));
    let baseline = 1.0 + scaled.ascent();
    let mut x = 1.0;
    let mut prev = None;
    for c in text.chars() {
        let id = font().glyph_id(c);
        if let Some(p) = prev {
            x += scaled.kern(p, id);
        }
        let glyph = id.with_scale_and_position(style.size, point(x, baseline));
        x += scaled.h_advance(id);
        prev = Some(id);
        let Some(outline) = font().outline_glyph(glyph) else {
            continue;
        };
        let b = outline.px_bounds();
        outline.draw(|gx, gy, c| {
            let (px, py) = (b.min.x as i64 + gx as i64, b.min.y as i64 + gy as i64);
            if px >= 0 && py >= 0 && (px as u32) < pw && (py as u32) < ph {
                let cell = &mut coverage[py as usize * pw as usize + px as usize];
                // Overlapping glyphs (kerned pairs) keep the larger coverage rather than adding up past full.
                *cell = cell.max(c.clamp(0.0, 1.0));
            }
        });
    }
    let [r, g, bl, a] = style.color;
    for (px, c) in img.pixels_mut().iter_mut().zip(&coverage) {
        let alpha = (a as f32 * c).round() as u8;
        if alpha > 0 {
            let pre = |v: u8| ((v as u16 * alpha as u16 + 127) / 255) as u8;
            if let Some(p) = PremultipliedColorU8::from_rgba(pre(r), pre(g), pre(bl), alpha) {
                *px = p;
            }
        }
    }
    Some(img)
}

#[cfg(test)]
mod tests {
    use super::*;
    use tiny_skia::Color;

    const INK: [u8; 4] = [0, 0, 0, 255];

    fn inked(pm: &Pixmap, x: u32, y: u32) -> bool {
        pm.pixel(x, y).is_some_and(|p| p.red() < 250)
    }

    #[test]
    fn the_embedded_font_parses_and_has_digits_and_letters() {
        for c in "0123456789.-ABCxyzT'()/".chars() {
            assert_ne!(font().glyph_id(c).0, 0, "no glyph for {c:?}");
        }
    }

    #[test]
    fn a_label_inks_its_box_and_nothing_else() {
        let mut pm = Pixmap::new(300, 80).unwrap();
        pm.fill(Color::WHITE);
        let style = Style { size: 20.0, color: INK };
        let [x, y, w, h] = draw(
            &mut pm,
            "Tempo 120 BPM",
            style,
            (150.0, 40.0),
            Align::Center,
            Align::Center,
        );
        assert!(w > 100.0 && w < 200.0 && (h - 20.0).abs() < 6.0, "box {w} x {h}");
        let (mut inside, mut outside, mut partial) = (0, 0, 0);
        for py in 0..pm.height() {
            for px in 0..pm.width() {
                if !inked(&pm, px, py) {
                    continue;
                }
                let (fx, fy) = (px as f32, py as f32);
                if fx >= x - 1.0 && fx <= x + w + 1.0 && fy >= y - 1.0 && fy <= y + h + 1.0 {
                    inside += 1;
                } else {
                    outside += 1;
                }
                let p = pm.pixel(px, py).unwrap();
                if p.red() > 20 {
                    partial += 1;
                }
            }
        }
        assert!(inside > 300, "{inside} ink pixels in the label's box");
        assert_eq!(outside, 0, "ink outside the label's box");
        assert!(partial > 50, "edges are anti-aliased ({partial} partly covered pixels)");
    }

    #[test]
    fn vertical_text_runs_up_the_page() {
        let mut pm = Pixmap::new(60, 300).unwrap();
        pm.fill(Color::WHITE);
        let style = Style { size: 16.0, color: INK };
        draw_vertical(&mut pm, "lateral x", style, (30.0, 150.0), Align::Center, Align::Center);
        let rows: Vec<u32> = (0..300).filter(|&y| (0..60).any(|x| inked(&pm, x, y))).collect();
        let cols: Vec<u32> = (0..60).filter(|&x| (0..300).any(|y| inked(&pm, x, y))).collect();
        let (w, h) = measure("lateral x", 16.0);
        let tall = (rows.last().unwrap() - rows[0]) as f32;
        let wide = (cols.last().unwrap() - cols[0]) as f32;
        assert!(
            (tall - w).abs() < 6.0 && wide <= h,
            "inked {wide} x {tall} for a {w} x {h} label"
        );
        assert!(rows[0] > 100 && *rows.last().unwrap() < 200);
    }

    #[test]
    fn empty_text_draws_nothing() {
        let mut pm = Pixmap::new(40, 40).unwrap();
        pm.fill(Color::WHITE);
        draw(
            &mut pm,
            "",
            Style { size: 12.0, color: INK },
            (5.0, 5.0),
            Align::Start,
            Align::Start,
        );
        assert!(pm.pixels().iter().all(|p| p.red() == 255));
    }
}
