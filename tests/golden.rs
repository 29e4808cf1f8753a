//! A golden frame: a small scene rendered and compared pixel by pixel with `tests/golden/small_scene.png` (look at
//! it), plus a transparent render for compositing. `LEAFSONG_BLESS=1 cargo test --test golden` rewrites the PNG after
//! an intended change to the look.

use std::path::Path;

use leafsong::render::{self, FrameSettings};
use leafsong::scene::{Scene, SceneLeaves};

const SCENE: &str = r#"(
    canvas: (size: (320, 180), center: (0.0, -2.0), view_height: 6.0),
    duration: 4.0,
    seed: 2,
    groups: [
        (example: "flutter_gentle", leaf: "maple", spawn: AtStart, count: 2, spread: (3.0, 0.5),
         trend: (kind: Polyline, points: [(0.0, 1.0), (0.5, -8.0)]), scale: (1.0, 1.2)),
        (example: "tumble_steady", leaf: "ginkgo", spawn: AtStart, count: 1,
         trend: (kind: Polyline, points: [(-4.0, 0.0), (6.0, -6.0)]), scale: (0.8, 0.8)),
    ],
)"#;

fn leaves() -> (Scene, SceneLeaves) {
    let scene = Scene::parse(SCENE, Path::new("golden.ron")).unwrap();
    let leaves = SceneLeaves::build(&scene, Path::new(".")).unwrap();
    (scene, leaves)
}

#[test]
fn golden_frame_matches_pixel_for_pixel() {
    let (scene, leaves) = leaves();
    let settings = FrameSettings {
        size: (320, 180),
        fps: 30.0,
        transparent: false,
    };
    let frame = render::frame(&leaves, &scene.canvas, &settings, 45);
    let golden = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/small_scene.png");
    if std::env::var_os("LEAFSONG_BLESS").is_some() {
        leafsong::plot::save_png(&frame, &golden).unwrap();
    }
    let expected = tiny_skia::Pixmap::load_png(&golden).expect("tests/golden/small_scene.png");
    assert_eq!((expected.width(), expected.height()), (320, 180));
    let differing = frame
        .data()
        .chunks(4)
        .zip(expected.data().chunks(4))
        .filter(|(a, b)| a != b)
        .count();
    assert_eq!(differing, 0, "{differing} pixels differ from the golden frame");
    // The frame has leaves on its background: three leaves' worth of pixels differ from the gradient's corner.
    let corner = frame.pixel(0, 0).unwrap();
    let inked = frame
        .pixels()
        .iter()
        .filter(|p| p.red().abs_diff(corner.red()) > 40)
        .count();
    assert!(inked > 300, "{inked} leaf pixels");
}

#[test]
fn a_transparent_render_has_alpha_only_where_leaves_are() {
    let (scene, leaves) = leaves();
    let settings = FrameSettings {
        size: (320, 180),
        fps: 30.0,
        transparent: true,
    };
    let frame = render::frame(&leaves, &scene.canvas, &settings, 20);
    let opaque = frame.pixels().iter().filter(|p| p.alpha() == 255).count();
    let clear = frame.pixels().iter().filter(|p| p.alpha() == 0).count();
    assert!(
        opaque > 300 && clear > 320 * 180 * 3 / 4,
        "opaque {opaque}, clear {clear}"
    );
    // Same leaves as the opaque render: wherever a leaf is fully opaque the two frames agree.
    let solid = render::frame(
        &leaves,
        &scene.canvas,
        &FrameSettings {
            transparent: false,
            ..settings
        },
        20,
    );
    for (a, b) in frame.pixels().iter().zip(solid.pixels()) {
        if a.alpha() == 255 {
            assert_eq!(a, b);
        }
    }
}
