//! The unit library: everything about an example's units that every leaf's planning shares, computed once.

use glam::DVec2;

use super::SynthError;
use crate::example::ExampleClip;
use crate::trajectory::units::mirror;
use crate::trajectory::{ArcPath, CutRule, ExampleTrajectory, TrendOperator};

/// Samples taken along each unit's trend piece for the match of eq. (1).
pub const TREND_SAMPLES: usize = 5;

/// Units whose trend piece is shorter than this (leaf lengths) carry no direction to match; they are left out.
const MIN_TREND_LEN: f64 = 0.05;

/// Weights of the seam measures (Kovar et al. 2002 style transition cost): tangent angle (radians), speed ratio
/// (|ln|), posture jump (leaf lengths, RMS), reuse of the previous unit's source (variety), and a swing that runs
/// the same way as the one before it (swings alternate in every oscillating example; two the same way jump the
/// detail across the trend and hide the accent between them, so they are kept for trends that need the drift).
const SEAM_WEIGHTS: SeamWeights = SeamWeights {
    angle: 1.0,
    speed: 0.5,
    posture: 4.0,
    repeat: 0.3,
    same_way: 1.5,
};

struct SeamWeights {
    angle: f64,
    speed: f64,
    posture: f64,
    repeat: f64,
    same_way: f64,
}

/// One way to use an example unit: as it is, or mirrored about the Y axis.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    /// Index of the example unit.
    pub source: usize,
    /// Mirrored about the Y axis.
    pub mirrored: bool,
    /// First example frame of the unit's motion.
    pub start_frame: usize,
    /// Example frames the motion spans, minus one (its duration in example frames).
    pub len_frames: usize,
    /// Example frames from its start to its accent (the turning point that ends it, unless the clip sets one).
    pub accent_frames: usize,
    /// Detail at the start, T' - D', mirrored as the candidate is.
    pub start_detail: DVec2,
    /// Origin displacement from the first to the last frame of the motion.
    pub end_offset: DVec2,
    /// Arc length of the unit's trend piece.
    pub trend_len: f64,
    /// The trend piece at equal arc-length fractions, relative to its start.
    pub trend_samples: [DVec2; TREND_SAMPLES],
}

/// The shared, precomputed unit set of one example.
#[derive(Debug, Clone)]
pub struct UnitLibrary {
    /// The example clip.
    pub clip: ExampleClip,
    /// Its analysed trajectory.
    pub trajectory: ExampleTrajectory,
    /// Complete units, each as is and mirrored.
    pub candidates: Vec<Candidate>,
    /// Seam cost from candidate `a` (row) to candidate `b` (column), row-major.
    seam: Vec<f64>,
    /// Whether `b` may follow `a` at all, row-major. Only a tumble restricts it: half-turns must keep the leaf's
    /// orientation and spin, or the chain would swap stalk and tip at a seam and rock instead of tumbling.
    follows: Vec<bool>,
    /// Median trend length of the candidates.
    pub median_trend_len: f64,
    /// Arc length of the example trend D' from frame 0 to each frame.
    trend_arc: Vec<f64>,
    /// Which way each candidate swings (see [`UnitLibrary::swing_way`]).
    ways: Vec<f64>,
}

impl UnitLibrary {
    /// Analyses the clip (which must be valid) and precomputes its candidates and seam costs.
    pub fn new(clip: ExampleClip, operator: TrendOperator) -> Result<Self, SynthError> {
        clip.validate().map_err(SynthError::Clip)?;
        let trajectory = ExampleTrajectory::analyze(&clip, operator);
        let leaf = trajectory.leaf_length;
        let mut candidates = Vec::new();
        for (j, unit) in trajectory.units.iter().enumerate() {
            if !unit.complete {
                continue;
            }
            let span = unit.span(trajectory.frame_count());
            let trend_piece = ArcPath::new(&trajectory.trend[span.clone()]);
            let trend_len = trend_piece.length();
            if trend_len < MIN_TREND_LEN * leaf {
                continue;
            }
            let t0 = trajectory.trend[span.start];
            for mirrored in [false, true] {
                let mut trend_samples = [DVec2::ZERO; TREND_SAMPLES];
                for (k, s) in trend_samples.iter_mut().enumerate() {
                    let at = trend_len * k as f64 / (TREND_SAMPLES - 1) as f64;
                    *s = mirror(trend_piece.at(at) - t0, mirrored);
                }
                candidates.push(Candidate {
                    source: j,
                    mirrored,
                    start_frame: span.start,
                    len_frames: span.len() - 1,
                    accent_frames: (unit.accent - span.start).clamp(1, span.len() - 1),
                    start_detail: mirror(trajectory.detail(span.start), mirrored),
                    end_offset: mirror(
                        trajectory.origins[span.end - 1] - trajectory.origins[span.start],
                        mirrored,
                    ),
                    trend_len,
                    trend_samples,
                });
            }
        }
        if candidates.is_empty() {
            return Err(SynthError::NoUnits(clip.name.clone()));
        }
        let mut lens: Vec<f64> = candidates.iter().map(|c| c.trend_len).collect();
        lens.sort_by(f64::total_cmp);
        let median_trend_len = lens[lens.len() / 2];
        let mut lib = Self {
            clip,
            trajectory,
            candidates,
            seam: Vec::new(),
            follows: Vec::new(),
            median_trend_len,
            trend_arc: Vec::new(),
            ways: Vec::new(),
        };
        lib.ways = lib.swing_ways();
        let mut arc = 0.0;
        lib.trend_arc = std::iter::once(0.0)
            .chain(lib.trajectory.trend.windows(2).map(|w| {
                arc += w[0].distance(w[1]);
                arc
            }))
            .collect();
        lib.seam = lib.seam_matrix();
        lib.follows = lib.follows_matrix();
        Ok(lib)
    }

    /// Seam cost of following candidate `a` by candidate `b`.
    #[inline]
    pub fn seam(&self, a: usize, b: usize) -> f64 {
        self.seam[a * self.candidates.len() + b]
    }

    /// Whether candidate `b` may follow candidate `a`.
    #[inline]
    pub fn follows(&self, a: usize, b: usize) -> bool {
        self.follows[a * self.candidates.len() + b]
    }

    /// Arc length of the example trend D' from frame 0 to frame position `f` (fractional, clamped).
    pub fn trend_arc_at(&self, f: f64) -> f64 {
        let last = self.trend_arc.len() - 1;
        let f = f.clamp(0.0, last as f64);
        let i = (f.floor() as usize).min(last.saturating_sub(1));
        let j = (i + 1).min(last);
        self.trend_arc[i] + (self.trend_arc[j] - self.trend_arc[i]) * (f - i as f64)
    }

    /// Which way candidate `c` swings: +1 or -1 (the sign of its lateral detail change), 0 where units are not
    /// cut at lateral turning points. Consecutive swings the same way have no turning point between them.
    pub fn swing_way(&self, c: usize) -> f64 {
        self.ways[c]
    }

    /// Whether the units carry accents to land on beats: cut at turning points of the detail or at half-turns.
    /// Fixed cuts of a swingless clip mark nothing the eye can see.
    pub fn has_accents(&self) -> bool {
        self.trajectory.cut_rule == CutRule::HalfTurns || self.ways.iter().any(|w| *w != 0.0)
    }

    /// The leaf length of the example.
    pub fn leaf_length(&self) -> f64 {
        self.trajectory.leaf_length
    }

    /// Origin velocity (scene units per example frame) between frames `f` and `f + 1`, mirrored.
    pub fn velocity(&self, f: usize, mirrored: bool) -> DVec2 {
        let o = &self.trajectory.origins;
        mirror(o[f + 1] - o[f], mirrored)
    }

    /// The example's drawn leaf at frame position `f` (fractional), relative to its origin, mirrored.
    pub fn shape_at(&self, f: f64, mirrored: bool) -> Vec<DVec2> {
        let last = self.clip.frame_count() - 1;
        let f = f.clamp(0.0, last as f64);
        let i = (f.floor() as usize).min(last.saturating_sub(1));
        let u = f - i as f64;
        let (a, b) = (&self.clip.frames[i], &self.clip.frames[(i + 1).min(last)]);
        let (oa, ob) = (self.trajectory.origins[i], self.trajectory.origins[(i + 1).min(last)]);
        a.iter()
            .zip(b)
            .map(|(p, q)| mirror((*p - oa).lerp(*q - ob, u), mirrored))
            .collect()
    }

    /// The example origin at frame position `f` (fractional, clamped to `[lo, hi]`), linearly interpolated.
    pub fn origin_at(&self, f: f64, lo: usize, hi: usize) -> DVec2 {
        let f = f.clamp(lo as f64, hi as f64);
        let i = (f.floor() as usize).min(hi.saturating_sub(1)).max(lo);
        let o = &self.trajectory.origins;
        if i >= hi {
            return o[hi];
        }
        o[i].lerp(o[i + 1], f - i as f64)
    }

    fn seam_matrix(&self) -> Vec<f64> {
        let n = self.candidates.len();
        let leaf = self.leaf_length();
        let way = &self.ways;
        let mut m = vec![0.0; n * n];
        for (a, ca) in self.candidates.iter().enumerate() {
            let end = ca.start_frame + ca.len_frames;
            let v_in = self.velocity(end - 1, ca.mirrored);
            let shape_in = self.shape_at((end - 1) as f64, ca.mirrored);
            for (b, cb) in self.candidates.iter().enumerate() {
                let v_out = self.velocity(cb.start_frame, cb.mirrored);
                let shape_out = self.shape_at(cb.start_frame as f64, cb.mirrored);
                let c = SEAM_WEIGHTS.angle * angle_between(v_in, v_out)
                    + SEAM_WEIGHTS.speed * speed_ratio(v_in, v_out)
                    + SEAM_WEIGHTS.posture * rms_distance(&shape_in, &shape_out) / leaf
                    + if ca.source == cb.source {
                        SEAM_WEIGHTS.repeat
                    } else {
                        0.0
                    }
                    + if way[a] != 0.0 && way[a] == way[b] {
                        SEAM_WEIGHTS.same_way
                    } else {
                        0.0
                    };
                m[a * n + b] = c;
            }
        }
        m
    }
}

impl UnitLibrary {
    fn follows_matrix(&self) -> Vec<bool> {
        let n = self.candidates.len();
        if self.trajectory.cut_rule != CutRule::HalfTurns {
            return vec![true; n * n];
        }
        // Midrib direction and spin (angle change per frame) at a frame, mirrored as the candidate is.
        let midrib = |f: usize, mirrored: bool| {
            let m = self.clip.midrib(&self.clip.frames[f]);
            mirror(m[m.len() - 1] - m[0], mirrored)
        };
        let spin = |f: usize, mirrored: bool| midrib(f, mirrored).perp_dot(midrib(f + 1, mirrored)).signum();
        let mut out = vec![false; n * n];
        for (a, ca) in self.candidates.iter().enumerate() {
            let end = ca.start_frame + ca.len_frames;
            let (dir_a, spin_a) = (midrib(end, ca.mirrored), spin(end - 1, ca.mirrored));
            for (b, cb) in self.candidates.iter().enumerate() {
                let (dir_b, spin_b) = (midrib(cb.start_frame, cb.mirrored), spin(cb.start_frame, cb.mirrored));
                out[a * n + b] = dir_a.dot(dir_b) > 0.0 && spin_a == spin_b;
            }
        }
        out
    }
}

impl UnitLibrary {
    /// Which way each candidate swings: the sign of its lateral detail change, start to end; 0 where units are not
    /// cut at lateral turning points (tumbles, fixed cuts).
    fn swing_ways(&self) -> Vec<f64> {
        let traj = &self.trajectory;
        let detail: Vec<DVec2> = (0..traj.frame_count()).map(|f| traj.detail(f)).collect();
        let swings = traj.cut_rule == CutRule::LateralTurns
            && !crate::trajectory::units::lateral_turning_points(&detail, traj.leaf_length).is_empty();
        self.candidates
            .iter()
            .map(|c| {
                if !swings {
                    return 0.0;
                }
                let end = traj.detail(c.start_frame + c.len_frames);
                mirror(end - traj.detail(c.start_frame), c.mirrored).x.signum()
            })
            .collect()
    }
}

/// Angle between two steps, radians in [0, pi]; 0 when either is still.
pub fn angle_between(a: DVec2, b: DVec2) -> f64 {
    if a.length_squared() < 1e-24 || b.length_squared() < 1e-24 {
        return 0.0;
    }
    a.angle_to(b).abs()
}

/// |ln(|b| / |a|)|: how much the speed changes from step `a` to step `b`; 0 when either is still.
pub fn speed_ratio(a: DVec2, b: DVec2) -> f64 {
    let (la, lb) = (a.length(), b.length());
    if la < 1e-12 || lb < 1e-12 {
        0.0
    } else {
        (lb / la).ln().abs()
    }
}

/// Root-mean-square distance between corresponding points.
pub fn rms_distance(a: &[DVec2], b: &[DVec2]) -> f64 {
    let n = a.len().min(b.len()).max(1);
    (a.iter().zip(b).map(|(p, q)| p.distance_squared(*q)).sum::<f64>() / n as f64).sqrt()
}
