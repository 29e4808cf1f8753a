//! Example clips: the falling-leaf animations leafsong learns motion from. The library in `assets/examples/` is
//! made by the physics generator ([`generator`]); artists' clips come in through [`import`].

pub mod classify;
pub mod clip;
pub mod generator;
pub mod import;
pub mod physics;
pub mod sketch;

pub use clip::{ClipError, DetailKind, ExampleClip, Parts};
pub use sketch::{Sketch, SketchClip};

/// The library clips in `assets/examples/`, embedded so every name works from any folder.
const LIBRARY: [(&str, &str); 10] = [
    (
        "flutter_gentle",
        include_str!("../../assets/examples/flutter_gentle.ron"),
    ),
    ("flutter_swoop", include_str!("../../assets/examples/flutter_swoop.ron")),
    ("tumble_steady", include_str!("../../assets/examples/tumble_steady.ron")),
    (
        "tumble_cartoon",
        include_str!("../../assets/examples/tumble_cartoon.ron"),
    ),
    ("spiral_slow", include_str!("../../assets/examples/spiral_slow.ron")),
    ("spiral_tight", include_str!("../../assets/examples/spiral_tight.ron")),
    ("chaotic_gusty", include_str!("../../assets/examples/chaotic_gusty.ron")),
    ("chaotic_wild", include_str!("../../assets/examples/chaotic_wild.ron")),
    ("none_drift", include_str!("../../assets/examples/none_drift.ron")),
    ("none_float", include_str!("../../assets/examples/none_float.ron")),
];

/// Names of the library clips (physics-made, in `assets/examples/`).
pub const LIBRARY_NAMES: [&str; 10] = [
    "flutter_gentle",
    "flutter_swoop",
    "tumble_steady",
    "tumble_cartoon",
    "spiral_slow",
    "spiral_tight",
    "chaotic_gusty",
    "chaotic_wild",
    "none_drift",
    "none_float",
];

/// Names of the kinematic sketch clips (test fixtures with a known trend).
pub const SKETCH_NAMES: [&str; 5] = [
    "none_sketch",
    "flutter_sketch",
    "tumble_sketch",
    "spiral_sketch",
    "chaotic_sketch",
];

/// A built-in clip by name: a library clip, or a kinematic sketch (`flutter_sketch`, ...) made on the fly. Both are
/// the same bits every time.
pub fn builtin(name: &str) -> Option<ExampleClip> {
    if let Some((_, text)) = LIBRARY.iter().find(|(n, _)| *n == name) {
        // The embedded files are checked by a test; a failure here is a build defect, not bad input.
        return Some(
            crate::files::parse_ron(text, std::path::Path::new(name)).unwrap_or_else(|e| panic!("embedded clip {e}")),
        );
    }
    DetailKind::ALL
        .into_iter()
        .map(Sketch::of_kind)
        .find(|s| s.name == name)
        .map(|s| s.build().clip)
}

/// The clip a scene or the command line names: a built-in, or a clip file relative to `base`, by the one rule of
/// [`crate::files::named`].
pub fn load_named(name: &str, base: &std::path::Path) -> Result<ExampleClip, crate::files::FileError> {
    let names: Vec<&str> = builtin_names().collect();
    let builtins = crate::files::Builtins {
        what: "clip",
        names: &names,
        get: builtin,
    };
    crate::files::load_named(name, base, &builtins, ExampleClip::load)
}

/// Every built-in name: library clips first, then sketches.
pub fn builtin_names() -> impl Iterator<Item = &'static str> {
    LIBRARY_NAMES.into_iter().chain(SKETCH_NAMES)
}
