//! Steps a scene headless (MinimalPlugins + LeafSongPlugin, one update per scene frame: `MusicClock::stepped`) and
//! prints what happened: leaves out over time, landings, despawns, back-side frames, time per frame.
//!
//! `cargo run --release --example headless [SCENE]` (default `scenes/calm_drift.ron`).

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use leafsong::plugin::{ActiveScene, Leaf, LeafDespawned, LeafLanded, LeafShade, LeafSide, LeafSongPlugin, MusicClock};
use leafsong::scene::Scene;

/// What the run saw.
#[derive(Resource, Default)]
struct Stats {
    landed: usize,
    despawned: usize,
    most: usize,
    leaf_frames: usize,
    back_frames: usize,
}

fn observe(
    mut stats: ResMut<Stats>,
    mut landed: MessageReader<LeafLanded>,
    mut gone: MessageReader<LeafDespawned>,
    leaves: Query<&LeafShade, With<Leaf>>,
) {
    stats.landed += landed.read().count();
    stats.despawned += gone.read().count();
    let alive = leaves.iter().count();
    stats.most = stats.most.max(alive);
    stats.leaf_frames += alive;
    stats.back_frames += leaves.iter().filter(|s| s.side == LeafSide::Back).count();
}

fn main() -> ExitCode {
    let path: PathBuf = std::env::args().nth(1).map_or_else(
        || Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/calm_drift.ron"),
        PathBuf::from,
    );
    let scene = match Scene::load(&path) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    let base = path.parent().unwrap_or(Path::new("."));
    let t = Instant::now();
    let handle = match ActiveScene::build(&scene, base) {
        Ok(h) => h,
        Err(e) => {
            eprintln!("{}: {e}", path.display());
            return ExitCode::from(2);
        }
    };
    println!(
        "{}: {} leaves built in {:.2} s",
        path.display(),
        handle.leaves.leaves.len(),
        t.elapsed().as_secs_f64()
    );
    let frames = (scene.duration * scene.fps).round() as usize;
    let mut app = App::new();
    app.add_plugins((MinimalPlugins, LeafSongPlugin))
        .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(
            1.0 / scene.fps,
        )))
        .insert_resource(MusicClock::stepped())
        .insert_resource(handle)
        .init_resource::<Stats>()
        .add_systems(PostUpdate, observe);
    let t = Instant::now();
    for frame in 0..frames {
        app.update();
        if frame % (scene.fps as usize * 4).max(1) == 0 {
            let alive = app.world_mut().query::<&Leaf>().iter(app.world()).count();
            let now = app.world().resource::<MusicClock>().now();
            println!("  t = {now:6.2} s: {alive} leaves");
        }
    }
    let per_frame = t.elapsed().as_secs_f64() * 1e3 / frames.max(1) as f64;
    let s = app.world().resource::<Stats>();
    println!(
        "{frames} frames at {} fps: at most {} leaves at once, {} landed, {} despawned, back side shown in {:.1}% of \
         leaf frames, {per_frame:.3} ms per frame",
        scene.fps,
        s.most,
        s.landed,
        s.despawned,
        100.0 * s.back_frames as f64 / s.leaf_frames.max(1) as f64
    );
    ExitCode::SUCCESS
}
