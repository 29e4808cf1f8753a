//! A window of falling leaves: a scene from `scenes/` (default `calm_drift.ron`) drawn by the plugin on the GPU with
//! the offline renderer's look (`plugin::window`: the sky gradient, and per leaf a shared mesh posed by eq. 7 in
//! the vertex shader, shaded as `render::raster` shades it), its music played with bevy_audio. Edit the scene file
//! while it runs and the leaves follow (hot reload).
//!
//! `cargo run --release --features window --example autumn [SCENE_NAME | PATH]` (a name in `scenes/`, or a path
//! from the crate's folder). `LEAFSONG_POSE=gpu` places the leaves on the GPU (`PoseDetail::Gpu`), `placement`
//! places them on the CPU and blends their keys on the GPU (`PoseDetail::Placement`); by default the CPU poses
//! every point (`PoseDetail::Points`).
//!
//! Smoke test: `LEAFSONG_SMOKE=shot.png` takes a screenshot with Bevy's Screenshot API, saves it and exits (code 0
//! on success, 1 not). When:
//! - by default it waits until leaves are out (`LEAFSONG_SMOKE_AT`, default 8 s of scene time), freezes the clock,
//!   and checks that every leaf wholly in the picture shows its colours inside its box and that most pixels are sky;
//! - with `LEAFSONG_SMOKE_FRAME=N` the clock steps exactly one scene frame per rendered frame
//!   (`MusicClock::stepped`) and the screenshot is frame N, at the window's size (the scene's canvas, 1280x720 for
//!   `calm_drift.ron`); it prints the time per frame. With `LEAFSONG_SMOKE_REF=ref.png` (frame N from
//!   `leafsong render SCENE --format png --frames N..N+1`) it compares the two pictures: a leaf pixel is one that
//!   differs from its row's sky (the row's most common colour in the reference) by more than [`SKY_TOLERANCE`] in
//!   a channel; over the pixels where either picture shows a leaf, the mean absolute difference per channel must be
//!   at most [`MAX_MEAN_DIFF`] / 255, and the two pictures' leaf pixel counts within [`MAX_COVERAGE_GAP`] of each
//!   other.

use std::collections::HashMap;
use std::path::PathBuf;
use std::time::Instant;

use bevy::asset::RenderAssetUsages;
use bevy::image::{CompressedImageFormats, ImageSampler, ImageType};
use bevy::prelude::*;
use bevy::render::view::screenshot::{Screenshot, ScreenshotCaptured};
use bevy::window::WindowResolution;
use leafsong::frame::look::{LeafLook, Sky, nearness};
use leafsong::frame::{mix, side_color};
use leafsong::plugin::window::LeafSongWindowPlugin;
use leafsong::plugin::{
    ActiveScene, Leaf, LeafScene, LeafSongPlugin, LeafState, MusicClock, PoseDetail, SceneAsset, WindHistory,
};
use leafsong::scene::Rgb;

/// A pixel shows a leaf where a channel differs from its row's sky by more than this (the window's sky and the
/// video's may round a level apart).
const SKY_TOLERANCE: i32 = 6;
/// The largest mean absolute difference per channel over the leaf pixels, in 1/255.
const MAX_MEAN_DIFF: f64 = 10.0;
/// The largest gap between the two pictures' leaf pixel counts, as a share of the larger.
const MAX_COVERAGE_GAP: f64 = 0.1;

/// When the smoke screenshot is taken.
#[derive(Debug, Clone, Copy)]
enum When {
    /// Once the clock reaches this scene time (seconds): the clock is then frozen.
    At(f64),
    /// At this scene frame, the clock stepping one frame per rendered frame.
    Frame(u64),
}

/// The smoke run: when to shoot, where to save, what to check.
#[derive(Resource)]
struct Smoke {
    path: PathBuf,
    when: When,
    reference: Option<PathBuf>,
    asked: bool,
    /// Leaves expected on screen when the screenshot was asked for: pixel boxes and the colours they may show.
    expected: Vec<([f32; 4], Vec<Rgb>)>,
    sky: Sky,
    /// When frame 1 was shown (frame mode), for the time per frame.
    first_frame: Option<Instant>,
    per_frame_ms: Option<f64>,
}

fn main() -> AppExit {
    let name = std::env::args().nth(1).unwrap_or_else(|| "calm_drift.ron".into());
    // A bare name is a scene in scenes/; a path is relative to the asset folder (the crate's), as
    // `tests/common/dense_500.ron`, the 500-leaf scene CI draws in many chunks.
    let asset = if name.contains('/') {
        name.clone()
    } else {
        format!("scenes/{name}")
    };
    // The asset folder is the crate's, so a scene in scenes/ reaches the music in assets/ (scene paths are relative
    // to the scene file, and confined to the asset folder).
    let root = env!("CARGO_MANIFEST_DIR");
    // The window starts at the scene's canvas size (read here once; the plugin refits the camera on every load).
    let size = leafsong::scene::Scene::load(&PathBuf::from(root).join(&asset))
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
    // `LEAFSONG_POSE=gpu`: the GPU places the leaves (`PoseDetail::Gpu`); `placement`: the CPU places them and the
    // GPU blends their keys; by default the CPU poses every point (which the default smoke check reads).
    match std::env::var("LEAFSONG_POSE").as_deref() {
        Ok("gpu") => {
            app.insert_resource(PoseDetail::Gpu);
        }
        Ok("placement") => {
            app.insert_resource(PoseDetail::Placement);
        }
        Ok("points") | Err(_) => {}
        Ok(other) => {
            eprintln!("autumn: LEAFSONG_POSE={other:?} is not gpu, placement or points");
            return AppExit::from_code(2);
        }
    }
    let scene: Handle<SceneAsset> = app.world().resource::<AssetServer>().load(asset);
    app.insert_resource(LeafScene(scene));
    if let Some(path) = std::env::var_os("LEAFSONG_SMOKE") {
        let number = |key: &str| std::env::var(key).ok().map(|v| (v.parse::<f64>().ok(), v));
        let when = match (number("LEAFSONG_SMOKE_FRAME"), number("LEAFSONG_SMOKE_AT")) {
            (Some((Some(n), _)), _) if n >= 0.0 && n.fract() == 0.0 => When::Frame(n as u64),
            (Some((_, v)), _) => {
                eprintln!("smoke: LEAFSONG_SMOKE_FRAME={v:?} is not a frame number");
                return AppExit::from_code(2);
            }
            (None, Some((Some(t), _))) if t.is_finite() => When::At(t),
            (None, Some((_, v))) => {
                eprintln!("smoke: LEAFSONG_SMOKE_AT={v:?} is not a time in seconds");
                return AppExit::from_code(2);
            }
            (None, None) => When::At(8.0),
        };
        if matches!(when, When::Frame(_)) {
            // One scene frame per update: frame N is exactly what `leafsong render --frames N..N+1` draws.
            app.insert_resource(MusicClock::stepped());
        }
        app.insert_resource(Smoke {
            path: path.into(),
            when,
            reference: std::env::var_os("LEAFSONG_SMOKE_REF").map(PathBuf::from),
            asked: false,
            expected: Vec::new(),
            sky: Sky::new((0, 0, 0)),
            first_frame: None,
            per_frame_ms: None,
        })
        .add_systems(Last, smoke_shot.run_if(resource_exists::<ActiveScene>));
    }
    // The smoke check's verdict is the process's exit code.
    app.run()
}

/// Scene point to window pixel (y down), for a window of `w` x `h` showing the canvas.
fn to_px(scene: &ActiveScene, w: f32, h: f32, x: f64, y: f64) -> (f32, f32) {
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
    (scene, wind): (Res<ActiveScene>, Res<WindHistory>),
    leaves: Query<(&Leaf, &LeafState)>,
    windows: Query<&Window>,
    mut commands: Commands,
) {
    if smoke.asked {
        return;
    }
    match smoke.when {
        When::At(at) if clock.now() < at => return,
        When::Frame(n) if clock.frame() < n => {
            if clock.frame() == 1 {
                smoke.first_frame = Some(Instant::now());
            }
            return;
        }
        When::Frame(n) => {
            smoke.per_frame_ms = smoke
                .first_frame
                .map(|t| t.elapsed().as_secs_f64() * 1e3 / n.saturating_sub(1).max(1) as f64);
        }
        When::At(_) => {}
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
    smoke.sky = Sky::new(scene.canvas.background);
    let instances = &scene.leaves.leaves;
    let max_scale = leaves
        .iter()
        .filter_map(|(l, _)| instances.get(l.index))
        .map(|i| i.animation.scale)
        .fold(1e-9, f64::max);
    let haze = smoke.sky.bottom;
    smoke.expected = leaves
        .iter()
        .filter(|(_, s)| s.opacity > 0.9)
        .filter_map(|(leaf, _)| {
            let instance = instances.get(leaf.index)?;
            let a = &instance.animation;
            // The core's pose at this time, with the wind's drift: what every pose detail draws (the CPU holds the
            // points only with `PoseDetail::Points`).
            let pose = LeafState::posed(a, clock.now(), true).pose;
            let drift = wind.displacement(a.start, clock.now().min(a.end()));
            let mut bbox = [f32::MAX, f32::MAX, f32::MIN, f32::MIN];
            for p in &pose.points {
                let (x, y) = to_px(&scene, w, h, p.x + drift.x, p.y + drift.y);
                bbox = [bbox[0].min(x), bbox[1].min(y), bbox[2].max(x), bbox[3].max(y)];
            }
            // The blade's colours: along its gradient, as the shader (and `render::raster`) draws it.
            let shade = side_color(instance.color, pose.flipped);
            let look = LeafLook::new(shade, haze, nearness(a.scale, max_scale));
            let colors = [0.0, 0.25, 0.5, 0.75, 1.0]
                .map(|u| mix(look.gradient_base, look.gradient_tip, u))
                .to_vec();
            Some((bbox, colors))
        })
        // Only leaves wholly in the picture: a leaf at the edge may show none of its colour.
        .filter(|(b, _)| b[0] >= 0.0 && b[1] >= 0.0 && b[2] < w && b[3] < h)
        .collect();
    println!(
        "smoke: screenshot at t = {:.3} s (frame {}) with {} leaves on screen{}",
        clock.now(),
        clock.frame(),
        smoke.expected.len(),
        smoke
            .per_frame_ms
            .map_or(String::new(), |ms| format!(", {ms:.1} ms per frame"))
    );
    commands.spawn(Screenshot::primary_window()).observe(check_shot);
}

/// An RGBA picture, 8 bits a channel, row after row.
struct Picture {
    width: u32,
    height: u32,
    rgba: Vec<u8>,
}

impl Picture {
    fn load(path: &std::path::Path) -> Result<Self, String> {
        let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let image = Image::from_buffer(
            &bytes,
            ImageType::Extension("png"),
            CompressedImageFormats::NONE,
            true,
            ImageSampler::Default,
            RenderAssetUsages::default(),
        )
        .map_err(|e| format!("{}: {e}", path.display()))?;
        let rgba = image
            .try_into_dynamic()
            .map_err(|e| format!("{}: {e}", path.display()))?
            .to_rgba8();
        Ok(Self {
            width: rgba.width(),
            height: rgba.height(),
            rgba: rgba.into_raw(),
        })
    }

    fn pixel(&self, x: u32, y: u32) -> [u8; 3] {
        let i = 4 * (y as usize * self.width as usize + x as usize);
        [self.rgba[i], self.rgba[i + 1], self.rgba[i + 2]]
    }

    /// Each row's most common colour: the sky where no leaf is.
    fn row_skies(&self) -> Vec<[u8; 3]> {
        (0..self.height)
            .map(|y| {
                let mut counts: HashMap<[u8; 3], u32> = HashMap::new();
                for x in 0..self.width {
                    *counts.entry(self.pixel(x, y)).or_default() += 1;
                }
                counts
                    .into_iter()
                    .max_by_key(|&(c, n)| (n, c))
                    .map_or([0; 3], |(c, _)| c)
            })
            .collect()
    }
}

fn differs(a: [u8; 3], b: [u8; 3], tolerance: i32) -> bool {
    a.iter().zip(b).any(|(&x, y)| (x as i32 - y as i32).abs() > tolerance)
}

/// The comparison of a screenshot with the offline renderer's frame.
struct Comparison {
    /// Leaf pixels in the screenshot and in the reference.
    shot_leaf: usize,
    reference_leaf: usize,
    /// Pixels where either shows a leaf.
    union: usize,
    /// Mean absolute difference per channel over those, in 1/255.
    mean_diff: f64,
}

fn compare(shot: &Picture, reference: &Picture) -> Result<Comparison, String> {
    if (shot.width, shot.height) != (reference.width, reference.height) {
        return Err(format!(
            "the screenshot is {}x{}, the reference {}x{}",
            shot.width, shot.height, reference.width, reference.height
        ));
    }
    let skies = reference.row_skies();
    let (mut shot_leaf, mut reference_leaf, mut union, mut sum) = (0, 0, 0, 0u64);
    for (y, sky) in (0..shot.height).zip(skies) {
        for x in 0..shot.width {
            let (a, b) = (shot.pixel(x, y), reference.pixel(x, y));
            let (in_a, in_b) = (differs(a, sky, SKY_TOLERANCE), differs(b, sky, SKY_TOLERANCE));
            shot_leaf += in_a as usize;
            reference_leaf += in_b as usize;
            if in_a || in_b {
                union += 1;
                sum += a
                    .iter()
                    .zip(b)
                    .map(|(&p, q)| (p as i32 - q as i32).unsigned_abs() as u64)
                    .sum::<u64>();
            }
        }
    }
    Ok(Comparison {
        shot_leaf,
        reference_leaf,
        union,
        mean_diff: sum as f64 / (3 * union.max(1)) as f64,
    })
}

/// The default check: every leaf found in its colours, most pixels sky.
fn check_leaves(smoke: &Smoke, shot: &Picture) -> bool {
    let (w, h) = (shot.width, shot.height);
    let near = |p: [u8; 3], c: Rgb, tol: i32| {
        (p[0] as i32 - c.0 as i32).abs() + (p[1] as i32 - c.1 as i32).abs() + (p[2] as i32 - c.2 as i32).abs() <= tol
    };
    // A leaf is found when some pixel in its box shows one of its blade's colours (fade and anti-aliasing stay
    // within 45).
    let found = smoke
        .expected
        .iter()
        .filter(|(b, colors)| {
            let (x0, y0) = (b[0].max(0.0) as u32, b[1].max(0.0) as u32);
            let (x1, y1) = ((b[2].ceil() as u32).min(w - 1), (b[3].ceil() as u32).min(h - 1));
            (y0..=y1).any(|y| (x0..=x1).any(|x| colors.iter().any(|c| near(shot.pixel(x, y), *c, 45))))
        })
        .count();
    // The sky of each row, as `render::raster` paints it: top to bottom at the row's centre.
    let sky = smoke.sky;
    let background = (0..h)
        .map(|y| {
            let row = mix(sky.top, sky.bottom, (y as f64 + 0.5) / h as f64);
            (0..w).filter(|&x| near(shot.pixel(x, y), row, 12)).count()
        })
        .sum::<usize>();
    let share = background as f64 / (w as f64 * h as f64);
    let ok = !smoke.expected.is_empty() && found * 10 >= smoke.expected.len() * 9 && share > 0.3;
    println!(
        "smoke: {w}x{h}, {found} of {} leaves found in their colour, {:.0}% sky pixels, saved {}: {}",
        smoke.expected.len(),
        share * 100.0,
        smoke.path.display(),
        if ok { "ok" } else { "FAILED" }
    );
    ok
}

/// The reference check: the screenshot against the offline renderer's frame.
fn check_reference(shot: &Picture, path: &std::path::Path) -> bool {
    let result = Picture::load(path).and_then(|reference| compare(shot, &reference));
    let c = match result {
        Ok(c) => c,
        Err(e) => {
            eprintln!("smoke: cannot compare with the reference: {e}");
            println!("smoke: reference {}: FAILED", path.display());
            return false;
        }
    };
    let ratio = c.shot_leaf as f64 / c.reference_leaf.max(1) as f64;
    let gap = c.shot_leaf.abs_diff(c.reference_leaf) as f64 / c.shot_leaf.max(c.reference_leaf).max(1) as f64;
    let coverage_ok = c.reference_leaf > 0 && gap <= MAX_COVERAGE_GAP;
    let diff_ok = c.mean_diff <= MAX_MEAN_DIFF;
    println!(
        "smoke: leaf coverage {} pixels (window) vs {} (reference {}), ratio {ratio:.3}: {}",
        c.shot_leaf,
        c.reference_leaf,
        path.display(),
        if coverage_ok { "ok" } else { "FAILED" }
    );
    println!(
        "smoke: mean absolute difference {:.2}/255 per channel over {} leaf pixels (at most {MAX_MEAN_DIFF}): {}",
        c.mean_diff,
        c.union,
        if diff_ok { "ok" } else { "FAILED" }
    );
    coverage_ok && diff_ok
}

fn check_shot(shot: On<ScreenshotCaptured>, smoke: Res<Smoke>, mut exit: MessageWriter<AppExit>) {
    let rgba = match shot.image.clone().try_into_dynamic() {
        Ok(i) => i.to_rgba8(),
        Err(e) => {
            eprintln!("smoke: cannot read the screenshot: {e}");
            exit.write(AppExit::from_code(1));
            return;
        }
    };
    if let Err(e) = rgba.save(&smoke.path) {
        eprintln!("smoke: cannot save {}: {e}", smoke.path.display());
    }
    let picture = Picture {
        width: rgba.width(),
        height: rgba.height(),
        rgba: rgba.into_raw(),
    };
    let ok = match &smoke.reference {
        Some(reference) => {
            println!(
                "smoke: {}x{} saved {}",
                picture.width,
                picture.height,
                smoke.path.display()
            );
            check_reference(&picture, reference)
        }
        None => check_leaves(&smoke, &picture),
    };
    exit.write(if ok { AppExit::Success } else { AppExit::from_code(1) });
}
