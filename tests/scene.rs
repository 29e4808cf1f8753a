//! Scenes: defaults, located parse errors, every problem named, deterministic leaves on any thread count.

mod common;

use common::leafsong;

use std::path::Path;

use leafsong::scene::{Scene, SceneLeaves, Spawn};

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
    // A looping scene, and the music-driven one (its music decoded, analysed and synced on each build).
    for name in ["gusty_flurry.ron", "music_dance.ron"] {
        let scene = Scene::load(&base.join(name)).unwrap();
        let build = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| SceneLeaves::build(&scene, &base).unwrap())
        };
        let (one, two) = (build(1), build(2));
        assert_eq!(one.leaves.len(), two.leaves.len());
        assert!(one.leaves.len() > 50, "{name}: {} leaves", one.leaves.len());
        for (a, b) in one.leaves.iter().zip(&two.leaves) {
            assert_eq!(a.color, b.color);
            assert_eq!(a.animation.plan, b.animation.plan);
            for t in [0.0, 3.3, 7.7, 12.1, 20.5] {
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
}

/// Writes a synthesized song (known tempo) as a 16-bit WAV.
fn write_song(path: &Path, seconds: f64, bpm: f64) {
    let song = leafsong::audio::testsong::song(22_050, seconds, bpm, bpm);
    common::write_wav(path, &song.mono(), song.rate);
}

#[test]
fn a_music_scene_spawns_on_beats_and_markers_and_moves_on_the_beat() {
    let dir = tempfile::tempdir().unwrap();
    write_song(&dir.path().join("song.wav"), 24.0, 112.0);
    std::fs::write(
        dir.path().join("cues.txt"),
        "# label track\n3.0\t3.0\tburst\n9.5\t9.5\tburst\n5.0 gust\n",
    )
    .unwrap();
    let text = r#"(
        duration: 16.0,
        music: Some((path: "song.wav", offset: 1.0, markers: Some("cues.txt"), bar: Some((4, 0)))),
        groups: [
            (example: "flutter_swoop", trend: (kind: Polyline, points: [(0.0, 8.0), (0.0, -30.0)]),
             spawn: Beats(every: 8, first: 1), count: 1),
            (example: "tumble_steady", spawn: Markers("burst"), count: 2),
        ],
    )"#;
    let scene = Scene::parse(text, &dir.path().join("music.ron")).unwrap();
    assert!(
        scene.problems(dir.path()).is_empty(),
        "{:?}",
        scene.problems(dir.path())
    );
    let sync = leafsong::scene::load_music(&scene, dir.path()).unwrap().unwrap();
    let beats: Vec<f64> = sync
        .rhythm
        .beats
        .iter()
        .map(|b| b - 1.0)
        .filter(|b| (0.0..16.0).contains(b))
        .collect();
    let leaves = SceneLeaves::build(&scene, dir.path()).unwrap();
    let spawns = |g: usize| -> Vec<f64> {
        leaves
            .leaves
            .iter()
            .filter(|l| l.group == g)
            .map(|l| l.animation.start)
            .collect()
    };
    // Every 8th beat from the second one in the scene; two leaves at each `burst` marker (music time - offset).
    let expected: Vec<f64> = beats.iter().copied().skip(1).step_by(8).collect();
    assert_eq!(spawns(0), expected);
    assert_eq!(spawns(1), vec![2.0, 2.0, 8.5, 8.5]);
    // Each flutter leaf's accents, found in its motion, sit on the music's beats while the music plays.
    let mut report = leafsong::sync::SyncReport::new();
    for leaf in leaves.leaves.iter().filter(|l| l.group == 0) {
        let a = &leaf.animation;
        assert!(a.plan.warp.is_some(), "a synced leaf has a time warp");
        let found: Vec<f64> = leafsong::sync::output_accents(&a.library, &a.plan, 30.0)
            .iter()
            .map(|t| t + a.start + 1.0)
            .collect();
        let planned: Vec<f64> = leafsong::sync::detect::planned_accents(&a.library, &a.plan)
            .iter()
            .map(|t| t + a.start + 1.0)
            .collect();
        report.add(&found, &planned, &sync.rhythm.beats, 1.0 / 30.0 + 0.010, &a.plan);
    }
    assert!(report.accents >= 10 && report.share() >= 0.9, "{report:?}");

    // Bad music settings are named, with the field.
    let bad = text.replace("bar: Some((4, 0))", "bar: Some((0, 0)), tempo: Some((-3.0, 0.0))");
    let problems: Vec<String> = Scene::parse(&bad, &dir.path().join("bad.ron"))
        .unwrap()
        .problems(dir.path())
        .iter()
        .map(|p| p.to_string())
        .collect();
    assert!(problems.iter().any(|p| p.contains("music.bar")), "{problems:?}");
    assert!(problems.iter().any(|p| p.contains("music.tempo")), "{problems:?}");
    let no_music = text.replace(
        r#"music: Some((path: "song.wav", offset: 1.0, markers: Some("cues.txt"), bar: Some((4, 0)))),"#,
        "",
    );
    let problems = Scene::parse(&no_music, &dir.path().join("nm.ron"))
        .unwrap()
        .problems(dir.path());
    assert_eq!(problems.len(), 2, "{problems:?}");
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

#[test]
fn leaf_drawings_and_trends_read_from_svg() {
    let dir = tempfile::tempdir().unwrap();
    // A trend drawn y-down, as vector editors do: it falls 20 units while drifting right.
    std::fs::write(
        dir.path().join("fall.svg"),
        "<svg xmlns=\"http://www.w3.org/2000/svg\">\n  <path id=\"trend\" d=\"M 0 0 C 0 8 6 12 6 20\"/>\n</svg>\n",
    )
    .unwrap();
    // The maple drawing written out as SVG paths (y flipped), stalk, midrib, margin and veins.
    let maple = leafsong::leaf::builtin("maple").unwrap();
    let path = |id: &str, pts: &[glam::DVec2]| {
        let d: Vec<String> = pts
            .iter()
            .enumerate()
            .map(|(k, p)| format!("{} {} {}", if k == 0 { "M" } else { "L" }, p.x, -p.y))
            .collect();
        format!("  <path id=\"{id}\" d=\"{}\"/>\n", d.join(" "))
    };
    let p = &maple.points;
    let mut svg = String::from("<svg xmlns=\"http://www.w3.org/2000/svg\">\n");
    svg += &path("stalk", &p[maple.parts.stalk.0..maple.parts.stalk.1]);
    svg += &path("midrib", &p[maple.parts.midrib.0..maple.parts.midrib.1]);
    svg += &path("margin", &p[maple.parts.margin.0..maple.parts.margin.1]);
    for (k, v) in maple.veins.iter().enumerate() {
        svg += &path(&format!("vein{k}"), &p[v.0..v.1]);
    }
    svg += "</svg>\n";
    std::fs::write(dir.path().join("maple.svg"), svg).unwrap();
    let text = r#"(duration: 4.0, groups: [(example: "flutter_sketch", leaf: "maple.svg", trend_file: Some("fall.svg"),
                   count: 1, spawn: AtStart, scale: (1.0, 1.0))])"#;
    let scene = Scene::parse(text, &dir.path().join("svg.ron")).unwrap();
    assert!(
        scene.problems(dir.path()).is_empty(),
        "{:?}",
        scene.problems(dir.path())
    );
    let trend = scene.groups[0].trend_curve(dir.path()).unwrap();
    assert_eq!(trend.points.first(), Some(&glam::DVec2::new(0.0, 0.0)));
    assert_eq!(trend.points.last(), Some(&glam::DVec2::new(6.0, -20.0)));
    let leaves = SceneLeaves::build(&scene, dir.path()).unwrap();
    let d = &leaves.leaves[0].drawing;
    assert_eq!((d.parts, d.veins.len()), (maple.parts, maple.veins.len()));
    for (a, b) in d.points.iter().zip(&maple.points) {
        assert!(a.distance(*b) < 1e-9);
    }
    // A broken SVG is located in its own file.
    std::fs::write(dir.path().join("fall.svg"), "<svg>\n  <path d=\"M 0 0 L\"/>\n</svg>\n").unwrap();
    let problems = scene.problems(dir.path());
    assert!(
        problems
            .iter()
            .any(|p| p.field == "groups[0].trend_file" && p.to_string().contains("fall.svg:2:3")),
        "{problems:?}"
    );
}

/// An SVG as Inkscape 1.x saves an A4 millimetre page, `body` inside a layer translated by (-12.5, 30), and a hidden
/// draft layer before it holding a path named like the real ones (a hidden layer is not drawn, so not read).
fn inkscape_svg(body: &str, draft: &str) -> String {
    format!(
        r#"<?xml version="1.0" encoding="UTF-8" standalone="no"?>
<svg width="210mm" height="297mm" viewBox="0 0 210 297" version="1.1" id="svg1"
   xmlns:inkscape="http://www.inkscape.org/namespaces/inkscape"
   xmlns:sodipodi="http://sodipodi.sourceforge.net/DTD/sodipodi-0.dtd"
   xmlns="http://www.w3.org/2000/svg" xmlns:svg="http://www.w3.org/2000/svg">
  <sodipodi:namedview id="namedview1" inkscape:document-units="mm" />
  <defs id="defs1" />
  <g inkscape:groupmode="layer" id="layer2" inkscape:label="Draft" style="display:none">
    <path inkscape:label="{draft}" id="path99" d="M 0,0 L 100,100" />
  </g>
  <g inkscape:label="Layer 1" inkscape:groupmode="layer" id="layer1" transform="translate(-12.5,30)">
{body}  </g>
</svg>
"#
    )
}

#[test]
fn svg_layers_translated_by_inkscape_load_as_drawn() {
    let dir = tempfile::tempdir().unwrap();
    // The maple drawing as SVG twice: plainly, and as Inkscape keeps what is drawn in a translated layer (every
    // coordinate less the layer's translation), one vein also under its own scale(2) at half its coordinates.
    let maple = leafsong::leaf::builtin("maple").unwrap();
    let path = |name: &str, pts: &[glam::DVec2], shift: glam::DVec2, scale: f64, transform: &str| {
        let d: Vec<String> = pts
            .iter()
            .map(|p| (glam::DVec2::new(p.x, -p.y) + shift) / scale)
            .enumerate()
            .map(|(k, p)| format!("{} {},{}", if k == 0 { "M" } else { "L" }, p.x, p.y))
            .collect();
        format!(
            "    <path inkscape:label=\"{name}\" id=\"p{name}\" d=\"{}\"{transform} />\n",
            d.join(" ")
        )
    };
    let p = &maple.points;
    // Every part's path; `layered` shifts them by the layer's inverse and writes vein0 under scale(2).
    let parts = |layered: bool| {
        let shift = if layered {
            glam::DVec2::new(12.5, -30.0)
        } else {
            glam::DVec2::ZERO
        };
        let mut body = path("stalk", &p[maple.parts.stalk.0..maple.parts.stalk.1], shift, 1.0, "");
        body += &path("midrib", &p[maple.parts.midrib.0..maple.parts.midrib.1], shift, 1.0, "");
        body += &path("margin", &p[maple.parts.margin.0..maple.parts.margin.1], shift, 1.0, "");
        for (k, v) in maple.veins.iter().enumerate() {
            body += &if k == 0 && layered {
                path("vein0", &p[v.0..v.1], shift, 2.0, " transform=\"scale(2)\"")
            } else {
                path(&format!("vein{k}"), &p[v.0..v.1], shift, 1.0, "")
            };
        }
        body
    };
    std::fs::write(
        dir.path().join("plain.svg"),
        format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" xmlns:inkscape=\"http://www.inkscape.org/namespaces/inkscape\">\n{}</svg>\n",
            parts(false)
        ),
    )
    .unwrap();
    std::fs::write(dir.path().join("layered.svg"), inkscape_svg(&parts(true), "midrib")).unwrap();
    let a = leafsong::leaf::LeafDrawing::load(&dir.path().join("plain.svg")).unwrap();
    let b = leafsong::leaf::LeafDrawing::load(&dir.path().join("layered.svg")).unwrap();
    assert_eq!((a.parts, &a.veins), (b.parts, &b.veins));
    assert_eq!(a.points.len(), b.points.len());
    for (p, q) in a.points.iter().zip(&b.points) {
        assert!(p.distance(*q) < 1e-9, "{p} {q}");
    }
    for (p, q) in a.points.iter().zip(&maple.points) {
        assert!(p.distance(*q) < 1e-9, "{p} {q}");
    }

    // A trend drawn in the translated layer is the plain trend moved by the translation, y-up: (-12.5, -30).
    let trend = "M 0,0 C 0,8 6,12 6,20 a 5,5 0 0 0 10,0";
    std::fs::write(
        dir.path().join("plain_trend.svg"),
        format!("<svg xmlns=\"http://www.w3.org/2000/svg\"><path id=\"trend\" d=\"{trend}\"/></svg>"),
    )
    .unwrap();
    std::fs::write(
        dir.path().join("layered_trend.svg"),
        inkscape_svg(&format!("    <path id=\"trend\" d=\"{trend}\" />\n"), "trend"),
    )
    .unwrap();
    let a = leafsong::trajectory::TrendCurve::load(&dir.path().join("plain_trend.svg")).unwrap();
    let b = leafsong::trajectory::TrendCurve::load(&dir.path().join("layered_trend.svg")).unwrap();
    let moved = a.translated(glam::DVec2::new(-12.5, -30.0));
    assert_eq!(moved.points.len(), b.points.len());
    for (p, q) in moved.points.iter().zip(&b.points) {
        assert!(p.distance(*q) < 1e-9, "{p} {q}");
    }
    // The arc after the cubic bulges below its chord from (6, -20) to (16, -20) in y-up terms (sweep 0 from the
    // left end: counter-clockwise on screen, under the chord), to a depth of its radius 5.
    let lowest = a.points.iter().map(|p| p.y).fold(f64::INFINITY, f64::min);
    assert!((lowest + 25.0).abs() < 1e-9, "{lowest}");
}

#[test]
fn a_leaf_drawing_can_be_written_inline() {
    // The maple drawing's own file, pasted into the scene: the same leaves as naming it.
    let maple = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/leaves/maple.ron")).unwrap();
    let body: String = maple
        .lines()
        .filter(|l| !l.trim_start().starts_with("//"))
        .collect::<Vec<_>>()
        .join("\n");
    let named = r#"(duration: 3.0, groups: [(example: "flutter_sketch", leaf: "maple", count: 2, spawn: AtStart)])"#;
    let inline = named.replace(r#"leaf: "maple""#, &format!("drawing: Some({body})"));
    let build = |text: &str| {
        let scene = Scene::parse(text, Path::new("inline.ron")).unwrap();
        assert!(
            scene.problems(Path::new(".")).is_empty(),
            "{:?}",
            scene.problems(Path::new("."))
        );
        SceneLeaves::build(&scene, Path::new(".")).unwrap()
    };
    let (a, b) = (build(named), build(&inline));
    for (x, y) in a.leaves.iter().zip(&b.leaves) {
        assert_eq!(x.drawing.points, y.drawing.points);
        assert_eq!(x.animation.pose_at(1.5).points, y.animation.pose_at(1.5).points);
    }
    // A bad inline drawing is named by its field: a margin running past the points.
    let bad = inline.replacen("margin: (11, 71)", "margin: (11, 700)", 1);
    assert_ne!(bad, inline);
    let problems = Scene::parse(&bad, Path::new("bad.ron"))
        .unwrap()
        .problems(Path::new("."));
    assert!(problems.iter().any(|p| p.field == "groups[0].drawing"), "{problems:?}");
}

#[test]
fn groups_pin_and_exclude_units_and_bad_ones_are_named() {
    use leafsong::synth::UnitLibrary;
    use leafsong::trajectory::TrendOperator;
    let lib = UnitLibrary::new(
        leafsong::example::builtin("flutter_sketch").unwrap(),
        TrendOperator::default(),
    )
    .unwrap();
    let units: Vec<usize> = lib.candidates.iter().map(|c| c.source).collect();
    let (pin, excluded) = (units[4], units[0]);
    let text = format!(
        "(duration: 8.0, groups: [(example: \"flutter_sketch\", count: 2, spawn: AtStart,
          pins: [(step: 1, unit: {pin}, mirrored: true)], exclude: [{excluded}])])"
    );
    let scene = Scene::parse(&text, Path::new("pins.ron")).unwrap();
    assert!(
        scene.problems(Path::new(".")).is_empty(),
        "{:?}",
        scene.problems(Path::new("."))
    );
    let leaves = SceneLeaves::build(&scene, Path::new(".")).unwrap();
    for leaf in &leaves.leaves {
        let (plan, lib) = (&leaf.animation.plan, &leaf.animation.library);
        assert_eq!((plan.unit(lib, 1).source, plan.unit(lib, 1).mirrored), (pin, true));
        assert!(plan.units(lib).all(|u| u.source != excluded));
    }
    // A unit the example does not have is named with its field, and `check` exits 2.
    let bad = text
        .replace(&format!("unit: {pin}"), "unit: 999")
        .replace(&format!("[{excluded}]"), "[998]");
    let problems: Vec<String> = Scene::parse(&bad, Path::new("bad.ron"))
        .unwrap()
        .problems(Path::new("."))
        .iter()
        .map(|p| p.to_string())
        .collect();
    assert!(
        problems
            .iter()
            .any(|p| p.contains("groups[0].pins[0].unit") && p.contains("999")),
        "{problems:?}"
    );
    assert!(
        problems
            .iter()
            .any(|p| p.contains("groups[0].exclude[0]") && p.contains("998")),
        "{problems:?}"
    );
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("bad.ron"), &bad).unwrap();
    let out = leafsong(&["check", "bad.ron"], dir.path());
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stdout));
}
