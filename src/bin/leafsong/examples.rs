//! `leafsong examples`: the example library: generate it, list it, look at a clip, import an artist's clip.

use std::path::{Path, PathBuf};

use clap::{Args, Subcommand};
use leafsong::example::classify::clip_features;
use leafsong::example::import::{self, ImportOptions};
use leafsong::example::{self, DetailKind, generator};
use leafsong::plot;
use serde_json::json;

use super::{Failure, fail};

/// The example library.
#[derive(Subcommand)]
pub enum ExamplesCommand {
    /// Regenerate the library clips (bit for bit the files in assets/examples/).
    Generate {
        /// Folder to write into.
        #[arg(short, long, default_value = "assets/examples")]
        output: PathBuf,
    },
    /// List the built-in clips.
    List {
        /// Print `[{"name", "kind", "fps", "frames", "points"}, ...]`.
        #[arg(long)]
        json: bool,
    },
    /// A contact sheet of a clip's frames along its path.
    Sheet {
        /// Built-in name or clip file.
        name: String,
        /// Output PNG.
        #[arg(short, long)]
        output: PathBuf,
        /// Draw every k-th frame.
        #[arg(long, default_value_t = 6)]
        every: usize,
    },
    /// The fall kind the motion classifier sees in a clip, with its features.
    Classify {
        /// Built-in name or clip file.
        name: String,
        /// Print the features as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Import point tracks (CSV `frame,point,x,y`) or an SVG with one path per frame as a clip file.
    Import(ImportArgs),
}

/// Options of `examples import`.
#[derive(Args)]
pub struct ImportArgs {
    /// A CSV of `frame,point,x,y` rows.
    #[arg(long, conflicts_with = "svg", required_unless_present = "svg")]
    csv: Option<PathBuf>,
    /// An SVG with one <path> per frame, in order.
    #[arg(long)]
    svg: Option<PathBuf>,
    /// Clip name (default: the file's stem).
    #[arg(long)]
    name: Option<String>,
    /// Frames per second.
    #[arg(long)]
    fps: f64,
    /// Points of the leafstalk, first in each frame.
    #[arg(long)]
    stalk: usize,
    /// Points of the midrib, next, from base to tip; the rest is margin.
    #[arg(long)]
    midrib: usize,
    /// Detail kind (default: what the motion classifier says).
    #[arg(long, value_enum)]
    kind: Option<DetailKind>,
    /// Coordinates grow downward (CSV from image tools); SVG is always y-down.
    #[arg(long)]
    y_down: bool,
    /// The frame whose shape is the flat rest shape.
    #[arg(long, default_value_t = 0)]
    rest_frame: usize,
    /// Output clip file (RON).
    #[arg(short, long)]
    output: PathBuf,
}

/// Runs an `examples` subcommand.
pub fn run(cmd: ExamplesCommand) -> Result<(), Failure> {
    match cmd {
        ExamplesCommand::Generate { output } => {
            for recipe in generator::library() {
                let clip = recipe.generate();
                let path = output.join(format!("{}.ron", clip.name));
                clip.save(&path)
                    .map_err(|e| fail(1, format!("{}: cannot write: {e}", path.display())))?;
                println!(
                    "wrote {} ({}, {} frames at {} fps)",
                    path.display(),
                    clip.kind.name(),
                    clip.frame_count(),
                    clip.fps
                );
            }
            Ok(())
        }
        ExamplesCommand::List { json } => {
            let clips: Vec<_> = example::builtin_names().filter_map(example::builtin).collect();
            if json {
                let list: Vec<_> = clips
                    .iter()
                    .map(|c| {
                        json!({"name": c.name, "kind": c.kind.name(), "fps": c.fps, "frames": c.frame_count(), "points": c.point_count()})
                    })
                    .collect();
                println!("{}", serde_json::Value::Array(list));
            } else {
                for c in &clips {
                    println!(
                        "{:16} {:8} {:>5} fps {:>4} frames {:>3} points",
                        c.name,
                        c.kind.name(),
                        c.fps,
                        c.frame_count(),
                        c.point_count()
                    );
                }
            }
            Ok(())
        }
        ExamplesCommand::Sheet { name, output, every } => {
            let clip = leafsong::example::load_named(&name, std::path::Path::new("."))?;
            let pm = plot::clip_sheet(&clip, every);
            plot::save_png(&pm, &output).map_err(|e| fail(1, format!("{}: cannot write: {e}", output.display())))?;
            println!("wrote {}", output.display());
            Ok(())
        }
        ExamplesCommand::Classify { name, json } => {
            let clip = leafsong::example::load_named(&name, std::path::Path::new("."))?;
            let f = clip_features(&clip);
            if json {
                println!(
                    "{}",
                    json!({"name": clip.name, "labelled": clip.kind.name(), "classified": f.kind().name(), "features": f})
                );
            } else {
                println!(
                    "{}: labelled {}, motion says {}",
                    clip.name,
                    clip.kind.name(),
                    f.kind().name()
                );
                println!("{f:#?}");
            }
            Ok(())
        }
        ExamplesCommand::Import(a) => {
            let source: &Path = a
                .csv
                .as_deref()
                .or(a.svg.as_deref())
                .ok_or_else(|| fail(2, "give --csv or --svg"))?;
            let name = a.name.clone().unwrap_or_else(|| {
                source
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_else(|| "imported".into())
            });
            let fps = super::positive_fps(Some(a.fps), a.fps)?;
            let options = ImportOptions {
                name,
                kind: a.kind,
                fps,
                stalk: a.stalk,
                midrib: a.midrib,
                y_down: a.y_down || a.svg.is_some(),
                rest_frame: a.rest_frame,
            };
            let clip = match (&a.csv, &a.svg) {
                (Some(csv), _) => import::from_csv(csv, &options)?,
                (None, Some(svg)) => import::from_svg(svg, &options)?,
                (None, None) => return Err(fail(2, "give --csv or --svg")),
            };
            clip.save(&a.output)
                .map_err(|e| fail(1, format!("{}: cannot write: {e}", a.output.display())))?;
            println!(
                "wrote {} ({}, {} frames of {} points at {} fps)",
                a.output.display(),
                clip.kind.name(),
                clip.frame_count(),
                clip.point_count(),
                clip.fps
            );
            Ok(())
        }
    }
}
