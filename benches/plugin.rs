//! 100,000 leaves stepped headless (MinimalPlugins + LeafSongPlugin): milliseconds per frame once every leaf is out,
//! and bytes per leaf (the leaf entity's components and pose buffer, and the scene's own data per leaf), for
//! docs/benchmarks.md. Run: `cargo bench --bench plugin` (set `LEAVES=N` for another count, `DETAIL=placement` or
//! `DETAIL=points` for one pose detail).
//!
//! Planning 100,000 trajectories would take minutes, so 500 leaves are planned and each is used 200 times; the
//! runtime's work per leaf (one `pose_into` over the leaf's plan and posture fit) is the same either way.

use std::path::Path;
use std::time::{Duration, Instant};

use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use leafsong::anim::{KeyBlend, LeafPose};
use leafsong::frame::LeafCursor;
use leafsong::plugin::{ActiveScene, Leaf, LeafShade, LeafSongPlugin, LeafState, PoseDetail};
use leafsong::scene::{Scene, SceneLeaves};

const SCENE: &str = include_str!("../tests/common/dense_500.ron");

/// Resident memory of this process, bytes (Linux; 0 elsewhere).
fn rss() -> usize {
    std::fs::read_to_string("/proc/self/statm")
        .ok()
        .and_then(|s| s.split_whitespace().nth(1).and_then(|p| p.parse::<usize>().ok()))
        .map_or(0, |pages| pages * 4096)
}

fn main() {
    let n: usize = std::env::var("LEAVES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(100_000);
    let mut scene = Scene::parse(SCENE, Path::new("bench.ron")).expect("bench scene parses");
    // A game's update rate: the plugin steps a 60 fps scene.
    scene.fps = 60.0;
    let planned = SceneLeaves::build(&scene, Path::new(".")).expect("bench scene builds");
    let min_end = planned
        .leaves
        .iter()
        .map(|l| l.animation.end())
        .fold(f64::INFINITY, f64::min);
    let leaves = planned.repeated(n);
    let scene_bytes = leaves.bytes_per_leaf();
    // The same work outside Bevy, on one thread: what the ECS adds on top.
    let t = Instant::now();
    let mut pose = LeafPose {
        t: 0.0,
        origin: glam::DVec2::ZERO,
        points: Vec::new(),
        flipped: false,
        unit: 0,
    };
    let mut sink = 0.0;
    for l in &leaves.leaves {
        l.animation.pose_into(0.5, &mut pose);
        sink += pose.points[0].x;
    }
    let core_ms = t.elapsed().as_secs_f64() * 1e3;
    let t = Instant::now();
    for l in &leaves.leaves {
        l.animation.place_into(0.5, &mut pose);
        sink += pose.origin.x;
    }
    let place_ms = t.elapsed().as_secs_f64() * 1e3;
    // Stepped as the runtime steps them: a cursor per leaf, one frame after the last (its unit cached).
    let mut cursors: Vec<LeafCursor> = leaves.leaves.iter().map(|_| LeafCursor::new()).collect();
    let mut blend = KeyBlend::default();
    for (l, c) in leaves.leaves.iter().zip(&mut cursors) {
        c.pose(&l.animation, 0.5, &mut pose, &mut blend, false);
    }
    // `STEPS=N` steps N frames (for a profile of the core alone), timed per frame.
    let steps: usize = std::env::var("STEPS").ok().and_then(|v| v.parse().ok()).unwrap_or(1);
    let t = Instant::now();
    for k in 1..=steps {
        for (l, c) in leaves.leaves.iter().zip(&mut cursors) {
            c.pose(&l.animation, 0.5 + k as f64 / 60.0, &mut pose, &mut blend, false);
            sink += pose.origin.x;
        }
    }
    let stepped_ms = t.elapsed().as_secs_f64() * 1e3 / steps as f64;
    std::hint::black_box(sink);
    println!(
        "plugin: one thread, no ECS, per frame: the poses alone {core_ms:.2} ms, the placements alone {place_ms:.2} ms, \
         the placements stepped with a cursor {stepped_ms:.2} ms"
    );
    // Stepping (placement: time, origin, side, lifecycle) and stepping with every point of every leaf.
    // `DETAIL=placement` or `DETAIL=points` times one of them alone (for a profile).
    let only = std::env::var("DETAIL").unwrap_or_default().to_lowercase();
    for detail in [PoseDetail::Placement, PoseDetail::Points] {
        if only.is_empty() || format!("{detail:?}").to_lowercase() == only {
            step(&scene, &leaves, detail, min_end, scene_bytes);
        }
    }
}

fn step(scene: &Scene, leaves: &SceneLeaves, detail: PoseDetail, min_end: f64, scene_bytes: f64) {
    let n = leaves.leaves.len();
    let cores = std::thread::available_parallelism().map_or(1, |c| c.get());
    let mut app = App::new();
    // A headless app given every core for systems: Bevy's default keeps a quarter each for IO and async tasks,
    // which on two cores leaves one compute thread.
    let mut options = TaskPoolOptions::default();
    options.compute.min_threads = cores;
    let pools = TaskPoolPlugin {
        task_pool_options: options,
    };
    app.add_plugins((MinimalPlugins.set(pools), LeafSongPlugin))
        .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(1.0 / 60.0)))
        .insert_resource(detail)
        .insert_resource(ActiveScene::new(scene, leaves.clone()));
    let before = rss();
    // The first frame spawns every leaf.
    let t0 = Instant::now();
    app.update();
    let spawn = t0.elapsed();
    let alive = app.world_mut().query::<&Leaf>().iter(app.world()).count();
    assert_eq!(alive, n, "every leaf is out after the first frame");
    for _ in 0..10 {
        app.update();
    }
    let grown = rss().saturating_sub(before);
    let frames = 120;
    assert!(
        (frames + 11) as f64 / 60.0 < min_end,
        "leaves land before the timed frames end"
    );
    let mut times = Vec::with_capacity(frames);
    for _ in 0..frames {
        let t = Instant::now();
        app.update();
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    times.sort_by(f64::total_cmp);
    let mean = times.iter().sum::<f64>() / frames as f64;
    let points = app
        .world_mut()
        .query::<&LeafState>()
        .iter(app.world())
        .map(|s| s.pose.points.capacity())
        .sum::<usize>() as f64
        / n as f64;
    let component_bytes = std::mem::size_of::<Leaf>()
        + std::mem::size_of::<LeafState>()
        + std::mem::size_of::<LeafCursor>()
        + std::mem::size_of::<LeafShade>()
        + std::mem::size_of::<Transform>()
        + std::mem::size_of::<Entity>();
    let pose_bytes = points * std::mem::size_of::<glam::DVec2>() as f64;
    println!("plugin: PoseDetail::{detail:?}");
    println!(
        "plugin: {n} leaves, {} threads, first frame (spawning) {:.1} ms",
        bevy::tasks::ComputeTaskPool::get().thread_num(),
        spawn.as_secs_f64() * 1e3
    );
    println!(
        "plugin: frame time over {frames} frames: mean {mean:.2} ms, median {:.2} ms, p95 {:.2} ms, max {:.2} ms",
        times[frames / 2],
        times[frames * 95 / 100],
        times[frames - 1]
    );
    println!(
        "plugin: bytes per leaf: entity components {component_bytes} + pose points {pose_bytes:.0} ({points:.0} points \
         x {}) = {:.0}; scene data (instance, plan and trend) {:.0}; resident growth on spawning {:.0}",
        std::mem::size_of::<glam::DVec2>(),
        component_bytes as f64 + pose_bytes,
        scene_bytes,
        grown as f64 / n as f64
    );
}
