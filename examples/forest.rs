//! Leaves falling among trees in a 3D world: `scenes/forest.ron` (three groups, each in its own fall plane) drawn by
//! `LeafSong3dPlugin`, PBR-lit and double-sided, on a ground with a few trees made of simple shapes, under a slowly
//! orbiting camera; the scene's music played with bevy_audio.
//!
//! `cargo run --release --features window --example forest`
//!
//! Smoke test: `LEAFSONG_SMOKE=shot.png` waits until leaves are out (`LEAFSONG_SMOKE_AT`, default 8 s of scene
//! time), freezes the clock (and so the orbit), projects every opaque leaf's posed points (the core's, computed for
//! the check: the app itself sets `PoseDetail::Gpu`, as the GPU places and poses the leaves) through the camera, takes a
//! screenshot, checks that each leaf wholly in the picture shows its colour (lit: the same hue, any brightness)
//! inside its projected box, saves the picture and exits (code 0 on success, 1 not).

use std::path::PathBuf;

use bevy::core_pipeline::tonemapping::Tonemapping;
use bevy::prelude::*;
use bevy::render::view::screenshot::{Screenshot, ScreenshotCaptured};
use bevy::window::WindowResolution;
use leafsong::frame::side_color;
use leafsong::plugin::window::LeafSongWindowPlugin;
use leafsong::plugin::world3d::{LeafSong3dPlugin, plane_of, world_point};
use leafsong::plugin::{
    ActiveScene, Leaf, LeafScene, LeafSongPlugin, LeafState, MusicClock, PoseDetail, SceneAsset, WindHistory,
};

/// Where the camera looks, and its orbit inside the ring of trees: radius, height, radians per second of scene time,
/// and the angle at t = 0 (where the scene's fall planes face the camera, within 55 degrees).
const TARGET: Vec3 = Vec3::new(0.0, 5.0, 0.0);
const ORBIT: (f32, f32, f32, f32) = (13.0, 5.0, 0.04, 1.2);
/// The sky.
const SKY: (u8, u8, u8) = (150, 180, 206);

/// The smoke run's state: the leaves expected on screen (pixel boxes and colours).
#[derive(Resource)]
struct Smoke {
    path: PathBuf,
    at: f64,
    asked: bool,
    expected: Vec<([f32; 4], (u8, u8, u8))>,
}

#[derive(Component)]
struct Orbit;

fn main() -> AppExit {
    let root = env!("CARGO_MANIFEST_DIR");
    let mut app = App::new();
    app.add_plugins((
        DefaultPlugins
            .set(AssetPlugin {
                file_path: root.into(),
                ..default()
            })
            .set(WindowPlugin {
                primary_window: Some(Window {
                    title: "leafsong: forest".into(),
                    resolution: WindowResolution::new(1280, 720),
                    ..default()
                }),
                ..default()
            }),
        LeafSongPlugin,
        LeafSongWindowPlugin { camera: false },
        LeafSong3dPlugin,
    ))
    // The GPU places and poses the leaves: the CPU steps only their lives.
    .insert_resource(PoseDetail::Gpu)
    .insert_resource(ClearColor(Color::srgb_u8(SKY.0, SKY.1, SKY.2)))
    .insert_resource(GlobalAmbientLight {
        color: Color::WHITE,
        brightness: 600.0,
        ..default()
    })
    .add_systems(Startup, build_world)
    .add_systems(Update, orbit);
    let scene: Handle<SceneAsset> = app.world().resource::<AssetServer>().load("scenes/forest.ron");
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
        })
        .add_systems(Last, smoke_shot.run_if(resource_exists::<ActiveScene>));
    }
    // The smoke check's verdict is the exit code.
    app.run()
}

/// Ground, trees (a trunk and a canopy each), the sun and the camera.
fn build_world(
    mut commands: Commands,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    let matte = |c: Color| StandardMaterial {
        base_color: c,
        perceptual_roughness: 0.95,
        ..default()
    };
    commands.spawn((
        Mesh3d(meshes.add(Plane3d::default().mesh().size(80.0, 80.0))),
        MeshMaterial3d(materials.add(matte(Color::srgb_u8(74, 92, 52)))),
    ));
    let bark = materials.add(matte(Color::srgb_u8(86, 62, 44)));
    let crown = materials.add(matte(Color::srgb_u8(46, 84, 50)));
    let trunk = meshes.add(Cylinder::new(0.35, 7.0));
    let canopy = meshes.add(Sphere::new(2.6));
    let cone = meshes.add(Cone {
        radius: 2.4,
        height: 6.0,
    });
    // A ring of trees around the falling leaves, round and pointed in turn.
    for k in 0..9 {
        let a = k as f32 * std::f32::consts::TAU / 9.0 + 0.3;
        let r = 17.0 + 3.0 * ((k * 7) % 5) as f32 / 4.0;
        let (x, z) = (r * a.cos(), r * a.sin());
        commands.spawn((
            Mesh3d(trunk.clone()),
            MeshMaterial3d(bark.clone()),
            Transform::from_xyz(x, 3.5, z),
        ));
        let top = if k % 2 == 0 { canopy.clone() } else { cone.clone() };
        commands.spawn((
            Mesh3d(top),
            MeshMaterial3d(crown.clone()),
            Transform::from_xyz(x, 8.0, z),
        ));
    }
    commands.spawn((
        DirectionalLight {
            illuminance: 9_000.0,
            shadow_maps_enabled: false,
            ..default()
        },
        Transform::from_xyz(8.0, 20.0, 10.0).looking_at(Vec3::ZERO, Vec3::Y),
    ));
    commands.spawn((
        Orbit,
        Camera3d::default(),
        // No tonemapping LUTs are built in (the window feature keeps Bevy small): a tonemapper without one.
        Tonemapping::ReinhardLuminance,
        orbit_at(0.0),
    ));
}

/// The camera's place at scene time `t`.
fn orbit_at(t: f64) -> Transform {
    let a = ORBIT.3 + t as f32 * ORBIT.2;
    Transform::from_xyz(ORBIT.0 * a.cos(), ORBIT.1, ORBIT.0 * a.sin()).looking_at(TARGET, Vec3::Y)
}

/// The camera circles the leaves on scene time, so it stops with the clock (and the smoke picture is steady).
fn orbit(clock: Res<MusicClock>, mut cameras: Query<&mut Transform, With<Orbit>>) {
    for mut t in &mut cameras {
        *t = orbit_at(clock.now());
    }
}

fn smoke_shot(
    mut smoke: ResMut<Smoke>,
    mut clock: ResMut<MusicClock>,
    (scene, wind): (Res<ActiveScene>, Res<WindHistory>),
    leaves: Query<(&Leaf, &LeafState)>,
    cameras: Query<(&Camera, &GlobalTransform), With<Orbit>>,
    windows: Query<&Window>,
    mut commands: Commands,
) {
    if smoke.asked || clock.now() < smoke.at {
        return;
    }
    let (Ok(window), Ok((camera, at))) = (windows.single(), cameras.single()) else {
        return;
    };
    let k = window.resolution.scale_factor();
    let (w, h) = (
        window.resolution.physical_width() as f32,
        window.resolution.physical_height() as f32,
    );
    // Frozen from here (leaves and orbit), so the picture shows what is projected now.
    clock.paused = true;
    smoke.asked = true;
    smoke.expected = leaves
        .iter()
        .filter(|(_, s)| s.opacity > 0.9)
        .filter_map(|(leaf, _)| {
            let plane = plane_of(&scene, leaf);
            // The CPU poses nothing (`PoseDetail::Gpu`): the core's pose at this time, with the wind's drift, as the
            // GPU places and poses it.
            let instance = scene.leaves.leaves.get(leaf.index)?;
            let a = &instance.animation;
            let pose = LeafState::posed(a, clock.now(), true).pose;
            let drift = wind.displacement(a.start, clock.now().min(a.end()));
            let points = &pose.points;
            let mut bbox = [f32::MAX, f32::MAX, f32::MIN, f32::MIN];
            for p in points {
                let px = camera
                    .world_to_viewport(at, world_point(&plane, *p + drift, 0.0))
                    .ok()?
                    * k;
                bbox = [
                    bbox[0].min(px.x),
                    bbox[1].min(px.y),
                    bbox[2].max(px.x),
                    bbox[3].max(px.y),
                ];
            }
            // Seen from behind its plane a leaf shows its other side (leaf3d.wgsl): that side's colour.
            let origin = world_point(&plane, pose.origin + drift, 0.0);
            let normal = world_point(&plane, pose.origin + drift, 1.0) - origin;
            let color = side_color(
                instance.color,
                pose.flipped != (normal.dot(at.translation() - origin) < 0.0),
            );
            Some((bbox, color))
        })
        // Only leaves wholly in the picture and at least 3 pixels across.
        .filter(|(b, _)| b[0] >= 0.0 && b[1] >= 0.0 && b[2] < w && b[3] < h && b[2] - b[0] >= 3.0)
        .collect();
    println!(
        "smoke: forest screenshot at t = {:.2} s with {} leaves on screen",
        clock.now(),
        smoke.expected.len()
    );
    commands.spawn(Screenshot::primary_window()).observe(check_shot);
}

/// The same hue at any brightness: the angle between the colours as RGB vectors is small, and the pixel is not dark.
fn lit_like(p: [u8; 4], c: (u8, u8, u8)) -> bool {
    let a = [p[0] as f32, p[1] as f32, p[2] as f32];
    let b = [c.0 as f32, c.1 as f32, c.2 as f32];
    let dot: f32 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
    let (na, nb) = (
        a.iter().map(|x| x * x).sum::<f32>().sqrt(),
        b.iter().map(|x| x * x).sum::<f32>().sqrt(),
    );
    na > 40.0 && nb > 0.0 && dot / (na * nb) > 0.99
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
    // A leaf is found when some pixel in its box shows its hue. Trees and other leaves may hide a few.
    let found = smoke
        .expected
        .iter()
        .filter(|(b, color)| {
            let (x0, y0) = (b[0].max(0.0) as u32, b[1].max(0.0) as u32);
            let (x1, y1) = ((b[2].ceil() as u32).min(w - 1), (b[3].ceil() as u32).min(h - 1));
            (y0..=y1).any(|y| (x0..=x1).any(|x| lit_like(image.get_pixel(x, y).0, *color)))
        })
        .count();
    // Elsewhere the world shows: the sky and the ground hold most of the picture, not the leaves' hues.
    let leafy = image
        .pixels()
        .filter(|p| smoke.expected.iter().any(|(_, c)| lit_like(p.0, *c)))
        .count();
    let share = leafy as f64 / (w as f64 * h as f64);
    if let Err(e) = image.save(&smoke.path) {
        eprintln!("smoke: cannot save {}: {e}", smoke.path.display());
    }
    let ok = smoke.expected.len() >= 3 && found * 5 >= smoke.expected.len() * 4 && share < 0.3;
    println!(
        "smoke: forest {w}x{h}, {found} of {} leaves found in their hue at their projected boxes, {:.1}% leaf-hued \
         pixels, saved {}: {}",
        smoke.expected.len(),
        share * 100.0,
        smoke.path.display(),
        if ok { "ok" } else { "FAILED" }
    );
    exit.write(if ok { AppExit::Success } else { AppExit::from_code(1) });
}
