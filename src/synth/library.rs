//! The unit library: everything about an example's units that every leaf's planning shares, computed once.

use glam::DVec2;
use serde::{Deserialize, Serialize};

use super::SynthError;
use crate::example::ExampleClip;
use crate::path::frame_tangent;
use crate::signal::frame_position;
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

/// Weight of the detail gap at a seam (leaf lengths) where units are laid along the drawn trend: the gap is eased
/// out over the next unit, so it costs less than a posture jump, but a large one bends the swing.
const DETAIL_GAP_WEIGHT: f64 = 2.0;

/// How a unit's motion is placed along the drawn trend D.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
// Command-line values only with the `cli` feature: the core does not depend on clap otherwise.
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Placement {
    /// The unit's detail T'_j - D'_j laid along D (motion path editing, Gleicher 2001):
    /// T(t) = D(s(t)) + detail(t), with s(t) advancing at the example trend's own speed and the detail in a frame
    /// that turns with D's tangent (along D, across D). The leaf's posture is never rotated: gravity stays down.
    #[default]
    Trend,
    /// As `Trend`, with the detail frame kept upright (x across, y up) whatever D's direction.
    Upright,
    /// The paper's rigid placement: each unit translated (or mirrored) to start where the last one ended, carrying
    /// its own example drift with it.
    Rigid,
}

impl Placement {
    /// Whether the detail is laid along D (either frame), rather than the unit placed rigidly.
    pub fn along_trend(self) -> bool {
        self != Placement::Rigid
    }
}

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
    /// Arc length of the unit's trend smoothed over one swing: how far along D it carries the leaf when its detail
    /// is laid along the trend.
    pub path_len: f64,
}

impl Candidate {
    /// Arc length of D the unit covers, placed as `placement` says.
    #[inline]
    pub fn arc_len(&self, placement: Placement) -> f64 {
        if placement.along_trend() {
            self.path_len
        } else {
            self.trend_len
        }
    }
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
    /// Seam cost from candidate `a` (row) to candidate `b` (column), row-major: for rigid placement, and for
    /// detail laid along the trend.
    seam: [Vec<f64>; 2],
    /// Whether `b` may follow `a` at all, row-major, for rigid placement and along the trend. A tumble's half-turns
    /// must keep the leaf's orientation and spin, or the chain would swap stalk and tip at a seam and rock instead
    /// of tumbling. Along the trend swings must also alternate: two the same way leave no turning point to see, and
    /// there is no drift left for them to correct.
    follows: [Vec<bool>; 2],
    /// Per example frame, the detail T' - D' in D''s own frame: (along D''s tangent, along its normal).
    local: Vec<DVec2>,
    /// Median trend length of the candidates.
    pub median_trend_len: f64,
    /// One swing back and forth, in example frames: twice the median unit length, at most the example's dominant
    /// period. The window the synthesized path is smoothed over to measure how it follows D (a chaotic clip's
    /// dominant period can span several swings, and smoothing over it would cut a drawn curve's corners).
    pub swing_frames: f64,
    /// D' smoothed over one swing ([`UnitLibrary::swing_frames`]): the trend the detail is measured from when it
    /// is laid along the drawn trend. It is the example's D' wherever the dominant period is one swing; where the
    /// period spans several (a chaotic clip's slow wander), the wander belongs to the macro-movement the user draws.
    path_trend: Vec<DVec2>,
    /// Arc length of `path_trend` from frame 0 to each frame.
    trend_arc: Vec<f64>,
    /// Which way each candidate swings (see [`UnitLibrary::swing_way`]).
    ways: Vec<f64>,
}

impl UnitLibrary {
    /// Analyses the clip (which must be valid) and precomputes its candidates and seam costs.
    pub fn new(clip: ExampleClip, operator: TrendOperator) -> Result<Self, SynthError> {
        clip.validate().map_err(SynthError::Clip)?;
        let mut trajectory = ExampleTrajectory::analyze(&clip, operator);
        let leaf = trajectory.leaf_length;
        let n = trajectory.frame_count();
        let mut spans: Vec<usize> = (trajectory.units.iter())
            .filter(|u| u.complete)
            .map(|u| u.span(n).len() - 1)
            .collect();
        spans.sort_unstable();
        let swing_frames = spans.get(spans.len() / 2).map_or(trajectory.period_frames, |&m| {
            (2.0 * m as f64).min(trajectory.period_frames)
        });
        let path_trend = if swing_frames < 0.8 * trajectory.period_frames {
            operator.extract(&trajectory.origins, swing_frames)
        } else {
            trajectory.trend.clone()
        };
        // A chaotic clip is re-cut where its path turns across the trend its detail is laid from: its D' wobbles,
        // so turns along x (the first cut) are not where its swing visibly turns against the trend.
        if clip.kind == crate::example::DetailKind::Chaotic {
            let across: Vec<DVec2> = (0..n)
                .map(|f| {
                    let t = frame_tangent(&path_trend, f);
                    DVec2::new((trajectory.origins[f] - path_trend[f]).dot(t.perp()), 0.0)
                })
                .collect();
            let turns = crate::trajectory::units::lateral_turning_points(&across, leaf);
            if turns.len() >= 3 {
                let fallback = (0.5 * trajectory.period_frames).round().max(2.0) as usize;
                trajectory.units = crate::trajectory::units::cut(&turns, n, fallback);
                if let Some(accents) = &clip.accents {
                    crate::trajectory::units::override_accents(&mut trajectory.units, accents, n);
                }
            }
        }
        let mut arc = 0.0;
        let trend_arc: Vec<f64> = std::iter::once(0.0)
            .chain(path_trend.windows(2).map(|w| {
                arc += w[0].distance(w[1]);
                arc
            }))
            .collect();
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
                    path_len: trend_arc[span.end - 1] - trend_arc[span.start],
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
            seam: [Vec::new(), Vec::new()],
            follows: [Vec::new(), Vec::new()],
            local: Vec::new(),
            median_trend_len,
            swing_frames,
            path_trend,
            trend_arc,
            ways: Vec::new(),
        };
        lib.local = lib.local_details();
        lib.ways = lib.swing_ways();
        lib.seam = [lib.seam_matrix(Placement::Rigid), lib.seam_matrix(Placement::Trend)];
        lib.follows = [
            lib.follows_matrix(Placement::Rigid),
            lib.follows_matrix(Placement::Trend),
        ];
        Ok(lib)
    }

    /// Seam cost of following candidate `a` by candidate `b`, placed as `placement` says.
    #[inline]
    pub fn seam(&self, placement: Placement, a: usize, b: usize) -> f64 {
        self.seam[placement.along_trend() as usize][a * self.candidates.len() + b]
    }

    /// Whether candidate `b` may follow candidate `a`, placed as `placement` says.
    #[inline]
    pub fn follows(&self, placement: Placement, a: usize, b: usize) -> bool {
        self.follows[placement.along_trend() as usize][a * self.candidates.len() + b]
    }

    /// The detail T' - D' at example frame position `f` (fractional, clamped), mirrored, in the coordinates
    /// `placement` lays it in: (along D', across D') for [`Placement::Trend`], scene x and y otherwise.
    /// Mirroring about the Y axis negates x, and in D''s own frame it negates the part across D' (a mirror keeps
    /// lengths along the mirrored tangent and turns the normal over).
    pub fn detail_at(&self, f: f64, mirrored: bool, placement: Placement) -> DVec2 {
        let last = self.trajectory.frame_count() - 1;
        let (i, u) = frame_position(f, last);
        let j = (i + 1).min(last);
        if placement == Placement::Trend {
            let d = self.local[i].lerp(self.local[j], u);
            if mirrored { DVec2::new(d.x, -d.y) } else { d }
        } else {
            let d = |k: usize| self.trajectory.origins[k] - self.path_trend[k];
            mirror(d(i).lerp(d(j), u), mirrored)
        }
    }

    /// Frames from candidate `c`'s start to where its detail comes nearest the trend across it, after its first quarter
    /// or at its end: where a chain along the trend ends, so the leaf comes to rest on D's end rather than a
    /// swing's width beside it (what is left along D is taken up by the chain's arc length).
    pub fn settle_frames(&self, c: usize) -> usize {
        let cand = &self.candidates[c];
        let len = cand.len_frames;
        ((len / 4).max(1)..=len)
            .min_by(|&a, &b| {
                let d = |k: usize| self.local[cand.start_frame + k].y.abs();
                d(a).total_cmp(&d(b))
            })
            .unwrap_or(len)
    }

    /// Arc length of the swing-smoothed example trend over frames `lo..=hi`.
    pub fn trend_arc_between(&self, lo: usize, hi: usize) -> f64 {
        self.trend_arc_at(hi as f64) - self.trend_arc_at(lo as f64)
    }

    /// The example trend smoothed over one swing, per frame: what detail laid along a drawn trend is measured from.
    pub fn path_trend(&self) -> &[DVec2] {
        &self.path_trend
    }

    /// Unit tangent of the example trend (smoothed over a swing) at frame `f` (straight down where it stands
    /// still).
    pub fn trend_tangent(&self, f: usize) -> DVec2 {
        frame_tangent(&self.path_trend, f)
    }

    fn local_details(&self) -> Vec<DVec2> {
        (0..self.trajectory.frame_count())
            .map(|f| {
                let t = self.trend_tangent(f);
                let d = self.trajectory.origins[f] - self.path_trend[f];
                DVec2::new(d.dot(t), d.dot(t.perp()))
            })
            .collect()
    }

    /// Per example frame, what placement reads there: the detail in D''s frame ([`Placement::Trend`]), the detail
    /// upright ([`Placement::Upright`]), the example origin ([`Placement::Rigid`]) and the example trend's arc length
    /// ([`UnitLibrary::trend_arc_at`]), unmirrored: for a GPU that places leaves itself.
    pub fn frame_rows(&self) -> impl Iterator<Item = (DVec2, DVec2, DVec2, f64)> + '_ {
        let o = &self.trajectory.origins;
        (0..self.trajectory.frame_count())
            .map(move |k| (self.local[k], o[k] - self.path_trend[k], o[k], self.trend_arc[k]))
    }

    /// Arc length of the example trend (smoothed over a swing) from frame 0 to frame position `f` (fractional,
    /// clamped).
    pub fn trend_arc_at(&self, f: f64) -> f64 {
        let last = self.trend_arc.len() - 1;
        let (i, u) = frame_position(f, last);
        let j = (i + 1).min(last);
        self.trend_arc[i] + (self.trend_arc[j] - self.trend_arc[i]) * u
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
        let (i, u) = frame_position(f, last);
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

    /// Velocity (scene units per example frame) of the motion between frames `f` and `f + 1` as `placement` lays
    /// it: the example origin's for rigid placement; along the trend, the trend's own speed along its tangent plus
    /// the change of the detail in D''s frame.
    fn placed_velocity(&self, f: usize, mirrored: bool, placement: Placement) -> DVec2 {
        if !placement.along_trend() {
            return self.velocity(f, mirrored);
        }
        let speed = self.trend_arc[f + 1] - self.trend_arc[f];
        let d = self.detail_at((f + 1) as f64, mirrored, Placement::Trend)
            - self.detail_at(f as f64, mirrored, Placement::Trend);
        DVec2::new(speed, 0.0) + d
    }

    fn seam_matrix(&self, placement: Placement) -> Vec<f64> {
        let n = self.candidates.len();
        let leaf = self.leaf_length();
        let way = &self.ways;
        let mut m = vec![0.0; n * n];
        for (a, ca) in self.candidates.iter().enumerate() {
            let end = ca.start_frame + ca.len_frames;
            let v_in = self.placed_velocity(end - 1, ca.mirrored, placement);
            let shape_in = self.shape_at((end - 1) as f64, ca.mirrored);
            let detail_in = self.detail_at(end as f64, ca.mirrored, Placement::Trend);
            for (b, cb) in self.candidates.iter().enumerate() {
                let v_out = self.placed_velocity(cb.start_frame, cb.mirrored, placement);
                let shape_out = self.shape_at(cb.start_frame as f64, cb.mirrored);
                let gap = if placement.along_trend() {
                    DETAIL_GAP_WEIGHT
                        * detail_in.distance(self.detail_at(cb.start_frame as f64, cb.mirrored, Placement::Trend))
                        / leaf
                } else {
                    0.0
                };
                let c = gap
                    + SEAM_WEIGHTS.angle * angle_between(v_in, v_out)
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
    /// Per candidate, its accent's time from the unit's start and the unit's length, seconds: what a
    /// [`RhythmTrack`](crate::rhythm::RhythmTrack) prices the landing of accents with.
    pub fn accents(&self) -> Vec<(f64, f64)> {
        let fps = self.trajectory.fps;
        self.candidates
            .iter()
            .map(|c| (c.accent_frames as f64 / fps, c.len_frames as f64 / fps))
            .collect()
    }

    fn follows_matrix(&self, placement: Placement) -> Vec<bool> {
        let n = self.candidates.len();
        let way = &self.ways;
        let alternates = |a: usize, b: usize| !placement.along_trend() || way[a] == 0.0 || way[a] != way[b];
        if self.clip.kind != crate::example::DetailKind::Tumble {
            let mut out = vec![true; n * n];
            for a in 0..n {
                for b in 0..n {
                    out[a * n + b] = alternates(a, b);
                }
            }
            return out;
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
                out[a * n + b] = dir_a.dot(dir_b) > 0.0 && spin_a == spin_b && alternates(a, b);
            }
        }
        out
    }
}

impl UnitLibrary {
    /// Which way each candidate swings: the sign of its detail's change across D', start to end; 0 where units are
    /// not cut at turning points of a swing (half-turns, fixed cuts).
    fn swing_ways(&self) -> Vec<f64> {
        let traj = &self.trajectory;
        // The sign of the detail's change over the unit, along x as the units were cut (a tumble: across D').
        let tumble = self.clip.kind == crate::example::DetailKind::Tumble;
        let chaotic = self.clip.kind == crate::example::DetailKind::Chaotic;
        let across = |f: usize| {
            if chaotic {
                return self.local[f].y;
            }
            if !tumble {
                return traj.detail(f).x;
            }
            traj.detail(f).dot(frame_tangent(&traj.trend, f).perp())
        };
        self.candidates
            .iter()
            .map(|c| {
                if !traj.swings {
                    return 0.0;
                }
                let change = across(c.start_frame + c.len_frames) - across(c.start_frame);
                if c.mirrored { -change.signum() } else { change.signum() }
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
