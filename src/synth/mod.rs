//! Trajectory synthesis (paper section III): match example units to the drawn trend D and chain them into T.

pub mod eval;
pub mod library;
pub mod matching;
pub mod metrics;
pub mod plan;

pub use library::{Candidate, Placement, UnitLibrary};
pub use matching::{Edits, MatchMode, SynthOptions, TrendTrack};
pub use metrics::{DetailStats, MacroMovement, Metrics, plan_features};
pub use plan::{Plan, PlannedUnit, UnitSpan};

use crate::example::ClipError;

/// Why synthesis failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SynthError {
    /// The example clip is invalid.
    #[error("invalid example clip: {0}")]
    Clip(ClipError),
    /// The example has no complete unit with a trend to match.
    #[error("example `{0}` has no complete trajectory unit (it needs at least two turning points)")]
    NoUnits(String),
    /// A pin names a unit the example does not have.
    #[error("pin at step {step}: example unit {unit} is not a complete unit of this example")]
    BadPin {
        /// Step of the pin.
        step: usize,
        /// Unit it names.
        unit: usize,
    },
    /// An exclusion names a unit the example does not have.
    #[error("exclude: example unit {0} is not a complete unit of this example")]
    BadExclusion(usize),
    /// Every unit is excluded.
    #[error("every example unit is excluded; nothing is left to match")]
    AllExcluded,
    /// The trend is too long for the example: it would take more units than a plan may hold.
    #[error("the trend needs more than {0} of the example's units; draw a shorter trend or scale the leaves up")]
    TrendTooLong(usize),
}
