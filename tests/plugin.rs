//! The Bevy plugin, headless: an app stepped frame by frame (`MusicClock::stepped`) poses every leaf exactly as
//! `Animation::pose_at` at t = frame / fps, spawns leaves from their group's emitter when the scene says, shades
//! flipped leaves on their back, lands and despawns leaves with messages, follows the wind, is deterministic (also
//! across frame rates), has no ambiguous system order, and loads scenes, clips, drawings and analyses as assets
//! with located errors. On the default clock (Bevy's virtual time) a game at 30, 60 or 144 Hz or at irregular frame
//! times shows the same scene at the same time, the wind moves leaves by its integral over scene time, an audio
//! position drives the clock, and beats, downbeats and accents arrive once each, in order, at any frame rate.

use std::collections::hash_map::DefaultHasher;
use std::hash::{Hash, Hasher};
use std::path::Path;
use std::time::{Duration, Instant};

mod common;

use bevy::asset::LoadState;
use bevy::ecs::schedule::{LogLevel, ScheduleBuildSettings};
use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use leafsong::plugin::{
    ActiveScene, ClipAsset, Emitter, Leaf, LeafAccent, LeafDespawned, LeafDrawingAsset, LeafLanded, LeafScene,
    LeafShade, LeafSide, LeafSongPlugin, LeafSpawned, LeafState, LeafTransforms, Music, MusicAnalysisAsset, MusicClock,
    OnBeat, OnDownbeat, PoseDetail, SceneAsset, Wind, WindHistory,
};
use leafsong::render::raster::side_color;
use leafsong::scene::Scene;

/// Counts the plugin's messages with readers, as a game would.
#[derive(Resource, Default)]
struct Counts {
    landed: usize,
    despawned: usize,
}

fn count(mut counts: ResMut<Counts>, mut landed: MessageReader<LeafLanded>, mut gone: MessageReader<LeafDespawned>) {
    counts.landed += landed.read().count();
    counts.despawned += gone.read().count();
}

fn app(scene_text: &str) -> App {
    let scene = Scene::parse(scene_text, Path::new("test.ron")).unwrap();
    let mut app = App::new();
    // Bevy's own clock advances by a fixed step, so nothing depends on the machine's speed; the stepped music
    // clock counts frames regardless (t = frame / fps exactly, as the offline renderer).
    app.add_plugins((MinimalPlugins, LeafSongPlugin))
        .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(1.0 / 24.0)))
        .insert_resource(MusicClock::stepped())
        .insert_resource(ActiveScene::build(&scene, Path::new(".")).unwrap())
        .init_resource::<Counts>()
        .add_systems(PostUpdate, count);
    app
}

const SCENE: &str = r#"(
    fps: 24.0,
    duration: 12.0,
    seed: 3,
    groups: [
        (example: "flutter_gentle", leaf: "birch", count: 3, spawn: Rate(2.0), at_end: LandAndFade(0.5),
         trend: (kind: Polyline, points: [(0.0, 0.0), (0.0, -4.0)])),
        (example: "spiral_tight", leaf: "oak", count: 2, spawn: AtStart, at_end: Despawn,
         trend: (kind: Polyline, points: [(5.0, 0.0), (5.0, -5.0)])),
    ],
)"#;

#[test]
fn leaves_are_posed_from_the_core_at_frame_over_fps() {
    let mut app = app(SCENE);
    let handle = app.world().resource::<ActiveScene>().clone();
    let mut max_alive = 0;
    // Poses seen on the front and on the back.
    let mut flips = [0usize; 2];
    for frame in 0..24 * 12 {
        app.update();
        let t = frame as f64 / 24.0;
        assert_eq!(app.world().resource::<MusicClock>().now(), t);
        let mut q = app.world_mut().query::<(&Leaf, &LeafState, &LeafShade, &Transform)>();
        let mut alive = 0;
        for (leaf, state, shade, transform) in q.iter(app.world()) {
            alive += 1;
            let instance = &handle.leaves.leaves[leaf.index];
            let expected = instance.animation.pose_at(t);
            assert_eq!(
                bits(&state.pose.points),
                bits(&expected.points),
                "leaf {} at frame {frame}",
                leaf.index
            );
            assert_eq!(state.pose.origin.x.to_bits(), expected.origin.x.to_bits());
            assert_eq!(state.pose.origin.y.to_bits(), expected.origin.y.to_bits());
            assert_eq!(state.pose.flipped, expected.flipped);
            assert_eq!(transform.translation.x, expected.origin.x as f32);
            // The shading side follows the pose's flip, in the renderer's colours.
            let side = if expected.flipped {
                LeafSide::Back
            } else {
                LeafSide::Front
            };
            assert_eq!(shade.side, side);
            assert_eq!(shade.color, side_color(instance.color, expected.flipped));
            flips[usize::from(expected.flipped)] += 1;
        }
        max_alive = max_alive.max(alive);
    }
    let counts = app.world().resource::<Counts>();
    let (landed, despawned) = (counts.landed, counts.despawned);
    assert_eq!(max_alive, 5);
    // The spiral and flutter clips turn their leaves over: both sides were shown.
    assert!(flips[0] > 0 && flips[1] > 0, "front/back poses: {flips:?}");
    // Three leaves land and fade, two despawn at their end; every one leaves.
    assert_eq!(landed, 3);
    assert_eq!(despawned, 5);
    let mut q = app.world_mut().query::<&Leaf>();
    assert_eq!(q.iter(app.world()).count(), 0);
}

#[test]
fn the_wind_pushes_leaves_sideways() {
    let (mut calm, mut windy) = (app(SCENE), app(SCENE));
    windy.insert_resource(Wind(glam::DVec2::new(2.0, 0.0)));
    for _ in 0..48 {
        calm.update();
        windy.update();
    }
    let xs = |app: &mut App| {
        let mut q = app.world_mut().query::<(&Leaf, &LeafState)>();
        let mut v: Vec<(usize, f64)> = q.iter(app.world()).map(|(l, s)| (l.index, s.pose.origin.x)).collect();
        v.sort_by_key(|p| p.0);
        v
    };
    let (a, b) = (xs(&mut calm), xs(&mut windy));
    assert_eq!(a.len(), b.len());
    for ((i, x0), (_, x1)) in a.iter().zip(&b) {
        assert!(x1 > x0, "leaf {i}");
    }
    // Leaf 0 spawned at 0 and it is 47 / 24 s now: pushed at 2 units/s for that long (the wind's integral over
    // scene time; the old per-update sum also counted the frame at t = 0, one frame too many).
    assert!(
        (b[0].1 - a[0].1 - 2.0 * 47.0 / 24.0).abs() < 1e-9,
        "{} vs {}",
        b[0].1,
        a[0].1
    );
}

#[test]
fn seek_and_pause_follow_the_clock_and_runs_repeat() {
    let mut stepped = app(SCENE);
    for _ in 0..10 {
        stepped.update();
    }
    stepped.world_mut().resource_mut::<MusicClock>().seek(3.0);
    stepped.update();
    assert_eq!(stepped.world().resource::<MusicClock>().now(), 3.0);
    stepped.world_mut().resource_mut::<MusicClock>().paused = true;
    stepped.update();
    stepped.update();
    assert_eq!(stepped.world().resource::<MusicClock>().now(), 3.0);
    // Two runs of the same scene give the same poses, bit for bit.
    let run = || {
        let mut app = app(SCENE);
        for _ in 0..100 {
            app.update();
        }
        let mut q = app.world_mut().query::<(&Leaf, &LeafState)>();
        let mut v: Vec<(usize, Vec<u64>)> = q
            .iter(app.world())
            .map(|(l, s)| {
                (
                    l.index,
                    s.pose
                        .points
                        .iter()
                        .flat_map(|p| [p.x.to_bits(), p.y.to_bits()])
                        .collect(),
                )
            })
            .collect();
        v.sort();
        v
    };
    assert_eq!(run(), run());
}

/// A point list as bits, so equality means bit for bit (`-0.0 != 0.0`).
fn bits(points: &[glam::DVec2]) -> Vec<u64> {
    points.iter().flat_map(|p| [p.x.to_bits(), p.y.to_bits()]).collect()
}

/// Spawn frames of every leaf index, from stepping `app` for `frames` frames.
fn first_frames(app: &mut App, frames: usize) -> Vec<(usize, usize)> {
    let mut seen = std::collections::BTreeMap::new();
    for frame in 0..frames {
        app.update();
        let mut q = app.world_mut().query::<&Leaf>();
        for leaf in q.iter(app.world()) {
            seen.entry(leaf.index).or_insert(frame);
        }
    }
    seen.into_iter().collect()
}

#[test]
fn leaves_spawn_when_the_scene_says() {
    // 24 fps: spawn times 0.5, 1.0 and 2.25 s are frames 12, 24 and 54; Rate(4) spawns at 0, 0.25, 0.5 s (frames 0,
    // 6, 12).
    let scene = r#"(
        fps: 24.0,
        duration: 6.0,
        groups: [
            (example: "flutter_gentle", leaf: "birch", spawn: Times([0.5, 2.25, 1.0]),
             trend: (kind: Polyline, points: [(0.0, 0.0), (0.0, -4.0)])),
            (example: "none_drift", leaf: "oak", spawn: Rate(4.0), count: 3,
             trend: (kind: Polyline, points: [(4.0, 0.0), (4.0, -4.0)])),
        ],
    )"#;
    let mut app = app(scene);
    let handle = app.world().resource::<ActiveScene>().clone();
    let got = first_frames(&mut app, 24 * 3);
    let expected: Vec<(usize, usize)> = handle
        .leaves
        .leaves
        .iter()
        .enumerate()
        .map(|(i, l)| (i, (l.animation.start * 24.0).round() as usize))
        .collect();
    assert_eq!(got, expected);
    let mut starts: Vec<f64> = handle.leaves.leaves.iter().map(|l| l.animation.start).collect();
    starts.sort_by(f64::total_cmp);
    assert_eq!(starts, [0.0, 0.25, 0.5, 0.5, 1.0, 2.25]);
    // One emitter per group, each holding its group's schedule in time order, all spawned.
    let mut q = app.world_mut().query::<&Emitter>();
    let mut emitters: Vec<Emitter> = q.iter(app.world()).cloned().collect();
    emitters.sort_by_key(|e| e.group);
    assert_eq!(emitters.len(), 2);
    for e in &emitters {
        assert_eq!(e.next, e.schedule.len());
        assert!(e.schedule.iter().all(|&i| handle.leaves.leaves[i].group == e.group));
        let times: Vec<f64> = e
            .schedule
            .iter()
            .map(|&i| handle.leaves.leaves[i].animation.start)
            .collect();
        assert!(times.is_sorted(), "{times:?}");
    }
    assert_eq!(emitters[0].schedule.len(), 3);
    assert_eq!(emitters[1].schedule.len(), 3);
}

#[test]
fn a_seek_back_restarts_the_emitters() {
    let mut app = app(SCENE);
    for _ in 0..48 {
        app.update();
    }
    let count = |app: &mut App| app.world_mut().query::<&Leaf>().iter(app.world()).count();
    // At 2 s all five leaves are out (Rate(2): 0, 0.5, 1 s, and the two at the start).
    assert_eq!(count(&mut app), 5);
    app.world_mut().resource_mut::<MusicClock>().seek(0.25);
    app.update();
    // At 0.25 s only the leaves spawned at 0 are out, once each.
    let mut q = app.world_mut().query::<&Leaf>();
    let mut indices: Vec<usize> = q.iter(app.world()).map(|l| l.index).collect();
    indices.sort();
    let handle = app.world().resource::<ActiveScene>().clone();
    let expected: Vec<usize> = (0..handle.leaves.leaves.len())
        .filter(|&i| handle.leaves.leaves[i].animation.start <= 0.25)
        .collect();
    assert_eq!(indices, expected);
}

/// A hash of every leaf's index, pose and opacity, bit for bit, in index order.
fn pose_hash(app: &mut App) -> (u64, usize) {
    let mut q = app.world_mut().query::<(&Leaf, &LeafState)>();
    let mut v: Vec<(usize, Vec<u64>, u64, u64, u64, bool)> = q
        .iter(app.world())
        .map(|(l, s)| {
            (
                l.index,
                bits(&s.pose.points),
                s.pose.origin.x.to_bits(),
                s.pose.origin.y.to_bits(),
                s.opacity.to_bits(),
                s.pose.flipped,
            )
        })
        .collect();
    v.sort_by_key(|e| e.0);
    let mut h = DefaultHasher::new();
    v.hash(&mut h);
    (h.finish(), v.len())
}

fn scene_at_fps(fps: f64) -> String {
    format!(
        r#"(
        fps: {fps:?},
        duration: 14.0,
        seed: 11,
        groups: [
            (example: "tumble_steady", leaf: "maple", count: 8, spawn: Rate(1.5), at_end: LandAndFade(1.0), looping: true,
             spread: (3.0, 0.5), trend: (kind: Polyline, points: [(0.0, 2.0), (2.0, -16.0)])),
            (example: "flutter_swoop", leaf: "ginkgo", count: 3, spawn: Times([0.1, 0.35, 4.2]), at_end: Despawn,
             trend: (kind: Bezier, points: [(4.0, 2.0), (6.0, 0.0), (2.0, -3.0), (4.0, -6.0)])),
        ],
    )"#
    )
}

#[test]
fn pose_hash_after_300_frames_repeats_and_is_the_same_at_30_and_60_fps() {
    let run = |fps: f64, frames: usize| {
        let mut app = app(&scene_at_fps(fps));
        for _ in 0..frames {
            app.update();
        }
        let t = app.world().resource::<MusicClock>().now();
        (pose_hash(&mut app), t)
    };
    let ((a, alive), ta) = run(30.0, 300);
    let ((b, _), _) = run(30.0, 300);
    assert_eq!(a, b, "two runs at 30 fps");
    assert!(alive >= 3, "only {alive} leaves alive at the end");
    // Frame 598 at 60 fps (599 updates) is frame 299 at 30 fps: the same time, so the same poses.
    let ((c, _), tc) = run(60.0, 599);
    assert_eq!(ta, tc);
    assert_eq!(a, c, "30 vs 60 fps at t = {ta}");
    // And the hash does see the poses: one frame later differs.
    let ((d, _), _) = run(30.0, 301);
    assert_ne!(a, d);
}

#[test]
fn leaves_without_transforms_are_posed_the_same() {
    let wind = Wind(glam::DVec2::new(1.5, 0.0));
    let (mut follow, mut off) = (app(&scene_at_fps(30.0)), app(&scene_at_fps(30.0)));
    follow.insert_resource(wind);
    off.insert_resource(wind).insert_resource(LeafTransforms::Off);
    let mut seen = 0;
    for frame in 0..240 {
        follow.update();
        off.update();
        assert_eq!(pose_hash(&mut follow), pose_hash(&mut off), "frame {frame}");
        let mut with = off.world_mut().query_filtered::<(), (With<Leaf>, With<Transform>)>();
        assert_eq!(
            with.iter(off.world()).count(),
            0,
            "frame {frame}: a leaf has a Transform"
        );
        // The default still moves each leaf's Transform with its pose.
        let mut q = follow.world_mut().query::<(&LeafState, &Transform)>();
        for (state, transform) in q.iter(follow.world()) {
            assert_eq!(transform.translation.x, state.pose.origin.x as f32);
            assert_eq!(transform.translation.y, state.pose.origin.y as f32);
            seen += 1;
        }
    }
    assert!(seen > 240, "only {seen} leaf poses compared");
}

fn detect_ambiguities(app: &mut App, schedule: impl bevy::ecs::schedule::ScheduleLabel) {
    app.edit_schedule(schedule, |s| {
        s.set_build_settings(ScheduleBuildSettings {
            ambiguity_detection: LogLevel::Error,
            ..default()
        });
    });
}

#[test]
fn the_plugin_has_no_ambiguous_system_order() {
    // With the asset systems as well (AssetPlugin), in every schedule the plugin adds systems to.
    let dir = tempfile::tempdir().unwrap();
    let mut app = asset_app(dir.path());
    app.insert_resource(ActiveScene::build(&Scene::parse(SCENE, Path::new("t.ron")).unwrap(), Path::new(".")).unwrap());
    detect_ambiguities(&mut app, Update);
    for _ in 0..3 {
        app.update();
    }
    assert!(app.world_mut().query::<&Leaf>().iter(app.world()).count() > 0);
}

#[test]
#[should_panic(expected = "conflicting data access have indeterminate execution order")]
fn the_ambiguity_check_catches_an_unordered_conflict() {
    // The same settings reject two unordered systems writing the leaves' state: the check above can fail.
    fn a(mut q: Query<&mut LeafState>) {
        for mut s in &mut q {
            s.opacity *= 1.0;
        }
    }
    fn b(mut q: Query<&mut LeafState>) {
        for mut s in &mut q {
            s.opacity *= 1.0;
        }
    }
    let mut app = app(SCENE);
    app.add_systems(Update, (a, b));
    detect_ambiguities(&mut app, Update);
    app.update();
}

// --- assets ---------------------------------------------------------------------------------------------------

fn asset_app(root: &Path) -> App {
    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins,
        AssetPlugin {
            file_path: root.to_string_lossy().into_owned(),
            ..default()
        },
        LeafSongPlugin,
    ))
    .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(1.0 / 30.0)));
    app
}

/// Steps `app` until `done` or a minute has passed (loading runs on other threads).
fn step_until(app: &mut App, mut done: impl FnMut(&mut App) -> bool) -> bool {
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(60) {
        app.update();
        if done(app) {
            return true;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    false
}

/// The load error of `id` once it has failed, as text.
fn load_error(app: &mut App, id: impl Into<bevy::asset::UntypedAssetId> + Copy) -> String {
    let mut text = String::new();
    let failed = step_until(app, |app| match app.world().resource::<AssetServer>().load_state(id) {
        LoadState::Failed(e) => {
            text = e.to_string();
            true
        }
        LoadState::Loaded => panic!("loaded a bad file"),
        _ => false,
    });
    assert!(failed, "no load error in a minute");
    text
}

const ASSET_SCENE: &str = r#"(
    fps: 30.0,
    duration: 8.0,
    seed: 5,
    groups: [
        (example: "../clips/drift.ron", leaf: "../leaves/mine.ron", count: 3, spawn: Rate(2.0),
         trend: (kind: Polyline, points: [(0.0, 0.0), (0.5, -5.0)])),
    ],
)"#;

/// A temporary asset folder with a scene naming a clip and a leaf drawing by path.
fn asset_folder() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    std::fs::create_dir_all(root.join("scenes")).unwrap();
    std::fs::create_dir_all(root.join("clips")).unwrap();
    std::fs::create_dir_all(root.join("leaves")).unwrap();
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    std::fs::copy(
        repo.join("assets/examples/none_drift.ron"),
        root.join("clips/drift.ron"),
    )
    .unwrap();
    std::fs::copy(repo.join("assets/leaves/oak.ron"), root.join("leaves/mine.ron")).unwrap();
    std::fs::write(root.join("scenes/falling.ron"), ASSET_SCENE).unwrap();
    dir
}

#[test]
fn loading_a_scene_asset_spawns_its_leaves() {
    let dir = asset_folder();
    let mut app = asset_app(dir.path());
    let handle: Handle<SceneAsset> = app.world().resource::<AssetServer>().load("scenes/falling.ron");
    app.insert_resource(LeafScene(handle));
    let appeared = step_until(&mut app, |app| {
        app.world_mut().query::<&Leaf>().iter(app.world()).count() > 0
    });
    assert!(appeared, "no leaves a minute after loading");
    // The leaves are the scene's, built with paths relative to the scene file (as the CLI does), posed by the core.
    let scenes = dir.path().join("scenes");
    let direct = ActiveScene::build(&Scene::parse(ASSET_SCENE, Path::new("x")).unwrap(), &scenes).unwrap();
    let loaded = app.world().resource::<ActiveScene>().clone();
    assert_eq!(loaded.leaves.leaves.len(), 3);
    let t = app.world().resource::<MusicClock>().now();
    for (a, b) in loaded.leaves.leaves.iter().zip(&direct.leaves.leaves) {
        assert_eq!(
            bits(&a.animation.pose_at(t).points),
            bits(&b.animation.pose_at(t).points)
        );
    }
    let mut q = app.world_mut().query::<(&Leaf, &LeafState)>();
    for (leaf, state) in q.iter(app.world()) {
        assert_eq!(
            bits(&state.pose.points),
            bits(&loaded.leaves.leaves[leaf.index].animation.pose_at(t).points)
        );
    }
}

/// A leaf drawn in SVG (as a vector editor writes it, y down) reaches the leaves through the scene asset, read once
/// through the asset reader, and the leaves are those the CLI builds from the same files.
#[test]
fn a_scene_asset_reads_an_svg_leaf_as_the_cli_does() {
    let dir = asset_folder();
    let oak = leafsong::leaf::builtin("oak").unwrap();
    let path = |id: &str, range: (usize, usize)| {
        let d: Vec<String> = oak.points[range.0..range.1]
            .iter()
            .enumerate()
            .map(|(k, p)| format!("{} {} {}", if k == 0 { "M" } else { "L" }, p.x * 40.0, -p.y * 40.0))
            .collect();
        format!("  <path id=\"{id}\" d=\"{}\"/>\n", d.join(" "))
    };
    let mut svg = String::from("<svg xmlns=\"http://www.w3.org/2000/svg\">\n");
    if oak.parts.stalk.1 > oak.parts.stalk.0 {
        svg += &path("stalk", oak.parts.stalk);
    }
    svg += &path("midrib", oak.parts.midrib);
    svg += &path("margin", oak.parts.margin);
    svg += "</svg>\n";
    std::fs::write(dir.path().join("leaves/drawn.svg"), svg).unwrap();
    let text = ASSET_SCENE.replace("../leaves/mine.ron", "../leaves/drawn.svg");
    std::fs::write(dir.path().join("scenes/svg.ron"), &text).unwrap();
    let mut app = asset_app(dir.path());
    let handle: Handle<SceneAsset> = app.world().resource::<AssetServer>().load("scenes/svg.ron");
    app.insert_resource(LeafScene(handle.clone()));
    let loaded = step_until(&mut app, |app| app.world().contains_resource::<ActiveScene>());
    assert!(loaded, "the scene with an SVG leaf did not load in a minute");
    let scenes = dir.path().join("scenes");
    let direct = ActiveScene::build(&Scene::parse(&text, Path::new("x")).unwrap(), &scenes).unwrap();
    let loaded = app.world().resource::<ActiveScene>().clone();
    assert_eq!(loaded.leaves.leaves.len(), 3);
    let drawing = &loaded.leaves.leaves[0].drawing;
    assert_eq!(
        drawing.parts.margin.1 - drawing.parts.margin.0,
        oak.parts.margin.1 - oak.parts.margin.0
    );
    for (a, b) in loaded.leaves.leaves.iter().zip(&direct.leaves.leaves) {
        assert_eq!(a.drawing, b.drawing);
        assert_eq!(
            bits(&a.animation.pose_at(2.5).points),
            bits(&b.animation.pose_at(2.5).points)
        );
    }
}

#[test]
fn clips_drawings_and_analyses_load_as_assets() {
    let dir = asset_folder();
    let analysis = leafsong::audio::analyze_samples(
        &(0..22_050)
            .map(|i| if i % 5_512 < 64 { 0.8 } else { 0.0 })
            .collect::<Vec<f32>>(),
        22_050,
        &leafsong::audio::AnalysisParams::default(),
    )
    .unwrap();
    std::fs::write(dir.path().join("song.json"), serde_json::to_vec(&analysis).unwrap()).unwrap();
    let mut app = asset_app(dir.path());
    let server = app.world().resource::<AssetServer>().clone();
    let clip: Handle<ClipAsset> = server.load("clips/drift.ron");
    let leaf: Handle<LeafDrawingAsset> = server.load("leaves/mine.ron");
    let music: Handle<MusicAnalysisAsset> = server.load("song.json");
    let loaded = step_until(&mut app, |app| {
        let s = app.world().resource::<AssetServer>();
        [clip.id().untyped(), leaf.id().untyped(), music.id().untyped()]
            .iter()
            .all(|id| s.is_loaded(*id))
    });
    assert!(loaded, "assets not loaded in a minute");
    let world = app.world();
    assert_eq!(
        world.resource::<Assets<ClipAsset>>().get(&clip).unwrap().0.name,
        "none_drift"
    );
    let drawing = &world.resource::<Assets<LeafDrawingAsset>>().get(&leaf).unwrap().0;
    assert_eq!(drawing, &leafsong::leaf::builtin("oak").unwrap());
    assert_eq!(
        world.resource::<Assets<MusicAnalysisAsset>>().get(&music).unwrap().0,
        analysis
    );
}

#[test]
fn a_bad_scene_asset_names_its_file_line_and_column() {
    let dir = asset_folder();
    // A wrong type on line 3 (ron points just past the colon, column 10).
    std::fs::write(
        dir.path().join("scenes/bad.ron"),
        "(\n    fps: 30.0,\n    seed: \"seven\",\n)",
    )
    .unwrap();
    let mut app = asset_app(dir.path());
    let handle: Handle<SceneAsset> = app.world().resource::<AssetServer>().load("scenes/bad.ron");
    let text = load_error(&mut app, handle.id());
    assert!(text.contains("scenes/bad.ron:3:10:"), "{text}");
    // Nothing was spawned from it.
    app.insert_resource(LeafScene(handle));
    app.update();
    assert!(!app.world().contains_resource::<ActiveScene>());
}

#[test]
fn a_bad_file_a_scene_names_is_located_in_that_file() {
    let dir = asset_folder();
    let clip = std::fs::read_to_string(dir.path().join("clips/drift.ron")).unwrap();
    // Break the clip's second line.
    let mut lines: Vec<&str> = clip.lines().collect();
    lines[1] = "    name: 7,";
    std::fs::write(dir.path().join("clips/drift.ron"), lines.join("\n")).unwrap();
    std::fs::write(dir.path().join("bad.json"), "{\n  \"analyser_version\": \"one\"\n}").unwrap();
    let mut app = asset_app(dir.path());
    let server = app.world().resource::<AssetServer>().clone();
    let scene: Handle<SceneAsset> = server.load("scenes/falling.ron");
    let text = load_error(&mut app, scene.id());
    assert!(text.contains("clips/drift.ron:2:"), "{text}");
    let music: Handle<MusicAnalysisAsset> = server.load("bad.json");
    let text = load_error(&mut app, music.id());
    assert!(text.contains("bad.json:2:"), "{text}");
    // A semantic problem names the scene file and the field.
    std::fs::write(dir.path().join("scenes/zero.ron"), "(fps: 0.0)").unwrap();
    let zero: Handle<SceneAsset> = server.load("scenes/zero.ron");
    let text = load_error(&mut app, zero.id());
    assert!(
        text.contains("scenes/zero.ron") && text.contains("field `fps`"),
        "{text}"
    );
}

#[test]
fn a_scene_names_its_files_relative_to_itself_and_only_inside_the_asset_folder() {
    let dir = asset_folder();
    std::fs::create_dir_all(dir.path().join("music")).unwrap();
    common::test_song(&dir.path().join("music"), "song.wav", 4.0).unwrap();
    let with_music = |music: &str, example: &str| {
        ASSET_SCENE
            .replace("seed: 5,", &format!("seed: 5,\n    music: Some((path: \"{music}\")),"))
            .replace("../clips/drift.ron", example)
    };
    std::fs::write(
        dir.path().join("scenes/music.ron"),
        with_music("../music/song.wav", "../clips/drift.ron"),
    )
    .unwrap();
    std::fs::create_dir_all(dir.path().join("scenes/deeper")).unwrap();
    // The same files from one folder further down, through `.` and `..`.
    std::fs::write(
        dir.path().join("scenes/deeper/music.ron"),
        with_music("./../../music/song.wav", "../../clips/./drift.ron").replace("../leaves", "../../leaves"),
    )
    .unwrap();
    let mut app = asset_app(dir.path());
    let server = app.world().resource::<AssetServer>().clone();
    for name in ["scenes/music.ron", "scenes/deeper/music.ron"] {
        let handle: Handle<SceneAsset> = server.load(name);
        let loaded = step_until(&mut app, |app| {
            app.world().resource::<AssetServer>().is_loaded(handle.id())
                || matches!(
                    app.world().resource::<AssetServer>().load_state(handle.id()),
                    LoadState::Failed(_)
                )
        });
        assert!(loaded, "{name}: not loaded in a minute");
        let scenes = app.world().resource::<Assets<SceneAsset>>();
        let asset = scenes
            .get(&handle)
            .unwrap_or_else(|| panic!("{name}: {:?}", server.load_state(handle.id())));
        // The music as the asset server names it, for an audio backend to load; the leaves synced to it.
        assert_eq!(
            asset.handle.music.as_ref().map(|m| m.path.as_str()),
            Some("music/song.wav")
        );
        assert!(!asset.handle.leaves.beats.is_empty(), "{name}: synced to its music");
    }
    // Out of the asset folder: refused, naming the scene and the field.
    for (file, scene, field) in [
        (
            "scenes/out1.ron",
            with_music("../../song.wav", "../clips/drift.ron"),
            "music.path",
        ),
        (
            "scenes/out2.ron",
            with_music("../music/song.wav", "../../drift.ron"),
            "groups[0].example",
        ),
        (
            "scenes/out3.ron",
            with_music("/etc/song.wav", "../clips/drift.ron"),
            "music.path",
        ),
    ] {
        std::fs::write(dir.path().join(file), scene).unwrap();
        let handle: Handle<SceneAsset> = server.load(file);
        let text = load_error(&mut app, handle.id());
        assert!(
            text.contains(file)
                && text.contains(&format!("field `{field}`"))
                && text.contains("outside the asset folder"),
            "{text}"
        );
    }
}

/// The window plays a scene's music through bevy_audio: every bundled scene that names music must get it to
/// `LoadState::Loaded` from the crate's asset folder (the path rule of `plugin::assets`), with Bevy's unapproved-path
/// protection on.
#[cfg(feature = "window")]
#[test]
fn every_bundled_scenes_music_loads_as_an_audio_asset() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut app = asset_app(root);
    app.add_plugins(bevy::audio::AudioPlugin::default());
    let server = app.world().resource::<AssetServer>().clone();
    let mut names: Vec<String> = std::fs::read_dir(root.join("scenes"))
        .unwrap()
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n.ends_with(".ron"))
        .collect();
    names.sort();
    let mut with_music = 0;
    for name in &names {
        let scene: Handle<SceneAsset> = server.load(format!("scenes/{name}"));
        let done = step_until(&mut app, |app| {
            let s = app.world().resource::<AssetServer>();
            s.is_loaded(scene.id()) || matches!(s.load_state(scene.id()), LoadState::Failed(_))
        });
        assert!(done, "{name}: not loaded in a minute");
        let Some(asset) = app.world().resource::<Assets<SceneAsset>>().get(&scene) else {
            panic!("{name}: {:?}", server.load_state(scene.id()));
        };
        let Some(music) = asset.handle.music.clone() else {
            continue;
        };
        with_music += 1;
        let audio: Handle<bevy::audio::AudioSource> = server.load(music.path.clone());
        let loaded = step_until(&mut app, |app| {
            let s = app.world().resource::<AssetServer>();
            s.is_loaded(audio.id()) || matches!(s.load_state(audio.id()), LoadState::Failed(_))
        });
        assert!(
            loaded && server.is_loaded(audio.id()),
            "{name}: music {}: {:?}",
            music.path,
            server.load_state(audio.id())
        );
    }
    assert!(
        with_music >= 2,
        "the bundled scenes with music: {with_music} of {}",
        names.len()
    );
}

/// Hot reload (the `window` feature turns on Bevy's file watcher): editing the scene file replaces the leaves.
#[cfg(feature = "window")]
#[test]
fn editing_a_scene_file_reloads_its_leaves() {
    let dir = asset_folder();
    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins,
        AssetPlugin {
            file_path: dir.path().to_string_lossy().into_owned(),
            watch_for_changes_override: Some(true),
            ..default()
        },
        LeafSongPlugin,
    ));
    let handle: Handle<SceneAsset> = app.world().resource::<AssetServer>().load("scenes/falling.ron");
    app.insert_resource(LeafScene(handle));
    let count = |app: &App| app.world().get_resource::<ActiveScene>().map(|h| h.leaves.leaves.len());
    assert!(step_until(&mut app, |app| count(app) == Some(3)), "first load");
    std::fs::write(
        dir.path().join("scenes/falling.ron"),
        ASSET_SCENE.replace("count: 3", "count: 5"),
    )
    .unwrap();
    assert!(
        step_until(&mut app, |app| count(app) == Some(5)),
        "no reload after the edit"
    );
    // The emitters were rebuilt: five leaves scheduled.
    let mut q = app.world_mut().query::<&Emitter>();
    assert_eq!(q.iter(app.world()).map(|e| e.schedule.len()).sum::<usize>(), 5);
}

#[test]
fn the_video_and_the_runtime_show_the_same_leaves_frame_by_frame() {
    // The offline renderer evaluates each frame from its time alone (render farms split ranges); the runtime
    // steps the ECS. On the music-driven default scene (synced plans, spawning on beats, landing, fading and
    // despawning), both must show the same leaves with the same bits, sides and opacities at every frame.
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let scene = Scene::load(&base.join("music_dance.ron")).unwrap();
    let handle = ActiveScene::build(&scene, &base).unwrap();
    let leaves = handle.leaves.clone();
    let mut app = App::new();
    app.add_plugins((MinimalPlugins, LeafSongPlugin))
        .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(
            1.0 / scene.fps,
        )))
        .insert_resource(MusicClock::stepped())
        .insert_resource(handle);
    let frames = (scene.duration * scene.fps) as usize;
    let mut seen = 0;
    for k in 0..frames {
        app.update();
        let t = k as f64 / scene.fps;
        // Sprites carry no leaf index: both sides are matched by pose bits, unique per leaf and frame.
        let mut ecs: Vec<(Vec<u64>, bool, f64)> = app
            .world_mut()
            .query::<(&LeafState, &LeafShade)>()
            .iter(app.world())
            .map(|(s, shade)| (bits(&s.pose.points), shade.side == LeafSide::Back, s.opacity))
            .collect();
        let mut video: Vec<(Vec<u64>, bool, f64)> = leafsong::render::raster::sprites_at(&leaves, t)
            .iter()
            .map(|s| (bits(&s.pose.points), s.pose.flipped, s.opacity))
            .collect();
        ecs.sort_by(|a, b| a.0.cmp(&b.0));
        video.sort_by(|a, b| a.0.cmp(&b.0));
        assert_eq!(ecs.len(), video.len(), "frame {k}: leaves shown");
        for (e, v) in ecs.iter().zip(&video) {
            assert_eq!(e.0, v.0, "frame {k}: pose bits");
            assert_eq!(e.1, v.1, "frame {k}: side");
            assert!((e.2 - v.2).abs() < 1e-9, "frame {k}: opacity {} vs {}", e.2, v.2);
        }
        seen += video.len();
    }
    assert!(seen > 1000, "the scene shows leaves: {seen} leaf-frames");
}

// --- the clock, the wind and the messages on a game's clock ------------------------------------------------------

/// Two landing and fading groups and one that despawns, with no spawn near 2 s (so "2 s of time" counts the same
/// leaves whether the last update lands just before or just after it).
const PACE_SCENE: &str = r#"(
    fps: 30.0,
    duration: 8.0,
    seed: 21,
    groups: [
        (example: "flutter_gentle", leaf: "birch", count: 7, spawn: Rate(2.2), at_end: LandAndFade(0.5),
         spread: (2.0, 0.3), trend: (kind: Polyline, points: [(0.0, 0.0), (0.0, -2.5)])),
        (example: "tumble_steady", leaf: "maple", spawn: Times([0.3, 1.7, 2.9]), at_end: Despawn,
         trend: (kind: Polyline, points: [(4.0, 0.0), (4.5, -3.0)])),
        (example: "spiral_tight", leaf: "oak", count: 2, spawn: AtStart, at_end: LandAndFade(0.0),
         trend: (kind: Polyline, points: [(-4.0, 0.0), (-4.0, -2.0)])),
    ],
)"#;

/// How a test steps Bevy's clock: a fixed rate, or seeded irregular frame times.
#[derive(Clone, Copy, Debug)]
enum Pace {
    Hz(f64),
    /// Frame times between 3 and 50 ms from this seed.
    Irregular(u64),
}

impl Pace {
    /// The frame times of the first `n` updates after the first.
    fn deltas(self, n: usize) -> Vec<Duration> {
        match self {
            Pace::Hz(hz) => vec![Duration::from_secs_f64(1.0 / hz); n],
            Pace::Irregular(seed) => {
                // splitmix64: a seeded sequence, the same on every machine.
                let mut x = seed;
                (0..n)
                    .map(|_| {
                        x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
                        let mut z = x;
                        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
                        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
                        z ^= z >> 31;
                        Duration::from_micros(3_000 + z % 47_001)
                    })
                    .collect()
            }
        }
    }
}

/// Everything the plugin said, in order.
#[derive(Resource, Default, Debug)]
struct Heard {
    spawned: Vec<usize>,
    beats: Vec<(usize, f64, bool)>,
    downbeats: Vec<(usize, usize, f64)>,
    accents: Vec<(usize, usize, f64)>,
}

fn hear(
    mut heard: ResMut<Heard>,
    mut spawned: MessageReader<LeafSpawned>,
    mut beats: MessageReader<OnBeat>,
    mut downbeats: MessageReader<OnDownbeat>,
    mut accents: MessageReader<LeafAccent>,
) {
    heard.spawned.extend(spawned.read().map(|m| m.index));
    heard.beats.extend(beats.read().map(|m| (m.index, m.time, m.downbeat)));
    heard
        .downbeats
        .extend(downbeats.read().map(|m| (m.beat, m.bar, m.time)));
    heard
        .accents
        .extend(accents.read().map(|m| (m.index, m.accent, m.time)));
}

/// An app on the default clock (Bevy's virtual time), as a game builds it.
fn game_app(scene: &Scene, base: &Path) -> App {
    let mut app = App::new();
    app.add_plugins((MinimalPlugins, LeafSongPlugin))
        .insert_resource(ActiveScene::build(scene, base).unwrap())
        .init_resource::<Heard>()
        .add_systems(PostUpdate, hear);
    app
}

/// One update with Bevy's clock advanced by `delta` (the first update of an app advances it by nothing).
fn update_by(app: &mut App, delta: Duration) {
    app.insert_resource(TimeUpdateStrategy::ManualDuration(delta));
    app.update();
}

/// Checks the leaves against the core at `Time<Music>`'s time: the same leaves alive as the scene's own schedule
/// says, each posed as the frame layer poses it plus the wind's displacement from the history.
fn check_against_the_core(app: &mut App, leaves: &leafsong::scene::SceneLeaves, what: &str) -> (f64, usize) {
    let t = app.world().resource::<Time<Music>>().elapsed_secs_f64();
    assert_eq!(
        app.world().resource::<MusicClock>().now(),
        t,
        "{what}: the clock is Time<Music>"
    );
    let history = app.world().resource::<WindHistory>().clone();
    let expected = leafsong::frame::frame_at(leaves, t);
    let mut q = app.world_mut().query::<(&Leaf, &LeafState)>();
    let mut got: Vec<(usize, &LeafState)> = q.iter(app.world()).map(|(l, s)| (l.index, s)).collect();
    got.sort_by_key(|g| g.0);
    let alive: Vec<usize> = got.iter().map(|g| g.0).collect();
    let scheduled: Vec<usize> = expected.iter().map(|f| f.index).collect();
    assert_eq!(alive, scheduled, "{what}: leaves alive at t = {t}");
    for ((index, state), frame) in got.iter().zip(&expected) {
        let a = &leaves.leaves[*index].animation;
        let drift = history.displacement(a.start, t.min(a.end()));
        let close = |p: glam::DVec2, q: glam::DVec2| (p - q).length() < 1e-9;
        assert!(
            close(state.pose.origin, frame.pose.origin + drift),
            "{what}: leaf {index} at t = {t}: origin {} vs {}",
            state.pose.origin,
            frame.pose.origin + drift
        );
        assert_eq!(state.pose.points.len(), frame.pose.points.len());
        for (p, q) in state.pose.points.iter().zip(&frame.pose.points) {
            assert!(
                close(*p, *q + drift),
                "{what}: leaf {index} at t = {t}: point {p} vs {}",
                *q + drift
            );
        }
        assert!((state.opacity - frame.opacity).abs() < 1e-12);
    }
    (t, alive.len())
}

#[test]
fn the_scene_keeps_its_pace_at_any_frame_rate_with_the_wind_from_scene_time() {
    // Before the clock followed time, each update was a scene frame: after 2 s of a 144 Hz game the scene was at
    // 9.6 s (10 leaves out here and there at 30 Hz: 3), and the wind was a sum of one frame's push per update (one
    // frame too many at every rate, and 4.8 times too fast at 144 Hz). Both checks below fail on that.
    let scene = Scene::parse(PACE_SCENE, Path::new("pace.ron")).unwrap();
    let leaves = ActiveScene::build(&scene, Path::new(".")).unwrap().leaves;
    let mut out_at_two_seconds = Vec::new();
    for pace in [
        Pace::Hz(30.0),
        Pace::Hz(60.0),
        Pace::Hz(144.0),
        Pace::Irregular(7),
        Pace::Irregular(8),
    ] {
        let what = format!("{pace:?}");
        let mut app = game_app(&scene, Path::new("."));
        app.insert_resource(Wind(glam::DVec2::new(0.8, 0.25)));
        update_by(&mut app, Duration::ZERO);
        check_against_the_core(&mut app, &leaves, &what);
        let mut at_two = None;
        let mut changed = false;
        for delta in pace.deltas(2_000) {
            let before = app.world().resource::<Time<Virtual>>().elapsed();
            if before + delta > Duration::from_secs(2) && at_two.is_none() {
                // The last update at or before 2 s of Bevy time: the leaves out then.
                let n = app.world_mut().query::<&Leaf>().iter(app.world()).count();
                at_two = Some((n, app.world().resource::<Heard>().spawned.len()));
            }
            if !changed && app.world().resource::<MusicClock>().now() >= 1.2 {
                // The game turns the wind mid-run.
                app.insert_resource(Wind(glam::DVec2::new(-1.5, 0.0)));
                changed = true;
            }
            update_by(&mut app, delta);
            let (t, _) = check_against_the_core(&mut app, &leaves, &what);
            if t >= 4.0 {
                break;
            }
        }
        assert!(changed, "{what}: the wind changed");
        assert_eq!(app.world().resource::<WindHistory>().changes().len(), 2, "{what}");
        out_at_two_seconds.push((what, at_two.expect("ran past 2 s")));
    }
    // The same leaves out after 2 s of time, whatever the frame rate: the scene's own count by then.
    let spawned = leaves.leaves.iter().filter(|l| l.animation.start < 2.0).count();
    let alive = leafsong::frame::frame_at(&leaves, 1.95).len();
    assert!(spawned >= 8 && alive >= 5, "{spawned} spawned, {alive} alive");
    for (what, (n, spawns)) in &out_at_two_seconds {
        assert_eq!((*n, *spawns), (alive, spawned), "{what}: leaves out at 2 s");
    }
}

#[test]
fn a_seek_back_gives_the_drift_of_arriving_forward() {
    let scene = Scene::parse(PACE_SCENE, Path::new("pace.ron")).unwrap();
    let drifts = |app: &mut App| {
        let mut q = app.world_mut().query::<(&Leaf, &LeafState)>();
        let mut v: Vec<(usize, [u64; 2])> = q
            .iter(app.world())
            .map(|(l, s)| (l.index, [s.drift.x.to_bits(), s.drift.y.to_bits()]))
            .collect();
        v.sort();
        v
    };
    let run = || {
        let mut app = game_app(&scene, Path::new("."));
        app.insert_resource(Wind(glam::DVec2::new(1.0, 0.0)));
        update_by(&mut app, Duration::ZERO);
        for k in 0..150 {
            if k == 40 {
                app.insert_resource(Wind(glam::DVec2::new(-0.5, 0.5)));
            }
            update_by(&mut app, Duration::from_millis(20));
        }
        app.world_mut().resource_mut::<MusicClock>().seek(1.5);
        update_by(&mut app, Duration::from_millis(20));
        let t = app.world().resource::<MusicClock>().now();
        (t, drifts(&mut app))
    };
    let (t, back) = run();
    assert_eq!(t, 1.5);
    // Forward: the same history, stepped to 1.5 s.
    let mut app = game_app(&scene, Path::new("."));
    app.insert_resource(Wind(glam::DVec2::new(1.0, 0.0)));
    update_by(&mut app, Duration::ZERO);
    for k in 0..75 {
        if k == 40 {
            app.insert_resource(Wind(glam::DVec2::new(-0.5, 0.5)));
        }
        update_by(&mut app, Duration::from_millis(20));
    }
    assert_eq!(app.world().resource::<MusicClock>().now(), 1.5);
    let forward = drifts(&mut app);
    assert!(
        forward.len() >= 3 && forward.iter().any(|(_, d)| d != &[0, 0]),
        "{forward:?}"
    );
    assert_eq!(back, forward);
}

#[test]
fn virtual_time_pause_and_speed_move_the_scene_and_an_audio_position_drives_it() {
    let scene = Scene::parse(PACE_SCENE, Path::new("pace.ron")).unwrap();
    let mut app = game_app(&scene, Path::new("."));
    let now = |app: &App| app.world().resource::<MusicClock>().now();
    let step = Duration::from_millis(100);
    update_by(&mut app, Duration::ZERO);
    update_by(&mut app, step);
    assert_eq!(now(&app), 0.1);
    // Bevy's pause and relative speed act on the scene.
    app.world_mut().resource_mut::<Time<Virtual>>().pause();
    update_by(&mut app, step);
    assert_eq!(now(&app), 0.1);
    app.world_mut().resource_mut::<Time<Virtual>>().unpause();
    app.world_mut().resource_mut::<Time<Virtual>>().set_relative_speed(2.0);
    update_by(&mut app, step);
    assert!((now(&app) - 0.3).abs() < 1e-9, "{}", now(&app));
    // And so do the clock's own.
    app.world_mut().resource_mut::<MusicClock>().set_speed(0.5).unwrap();
    update_by(&mut app, step);
    assert!((now(&app) - 0.4).abs() < 1e-9, "{}", now(&app));
    // A backend's audio position, with the device latency, is the time while it is set.
    {
        let mut clock = app.world_mut().resource_mut::<MusicClock>();
        clock.latency = 0.05;
        clock.set_audio_position(2.0).unwrap();
    }
    update_by(&mut app, step);
    assert!((now(&app) - 2.05).abs() < 1e-9, "{}", now(&app));
    assert_eq!(app.world().resource::<Time<Music>>().elapsed_secs_f64(), now(&app));
    app.world_mut().resource_mut::<MusicClock>().clear_audio_position();
    update_by(&mut app, step);
    assert!((now(&app) - 2.15).abs() < 1e-9, "{}", now(&app));
    let leaves = app.world().resource::<ActiveScene>().leaves.clone();
    check_against_the_core(&mut app, &leaves, "after the audio");
}

/// A short scene on the bundled song's known grid (112 BPM, 4 beats a bar), leaves spawned and synced on the beats.
const BEAT_SCENE: &str = r#"(
    fps: 30.0,
    duration: 8.0,
    seed: 4,
    music: Some((
        path: "../assets/music/falling_light.ogg",
        tempo: Some((112.0, 0.0)),
        bar: Some((4, 0)),
    )),
    groups: [
        (example: "flutter_swoop", leaf: "maple", spawn: Beats(every: 3), count: 1, at_end: LandAndFade(0.5),
         trend: (kind: Polyline, points: [(0.0, 4.0), (2.0, -14.0)])),
    ],
)"#;

#[test]
fn beats_downbeats_and_accents_arrive_once_in_order_at_any_frame_rate() {
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let scene = Scene::parse(BEAT_SCENE, &base.join("beats.ron")).unwrap();
    let handle = ActiveScene::build(&scene, &base).unwrap();
    let beats = &handle.leaves.beats;
    assert!(beats.len() > 20 && beats.iter().filter(|b| b.downbeat()).count() > 5);
    // Runs to 6 s; with `seek`, seeks from the first update at or past `.0` to `.1`, and tells how many beats
    // had been heard then.
    let run = |pace: Pace, seek: Option<(f64, f64)>| {
        let mut app = game_app(&scene, &base);
        update_by(&mut app, Duration::ZERO);
        let mut heard_at_seek = None;
        for delta in pace.deltas(10_000) {
            update_by(&mut app, delta);
            let t = app.world().resource::<MusicClock>().now();
            if let Some((at, to)) = seek
                && heard_at_seek.is_none()
                && t >= at
            {
                app.world_mut().resource_mut::<MusicClock>().seek(to);
                heard_at_seek = Some(app.world().resource::<Heard>().beats.len());
            } else if t >= 6.0 {
                break;
            }
        }
        let t = app.world().resource::<MusicClock>().now();
        let heard = std::mem::take(&mut *app.world_mut().resource_mut::<Heard>());
        (heard, t, heard_at_seek)
    };
    let (slow, t30, _) = run(Pace::Hz(30.0), None);
    let (fast, t144, _) = run(Pace::Hz(144.0), None);
    let (rough, _, _) = run(Pace::Irregular(3), None);
    // Every beat from 0 up to the end, once, in order; a downbeat every fourth beat (the `bar` override).
    let upto = t30.min(t144);
    let keep = |v: &[(usize, f64, bool)]| v.iter().copied().filter(|b| b.1 <= upto).collect::<Vec<_>>();
    let expected: Vec<(usize, f64, bool)> = beats
        .iter()
        .enumerate()
        .filter(|(_, b)| (0.0..=upto).contains(&b.time))
        .map(|(i, b)| (i, b.time, b.downbeat()))
        .collect();
    assert!(expected.len() > 10);
    assert_eq!(keep(&slow.beats), expected);
    assert_eq!(keep(&fast.beats), expected);
    assert_eq!(keep(&rough.beats), expected);
    assert!(expected.iter().all(|b| b.2 == (b.0 % 4 == 0)));
    let bars: Vec<usize> = slow.downbeats.iter().map(|d| d.1).collect();
    assert_eq!(bars, (0..bars.len()).collect::<Vec<_>>());
    assert_eq!(slow.downbeats.len(), slow.beats.iter().filter(|b| b.2).count());
    // The leaves' accents: the same ones in the same order at every rate, each at its planned time, each once.
    let keep = |v: &[(usize, usize, f64)]| v.iter().copied().filter(|a| a.2 <= upto).collect::<Vec<_>>();
    assert_eq!(keep(&slow.accents), keep(&fast.accents));
    assert_eq!(keep(&slow.accents), keep(&rough.accents));
    assert!(keep(&slow.accents).len() > 3, "{:?}", slow.accents);
    assert!(slow.accents.windows(2).all(|w| w[0].2 <= w[1].2), "in time order");
    for &(index, k, time) in &slow.accents {
        assert_eq!(
            leafsong::frame::accents(&handle.leaves.leaves[index].animation)[k],
            time
        );
    }
    let mut once = slow.accents.clone();
    once.sort_by_key(|a| (a.0, a.1));
    once.dedup_by(|a, b| (a.0, a.1) == (b.0, b.1));
    assert_eq!(once.len(), slow.accents.len(), "no accent twice");
    assert_eq!(slow.spawned, fast.spawned);
    // A seek back from 4 s to 1 s: the beats up to 4 s, then those from 1 s on again as the clock crosses them.
    let (sought, _, at_seek) = run(Pace::Hz(144.0), Some((4.0, 1.0)));
    let at_seek = at_seek.expect("sought");
    let before = &sought.beats[..at_seek];
    assert_eq!(
        before,
        &expected.iter().copied().filter(|b| b.1 <= 4.01).collect::<Vec<_>>()[..]
    );
    let again: Vec<_> = beats
        .iter()
        .enumerate()
        .filter(|(_, b)| b.time >= 1.0 && b.time <= 6.0)
        .map(|(i, b)| (i, b.time, b.downbeat()))
        .collect();
    let after: Vec<_> = sought.beats[at_seek..].iter().copied().filter(|b| b.1 <= 6.0).collect();
    assert_eq!(after, again);
}

#[test]
fn components_and_resources_are_registered_for_reflection() {
    use bevy::ecs::reflect::{ReflectComponent, ReflectResource};
    use std::any::TypeId;
    let mut app = app(SCENE);
    app.update();
    let registry = app.world().resource::<AppTypeRegistry>().read();
    let has = |id: TypeId, name: &str, component: bool| {
        let r = registry.get(id).unwrap_or_else(|| panic!("{name} is not registered"));
        if component {
            assert!(r.data::<ReflectComponent>().is_some(), "{name}: ReflectComponent");
        } else {
            assert!(r.data::<ReflectResource>().is_some(), "{name}: ReflectResource");
        }
    };
    has(TypeId::of::<Leaf>(), "Leaf", true);
    has(TypeId::of::<LeafState>(), "LeafState", true);
    has(TypeId::of::<LeafShade>(), "LeafShade", true);
    has(TypeId::of::<Emitter>(), "Emitter", true);
    has(TypeId::of::<MusicClock>(), "MusicClock", false);
    has(TypeId::of::<Time<Music>>(), "Time<Music>", false);
    has(TypeId::of::<Wind>(), "Wind", false);
    has(TypeId::of::<WindHistory>(), "WindHistory", false);
    has(TypeId::of::<PoseDetail>(), "PoseDetail", false);
    has(TypeId::of::<LeafTransforms>(), "LeafTransforms", false);
    has(TypeId::of::<ActiveScene>(), "ActiveScene", false);
}

/// Everything of a leaf's life the plugin said, in order: accents, landings (where) and departures.
#[derive(Resource, Default, Debug, PartialEq)]
struct Lives {
    accents: Vec<(usize, usize, u64)>,
    landed: Vec<(usize, glam::DVec2)>,
    gone: Vec<usize>,
}

fn note_lives(
    mut lives: ResMut<Lives>,
    mut accents: MessageReader<LeafAccent>,
    mut landed: MessageReader<LeafLanded>,
    mut gone: MessageReader<LeafDespawned>,
) {
    lives
        .accents
        .extend(accents.read().map(|m| (m.index, m.accent, m.time.to_bits())));
    lives.landed.extend(landed.read().map(|m| (m.index, m.at)));
    lives.gone.extend(gone.read().map(|m| m.index));
}

#[test]
fn with_the_gpu_placing_the_leaves_the_cpu_steps_the_same_lives() {
    // `PoseDetail::Gpu` poses nothing per frame on the CPU (the window feature's compute pass places the leaves);
    // the lives must not change: the same leaves alive, landed and fading at every update, the same accents,
    // landings (where) and departures, at irregular frame times under a wind that changes.
    let scene = Scene::parse(PACE_SCENE, Path::new("pace.ron")).unwrap();
    let run = |detail: PoseDetail, transforms: LeafTransforms| {
        let mut app = game_app(&scene, Path::new("."));
        app.insert_resource(detail)
            .insert_resource(transforms)
            .init_resource::<Lives>()
            .add_systems(PostUpdate, note_lives);
        app.insert_resource(Wind(glam::DVec2::new(0.4, 0.1)));
        update_by(&mut app, Duration::ZERO);
        let mut states = Vec::new();
        for (k, delta) in Pace::Irregular(11).deltas(400).into_iter().enumerate() {
            if k == 120 {
                app.insert_resource(Wind(glam::DVec2::new(-0.3, 0.0)));
            }
            update_by(&mut app, delta);
            let mut q = app.world_mut().query::<(&Leaf, &LeafState)>();
            let mut now: Vec<(usize, bool, u64)> = q
                .iter(app.world())
                .map(|(l, s)| (l.index, s.landed, s.opacity.to_bits()))
                .collect();
            now.sort_unstable();
            states.push(now);
        }
        (states, app.world_mut().remove_resource::<Lives>().unwrap())
    };
    let (cpu_states, cpu) = run(PoseDetail::Placement, LeafTransforms::Off);
    assert!(
        cpu.accents.len() >= 5 && cpu.landed.len() >= 5 && cpu.gone.len() >= 5,
        "accents {}, landed {}, gone {}",
        cpu.accents.len(),
        cpu.landed.len(),
        cpu.gone.len()
    );
    for transforms in [LeafTransforms::Off, LeafTransforms::Follow] {
        let (gpu_states, gpu) = run(PoseDetail::Gpu, transforms);
        assert_eq!(
            gpu_states, cpu_states,
            "{transforms:?}: leaves alive, landed and fading"
        );
        assert_eq!(gpu, cpu, "{transforms:?}: accents, landings and departures");
    }
}
