//! `leafsong render`: a scene to a video with its music (through ffmpeg: MP4, WebM, GIF or MOV), or to PNG frames
//! and an animated preview; with `--music SONG`, the song's music video (a scene made from its analysis, or the
//! given scene synced to it); with neither, the main job on the embedded default scene.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use leafsong::render::video::{self, AudioTrack, Codec, Pending, Quality, VideoError, VideoSpec};
use leafsong::render::{self, Shot};
use leafsong::scene::SceneLeaves;
use leafsong::scene::music_video::{MusicVideo, Style};

use super::input::{frame_range, load_music_video, load_scene};
use super::{Failure, fail, positive_fps};

/// Set by the Ctrl-C handler; every render loop checks it and stops, removing its temporary files.
static CANCEL: AtomicBool = AtomicBool::new(false);

/// What `render` writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Default)]
pub enum Format {
    /// A video when ffmpeg is on the PATH (MP4, or MOV with `--transparent`), else PNG frames and a preview.
    #[default]
    Auto,
    /// H.264 MP4 with the music as AAC (needs ffmpeg).
    Mp4,
    /// VP9 WebM with the music as Opus (needs ffmpeg; encodes about 2-3 times slower than MP4 on 2 cores).
    Webm,
    /// Animated GIF, no sound, at a reduced size and frame rate (needs ffmpeg).
    Gif,
    /// ProRes 4444 MOV with alpha and the music (needs ffmpeg; for compositing).
    Mov,
    /// PNG frames, plus an animated preview (`preview.png`, APNG) for a full run.
    Png,
}

/// Options of `render`.
#[derive(Args, Clone, Default)]
pub struct RenderArgs {
    /// Scene file (default: the embedded music_dance scene; with --music, a scene made from the song).
    pub scene: Option<PathBuf>,
    /// A song (WAV, FLAC, MP3, Ogg Vorbis, AAC/M4A): render its music video, as long as the song. Alone, the scene
    /// is made from the song's analysis (sections, loudness, downbeats, hits) in a --style; with SCENE, the scene's
    /// music is replaced by the song and its leaves synced to it.
    #[arg(long, value_name = "SONG")]
    pub music: Option<PathBuf>,
    /// The look of a video made from --music alone: calm, dance (the default) or storm (docs/music-video.md).
    #[arg(long, value_enum, requires = "music")]
    pub style: Option<Style>,
    /// Leaves of a video made from --music alone, comma-separated: maple, oak, ginkgo, birch, willow, elm or
    /// drawing files (default: the style's).
    #[arg(long, value_delimiter = ',', requires = "music", value_name = "LEAF,...")]
    pub leaves: Vec<String>,
    /// Seed of a scene made from --music alone (default 0).
    #[arg(long, requires = "music")]
    pub seed: Option<u64>,
    /// Write the scene made with --music here (RON; its music path absolute), to edit and render again.
    #[arg(long, value_name = "SCENE.ron", requires = "music")]
    pub scene_out: Option<PathBuf>,
    /// Output folder (frames; a video is named after the scene or song), or a video file ending in .mp4, .webm,
    /// .gif or .mov.
    #[arg(short, long, default_value = "out/render")]
    pub output: PathBuf,
    /// Output kind: auto (by the -o extension; else a video with ffmpeg, MP4, or PNG frames and a preview without),
    /// mp4, webm (slower: VP9 takes 2-3 times H.264's time on 2 cores), gif (no sound), mov or png. `--frames`
    /// always writes PNG frames.
    #[arg(long, value_enum, default_value_t = Format::Auto)]
    pub format: Format,
    /// Encoder preset: low (small, fast), medium (the default) or high (larger; slower for H.264 and VP9).
    #[arg(long, value_enum, default_value_t = Quality::Medium)]
    pub quality: Quality,
    /// Motion blur: average N sub-frame samples over a half-frame shutter (0 or 1: off; up to 64; N times slower).
    #[arg(long, default_value_t = 0, value_parser = clap::value_parser!(u32).range(0..=64))]
    pub motion_blur: u32,
    /// No progress bar (it is also off when stderr is not a terminal).
    #[arg(short, long)]
    pub quiet: bool,
    /// Frames to render, half-open `A..B` (default: all).
    #[arg(long)]
    pub frames: Option<String>,
    /// Picture size `WxH` (default: the scene's canvas).
    #[arg(long)]
    pub size: Option<String>,
    /// Frames per second (default: the scene's).
    #[arg(long)]
    pub fps: Option<f64>,
    /// Replace existing output (frames in the output folder, or the video).
    #[arg(long)]
    pub force: bool,
    /// Fast look: a quarter of the pixels.
    #[arg(long)]
    pub preview: bool,
    /// No background, for compositing: PNGs with alpha, or with ffmpeg a ProRes 4444 MOV with alpha.
    #[arg(long)]
    pub transparent: bool,
}

fn parse_size(s: &str) -> Result<(u64, u64), Failure> {
    let (a, b) = s
        .split_once('x')
        .ok_or_else(|| fail(2, format!("--size: expected WxH, got `{s}`")))?;
    let p = |x: &str| {
        x.trim()
            .parse::<u64>()
            .map_err(|_| fail(2, format!("--size: `{x}` is not a whole number")))
    };
    Ok((p(a)?, p(b)?))
}

/// What a run writes, decided from the flags and whether ffmpeg is there.
enum Output {
    /// A video file.
    Video(Codec, PathBuf),
    /// PNG frames into the output folder, and for a full run an animated preview because ffmpeg is missing.
    Frames { preview: bool },
}

/// The animated preview beside a full run's PNG frames.
const PREVIEW: &str = "preview.png";

/// Extensions of video and image files leafsong does not write (an `-o` naming one is an error, not a folder).
const OTHER_MEDIA: [&str; 13] = [
    "mkv", "avi", "m4v", "mpg", "mpeg", "wmv", "flv", "ogv", "apng", "png", "jpg", "jpeg", "webp",
];

fn output(a: &RenderArgs, stem: &str) -> Result<Output, Failure> {
    let ext = a
        .output
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let named = match ext.as_deref() {
        Some("mp4") => Some(Format::Mp4),
        Some("webm") => Some(Format::Webm),
        Some("gif") => Some(Format::Gif),
        Some("mov") => Some(Format::Mov),
        _ => None,
    };
    // A video or image name leafsong does not write would otherwise become a folder of PNG frames by that name.
    if let (None, Some(e)) = (named, ext.as_deref())
        && OTHER_MEDIA.contains(&e)
        && !a.output.is_dir()
    {
        return Err(fail(
            2,
            format!(
                "-o {}: leafsong does not write .{e}; name an .mp4, .webm, .gif or .mov file, or a folder for PNG frames",
                a.output.display()
            ),
        ));
    }
    if a.output.is_file() && named.is_none() {
        return Err(fail(
            2,
            format!("-o {}: is a file, not a folder for the frames", a.output.display()),
        ));
    }
    let mut format = match (a.format, named) {
        (Format::Auto, Some(f)) => f,
        (f, Some(n)) if f != n => {
            return Err(fail(
                2,
                format!("-o {}: the name says {n:?}, --format says {f:?}", a.output.display()),
            ));
        }
        (f, _) => f,
    };
    if a.frames.is_some() {
        // The render-farm contract: a range is always its PNG frames, to be joined later (docs/render-farm.md).
        if !matches!(format, Format::Auto | Format::Png) {
            return Err(fail(
                2,
                "--frames writes PNG frames (join them with ffmpeg afterwards, see docs/render-farm.md); drop --format or -o FILE.mp4",
            ));
        }
        return Ok(Output::Frames { preview: false });
    }
    let have_ffmpeg = video::ffmpeg_available();
    if format == Format::Auto {
        format = match (have_ffmpeg, a.transparent) {
            (false, _) => Format::Png,
            (true, false) => Format::Mp4,
            (true, true) => Format::Mov,
        };
    }
    let codec = match format {
        Format::Png | Format::Auto => return Ok(Output::Frames { preview: !have_ffmpeg }),
        Format::Mp4 | Format::Webm | Format::Gif if a.transparent => {
            return Err(fail(
                2,
                format!(
                    "--transparent: {format:?} output has no alpha here; use --format mov (ProRes 4444) or --format png"
                ),
            ));
        }
        Format::Mp4 => Codec::H264,
        Format::Webm => Codec::Vp9,
        Format::Gif => Codec::Gif,
        Format::Mov => Codec::ProRes4444,
    };
    if !have_ffmpeg {
        return Err(fail(2, format!("--format {format:?}: {}", VideoError::NoFfmpeg)));
    }
    let dest = if named.is_some() {
        a.output.clone()
    } else {
        a.output.join(format!("{stem}.{}", codec.extension()))
    };
    Ok(Output::Video(codec, dest))
}

/// The progress bar on stderr: frames, frames per second, time left. Hidden with `--quiet` or when stderr is not a
/// terminal (logs and pipes get the final summary only).
fn progress_bar(len: usize, quiet: bool) -> ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    // The template is a constant, so the fallback never shows; a key of our own because `{per_sec}` prints six
    // decimals.
    let style = ProgressStyle::with_template("{bar:40} {pos}/{len} frames  {fps}  {elapsed} elapsed, {eta} left")
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .with_key("fps", |s: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
            let _ = write!(w, "{:.1} frames/s", s.per_sec());
        });
    ProgressBar::new(len as u64).with_style(style)
}

/// A cancelled run exits 130, as a shell does after Ctrl-C.
fn video_failure(e: VideoError) -> Failure {
    match e {
        VideoError::Cancelled => fail(130, "interrupted: no output written"),
        VideoError::NoFfmpeg => fail(2, e.to_string()),
        e => fail(1, e.to_string()),
    }
}

fn size_text(path: &Path) -> String {
    let bytes = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
    if bytes >= 1 << 20 {
        format!("{:.1} MB", bytes as f64 / 1e6)
    } else {
        format!("{} kB", bytes.div_ceil(1000))
    }
}

/// Renders a scene: a video through ffmpeg, or PNG frames (and a preview when ffmpeg is missing).
pub fn run(a: RenderArgs) -> Result<(), Failure> {
    // Ctrl-C (and SIGTERM or SIGHUP, as a farm manager or a closed terminal sends) only sets the flag: the loops
    // stop and temporary files are removed on the way out.
    let _ = ctrlc::set_handler(|| CANCEL.store(true, Ordering::Relaxed));
    let given_size = a.size.as_deref().map(parse_size).transpose()?;
    if let Some((w, h)) = given_size
        && (w == 0 || h == 0 || w > 16384 || h > 16384)
    {
        return Err(fail(2, format!("--size: 1 to 16384 pixels each way, got {w}x{h}")));
    }
    let loaded = match &a.music {
        Some(song) => {
            if a.scene.is_some() && (a.style.is_some() || !a.leaves.is_empty() || a.seed.is_some()) {
                return Err(fail(
                    2,
                    "--style, --leaves and --seed make a scene from the song: give them without SCENE",
                ));
            }
            let video = MusicVideo {
                style: a.style.unwrap_or_default(),
                leaves: a.leaves.clone(),
                size: given_size.map_or((1280, 720), |(w, h)| (w as u32, h as u32)),
                fps: positive_fps(a.fps, 30.0)?,
                seed: a.seed.unwrap_or(0),
            };
            load_music_video(a.scene.as_deref(), song, &video)?
        }
        None => load_scene(a.scene.as_deref())?,
    };
    let (scene, base, name) = (&loaded.scene, &loaded.base, &loaded.name);
    let mut fps = positive_fps(a.fps, scene.fps)?;
    let mut size = given_size.map_or(scene.canvas.size, |(w, h)| (w as u32, h as u32));
    if a.preview {
        size = ((size.0 / 2).max(1), (size.1 / 2).max(1));
    }
    let plan = output(&a, &loaded.stem)?;
    if let Output::Video(Codec::Gif, _) = plan {
        // A GIF is rendered at its own smaller size and rate, not scaled down from full frames.
        let (width, rate) = Codec::gif_limits(a.quality);
        if size.0 > width {
            size = (width, ((size.1 as u64 * width as u64 / size.0 as u64) as u32).max(1));
        }
        fps = fps.min(rate);
    }
    let range = frame_range(a.frames.as_deref(), scene, fps)?;
    if range.is_empty() {
        return Err(fail(
            2,
            format!("{name}: no frame to render ({} s at {fps} fps)", scene.duration),
        ));
    }
    match &plan {
        Output::Video(_, dest) if !a.force && dest.exists() => {
            return Err(fail(
                2,
                format!("{}: exists already (use --force to replace)", dest.display()),
            ));
        }
        Output::Frames { preview } if !a.force => {
            let clash = range.clone().find(|k| a.output.join(render::frame_name(*k)).exists());
            if let Some(k) = clash {
                return Err(fail(
                    2,
                    format!(
                        "{}: frame {k} exists already (use --force to replace)",
                        a.output.display()
                    ),
                ));
            }
            if *preview && a.output.join(PREVIEW).exists() {
                return Err(fail(
                    2,
                    format!(
                        "{}: {PREVIEW} exists already (use --force to replace)",
                        a.output.display()
                    ),
                ));
            }
        }
        _ => {}
    }
    let start = Instant::now();
    let leaves = SceneLeaves::build(scene, base).map_err(|e| fail(2, format!("{name}: {e}")))?;
    // Saved once the options are checked and the scene builds: a failed command leaves no scene file behind.
    if let (Some(out), Some(text)) = (&a.scene_out, &loaded.generated) {
        leafsong::files::write_atomic(out, text.as_bytes())
            .map_err(|e| fail(1, format!("{}: cannot write: {e}", out.display())))?;
    }
    let shot = Shot {
        leaves: &leaves,
        canvas: &scene.canvas,
        settings: render::FrameSettings {
            size,
            fps,
            transparent: a.transparent,
        },
        motion_blur: a.motion_blur,
    };
    let count = range.len();
    let bar = progress_bar(count, a.quiet);
    let what = format!(
        "{name}: {} leaves, frames {}..{} at {}x{}, {fps} fps{}",
        leaves.leaves.len(),
        range.start,
        range.end,
        size.0,
        size.1,
        if a.motion_blur > 1 {
            format!(", motion blur x{}", a.motion_blur)
        } else {
            String::new()
        }
    );
    match plan {
        Output::Video(codec, dest) => {
            let audio = scene.music.as_ref().map(|m| AudioTrack {
                path: leafsong::files::resolve(base, &m.path),
                offset: m.offset,
            });
            let spec = VideoSpec {
                size,
                fps,
                frames: count,
                codec,
                quality: a.quality,
                audio: audio.clone(),
            };
            let dest = video::encode(
                &shot,
                range.clone(),
                &spec,
                &dest,
                &|n| bar.set_position(n as u64),
                &CANCEL,
            )
            .map_err(video_failure)?;
            bar.finish_and_clear();
            let secs = start.elapsed().as_secs_f64();
            let music = match (&audio, &loaded.music_name) {
                (Some(t), Some(n)) if codec.has_audio() => format!("music {n} from {} s", t.offset),
                _ => "no music".into(),
            };
            let kind = codec.describe();
            println!(
                "rendered {what} -> {} ({kind}, {:.1} s, {music}; {}) in {secs:.1} s ({:.1} frames/s)",
                dest.display(),
                spec.duration(),
                size_text(&dest),
                count as f64 / secs.max(1e-9)
            );
            if codec == Codec::Gif && audio.is_some() {
                println!(
                    "note: a GIF has no sound; for a video with the music use -o {}.mp4 (or .webm)",
                    loaded.stem
                );
            }
        }
        Output::Frames { preview } => {
            // Frames go to a staging folder first and move in only when all are done, so an interrupted or failed
            // run leaves none of them.
            let staging = Pending::new(&a.output.join("frames")).map_err(video_failure)?;
            let files = render::render_pngs(&shot, range.clone(), staging.path(), &|| bar.inc(1), &CANCEL).map_err(
                |e| match e.kind() {
                    std::io::ErrorKind::Interrupted => video_failure(VideoError::Cancelled),
                    _ => fail(1, format!("{}: cannot write: {e}", a.output.display())),
                },
            )?;
            bar.finish_and_clear();
            let preview_file = if preview {
                Some(write_preview(&shot, range.clone(), &a.output.join(PREVIEW)).map_err(video_failure)?)
            } else {
                None
            };
            if CANCEL.load(Ordering::Relaxed) {
                return Err(video_failure(VideoError::Cancelled));
            }
            for f in &files {
                let Some(file_name) = f.file_name() else { continue };
                let to = a.output.join(file_name);
                std::fs::rename(f, &to).map_err(|e| fail(1, format!("{}: cannot write: {e}", to.display())))?;
            }
            drop(staging);
            let secs = start.elapsed().as_secs_f64();
            println!(
                "rendered {what} -> {} ({} PNG files, {:.1} frames/s)",
                a.output.display(),
                files.len(),
                files.len() as f64 / secs.max(1e-9)
            );
            if let Some(p) = preview_file {
                println!(
                    "animated preview (APNG, opens in a web browser): {} ({})",
                    p.display(),
                    size_text(&p)
                );
                println!(
                    "ffmpeg is not on the PATH, so no MP4 was made: install it (`apt-get install ffmpeg`, \
                     `brew install ffmpeg`, or ffmpeg.org) and run this again for a video with the music"
                );
            }
        }
    }
    Ok(())
}

/// Width of the animated preview, pixels, and its frame rate: small, since APNG stores every frame whole.
const PREVIEW_WIDTH: u32 = 320;
const PREVIEW_FPS: f64 = 10.0;
/// At most this many preview frames (about 1.5 MB at 320x180): a long scene's preview skips more frames instead.
const PREVIEW_MAX_FRAMES: usize = 300;

/// The animated preview of a run without ffmpeg: every n-th frame at [`PREVIEW_WIDTH`], about [`PREVIEW_FPS`].
fn write_preview(shot: &Shot, range: std::ops::Range<usize>, dest: &Path) -> Result<PathBuf, VideoError> {
    use rayon::prelude::*;
    let (w, h) = shot.settings.size;
    let pw = w.min(PREVIEW_WIDTH);
    let ph = ((h as u64 * pw as u64 / w as u64) as u32).max(1);
    let step =
        ((shot.settings.fps / PREVIEW_FPS).round().max(1.0) as usize).max(range.len().div_ceil(PREVIEW_MAX_FRAMES));
    let small = Shot {
        settings: render::FrameSettings {
            size: (pw, ph),
            ..shot.settings
        },
        ..*shot
    };
    let frames: Vec<usize> = range.step_by(step).collect();
    let pixmaps: Vec<_> = frames.par_iter().map(|&k| small.frame(k)).collect();
    if CANCEL.load(Ordering::Relaxed) {
        return Err(VideoError::Cancelled);
    }
    video::write_apng(&pixmaps, shot.settings.fps / step as f64, dest)
}
