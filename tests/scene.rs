//! Scenes: defaults, located parse errors, every problem named, deterministic leaves on any thread count.

use std::path::Path;
use std::process::Command;

use leafsong::scene::{Scene, SceneLeaves, Spawn};

fn leafsong(args: &[&str], dir: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_leafsong"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap()
}

#[test]
fn a_three_line_scene_works_with_defaults() {
    let text = "(\n    duration: 6.0,\n    groups: [(example: \"spiral_slow\", count: 3)],\n)";
    let scene = Scene::parse(text, Path::new("small.ron")).unwrap();
    assert_eq!(scene.fps, 30.0);
    assert_eq!(scene.groups[0].leaf, "maple");
    assert!(matches!(scene.groups[0].spawn, Spawn::Rate(r) if r == 1.0));
    assert!(scene.problems(Path::new(".")).is_empty());
    let leaves = SceneLeaves::build(&scene, Path::new(".")).unwrap();
    assert_eq!(leaves.leaves.len(), 3);
    // Spawned one a second, each moving once it has spawned.
    for (k, leaf) in leaves.leaves.iter().enumerate() {
        assert_eq!(leaf.animation.start, k as f64);
        let (a, b) = (leaf.animation.pose_at(k as f64), leaf.animation.pose_at(k as f64 + 1.0));
        assert!(a.origin.distance(b.origin) > 0.1);
    }
    // The empty scene is a valid scene too.
    let empty = Scene::parse("()", Path::new("empty.ron")).unwrap();
    assert!(empty.problems(Path::new(".")).is_empty());
}

#[test]
fn unknown_fields_and_wrong_types_name_line_and_column() {
    let err = Scene::parse("(\n  fps: 30.0,\n  colour: 3,\n)", Path::new("s.ron"))
        .unwrap_err()
        .to_string();
    assert!(err.starts_with("s.ron:3:"), "{err}");
    assert!(err.contains("colour"), "{err}");
    let err = Scene::parse("(\n  groups: [(\n    count: \"many\",\n  )],\n)", Path::new("s.ron"))
        .unwrap_err()
        .to_string();
    assert!(err.starts_with("s.ron:3:"), "{err}");
}

#[test]
fn check_names_every_problem_and_exits_2() {
    let dir = tempfile::tempdir().unwrap();
    let text = r#"(
        fps: -1.0,
        groups: [
            (example: "no_such_clip", scale: (2.0, 1.0)),
            (leaf: "fern", palette: [], spawn: Rate(0.0)),
        ],
        music: Some((path: "missing.ogg")),
    )"#;
    std::fs::write(dir.path().join("bad.ron"), text).unwrap();
    let out = leafsong(&["check", "bad.ron"], dir.path());
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    for field in [
        "`fps`",
        "`groups[0].example`",
        "`groups[0].scale`",
        "`groups[1].leaf`",
        "`groups[1].palette`",
        "`groups[1].spawn`",
        "`music.path`",
    ] {
        assert!(err.contains(field), "{field} not named in:\n{err}");
    }
    assert!(err.contains("7 problems"), "{err}");
    // The shipped scenes check clean.
    for entry in std::fs::read_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes")).unwrap() {
        let path = entry.unwrap().path();
        let out = leafsong(&["check", path.to_str().unwrap()], dir.path());
        assert!(
            out.status.success(),
            "{}: {}",
            path.display(),
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

#[test]
fn same_scene_same_leaves_on_any_thread_count() {
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let scene = Scene::load(&base.join("gusty_flurry.ron")).unwrap();
    let build = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| SceneLeaves::build(&scene, &base).unwrap())
    };
    let (one, two) = (build(1), build(2));
    assert_eq!(one.leaves.len(), two.leaves.len());
    assert!(one.leaves.len() > 50, "looping adds leaves: {}", one.leaves.len());
    for (a, b) in one.leaves.iter().zip(&two.leaves) {
        assert_eq!(a.color, b.color);
        for t in [0.0, 3.3, 7.7, 12.1] {
            let (p, q) = (a.animation.pose_at(t), b.animation.pose_at(t));
            assert!(
                p.points
                    .iter()
                    .zip(&q.points)
                    .all(|(x, y)| x.x.to_bits() == y.x.to_bits() && x.y.to_bits() == y.y.to_bits())
            );
        }
    }
}

#[test]
fn values_too_large_to_build_are_problems() {
    // Each of these parses; without bounds the build overflows an arc-length sample count or an allocation on it.
    let text = r#"(
        fps: 1e9,
        duration: 1e12,
        groups: [
            (trend: (kind: Polyline, points: [(0.0, 0.0), (0.0, -1e300)])),
            (scale: (1e-300, 1.0)),
            (spread: (1e300, 0.0), count: 18446744073709551615),
            (spawn: Rate(1e300)),
        ],
    )"#;
    let scene = Scene::parse(text, Path::new("big.ron")).unwrap();
    let fields: Vec<String> = scene.problems(Path::new(".")).into_iter().map(|p| p.field).collect();
    assert_eq!(
        fields,
        [
            "fps",
            "duration",
            "groups[0].trend",
            "groups[1].scale",
            "groups[2].spread",
            "groups[2].count",
            "groups[3].spawn"
        ]
    );
}
