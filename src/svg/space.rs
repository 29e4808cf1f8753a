//! Coordinate systems (SVG 1.1 §7): an element's `transform`, the viewport a nested `<svg>` establishes, and the
//! root viewport's size that percentages inside it refer to.

use glam::{DAffine2, DVec2};
use roxmltree::Node;
use svgtypes::{Align, AspectRatio, Length, LengthUnit, Transform, ViewBox};

use super::SvgError;

/// The element's `transform` attribute as the map from its user space to its parent's, identity when absent.
/// SVG 1.1 §7.6: the list applies right to left, and `matrix(a b c d e f)` maps (x, y) to (ax + cy + e, bx + dy + f),
/// which are glam's columns (a, b), (c, d), (e, f).
pub(super) fn transform(node: Node) -> Result<DAffine2, SvgError> {
    let Some(value) = node.attribute("transform") else {
        return Ok(DAffine2::IDENTITY);
    };
    let t: Transform = value
        .parse()
        .map_err(|e: svgtypes::Error| SvgError::attribute("transform", value, e.to_string()))?;
    Ok(DAffine2::from_cols_array(&[t.a, t.b, t.c, t.d, t.e, t.f]))
}

/// The size of the root's viewport in the root's user units, for percentages in nested `<svg>` elements: its
/// `viewBox`'s size, else its `width` and `height` (user units are then pixels). `None` where it has neither in
/// absolute units; a malformed value is ignored here, since the root's viewport changes no returned coordinate.
pub(super) fn root_size(node: Node) -> Option<DVec2> {
    if let Some(vb) = node.attribute("viewBox").and_then(|v| v.parse::<ViewBox>().ok()) {
        return Some(DVec2::new(vb.w, vb.h));
    }
    let absolute = |name: &str| {
        let l: Length = node.attribute(name)?.parse().ok()?;
        user_units(l, None).ok()
    };
    Some(DVec2::new(absolute("width")?, absolute("height")?))
}

/// A nested `<svg>`: the map from its content's user space into its parent's (SVG 1.1 §7.7 viewBox, §7.8
/// preserveAspectRatio, §7.9 new viewport), and its viewport's size in its own user units (for percentages further
/// in, `None` where unknown). `Ok(None)` where a zero width or height disables its rendering (SVG 1.1 §5.1.2).
/// `parent` is the enclosing viewport's size in the parent's user units.
pub(super) fn viewport(node: Node, parent: Option<DVec2>) -> Result<Option<(DAffine2, Option<DVec2>)>, SvgError> {
    let length = |name: &'static str, axis: usize, default: &str| -> Result<f64, SvgError> {
        let value = node.attribute(name).unwrap_or(default);
        let l: Length = value
            .parse()
            .map_err(|e: svgtypes::Error| SvgError::attribute(name, value, e.to_string()))?;
        let v = user_units(l, parent.map(|p| p[axis])).map_err(|e| SvgError::attribute(name, value, e))?;
        if v < 0.0 && matches!(name, "width" | "height") {
            return Err(SvgError::attribute(name, value, "is negative".into()));
        }
        Ok(v)
    };
    let origin = DVec2::new(length("x", 0, "0")?, length("y", 1, "0")?);
    // Width and height only matter with a viewBox (or when zero); a percentage with no known enclosing size is an
    // error only then.
    let (w, h) = (length("width", 0, "100%"), length("height", 1, "100%"));
    if [&w, &h].into_iter().any(|l| matches!(l, Ok(v) if *v == 0.0)) {
        return Ok(None);
    }
    let Some(value) = node.attribute("viewBox") else {
        let size = w.ok().zip(h.ok()).map(DVec2::from);
        return Ok(Some((DAffine2::from_translation(origin), size)));
    };
    let vb: ViewBox = value
        .parse()
        .map_err(|e: svgtypes::ViewBoxError| SvgError::attribute("viewBox", value, e.to_string()))?;
    let size = DVec2::new(w?, h?);
    let aspect: AspectRatio = match node.attribute("preserveAspectRatio") {
        Some(v) => v
            .parse()
            .map_err(|e: svgtypes::Error| SvgError::attribute("preserveAspectRatio", v, e.to_string()))?,
        None => AspectRatio::default(),
    };
    Ok(Some((
        view_box_map(vb, origin, size, aspect),
        Some(DVec2::new(vb.w, vb.h)),
    )))
}

/// The map from a viewBox's coordinates to a viewport at `origin` of `size` (SVG 1.1 §7.8): scale each axis by
/// size / viewBox size (`none`), or both by the smaller (`meet`) or larger (`slice`) of the two, then align the
/// scaled viewBox's min, mid or max with the viewport's.
fn view_box_map(vb: ViewBox, origin: DVec2, size: DVec2, aspect: AspectRatio) -> DAffine2 {
    let (vb_origin, vb_size) = (DVec2::new(vb.x, vb.y), DVec2::new(vb.w, vb.h));
    let scale = size / vb_size;
    let (scale, align) = match aspect.align {
        Align::None => (scale, DVec2::ZERO),
        a => {
            let s = if aspect.slice {
                scale.max_element()
            } else {
                scale.min_element()
            };
            let (x, y) = match a {
                Align::XMinYMin => (0.0, 0.0),
                Align::XMidYMin => (0.5, 0.0),
                Align::XMaxYMin => (1.0, 0.0),
                Align::XMinYMid => (0.0, 0.5),
                Align::XMaxYMid => (1.0, 0.5),
                Align::XMinYMax => (0.0, 1.0),
                Align::XMidYMax => (0.5, 1.0),
                Align::XMaxYMax => (1.0, 1.0),
                Align::XMidYMid | Align::None => (0.5, 0.5),
            };
            (DVec2::splat(s), DVec2::new(x, y))
        }
    };
    let translation = origin - vb_origin * scale + (size - vb_size * scale) * align;
    DAffine2::from_cols(DVec2::new(scale.x, 0.0), DVec2::new(0.0, scale.y), translation)
}

/// A length in user units (SVG 1.1 §7.10: one user unit is one CSS pixel, 96 to the inch; a percentage is of
/// `reference`, the enclosing viewport's width or height).
fn user_units(l: Length, reference: Option<f64>) -> Result<f64, String> {
    let per_unit = match l.unit {
        LengthUnit::None | LengthUnit::Px => 1.0,
        LengthUnit::In => 96.0,
        LengthUnit::Cm => 96.0 / 2.54,
        LengthUnit::Mm => 96.0 / 25.4,
        LengthUnit::Pt => 96.0 / 72.0,
        LengthUnit::Pc => 16.0,
        LengthUnit::Percent => {
            return reference.map(|r| l.number / 100.0 * r).ok_or_else(|| {
                "a percentage needs the enclosing viewport's size (a viewBox, or width and height in absolute units)"
                    .into()
            });
        }
        LengthUnit::Em | LengthUnit::Ex => return Err("font-relative units (em, ex) are not supported".into()),
    };
    Ok(l.number * per_unit)
}
