//! SVG paths as point lists, for everything drawn in a vector editor: example clips (one path a frame), leaf
//! drawings (paths named stalk, midrib, margin, vein...) and trend curves. SVG is y-down; [`y_up`] turns points
//! into scene coordinates.
//!
//! The coordinates returned are the root `<svg>`'s user space (its `viewBox` coordinates), after every element
//! transform: the path's own `transform` and every ancestor group's (Inkscape puts one on each layer), and the
//! viewport of any nested `<svg>`. These are the numbers an artist sees as the drawing's coordinates (Inkscape's
//! rulers and XML editor, in the document's units when its scale is 1, e.g. millimetres for an A4 page with
//! `viewBox="0 0 210 297"`). The root's own viewBox-to-viewport map (its `width`, `height` and
//! `preserveAspectRatio`) is not applied: it only says how large the page prints, which no consumer uses (a
//! drawing is scaled to a unit midrib, a clip and a trend are in the drawing's units).
//!
//! Only what is drawn is read: paths inside `<defs>`, `<clipPath>`, `<mask>`, `<symbol>`, `<marker>`, `<pattern>`
//! or a foreign element are skipped, and so are hidden ones (`display:none` on the path or an ancestor, as
//! Inkscape hides a layer, or an inherited `visibility:hidden`), since an artist hides what is not part of the
//! drawing (a reference photo's tracing, construction lines). `<use>` references are not followed, and CSS style
//! sheets are not read (only `style` attributes and presentation attributes).

mod path_data;
mod space;

use std::path::Path;

use glam::{DAffine2, DVec2};
use roxmltree::Node;

use crate::files::FileError;

/// The SVG namespace; elements without a namespace count as SVG too (hand-written files often omit it).
const SVG_NS: &str = "http://www.w3.org/2000/svg";
/// Inkscape's namespace, for layer and object labels.
const INKSCAPE_NS: &str = "http://www.inkscape.org/namespaces/inkscape";
/// Elements whose content is never rendered where it stands, only referenced (SVG 1.1 §5.3 defs, §5.5 symbol,
/// §11.6 marker, §13.3 pattern, §14.3 clipPath, §14.4 mask; §23.1 foreignObject holds other markup).
const NOT_RENDERED: [&str; 7] = [
    "defs",
    "symbol",
    "marker",
    "pattern",
    "clipPath",
    "mask",
    "foreignObject",
];

/// One drawn `<path>` of a document.
#[derive(Debug, Clone, PartialEq)]
pub struct SvgPath {
    /// Its Inkscape label (`inkscape:label`), else its `id`, if any.
    pub name: Option<String>,
    /// Its points in the root's user space (y down), every transform applied (see the module docs).
    pub points: Vec<DVec2>,
    /// Line and column of the element.
    pub position: (usize, usize),
}

/// How curve segments become points.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Curves {
    /// Only the vertices (end points of the path's commands as written): drawn points that are the data, as a
    /// clip's tracked points. An arc (`A`) is one vertex, its end, however many cubics it takes to draw.
    Vertices,
    /// Curves flattened into this many points each (an arc into this many per cubic of at most a quarter turn it
    /// becomes): a drawn line whose shape is the data, as a trend.
    Flatten(usize),
}

/// What is wrong with an element; read as part of a [`FileError`] located at that element.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
enum SvgError {
    /// A `<path>` without `d`.
    #[error("has no `d` attribute")]
    NoPathData,
    /// Path data that does not parse or draws nothing (svgtypes' message, with the offset in `d`).
    #[error("{0}")]
    PathData(String),
    /// A geometry attribute (`transform`, `viewBox`, a length...) that does not parse or cannot be used.
    #[error("bad `{name}` \"{value}\": {reason}")]
    Attribute {
        name: &'static str,
        value: String,
        reason: String,
    },
    /// Coordinates that overflow, as from `1e308` or `scale(1e300)`.
    #[error("a point is not finite")]
    NotFinite,
}

impl SvgError {
    fn attribute(name: &'static str, value: &str, reason: String) -> Self {
        Self::Attribute {
            name,
            value: value.to_string(),
            reason,
        }
    }
}

/// Every drawn `<path>` of the SVG file at `path`, in document order, in the root's user space (see the module
/// docs). Errors name the file, and the line and column of the element at fault (the path, or the group or
/// nested `<svg>` above it whose attribute is bad).
pub fn read_paths(path: &Path, curves: Curves) -> Result<Vec<SvgPath>, FileError> {
    let text = std::fs::read_to_string(path).map_err(|e| FileError::new(path, format!("cannot read: {e}")))?;
    parse_paths(&text, path, curves)
}

/// [`read_paths`] of an SVG document already read (`path` names it in errors).
pub fn parse_paths(text: &str, path: &Path, curves: Curves) -> Result<Vec<SvgPath>, FileError> {
    let doc = roxmltree::Document::parse(text).map_err(|e| {
        let pos = e.pos();
        FileError {
            path: path.to_path_buf(),
            position: Some((pos.row as usize, pos.col as usize)),
            message: e.to_string(),
        }
    })?;
    let position = |node: Node| {
        let pos = doc.text_pos_at(node.range().start);
        (pos.row as usize, pos.col as usize)
    };
    let mut out = Vec::new();
    for node in doc.descendants().filter(|n| is_svg(*n, "path")) {
        let index = out.len();
        let located = |at: Node, e: SvgError| FileError {
            path: path.to_path_buf(),
            position: Some(position(at)),
            message: if at == node {
                format!("path {index}: {e}")
            } else {
                format!("<{}> above path {index}: {e}", at.tag_name().name())
            },
        };
        let Some(to_root) = placement(node).map_err(|(at, e)| located(at, e))? else {
            continue;
        };
        let d = node.attribute("d").ok_or_else(|| located(node, SvgError::NoPathData))?;
        let points: Vec<DVec2> = path_data::points(d, curves)
            .map_err(|e| located(node, SvgError::PathData(e)))?
            .into_iter()
            .map(|p| to_root.transform_point2(p))
            .collect();
        if points.iter().any(|p| !p.is_finite()) {
            return Err(located(node, SvgError::NotFinite));
        }
        let label = node.attribute((INKSCAPE_NS, "label"));
        out.push(SvgPath {
            name: label.or_else(|| node.attribute("id")).map(str::to_string),
            points,
            position: position(node),
        });
    }
    if out.is_empty() {
        return Err(FileError::new(path, "no drawn <path> elements"));
    }
    Ok(out)
}

/// Points from y-down SVG coordinates to y-up scene coordinates.
pub fn y_up(points: &[DVec2]) -> Vec<DVec2> {
    points.iter().map(|p| DVec2::new(p.x, -p.y)).collect()
}

/// Where a path is drawn: the map from its own user space to the root's, composed from the root down (SVG 1.1
/// §7.5: each element's transform applies inside its parent's), or `None` where it is not drawn (inside a
/// non-rendered or foreign element, hidden, or in a nested `<svg>` of zero size). An error names the element whose
/// attribute is bad.
fn placement<'a, 'i>(path: Node<'a, 'i>) -> Result<Option<DAffine2>, (Node<'a, 'i>, SvgError)> {
    let mut chain: Vec<Node> = path.ancestors().filter(Node::is_element).collect();
    chain.reverse();
    let mut to_root = DAffine2::IDENTITY;
    // The enclosing viewport's size, for percentages in a nested <svg>.
    let mut size = None;
    let mut visible = true;
    for (k, &node) in chain.iter().enumerate() {
        let ns = node.tag_name().namespace();
        if ns.is_some_and(|n| n != SVG_NS) || NOT_RENDERED.contains(&node.tag_name().name()) {
            return Ok(None);
        }
        // `display` is not inherited, but an element with `display:none` renders none of its content; `visibility`
        // is inherited and a descendant may set it back (SVG 1.1 §11.5).
        if property(node, "display") == Some("none") {
            return Ok(None);
        }
        match property(node, "visibility") {
            Some("hidden" | "collapse") => visible = false,
            Some("visible") => visible = true,
            _ => {}
        }
        if k == 0 {
            // The root: its coordinates are the ones returned, so its viewport map is not applied (module docs).
            size = space::root_size(node);
        } else if node.tag_name().name() == "svg" {
            match space::viewport(node, size).map_err(|e| (node, e))? {
                Some((map, inner)) => (to_root, size) = (to_root * map, inner),
                None => return Ok(None),
            }
        } else {
            to_root *= space::transform(node).map_err(|e| (node, e))?;
        }
    }
    Ok(visible.then_some(to_root))
}

/// Whether `node` is the SVG element `name` (in the SVG namespace, or in none).
fn is_svg(node: Node, name: &str) -> bool {
    node.is_element() && node.tag_name().name() == name && node.tag_name().namespace().is_none_or(|n| n == SVG_NS)
}

/// A presentation property of the element: its `style` declaration, which wins, else its attribute (SVG 1.1
/// §6.4). `!important` and surrounding space are dropped.
fn property<'a>(node: Node<'a, '_>, name: &str) -> Option<&'a str> {
    let declared = node.attribute("style").and_then(|style| {
        style
            .split(';')
            .filter_map(|d| d.split_once(':'))
            .rfind(|(k, _)| k.trim() == name)
            .map(|(_, v)| v.trim())
    });
    let value = declared.or_else(|| node.attribute(name).map(str::trim))?;
    Some(value.trim_end_matches("!important").trim_end())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Writes `text` to a fresh file and reads it; the folder lives as long as the returned guard.
    fn read(text: &str, curves: Curves) -> Result<Vec<SvgPath>, FileError> {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("t.svg");
        std::fs::write(&file, text).unwrap();
        read_paths(&file, curves)
    }

    /// 1-based line and column of the first `needle` in `text`.
    fn line_col(text: &str, needle: &str) -> (usize, usize) {
        let at = text.find(needle).unwrap();
        let line_start = text[..at].rfind('\n').map_or(0, |k| k + 1);
        (text[..at].matches('\n').count() + 1, at - line_start + 1)
    }

    fn close(a: &[DVec2], b: &[DVec2], tol: f64) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(p, q)| p.distance(*q) < tol)
    }

    #[test]
    fn vertices_flattening_and_y_up() {
        let text = "<svg xmlns=\"http://www.w3.org/2000/svg\">\n  <path id=\"trend\" d=\"M 0 0 C 0 10 10 10 10 20 l 5 0\"/>\n</svg>";
        let v = read(text, Curves::Vertices).unwrap();
        assert_eq!(v[0].name.as_deref(), Some("trend"));
        assert_eq!(
            v[0].points,
            vec![DVec2::ZERO, DVec2::new(10.0, 20.0), DVec2::new(15.0, 20.0)]
        );
        assert_eq!(v[0].position, (2, 3));
        let f = read(text, Curves::Flatten(4)).unwrap();
        assert_eq!(f[0].points.len(), 1 + 4 + 1);
        // The curve's midpoint: (0 + 3*0 + 3*10 + 10) / 8, (0 + 30 + 30 + 20) / 8.
        assert!(f[0].points[2].distance(DVec2::new(5.0, 10.0)) < 1e-12);
        assert_eq!(y_up(&f[0].points)[5], DVec2::new(15.0, -20.0));
        let e = read("<svg><path d=\"M 0 0 L\"/></svg>", Curves::Vertices).unwrap_err();
        assert_eq!(e.position, Some((1, 6)));
    }

    /// What Inkscape 1.x saves for an A4 page in millimetres: namespaces, a named view, a translated layer, a
    /// hidden layer, a path in `<defs>`.
    const INKSCAPE: &str = r##"<?xml version="1.0" encoding="UTF-8" standalone="no"?>
<!-- Created with Inkscape (http://www.inkscape.org/) -->

<svg
   width="210mm"
   height="297mm"
   viewBox="0 0 210 297"
   version="1.1"
   id="svg1"
   inkscape:version="1.3.2 (091e20e, 2023-11-25, custom)"
   sodipodi:docname="leaf.svg"
   xmlns:inkscape="http://www.inkscape.org/namespaces/inkscape"
   xmlns:sodipodi="http://sodipodi.sourceforge.net/DTD/sodipodi-0.dtd"
   xmlns="http://www.w3.org/2000/svg"
   xmlns:svg="http://www.w3.org/2000/svg">
  <sodipodi:namedview
     id="namedview1"
     pagecolor="#ffffff"
     bordercolor="#000000"
     inkscape:document-units="mm" />
  <defs
     id="defs1">
    <path
       id="arrow"
       d="M 0,0 5,5" />
  </defs>
  <g
     inkscape:groupmode="layer"
     id="layer2"
     inkscape:label="Sketch"
     style="display:none">
    <path
       style="fill:none;stroke:#000000;stroke-width:0.264583"
       d="m 1,1 2,2"
       id="path9" />
  </g>
  <g
     inkscape:label="Layer 1"
     inkscape:groupmode="layer"
     id="layer1"
     transform="translate(-12.5,30)">
    <path
       style="fill:none;stroke:#000000;stroke-width:0.264583"
       d="m 20,10 h 10 v 5 l -5,5"
       id="path1"
       inkscape:label="midrib" />
    <path
       style="fill:none;stroke:#000000;stroke-width:0.264583"
       d="M 50,40 A 10,10 0 0 1 70,40"
       id="arc"
       transform="translate(0,-10)" />
    <g
       id="g2"
       transform="matrix(2,0,0,2,10,0)">
      <g
         id="g3"
         transform="rotate(90) scale(0.5,1)">
        <path
           d="M 4,2 L 4,6"
           id="nested"
           transform="translate(1,1)" />
      </g>
    </g>
  </g>
</svg>
"##;

    #[test]
    fn inkscape_layers_transforms_and_arcs() {
        let v = read(INKSCAPE, Curves::Vertices).unwrap();
        // The hidden layer's path and the <defs> path are not drawn.
        let names: Vec<_> = v.iter().map(|p| p.name.as_deref()).collect();
        assert_eq!(names, [Some("midrib"), Some("arc"), Some("nested")]);
        assert_eq!(
            v[0].position,
            line_col(
                INKSCAPE,
                "<path\n       style=\"fill:none;stroke:#000000;stroke-width:0.264583\"\n       d=\"m 20"
            )
        );
        // Relative commands from (20, 10): h 10 -> (30, 10), v 5 -> (30, 15), l -5,5 -> (25, 20); the layer's
        // translate(-12.5, 30) moves each.
        let layer = |x: f64, y: f64| DVec2::new(x - 12.5, y + 30.0);
        assert_eq!(
            v[0].points,
            [
                layer(20.0, 10.0),
                layer(30.0, 10.0),
                layer(30.0, 15.0),
                layer(25.0, 20.0)
            ]
        );
        // The arc is one command, so two vertices however many cubics draw it: its ends, moved by its own
        // translate(0, -10), then the layer's.
        assert_eq!(v[1].points, [layer(50.0, 30.0), layer(70.0, 30.0)]);
        // (4, 2): own translate(1, 1) -> (5, 3); scale(0.5, 1) -> (2.5, 3); rotate(90) (x, y) -> (-y, x) ->
        // (-3, 2.5); matrix(2,0,0,2,10,0) -> (4, 5); the layer -> (-8.5, 35). (4, 6): (5, 7), (2.5, 7),
        // (-7, 2.5), (-4, 5), (-16.5, 35).
        assert!(
            close(&v[2].points, &[DVec2::new(-8.5, 35.0), DVec2::new(-16.5, 35.0)], 1e-12),
            "{:?}",
            v[2].points
        );

        // Flattened, the arc is drawn on its circle: a half circle of radius 10 about (60, 40) (the chord's
        // midpoint: the radius is exactly half the chord), sweep flag 1 going through angle 270 degrees, the top
        // (60, 30) in y-down coordinates; all of it moved by (0, -10) and the layer's (-12.5, 30).
        let f = read(INKSCAPE, Curves::Flatten(4)).unwrap();
        let arc = &f[1].points;
        let center = layer(60.0, 30.0);
        assert!(arc.len() > 2 * 4, "{arc:?}");
        // A quarter-turn cubic strays from its circle by 2.7e-4 of the radius at most.
        assert!(arc.iter().all(|p| (p.distance(center) - 10.0).abs() < 3e-3), "{arc:?}");
        assert!(arc.iter().all(|p| p.y <= center.y + 1e-9), "{arc:?}");
        let top = arc.iter().copied().min_by(|a, b| a.y.total_cmp(&b.y)).unwrap();
        assert!(top.distance(layer(60.0, 20.0)) < 1e-9, "{top}");
        assert!(arc[0].distance(layer(50.0, 30.0)) < 1e-12 && arc[arc.len() - 1].distance(layer(70.0, 30.0)) < 1e-9);
    }

    #[test]
    fn smooth_and_quadratic_segments_and_closing() {
        // S after C reflects (10, 10) about (10, 0): C1 = (10, -10); its midpoint is
        // ((10 + 3*10 + 3*20 + 20) / 8, (0 - 30 - 30 + 0) / 8) = (15, -7.5).
        let svg = |d: &str| format!("<svg xmlns=\"http://www.w3.org/2000/svg\"><path d=\"{d}\"/></svg>");
        let f = read(&svg("M 0 0 C 0 10 10 10 10 0 S 20 -10 20 0"), Curves::Flatten(2)).unwrap();
        assert!(
            f[0].points[3].distance(DVec2::new(15.0, -7.5)) < 1e-12,
            "{:?}",
            f[0].points
        );
        // T after Q reflects (5, 10) about (10, 0): (15, -10); the midpoint 0.25 P0 + 0.5 C + 0.25 P2 = (15, -5).
        let f = read(&svg("M 0 0 Q 5 10 10 0 T 20 0"), Curves::Flatten(2)).unwrap();
        assert!(
            f[0].points[3].distance(DVec2::new(15.0, -5.0)) < 1e-12,
            "{:?}",
            f[0].points
        );
        // `Z` adds no point, and neither does the implicit (or explicit) move back to the subpath's start after it;
        // a relative move after `Z` starts from there.
        let d = "M 1 1 L 2 1 L 2 2 Z L 3 3 Z M 1 1 L 4 4 Z m 1 0 l 0 1";
        let expected = [
            (1.0, 1.0),
            (2.0, 1.0),
            (2.0, 2.0),
            (3.0, 3.0),
            (4.0, 4.0),
            (2.0, 1.0),
            (2.0, 2.0),
        ];
        let expected: Vec<DVec2> = expected.iter().map(|&(x, y)| DVec2::new(x, y)).collect();
        assert_eq!(read(&svg(d), Curves::Vertices).unwrap()[0].points, expected);
        assert_eq!(read(&svg(d), Curves::Flatten(3)).unwrap()[0].points, expected);
    }

    #[test]
    fn nested_viewports_map_into_the_parent() {
        // A 100 x 50 viewport at (10, 20) showing a 10 x 10 viewBox: `meet` scales by min(10, 5) = 5 and centres
        // the 50-wide result: x offset 10 + (100 - 50) / 2 = 35, so (1, 1) -> (40, 25). `none` scales by (10, 5):
        // (1, 1) -> (20, 25). Percentages are of the root's viewBox (200 x 100): 50% x 50% -> 100 x 50 as before.
        let doc = |aspect: &str, w: &str| {
            format!(
                "<svg xmlns=\"http://www.w3.org/2000/svg\" viewBox=\"0 0 200 100\"><svg x=\"10\" y=\"20\" width=\"{w}\" \
                 height=\"50%\" viewBox=\"0 0 10 10\" {aspect}><path d=\"M 1 1\"/></svg></svg>"
            )
        };
        let at = |text: &str| read(text, Curves::Vertices).map(|v| v[0].points[0]);
        assert_eq!(at(&doc("", "100")).unwrap(), DVec2::new(40.0, 25.0));
        assert_eq!(
            at(&doc("preserveAspectRatio=\"none\"", "50%")).unwrap(),
            DVec2::new(20.0, 25.0)
        );
        // A zero-sized viewport draws nothing.
        assert!(at(&doc("", "0")).unwrap_err().message.contains("no drawn"));
        let e = at(&doc("", "3em")).unwrap_err();
        assert!(e.message.contains("<svg> above path 0: bad `width` \"3em\""), "{e}");
    }

    #[test]
    fn hidden_elements_are_skipped() {
        let doc = "<svg xmlns=\"http://www.w3.org/2000/svg\">\n<path id=\"a\" display=\"none\" d=\"M 0 0\"/>\n\
                   <g visibility=\"hidden\"><path id=\"b\" d=\"M 0 0\"/><path id=\"c\" style=\"visibility: visible\" \
                   d=\"M 0 0\"/></g>\n<clipPath><path id=\"d\" d=\"M 0 0\"/></clipPath>\n<path id=\"e\" \
                   style=\"stroke:red; display : none !important\" d=\"M 0 0\"/><path id=\"f\" d=\"M 0 0\"/></svg>";
        let names: Vec<_> = read(doc, Curves::Vertices)
            .unwrap()
            .into_iter()
            .map(|p| p.name.unwrap_or_default())
            .collect();
        assert_eq!(names, ["c", "f"]);
    }

    #[test]
    fn bad_transforms_and_path_data_are_located() {
        let text = INKSCAPE.replace("transform=\"matrix(2,0,0,2,10,0)\"", "transform=\"matrix(2,0,0,2,10\"");
        let e = read(&text, Curves::Vertices).unwrap_err();
        assert_eq!(e.position, Some(line_col(&text, "<g\n       id=\"g2\"")));
        assert!(
            e.to_string()
                .contains("<g> above path 2: bad `transform` \"matrix(2,0,0,2,10\""),
            "{e}"
        );
        let text = INKSCAPE.replace(
            "transform=\"translate(0,-10)\"",
            "transform=\"translate(0,-10) spin(3)\"",
        );
        let e = read(&text, Curves::Flatten(2)).unwrap_err();
        assert_eq!(
            e.position,
            Some(line_col(
                &text,
                "<path\n       style=\"fill:none;stroke:#000000;stroke-width:0.264583\"\n       d=\"M 50"
            ))
        );
        assert!(e.message.starts_with("path 1: bad `transform`"), "{e}");
        let text = INKSCAPE.replace("A 10,10 0 0 1 70,40", "A 10,10 0 2 1 70,40");
        let e = read(&text, Curves::Vertices).unwrap_err();
        assert!(e.message.starts_with("path 1: bad path data"), "{e}");
        let e = read(
            "<svg><path d=\"M 0 0 L 1e308 0\" transform=\"scale(10)\"/></svg>",
            Curves::Vertices,
        )
        .unwrap_err();
        assert!(e.message.contains("not finite"), "{e}");
        // An arc over absurd end points would be split into billions of cubics: refused instead.
        let e = read(
            "<svg><path d=\"M 0 0 A 1 1 0 1 1 1e300 0\"/></svg>",
            Curves::Flatten(16),
        )
        .unwrap_err();
        assert!(e.message.contains("too far to draw"), "{e}");
    }

    proptest::proptest! {
        /// No input panics: any path data and transform text gives points or an error.
        #[test]
        fn no_input_panics(d in "[MmLlHhVvCcSsQqTtAaZz0-9.eE+, -]{0,40}", t in "[a-zA-Z(),. 0-9eE+-]{0,30}",
                           n in 1usize..4) {
            let text = format!("<svg><g transform=\"{t}\"><path d=\"{d}\"/></g></svg>");
            let dir = tempfile::tempdir().unwrap();
            let file = dir.path().join("t.svg");
            std::fs::write(&file, text).unwrap();
            let _ = read_paths(&file, Curves::Vertices);
            let _ = read_paths(&file, Curves::Flatten(n));
        }
    }
}
