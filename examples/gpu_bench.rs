//! 100,000 deforming leaves drawn on the GPU (`plugin::window`'s instanced chunks): the game side's time per frame,
//! and the whole frame's, for docs/benchmarks.md.
//!
//! `cargo run --release --features window --example gpu_bench` (under Xvfb here: `xvfb-run -s "-screen 0
//! 1280x720x24" ...`). Set `LEAVES=N` for another count, `FRAMES=N` (default 120) and `DRAWN_FRAMES=N` (default 5)
//! for more timed frames, `LEAF_TRANSFORMS=off` for leaves without a `Transform` (`LeafTransforms::Off`: no
//! transform propagation over the leaves).
//!
//! The leaves are the 500 of the shared dense test scene, each used `LEAVES / 500` times (planning 100,000
//! trajectories would take minutes; a leaf's work per frame is the same either way), stepped one 60 fps scene frame
//! per rendered frame (`MusicClock::stepped`) with `PoseDetail::Placement`: the CPU poses only each leaf's
//! placement and the GPU blends its keys. Two runs in one process, each timed over the same frames once every leaf
//! is out:
//! - `game side`: the leaves' chunks hidden, so the GPU draws no leaf. What is left is the game's work: the
//!   simulation, writing every leaf's `GpuLeaf`, extracting and uploading the buffer, and the render world's
//!   preparation. Lavapipe (software Vulkan) rasterizes on the CPU, on the same two cores: timing the drawn frame
//!   alone would count its rasterization as the game's.
//! - `whole frame`: the chunks drawn; on lavapipe this is the software rasterizer's time.
//!
//! Each run is a process of its own (winit allows one event loop per process). Pipelined rendering is off, so a frame's time is the main world's schedule, the extraction and the render
//! world's schedule one after another; the main world's schedule is printed on its own too.

use std::path::Path;
use std::sync::Mutex;
use std::time::Instant;

use bevy::prelude::*;
use bevy::render::pipelined_rendering::PipelinedRenderingPlugin;
use bevy::render::render_resource::PollType;
use bevy::render::renderer::RenderDevice;
use bevy::render::{Render, RenderApp, RenderSystems};
use bevy::window::{PresentMode, WindowResolution};
use leafsong::frame::packed::PackedPlacement;
use leafsong::plugin::window::{GpuLeaf, LeafChunk, LeafPlacePass, LeafSongWindowPlugin};
use leafsong::plugin::{ActiveScene, Leaf, LeafSongPlugin, LeafSongSet, LeafTransforms, MusicClock, PoseDetail};
use leafsong::scene::{Scene, SceneLeaves};

const SCENE: &str = include_str!("../tests/common/dense_500.ron");

/// Frames after the first (which spawns every leaf) before timing starts: the game side's run, and the drawn run
/// (on lavapipe a drawn frame of 100,000 leaves takes seconds).
const WARM_UP: usize = 20;
const DRAWN_WARM_UP: usize = 2;

/// What one run measures.
#[derive(Resource)]
struct Run {
    hidden: bool,
    frames: usize,
    warm_up: usize,
    leaves: usize,
    frame: usize,
    /// When this frame's main schedule started.
    started: Option<Instant>,
    /// Per timed frame: the main schedule, and start to next start.
    main_ms: Vec<f64>,
    frame_ms: Vec<f64>,
    /// Per timed frame: the plugin's simulation (clock to lifecycle) and its drawing (the GPU buffer).
    simulate_ms: Vec<f64>,
    draw_ms: Vec<f64>,
    /// When the simulation started and ended this frame.
    marks: [Option<Instant>; 2],
}

fn main() -> AppExit {
    let number = |key: &str, default: usize| std::env::var(key).ok().and_then(|v| v.parse().ok()).unwrap_or(default);
    let n = number("LEAVES", 100_000);
    let frames = number("FRAMES", 120);
    let drawn_frames = number("DRAWN_FRAMES", 5);
    let mut scene = match Scene::parse(SCENE, Path::new("dense_500.ron")) {
        Ok(scene) => scene,
        Err(e) => {
            eprintln!("gpu_bench: {e}");
            return AppExit::from_code(2);
        }
    };
    // A game's update rate: the plugin steps a 60 fps scene.
    scene.fps = 60.0;
    let planned = match SceneLeaves::build(&scene, Path::new(".")) {
        Ok(leaves) => leaves,
        Err(e) => {
            eprintln!("gpu_bench: {e}");
            return AppExit::from_code(2);
        }
    };
    let min_end = planned
        .leaves
        .iter()
        .map(|l| l.animation.end())
        .fold(f64::INFINITY, f64::min);
    if (1 + WARM_UP + frames) as f64 / 60.0 >= min_end {
        eprintln!("gpu_bench: leaves land before {frames} timed frames end; ask for fewer FRAMES");
        return AppExit::from_code(2);
    }
    let leaves = planned.repeated(n);
    if std::env::var_os("GPU_BENCH_RUN").is_none() {
        // The placement table (`PoseDetail::Gpu`): leaves sharing a plan share its rows, so it is also given for
        // the 500 distinct plans alone (what a scene whose every leaf has its own plan holds per leaf).
        let table = |l: &SceneLeaves| PackedPlacement::of(l).map_or(0, |t| t.bytes());
        println!(
            "gpu_bench: placement table {:.0} bytes per leaf ({n} leaves), {:.0} bytes per leaf with every plan \
             its own ({} leaves)",
            table(&leaves) as f64 / n as f64,
            table(&planned) as f64 / planned.leaves.len() as f64,
            planned.leaves.len()
        );
        println!(
            "gpu_bench: {n} leaves; scene data {:.0} bytes per leaf (its LeafInstance, plan and trend); GPU {} bytes \
         per leaf per frame (GpuLeaf), {} bytes per scene leaf once (both sides' GpuLook)",
            leaves.bytes_per_leaf(),
            std::mem::size_of::<GpuLeaf>(),
            2 * std::mem::size_of::<leafsong::plugin::window::GpuLook>(),
        );
    }
    match std::env::var("GPU_BENCH_RUN").as_deref() {
        Ok("hidden") => run(&scene, &leaves, true, frames),
        Ok("drawn") => run(&scene, &leaves, false, drawn_frames),
        // One process per run: winit makes one event loop per process.
        _ => {
            for mode in ["hidden", "drawn"] {
                let status = std::env::current_exe()
                    .and_then(|exe| std::process::Command::new(exe).env("GPU_BENCH_RUN", mode).status());
                match status {
                    Ok(s) if s.success() => {}
                    Ok(s) => {
                        eprintln!("gpu_bench: the {mode} run failed ({s})");
                        return AppExit::from_code(1);
                    }
                    Err(e) => {
                        eprintln!("gpu_bench: cannot start the {mode} run: {e}");
                        return AppExit::from_code(1);
                    }
                }
            }
            AppExit::Success
        }
    }
}

/// One run (`GPU_BENCH_RUN=hidden` or `drawn`): an app with a 1280x720 window, every leaf out after the first
/// frame, `frames` timed.
fn run(scene: &Scene, leaves: &SceneLeaves, hidden: bool, frames: usize) -> AppExit {
    // Every core for systems, as a game that needs them sets it: Bevy's default keeps a quarter each for IO and
    // async tasks, which on two cores leaves one compute thread.
    let mut options = TaskPoolOptions::default();
    options.compute.min_threads = std::thread::available_parallelism().map_or(1, |c| c.get());
    let mut app = App::new();
    app.add_plugins((
        DefaultPlugins
            .set(TaskPoolPlugin {
                task_pool_options: options,
            })
            .set(WindowPlugin {
                primary_window: Some(Window {
                    title: "leafsong: gpu_bench".into(),
                    resolution: WindowResolution::new(1280, 720),
                    present_mode: PresentMode::AutoNoVsync,
                    ..default()
                }),
                ..default()
            })
            .disable::<PipelinedRenderingPlugin>(),
        LeafSongPlugin,
        LeafSongWindowPlugin::default(),
    ))
    .insert_resource(MusicClock::stepped())
    .insert_resource(match std::env::var("POSE").as_deref() {
        Ok("placement") => PoseDetail::Placement,
        _ => PoseDetail::Gpu,
    })
    .insert_resource(match std::env::var("LEAF_TRANSFORMS").as_deref() {
        Ok("off") => LeafTransforms::Off,
        _ => LeafTransforms::Follow,
    })
    .insert_resource(ActiveScene::new(scene, leaves.clone()))
    .insert_resource(Run {
        hidden,
        frames,
        warm_up: if hidden { WARM_UP } else { DRAWN_WARM_UP },
        leaves: leaves.leaves.len(),
        frame: 0,
        started: None,
        main_ms: Vec::new(),
        frame_ms: Vec::new(),
        simulate_ms: Vec::new(),
        draw_ms: Vec::new(),
        marks: [None; 2],
    })
    .add_systems(First, start_frame)
    .add_systems(
        Update,
        (
            mark::<0>.before(LeafSongSet::Clock),
            mark::<1>.after(LeafSongSet::Lifecycle).before(LeafSongSet::Draw),
            mark::<2>.after(LeafSongSet::Draw),
        ),
    )
    .add_systems(Last, end_frame);
    // The render world's side of each frame: when its graph starts and ends.
    app.sub_app_mut(RenderApp).add_systems(
        Render,
        (
            render_mark::<0>
                .in_set(RenderSystems::Render)
                .before(bevy::render::renderer::render_system),
            render_mark::<1>.in_set(RenderSystems::Cleanup),
            // Around `prepare_windows`, whose swapchain image waits for the previous frame's present: on lavapipe,
            // for the software rasterizer on the same cores.
            render_mark::<2>
                .in_set(RenderSystems::PrepareViews)
                .before(bevy::render::view::window::prepare_windows),
            render_mark::<3>
                .in_set(RenderSystems::PrepareViews)
                .after(bevy::render::view::window::prepare_windows),
            wait_for_placement
                .in_set(RenderSystems::PrepareBindGroups)
                .after(LeafPlacePass),
        ),
    );
    app.run()
}

/// The render world's marks, shared with the main world's frame timing (pipelined rendering is off, so a frame's
/// main schedule, extraction and render schedule run one after another): when this frame's main schedule started,
/// and per timed frame the game side (main schedule start to the render graph's start: simulation, extraction,
/// preparation and queueing) and the render graph (encoding, submission, lavapipe's work and the present).
struct RenderMarks {
    main_started: Option<Instant>,
    graph_started: Option<Instant>,
    acquire_started: Option<Instant>,
    game_ms: Vec<f64>,
    graph_ms: Vec<f64>,
    /// Per timed frame: `prepare_windows`, mostly the wait for a swapchain image.
    acquire_ms: Vec<f64>,
    /// Per timed frame: the wait for the placement pass (lavapipe's work, taken out of the game side).
    gpu_wait_ms: Vec<f64>,
}

static RENDER_MARKS: Mutex<RenderMarks> = Mutex::new(RenderMarks {
    main_started: None,
    graph_started: None,
    acquire_started: None,
    game_ms: Vec::new(),
    graph_ms: Vec::new(),
    acquire_ms: Vec::new(),
    gpu_wait_ms: Vec::new(),
});

fn render_mark<const K: usize>() {
    let now = Instant::now();
    let Ok(mut marks) = RENDER_MARKS.lock() else {
        return;
    };
    let since = |t: Instant| now.duration_since(t).as_secs_f64() * 1e3;
    match K {
        0 => {
            if let Some(started) = marks.main_started.take() {
                let waited = if marks.gpu_wait_ms.len() > marks.game_ms.len() {
                    marks.gpu_wait_ms.last().copied().unwrap_or(0.0)
                } else {
                    0.0
                };
                marks.game_ms.push(since(started) - waited);
                marks.graph_started = Some(now);
            }
        }
        1 => {
            if let Some(started) = marks.graph_started.take() {
                marks.graph_ms.push(since(started));
            }
        }
        2 => marks.acquire_started = marks.main_started.map(|_| now),
        _ => {
            if let Some(started) = marks.acquire_started.take() {
                marks.acquire_ms.push(since(started));
            }
        }
    }
}

/// Waits for the GPU to finish the placement pass (`PoseDetail::Gpu`), timing the wait: on lavapipe the pass runs on
/// the same two cores as the game, so it is the software GPU's time, counted apart from the game side (a hardware
/// GPU runs it beside the CPU). An exclusive system, so no other system runs while it waits.
fn wait_for_placement(world: &mut World) {
    let started = Instant::now();
    if let Some(device) = world.get_resource::<RenderDevice>() {
        let _ = device.poll(PollType::wait_indefinitely());
    }
    let waited = started.elapsed().as_secs_f64() * 1e3;
    if let Ok(mut marks) = RENDER_MARKS.lock()
        && marks.main_started.is_some()
    {
        marks.gpu_wait_ms.push(waited);
    }
}

/// Notes the time at mark `K` (0: before the simulation, 1: after it, 2: after the drawing).
fn mark<const K: usize>(mut run: ResMut<Run>) {
    let now = Instant::now();
    if K < 2 {
        run.marks[K] = Some(now);
    }
    if run.frame <= run.warm_up {
        return;
    }
    match (K, run.marks) {
        (1, [Some(a), _]) => run.simulate_ms.push(now.duration_since(a).as_secs_f64() * 1e3),
        (2, [_, Some(b)]) => run.draw_ms.push(now.duration_since(b).as_secs_f64() * 1e3),
        _ => {}
    }
}

fn start_frame(mut run: ResMut<Run>) {
    let now = Instant::now();
    if let Some(started) = run.started
        && run.frame > run.warm_up
    {
        run.frame_ms.push(now.duration_since(started).as_secs_f64() * 1e3);
    }
    run.started = Some(now);
    run.frame += 1;
    if let Ok(mut marks) = RENDER_MARKS.lock() {
        // Untimed frames (the first and the warm-up) leave no render marks.
        marks.main_started = (run.frame > run.warm_up).then_some(now);
    }
}

fn end_frame(
    mut run: ResMut<Run>,
    mut chunks: Query<&mut Visibility, With<LeafChunk>>,
    leaves: Query<(), With<Leaf>>,
    mut exit: MessageWriter<AppExit>,
) {
    if run.hidden {
        for mut visibility in &mut chunks {
            *visibility = Visibility::Hidden;
        }
    }
    if run.frame == 1 {
        let alive = leaves.iter().count();
        if alive != run.leaves {
            eprintln!("gpu_bench: {alive} of {} leaves out after the first frame", run.leaves);
            exit.write(AppExit::from_code(1));
        }
    }
    if run.frame > run.warm_up
        && let Some(started) = run.started
    {
        run.main_ms.push(started.elapsed().as_secs_f64() * 1e3);
    }
    if run.frame_ms.len() >= run.frames {
        let what = if run.hidden {
            "game side (leaves not drawn)"
        } else {
            "whole frame (leaves drawn)"
        };
        let run = &mut *run;
        println!("gpu_bench: {what}: frame {}", summary(&mut run.frame_ms));
        println!("gpu_bench:   main schedule {}", summary(&mut run.main_ms));
        println!("gpu_bench:   of which the simulation {}", summary(&mut run.simulate_ms));
        println!("gpu_bench:   of which the GPU buffer {}", summary(&mut run.draw_ms));
        if let Ok(mut marks) = RENDER_MARKS.lock() {
            let marks = &mut *marks;
            println!(
                "gpu_bench:   game side: main schedule, extraction, preparation and queueing {}",
                summary(&mut marks.game_ms)
            );
            println!(
                "gpu_bench:     of which waiting for the swapchain image (prepare_windows) {}",
                summary(&mut marks.acquire_ms)
            );
            println!("gpu_bench:   render graph and present {}", summary(&mut marks.graph_ms));
            if !marks.gpu_wait_ms.is_empty() {
                println!(
                    "gpu_bench:   placement pass on the GPU (lavapipe: these two cores), not in the game side {}",
                    summary(&mut marks.gpu_wait_ms)
                );
            }
        }
        exit.write(AppExit::Success);
    }
}

/// Mean, median and 95th percentile, milliseconds.
fn summary(ms: &mut [f64]) -> String {
    ms.sort_by(f64::total_cmp);
    let mean = ms.iter().sum::<f64>() / ms.len().max(1) as f64;
    let at = |q: f64| {
        ms.get(((ms.len() as f64 * q) as usize).min(ms.len().saturating_sub(1)))
            .copied()
    };
    format!(
        "mean {mean:.2} ms, median {:.2} ms, p95 {:.2} ms",
        at(0.5).unwrap_or(f64::NAN),
        at(0.95).unwrap_or(f64::NAN)
    )
}
