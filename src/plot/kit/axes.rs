//! A plot area: a pixel rectangle that shows a box of data (x right, y up), its grid, frame and labelled axes.

use glam::DVec2;
use tiny_skia::{FillRule, Mask, PathBuilder, Pixmap, Rect, Stroke, Transform};

use super::panel::Panel;
use super::text::{self, Align};
use super::ticks::Ticks;
use super::{GRID, INK, LABEL, SMALL, paint, segment};

/// Room an axis needs outside the plot area: tick marks, tick values and the axis label. The left side is wider
/// for values such as "-12.5" beside the ticks.
pub const LEFT: f32 = 64.0;
/// See [`LEFT`].
pub const BOTTOM: f32 = 46.0;
/// Pixels between tick labels that the tick count aims for, across and up.
const TICK_SPACING_X: f32 = 80.0;
const TICK_SPACING_Y: f32 = 50.0;
/// Length of a tick mark.
const TICK: f32 = 5.0;

/// A plot area and the data box it shows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Axes {
    /// The area in pixels.
    pub area: Rect,
    /// The data at the area's lower left corner.
    pub lo: DVec2,
    /// The data at the area's upper right corner.
    pub hi: DVec2,
}

impl Axes {
    /// Shows `lo..hi` in `area`, stretched to fill it (a span of zero is widened by one unit).
    pub fn new(area: Rect, lo: DVec2, hi: DVec2) -> Self {
        let (mut lo, mut hi) = (lo.min(hi), lo.max(hi));
        for k in 0..2 {
            if hi[k] - lo[k] <= 1e-12 {
                lo[k] -= 0.5;
                hi[k] += 0.5;
            }
        }
        Axes { area, lo, hi }
    }

    /// Shows at least `lo..hi` in `area` with one data unit as long across as up (shapes keep their proportions):
    /// the box is widened about its centre along the axis with room to spare, and padded by `pad` of its size.
    pub fn equal_aspect(area: Rect, lo: DVec2, hi: DVec2, pad: f64) -> Self {
        let a = Axes::new(area, lo, hi);
        let span = (a.hi - a.lo) * (1.0 + 2.0 * pad);
        let size = DVec2::new(area.width() as f64, area.height() as f64);
        let scale = (size.x / span.x).min(size.y / span.y);
        let half = 0.5 * size / scale;
        let centre = 0.5 * (a.lo + a.hi);
        Axes {
            area,
            lo: centre - half,
            hi: centre + half,
        }
    }

    /// The pixel x of data x.
    pub fn x_px(&self, x: f64) -> f32 {
        self.area.left() + ((x - self.lo.x) / (self.hi.x - self.lo.x)) as f32 * self.area.width()
    }

    /// The pixel y of data y (data y runs up, pixel y down).
    pub fn y_px(&self, y: f64) -> f32 {
        self.area.bottom() - ((y - self.lo.y) / (self.hi.y - self.lo.y)) as f32 * self.area.height()
    }

    /// The pixel position of a data point.
    pub fn to_px(&self, p: DVec2) -> (f32, f32) {
        (self.x_px(p.x), self.y_px(p.y))
    }

    /// Ticks for the x axis, about one per `TICK_SPACING_X` pixels.
    pub fn x_ticks(&self) -> Ticks {
        Ticks::nice(
            self.lo.x,
            self.hi.x,
            (self.area.width() / TICK_SPACING_X).max(2.0) as usize,
        )
    }

    /// Ticks for the y axis, about one per `TICK_SPACING_Y` pixels.
    pub fn y_ticks(&self) -> Ticks {
        Ticks::nice(
            self.lo.y,
            self.hi.y,
            (self.area.height() / TICK_SPACING_Y).max(2.0) as usize,
        )
    }

    /// A mask of the area, so data outside the box is cut at its edge.
    fn clip(&self, pm: &Pixmap) -> Option<Mask> {
        let mut m = Mask::new(pm.width(), pm.height())?;
        m.fill_path(
            &PathBuilder::from_rect(self.area),
            FillRule::Winding,
            true,
            Transform::identity(),
        );
        Some(m)
    }

    /// Draws the panel's shapes, then its lines, cut at the area's edge.
    pub fn draw(&self, pm: &mut Pixmap, panel: &Panel) {
        let mask = self.clip(pm);
        for (shape, color) in &panel.shapes {
            if let Some(path) = self.path(shape, true) {
                pm.fill_path(
                    &path,
                    &paint(*color),
                    FillRule::Winding,
                    Transform::identity(),
                    mask.as_ref(),
                );
            }
        }
        for line in &panel.lines {
            if let Some(path) = self.path(&line.points, false) {
                let stroke = Stroke {
                    width: line.width,
                    line_join: tiny_skia::LineJoin::Round,
                    ..Stroke::default()
                };
                pm.stroke_path(&path, &paint(line.color), &stroke, Transform::identity(), mask.as_ref());
            }
        }
    }

    fn path(&self, points: &[DVec2], closed: bool) -> Option<tiny_skia::Path> {
        let mut pb = PathBuilder::new();
        for (k, p) in points.iter().filter(|p| p.is_finite()).enumerate() {
            let (x, y) = self.to_px(*p);
            if k == 0 { pb.move_to(x, y) } else { pb.line_to(x, y) }
        }
        if closed {
            pb.close();
        }
        pb.finish()
    }

    /// Faint lines across the area at the tick values.
    pub fn grid(&self, pm: &mut Pixmap, x: Option<&Ticks>, y: Option<&Ticks>) {
        let a = self.area;
        for &v in x.map(|t| t.values.as_slice()).unwrap_or_default() {
            segment(pm, (self.x_px(v), a.top()), (self.x_px(v), a.bottom()), GRID, 1.0);
        }
        for &v in y.map(|t| t.values.as_slice()).unwrap_or_default() {
            segment(pm, (a.left(), self.y_px(v)), (a.right(), self.y_px(v)), GRID, 1.0);
        }
    }

    /// A thin frame round the area.
    pub fn frame(&self, pm: &mut Pixmap) {
        let stroke = Stroke {
            width: 1.0,
            ..Stroke::default()
        };
        pm.stroke_path(
            &PathBuilder::from_rect(self.area),
            &paint(INK),
            &stroke,
            Transform::identity(),
            None,
        );
    }

    /// Tick marks and values below the area, and `label` (with its unit) centred under them; an empty label
    /// leaves the values alone.
    pub fn x_axis(&self, pm: &mut Pixmap, ticks: &Ticks, label: &str) {
        let y = self.area.bottom();
        for &v in &ticks.values {
            let x = self.x_px(v);
            segment(pm, (x, y), (x, y + TICK), INK, 1.0);
            text::draw(
                pm,
                &ticks.label(v),
                SMALL,
                (x, y + TICK + 2.0),
                Align::Center,
                Align::Start,
            );
        }
        let mid = 0.5 * (self.area.left() + self.area.right());
        text::draw(pm, label, LABEL, (mid, y + BOTTOM), Align::Center, Align::End);
    }

    /// Tick marks and values left of the area, and `label` (with its unit) reading upwards beside them.
    pub fn y_axis(&self, pm: &mut Pixmap, ticks: &Ticks, label: &str) {
        let x = self.area.left();
        for &v in &ticks.values {
            let y = self.y_px(v);
            segment(pm, (x - TICK, y), (x, y), INK, 1.0);
            text::draw(
                pm,
                &ticks.label(v),
                SMALL,
                (x - TICK - 3.0, y),
                Align::End,
                Align::Center,
            );
        }
        let mid = 0.5 * (self.area.top() + self.area.bottom());
        text::draw_vertical(pm, label, LABEL, (x - LEFT, mid), Align::Center, Align::Start);
    }

    /// The grid at both axes' ticks, drawn before the data.
    pub fn underlay(&self, pm: &mut Pixmap) {
        self.grid(pm, Some(&self.x_ticks()), Some(&self.y_ticks()));
    }

    /// Frame and both axes with their ticks, drawn after the data: the usual decoration of a plot area.
    pub fn decorate(&self, pm: &mut Pixmap, x_label: &str, y_label: &str) {
        let (xt, yt) = (self.x_ticks(), self.y_ticks());
        self.frame(pm);
        self.x_axis(pm, &xt, x_label);
        self.y_axis(pm, &yt, y_label);
    }
}

/// The plot area left inside `cell` once `top` pixels are kept above it and axes are drawn left and below it.
pub fn plot_area(cell: Rect, top: f32) -> Rect {
    let (x, y) = (cell.left() + LEFT, cell.top() + top);
    Rect::from_ltrb(
        x,
        y,
        (cell.right() - 14.0).max(x + 1.0),
        (cell.bottom() - BOTTOM).max(y + 1.0),
    )
    .unwrap_or(cell)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::kit::{canvas, testing::ink};

    fn area() -> Rect {
        Rect::from_xywh(100.0, 50.0, 400.0, 200.0).unwrap()
    }

    #[test]
    fn data_corners_map_to_the_area_corners() {
        let a = Axes::new(area(), DVec2::new(0.0, 10.0), DVec2::new(4.0, 20.0));
        assert_eq!(a.to_px(DVec2::new(0.0, 10.0)), (100.0, 250.0));
        assert_eq!(a.to_px(DVec2::new(4.0, 20.0)), (500.0, 50.0));
        assert_eq!(a.x_ticks().values, [0.0, 1.0, 2.0, 3.0, 4.0]);
        assert_eq!(a.y_ticks().values, [10.0, 15.0, 20.0]);
    }

    #[test]
    fn equal_aspect_keeps_shapes_square_and_holds_the_data() {
        let a = Axes::equal_aspect(area(), DVec2::ZERO, DVec2::new(1.0, 1.0), 0.0);
        let (x0, y0) = a.to_px(DVec2::ZERO);
        let (x1, y1) = a.to_px(DVec2::ONE);
        assert!(((x1 - x0) - (y0 - y1)).abs() < 1e-3 && (y0 - y1 - 200.0).abs() < 1e-3);
        assert!(a.lo.x < 0.0 && a.hi.x > 1.0 && a.lo.y == 0.0);
    }

    #[test]
    fn axes_put_values_below_and_left_and_labels_outside_them() {
        let mut pm = canvas(600, 320);
        let a = Axes::new(area(), DVec2::ZERO, DVec2::new(10.0, 1.0));
        a.decorate(&mut pm, "time (s)", "x (leaf lengths)");
        // Tick values under the area, the x label under those, the y label at the far left; nothing right or above.
        assert!(ink(&pm, 100, 500, 256, 272) > 100, "x tick values");
        assert!(ink(&pm, 250, 350, 276, 296) > 50, "x label");
        assert!(ink(&pm, 60, 95, 40, 260) > 40, "y tick values");
        assert!(ink(&pm, 34, 58, 100, 200) > 20, "y label");
        assert_eq!(ink(&pm, 0, 34, 0, 320), 0, "nothing left of the y label");
        assert_eq!(
            ink(&pm, 502, 600, 0, 320),
            ink(&pm, 502, 520, 250, 272),
            "only the last x value passes the right"
        );
        assert_eq!(ink(&pm, 0, 600, 0, 40), 0, "nothing above the area");
        assert_eq!(ink(&pm, 101, 499, 51, 249), 0, "the area itself stays clear");
    }
}
