//! The `leafsong` command line: synthesize, plot and (with no subcommand) run the main job on the embedded default.

mod analyze;
mod check;
mod examples;
mod export;
mod input;
mod plot;
mod posture;
mod render;
mod synth;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use leafsong::files::FileError;

/// Example-based, music-driven falling-leaf animation.
#[derive(Parser)]
#[command(
    name = "leafsong",
    version,
    about = "Music videos of falling leaves that dance to your song: `leafsong render --music SONG`",
    long_about = "Music videos of falling leaves that dance to your song.\n\n\
        The main job: `leafsong render --music my_song.mp3` analyses the song (beats, downbeats, loudness, \
        sections), makes a scene for it and renders the whole song to my_song.mp4 in out/render (H.264 with the \
        song as AAC; needs ffmpeg on the PATH). Add -o video.webm or -o clip.gif for other formats, --style \
        calm|dance|storm for the look, --scene-out scene.ron to keep the scene and edit it.\n\n\
        With no subcommand, leafsong renders its embedded demo scene to out/render/music_dance.mp4.",
    after_help = "Get started:\n  \
        cargo install --path .          # from a checkout; needs ffmpeg for video (apt-get install ffmpeg)\n  \
        leafsong render --music my_song.mp3 -o my_video.mp4\n  \
        leafsong render --music my_song.mp3 --style storm --leaves oak,maple --scene-out my_scene.ron\n  \
        leafsong render my_scene.ron    # after editing the scene\n\n\
        Docs: docs/music-video.md (styles), docs/scene-format.md (scenes), docs/audio.md (analysis)."
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Render a music video: `--music SONG` (a scene made from the song), or a scene with its music (ffmpeg), or PNG
    /// frames (default: the embedded music_dance scene).
    Render(render::RenderArgs),
    /// Analyse music: onsets, beats, downbeats, tempo, loudness, sections (WAV, FLAC, MP3, Ogg Vorbis, AAC/M4A).
    Analyze(analyze::AnalyzeArgs),
    /// Write every leaf's pose per frame as JSON, for other tools.
    Export(export::ExportArgs),
    /// Validate a scene file and name every problem (exit 0 or 2).
    Check {
        /// The scene (RON).
        scene: PathBuf,
    },
    /// The example library: generate, list, sheet, classify, import.
    Examples {
        #[command(subcommand)]
        command: examples::ExamplesCommand,
    },
    /// Synthesize a trajectory along a drawn trend from an example clip.
    Synth {
        #[command(flatten)]
        input: synth::SynthArgs,
        /// Print one JSON object (fps, leaf_length, frames, units, metrics).
        #[arg(long)]
        json: bool,
    },
    /// Fit the example's postures: key postures KL_m and per frame the affines A_m and weights w_m (eq. 3).
    Posture(posture::PostureArgs),
    /// Draw the paper's Figure 5 panels: T', D, T (units alternating colours), T's trend over D.
    Plot {
        #[command(flatten)]
        input: synth::SynthArgs,
        /// Output PNG.
        #[arg(short, long)]
        output: PathBuf,
    },
}

/// A failure, with the exit code it maps to: 2 for bad input, 1 for anything else.
pub(crate) struct Failure {
    code: u8,
    message: String,
}

impl From<FileError> for Failure {
    fn from(e: FileError) -> Self {
        Self {
            code: 2,
            message: e.to_string(),
        }
    }
}

pub(crate) fn fail(code: u8, message: impl Into<String>) -> Failure {
    Failure {
        code,
        message: message.into(),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // Rust ignores SIGPIPE, so a closed pipe (`leafsong analyze song.ogg | head`) made every later `println!` panic.
    // The commands that print take the default action, which ends the process quietly, as every Unix filter does
    // (their files are written to a temporary name and renamed: one ended mid-write leaves nothing half-written).
    // Rendering keeps SIGPIPE ignored: it writes frames into ffmpeg's pipe, and ffmpeg failing must come back as
    // an error that cleans up, not end the process.
    #[cfg(unix)]
    if !matches!(cli.command, Some(Command::Render(_)) | None) {
        // SAFETY: called in `main` before any other thread exists; SIG_DFL is a valid action for SIGPIPE.
        unsafe {
            libc::signal(libc::SIGPIPE, libc::SIG_DFL);
        }
    }
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("leafsong: {}", f.message);
            ExitCode::from(f.code)
        }
    }
}

fn run(cli: Cli) -> Result<(), Failure> {
    match cli.command {
        Some(Command::Analyze(args)) => analyze::run(args),
        Some(Command::Check { scene }) => check::run(scene),
        Some(Command::Render(args)) => render::run(args),
        Some(Command::Export(args)) => export::run(args),
        Some(Command::Examples { command }) => examples::run(command),
        Some(Command::Synth { input, json }) => synth::run(&input, json),
        Some(Command::Plot { input, output }) => plot::run(&input, &output),
        Some(Command::Posture(args)) => posture::run(args),
        None => main_job(),
    }
}

/// The main job on the embedded default: render the music_dance scene and its music to `out/render/music_dance.mp4`
/// (with ffmpeg; without it, PNG frames and an animated preview in `out/render`).
fn main_job() -> Result<(), Failure> {
    render::run(render::RenderArgs {
        output: PathBuf::from("out/render"),
        force: true,
        ..Default::default()
    })
}

/// A frame rate given on the command line, or `default`: positive and at most a scene's largest
/// ([`leafsong::scene::MAX_FPS`]), or a failure naming `--fps`.
pub(crate) fn positive_fps(given: Option<f64>, default: f64) -> Result<f64, Failure> {
    let fps = given.unwrap_or(default);
    let max = leafsong::scene::MAX_FPS;
    if fps.is_finite() && fps > 0.0 && fps <= max {
        Ok(fps)
    } else {
        Err(fail(
            2,
            format!("--fps: must be a positive number up to {max}, got {fps}"),
        ))
    }
}
