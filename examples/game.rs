//! The plugin inside a game that has its own camera and entities: a basket the game sweeps from side to side
//! catches leaves that land in it, and the game steers the wind in gusts. The scene is an asset
//! (`scenes/calm_drift.ron`); with the `window` feature the game draws its own camera and basket and the plugin
//! draws the leaves; without it the same game runs headless for 20 seconds of scene time and prints the score.
//!
//! `cargo run --release --example game` (headless) or `cargo run --release --features window --example game`.

use bevy::prelude::*;
use leafsong::plugin::{Leaf, LeafLanded, LeafScene, LeafSongPlugin, LeafState, MusicClock, SceneAsset, Wind};

/// The game's own entity: catches leaves that land within `reach` of it.
#[derive(Component)]
struct Basket {
    reach: f32,
}

/// The game's score.
#[derive(Resource, Default)]
struct Score {
    caught: usize,
    missed: usize,
}

fn setup(mut commands: Commands, server: Res<AssetServer>) {
    let scene: Handle<SceneAsset> = server.load("scenes/calm_drift.ron");
    commands.insert_resource(LeafScene(scene));
    commands.spawn((Basket { reach: 2.0 }, Transform::from_xyz(0.0, -12.0, 1.0)));
}

/// The game blows the wind in gusts and runs its basket toward the lowest falling leaf; the plugin moves the leaves.
fn play(
    clock: Res<MusicClock>,
    time: Res<Time>,
    mut wind: ResMut<Wind>,
    leaves: Query<&LeafState, With<Leaf>>,
    mut baskets: Query<&mut Transform, With<Basket>>,
) {
    let t = clock.now();
    wind.0 = glam::DVec2::new(1.5 * (t * 0.7).sin(), 0.0);
    let lowest = leaves
        .iter()
        .filter(|s| !s.landed())
        .min_by(|a, b| a.pose.origin.y.total_cmp(&b.pose.origin.y));
    let Some(target) = lowest.map(|s| s.pose.origin.x as f32) else {
        return;
    };
    let step = 5.0 * time.delta_secs();
    for mut at in &mut baskets {
        at.translation.x += (target - at.translation.x).clamp(-step, step);
    }
}

fn catch(mut landed: MessageReader<LeafLanded>, baskets: Query<(&Transform, &Basket)>, mut score: ResMut<Score>) {
    for leaf in landed.read() {
        let caught = baskets
            .iter()
            .any(|(at, b)| (leaf.at.x as f32 - at.translation.x).abs() <= b.reach);
        if caught {
            score.caught += 1;
        } else {
            score.missed += 1;
        }
    }
}

fn main() {
    let mut app = App::new();
    let assets = AssetPlugin {
        // The crate's folder: the scene in scenes/ names its music in assets/ (paths relative to the scene file).
        file_path: env!("CARGO_MANIFEST_DIR").into(),
        ..default()
    };
    add_platform(&mut app, assets);
    app.add_plugins(LeafSongPlugin)
        .init_resource::<Score>()
        .add_systems(Startup, setup)
        .add_systems(
            Update,
            (play, catch).chain().after(leafsong::plugin::LeafSongSet::Lifecycle),
        );
    app.run();
}

#[cfg(not(feature = "window"))]
fn add_platform(app: &mut App, assets: AssetPlugin) {
    use bevy::app::ScheduleRunnerPlugin;
    use std::time::Duration;
    // Bevy's clock steps a 30th of a second per update, as fast as the machine goes.
    app.add_plugins((
        MinimalPlugins.set(ScheduleRunnerPlugin::run_loop(Duration::ZERO)),
        assets,
    ))
    .insert_resource(bevy::time::TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(
        1.0 / 30.0,
    )))
    .add_systems(Last, finish_headless);
}

/// Headless, the game ends after 20 s of scene time.
#[cfg(not(feature = "window"))]
fn finish_headless(clock: Res<MusicClock>, score: Res<Score>, mut exit: MessageWriter<AppExit>) {
    if clock.now() >= 20.0 {
        println!(
            "20 s of calm_drift: the basket caught {} leaves, {} landed elsewhere",
            score.caught, score.missed
        );
        exit.write(AppExit::Success);
    }
}

#[cfg(feature = "window")]
fn add_platform(app: &mut App, assets: AssetPlugin) {
    use leafsong::plugin::window::LeafSongWindowPlugin;
    app.add_plugins((
        DefaultPlugins.set(assets),
        // The game has its own camera, so the plugin only draws leaves and plays music.
        LeafSongWindowPlugin { camera: false },
    ))
    .add_systems(Startup, game_camera)
    .add_systems(Update, (dress_baskets, show_score));
}

#[cfg(feature = "window")]
fn game_camera(mut commands: Commands) {
    use bevy::camera::ScalingMode;
    commands.spawn((
        Camera2d,
        Projection::Orthographic(OrthographicProjection {
            scaling_mode: ScalingMode::FixedVertical { viewport_height: 30.0 },
            ..OrthographicProjection::default_2d()
        }),
        Transform::from_xyz(0.0, -4.0, 0.0),
    ));
}

/// Gives the game's baskets a shape once they exist.
#[cfg(feature = "window")]
fn dress_baskets(
    mut commands: Commands,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<ColorMaterial>>,
    baskets: Query<(Entity, &Basket), Without<Mesh2d>>,
) {
    for (entity, basket) in &baskets {
        let mesh = meshes.add(Rectangle::new(2.0 * basket.reach, 0.8));
        let material = materials.add(Color::srgb(0.55, 0.35, 0.2));
        commands.entity(entity).insert((Mesh2d(mesh), MeshMaterial2d(material)));
    }
}

#[cfg(feature = "window")]
fn show_score(score: Res<Score>, mut windows: Query<&mut Window>) {
    if score.is_changed() {
        for mut w in &mut windows {
            w.title = format!("leafsong game: caught {}, missed {}", score.caught, score.missed);
        }
    }
}
