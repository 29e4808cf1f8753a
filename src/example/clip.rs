//! `ExampleClip`: the example animation L(1..T) of paper section III, one point set per frame.

use std::path::Path;

use glam::DVec2;
use serde::{Deserialize, Serialize};

use crate::files::{self, FileError};
use crate::path::ArcPath;

/// The range a squash-and-stretch factor (a clip's or a scene group's `stretch`, see `anim::Stretch`) may take.
pub const STRETCH_RANGE: std::ops::RangeInclusive<f64> = 1.0..=2.0;

/// The style of detail (micro-movement) a clip shows; the paper's five kinds (after Desbenoit et al. 2006).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
// Command-line values only with the `cli` feature: the core does not depend on clap otherwise.
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum DetailKind {
    /// Pure trend, at most a gentle sway.
    None,
    /// Side-to-side swings, like a pendulum.
    Flutter,
    /// End-over-end rotation with a sideways drift.
    Tumble,
    /// A helical descent around a vertical axis.
    Spiral,
    /// Irregular swings and turns.
    Chaotic,
}

impl DetailKind {
    /// All kinds, in the paper's order.
    pub const ALL: [DetailKind; 5] = [
        DetailKind::None,
        DetailKind::Flutter,
        DetailKind::Tumble,
        DetailKind::Spiral,
        DetailKind::Chaotic,
    ];

    /// Lower-case name, as used on the command line and in JSON.
    pub fn name(self) -> &'static str {
        match self {
            DetailKind::None => "none",
            DetailKind::Flutter => "flutter",
            DetailKind::Tumble => "tumble",
            DetailKind::Spiral => "spiral",
            DetailKind::Chaotic => "chaotic",
        }
    }
}

/// Index ranges (half-open, `(start, end)`) of the three parts of a leaf's point list, in topology order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Parts {
    /// Leafstalk points, from the stalk's free end to the leaf base.
    pub stalk: (usize, usize),
    /// Midrib points, from the leaf base (where the stalk joins) to the tip.
    pub midrib: (usize, usize),
    /// Margin points between base and tip: one side from base to tip, then the other back.
    pub margin: (usize, usize),
}

impl Parts {
    /// Total point count the parts describe.
    pub fn point_count(&self) -> usize {
        self.margin.1
    }

    /// The ranges as a scene or clip file writes them, for messages.
    pub fn describe(&self) -> String {
        let (s, m, g) = (self.stalk, self.midrib, self.margin);
        format!(
            "stalk: ({}, {}), midrib: ({}, {}), margin: ({}, {})",
            s.0, s.1, m.0, m.1, g.0, g.1
        )
    }

    /// Whether stalk, midrib and margin are consecutive ranges from 0, the midrib with 2+ points and the margin with
    /// `min_margin`+ points.
    pub fn tiles(&self, min_margin: usize) -> bool {
        self.stalk.0 == 0
            && self.stalk.1 >= self.stalk.0
            && self.midrib.0 == self.stalk.1
            // Checked: indices read from a file may be anything, and a wrapped sum would pass.
            && self.midrib.0.checked_add(2).is_some_and(|end| self.midrib.1 >= end)
            && self.margin.0 == self.midrib.1
            && self.margin.0.checked_add(min_margin).is_some_and(|end| self.margin.1 >= end)
    }
}

/// Largest frame rate a clip, a scene or the command line may ask for: frames are resampled and sampled at it, and
/// past it the frame counts of a long scene outgrow memory.
pub const MAX_FPS: f64 = 1000.0;

/// Why a clip cannot be used. Each message names the field it is about.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ClipError {
    /// Too few frames to make a trajectory.
    #[error("field `frames`: need at least 2 frames, got {0}")]
    TooFewFrames(usize),
    /// fps not a positive finite number.
    #[error("field `fps`: must be a positive number up to {max}, got {0}", max = MAX_FPS)]
    BadFps(f64),
    /// Parts do not tile 0..N in the order stalk, midrib, margin.
    #[error(
        "field `parts`: stalk, midrib and margin must be consecutive ranges starting at 0 ({0}); midrib needs 2+ points"
    )]
    BadParts(String),
    /// A frame with a different point count than the parts.
    #[error("field `frames[{frame}]`: has {got} points, `parts` describe {expected}")]
    PointCount {
        /// Frame index.
        frame: usize,
        /// Points in that frame.
        got: usize,
        /// Points expected.
        expected: usize,
    },
    /// The rest shape has a different point count.
    #[error("field `rest`: has {got} points, `parts` describe {expected}")]
    RestPointCount {
        /// Points in the rest shape.
        got: usize,
        /// Points expected.
        expected: usize,
    },
    /// A coordinate that is NaN or infinite.
    #[error("field `{field}`: point {point} is not a finite number")]
    NonFinite {
        /// `rest` or `frames[i]`.
        field: String,
        /// Point index.
        point: usize,
    },
    /// The rest midrib has no length.
    #[error("field `rest`: the midrib has zero length")]
    ZeroLeafLength,
    /// The midrib runs from tip to base.
    #[error("field `rest`: the midrib must start at the leaf base, next to the stalk (it is listed tip first)")]
    MidribReversed,
    /// An accent frame outside the clip, or accents out of order.
    #[error("field `accents[{index}]`: frame {frame} is not inside the clip (0..{frames}) after the previous accent")]
    BadAccent {
        /// Position in the list.
        index: usize,
        /// The frame given.
        frame: usize,
        /// Frames in the clip.
        frames: usize,
    },
    /// A squash-and-stretch factor outside 1..=2.
    #[error("field `stretch`: {0} is not between 1 and 2")]
    BadStretch(f64),
}

/// An example falling-leaf clip: N points per frame in topology order (leafstalk, midrib, margin).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExampleClip {
    /// Name, unique in a library.
    pub name: String,
    /// The detail style the clip shows.
    pub kind: DetailKind,
    /// Frames per second of the clip.
    pub fps: f64,
    /// Where stalk, midrib and margin sit in each frame's point list.
    pub parts: Parts,
    /// The flat, unbent leaf, in any placement.
    pub rest: Vec<DVec2>,
    /// L(t): the drawn leaf, one point list per frame, scene units, y up.
    pub frames: Vec<Vec<DVec2>>,
    /// Accent frames set by hand, increasing (music sync lands accents on beats). Each unit that contains one uses
    /// it instead of the turning point found in the motion.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub accents: Option<Vec<usize>>,
    /// Squash-and-stretch of leaves posed from this clip: up to this factor along their motion (and its inverse
    /// across it), 1 to 2; off when absent. A scene group's `stretch` overrides it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stretch: Option<f64>,
}

/// The fraction of midrib arc length, from the stalk, where the local origin O(t) sits (paper section III).
pub const ORIGIN_FRACTION: f64 = 1.0 / 3.0;

impl ExampleClip {
    /// Checks the structure and values; every later stage relies on it.
    pub fn validate(&self) -> Result<(), ClipError> {
        // Bounded as a scene's frame rate is: a clip's frames are resampled to it, and 1e300 frames a second would
        // ask for more memory than exists.
        if !(self.fps.is_finite() && self.fps > 0.0 && self.fps <= MAX_FPS) {
            return Err(ClipError::BadFps(self.fps));
        }
        if self.frames.len() < 2 {
            return Err(ClipError::TooFewFrames(self.frames.len()));
        }
        let p = self.parts;
        if !p.tiles(0) {
            return Err(ClipError::BadParts(p.describe()));
        }
        let n = p.point_count();
        if self.rest.len() != n {
            return Err(ClipError::RestPointCount {
                got: self.rest.len(),
                expected: n,
            });
        }
        if let Some(i) = self.rest.iter().position(|q| !q.is_finite()) {
            return Err(ClipError::NonFinite {
                field: "rest".into(),
                point: i,
            });
        }
        for (f, frame) in self.frames.iter().enumerate() {
            if frame.len() != n {
                return Err(ClipError::PointCount {
                    frame: f,
                    got: frame.len(),
                    expected: n,
                });
            }
            if let Some(i) = frame.iter().position(|q| !q.is_finite()) {
                return Err(ClipError::NonFinite {
                    field: format!("frames[{f}]"),
                    point: i,
                });
            }
        }
        if self.leaf_length() <= 1e-12 {
            return Err(ClipError::ZeroLeafLength);
        }
        let mut prev = None;
        for (index, &frame) in self.accents.iter().flatten().enumerate() {
            if frame >= self.frames.len() || prev.is_some_and(|p| frame <= p) {
                return Err(ClipError::BadAccent {
                    index,
                    frame,
                    frames: self.frames.len(),
                });
            }
            prev = Some(frame);
        }
        if let Some(s) = self.stretch.filter(|s| !STRETCH_RANGE.contains(s)) {
            return Err(ClipError::BadStretch(s));
        }
        if p.stalk.1 > p.stalk.0 {
            let joint = self.rest[p.stalk.1 - 1];
            let mid = &self.rest[p.midrib.0..p.midrib.1];
            if joint.distance(mid[0]) > joint.distance(mid[mid.len() - 1]) {
                return Err(ClipError::MidribReversed);
            }
        }
        Ok(())
    }

    /// Number of frames.
    pub fn frame_count(&self) -> usize {
        self.frames.len()
    }

    /// Points per frame.
    pub fn point_count(&self) -> usize {
        self.parts.point_count()
    }

    /// Length in seconds, from the first frame to the last.
    pub fn duration(&self) -> f64 {
        (self.frames.len() - 1) as f64 / self.fps
    }

    /// The leaf length: the arc length of the rest shape's midrib.
    pub fn leaf_length(&self) -> f64 {
        ArcPath::new(self.midrib(&self.rest)).length()
    }

    /// The midrib points of one point list.
    pub fn midrib<'a>(&self, points: &'a [DVec2]) -> &'a [DVec2] {
        &points[self.parts.midrib.0..self.parts.midrib.1]
    }

    /// O of one point list: the point one third along the midrib's arc length from the stalk.
    pub fn origin_of(&self, points: &[DVec2]) -> DVec2 {
        let mid = ArcPath::new(self.midrib(points));
        mid.at(mid.length() * ORIGIN_FRACTION)
    }

    /// Direction angle of the midrib (base to tip) of one point list, radians.
    pub fn midrib_angle(&self, points: &[DVec2]) -> f64 {
        let m = self.midrib(points);
        let d = m[m.len() - 1] - m[0];
        d.y.atan2(d.x)
    }

    /// The midrib angle of every frame.
    pub fn midrib_angles(&self) -> Vec<f64> {
        self.frames.iter().map(|f| self.midrib_angle(f)).collect()
    }

    /// T': the origin O(t) of every frame.
    pub fn origins(&self) -> Vec<DVec2> {
        self.frames.iter().map(|f| self.origin_of(f)).collect()
    }

    /// Reads and validates a clip file.
    pub fn load(path: &Path) -> Result<Self, FileError> {
        files::read_validated(path)
    }

    /// Writes the clip as RON, atomically: one line per frame.
    pub fn save(&self, path: &Path) -> std::io::Result<()> {
        files::write_atomic(path, files::to_ron_depth(self, 2).as_bytes())
    }
}

impl files::Validated for ExampleClip {
    type Invalid = ClipError;
    fn validate(&self) -> Result<(), ClipError> {
        ExampleClip::validate(self)
    }
}
