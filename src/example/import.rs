//! Importing artists' clips: point tracks from CSV (`frame,point,x,y`) and SVG files with one path per frame (what
//! rotoscoping tools export). Topology comes from point order: the caller says how many points the stalk and the
//! midrib have (stalk first, then midrib from base to tip), and the rest of each frame is margin.

use std::collections::BTreeMap;
use std::path::Path;

use glam::DVec2;

use super::clip::{DetailKind, ExampleClip, Parts};
use crate::files::FileError;

/// What an import needs besides the points.
#[derive(Debug, Clone, PartialEq)]
pub struct ImportOptions {
    /// Clip name.
    pub name: String,
    /// Detail kind; `None` lets the motion classifier decide.
    pub kind: Option<DetailKind>,
    /// Frames per second.
    pub fps: f64,
    /// Points of the leafstalk, first in each frame.
    pub stalk: usize,
    /// Points of the midrib, next, from base to tip.
    pub midrib: usize,
    /// The coordinates grow downward (image convention): flip them to leafsong's y up.
    pub y_down: bool,
    /// The frame whose shape is the rest (flat, unbent) shape.
    pub rest_frame: usize,
}

/// Reads a CSV of `frame,point,x,y` rows (a header line is allowed; rows in any order).
pub fn from_csv(path: &Path, options: &ImportOptions) -> Result<ExampleClip, FileError> {
    let text = std::fs::read_to_string(path).map_err(|e| FileError::new(path, format!("cannot read: {e}")))?;
    let mut frames: BTreeMap<usize, BTreeMap<usize, DVec2>> = BTreeMap::new();
    for (i, line) in text.lines().enumerate() {
        let line_no = i + 1;
        let trimmed = line.trim();
        if trimmed.is_empty() || trimmed.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = trimmed.split(',').map(str::trim).collect();
        if i == 0 && fields.first().is_some_and(|f| f.parse::<f64>().is_err()) {
            continue; // header
        }
        if fields.len() != 4 {
            return Err(located(
                path,
                line_no,
                1,
                format!("expected 4 fields `frame,point,x,y`, found {}", fields.len()),
            ));
        }
        let column = |k: usize| fields[..k].iter().map(|f| f.len() + 1).sum::<usize>() + 1;
        let int = |k: usize, what: &str| {
            fields[k].parse::<usize>().map_err(|_| {
                located(
                    path,
                    line_no,
                    column(k),
                    format!("{what} `{}` is not a non-negative integer", fields[k]),
                )
            })
        };
        let num = |k: usize, what: &str| match fields[k].parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(located(
                path,
                line_no,
                column(k),
                format!("{what} `{}` is not a finite number", fields[k]),
            )),
        };
        let (f, p, x, y) = (int(0, "frame")?, int(1, "point")?, num(2, "x")?, num(3, "y")?);
        if frames.entry(f).or_default().insert(p, DVec2::new(x, y)).is_some() {
            return Err(located(path, line_no, 1, format!("frame {f} point {p} is given twice")));
        }
    }
    let mut list = Vec::with_capacity(frames.len());
    for (expected, (f, points)) in frames.into_iter().enumerate() {
        if f != expected {
            return Err(FileError::new(
                path,
                format!("frame {expected} is missing (the next frame given is {f})"),
            ));
        }
        let pts: Vec<DVec2> = points.values().copied().collect();
        if let Some((k, _)) = points.keys().enumerate().find(|(k, p)| *k != **p) {
            return Err(FileError::new(path, format!("frame {f}: point {k} is missing")));
        }
        list.push(pts);
    }
    build(path, list, options)
}

/// Reads an SVG whose `<path>` elements, in document order, are the frames (vertices of each path, curve end
/// points included, in order).
pub fn from_svg(path: &Path, options: &ImportOptions) -> Result<ExampleClip, FileError> {
    let list = crate::svg::read_paths(path, crate::svg::Curves::Vertices)?
        .into_iter()
        .map(|p| p.points)
        .collect();
    build(path, list, options)
}

fn located(path: &Path, line: usize, col: usize, message: String) -> FileError {
    FileError {
        path: path.to_path_buf(),
        position: Some((line, col)),
        message,
    }
}

/// Checks point counts, applies topology and orientation, and validates the clip.
fn build(path: &Path, mut frames: Vec<Vec<DVec2>>, o: &ImportOptions) -> Result<ExampleClip, FileError> {
    let Some(n) = frames.first().map(Vec::len) else {
        return Err(FileError::new(path, "no frames: the file holds no points"));
    };
    if let Some((f, fr)) = frames.iter().enumerate().find(|(_, fr)| fr.len() != n) {
        return Err(FileError::new(
            path,
            format!("frame {f} has {} points, frame 0 has {n}", fr.len()),
        ));
    }
    if o.stalk
        .checked_add(o.midrib)
        .and_then(|k| k.checked_add(2))
        .is_none_or(|k| k > n)
        || o.midrib < 2
    {
        return Err(FileError::new(
            path,
            format!(
                "{n} points a frame cannot hold a {}-point stalk, a {}-point midrib (2+) and a margin (2+)",
                o.stalk, o.midrib
            ),
        ));
    }
    if o.rest_frame >= frames.len() {
        return Err(FileError::new(
            path,
            format!(
                "rest frame {} is past the last frame {}",
                o.rest_frame,
                frames.len() - 1
            ),
        ));
    }
    if o.y_down {
        for p in frames.iter_mut().flatten() {
            p.y = -p.y;
        }
    }
    let parts = Parts {
        stalk: (0, o.stalk),
        midrib: (o.stalk, o.stalk + o.midrib),
        margin: (o.stalk + o.midrib, n),
    };
    let mut clip = ExampleClip {
        name: o.name.clone(),
        kind: o.kind.unwrap_or(DetailKind::None),
        fps: o.fps,
        parts,
        rest: frames[o.rest_frame].clone(),
        frames,
        accents: None,
        stretch: None,
    };
    clip.validate().map_err(|e| FileError::new(path, e.to_string()))?;
    if o.kind.is_none() {
        clip.kind = super::classify::clip_features(&clip).kind();
    }
    Ok(clip)
}
