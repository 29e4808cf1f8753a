//! Path data (the `d` attribute, SVG 1.1 §8.3) to points in the path's own coordinates, through svgtypes' parsers.

use glam::DVec2;
use svgtypes::{PathParser, PathSegment, SimplePathSegment, SimplifyingPathParser};

use super::Curves;

/// Beyond this magnitude (user units) a coordinate or arc radius is refused when drawing: svgtypes splits an arc into
/// a number of cubics that grows with its radius (about as its sixth root over a 0.1 tolerance), and an absurd one,
/// or one stretched over absurd end points, would take billions.
const MAX_DRAWN: f64 = 1e12;

/// The points of path data, absolute, in the path's own user space (before any `transform`).
///
/// A closing `Z` adds no point in either mode: a clip's outline and a leaf's margin close themselves, and a trend
/// is an open line. An error is svgtypes' message, which gives the offset in `d`.
pub(super) fn points(d: &str, curves: Curves) -> Result<Vec<DVec2>, String> {
    let pts = match curves {
        Curves::Vertices => vertices(d)?,
        Curves::Flatten(n) => flatten(d, n.max(1))?,
    };
    if pts.is_empty() {
        return Err("the path has no points".into());
    }
    Ok(pts)
}

/// The end point of every command as written: the points the artist placed. An arc (`A`) is one command and so
/// one point, however many cubics it takes to draw, so a drawn arc between two tracked points stays two points.
/// Only end points are needed, so the commands are read as written ([`PathParser`]) and made absolute here; the
/// simplifying parser would split an arc into cubics whose joins are not vertices.
fn vertices(d: &str) -> Result<Vec<DVec2>, String> {
    use PathSegment as S;
    let mut pts = Vec::new();
    // The current point and the start of the current subpath, where `Z` returns (SVG 1.1 §8.3.3).
    let (mut cur, mut start) = (DVec2::ZERO, DVec2::ZERO);
    let mut closed = false;
    for seg in PathParser::from(d) {
        let seg = seg.map_err(|e| format!("bad path data: {e}"))?;
        let abs = seg.is_abs();
        let at = move |x: f64, y: f64| if abs { DVec2::new(x, y) } else { cur + DVec2::new(x, y) };
        let end = match seg {
            S::MoveTo { x, y, .. } => {
                let p = at(x, y);
                let back = closed && p == start;
                (cur, start, closed) = (p, p, false);
                // A move back to where the closed subpath began adds no point, as in `flatten`.
                if back {
                    continue;
                }
                p
            }
            S::LineTo { x, y, .. }
            | S::CurveTo { x, y, .. }
            | S::SmoothCurveTo { x, y, .. }
            | S::Quadratic { x, y, .. }
            | S::SmoothQuadratic { x, y, .. }
            | S::EllipticalArc { x, y, .. } => at(x, y),
            S::HorizontalLineTo { x, .. } => DVec2::new(if abs { x } else { cur.x + x }, cur.y),
            S::VerticalLineTo { y, .. } => DVec2::new(cur.x, if abs { y } else { cur.y + y }),
            S::ClosePath { .. } => {
                (cur, closed) = (start, true);
                continue;
            }
        };
        pts.push(end);
        (cur, closed) = (end, false);
    }
    Ok(pts)
}

/// The drawn line: every cubic and quadratic flattened into `steps` points, a line into its end point. The
/// simplifying parser makes commands absolute, resolves the smooth variants' reflected control points, and turns
/// an arc into cubics of at most a quarter turn each (each flattened into `steps` points), drawing it on its
/// ellipse (SVG 1.1 F.6) instead of as a chord.
fn flatten(d: &str, steps: usize) -> Result<Vec<DVec2>, String> {
    use SimplePathSegment as S;
    // NaN is too far as well.
    let too_far = |v: f64| v.is_nan() || v.abs() > MAX_DRAWN;
    let far_point = vertices(d)?.iter().any(|p| too_far(p.x) || too_far(p.y));
    let far_arc = PathParser::from(d)
        .filter_map(Result::ok)
        .any(|s| matches!(s, PathSegment::EllipticalArc { rx, ry, .. } if too_far(rx) || too_far(ry)));
    if far_point || far_arc {
        return Err(format!(
            "a coordinate or an arc radius is beyond {MAX_DRAWN:e}, too far to draw"
        ));
    }
    let mut pts = Vec::new();
    let (mut cur, mut start) = (DVec2::ZERO, DVec2::ZERO);
    let mut closed = false;
    for seg in SimplifyingPathParser::from(d) {
        let seg = seg.map_err(|e| format!("bad path data: {e}"))?;
        let s = |k: usize| k as f64 / steps as f64;
        match seg {
            S::MoveTo { x, y } => {
                let p = DVec2::new(x, y);
                // After `Z` a command other than `M` starts a subpath where the last one began; the parser writes
                // that move out, but it is no point of the drawing. A move back to the start after `Z` is the
                // same place and adds no point either, in both modes.
                if !(closed && p == start) {
                    pts.push(p);
                }
                (cur, start) = (p, p);
            }
            S::LineTo { x, y } => {
                cur = DVec2::new(x, y);
                pts.push(cur);
            }
            S::CurveTo { x1, y1, x2, y2, x, y } => {
                let (c1, c2, end) = (DVec2::new(x1, y1), DVec2::new(x2, y2), DVec2::new(x, y));
                pts.extend((1..=steps).map(|k| cubic(cur, c1, c2, end, s(k))));
                cur = end;
            }
            S::Quadratic { x1, y1, x, y } => {
                let (c, end) = (DVec2::new(x1, y1), DVec2::new(x, y));
                pts.extend((1..=steps).map(|k| quadratic(cur, c, end, s(k))));
                cur = end;
            }
            S::ClosePath => cur = start,
        }
        closed = matches!(seg, S::ClosePath);
    }
    Ok(pts)
}

/// Cubic Bezier B(s) = (1-s)^3 P0 + 3(1-s)^2 s C1 + 3(1-s) s^2 C2 + s^3 P3 (SVG 1.1 §8.3.6).
fn cubic(p0: DVec2, c1: DVec2, c2: DVec2, p3: DVec2, s: f64) -> DVec2 {
    let r = 1.0 - s;
    p0 * (r * r * r) + c1 * (3.0 * r * r * s) + c2 * (3.0 * r * s * s) + p3 * (s * s * s)
}

/// Quadratic Bezier B(s) = (1-s)^2 P0 + 2(1-s) s C + s^2 P2 (SVG 1.1 §8.3.7).
fn quadratic(p0: DVec2, c: DVec2, p2: DVec2, s: f64) -> DVec2 {
    let r = 1.0 - s;
    p0 * (r * r) + c * (2.0 * r * s) + p2 * (s * s)
}
