//! The `leafsong` command line: synthesize, plot and (with no subcommand) run the main job on the embedded default.

mod analyze;
mod check;
mod examples;
mod render;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};
use leafsong::example::{self, ExampleClip};
use leafsong::files::FileError;
use leafsong::leaf::{self, LeafDrawing};
use leafsong::plot;
use leafsong::posture::{FitModel, KeyChoice, PostureFit, Retarget};
use leafsong::prelude::*;
use leafsong::sync::{self, MusicSync, Rhythm, SyncOptions};
use leafsong::trajectory::curve;
use serde_json::json;

/// Example-based, music-driven falling-leaf animation.
#[derive(Parser)]
#[command(name = "leafsong", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Analyse music: onsets, beats and the tempo curve of an audio file (WAV, FLAC, MP3, Ogg Vorbis).
    Analyze(analyze::AnalyzeArgs),
    /// Render a scene to a video with its music (ffmpeg), or PNG frames (default: the embedded music_dance scene).
    Render(render::RenderArgs),
    /// Write every leaf's pose per frame as JSON, for other tools.
    Export(render::ExportArgs),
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
        input: SynthArgs,
        /// Print one JSON object (fps, leaf_length, frames, units, metrics).
        #[arg(long)]
        json: bool,
    },
    /// Fit the example's postures: key postures KL_m and per frame the affines A_m and weights w_m (eq. 3).
    Posture {
        /// Example clip: a built-in name or a clip RON file.
        #[arg(long, default_value = "flutter_sketch")]
        example: String,
        /// Number of key postures, chosen as the extreme shapes (default: by the residual knee, at most 8).
        #[arg(long, conflicts_with = "key_frames")]
        keys: Option<usize>,
        /// Key postures at these frames, comma-separated.
        #[arg(long, value_delimiter = ',')]
        key_frames: Option<Vec<usize>>,
        /// Model: shared (Bregler's shared affine, fitted jointly) or paper (eq. 6 per key, then the QP).
        #[arg(long, value_enum, default_value_t = FitModel::default())]
        fit: FitModel,
        /// Print one JSON object (keys, frames with t, weights, affines, residual).
        #[arg(long)]
        json: bool,
        /// Leaf to retarget onto: a built-in drawing (maple, oak, ginkgo, birch, willow, elm) or a drawing RON file.
        #[arg(long)]
        leaf: Option<String>,
        /// Write the posture sheet: example frames above (keys in red), the retargeted leaf below.
        #[arg(long, requires = "leaf")]
        sheet: Option<PathBuf>,
    },
    /// Draw the paper's Figure 5 panels: T', D, T (units alternating colours), T's trend over D.
    Plot {
        #[command(flatten)]
        input: SynthArgs,
        /// Output PNG.
        #[arg(short, long)]
        output: PathBuf,
    },
}

#[derive(Args, Clone)]
struct SynthArgs {
    /// Example clip: a built-in name (flutter_sketch, tumble_sketch, spiral_sketch, chaotic_sketch, none_sketch)
    /// or a clip RON file.
    #[arg(long, default_value = "flutter_sketch")]
    example: String,
    /// Trend curve: a RON file `(kind: Polyline|Bezier, points: [(x, y), ...])` or a built-in name (straight,
    /// curved, s_curve).
    #[arg(long, default_value = "s_curve")]
    trend: String,
    /// Seed of the unit choice among near-equal candidates.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Matcher: paper (greedy eq. 1) or global (beam search with seam cost).
    #[arg(long, value_enum, default_value_t = MatchMode::default())]
    mode: MatchMode,
    /// Placement: trend (the example's detail laid along the drawn trend, turning with it), upright (along the
    /// trend, detail frame kept upright) or rigid (the paper's translated units, each carrying its own drift).
    #[arg(long, value_enum, default_value_t = Placement::default())]
    placement: Placement,
    /// Pin a unit at a step of the sequence: STEP=UNIT, or STEP=UNITm for the mirrored unit (repeatable). `plot`
    /// numbers the units, `synth --json` lists each step's `source` and `mirrored`.
    #[arg(long = "pin", value_name = "STEP=UNIT[m]", value_parser = parse_pin)]
    pins: Vec<(usize, (usize, bool))>,
    /// Example units never to use (comma-separated unit numbers), unless pinned.
    #[arg(long, value_delimiter = ',', value_name = "UNIT,...")]
    exclude: Vec<usize>,
    /// Output frame rate (default: the example's).
    #[arg(long)]
    fps: Option<f64>,
    /// Move in time with this music (WAV, FLAC, MP3, Ogg Vorbis): accents land on its beats.
    #[arg(long)]
    music: Option<PathBuf>,
    /// Music time at which the leaf starts, seconds.
    #[arg(long, default_value_t = 0.0, requires = "music")]
    music_start: f64,
    /// Beat or marker file overriding the detected beats (one time a line, or Audacity labels).
    #[arg(long, requires = "music", conflicts_with = "tempo")]
    beats: Option<PathBuf>,
    /// A fixed tempo overriding the detected beats: BPM, or BPM@OFFSET (first beat, seconds).
    #[arg(long, requires = "music")]
    tempo: Option<String>,
}

/// `STEP=UNIT` or `STEP=UNITm` (mirrored).
fn parse_pin(v: &str) -> Result<(usize, (usize, bool)), String> {
    let bad = || format!("`{v}` is not STEP=UNIT or STEP=UNITm (step and unit are whole numbers)");
    let (step, unit) = v.split_once('=').ok_or_else(bad)?;
    let (unit, mirrored) = match unit.trim().strip_suffix('m') {
        Some(u) => (u, true),
        None => (unit.trim(), false),
    };
    Ok((
        step.trim().parse().map_err(|_| bad())?,
        (unit.parse().map_err(|_| bad())?, mirrored),
    ))
}

impl SynthArgs {
    /// The pins and exclusions given.
    fn edits(&self) -> Edits {
        Edits {
            pins: self.pins.iter().copied().collect(),
            excluded: self.exclude.iter().copied().collect(),
        }
    }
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
        Some(Command::Export(args)) => render::export(args),
        Some(Command::Examples { command }) => examples::run(command),
        Some(Command::Synth { input, json }) => {
            let s = Synthesis::run(&input)?;
            if json {
                println!("{}", s.json());
            } else {
                s.print_summary();
            }
            Ok(())
        }
        Some(Command::Plot { input, output }) => {
            let s = Synthesis::run(&input)?;
            s.plot(&output)?;
            println!("wrote {}", output.display());
            // The steps as numbered in the plot: what `--pin STEP=UNIT[m]` and `--exclude UNIT` name.
            for (i, u) in s.plan.units.iter().enumerate() {
                let m = if u.mirrored { "m" } else { "" };
                println!("step {i}: unit {}{m} (--pin {i}={}{m})", u.source, u.source);
            }
            Ok(())
        }
        Some(Command::Posture {
            example,
            keys,
            key_frames,
            fit,
            json,
            leaf,
            sheet,
        }) => {
            let clip = load_clip(&example)?;
            let choice = match (keys, key_frames) {
                (_, Some(frames)) => KeyChoice::Frames(frames),
                (Some(m), None) => KeyChoice::Count(m),
                (None, None) => KeyChoice::default(),
            };
            let result = PostureFit::fit(&clip, &choice, fit).map_err(|e| fail(2, format!("{example}: {e}")))?;
            if json {
                let frames: Vec<_> = result
                    .frames
                    .iter()
                    .enumerate()
                    .map(|(f, p)| {
                        let affines: Vec<[f64; 6]> = p
                            .affines
                            .iter()
                            .map(|a| {
                                let (m, t) = (a.matrix2, a.translation);
                                [m.x_axis.x, m.y_axis.x, t.x, m.x_axis.y, m.y_axis.y, t.y]
                            })
                            .collect();
                        json!({"t": f as f64 / clip.fps, "weights": p.weights, "affines": affines, "residual": p.residual})
                    })
                    .collect();
                println!("{}", json!({"keys": result.keys, "frames": frames}));
            } else {
                println!(
                    "example `{}`: {} key postures at frames {:?} ({:?} fit); residual mean {:.2e}, max {:.2e}",
                    clip.name,
                    result.keys.len(),
                    result.keys,
                    fit,
                    result.mean_residual(),
                    result.max_residual()
                );
                if !result.rank_deficient_keys.is_empty() {
                    println!(
                        "keys with collinear points (pseudo-inverse used): {:?}",
                        result.rank_deficient_keys
                    );
                }
            }
            if let (Some(leaf), Some(sheet)) = (leaf, sheet) {
                let drawing = load_leaf(&leaf)?;
                let retarget =
                    Retarget::from_drawing(&drawing.points, &drawing.parts, &clip.rest, &clip.parts, &result);
                let pm = plot::posture_sheet(&clip, &result, &drawing, &retarget, 12);
                plot::save_png(&pm, &sheet).map_err(|e| fail(1, format!("{}: cannot write: {e}", sheet.display())))?;
                if !json {
                    println!("wrote {}", sheet.display());
                }
            }
            Ok(())
        }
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

struct Synthesis {
    lib: UnitLibrary,
    drawn: leafsong::trajectory::ArcPath,
    plan: Plan,
    metrics: Metrics,
    fps: f64,
    music: Option<Music>,
}

/// The music a synthesis moved with, and where the leaf started in it.
struct Music {
    sync: MusicSync,
    start: f64,
}

/// The rhythm of `--music`, with `--beats` or `--tempo` applied.
fn load_rhythm(a: &SynthArgs, path: &Path) -> Result<Rhythm, Failure> {
    let tempo = match &a.tempo {
        Some(tempo) => {
            let (bpm, offset) = tempo.split_once('@').unwrap_or((tempo, "0"));
            let num = |v: &str| {
                v.trim()
                    .parse::<f64>()
                    .map_err(|_| fail(2, format!("--tempo: `{tempo}` is not BPM or BPM@OFFSET")))
            };
            Some((num(bpm)?, num(offset)?))
        }
        None => None,
    };
    let overrides = sync::Overrides {
        beats: a.beats.clone(),
        tempo,
        ..sync::Overrides::default()
    };
    Rhythm::load(path, &overrides).map_err(|e| match e {
        sync::RhythmError::File(f) => f.into(),
        sync::RhythmError::Grid { what, source } if what == "tempo" => fail(2, format!("--tempo: {source}")),
        other => fail(2, other.to_string()),
    })
}

impl Synthesis {
    fn run(a: &SynthArgs) -> Result<Self, Failure> {
        let clip = load_clip(&a.example)?;
        let trend = load_trend(&a.trend)?;
        let drawn = trend.to_path().map_err(|e| fail(2, format!("{}: {e}", a.trend)))?;
        let lib =
            UnitLibrary::new(clip, TrendOperator::default()).map_err(|e| fail(2, format!("{}: {e}", a.example)))?;
        let fps = a.fps.unwrap_or(lib.trajectory.fps);
        if !(fps.is_finite() && fps > 0.0) {
            return Err(fail(2, format!("--fps: must be a positive number, got {fps}")));
        }
        let options = SynthOptions {
            mode: a.mode,
            seed: a.seed,
            placement: a.placement,
            ..SynthOptions::default()
        };
        let edits = a.edits();
        let track = TrendTrack::new(&drawn, &lib);
        let music = match &a.music {
            Some(path) => Some(Music {
                sync: MusicSync::new(load_rhythm(a, path)?, SyncOptions::default()),
                start: a.music_start,
            }),
            None => None,
        };
        let plan = match &music {
            Some(m) => m.sync.plan(&lib, &track, &options, &edits, m.start),
            None => lib.plan(&track, &options, &edits),
        }
        .map_err(|e| fail(2, e.to_string()))?;
        let metrics = Metrics::measure(&lib, &plan, &drawn);
        Ok(Self {
            lib,
            drawn,
            plan,
            metrics,
            fps,
            music,
        })
    }

    fn json(&self) -> serde_json::Value {
        let frames: Vec<_> = (0..self.plan.frame_count(self.fps))
            .map(|k| {
                let t = Plan::frame_time(k, self.fps);
                let o = self.plan.origin_at(&self.lib, t);
                json!({"t": t, "origin": [o.x, o.y]})
            })
            .collect();
        let units: Vec<_> = self
            .plan
            .units
            .iter()
            .zip(self.plan.unit_frames(self.fps))
            .map(|(u, r)| {
                json!({"source": u.source, "mirrored": u.mirrored, "start_frame": r.start, "end_frame": r.end,
                       "rate": u.rate})
            })
            .collect();
        let mut out = json!({
            "fps": self.fps,
            "leaf_length": self.lib.leaf_length(),
            "frames": frames,
            "units": units,
            "metrics": self.metrics,
        });
        if let Some(m) = &self.music {
            // Accents as planned, and as found again in the output motion, both in music seconds.
            let accents: Vec<f64> = sync::detect::planned_accents(&self.lib, &self.plan)
                .iter()
                .map(|a| a + m.start)
                .collect();
            let found: Vec<f64> = sync::output_accents(&self.lib, &self.plan, self.fps)
                .iter()
                .map(|a| a + m.start)
                .collect();
            let mut report = sync::SyncReport::new();
            report.add(
                &found,
                &accents,
                &m.sync.rhythm.beats,
                1.0 / self.fps + sync::detect::TOLERANCE_EXTRA,
                &self.plan,
            );
            out["accents_s"] = json!(accents);
            out["music"] = json!({
                "start_s": m.start,
                "beats_s": m.sync.rhythm.beats,
                "output_accents_s": found,
                "on_beat_share": report.share(),
                "on_grid_share": report.grid_share(),
                "visible_per_planned": report.visible_per_planned(),
                "mean_abs_ln_rate": report.mean_abs_ln_rate,
                "rate_range": [report.rate_min, report.rate_max],
            });
        }
        out
    }

    fn print_summary(&self) {
        let m = &self.metrics;
        println!(
            "example `{}` ({}): {} frames at {} fps, {} units ({} complete), period {:.2} s",
            self.lib.clip.name,
            self.lib.clip.kind.name(),
            self.lib.clip.frame_count(),
            self.lib.trajectory.fps,
            self.lib.trajectory.units.len(),
            self.lib.trajectory.units.iter().filter(|u| u.complete).count(),
            self.lib.trajectory.period_frames / self.lib.trajectory.fps,
        );
        println!(
            "synthesized: {} units, {:.2} s, {} frames at {} fps",
            self.plan.units.len(),
            self.plan.duration,
            self.plan.frame_count(self.fps),
            self.fps
        );
        println!(
            "trend fidelity: mean {:.3}, max {:.3} leaf lengths; seams flagged {:.0}%; longest run {}; swing amplitude {:.2} (example {:.2})",
            m.trend_mean,
            m.trend_max,
            100.0 * m.seams_flagged,
            m.longest_run,
            m.detail.swing_amplitude,
            m.example_detail.swing_amplitude
        );
        println!("{:>8} {:>10} {:>10}", "t (s)", "x", "y");
        let n = self.plan.frame_count(self.fps);
        let every = (self.fps / 2.0).round().max(1.0) as usize;
        for k in (0..n).step_by(every) {
            let t = Plan::frame_time(k, self.fps);
            let o = self.plan.origin_at(&self.lib, t);
            println!("{t:>8.2} {:>10.3} {:>10.3}", o.x, o.y);
        }
    }

    fn plot(&self, output: &Path) -> Result<(), Failure> {
        let pm = match &self.music {
            Some(m) => {
                let found: Vec<f64> = sync::output_accents(&self.lib, &self.plan, self.fps)
                    .iter()
                    .map(|a| a + m.start)
                    .collect();
                plot::sync_chart(&self.lib, &self.plan, &m.sync.rhythm, m.start, &found, 1.0 / self.fps)
            }
            None => plot::figure5(&self.lib, &self.plan, &self.drawn),
        };
        plot::save_png(&pm, output).map_err(|e| fail(1, format!("{}: cannot write: {e}", output.display())))
    }
}

pub(crate) fn load_clip(name_or_path: &str) -> Result<ExampleClip, Failure> {
    let path = Path::new(name_or_path);
    if path.exists() || name_or_path.ends_with(".ron") {
        return Ok(ExampleClip::load(path)?);
    }
    example::builtin(name_or_path).ok_or_else(|| {
        fail(
            2,
            format!(
                "{name_or_path}: no such clip file or built-in example (built-ins: {})",
                example::builtin_names().collect::<Vec<_>>().join(", ")
            ),
        )
    })
}

fn load_trend(name_or_path: &str) -> Result<TrendCurve, Failure> {
    let path = Path::new(name_or_path);
    if path.exists() || name_or_path.ends_with(".ron") {
        return Ok(TrendCurve::load(path)?);
    }
    curve::builtin(name_or_path).ok_or_else(|| {
        fail(
            2,
            format!(
                "{name_or_path}: no such trend file or built-in trend (built-ins: {})",
                curve::BUILTIN_NAMES.join(", ")
            ),
        )
    })
}

fn load_leaf(name_or_path: &str) -> Result<LeafDrawing, Failure> {
    let path = Path::new(name_or_path);
    if path.exists() || name_or_path.ends_with(".ron") {
        return Ok(LeafDrawing::load(path)?);
    }
    leaf::builtin(name_or_path).ok_or_else(|| {
        fail(
            2,
            format!(
                "{name_or_path}: no such leaf file or built-in leaf (built-ins: {})",
                leaf::BUILTIN_NAMES.join(", ")
            ),
        )
    })
}
