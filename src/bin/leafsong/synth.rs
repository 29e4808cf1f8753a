//! `leafsong synth`: a trajectory along a drawn trend from an example clip, optionally in time with music; and the
//! synthesis `plot` draws.

use std::path::{Path, PathBuf};

use clap::Args;
use leafsong::example;
use leafsong::plot;
use leafsong::prelude::*;
use leafsong::sync::{self, MusicSync, Rhythm, SyncOptions};
use leafsong::trajectory::curve;
use serde_json::json;

use super::{Failure, fail, positive_fps};

/// Runs `synth`: a summary, or with `json` one JSON object.
pub fn run(input: &SynthArgs, json: bool) -> Result<(), Failure> {
    let s = Synthesis::run(input)?;
    if json {
        println!("{}", s.json());
    } else {
        s.print_summary();
    }
    Ok(())
}

#[derive(Args, Clone)]
pub struct SynthArgs {
    /// Example clip: a built-in name (`leafsong examples list`), or a clip file: a name with a folder or an
    /// extension (`./mine.ron`).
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

/// One synthesized trajectory and what the `synth` and `plot` commands report about it.
pub struct Synthesis {
    /// The example's unit library the plan was chosen from (its units are indices into it).
    pub lib: UnitLibrary,
    drawn: leafsong::trajectory::ArcPath,
    /// The synthesized plan.
    pub plan: Plan,
    metrics: Metrics,
    fps: f64,
    music: Option<MusicRun>,
}

/// The music a synthesis moved with, and where the leaf started in it.
struct MusicRun {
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
    pub fn run(a: &SynthArgs) -> Result<Self, Failure> {
        let clip = example::load_named(&a.example, Path::new("."))?;
        let trend = curve::load_named(&a.trend, Path::new("."))?;
        let drawn = trend.to_path().map_err(|e| fail(2, format!("{}: {e}", a.trend)))?;
        let lib =
            UnitLibrary::new(clip, TrendOperator::default()).map_err(|e| fail(2, format!("{}: {e}", a.example)))?;
        let fps = positive_fps(a.fps, lib.trajectory.fps)?;
        let options = SynthOptions {
            mode: a.mode,
            seed: a.seed,
            placement: a.placement,
            ..SynthOptions::default()
        };
        let edits = a.edits();
        let track = TrendTrack::new(&drawn, &lib);
        if !(a.music_start.is_finite() && a.music_start >= 0.0) {
            return Err(fail(
                2,
                format!("--music-start: must be seconds >= 0, got {}", a.music_start),
            ));
        }
        let music = match &a.music {
            Some(path) => Some(MusicRun {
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
        // A pin past the plan's last unit would be silently ignored (a scene's leaves, of jittered lengths, skip
        // it; one leaf on the command line says so).
        if let Some((&step, _)) = edits.pins.range(plan.unit_count()..).next() {
            return Err(fail(
                2,
                format!(
                    "--pin {step}=...: the plan has {} units (steps 0 to {})",
                    plan.unit_count(),
                    plan.unit_count().saturating_sub(1)
                ),
            ));
        }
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
            .units(&self.lib)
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
            self.plan.unit_count(),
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

    pub fn plot(&self, output: &Path) -> Result<(), Failure> {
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
