//! End-to-end video benchmark: a 60 s, 1920x1080, 30 fps MP4 (libx264 preset veryfast, yuv420p, the bundled music
//! as AAC) rendered and encoded exactly as `leafsong render` does (frames rasterized in parallel, piped in order to
//! ffmpeg), timed from scene build to the finished file. The figures for docs/benchmarks.md.
//!
//! ```sh
//! cargo run --release --example video_bench                  # both workloads
//! cargo run --release --example video_bench -- calm          # or one: calm | dense
//! cargo run --release --example video_bench -- song 180 1920x1080   # a music video of a generated song
//! ```
//!
//! `song [SECONDS] [WxH]` (default 180 s at 1920x1080) is `leafsong render --music SONG` end to end: a generated
//! 120 BPM song (WAV, `audio::testsong::song`) analysed from cold (a fresh cache folder), its sections found, the
//! dance scene made, built and rendered to MP4 with the song; reported as seconds per second of song (issue 17's
//! target: at most 2).
//!
//! Workloads: `calm`, the default scene (scenes/calm_drift.ron) stretched to 60 s with its groups looping; `dense`,
//! the raster benchmark's 500 leaves on screen (benches/render.rs). Needs ffmpeg on the PATH. Other builds on the
//! machine slow it down: the load average is printed before and after, so say it with the figures. After each
//! video it also times the rasterization alone (no encoder), to show where the time goes.

use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use leafsong::render::video::{self, AudioTrack, Codec, Quality, VideoSpec};
use leafsong::render::{FrameSettings, Shot};
use leafsong::scene::{Scene, SceneLeaves};
use rayon::prelude::*;

const DENSE: &str = include_str!("../tests/common/dense_500.ron");

fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "?".into())
}

fn run(name: &str, mut scene: Scene) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    scene.duration = 60.0;
    let (w, h, fps) = (1920, 1080, 30.0);
    let frames = (scene.duration * fps).round() as usize;
    let out = std::env::temp_dir().join(format!("leafsong_video_bench_{name}.mp4"));
    println!("{name}: load average before {}", load_average());
    let start = Instant::now();
    let leaves = SceneLeaves::build(&scene, &root.join("scenes")).unwrap_or_else(|e| panic!("{name}: {e}"));
    let built = start.elapsed().as_secs_f64();
    let shot = Shot {
        leaves: &leaves,
        canvas: &scene.canvas,
        settings: FrameSettings {
            size: (w, h),
            fps,
            transparent: false,
        },
        motion_blur: 0,
    };
    let spec = VideoSpec {
        size: (w, h),
        fps,
        frames,
        codec: Codec::H264,
        quality: Quality::Medium,
        audio: Some(AudioTrack {
            path: root.join("assets/music/falling_light.ogg"),
            offset: 0.0,
        }),
    };
    let visible = leafsong::render::raster::sprites_at(&leaves, 5.0).len();
    video::encode(&shot, 0..frames, &spec, &out, &|_| {}, &AtomicBool::new(false))
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    let secs = start.elapsed().as_secs_f64();
    let bytes = std::fs::metadata(&out).map(|m| m.len()).unwrap_or(0);
    println!(
        "{name}: {frames} frames {w}x{h} at {fps} fps ({} leaves, {visible} on screen at 5 s): {secs:.1} s end to end \
         (scene build {built:.1} s), {:.1} frames/s, {:.2}x real time, {:.1} MB; load average after {}",
        leaves.leaves.len(),
        frames as f64 / secs,
        secs / scene.duration,
        bytes as f64 / 1e6,
        load_average()
    );
    let _ = std::fs::remove_file(&out);
    // The split: the same frames rasterized (and made straight RGBA, as for the pipe) with no encoder running.
    let start = Instant::now();
    let sum: usize = (0..frames)
        .into_par_iter()
        .map(|k| video::straight_rgba(shot.frame(k))[0] as usize)
        .sum();
    let raster = start.elapsed().as_secs_f64();
    println!(
        "{name}: rasterizing alone {raster:.1} s ({:.1} frames/s, checksum {sum}); load average after {}",
        frames as f64 / raster,
        load_average()
    );
}

/// `leafsong render --music SONG` end to end on a generated song of `seconds` at `size`.
fn song_video(seconds: f64, size: (u32, u32)) {
    use leafsong::audio::{self, AnalyzeOptions, sections};
    use leafsong::scene::music_video::{self, MusicVideo};
    let dir = std::env::temp_dir().join(format!("leafsong_video_bench_song_{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a temporary folder");
    // A cold analysis: the platform cache folder (dirs: XDG_CACHE_HOME) points at a fresh one.
    // SAFETY: set before any other thread starts.
    unsafe { std::env::set_var("XDG_CACHE_HOME", dir.join("cache")) };
    let song = leafsong::audio::testsong::song(44_100, seconds, 120.0, 120.0);
    let wav = dir.join("song.wav");
    let spec = hound::WavSpec {
        channels: 1,
        sample_rate: song.rate,
        bits_per_sample: 16,
        sample_format: hound::SampleFormat::Int,
    };
    let mut w = hound::WavWriter::create(&wav, spec).expect("song.wav");
    for x in song.mono() {
        w.write_sample((x.clamp(-1.0, 1.0) * 32767.0) as i16).expect("a sample");
    }
    w.finalize().expect("song.wav");
    let (w, h) = size;
    println!("song {seconds} s at {w}x{h}: load average before {}", load_average());
    let start = Instant::now();
    let analysis = audio::analyze(&wav, &AnalyzeOptions::default()).expect("the song analyses");
    let found = sections::find(&analysis, &sections::SectionParams::default());
    let analysed = start.elapsed().as_secs_f64();
    let options = MusicVideo {
        size,
        ..Default::default()
    };
    let scene = music_video::scene(&wav.to_string_lossy(), &analysis, &found, &options);
    let leaves = SceneLeaves::build(&scene, &dir).unwrap_or_else(|e| panic!("song: {e}"));
    let built = start.elapsed().as_secs_f64() - analysed;
    let fps = scene.fps;
    let frames = (scene.duration * fps).round() as usize;
    let shot = Shot {
        leaves: &leaves,
        canvas: &scene.canvas,
        settings: FrameSettings {
            size,
            fps,
            transparent: false,
        },
        motion_blur: 0,
    };
    let spec = VideoSpec {
        size,
        fps,
        frames,
        codec: Codec::H264,
        quality: Quality::Medium,
        audio: Some(AudioTrack {
            path: wav.clone(),
            offset: 0.0,
        }),
    };
    let out = dir.join("song.mp4");
    video::encode(&shot, 0..frames, &spec, &out, &|_| {}, &AtomicBool::new(false)).unwrap_or_else(|e| panic!("{e}"));
    let secs = start.elapsed().as_secs_f64();
    println!(
        "song {:.1} s at {w}x{h}: {secs:.1} s end to end ({:.2} s per second of song; analysis and sections {analysed:.1} s, \
         scene build {built:.1} s, {} leaves, {} sections), {:.1} frames/s; load average after {}",
        scene.duration,
        secs / scene.duration,
        leaves.leaves.len(),
        found.len(),
        frames as f64 / (secs - analysed - built).max(1e-9),
        load_average()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

fn main() {
    if !video::ffmpeg_available() {
        println!("video_bench: skipped, ffmpeg is not on the PATH (apt-get install ffmpeg)");
        return;
    }
    let which: Vec<String> = std::env::args().skip(1).collect();
    if which.first().map(String::as_str) == Some("song") {
        let seconds = which.get(1).and_then(|s| s.parse().ok()).unwrap_or(180.0);
        let size = which
            .get(2)
            .and_then(|s| s.split_once('x'))
            .and_then(|(a, b)| Some((a.parse().ok()?, b.parse().ok()?)))
            .unwrap_or((1920, 1080));
        song_video(seconds, size);
        return;
    }
    let wants = |n: &str| which.is_empty() || which.iter().any(|w| w == n);
    if wants("calm") {
        let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/calm_drift.ron"))
            .expect("scenes/calm_drift.ron");
        let mut scene = Scene::parse(&text, Path::new("calm_drift.ron")).unwrap_or_else(|e| panic!("{e}"));
        for g in &mut scene.groups {
            g.looping = true;
        }
        run("calm", scene);
    }
    if wants("dense") {
        let scene = Scene::parse(DENSE, Path::new("dense.ron")).unwrap_or_else(|e| panic!("{e}"));
        run("dense", scene);
    }
}
