//! Leaf drawings: the new leaf KL* a user draws (paper section IV.C), in topology order (stalk, midrib, margin),
//! optionally followed by vein points. The built-in species live in `assets/leaves/*.ron`.

use std::path::Path;

use glam::DVec2;
use serde::{Deserialize, Serialize};

use crate::example::Parts;
use crate::files::{self, FileError};
use crate::trajectory::ArcPath;

/// A flat drawing of a leaf.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LeafDrawing {
    /// Species or drawing name.
    pub name: String,
    /// Where stalk, midrib and margin sit in `points` (points after the margin are veins).
    pub parts: Parts,
    /// The drawing, any placement and size, y up.
    pub points: Vec<DVec2>,
    /// Vein polylines, as half-open index ranges into `points` (after the margin).
    #[serde(default)]
    pub veins: Vec<(usize, usize)>,
    /// Base colour, sRGB.
    #[serde(default = "default_color")]
    pub color: (u8, u8, u8),
}

fn default_color() -> (u8, u8, u8) {
    (196, 120, 40)
}

/// Why a drawing cannot be used; each message names its field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DrawingError {
    /// Parts that do not tile the first points in order.
    #[error(
        "field `parts`: stalk, midrib and margin must be consecutive ranges from 0 within the points; midrib needs 2+ points, margin 2+"
    )]
    BadParts,
    /// A non-finite coordinate.
    #[error("field `points[{0}]`: not a finite number")]
    NonFinite(usize),
    /// A vein range outside the points.
    #[error("field `veins[{0}]`: range is outside the points or shorter than 2")]
    BadVein(usize),
    /// A midrib with no length.
    #[error("field `points`: the midrib has zero length")]
    ZeroMidrib,
}

/// The closed outline of a point list in topology order: base, one margin side, tip, the other side.
pub fn outline(parts: &Parts, points: &[DVec2]) -> Vec<DVec2> {
    outline_indices(parts).into_iter().map(|i| points[i]).collect()
}

/// The indices into a point list of its closed outline ([`outline`]): the midrib's first point, the first half of
/// the margin, the midrib's last point, the rest of the margin. A GPU mesh built once per drawing uses them.
pub fn outline_indices(parts: &Parts) -> Vec<usize> {
    let margin = parts.margin.0..parts.margin.1;
    let half = margin.len() / 2;
    let mut o = vec![parts.midrib.0];
    o.extend(margin.clone().take(half));
    o.push(parts.midrib.1 - 1);
    o.extend(margin.skip(half));
    o
}

/// Names of the built-in drawings.
pub const BUILTIN_NAMES: [&str; 6] = ["maple", "oak", "ginkgo", "birch", "willow", "elm"];

impl LeafDrawing {
    /// Checks the structure.
    pub fn validate(&self) -> Result<(), DrawingError> {
        let p = self.parts;
        let ok = p.tiles(2) && p.margin.1 <= self.points.len();
        if !ok {
            return Err(DrawingError::BadParts);
        }
        if let Some(i) = self.points.iter().position(|q| !q.is_finite()) {
            return Err(DrawingError::NonFinite(i));
        }
        if let Some(i) = self
            .veins
            .iter()
            .position(|v| v.0 < p.margin.1 || v.1 > self.points.len() || v.0.checked_add(2).is_none_or(|end| v.1 < end))
        {
            return Err(DrawingError::BadVein(i));
        }
        if ArcPath::new(&self.points[p.midrib.0..p.midrib.1]).length() <= 1e-12 {
            return Err(DrawingError::ZeroMidrib);
        }
        Ok(())
    }

    /// The closed outline of a point list laid out like this drawing: base, one margin side, tip, the other side.
    pub fn outline_of(&self, points: &[DVec2]) -> Vec<DVec2> {
        outline(&self.parts, points)
    }

    /// A clip's rest leaf as a drawing (no veins): the layout for drawing its frames.
    pub fn of_clip(clip: &crate::example::ExampleClip) -> Self {
        Self {
            name: clip.name.clone(),
            parts: clip.parts,
            points: clip.rest.clone(),
            veins: vec![],
            color: default_color(),
        }
    }

    /// Reads and validates a drawing file: RON, or an SVG with paths named (by `id` or Inkscape label) `stalk`
    /// (optional), `midrib` (from the base to the tip), `margin` (base to tip on one side, back on the other) and
    /// any number of `vein...`, turned y-up.
    pub fn load(path: &Path) -> Result<Self, FileError> {
        let text = std::fs::read_to_string(path).map_err(|e| FileError::new(path, format!("cannot read: {e}")))?;
        Self::parse(&text, path)
    }

    /// [`load`](Self::load) of a file already read: SVG by its extension, RON otherwise (`path` names it in errors).
    pub fn parse(text: &str, path: &Path) -> Result<Self, FileError> {
        if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("svg")) {
            files::checked(Self::from_svg(text, path)?, path)
        } else {
            files::parse_validated(text, path)
        }
    }

    fn from_svg(text: &str, path: &Path) -> Result<Self, FileError> {
        let paths = crate::svg::parse_paths(text, path, crate::svg::Curves::Vertices)?;
        let named = |name: &str| {
            paths
                .iter()
                .find(|p| p.name.as_deref() == Some(name))
                .map(|p| p.points.as_slice())
        };
        let need = |name: &str| {
            named(name).ok_or_else(|| FileError::new(path, format!("no path named `{name}` (by id or label)")))
        };
        let stalk = named("stalk").unwrap_or(&[]);
        let (midrib, margin) = (need("midrib")?, need("margin")?);
        let mut points: Vec<DVec2> = [stalk, midrib, margin].concat();
        let s = stalk.len();
        let parts = Parts {
            stalk: (0, s),
            midrib: (s, s + midrib.len()),
            margin: (s + midrib.len(), points.len()),
        };
        let mut veins = Vec::new();
        for p in paths
            .iter()
            .filter(|p| p.name.as_deref().is_some_and(|n| n.starts_with("vein")))
        {
            veins.push((points.len(), points.len() + p.points.len()));
            points.extend(&p.points);
        }
        // An SVG's units (pixels, millimetres) say nothing of the leaf's size: it is scaled so its midrib is one unit
        // long, a library leaf's length. (A RON drawing's coordinates are kept: they are in the example's units.)
        let len = ArcPath::new(&points[parts.midrib.0..parts.midrib.1]).length();
        if len > 1e-12 {
            points.iter_mut().for_each(|p| *p /= len);
        }
        Ok(Self {
            name: path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default(),
            parts,
            points: crate::svg::y_up(&points),
            veins,
            color: default_color(),
        })
    }

    /// Writes the drawing as RON, atomically.
    pub fn save(&self, path: &Path) -> std::io::Result<()> {
        files::write_atomic(path, files::to_ron(self).as_bytes())
    }
}

/// The leaf drawing a scene or the command line names: a built-in, or a drawing file (RON or SVG) relative to
/// `base`, by the one rule of [`crate::files::named`].
pub fn load_named(name: &str, base: &Path) -> Result<LeafDrawing, FileError> {
    let builtins = crate::files::Builtins {
        what: "leaf",
        names: &BUILTIN_NAMES,
        get: builtin,
    };
    crate::files::load_named(name, base, &builtins, LeafDrawing::load)
}

/// A built-in drawing by name, embedded from `assets/leaves/`.
pub fn builtin(name: &str) -> Option<LeafDrawing> {
    let text = match name {
        "maple" => include_str!("../assets/leaves/maple.ron"),
        "oak" => include_str!("../assets/leaves/oak.ron"),
        "ginkgo" => include_str!("../assets/leaves/ginkgo.ron"),
        "birch" => include_str!("../assets/leaves/birch.ron"),
        "willow" => include_str!("../assets/leaves/willow.ron"),
        "elm" => include_str!("../assets/leaves/elm.ron"),
        _ => return None,
    };
    // The embedded files are checked by a test; a failure here is a build defect, not bad input.
    Some(files::parse_ron(text, Path::new(name)).unwrap_or_else(|e| panic!("embedded leaf {e}")))
}

impl files::Validated for LeafDrawing {
    type Invalid = DrawingError;
    fn validate(&self) -> Result<(), DrawingError> {
        LeafDrawing::validate(self)
    }
}
