//! A window of falling leaves: a scene from `scenes/` (default `calm_drift.ron`) drawn by the plugin as one Mesh2d,
//! its music played with bevy_audio. Edit the scene file while it runs and the leaves follow (hot reload).
//!
//! `cargo run --release --features window --example autumn [SCENE_NAME]`
//!
//! Smoke test: `LEAFSONG_SMOKE=shot.png` waits until leaves are out (`LEAFSONG_SMOKE_AT`, default 8 s of scene
//! time), freezes the clock, takes a screenshot with Bevy's Screenshot API, checks that leaf-coloured pixels lie
//! where the leaves are and background pixels elsewhere, saves the picture and exits (code 0 on success, 1 not).

use std::path::PathBuf;

use bevy::prelude::*;
use bevy::render::view::screenshot::{Screenshot, ScreenshotCaptured};
use bevy::window::WindowResolution;
use leafsong::plugin::window::LeafSongWindowPlugin;
use leafsong::plugin::{Leaf, LeafScene, LeafShade, LeafSongPlugin, LeafState, MusicClock, SceneAsset, SceneHandle};

/// Leaves expected on screen when the smoke screenshot was asked for: pixel boxes and colours.
#[derive(Resource)]
struct Smoke {
    path: PathBuf,
    at: f64,
    asked: bool,
    expected: Vec<([f32; 4], (u8, u8, u8))>,
    background: (u8, u8, u8),
}

fn main() {
    let name = std::env::args().nth(1).unwrap_or_else(|| "calm_drift.ron".into());
    // The asset folder is the crate's, so a scene in scenes/ reaches the music in assets/ (scene paths are relative
    // to the scene file, and confined to the asset folder).
    let root = env!("CARGO_MANIFEST_DIR");
    // The window starts at the scene's canvas size (read here once; the plugin refits the camera on every load).
    let size = leafsong::scene::Scene::load(&PathBuf::from(root).join("scenes").join(&name))
        .map(|s| s.canvas.size)
        .unwrap_or((1280, 720));
    let mut app = App::new();
    app.add_plugins((
        DefaultPlugins
            .set(AssetPlugin {
                file_path: root.into(),
                // Hot reload: the file watcher reloads the scene when its file changes.
                watch_for_changes_override: Some(true),
                ..default()
            })
            .set(WindowPlugin {
                primary_window: Some(Window {
                    title: format!("leafsong: {name}"),
                    resolution: WindowResolution::new(size.0, size.1),
                    ..default()
                }),
                ..default()
            }),
        LeafSongPlugin,
        LeafSongWindowPlugin::default(),
    ));
    let scene: Handle<SceneAsset> = app.world().resource::<AssetServer>().load(format!("scenes/{name}"));
    app.insert_resource(LeafScene(scene));
    if let Some(path) = std::env::var_os("LEAFSONG_SMOKE") {
        let at = std::env::var("LEAFSONG_SMOKE_AT")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(8.0);
        app.insert_resource(Smoke {
            path: path.into(),
            at,
            asked: false,
            expected: Vec::new(),
            background: (0, 0, 0),
        })
        .add_systems(Last, smoke_shot.run_if(resource_exists::<SceneHandle>));
    }
    app.run();
}

/// Scene point to window pixel (y down), for a window of `w` x `h` showing the canvas.
fn to_px(scene: &SceneHandle, w: f32, h: f32, x: f64, y: f64) -> (f32, f32) {
    let c = &scene.canvas;
    let k = h as f64 / c.view_height;
    (
        (w as f64 / 2.0 + (x - c.center.0) * k) as f32,
        (h as f64 / 2.0 - (y - c.center.1) * k) as f32,
    )
}

fn smoke_shot(
    mut smoke: ResMut<Smoke>,
    mut clock: ResMut<MusicClock>,
    scene: Res<SceneHandle>,
    leaves: Query<(&LeafState, &LeafShade), With<Leaf>>,
    windows: Query<&Window>,
    mut commands: Commands,
) {
    if smoke.asked || clock.now() < smoke.at {
        return;
    }
    let Ok(window) = windows.single() else {
        return;
    };
    let (w, h) = (
        window.resolution.physical_width() as f32,
        window.resolution.physical_height() as f32,
    );
    // Frozen from here, so the picture shows the leaves where they are now.
    clock.paused = true;
    smoke.asked = true;
    smoke.background = scene.canvas.background;
    smoke.expected = leaves
        .iter()
        .filter(|(s, _)| s.opacity > 0.9)
        .map(|(s, shade)| {
            let mut bbox = [f32::MAX, f32::MAX, f32::MIN, f32::MIN];
            for p in &s.pose.points {
                let (x, y) = to_px(&scene, w, h, p.x, p.y);
                bbox = [bbox[0].min(x), bbox[1].min(y), bbox[2].max(x), bbox[3].max(y)];
            }
            (bbox, shade.color)
        })
        // Only leaves wholly in the picture: a leaf at the edge may show none of its colour.
        .filter(|(b, _)| b[0] >= 0.0 && b[1] >= 0.0 && b[2] < w && b[3] < h)
        .collect();
    println!(
        "smoke: screenshot at t = {:.2} s with {} leaves on screen",
        clock.now(),
        smoke.expected.len()
    );
    commands.spawn(Screenshot::primary_window()).observe(check_shot);
}

fn check_shot(shot: On<ScreenshotCaptured>, smoke: Res<Smoke>, mut exit: MessageWriter<AppExit>) {
    let image = match shot.image.clone().try_into_dynamic() {
        Ok(i) => i.to_rgba8(),
        Err(e) => {
            eprintln!("smoke: cannot read the screenshot: {e}");
            exit.write(AppExit::from_code(1));
            return;
        }
    };
    let (w, h) = image.dimensions();
    let near = |p: [u8; 4], c: (u8, u8, u8), tol: i32| {
        (p[0] as i32 - c.0 as i32).abs() + (p[1] as i32 - c.1 as i32).abs() + (p[2] as i32 - c.2 as i32).abs() <= tol
    };
    // A leaf is found when some pixel in its box shows its colour (the fade and anti-aliasing stay within 45).
    let found = smoke
        .expected
        .iter()
        .filter(|(b, color)| {
            let (x0, y0) = (b[0].max(0.0) as u32, b[1].max(0.0) as u32);
            let (x1, y1) = ((b[2].ceil() as u32).min(w - 1), (b[3].ceil() as u32).min(h - 1));
            (y0..=y1).any(|y| (x0..=x1).any(|x| near(image.get_pixel(x, y).0, *color, 45)))
        })
        .count();
    let background = image.pixels().filter(|p| near(p.0, smoke.background, 12)).count();
    let share = background as f64 / (w as f64 * h as f64);
    if let Err(e) = image.save(&smoke.path) {
        eprintln!("smoke: cannot save {}: {e}", smoke.path.display());
    }
    let ok = !smoke.expected.is_empty() && found * 10 >= smoke.expected.len() * 9 && share > 0.3;
    println!(
        "smoke: {w}x{h}, {found} of {} leaves found in their colour, {:.0}% background pixels, saved {}: {}",
        smoke.expected.len(),
        share * 100.0,
        smoke.path.display(),
        if ok { "ok" } else { "FAILED" }
    );
    exit.write(if ok { AppExit::Success } else { AppExit::from_code(1) });
}
