//! The trend curve D the user draws: a polyline or a cubic Bezier, in scene units, y up (gravity toward -y).

use std::path::Path;

use glam::DVec2;
use serde::{Deserialize, Serialize};

use crate::files::{self, FileError};
use crate::path::ArcPath;

/// How the control points of a [`TrendCurve`] are read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum CurveKind {
    /// Straight segments through the points.
    Polyline,
    /// A chain of cubic Bezier segments: 3k+1 control points, every third one on the curve.
    Bezier,
}

/// A drawn trend curve, as written in RON: `(kind: Polyline, points: [(x, y), ...])`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrendCurve {
    /// Polyline or Bezier.
    pub kind: CurveKind,
    /// Control points in scene units, y up.
    pub points: Vec<DVec2>,
}

/// Why a trend curve cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CurveError {
    /// Fewer points than the kind needs.
    #[error("field `points`: a {kind:?} needs at least {need} points, got {got}")]
    TooFewPoints {
        /// The curve kind.
        kind: CurveKind,
        /// Points needed.
        need: usize,
        /// Points given.
        got: usize,
    },
    /// A Bezier chain whose point count is not 3k+1.
    #[error("field `points`: a cubic Bezier chain needs 3k+1 control points, got {0}")]
    BezierCount(usize),
    /// A coordinate that is NaN or infinite.
    #[error("field `points[{0}]`: coordinates must be finite numbers")]
    NonFinite(usize),
    /// All points coincide.
    #[error("field `points`: the curve has zero length")]
    ZeroLength,
}

/// Bezier segments are flattened into this many chords before arc-length resampling; at the sizes a trend is drawn
/// (tens of leaf lengths) the chord error is far below a pixel.
const BEZIER_CHORDS: usize = 64;

impl TrendCurve {
    /// A polyline through `points`.
    pub fn polyline(points: Vec<DVec2>) -> Self {
        Self {
            kind: CurveKind::Polyline,
            points,
        }
    }

    /// Checks the point count and values.
    pub fn validate(&self) -> Result<(), CurveError> {
        let need = match self.kind {
            CurveKind::Polyline => 2,
            CurveKind::Bezier => 4,
        };
        if self.points.len() < need {
            return Err(CurveError::TooFewPoints {
                kind: self.kind,
                need,
                got: self.points.len(),
            });
        }
        if self.kind == CurveKind::Bezier && !(self.points.len() - 1).is_multiple_of(3) {
            return Err(CurveError::BezierCount(self.points.len()));
        }
        if let Some(i) = self.points.iter().position(|p| !p.is_finite()) {
            return Err(CurveError::NonFinite(i));
        }
        if self.to_path_unchecked().length() <= 1e-9 {
            return Err(CurveError::ZeroLength);
        }
        Ok(())
    }

    /// The curve as an arc-length path (validated).
    pub fn to_path(&self) -> Result<ArcPath, CurveError> {
        self.validate()?;
        Ok(self.to_path_unchecked())
    }

    fn to_path_unchecked(&self) -> ArcPath {
        match self.kind {
            CurveKind::Polyline => ArcPath::new(&self.points),
            CurveKind::Bezier => {
                let mut pts = vec![self.points[0]];
                for seg in self.points.windows(4).step_by(3) {
                    for k in 1..=BEZIER_CHORDS {
                        pts.push(cubic_bezier(seg, k as f64 / BEZIER_CHORDS as f64));
                    }
                }
                ArcPath::new(&pts)
            }
        }
    }

    /// Every point moved by `offset`.
    pub fn translated(&self, offset: DVec2) -> Self {
        Self {
            kind: self.kind,
            points: self.points.iter().map(|p| *p + offset).collect(),
        }
    }

    /// Reads and validates a trend file: RON, or an SVG whose path (the one named `trend`, else the first) is the
    /// curve, flattened and turned y-up, in the SVG's units.
    pub fn load(path: &Path) -> Result<Self, FileError> {
        if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("svg")) {
            let paths = crate::svg::read_paths(path, crate::svg::Curves::Flatten(16))?;
            let chosen = paths
                .iter()
                .find(|p| p.name.as_deref() == Some("trend"))
                .unwrap_or(&paths[0]);
            let curve = Self {
                kind: CurveKind::Polyline,
                points: crate::svg::y_up(&chosen.points),
            };
            files::checked(curve, path)
        } else {
            files::read_validated(path)
        }
    }
}

/// Names of the built-in trend curves in `assets/trends/`.
pub const BUILTIN_NAMES: [&str; 3] = ["straight", "curved", "s_curve"];

/// The trend a scene or the command line names: a built-in, or a trend file (RON or SVG) relative to `base`, by
/// the one rule of [`crate::files::named`].
pub fn load_named(name: &str, base: &Path) -> Result<TrendCurve, FileError> {
    let builtins = crate::files::Builtins {
        what: "trend",
        names: &BUILTIN_NAMES,
        get: builtin,
    };
    crate::files::load_named(name, base, &builtins, TrendCurve::load)
}

/// A built-in trend curve by name (`straight`, `curved`, `s_curve`), embedded from `assets/trends/`.
pub fn builtin(name: &str) -> Option<TrendCurve> {
    let text = match name {
        "straight" => include_str!("../../assets/trends/straight.ron"),
        "curved" => include_str!("../../assets/trends/curved.ron"),
        "s_curve" => include_str!("../../assets/trends/s_curve.ron"),
        _ => return None,
    };
    // The embedded files are checked by a test; a failure here is a build defect, not bad input.
    Some(files::parse_ron(text, Path::new(name)).unwrap_or_else(|e| panic!("embedded trend {e}")))
}

/// A point on one cubic Bezier segment (Bernstein form).
fn cubic_bezier(p: &[DVec2], u: f64) -> DVec2 {
    let v = 1.0 - u;
    p[0] * (v * v * v) + p[1] * (3.0 * v * v * u) + p[2] * (3.0 * v * u * u) + p[3] * (u * u * u)
}

impl files::Validated for TrendCurve {
    type Invalid = CurveError;
    fn validate(&self) -> Result<(), CurveError> {
        TrendCurve::validate(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ron_round_trip_and_bezier_ends() {
        let text = "(kind: Bezier, points: [(0.0, 0.0), (1.0, -1.0), (2.0, -2.0), (3.0, -3.0)])";
        let c: TrendCurve = files::parse_ron(text, Path::new("t.ron")).unwrap();
        let path = c.to_path().unwrap();
        // Collinear, evenly spaced controls: the Bezier is the straight segment.
        assert!((path.length() - 18f64.sqrt()).abs() < 1e-9);
        assert!(path.at(path.length()).distance(DVec2::new(3.0, -3.0)) < 1e-12);
        let back: TrendCurve = files::parse_ron(&files::to_ron(&c), Path::new("t.ron")).unwrap();
        assert_eq!(back, c);
    }

    #[test]
    fn builtin_trends_are_valid() {
        for name in BUILTIN_NAMES {
            builtin(name).unwrap().validate().unwrap();
        }
    }

    #[test]
    fn bad_curves_are_rejected() {
        let c = TrendCurve {
            kind: CurveKind::Bezier,
            points: vec![DVec2::ZERO; 5],
        };
        assert_eq!(c.validate(), Err(CurveError::BezierCount(5)));
        let c = TrendCurve::polyline(vec![DVec2::ZERO, DVec2::new(f64::NAN, 0.0)]);
        assert_eq!(c.validate(), Err(CurveError::NonFinite(1)));
        let c = TrendCurve::polyline(vec![DVec2::ZERO, DVec2::ZERO]);
        assert_eq!(c.validate(), Err(CurveError::ZeroLength));
        let err = files::parse_ron::<TrendCurve>("(kind: Spline, points: [])", Path::new("t.ron")).unwrap_err();
        assert!(err.to_string().starts_with("t.ron:1:"), "{err}");
    }
}
