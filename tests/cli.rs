//! The command line contract: synth JSON keys, plot output, and errors with place and exit code 2.

mod common;

use common::leafsong;

use std::path::Path;

#[test]
fn synth_json_has_the_contract_keys() {
    let dir = tempfile::tempdir().unwrap();
    let out = leafsong(
        &[
            "synth",
            "--example",
            "flutter_sketch",
            "--trend",
            "curved",
            "--seed",
            "3",
            "--json",
        ],
        dir.path(),
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["fps"], 30.0);
    assert_eq!(v["leaf_length"].as_f64().unwrap(), 1.0);
    let frames = v["frames"].as_array().unwrap();
    assert!(frames.len() > 500, "{}", frames.len());
    for (k, f) in frames.iter().enumerate() {
        assert_eq!(f["t"].as_f64().unwrap(), k as f64 / 30.0);
        assert_eq!(f["origin"].as_array().unwrap().len(), 2);
    }
    // Units tile the output frames, end exclusive.
    let units = v["units"].as_array().unwrap();
    let mut next = 0;
    for u in units {
        assert!(u["source"].is_u64() && u["mirrored"].is_boolean());
        assert_eq!(u["start_frame"].as_u64().unwrap(), next);
        next = u["end_frame"].as_u64().unwrap();
    }
    assert_eq!(next as usize, frames.len());
    assert!(v["metrics"]["trend_mean"].as_f64().unwrap() < 0.2);
    // The same call gives the same bytes.
    let again = leafsong(
        &[
            "synth",
            "--example",
            "flutter_sketch",
            "--trend",
            "curved",
            "--seed",
            "3",
            "--json",
        ],
        dir.path(),
    );
    assert_eq!(out.stdout, again.stdout);
}

#[test]
fn synth_reads_clip_and_trend_files_and_other_frame_rates() {
    let dir = tempfile::tempdir().unwrap();
    let clip = leafsong::example::builtin("spiral_sketch").unwrap();
    clip.save(&dir.path().join("spiral.ron")).unwrap();
    std::fs::write(
        dir.path().join("t.ron"),
        "(kind: Polyline, points: [(0.0, 0.0), (1.0, -15.0)])",
    )
    .unwrap();
    let out = leafsong(
        &[
            "synth",
            "--example",
            "spiral.ron",
            "--trend",
            "t.ron",
            "--fps",
            "60",
            "--json",
        ],
        dir.path(),
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["fps"], 60.0);
    assert_eq!(v["frames"][1]["t"].as_f64().unwrap(), 1.0 / 60.0);
}

#[test]
fn a_bad_trend_names_file_line_and_column_and_exits_2() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("bad.ron"),
        "(kind: Polyline,\n points: [(0.0, 0.0), (1.0, oops)])",
    )
    .unwrap();
    let out = leafsong(&["synth", "--trend", "bad.ron", "--json"], dir.path());
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.ron:2:"), "{err}");
    assert!(out.stdout.is_empty());

    std::fs::write(
        dir.path().join("short.ron"),
        "(kind: Bezier, points: [(0.0, 0.0), (1.0, -1.0)])",
    )
    .unwrap();
    let out = leafsong(&["synth", "--trend", "short.ron"], dir.path());
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("short.ron") && err.contains("points"), "{err}");
}

#[test]
fn a_bad_clip_names_the_field_and_exits_2() {
    let dir = tempfile::tempdir().unwrap();
    let mut clip = leafsong::example::builtin("flutter_sketch").unwrap();
    clip.frames[7].pop();
    clip.save(&dir.path().join("broken.ron")).unwrap();
    let out = leafsong(&["synth", "--example", "broken.ron"], dir.path());
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("broken.ron") && err.contains("frames[7]"), "{err}");

    std::fs::write(dir.path().join("syntax.ron"), "(name: \"x\", kind: Wobble)").unwrap();
    let out = leafsong(&["synth", "--example", "syntax.ron"], dir.path());
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("syntax.ron:1:"));

    let out = leafsong(&["synth", "--example", "no_such_clip"], dir.path());
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn plot_draws_the_four_panels() {
    let dir = tempfile::tempdir().unwrap();
    let out = leafsong(
        &[
            "plot",
            "--example",
            "flutter_sketch",
            "--trend",
            "s_curve",
            "-o",
            "fig.png",
        ],
        dir.path(),
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let pm = tiny_skia::Pixmap::load_png(dir.path().join("fig.png")).unwrap();
    assert_eq!((pm.width(), pm.height()), (1680, 900));
    // Each panel holds ink: the example's and synthesized units (orange, teal), the drawn trend (blue), the trend (red).
    let count = |x0: u32, rgb: [u8; 3]| {
        let mut n = 0;
        for y in 0..pm.height() {
            for x in x0..x0 + 420 {
                let p = pm.pixel(x, y).unwrap().demultiply();
                let d = (p.red() as i32 - rgb[0] as i32).abs()
                    + (p.green() as i32 - rgb[1] as i32).abs()
                    + (p.blue() as i32 - rgb[2] as i32).abs();
                if d < 30 {
                    n += 1;
                }
            }
        }
        n
    };
    let (orange, teal, blue, red) = ([214, 96, 36], [32, 120, 150], [40, 70, 200], [200, 30, 60]);
    assert!(count(0, orange) > 500 && count(0, teal) > 500 && count(0, red) > 300);
    assert!(count(420, blue) > 1000 && count(420, orange) == 0);
    assert!(count(840, orange) > 500 && count(840, teal) > 500);
    assert!(count(1260, blue) > 1000 && count(1260, red) > 300);
    // No temporary file is left beside the output.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}

#[test]
fn render_writes_frames_and_a_range_equals_the_same_frames_of_a_full_run() {
    let dir = tempfile::tempdir().unwrap();
    let scene = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/calm_drift.ron");
    let scene = scene.to_str().unwrap();
    let out = leafsong(
        &[
            "render", scene, "--frames", "150..156", "--size", "320x180", "-o", "all",
        ],
        dir.path(),
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let out = leafsong(
        &[
            "render", scene, "--frames", "153..156", "--size", "320x180", "-o", "part",
        ],
        dir.path(),
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let names: Vec<String> = std::fs::read_dir(dir.path().join("part"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names.len(), 3, "{names:?}");
    for k in 153..156 {
        let name = format!("frame_{k:05}.png");
        let (a, b) = (
            std::fs::read(dir.path().join("all").join(&name)).unwrap(),
            std::fs::read(dir.path().join("part").join(&name)).unwrap(),
        );
        assert!(a == b, "{name} differs between the runs");
    }
    // Existing frames are not overwritten without --force; a bad range is an error.
    let again = leafsong(
        &[
            "render", scene, "--frames", "153..156", "--size", "320x180", "-o", "part",
        ],
        dir.path(),
    );
    assert_eq!(again.status.code(), Some(2));
    let bad = leafsong(&["render", scene, "--frames", "9..3", "-o", "x"], dir.path());
    assert_eq!(bad.status.code(), Some(2));
    // The picture: a background gradient with leaves on it.
    let pm = tiny_skia::Pixmap::load_png(dir.path().join("all/frame_00155.png")).unwrap();
    let bg = pm.pixel(0, 0).unwrap();
    let differs = pm.pixels().iter().filter(|p| {
        let (a, b) = (p.demultiply(), bg.demultiply());
        (a.red() as i32 - b.red() as i32).abs() + (a.green() as i32 - b.green() as i32).abs() > 60
    });
    assert!(differs.count() > 100, "leaves drawn");
}

#[test]
fn posture_json_has_the_contract_keys() {
    let dir = tempfile::tempdir().unwrap();
    let out = leafsong(
        &[
            "posture",
            "--example",
            "chaotic_sketch",
            "--keys",
            "4",
            "--fit",
            "paper",
            "--json",
        ],
        dir.path(),
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["keys"].as_array().unwrap().len(), 4);
    let frames = v["frames"].as_array().unwrap();
    assert_eq!(frames.len(), 421);
    for f in frames {
        let w: Vec<f64> = f["weights"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        assert_eq!(w.len(), 4);
        assert!(w.iter().all(|x| *x >= 0.0) && (w.iter().sum::<f64>() - 1.0).abs() < 1e-9);
        let a = f["affines"].as_array().unwrap();
        assert_eq!(a.len(), 4);
        assert_eq!(a[0].as_array().unwrap().len(), 6);
        assert!(f["residual"].as_f64().unwrap() < 0.1);
    }
    let out = leafsong(
        &[
            "posture",
            "--example",
            "flutter_sketch",
            "--key-frames",
            "3,9999",
            "--json",
        ],
        dir.path(),
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("9999"));
}

#[test]
fn posture_sheet_shows_example_above_and_the_leaf_below() {
    let dir = tempfile::tempdir().unwrap();
    let out = leafsong(
        &[
            "posture",
            "--example",
            "spiral_sketch",
            "--leaf",
            "ginkgo",
            "--sheet",
            "s.png",
        ],
        dir.path(),
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let pm = tiny_skia::Pixmap::load_png(dir.path().join("s.png")).unwrap();
    let near = |x: u32, y: u32, rgb: [u8; 3]| {
        let p = pm.pixel(x, y).unwrap().demultiply();
        (p.red() as i32 - rgb[0] as i32).abs()
            + (p.green() as i32 - rgb[1] as i32).abs()
            + (p.blue() as i32 - rgb[2] as i32).abs()
            < 30
    };
    let count = |ys: std::ops::Range<u32>, rgb: [u8; 3]| {
        ys.flat_map(|y| (0..pm.width()).map(move |x| (x, y)))
            .filter(|&(x, y)| near(x, y, rgb))
            .count()
    };
    let h = pm.height();
    let (key_red, ginkgo) = ([205, 60, 50], [236, 190, 40]);
    assert!(count(0..h / 2, key_red) > 200, "key postures marked above");
    assert!(count(h / 2..h, ginkgo) > 2000, "ginkgo leaves below");
    assert_eq!(count(h / 2..h, key_red), 0);
}

#[test]
fn synth_with_music_adds_accents_and_rates_and_plots_the_beat_grid() {
    let dir = tempfile::tempdir().expect("temp dir");
    let song = leafsong::audio::testsong::song(22_050, 20.0, 118.0, 118.0);
    let wav = dir.path().join("song.wav");
    common::write_wav(&wav, &song.mono(), song.rate);
    let out = leafsong(
        &[
            "synth", "--trend", "straight", "--music", "song.wav", "--fps", "30", "--json",
        ],
        dir.path(),
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    let accents: Vec<f64> = v["accents_s"]
        .as_array()
        .expect("accents_s")
        .iter()
        .filter_map(|a| a.as_f64())
        .collect();
    let units = v["units"].as_array().expect("units");
    // One accent a unit; the last unit ends where the leaf comes to rest on D's end, before its accent.
    assert!(accents.len() <= units.len() && accents.len() + 1 >= units.len());
    let beats: Vec<f64> = v["music"]["beats_s"]
        .as_array()
        .expect("beats")
        .iter()
        .filter_map(|b| b.as_f64())
        .collect();
    // While the music plays (up to its last second of beats), the accents are on its detected beat grid (a beat or
    // the half beat between two), and most on beats (issue 12's goals: 90% on the grid, 60% on beats); every rate is
    // inside the default bounds.
    let last = beats.last().copied().expect("beats");
    let during: Vec<f64> = accents.iter().copied().filter(|a| *a <= last - 1.0).collect();
    let on_beat = |a: f64| beats.iter().any(|b| (*b - a).abs() < 1e-6);
    let on_half = |a: f64| beats.windows(2).any(|w| (0.5 * (w[0] + w[1]) - a).abs() < 1e-6);
    let on = during.iter().filter(|a| on_beat(**a)).count();
    let grid = during.iter().filter(|a| on_beat(**a) || on_half(**a)).count();
    assert!(
        during.len() >= 10 && grid as f64 >= 0.9 * during.len() as f64 && on as f64 >= 0.6 * during.len() as f64,
        "{on} on beats and {grid} on the grid of {}",
        during.len()
    );
    for u in units {
        let r = u["rate"].as_f64().expect("rate");
        assert!((0.7..=1.4).contains(&r), "rate {r}");
    }
    // One leaf, whose last accents may fall after the music: the many-leaf target is checked in tests/sync.rs.
    let share = v["music"]["on_beat_share"].as_f64().expect("share");
    let grid = v["music"]["on_grid_share"].as_f64().expect("grid share");
    assert!(grid >= 0.9 && share >= 0.6, "on the grid {grid}, on beats {share}");

    let out = leafsong(
        &["plot", "--trend", "straight", "--music", "song.wav", "-o", "sync.png"],
        dir.path(),
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let png = image_size(&dir.path().join("sync.png"));
    assert_eq!(png, (1400, 420));

    let out = leafsong(&["synth", "--music", "song.wav", "--tempo", "fast"], dir.path());
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--tempo"));
}

/// Width and height of a PNG, from its IHDR chunk.
fn image_size(path: &Path) -> (u32, u32) {
    let bytes = std::fs::read(path).expect("png");
    assert_eq!(&bytes[1..4], b"PNG");
    let be = |i: usize| u32::from_be_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
    (be(16), be(20))
}

#[test]
fn analyze_reads_aac_in_m4a_and_lists_sections() {
    let dir = tempfile::tempdir().unwrap();
    let Some(song) = common::test_song(dir.path(), "song.m4a", 4.0) else {
        return;
    };
    let out = common::leafsong(&["analyze", song.to_str().unwrap(), "--json", "--no-cache"], dir.path());
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let duration = v["duration_s"].as_f64().unwrap();
    // AAC adds a frame or two of priming and padding.
    assert!((duration - 4.0).abs() < 0.2, "{duration}");
    assert!(v["beats_s"].as_array().unwrap().len() >= 3, "{}", v["beats_s"]);
    let sections = v["sections"].as_array().unwrap();
    assert!(!sections.is_empty());
    for s in sections {
        assert!(
            s["start_s"].is_f64() && s["end_s"].is_f64() && s["label"].is_string() && s["energy"].is_f64(),
            "{s}"
        );
    }
}

/// Inputs an adversarial run found (stop 30): each once panicked, aborted on a huge allocation, ran for minutes or
/// passed `check`. Each now exits 2 with a message naming the file and the field or flag, and writes nothing.
#[test]
fn hostile_values_exit_2_naming_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let max = usize::MAX;
    let song = d.join("song.wav");
    common::write_wav(&song, &vec![0.0; 22_050], 22_050);
    let song = song.to_str().unwrap().to_owned();
    let scenes: Vec<(&str, String, &str)> = vec![
        (
            "parts.ron",
            format!(
                "(duration: 2.0, groups: [(count: 1, drawing: Some((name: \"x\", parts: (stalk: (0, 0), \
                 midrib: (0, {max}), margin: ({max}, 3)), points: [(0.0, 0.0), (1.0, 0.0), (0.5, 0.2)], \
                 veins: [], color: (10, 20, 30))))])"
            ),
            "groups[0].drawing",
        ),
        (
            "vein.ron",
            format!(
                "(duration: 2.0, groups: [(count: 1, drawing: Some((name: \"x\", parts: (stalk: (0, 0), \
                 midrib: (0, 2), margin: (2, 4)), points: [(0.0, 0.0), (0.0, 1.0), (0.2, 0.5), (-0.2, 0.5)], \
                 veins: [({max}, 3)], color: (10, 20, 30))))])"
            ),
            "groups[0].drawing",
        ),
        (
            "tempo.ron",
            format!("(duration: 2.0, music: Some((path: \"{song}\", tempo: Some((1e12, 0.0)))), groups: [(count: 1)])"),
            "music.tempo",
        ),
        (
            "beam.ron",
            format!(
                "(duration: 2.0, music: Some((path: \"{song}\", settings: (rhythm: (max_span: {max}, \
                 beam_width: {max})))), groups: [(count: 1)])"
            ),
            "music.settings.rhythm.max_span",
        ),
        (
            "gust.ron",
            format!(
                "(duration: 2.0, music: Some((path: \"{song}\", settings: (intensity: (gust: 1e300)))), groups: [(count: 1)])"
            ),
            "music.settings.intensity.gust",
        ),
        (
            "loop.ron",
            "(duration: 86400.0, groups: [(count: 1, spawn: Rate(1000.0), looping: true)])".into(),
            "groups",
        ),
        (
            "late.ron",
            "(duration: 2.0, groups: [(count: 1, spawn: Times([0.5, -100.5]))])".into(),
            "groups[0].spawn",
        ),
        (
            "beats.ron",
            format!(
                "(duration: 2.0, music: Some((path: \"{song}\")), groups: [(count: 1, spawn: Beats(every: 2, firts: 4))])"
            ),
            "firts",
        ),
    ];
    // A leaf file that exists but cannot be used: `check` reads it, as the build will.
    std::fs::write(
        d.join("t.svg"),
        r#"<svg xmlns="http://www.w3.org/2000/svg"><path id="margin" d="M0 0 L1 1 L2 0"/></svg>"#,
    )
    .unwrap();
    let scenes = scenes.into_iter().chain([(
        "svgleaf.ron",
        "(duration: 2.0, groups: [(count: 1, leaf: \"./t.svg\")])".to_string(),
        "groups[0].leaf",
    )]);
    for (name, text, field) in scenes {
        std::fs::write(d.join(name), text).unwrap();
        let check: &[&str] = &["check", name];
        let render: &[&str] = &["render", name, "--frames", "0..1", "-o", "out"];
        for args in [check, render] {
            let (command, out) = (args[0], leafsong(args, d));
            let err = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(2), "{command} {name}: {err}");
            assert!(err.contains(name) && err.contains(field), "{command} {name}: {err}");
            assert!(!err.contains("panicked"), "{command} {name}: {err}");
        }
        assert!(!d.join("out").exists(), "{name}: a failed render left its output");
    }
    // A WAV header with a sample rate of 0: an error, with no decoder panic printed.
    let mut bytes = std::fs::read(d.join("song.wav")).unwrap();
    bytes[24..28].copy_from_slice(&[0; 4]);
    std::fs::write(d.join("zero.wav"), bytes).unwrap();
    let empty = d.join("empty.csv");
    std::fs::write(&empty, "frame,point,x,y\n").unwrap();
    std::fs::write(d.join("ok.ron"), "(duration: 1.0, groups: [(count: 1)])").unwrap();
    std::fs::write(d.join("a_file"), "not a folder").unwrap();
    let flags: [(&[&str], &str); 10] = [
        (&["synth", "--exclude", "999"], "exclude"),
        (&["synth", "--pin", "99999999=1"], "--pin"),
        (&["render", "ok.ron", "-o", "out.mkv"], ".mkv"),
        (&["render", "ok.ron", "--format", "png", "-o", "a_file"], "not a folder"),
        (&["analyze", "zero.wav"], "sample rate of 0"),
        (&["synth", "--fps", "1e300"], "--fps"),
        (&["render", "loop.ron", "--fps", "1e300", "-o", "out"], "--fps"),
        (&["posture", "--keys", "421"], "--keys"),
        (&["synth", "--music", "song.wav", "--tempo", "1e12"], "--tempo"),
        (
            &[
                "examples",
                "import",
                "--csv",
                "empty.csv",
                "--fps",
                "30",
                "--stalk",
                "1",
                "--midrib",
                "2",
                "-o",
                "c.ron",
            ],
            "empty.csv",
        ),
    ];
    for (args, what) in flags {
        let out = leafsong(args, d);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(what) && !err.contains("panicked"), "{args:?}: {err}");
    }
    assert!(!d.join("out").exists() && !d.join("out.mkv").exists() && !d.join("c.ron").exists());
}
