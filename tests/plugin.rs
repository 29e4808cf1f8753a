//! The Bevy plugin, headless: an app stepped frame by frame poses every leaf exactly as `Animation::pose_at` at
//! t = frame / fps, lands and despawns leaves with messages, follows the wind, and is deterministic.

use std::path::Path;

use bevy::prelude::*;
use leafsong::plugin::{Leaf, LeafDespawned, LeafLanded, LeafSongPlugin, LeafState, MusicClock, SceneHandle, Wind};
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
    app.add_plugins((MinimalPlugins, LeafSongPlugin))
        .insert_resource(SceneHandle::build(&scene, Path::new(".")).unwrap())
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
    let handle = app.world().resource::<SceneHandle>().clone();
    let mut max_alive = 0;
    for frame in 0..24 * 12 {
        app.update();
        let t = frame as f64 / 24.0;
        assert_eq!(app.world().resource::<MusicClock>().now(), t);
        let mut q = app.world_mut().query::<(&Leaf, &LeafState, &Transform)>();
        let mut alive = 0;
        for (leaf, state, transform) in q.iter(app.world()) {
            alive += 1;
            let anim = &handle.leaves.leaves[leaf.index].animation;
            let expected = anim.pose_at(t);
            assert_eq!(
                state.pose.points, expected.points,
                "leaf {} at frame {frame}",
                leaf.index
            );
            assert_eq!(transform.translation.x, expected.origin.x as f32);
        }
        max_alive = max_alive.max(alive);
    }
    let counts = app.world().resource::<Counts>();
    let (landed, despawned) = (counts.landed, counts.despawned);
    assert_eq!(max_alive, 5);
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
    // Leaf 0 has been pushed on all 48 frames (0 to 47) at 2 units/s.
    assert!(
        (b[0].1 - a[0].1 - 2.0 * 48.0 / 24.0).abs() < 1e-9,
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
