//! SVG paths as point lists, for everything drawn in a vector editor: example clips (one path a frame), leaf
//! drawings (paths named stalk, midrib, margin, vein...) and trend curves. SVG is y-down; [`y_up`] turns points
//! into scene coordinates.

use std::path::Path;

use glam::DVec2;

use crate::files::FileError;

/// One `<path>` of a document.
#[derive(Debug, Clone, PartialEq)]
pub struct SvgPath {
    /// Its `id`, or its Inkscape label, if any.
    pub name: Option<String>,
    /// Its points, in the file's coordinates (y down).
    pub points: Vec<DVec2>,
    /// Line and column of the element.
    pub position: (usize, usize),
}

/// How curve segments become points.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Curves {
    /// Only the vertices (segment end points): drawn points that are the data, as a clip's tracked points.
    Vertices,
    /// Curves flattened into this many points each: a drawn line whose shape is the data, as a trend.
    Flatten(usize),
}

/// Every `<path>` of the SVG file at `path`, in document order. Errors name the file, and the line and column.
pub fn read_paths(path: &Path, curves: Curves) -> Result<Vec<SvgPath>, FileError> {
    let text = std::fs::read_to_string(path).map_err(|e| FileError::new(path, format!("cannot read: {e}")))?;
    let doc = roxmltree::Document::parse(&text).map_err(|e| {
        let pos = e.pos();
        FileError {
            path: path.to_path_buf(),
            position: Some((pos.row as usize, pos.col as usize)),
            message: e.to_string(),
        }
    })?;
    let mut out = Vec::new();
    for node in doc.descendants().filter(|n| n.has_tag_name("path")) {
        let pos = doc.text_pos_at(node.range().start);
        let position = (pos.row as usize, pos.col as usize);
        let at = |message: String| FileError {
            path: path.to_path_buf(),
            position: Some(position),
            message: format!("path {}: {message}", out.len()),
        };
        let d = node.attribute("d").ok_or_else(|| at("has no `d` attribute".into()))?;
        let label = node
            .attributes()
            .find(|a| a.name() == "label")
            .map(|a| a.value().to_string());
        out.push(SvgPath {
            name: label.or_else(|| node.attribute("id").map(str::to_string)),
            points: path_points(d, curves).map_err(at)?,
            position,
        });
    }
    if out.is_empty() {
        return Err(FileError::new(path, "no <path> elements"));
    }
    Ok(out)
}

/// Points from y-down SVG coordinates to y-up scene coordinates.
pub fn y_up(points: &[DVec2]) -> Vec<DVec2> {
    points.iter().map(|p| DVec2::new(p.x, -p.y)).collect()
}

/// The points of SVG path data, absolute.
fn path_points(d: &str, curves: Curves) -> Result<Vec<DVec2>, String> {
    use svgtypes::{PathParser, PathSegment as S};
    let mut pts = Vec::new();
    let (mut cur, mut start) = (DVec2::ZERO, DVec2::ZERO);
    // The last cubic or quadratic control point, for the smooth variants' reflection.
    let mut last_ctrl: Option<DVec2> = None;
    let steps = match curves {
        Curves::Vertices => 1,
        Curves::Flatten(n) => n.max(1),
    };
    for seg in PathParser::from(d) {
        let seg = seg.map_err(|e| format!("bad path data: {e}"))?;
        let at = |abs: bool, x: f64, y: f64| if abs { DVec2::new(x, y) } else { cur + DVec2::new(x, y) };
        let reflected = last_ctrl.map_or(cur, |c| 2.0 * cur - c);
        // (control points of a cubic from `cur`, end), or the end alone.
        let (cubic, end): (Option<(DVec2, DVec2)>, Option<DVec2>) = match seg {
            S::MoveTo { abs, x, y } => {
                let p = at(abs, x, y);
                start = p;
                (None, Some(p))
            }
            S::LineTo { abs, x, y } => (None, Some(at(abs, x, y))),
            S::HorizontalLineTo { abs, x } => (
                None,
                Some(if abs {
                    DVec2::new(x, cur.y)
                } else {
                    cur + DVec2::new(x, 0.0)
                }),
            ),
            S::VerticalLineTo { abs, y } => (
                None,
                Some(if abs {
                    DVec2::new(cur.x, y)
                } else {
                    cur + DVec2::new(0.0, y)
                }),
            ),
            S::CurveTo {
                abs,
                x1,
                y1,
                x2,
                y2,
                x,
                y,
            } => (Some((at(abs, x1, y1), at(abs, x2, y2))), Some(at(abs, x, y))),
            S::SmoothCurveTo { abs, x2, y2, x, y } => (Some((reflected, at(abs, x2, y2))), Some(at(abs, x, y))),
            S::Quadratic { abs, x1, y1, x, y } => {
                let (q, e) = (at(abs, x1, y1), at(abs, x, y));
                (
                    Some((cur + (q - cur) * (2.0 / 3.0), e + (q - e) * (2.0 / 3.0))),
                    Some(e),
                )
            }
            S::SmoothQuadratic { abs, x, y } => {
                let e = at(abs, x, y);
                (
                    Some((cur + (reflected - cur) * (2.0 / 3.0), e + (reflected - e) * (2.0 / 3.0))),
                    Some(e),
                )
            }
            S::EllipticalArc { abs, x, y, .. } => (None, Some(at(abs, x, y))),
            S::ClosePath { .. } => {
                cur = start;
                last_ctrl = None;
                continue;
            }
        };
        let Some(end) = end else { continue };
        match cubic {
            Some((c1, c2)) => {
                // Cubic Bezier B(s) = (1-s)^3 P0 + 3(1-s)^2 s C1 + 3(1-s) s^2 C2 + s^3 P3.
                for k in 1..=steps {
                    let s = k as f64 / steps as f64;
                    let r = 1.0 - s;
                    pts.push(cur * (r * r * r) + c1 * (3.0 * r * r * s) + c2 * (3.0 * r * s * s) + end * (s * s * s));
                }
                last_ctrl = Some(c2);
            }
            None => {
                pts.push(end);
                last_ctrl = None;
            }
        }
        cur = end;
    }
    if pts.is_empty() {
        return Err("the path has no points".into());
    }
    Ok(pts)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vertices_flattening_and_y_up() {
        let dir = std::env::temp_dir().join(format!("leafsong_svg_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("t.svg");
        std::fs::write(
            &file,
            "<svg xmlns=\"http://www.w3.org/2000/svg\">\n  <path id=\"trend\" d=\"M 0 0 C 0 10 10 10 10 20 l 5 0\"/>\n</svg>",
        )
        .unwrap();
        let v = read_paths(&file, Curves::Vertices).unwrap();
        assert_eq!(v[0].name.as_deref(), Some("trend"));
        assert_eq!(
            v[0].points,
            vec![DVec2::ZERO, DVec2::new(10.0, 20.0), DVec2::new(15.0, 20.0)]
        );
        assert_eq!(v[0].position, (2, 3));
        let f = read_paths(&file, Curves::Flatten(4)).unwrap();
        assert_eq!(f[0].points.len(), 1 + 4 + 1);
        // The curve's midpoint: (0 + 3*0 + 3*10 + 10) / 8, (0 + 30 + 30 + 20) / 8.
        assert!(f[0].points[2].distance(DVec2::new(5.0, 10.0)) < 1e-12);
        assert_eq!(y_up(&f[0].points)[5], DVec2::new(15.0, -20.0));
        std::fs::write(&file, "<svg><path d=\"M 0 0 L\"/></svg>").unwrap();
        let e = read_paths(&file, Curves::Vertices).unwrap_err();
        assert_eq!(e.position, Some((1, 6)));
        std::fs::remove_dir_all(&dir).ok();
    }
}
