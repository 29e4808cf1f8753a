//! The music sync chart: the beat grid (downbeats darker) above the leaf's lateral position over music time, with
//! the accents found in the output motion marked green on a beat and red off it.

use glam::DVec2;
use tiny_skia::{FillRule, PathBuilder, Pixmap, Rect, Transform};

use super::kit::axes::{Axes, LEFT, plot_area};
use super::kit::legend::{self, Entry, Swatch};
use super::kit::text::{self, Align};
use super::kit::{GRID, INK, LABEL, Panel, TITLE_BAND, canvas, paint, segment, title};
use crate::synth::{Plan, UnitLibrary};

const BEAT: [u8; 4] = [150, 150, 150, 255];
const POSITION: [u8; 4] = [40, 70, 200, 255];
const ON_BEAT: [u8; 4] = [40, 160, 60, 255];
const OFF_BEAT: [u8; 4] = [200, 30, 60, 255];

const WIDTH: u32 = 1400;
const HEIGHT: u32 = 420;
/// Height of the beat strip, and the gap under it.
const STRIP: f32 = 40.0;
const GAP: f32 = 8.0;

/// The sync chart of one leaf, 1400 x 420 pixels. Times are music seconds; the leaf starts at `start`; an accent
/// within `tolerance` seconds of a beat counts as on it.
pub fn sync_chart(
    lib: &UnitLibrary,
    plan: &Plan,
    rhythm: &crate::sync::Rhythm,
    start: f64,
    accents: &[f64],
    tolerance: f64,
) -> Pixmap {
    let mut pm = canvas(WIDTH, HEIGHT);
    let leaf = lib.leaf_length().max(1e-9);
    let on_beat = |a: f64| rhythm.beats.iter().any(|b| (b - a).abs() <= tolerance);
    let on = accents.iter().filter(|a| on_beat(**a)).count();
    title(
        &mut pm,
        &format!(
            "Music sync: {} ({} units, {}), {on} of {} accents on a beat",
            lib.clip.name,
            plan.unit_count(),
            if plan.warp.is_some() {
                "timed to the music"
            } else {
                "not timed to the music"
            },
            accents.len()
        ),
        12.0,
        0.0,
    );
    let tol = format!("accent on a beat (within {:.0} ms)", tolerance * 1000.0);
    let entries = [
        Entry::new("downbeat", INK, Swatch::Tick),
        Entry::new("beat", BEAT, Swatch::Tick),
        Entry::new("leaf's lateral position", POSITION, Swatch::Line),
        Entry::new(&tol, ON_BEAT, Swatch::Dot),
        Entry::new("accent off the beat", OFF_BEAT, Swatch::Dot),
    ];
    let legend_bottom = legend::draw(&mut pm, &entries, LEFT, TITLE_BAND, WIDTH as f32 - 14.0);

    // Lateral position over time, in leaf lengths.
    let fps = 60.0;
    let (t0, t1) = (start, start + plan.duration.max(1e-3));
    let mut curve = Panel::default();
    let points = (0..plan.frame_count(fps))
        .map(|k| {
            let t = Plan::frame_time(k, fps);
            DVec2::new(start + t, plan.origin_at(lib, t).x / leaf)
        })
        .collect();
    curve.push_line(points, POSITION, 2.0);
    let (lo, hi) = curve.bounds().map_or((0.0, 1.0), |(lo, hi)| (lo.y, hi.y));
    let pad = 0.05 * (hi - lo).max(1e-3);
    let strip_top = legend_bottom + 6.0;
    let Some(cell) = Rect::from_ltrb(0.0, 0.0, WIDTH as f32, HEIGHT as f32) else {
        return pm;
    };
    let area = plot_area(cell, strip_top + STRIP + GAP);
    let axes = Axes::new(area, DVec2::new(t0, lo - pad), DVec2::new(t1, hi + pad));
    let Some(strip_area) = Rect::from_ltrb(area.left(), strip_top, area.right(), strip_top + STRIP) else {
        return pm;
    };
    let strip = Axes::new(strip_area, DVec2::new(t0, 0.0), DVec2::new(t1, 1.0));

    // Beats: in the strip (downbeats full height, thicker), and faintly through the plot to read accents against.
    axes.grid(&mut pm, None, Some(&axes.y_ticks()));
    for (i, &b) in rhythm.beats.iter().enumerate() {
        if b < t0 || b > t1 {
            continue;
        }
        let x = strip.x_px(b);
        let down = rhythm.downbeats.binary_search(&i).is_ok();
        let (color, top, width) = if down { (INK, 1.0, 2.5) } else { (BEAT, 0.6, 1.5) };
        segment(&mut pm, (x, strip.y_px(0.0)), (x, strip.y_px(top)), color, width);
        segment(&mut pm, (x, area.top()), (x, area.bottom()), GRID, 1.0);
    }
    axes.draw(&mut pm, &curve);
    for &a in accents {
        let color = if on_beat(a) { ON_BEAT } else { OFF_BEAT };
        let (x, y) = axes.to_px(DVec2::new(a, plan.origin_at(lib, a - start).x / leaf));
        if let Some(dot) = PathBuilder::from_circle(x, y, 5.0) {
            pm.fill_path(&dot, &paint(color), FillRule::Winding, Transform::identity(), None);
        }
        segment(&mut pm, (x, strip.y_px(0.0) - 12.0), (x, strip.y_px(0.0)), color, 3.0);
    }
    strip.frame(&mut pm);
    text::draw(
        &mut pm,
        "beats",
        LABEL,
        (strip_area.left() - 8.0, 0.5 * (strip_area.top() + strip_area.bottom())),
        Align::End,
        Align::Center,
    );
    axes.decorate(&mut pm, "music time (s)", "lateral x (leaf lengths)");
    pm
}
