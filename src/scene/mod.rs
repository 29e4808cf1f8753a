//! Scenes in RON: canvas, timing, music, and groups of leaves (example, trend family, drawing, palette, spawning).
//! Parsing gives `file:line:column` for syntax, unknown fields and wrong types; [`Scene::problems`] then names every
//! semantic problem by its field. `docs/scene-format.md` documents every field.

mod build;
pub mod music_video;

pub use build::{Beat, LeafInstance, ReadFiles, SceneError, SceneLeaves, load_music};

use std::path::Path;

use glam::DVec2;
use serde::{Deserialize, Serialize};

use crate::files::{self, FileError};
use crate::synth::{Edits, MatchMode, Placement};
use crate::trajectory::{CurveKind, TrendCurve};

/// The scene format version this build reads.
pub const VERSION: u32 = 1;

pub use crate::example::clip::MAX_FPS;
/// Longest scene, seconds (a day).
pub const MAX_DURATION: f64 = 86_400.0;
/// Largest trend coordinate, spread and jitter, scene units: past it, arc lengths and sample counts overflow.
pub const MAX_COORD: f64 = 1.0e6;
/// Smallest and largest leaf scale (a leaf's trend is divided by its scale).
pub const MIN_SCALE: f64 = 1.0e-3;
/// See [`MIN_SCALE`].
pub const MAX_SCALE: f64 = 1.0e3;
/// Most leaves per second a `Rate` spawn may ask for.
pub const MAX_RATE: f64 = 1000.0;
/// Most leaves in one group's `count`.
pub const MAX_COUNT: usize = 1_000_000;
pub use crate::rhythm::grid::TEMPO_RANGE;
/// Most leaves a scene may spawn in all, looping included: each holds about 1 KB of plan and is planned when the
/// scene is built, so this is some 2 GB and minutes of planning on two cores.
pub const MAX_LEAVES: usize = 2_000_000;

/// An sRGB colour.
pub type Rgb = (u8, u8, u8);

/// A scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Format version (1).
    #[serde(default = "version")]
    pub version: u32,
    /// The picture.
    #[serde(default)]
    pub canvas: Canvas,
    /// Frames per second of renders.
    #[serde(default = "fps")]
    pub fps: f64,
    /// Length in seconds.
    #[serde(default = "duration")]
    pub duration: f64,
    /// Seed of every random choice in the scene.
    #[serde(default)]
    pub seed: u64,
    /// Background music.
    #[serde(default)]
    pub music: Option<SceneMusic>,
    /// Groups of leaves.
    #[serde(default = "groups")]
    pub groups: Vec<Group>,
}

/// What the camera sees and how scene units map to pixels.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Canvas {
    /// Picture size in pixels.
    #[serde(default = "size")]
    pub size: (u32, u32),
    /// Background colour.
    #[serde(default = "background")]
    pub background: Rgb,
    /// Scene point at the picture's centre (scene units, y up).
    #[serde(default = "center")]
    pub center: (f64, f64),
    /// Scene units from the bottom to the top of the picture.
    #[serde(default = "view_height")]
    pub view_height: f64,
}

impl Default for Canvas {
    fn default() -> Self {
        Self {
            size: size(),
            background: background(),
            center: center(),
            view_height: view_height(),
        }
    }
}

/// Background music.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneMusic {
    /// Audio file, relative to the scene file.
    pub path: String,
    /// Seconds into the audio at which the scene starts.
    #[serde(default)]
    pub offset: f64,
    /// Move the leaves with the music's rhythm.
    #[serde(default = "yes")]
    pub sync: bool,
    /// Sync settings: rate bounds, rhythm weight, swing gain, gusts.
    #[serde(default)]
    pub settings: crate::sync::SyncOptions,
    /// A beat file replacing the detected beats (one time a line, or Audacity labels), relative to the scene.
    #[serde(default)]
    pub beats: Option<String>,
    /// A fixed tempo replacing the detected beats: (bpm, first beat in seconds).
    #[serde(default)]
    pub tempo: Option<(f64, f64)>,
    /// Beats per bar, and the index of the first downbeat among the beats.
    #[serde(default)]
    pub bar: Option<(usize, usize)>,
    /// A marker file (times with labels: `gust` pushes the leaves, any label can spawn a group), relative to the
    /// scene.
    #[serde(default)]
    pub markers: Option<String>,
}

/// Where a group's leaves come from over time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Spawn {
    /// All at the start.
    AtStart,
    /// Evenly, this many per second, from the start.
    Rate(f64),
    /// At these times, seconds (one leaf each; `count` is ignored).
    Times(Vec<f64>),
    /// On the music's beats: `count` leaves on every `every`-th beat from beat `first` (needs music).
    Beats {
        /// Beats between spawns.
        every: usize,
        /// First beat (index into the beats after the scene's start).
        #[serde(default)]
        first: usize,
    },
    /// A burst of `count` leaves at each music marker with this label (needs `music.markers`).
    Markers(String),
}

/// What a leaf does when its trend ends.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum AtEnd {
    /// It lies where it landed and fades out over this many seconds.
    LandAndFade(f64),
    /// It disappears.
    Despawn,
}

/// A group of leaves sharing an example, a trend family and a drawing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Group {
    /// Example clip: a library name or a clip file.
    #[serde(default = "example")]
    pub example: String,
    /// Leaf drawing: a built-in species or a drawing file.
    #[serde(default = "leaf")]
    pub leaf: String,
    /// The leaf drawing written inline (as a drawing file's contents: `(name, parts, points, veins, color)`),
    /// instead of `leaf`.
    #[serde(default)]
    pub drawing: Option<crate::leaf::LeafDrawing>,
    /// The trend curve of the group; each leaf takes it shifted by its own offset.
    #[serde(default = "trend")]
    pub trend: TrendCurve,
    /// A trend read from a file instead of `trend`: a RON trend curve or an SVG path (y-down, converted), relative
    /// to the scene file.
    #[serde(default)]
    pub trend_file: Option<String>,
    /// Each leaf's trend is shifted by a seeded offset within +-spread (scene units, x and y).
    #[serde(default)]
    pub spread: (f64, f64),
    /// Each control point of each leaf's trend moves by up to this much (scene units), seeded.
    #[serde(default)]
    pub jitter: f64,
    /// Leaf colours, one per leaf in turn (seeded).
    #[serde(default = "palette")]
    pub palette: Vec<Rgb>,
    /// Leaf scale range: multiplies the drawing and the swing.
    #[serde(default = "scale")]
    pub scale: (f64, f64),
    /// When leaves appear.
    #[serde(default = "spawn")]
    pub spawn: Spawn,
    /// How many leaves (for `AtStart` and `Rate`).
    #[serde(default = "count")]
    pub count: usize,
    /// The group's seed, mixed with the scene's.
    #[serde(default)]
    pub seed: u64,
    /// What a leaf does at the end of its trend.
    #[serde(default = "at_end")]
    pub at_end: AtEnd,
    /// Start the group over when its last leaf has spawned (an endless emitter).
    #[serde(default)]
    pub looping: bool,
    /// Unit matcher.
    #[serde(default)]
    pub mode: MatchMode,
    /// How units are placed along the trend (default: the detail laid along it; `Rigid`: the paper's translation).
    #[serde(default)]
    pub placement: Placement,
    /// Units pinned at steps of every leaf's sequence: `[(step: 2, unit: 5, mirrored: true)]`. `leafsong plot`
    /// numbers the units of a plan; `leafsong synth --json` lists each step's `source`.
    #[serde(default)]
    pub pins: Vec<Pin>,
    /// Example units never used (unless pinned).
    #[serde(default)]
    pub exclude: Vec<usize>,
    /// Squash-and-stretch along the motion, 1 to 2 (e.g. 1.3), overriding the example clip's own; off by default.
    #[serde(default)]
    pub stretch: Option<f64>,
    /// Where the group's leaves fall in a 3D world (the 3D runtime); the 2D renderers ignore it.
    #[serde(default)]
    pub plane: FallPlane,
}

/// A group's fall plane in a 3D world (y up): the scene's x axis turned `heading` degrees about the world's up axis,
/// the scene's y axis up, the scene point (0, 0) at `origin`. One scene unit is one world unit.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FallPlane {
    /// World position of the scene's (0, 0), world units.
    #[serde(default)]
    pub origin: (f64, f64, f64),
    /// Degrees about the world's up axis, counter-clockwise seen from above; 0 lays the scene's x along world x
    /// (the plane faces +z).
    #[serde(default)]
    pub heading: f64,
}

impl FallPlane {
    /// The world point (x, y, z) of scene point `p`: origin + x (cos h, 0, -sin h) + y (0, 1, 0), h the heading
    /// (a rotation about y by h applied to (x, y, 0)).
    pub fn world(&self, p: DVec2) -> (f64, f64, f64) {
        let (sin, cos) = self.heading.to_radians().sin_cos();
        (
            self.origin.0 + p.x * cos,
            self.origin.1 + p.y,
            self.origin.2 - p.x * sin,
        )
    }

    /// The plane's normal in the world (its front side): (sin h, 0, cos h).
    pub fn normal(&self) -> (f64, f64, f64) {
        let (sin, cos) = self.heading.to_radians().sin_cos();
        (sin, 0.0, cos)
    }
}

impl Default for Group {
    /// The group `()` reads as: every field at its default.
    fn default() -> Self {
        groups().remove(0)
    }
}

/// One pinned unit: example unit `unit` (mirrored or not) at step `step` of a leaf's unit sequence.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pin {
    /// Step of the sequence (0 is the first unit).
    pub step: usize,
    /// Example unit.
    pub unit: usize,
    /// Mirrored about the Y axis.
    #[serde(default)]
    pub mirrored: bool,
}

/// Highest step a pin may name (a 20 s fall is 10-40 units).
const MAX_PIN_STEP: usize = 10_000;

fn version() -> u32 {
    VERSION
}
fn fps() -> f64 {
    30.0
}
fn duration() -> f64 {
    20.0
}
fn size() -> (u32, u32) {
    (1280, 720)
}
fn background() -> Rgb {
    (28, 32, 48)
}
fn center() -> (f64, f64) {
    (0.0, -10.0)
}
fn view_height() -> f64 {
    24.0
}
fn yes() -> bool {
    true
}
fn groups() -> Vec<Group> {
    vec![files::parse_ron("()", Path::new("default group")).unwrap_or_else(|e| panic!("default group: {e}"))]
}
fn example() -> String {
    "flutter_gentle".into()
}
fn leaf() -> String {
    "maple".into()
}
fn trend() -> TrendCurve {
    TrendCurve {
        kind: CurveKind::Polyline,
        points: vec![glam::DVec2::new(0.0, 2.0), glam::DVec2::new(2.0, -22.0)],
    }
}
fn palette() -> Vec<Rgb> {
    vec![(214, 96, 36), (232, 160, 48), (176, 58, 30), (196, 140, 60)]
}
fn scale() -> (f64, f64) {
    (0.8, 1.2)
}
fn spawn() -> Spawn {
    Spawn::Rate(1.0)
}
fn count() -> usize {
    12
}
fn at_end() -> AtEnd {
    AtEnd::LandAndFade(2.0)
}

/// One semantic problem of a scene, by field.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    /// The field, e.g. `groups[1].scale`.
    pub field: String,
    /// What is wrong.
    pub message: String,
}

impl Problem {
    /// The scene would spawn up to `n` leaves (an exact count, or a bound where a looping group stops early), past
    /// [`MAX_LEAVES`].
    pub(crate) fn too_many_leaves(n: usize) -> Self {
        Self {
            field: "groups".into(),
            message: format!(
                "the scene would spawn up to {n} leaves; at most {MAX_LEAVES} (a shorter scene, a lower rate or count, \
                 or no looping)"
            ),
        }
    }
}

impl std::fmt::Display for Problem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "field `{}`: {}", self.field, self.message)
    }
}

impl Scene {
    /// Parses a scene file (syntax, unknown fields and types are errors with line and column).
    pub fn load(path: &Path) -> Result<Self, FileError> {
        files::read_ron(path)
    }

    /// Parses scene text; `path` names it in messages.
    pub fn parse(text: &str, path: &Path) -> Result<Self, FileError> {
        files::parse_ron(text, path)
    }

    /// Every semantic problem, each naming its field; `base` is the folder paths are relative to.
    pub fn problems(&self, base: &Path) -> Vec<Problem> {
        let mut out = Vec::new();
        let mut bad = |field: String, message: String| out.push(Problem { field, message });
        if self.version != VERSION {
            bad(
                "version".into(),
                format!("this build reads version {VERSION}, the scene says {}", self.version),
            );
        }
        if !(self.fps.is_finite() && self.fps > 0.0 && self.fps <= MAX_FPS) {
            bad(
                "fps".into(),
                format!("must be a positive number up to {MAX_FPS}, got {}", self.fps),
            );
        }
        if !(self.duration.is_finite() && self.duration > 0.0 && self.duration <= MAX_DURATION) {
            bad(
                "duration".into(),
                format!(
                    "must be a positive number of seconds up to {MAX_DURATION}, got {}",
                    self.duration
                ),
            );
        }
        if self.canvas.size.0 == 0
            || self.canvas.size.1 == 0
            || self.canvas.size.0 > 16384
            || self.canvas.size.1 > 16384
        {
            bad(
                "canvas.size".into(),
                format!("must be 1 to 16384 pixels each way, got {:?}", self.canvas.size),
            );
        }
        let (cx, cy) = self.canvas.center;
        if !(cx.is_finite() && cy.is_finite() && cx.abs() <= MAX_COORD && cy.abs() <= MAX_COORD) {
            bad(
                "canvas.center".into(),
                format!(
                    "must be finite, within +-{MAX_COORD} scene units, got {:?}",
                    self.canvas.center
                ),
            );
        }
        if !(self.canvas.view_height.is_finite() && self.canvas.view_height > 0.0) {
            bad(
                "canvas.view_height".into(),
                format!("must be positive, got {}", self.canvas.view_height),
            );
        }
        if let Some(m) = &self.music {
            if !files::resolve(base, &m.path).exists() {
                bad(
                    "music.path".into(),
                    format!("no such file: {}", files::resolve(base, &m.path).display()),
                );
            }
            for (field, file) in [("music.beats", &m.beats), ("music.markers", &m.markers)] {
                if let Some(f) = file
                    && !files::resolve(base, f).exists()
                {
                    bad(
                        field.into(),
                        format!("no such file: {}", files::resolve(base, f).display()),
                    );
                }
            }
            if m.beats.is_some() && m.tempo.is_some() {
                bad("music.tempo".into(), "give `beats` or `tempo`, not both".into());
            }
            if let Some((bpm, first)) = m.tempo
                && !(TEMPO_RANGE.contains(&bpm) && first.is_finite() && first.abs() <= MAX_DURATION)
            {
                bad(
                    "music.tempo".into(),
                    format!(
                        "must be (bpm {} to {}, first beat seconds), got {:?}",
                        TEMPO_RANGE.start(),
                        TEMPO_RANGE.end(),
                        m.tempo
                    ),
                );
            }
            if m.bar.is_some_and(|b| b.0 == 0) {
                bad("music.bar".into(), "a bar needs at least one beat".into());
            }
            let r = &m.settings.rhythm;
            let mut setting = |name: &str, ok: bool, want: &str, got: String| {
                if !ok {
                    bad(format!("music.settings.{name}"), format!("must be {want}, got {got}"));
                }
            };
            let (lo, hi) = r.rate;
            setting(
                "rhythm.rate",
                (0.1..=1.0).contains(&lo) && (1.0..=10.0).contains(&hi),
                "(slowest 0.1 to 1, fastest 1 to 10)",
                format!("{:?}", (lo, hi)),
            );
            setting(
                "rhythm.weight",
                (0.0..=100.0).contains(&r.weight),
                "0 to 100",
                r.weight.to_string(),
            );
            // The beam and the landing search grow with these: past them a plan takes minutes.
            setting(
                "rhythm.max_span",
                (1..=16).contains(&r.max_span),
                "1 to 16 beats",
                r.max_span.to_string(),
            );
            setting(
                "rhythm.beam_width",
                (1..=256).contains(&r.beam_width),
                "1 to 256",
                r.beam_width.to_string(),
            );
            let i = &m.settings.intensity;
            setting(
                "intensity.swing",
                (0.0..=0.9).contains(&i.swing),
                "0 to 0.9",
                i.swing.to_string(),
            );
            setting(
                "intensity.gust",
                (0.0..=100.0).contains(&i.gust),
                "0 to 100 leaf lengths",
                i.gust.to_string(),
            );
            setting(
                "intensity.gust_quantile",
                (0.0..=1.0).contains(&i.gust_quantile),
                "0 to 1",
                i.gust_quantile.to_string(),
            );
            setting(
                "intensity.gust_rise",
                (0.0..=60.0).contains(&i.gust_rise),
                "0 to 60 seconds",
                i.gust_rise.to_string(),
            );
            setting(
                "intensity.gust_gap",
                (0.0..=MAX_DURATION).contains(&i.gust_gap),
                "seconds >= 0",
                i.gust_gap.to_string(),
            );
            // Only its sign is used.
            setting(
                "intensity.gust_direction",
                i.gust_direction.is_finite(),
                "a finite number (its sign is the direction)",
                i.gust_direction.to_string(),
            );
        }
        if let Some(m) = &self.music
            && !(0.0..=MAX_DURATION).contains(&m.offset)
        {
            bad(
                "music.offset".into(),
                format!("must be seconds from 0 to {MAX_DURATION}, got {}", m.offset),
            );
        }
        if self.groups.is_empty() {
            bad("groups".into(), "a scene needs at least one group".into());
        }
        for (i, g) in self.groups.iter().enumerate() {
            let field = |name: &str| format!("groups[{i}].{name}");
            let names: Vec<&str> = crate::example::builtin_names().collect();
            if let Some(problem) = unknown_name(&g.example, base, "clip", &names) {
                bad(field("example"), problem);
            } else if matches!(files::named(&g.example, base), files::Named::File(_)) {
                // A clip file is read and cut into units here, as the build will: one that exists but cannot be
                // read, is invalid or has no complete unit is a problem `check` names, not a surprise at render.
                let library = crate::example::load_named(&g.example, base)
                    .map_err(|e| e.to_string())
                    .and_then(|clip| {
                        crate::synth::UnitLibrary::new(clip, crate::trajectory::TrendOperator::default())
                            .map(|_| ())
                            .map_err(|e| format!("{}: {e}", g.example))
                    });
                if let Err(problem) = library {
                    bad(field("example"), problem);
                }
            }
            if let Some(d) = &g.drawing {
                if let Err(e) = d.validate() {
                    bad(field("drawing"), e.to_string());
                }
            } else if let Some(problem) = unknown_name(&g.leaf, base, "leaf", &crate::leaf::BUILTIN_NAMES) {
                bad(field("leaf"), problem);
            } else if matches!(files::named(&g.leaf, base), files::Named::File(_))
                && let Err(e) = crate::leaf::load_named(&g.leaf, base)
            {
                bad(field("leaf"), e.to_string());
            }
            let trend = match g.trend_curve(base) {
                Ok(t) => t,
                Err(e) => {
                    bad(field("trend_file"), e.to_string());
                    g.trend.clone()
                }
            };
            if let Err(e) = trend.validate() {
                bad(field("trend"), e.to_string());
            } else if trend.points.iter().any(|p| p.abs().max_element() > MAX_COORD) {
                bad(
                    field("trend"),
                    format!("points must lie within +-{MAX_COORD} scene units"),
                );
            }
            if !(g.scale.0 >= MIN_SCALE && g.scale.0 <= g.scale.1 && g.scale.1 <= MAX_SCALE) {
                bad(
                    field("scale"),
                    format!(
                        "must be (min, max) with {MIN_SCALE} <= min <= max <= {MAX_SCALE}, got {:?}",
                        g.scale
                    ),
                );
            }
            if g.palette.is_empty() {
                bad(field("palette"), "needs at least one colour".into());
            }
            let within = |v: f64| (0.0..=MAX_COORD).contains(&v);
            if !(within(g.spread.0) && within(g.spread.1) && within(g.jitter)) {
                bad(
                    field("spread"),
                    format!("spread and jitter must be 0 to {MAX_COORD} scene units"),
                );
            }
            let o = g.plane.origin;
            if ![o.0, o.1, o.2].iter().all(|v| v.is_finite() && v.abs() <= MAX_COORD) {
                bad(
                    field("plane.origin"),
                    format!("must be finite, within +-{MAX_COORD} world units, got {o:?}"),
                );
            }
            if !(g.plane.heading.is_finite() && g.plane.heading.abs() <= 360.0) {
                bad(
                    field("plane.heading"),
                    format!("must be -360 to 360 degrees, got {}", g.plane.heading),
                );
            }
            match &g.spawn {
                Spawn::Rate(r) if !(r.is_finite() && *r > 0.0 && *r <= MAX_RATE) => bad(
                    field("spawn"),
                    format!("a rate must be positive, up to {MAX_RATE} per second, got {r}"),
                ),
                Spawn::Times(ts) if ts.iter().any(|t| !(t.is_finite() && *t >= 0.0)) => {
                    bad(field("spawn"), "times must be non-negative seconds".into())
                }
                Spawn::Times(ts) if ts.is_empty() => bad(field("spawn"), "no spawn times".into()),
                Spawn::Beats { every: 0, .. } => bad(field("spawn"), "`every` must be at least 1 beat".into()),
                Spawn::Beats { .. } if self.music.is_none() => {
                    bad(field("spawn"), "spawning on beats needs `music`".into())
                }
                Spawn::Markers(_) if self.music.as_ref().is_none_or(|m| m.markers.is_none()) => {
                    bad(field("spawn"), "spawning on markers needs `music.markers`".into())
                }
                _ => {}
            }
            if (g.count == 0 || g.count > MAX_COUNT) && !matches!(g.spawn, Spawn::Times(_)) {
                bad(field("count"), format!("must be 1 to {MAX_COUNT}, got {}", g.count));
            }
            if let AtEnd::LandAndFade(s) = g.at_end
                && !(0.0..=MAX_DURATION).contains(&s)
            {
                bad(
                    field("at_end"),
                    format!("fade seconds must be 0 to {MAX_DURATION}, got {s}"),
                );
            }
            if let Some(st) = g.stretch.filter(|s| !crate::anim::STRETCH_RANGE.contains(s)) {
                bad(field("stretch"), format!("must be between 1 and 2, got {st}"));
            }
            if !g.pins.is_empty() || !g.exclude.is_empty() {
                // Pins and exclusions name complete units of the example (what `synth --json` lists as `source`).
                let clip = crate::example::load_named(&g.example, base);
                if let Ok(clip) = clip
                    && clip.validate().is_ok()
                {
                    let traj = crate::trajectory::ExampleTrajectory::analyze(&clip, Default::default());
                    let complete: Vec<usize> = (traj.units.iter().enumerate())
                        .filter(|(_, u)| u.complete)
                        .map(|(j, _)| j)
                        .collect();
                    let name = |j: usize| {
                        format!(
                            "unit {j} is not a complete unit of `{}` (complete units: {:?})",
                            g.example, complete
                        )
                    };
                    for (k, p) in g.pins.iter().enumerate() {
                        if !complete.contains(&p.unit) {
                            bad(format!("groups[{i}].pins[{k}].unit"), name(p.unit));
                        }
                        if p.step > MAX_PIN_STEP {
                            bad(
                                format!("groups[{i}].pins[{k}].step"),
                                format!("must be 0 to {MAX_PIN_STEP}"),
                            );
                        }
                    }
                    for (k, &u) in g.exclude.iter().enumerate() {
                        if !complete.contains(&u) {
                            bad(format!("groups[{i}].exclude[{k}]"), name(u));
                        }
                    }
                    if !complete.is_empty() && complete.iter().all(|u| g.exclude.contains(u)) {
                        bad(field("exclude"), "every unit of the example is excluded".into());
                    }
                }
            }
        }
        // Leaves in all, looping included, of the groups whose spawns are known without the music (the music's
        // are counted when the scene is built). Only for a scene without other problems: the count relies on them.
        if out.is_empty() {
            let mut total = 0usize;
            for gi in 0..self.groups.len() {
                if matches!(self.groups[gi].spawn, Spawn::Beats { .. } | Spawn::Markers(_)) {
                    continue;
                }
                total = total.saturating_add(build::spawn_times(self, gi, None).map_or_else(|n| n, |t| t.len()));
                if total > MAX_LEAVES {
                    out.push(Problem::too_many_leaves(total));
                    break;
                }
            }
        }
        out
    }
}

impl Scene {
    /// Every file the scene names, with the field that names it, paths as written (relative to the scene file):
    /// clips and drawings named as files ([`files::named`]'s rule), trend files, the music and its beat and marker
    /// files. A runtime that confines scenes to a folder checks these.
    pub fn named_files(&self) -> Vec<(String, &str)> {
        let mut out = Vec::new();
        for (i, g) in self.groups.iter().enumerate() {
            if files::names_a_file(&g.example) {
                out.push((format!("groups[{i}].example"), g.example.as_str()));
            }
            if g.drawing.is_none() && files::names_a_file(&g.leaf) {
                out.push((format!("groups[{i}].leaf"), g.leaf.as_str()));
            }
            if let Some(f) = &g.trend_file {
                out.push((format!("groups[{i}].trend_file"), f.as_str()));
            }
        }
        if let Some(m) = &self.music {
            out.push(("music.path".into(), m.path.as_str()));
            for (field, file) in [("music.beats", &m.beats), ("music.markers", &m.markers)] {
                if let Some(f) = file {
                    out.push((field.into(), f.as_str()));
                }
            }
        }
        out
    }
}

impl Group {
    /// The group's pins and exclusions, as the matcher takes them.
    pub fn edits(&self) -> Edits {
        Edits {
            pins: self.pins.iter().map(|p| (p.step, (p.unit, p.mirrored))).collect(),
            excluded: self.exclude.iter().copied().collect(),
        }
    }

    /// What names the group's drawing among the scene's drawings: `leaf`, or the group itself for an inline one.
    pub fn drawing_key(&self, index: usize) -> String {
        match self.drawing {
            Some(_) => format!("groups[{index}].drawing"),
            None => self.leaf.clone(),
        }
    }

    /// The group's trend curve: from `trend_file` when it names one (paths relative to `base`), else `trend`.
    pub fn trend_curve(&self, base: &Path) -> Result<TrendCurve, crate::files::FileError> {
        match &self.trend_file {
            Some(file) => TrendCurve::load(&files::resolve(base, file)),
            None => Ok(self.trend.clone()),
        }
    }
}

/// What is wrong with a name of a clip or leaf, if anything: a file name whose file is absent, or a name that is no
/// built-in (the rule of [`files::named`]).
fn unknown_name(name: &str, base: &Path, what: &str, builtins: &[&str]) -> Option<String> {
    match files::named(name, base) {
        files::Named::File(path) => (!path.exists()).then(|| format!("no such file: {}", path.display())),
        files::Named::Builtin(n) => (!builtins.contains(&n.as_str())).then(|| {
            format!(
                "`{n}` is no built-in {what} (built-ins: {}); a file needs a folder or an extension, as `./{n}.ron`",
                builtins.join(", ")
            )
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fall_plane_turns_the_scene_about_the_up_axis_and_is_validated() {
        let plane = FallPlane {
            origin: (1.0, 2.0, 3.0),
            heading: 90.0,
        };
        // Turned a quarter about +y: the scene's x runs along world -z, its y stays up, the front faces +x.
        let (x, y, z) = plane.world(DVec2::new(2.0, 5.0));
        assert!((x - 1.0).abs() < 1e-12 && (y - 7.0).abs() < 1e-12 && (z - 1.0).abs() < 1e-12);
        let (nx, ny, nz) = plane.normal();
        assert!((nx - 1.0).abs() < 1e-12 && ny == 0.0 && nz.abs() < 1e-12);
        assert_eq!(FallPlane::default().world(DVec2::new(4.0, -1.0)), (4.0, -1.0, 0.0));
        let scene = Scene::parse(
            "(groups: [(plane: (origin: (0.0, 1.0, 2e6), heading: 400.0))])",
            Path::new("s.ron"),
        )
        .unwrap();
        let fields: Vec<String> = scene.problems(Path::new(".")).iter().map(|p| p.field.clone()).collect();
        assert!(fields.contains(&"groups[0].plane.origin".to_string()), "{fields:?}");
        assert!(fields.contains(&"groups[0].plane.heading".to_string()), "{fields:?}");
        let fine = Scene::parse(
            "(groups: [(plane: (origin: (0.0, 1.0, -4.0), heading: 30.0))])",
            Path::new("s.ron"),
        )
        .unwrap();
        assert_eq!(fine.groups[0].plane.heading, 30.0);
        assert!(!fine.problems(Path::new(".")).iter().any(|p| p.field.contains("plane")));
    }
}
