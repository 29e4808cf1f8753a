//! What a plot area shows: polylines and filled shapes in data units.

use glam::DVec2;

/// A polyline to draw.
#[derive(Debug, Clone)]
pub struct Line {
    /// Points in data units, y up.
    pub points: Vec<DVec2>,
    /// RGBA colour.
    pub color: [u8; 4],
    /// Stroke width in pixels.
    pub width: f32,
}

/// Lines and filled shapes sharing one data-to-pixel mapping.
#[derive(Debug, Clone, Default)]
pub struct Panel {
    /// Lines, drawn in order.
    pub lines: Vec<Line>,
    /// Filled polygons (leaf silhouettes), drawn under the lines.
    pub shapes: Vec<(Vec<DVec2>, [u8; 4])>,
}

impl Panel {
    /// The smallest box holding every point, or None for an empty panel.
    pub fn bounds(&self) -> Option<(DVec2, DVec2)> {
        let points = self
            .lines
            .iter()
            .flat_map(|l| l.points.iter())
            .chain(self.shapes.iter().flat_map(|s| s.0.iter()));
        let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
        for p in points.filter(|p| p.is_finite()) {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        lo.is_finite().then_some((lo, hi))
    }

    /// The panel with every point multiplied by `k` (to show scene units as leaf lengths).
    pub fn scaled(mut self, k: f64) -> Panel {
        for p in self
            .lines
            .iter_mut()
            .flat_map(|l| l.points.iter_mut())
            .chain(self.shapes.iter_mut().flat_map(|s| s.0.iter_mut()))
        {
            *p *= k;
        }
        self
    }

    /// Adds a polyline if it has at least two points (a single point draws nothing).
    pub fn push_line(&mut self, points: Vec<DVec2>, color: [u8; 4], width: f32) {
        if points.len() >= 2 {
            self.lines.push(Line { points, color, width });
        }
    }
}
