//! The example trajectory T' of paper section III: its trend D', its detail T' - D', and its units T'_j.
//! Also the user's trend curves D and the arc-length paths everything is measured along.

pub mod curve;
pub mod units;

use glam::DVec2;
use serde::{Deserialize, Serialize};

use crate::example::{DetailKind, ExampleClip};
pub use crate::path::{ArcPath, UniformPath};
pub use crate::trend::TrendOperator;
pub use curve::{CurveError, CurveKind, TrendCurve};
pub use units::{CutRule, Unit};

/// When a clip does not oscillate, its trend is taken over this window and its units are cut this long (seconds).
const FALLBACK_PERIOD_S: f64 = 1.0;

/// The analysed trajectory of an example clip.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExampleTrajectory {
    /// Frames per second of the example.
    pub fps: f64,
    /// Leaf length of the example (scene units).
    pub leaf_length: f64,
    /// T': the origin O(t) of each frame.
    pub origins: Vec<DVec2>,
    /// D': the trend at each frame.
    pub trend: Vec<DVec2>,
    /// Dominant period of the detail, frames.
    pub period_frames: f64,
    /// The trend operator used (the same one must re-extract the trend of anything compared with this).
    pub operator: TrendOperator,
    /// How the units were cut.
    pub cut_rule: CutRule,
    /// Whether the units were cut at turning points of a swing (rather than at fixed lengths or half-turns).
    #[serde(default)]
    pub swings: bool,
    /// The units, covering every frame once.
    pub units: Vec<Unit>,
}

impl ExampleTrajectory {
    /// Extracts trend, detail and units of a (validated) clip.
    pub fn analyze(clip: &ExampleClip, operator: TrendOperator) -> Self {
        let origins = clip.origins();
        let leaf_length = clip.leaf_length();
        let period_frames = crate::trend::dominant_period(&origins).unwrap_or(FALLBACK_PERIOD_S * clip.fps);
        let trend = operator.extract(&origins, period_frames);
        let detail: Vec<DVec2> = origins.iter().zip(&trend).map(|(o, d)| *o - *d).collect();
        // A tumble is cut where its path turns across its trend: a tumbling plate's lift changes with its angle,
        // so its path swings twice a half-turn, and those turns are what the eye sees (and what music lands on).
        // Half-turns remain where the path shows no turn at all.
        let (cut_rule, turns) = if clip.kind == DetailKind::Tumble {
            let across: Vec<DVec2> = (0..origins.len())
                .map(|f| {
                    let t = crate::path::frame_tangent(&trend, f);
                    DVec2::new(detail[f].dot(t.perp()), 0.0)
                })
                .collect();
            match units::lateral_turning_points(&across, leaf_length) {
                turns if turns.len() >= 3 => (CutRule::LateralTurns, turns),
                _ => (CutRule::HalfTurns, units::half_turn_points(&clip.midrib_angles())),
            }
        } else {
            (
                CutRule::LateralTurns,
                units::lateral_turning_points(&detail, leaf_length),
            )
        };
        let swings = cut_rule == CutRule::LateralTurns && !turns.is_empty();
        let fallback = (0.5 * period_frames).round().max(2.0) as usize;
        let mut units = units::cut(&turns, origins.len(), fallback);
        if let Some(accents) = &clip.accents {
            units::override_accents(&mut units, accents, origins.len());
        }
        Self {
            fps: clip.fps,
            leaf_length,
            origins,
            trend,
            period_frames,
            operator,
            cut_rule,
            swings,
            units,
        }
    }

    /// T' - D' at frame `f`.
    pub fn detail(&self, f: usize) -> DVec2 {
        self.origins[f] - self.trend[f]
    }

    /// Number of frames.
    pub fn frame_count(&self) -> usize {
        self.origins.len()
    }
}
