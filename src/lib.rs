//! # leafsong
//!
//! Example-based, music-driven falling-leaf animation, after Li, Sun, Zhang & Zhang, "Example-based Motion
//! Generation of Falling Leaf" (ICCDA 2010).
//!
//! An example clip ([`example::ExampleClip`]) is analysed into its trend D', detail and trajectory units
//! ([`trajectory::ExampleTrajectory`]); the units, as they are and mirrored, form a shared [`synth::UnitLibrary`]
//! that plans any number of leaves along drawn trend curves ([`trajectory::TrendCurve`]) into [`synth::Plan`]s,
//! which evaluate to the synthesized trajectory at any time.
//!
//! ```
//! use leafsong::prelude::*;
//!
//! let clip = leafsong::example::builtin("flutter_sketch").unwrap();
//! let lib = UnitLibrary::new(clip, TrendOperator::default()).unwrap();
//! let trend = TrendCurve::polyline(vec![DVec2::new(0.0, 0.0), DVec2::new(2.0, -12.0)]);
//! let track = TrendTrack::new(&trend.to_path().unwrap(), &lib);
//! let plan = lib.plan(&track, &SynthOptions::default(), &Edits::default()).unwrap();
//! let start = plan.origin_at(&lib, 0.0);
//! assert!(start.distance(DVec2::ZERO) < 2.0);
//! ```

#![warn(missing_docs)]

pub mod anim;
pub mod audio;
pub mod example;
pub mod files;
pub mod frame;
pub mod leaf;
pub mod path;
#[cfg(feature = "render")]
pub mod plot;
#[cfg(feature = "bevy")]
pub mod plugin;
pub mod posture;
#[cfg(feature = "render")]
pub mod render;
pub mod rhythm;
pub mod scene;
pub mod signal;
pub mod svg;
pub mod sync;
pub mod synth;
pub mod trajectory;
pub mod trend;

/// The types most programs need.
pub mod prelude {
    pub use crate::example::{DetailKind, ExampleClip};
    pub use crate::synth::{Edits, MatchMode, Metrics, Placement, Plan, SynthOptions, TrendTrack, UnitLibrary};
    pub use crate::trajectory::{ExampleTrajectory, TrendCurve, TrendOperator};
    pub use glam::DVec2;
}

/// The README's Rust snippets, compiled and run as doctests so they cannot go stale.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
