//! Polylines parameterized by arc length: the one representation every curve (example trajectory, trend, drawn
//! trend) is measured in.

use glam::DVec2;

/// A polyline with its cumulative arc length, evaluated at arc length `s`.
#[derive(Debug, Clone, PartialEq)]
pub struct ArcPath {
    points: Vec<DVec2>,
    cumulative: Vec<f64>,
}

impl ArcPath {
    /// Builds the path, dropping points that repeat the previous one (they carry no arc length).
    pub fn new(points: &[DVec2]) -> Self {
        let mut kept: Vec<DVec2> = Vec::with_capacity(points.len());
        for &p in points {
            if kept.last().is_none_or(|q| q.distance(p) > 1e-12) {
                kept.push(p);
            }
        }
        let mut cumulative = Vec::with_capacity(kept.len());
        let mut s = 0.0;
        for (i, p) in kept.iter().enumerate() {
            if i > 0 {
                s += kept[i - 1].distance(*p);
            }
            cumulative.push(s);
        }
        Self {
            points: kept,
            cumulative,
        }
    }

    /// Total arc length.
    pub fn length(&self) -> f64 {
        self.cumulative.last().copied().unwrap_or(0.0)
    }

    /// The vertices kept.
    pub fn points(&self) -> &[DVec2] {
        &self.points
    }

    /// The point at arc length `s`, clamped to the ends.
    pub fn at(&self, s: f64) -> DVec2 {
        match self.points.len() {
            0 => DVec2::ZERO,
            1 => self.points[0],
            n => {
                if s <= 0.0 {
                    return self.points[0];
                }
                if s >= self.length() {
                    return self.points[n - 1];
                }
                // First vertex whose arc length exceeds s.
                let i = self.cumulative.partition_point(|&c| c <= s).clamp(1, n - 1);
                let (s0, s1) = (self.cumulative[i - 1], self.cumulative[i]);
                let u = if s1 > s0 { (s - s0) / (s1 - s0) } else { 0.0 };
                self.points[i - 1].lerp(self.points[i], u)
            }
        }
    }

    /// Unit tangent at arc length `s` (of the segment holding it).
    pub fn tangent_at(&self, s: f64) -> DVec2 {
        let n = self.points.len();
        if n < 2 {
            return DVec2::NEG_Y;
        }
        let i = self.cumulative.partition_point(|&c| c <= s).clamp(1, n - 1);
        (self.points[i] - self.points[i - 1]).normalize_or(DVec2::NEG_Y)
    }

    /// The same polyline with an index by arc length, so evaluation costs O(1) (see [`UniformPath`]).
    pub fn indexed(self) -> UniformPath {
        let segments = self.points.len().saturating_sub(1);
        let buckets = segments.max(1);
        let step = self.length() / buckets as f64;
        let mut index = Vec::with_capacity(buckets);
        let mut i = 0usize;
        for k in 0..buckets {
            // The segment holding arc length k * step: the last one starting at or before it.
            let s = k as f64 * step;
            while i + 1 < segments && self.cumulative[i + 1] <= s {
                i += 1;
            }
            index.push(i as u32);
        }
        UniformPath {
            path: self,
            step,
            index,
        }
    }

    /// Distance from `p` to the nearest point of the polyline.
    pub fn distance_to(&self, p: DVec2) -> f64 {
        distance_to_polyline(&self.points, p)
    }
}

/// A polyline by arc length with a uniform index into its segments, so evaluation at arc length `s` costs O(1):
/// the form the matcher uses in its inner loop and every plan evaluates along. It holds only the polyline's own
/// vertices (a straight trend is two points, whatever its length), not samples of it, so it is exactly the
/// [`ArcPath`] it was made from.
#[derive(Debug, Clone, PartialEq)]
pub struct UniformPath {
    path: ArcPath,
    /// Arc length between index entries: the mean segment length.
    step: f64,
    /// Entry k: the segment (its first vertex) holding arc length k * step.
    index: Vec<u32>,
}

impl Default for UniformPath {
    /// A path of one point at the origin (what a plan read back from a file has until it is given its trend).
    fn default() -> Self {
        ArcPath::new(&[DVec2::ZERO]).indexed()
    }
}

impl UniformPath {
    /// Total arc length.
    pub fn length(&self) -> f64 {
        self.path.length()
    }

    /// The polyline's vertices.
    pub fn points(&self) -> &[DVec2] {
        self.path.points()
    }

    /// The arc length from the first vertex to each vertex.
    pub fn arc_lengths(&self) -> &[f64] {
        &self.path.cumulative
    }

    /// Heap bytes it holds (vertices, arc lengths and index), for memory reports.
    pub fn heap_bytes(&self) -> usize {
        self.path.points.capacity() * std::mem::size_of::<DVec2>()
            + self.path.cumulative.capacity() * std::mem::size_of::<f64>()
            + self.index.capacity() * std::mem::size_of::<u32>()
    }

    /// The point at arc length `s`, clamped to the ends: [`ArcPath::at`], found through the index.
    #[inline]
    pub fn at(&self, s: f64) -> DVec2 {
        let (points, cumulative) = (&self.path.points, &self.path.cumulative);
        let n = points.len();
        if n < 2 || s <= 0.0 {
            return points.first().copied().unwrap_or(DVec2::ZERO);
        }
        if s >= self.length() {
            return points[n - 1];
        }
        let i = self.segment_holding(s);
        let (s0, s1) = (cumulative[i], cumulative[i + 1]);
        let u = if s1 > s0 { (s - s0) / (s1 - s0) } else { 0.0 };
        points[i].lerp(points[i + 1], u)
    }

    /// The segment (its first vertex) holding arc length `s >= 0`, found through the index; the last one for `s`
    /// at or past the end. The path has two points at least.
    #[inline]
    fn segment_holding(&self, s: f64) -> usize {
        let (n, cumulative) = (self.path.points.len(), &self.path.cumulative);
        let k = ((s / self.step) as usize).min(self.index.len() - 1);
        let mut i = self.index[k] as usize;
        // A bucket spans a mean segment: a step or two past its entry at most, unless segments differ widely.
        while i + 2 < n && cumulative[i + 1] <= s {
            i += 1;
        }
        i
    }

    /// [`project_onto_polyline`] restricted to the part of the path near arc length `s`: the arc length and signed
    /// distance of `p`'s nearest point among the segments that reach within `reach` of `s` along the path (and one
    /// more either side, so a nearest vertex is met from both its segments, as the whole search meets it). Where
    /// the path's nearest point overall lies in that stretch the answer is the same: distance, side and arc length
    /// (the arc is summed in the same order). A point `r` from D(s) has its nearest point within `2 r` of D(s),
    /// which is within `pi r` of arc while D's radius of curvature is at least `r`, so `reach = 4 r` finds the
    /// overall nearest except where D comes back near itself, and there the stretch's own nearest point is the
    /// meaningful one. Past an end (`s` outside `[0, length]`, D continued along its end tangent) the point is at
    /// most `r + e` from D's end, `e` being how far past it `s` is, so the search is about the end and `4 e`
    /// wider. A NaN `s` searches the whole path; a negative `reach` counts as 0.
    pub fn project_near(&self, p: DVec2, s: f64, reach: f64) -> (f64, f64) {
        let points = &self.path.points;
        let n = points.len();
        if n < 2 || s.is_nan() {
            return project_onto_polyline(points, p);
        }
        let on = s.clamp(0.0, self.length());
        let reach = reach.max(0.0) + 4.0 * (s - on).abs();
        let lo = self.segment_holding((on - reach).max(0.0)).saturating_sub(1);
        let hi = (self.segment_holding((on + reach).max(0.0)) + 1).min(n - 2);
        project_onto_segments(&points[lo..=hi + 1], self.path.cumulative[lo], p)
    }

    /// The one segment holding every arc length in `[lo, hi]`, where the first and last segments run on past the
    /// path's ends as [`UniformPath::at_extended`] continues them: across that span the path is the segment's
    /// line, and its chords all have the segment's direction. `None` where the span reaches an inner vertex.
    pub fn piece(&self, lo: f64, hi: f64) -> Option<PathPiece> {
        let (points, cumulative) = (&self.path.points, &self.path.cumulative);
        let n = points.len();
        if n < 2 || lo.partial_cmp(&hi).is_none_or(|o| o.is_gt()) {
            return None;
        }
        // The segment holding the span's start (the first one before the path, the last one past it).
        let i = self.segment_holding(lo.max(0.0));
        let (s0, s1) = (cumulative[i], cumulative[i + 1]);
        (s1 > s0 && (hi < s1 || i + 2 == n)).then(|| PathPiece {
            from: points[i],
            to: points[i + 1],
            s0,
            per_arc: 1.0 / (s1 - s0),
            direction: (points[i + 1] - points[i]).normalize_or(DVec2::NEG_Y),
        })
    }

    /// Unit tangent at arc length `s`, taken over `h` either side (straight down for a path of one point).
    pub fn tangent_at(&self, s: f64, h: f64) -> DVec2 {
        (self.at_extended(s + h) - self.at_extended(s - h))
            .try_normalize()
            .unwrap_or(DVec2::NEG_Y)
    }

    /// The point at arc length `s`, continued along the end tangents beyond either end (a chain may run a little
    /// past its trend).
    pub fn at_extended(&self, s: f64) -> DVec2 {
        let points = self.points();
        let n = points.len();
        if n < 2 || (0.0..=self.length()).contains(&s) {
            return self.at(s);
        }
        let (a, b, from) = if s < 0.0 {
            (points[1], points[0], 0.0)
        } else {
            (points[n - 2], points[n - 1], self.length())
        };
        b + (b - a).normalize_or_zero() * (s - from).abs()
    }
}

/// One segment of a [`UniformPath`] and its arc lengths ([`UniformPath::piece`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathPiece {
    from: DVec2,
    to: DVec2,
    /// The segment's start along the path, and one over its length (divided once, when the piece is made).
    s0: f64,
    per_arc: f64,
    direction: DVec2,
}

impl PathPiece {
    /// The point at arc length `s` of the path, for `s` in the span the piece was made for: [`UniformPath::at`]'s
    /// inside the path and [`UniformPath::at_extended`]'s past its ends, to rounding (the segment's share is a
    /// product with its reciprocal length, not a quotient).
    #[inline]
    pub fn at(&self, s: f64) -> DVec2 {
        self.from.lerp(self.to, (s - self.s0) * self.per_arc)
    }

    /// The segment's unit direction.
    #[inline]
    pub fn direction(&self) -> DVec2 {
        self.direction
    }
}

/// Unit tangent of a per-frame path at frame `f`, by central difference (straight down where it stands still).
pub fn frame_tangent(path: &[DVec2], f: usize) -> DVec2 {
    let (a, b) = (f.saturating_sub(1), (f + 1).min(path.len() - 1));
    (path[b] - path[a]).try_normalize().unwrap_or(DVec2::NEG_Y)
}

/// Where `p` projects onto a polyline: the arc length of its nearest point and its signed distance, positive on
/// the side of the segment direction's left-hand normal (for a path going down, +x). `(0, inf)` for no points.
pub fn project_onto_polyline(points: &[DVec2], p: DVec2) -> (f64, f64) {
    if points.len() < 2 {
        return (0.0, points.first().map_or(f64::INFINITY, |q| q.distance(p)));
    }
    project_onto_segments(points, 0.0, p)
}

/// [`project_onto_polyline`] over a polyline of two points or more whose first vertex lies at arc length `arc`.
fn project_onto_segments(points: &[DVec2], mut arc: f64, p: DVec2) -> (f64, f64) {
    let mut best = (f64::INFINITY, 0.0, 0.0);
    for w in points.windows(2) {
        let d = w[1] - w[0];
        let len = d.length();
        if len <= 0.0 {
            continue;
        }
        let u = ((p - w[0]).dot(d) / (len * len)).clamp(0.0, 1.0);
        let q = w[0] + d * u;
        let dist = q.distance(p);
        if dist < best.0 {
            best = (dist, arc + u * len, (p - q).dot(d.perp() / len));
        }
        arc += len;
    }
    // Beyond a corner the perpendicular part is shorter than the distance: keep the distance, with its side.
    (best.1, best.0.copysign(if best.2 == 0.0 { 1.0 } else { best.2 }))
}

/// Distance from `p` to the nearest point of a polyline.
pub fn distance_to_polyline(points: &[DVec2], p: DVec2) -> f64 {
    match points.len() {
        0 => f64::INFINITY,
        1 => points[0].distance(p),
        _ => points
            .windows(2)
            .map(|w| {
                let d = w[1] - w[0];
                let len2 = d.length_squared();
                let u = if len2 > 0.0 {
                    ((p - w[0]).dot(d) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                (w[0] + d * u).distance(p)
            })
            .fold(f64::INFINITY, f64::min),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arc_length_evaluation() {
        let p = ArcPath::new(&[
            DVec2::new(0.0, 0.0),
            DVec2::new(3.0, 0.0),
            DVec2::new(3.0, 0.0),
            DVec2::new(3.0, -4.0),
        ]);
        assert_eq!(p.length(), 7.0);
        assert_eq!(p.points().len(), 3);
        assert!(p.at(1.5).distance(DVec2::new(1.5, 0.0)) < 1e-12);
        assert!(p.at(5.0).distance(DVec2::new(3.0, -2.0)) < 1e-12);
        assert_eq!(p.at(-1.0), DVec2::new(0.0, 0.0));
        assert_eq!(p.at(99.0), DVec2::new(3.0, -4.0));
        let u = p.clone().indexed();
        assert_eq!(u.points().len(), 3);
        assert!((u.length() - 7.0).abs() < 1e-12);
        assert!(u.at(5.0).distance(DVec2::new(3.0, -2.0)) < 1e-12);
        assert!((p.distance_to(DVec2::new(1.0, 2.0)) - 2.0).abs() < 1e-12);
        // Continued along the end tangents: down past the end, left before the start.
        assert!(u.at_extended(8.0).distance(DVec2::new(3.0, -5.0)) < 1e-9);
        assert!(u.at_extended(-2.0).distance(DVec2::new(-2.0, 0.0)) < 1e-9);
        assert_eq!(u.at_extended(5.0), u.at(5.0));
    }

    #[test]
    fn a_piece_is_the_path_across_its_span() {
        let pts: Vec<DVec2> = (0..30)
            .map(|k| {
                let a = k as f64;
                DVec2::new((a * 0.4).sin() * 3.0, -a * (1.0 + 0.5 * (a * 0.3).cos()))
            })
            .collect();
        let u = ArcPath::new(&pts).indexed();
        let (len, cumulative) = (u.length(), &u.path.cumulative);
        let (mut found, mut refused) = (0, 0);
        for j in 0..2000 {
            let lo = len * (j as f64 / 2000.0) * 1.1 - 0.05 * len;
            let hi = lo + 0.2 + 0.3 * (j % 7) as f64;
            // An inner vertex strictly after the span's start and at or before its end.
            let crosses = cumulative[1..cumulative.len() - 1].iter().any(|&c| c > lo && c <= hi);
            match u.piece(lo, hi) {
                Some(p) => {
                    found += 1;
                    assert!(!crosses, "a piece across a vertex: [{lo}, {hi}]");
                    for q in 0..=20 {
                        let s = lo + (hi - lo) * q as f64 / 20.0;
                        if (0.0..len).contains(&s) {
                            assert!(p.at(s).distance(u.at(s)) < 1e-12 * (1.0 + len), "at s = {s}");
                        } else {
                            assert!(p.at(s).distance(u.at_extended(s)) < 1e-9, "at s = {s}");
                        }
                    }
                }
                None => {
                    refused += 1;
                    assert!(crosses, "refused with no vertex inside: [{lo}, {hi}]");
                }
            }
        }
        assert!(found > 100 && refused > 100, "{found} pieces, {refused} refused");
        assert!(u.piece(2.0, 1.0).is_none() && u.piece(f64::NAN, 1.0).is_none());
        // A straight path is one piece whatever the span, past either end too.
        let line = ArcPath::new(&[DVec2::new(0.0, 6.0), DVec2::new(2.0, -60.0)]).indexed();
        let p = line.piece(-3.0, 80.0).expect("one segment");
        assert!(p.at(-3.0).distance(line.at_extended(-3.0)) < 1e-9);
        assert!(p.at(80.0).distance(line.at_extended(80.0)) < 1e-9);
        assert!(p.at(10.0).distance(line.at(10.0)) < 1e-12);
    }

    #[test]
    fn the_index_finds_what_a_search_finds() {
        // Uneven segments, so buckets hold several vertices or none.
        let pts: Vec<DVec2> = (0..40)
            .map(|k| {
                let a = k as f64;
                DVec2::new(a.powi(2) * 0.01, -a - (a * 0.7).sin())
            })
            .collect();
        let p = ArcPath::new(&pts);
        let u = p.clone().indexed();
        let len = p.length();
        for j in 0..=4000 {
            let s = len * (j as f64 / 4000.0) * 1.01 - 0.005 * len;
            assert_eq!(u.at(s), p.at(s), "at s = {s}");
        }
    }

    #[test]
    fn the_near_projection_is_the_whole_one_where_the_path_does_not_come_back() {
        // A gently winding path of uneven segments (radius of curvature well above the offsets below).
        let pts: Vec<DVec2> = (0..60)
            .scan(0.0, |a: &mut f64, k| {
                *a += 0.3 + 1.2 * (k as f64 * 0.9).sin().abs();
                Some(DVec2::new(4.0 * (*a * 0.08).sin(), -*a))
            })
            .collect();
        let u = ArcPath::new(&pts).indexed();
        let len = u.length();
        let (mut sides, mut off_ends) = ([0, 0], 0);
        for j in 0..3000 {
            let s = len * (j as f64 / 3000.0) * 1.1 - 0.05 * len;
            let r = 0.05 + 1.5 * ((j * 7 % 13) as f64 / 13.0);
            // A point r from D(s), across D and along it by turns (and past the ends, where D is continued).
            let normal = u.tangent_at(s, 0.5).perp();
            let along = u.tangent_at(s, 0.5) * 0.3 * r * ((j % 5) as f64 - 2.0);
            let sign = if j % 2 == 0 { 1.0 } else { -1.0 };
            let p = u.at_extended(s) + normal * r * sign + along;
            let whole = project_onto_polyline(u.points(), p);
            let near = u.project_near(p, s, 4.0 * p.distance(u.at_extended(s)));
            assert_eq!(near.1, whole.1, "signed distance at s = {s}, r = {r}");
            assert!(
                (near.0 - whole.0).abs() < 1e-9 * (1.0 + len),
                "arc at s = {s}: {near:?} vs {whole:?}"
            );
            sides[usize::from(whole.1 > 0.0)] += 1;
            off_ends += usize::from(!(0.0..=len).contains(&s));
        }
        assert!(
            sides[0] > 1000 && sides[1] > 1000 && off_ends > 100,
            "{sides:?} {off_ends}"
        );
        // A hairpin: a point beside the way down is nearer the way back up, which the near stretch leaves out.
        let hairpin = ArcPath::new(&[
            DVec2::new(0.0, 0.0),
            DVec2::new(0.0, -20.0),
            DVec2::new(1.0, -20.0),
            DVec2::new(1.0, 0.0),
        ])
        .indexed();
        let p = DVec2::new(0.6, -5.0);
        let whole = project_onto_polyline(hairpin.points(), p);
        let near = hairpin.project_near(p, 5.0, 4.0 * 0.6);
        assert!(
            (whole.1.abs() - 0.4).abs() < 1e-12 && (whole.0 - 36.0).abs() < 1e-9,
            "{whole:?}"
        );
        assert!(
            (near.1.abs() - 0.6).abs() < 1e-12 && (near.0 - 5.0).abs() < 1e-9,
            "{near:?}"
        );
        // Past an end the point can be nearest a part of D farther along than 4 r from the end: here the way back up
        // from a corner, 7.5 along, for a point 3.2 from D(-3) (on D's continuation above its start).
        let corner = ArcPath::new(&[
            DVec2::new(0.0, 0.0),
            DVec2::new(0.0, -1.0),
            DVec2::new(2.5, -1.0),
            DVec2::new(2.5, -0.5),
            DVec2::new(2.5, 10.0),
        ])
        .indexed();
        let p = DVec2::new(1.0, 3.0);
        let whole = project_onto_polyline(corner.points(), p);
        assert!(
            (whole.0 - 7.5).abs() < 1e-12 && (whole.1.abs() - 1.5).abs() < 1e-12,
            "{whole:?}"
        );
        let r = p.distance(corner.at_extended(-3.0));
        assert_eq!(corner.project_near(p, -3.0, 4.0 * r), whole);
        // A NaN arc length searches the whole path, and a negative reach is no reach.
        assert_eq!(corner.project_near(p, f64::NAN, 1.0), whole);
        assert!((corner.project_near(DVec2::new(0.3, -0.5), 0.5, -2.0).1 - 0.3).abs() < 1e-12);
        // A path of one point has no stretch to search: the whole answer.
        let dot = ArcPath::new(&[DVec2::new(1.0, 1.0)]).indexed();
        assert_eq!(
            dot.project_near(DVec2::ZERO, 0.0, 1.0),
            project_onto_polyline(dot.points(), DVec2::ZERO)
        );
    }
}
