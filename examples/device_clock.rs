//! A custom audio backend: the plugin's clock driven by an audio device's playback position through
//! `MusicClock::set_audio_position`, with no bevy_audio. The "device" here is a stand-in, a thread that plays the
//! scene's music silently in blocks of 512 frames at 48 kHz, as an audio callback would, timed by
//! `std::time::Instant`; a real backend (kira, cpal, FMOD, a console's audio API) reads its own position in the same
//! place. The game pauses the music, seeks back, and the leaves, beats and accents follow the device.
//!
//! `cargo run --release --features device-clock --example device_clock [SCENE]` (default `scenes/calm_drift.ron`;
//! no sound card needed).
//!
//! The backend's part, each frame before `LeafSongSet::Clock`: seek the music when `MusicClock::seek_count`
//! changes, pause it with `MusicClock::paused`, set `latency` to the device's output latency, and
//! `set_audio_position(position - music offset)`, or `clear_audio_position()` once the music has ended (the clock
//! then goes on with Bevy's virtual time).

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use bevy::app::ScheduleRunnerPlugin;
use bevy::prelude::*;
use leafsong::plugin::{ActiveScene, LeafAccent, LeafSongPlugin, LeafSongSet, LeafSpawned, MusicClock, OnBeat};
use leafsong::scene::Scene;

/// Frames per second of the stand-in device.
const RATE: u64 = 48_000;
/// Frames per callback.
const BLOCK: u64 = 512;

/// What the device thread and the game share.
#[derive(Default)]
struct Shared {
    /// Frames played so far.
    frames: AtomicU64,
    /// When `frames` last moved (so a reader can place itself between two callbacks).
    at: Mutex<Option<Instant>>,
    paused: AtomicBool,
    stop: AtomicBool,
}

/// The stand-in audio device: a thread that advances the playback position one block per callback period.
#[derive(Resource)]
struct Device {
    shared: Arc<Shared>,
    thread: Option<JoinHandle<()>>,
    /// Length of the music, frames.
    length: u64,
}

impl Device {
    fn open(seconds: f64) -> Self {
        let shared = Arc::new(Shared::default());
        let period = Duration::from_secs_f64(BLOCK as f64 / RATE as f64);
        let inner = shared.clone();
        let thread = std::thread::spawn(move || {
            // Callbacks on an absolute schedule, as a sound card's clock: no drift from sleeping late.
            let mut next = Instant::now();
            while !inner.stop.load(Ordering::Relaxed) {
                next += period;
                std::thread::sleep(next.saturating_duration_since(Instant::now()));
                if !inner.paused.load(Ordering::Relaxed) {
                    inner.frames.fetch_add(BLOCK, Ordering::Relaxed);
                    if let Ok(mut at) = inner.at.lock() {
                        *at = Some(Instant::now());
                    }
                }
            }
        });
        Self {
            shared,
            thread: Some(thread),
            length: (seconds.max(0.0) * RATE as f64) as u64,
        }
    }

    /// Output latency: the block being played while the next is written.
    fn latency(&self) -> f64 {
        BLOCK as f64 / RATE as f64
    }

    /// Seconds into the music, between callbacks too; `None` once it has ended.
    fn position(&self) -> Option<f64> {
        let frames = self.shared.frames.load(Ordering::Relaxed);
        if frames >= self.length {
            return None;
        }
        let since = match self.shared.at.lock() {
            Ok(at) if !self.shared.paused.load(Ordering::Relaxed) => at.map_or(0.0, |a| a.elapsed().as_secs_f64()),
            _ => 0.0,
        };
        // At most one block past the last callback: the next one is due by then.
        Some(frames as f64 / RATE as f64 + since.min(BLOCK as f64 / RATE as f64))
    }

    fn seek(&self, seconds: f64) {
        self.shared
            .frames
            .store((seconds.max(0.0) * RATE as f64) as u64, Ordering::Relaxed);
        if let Ok(mut at) = self.shared.at.lock() {
            *at = Some(Instant::now());
        }
    }

    fn set_paused(&self, paused: bool) {
        self.shared.paused.store(paused, Ordering::Relaxed);
    }
}

impl Drop for Device {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

/// The backend: the device's position drives the clock; the clock's seeks and pause drive the device.
fn drive_clock(device: Res<Device>, scene: Res<ActiveScene>, mut clock: ResMut<MusicClock>, mut seeks: Local<u64>) {
    let offset = scene.music.as_ref().map_or(0.0, |m| m.offset);
    if clock.seek_count() != *seeks {
        *seeks = clock.seek_count();
        device.seek(clock.seek_target() + offset);
    }
    device.set_paused(clock.paused);
    clock.latency = device.latency();
    match device.position() {
        Some(p) => {
            if let Err(e) = clock.set_audio_position(p - offset) {
                warn!("device clock: {e}");
            }
        }
        None => clock.clear_audio_position(),
    }
}

/// What the run heard and did.
#[derive(Resource, Default)]
struct Log {
    beats: usize,
    downbeats: usize,
    accents: usize,
    spawned: usize,
    stage: usize,
    printed: f64,
}

/// The game: pauses the music at 1 s of real time, plays on at 1.5 s, seeks back to 0.5 s at 2.5 s and stops at
/// 4 s; prints what it hears.
fn play(
    real: Res<Time<Real>>,
    mut clock: ResMut<MusicClock>,
    mut log: ResMut<Log>,
    mut beats: MessageReader<OnBeat>,
    mut accents: MessageReader<LeafAccent>,
    mut spawned: MessageReader<LeafSpawned>,
    mut exit: MessageWriter<AppExit>,
) {
    for beat in beats.read() {
        log.beats += 1;
        log.downbeats += usize::from(beat.downbeat);
    }
    log.accents += accents.read().count();
    log.spawned += spawned.read().count();
    let t = real.elapsed_secs_f64();
    let stages = [1.0, 1.5, 2.5, 4.0];
    if log.stage < stages.len() && t >= stages[log.stage] {
        match log.stage {
            0 => clock.paused = true,
            1 => clock.paused = false,
            2 => clock.seek(0.5),
            _ => {
                println!(
                    "heard {} beats ({} downbeats) and {} accents; {} leaves spawned",
                    log.beats, log.downbeats, log.accents, log.spawned
                );
                exit.write(AppExit::Success);
            }
        }
        let what = ["pause", "play", "seek to 0.5 s", "stop"][log.stage];
        println!("  real {t:5.2} s: {what}");
        log.stage += 1;
    }
    if t >= log.printed + 0.5 {
        log.printed = t;
        println!(
            "  real {t:5.2} s: scene {:6.3} s (audio position {:?}, latency {:.1} ms), {} beats, {} accents, {} leaves \
             spawned",
            clock.now(),
            clock.audio_position().map(|p| (p * 1e3).round() / 1e3),
            clock.latency * 1e3,
            log.beats,
            log.accents,
            log.spawned
        );
    }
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
    let handle = match ActiveScene::build(&scene, path.parent().unwrap_or(Path::new("."))) {
        Ok(h) => h,
        Err(e) => {
            eprintln!("{}: {e}", path.display());
            return ExitCode::from(2);
        }
    };
    let offset = scene.music.as_ref().map_or(0.0, |m| m.offset);
    println!(
        "{}: {} leaves, {} beats; a stand-in audio device (silent, {RATE} Hz, {BLOCK}-frame callbacks) drives the \
         clock",
        path.display(),
        handle.leaves.leaves.len(),
        handle.leaves.beats.len()
    );
    let mut app = App::new();
    // Real time, about 60 updates a second: the device, not Bevy's clock, says where the music is.
    app.add_plugins(MinimalPlugins.set(ScheduleRunnerPlugin::run_loop(Duration::from_secs_f64(1.0 / 60.0))))
        .add_plugins(LeafSongPlugin)
        .insert_resource(Device::open(scene.duration + offset))
        .insert_resource(handle)
        .init_resource::<Log>()
        .add_systems(
            Update,
            (
                drive_clock.before(LeafSongSet::Clock),
                play.after(LeafSongSet::Lifecycle),
            )
                .run_if(resource_exists::<ActiveScene>),
        );
    match app.run() {
        AppExit::Success => ExitCode::SUCCESS,
        AppExit::Error(code) => ExitCode::from(code.get()),
    }
}
