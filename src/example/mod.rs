//! Example clips: the falling-leaf animations leafsong learns motion from.

pub mod clip;
pub mod sketch;

pub use clip::{ClipError, DetailKind, ExampleClip, Parts};
pub use sketch::{Sketch, SketchClip};

/// Names of the built-in clips [`builtin`] knows.
pub const BUILTIN_NAMES: [&str; 5] = [
    "none_sketch",
    "flutter_sketch",
    "tumble_sketch",
    "spiral_sketch",
    "chaotic_sketch",
];

/// A built-in clip by name: the kinematic sketch of each detail kind (`flutter_sketch`, ...), made on the fly and
/// bit-for-bit the same every time.
pub fn builtin(name: &str) -> Option<ExampleClip> {
    DetailKind::ALL
        .into_iter()
        .map(Sketch::of_kind)
        .find(|s| s.name == name)
        .map(|s| s.build().clip)
}
