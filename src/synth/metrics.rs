//! Quality metrics of a synthesized trajectory (docs/synthesis.md): trend fidelity, seams against the
//! example's own frame-to-frame changes, detail statistics kept, and variety.

use glam::DVec2;
use serde::{Deserialize, Serialize};

use super::library::{UnitLibrary, angle_between, rms_distance, speed_ratio};
use super::plan::Plan;
use crate::path::{distance_to_polyline, project_onto_polyline};
use crate::trajectory::ArcPath;
use crate::trajectory::units::{robust_half_range, visible_turns};

/// Swing statistics of a trajectory's detail, measured across its trend: the signed offset along the trend's
/// normal, and turns per leaf length of travel along the trend, so a slant or a hook does not change them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DetailStats {
    /// Mean half peak-to-peak offset between consecutive visible turns, leaf lengths.
    pub swing_amplitude: f64,
    /// Visible turns per leaf length of travel along the trend.
    pub swings_per_length: f64,
    /// Robust half-range of the offset, leaf lengths.
    pub detail_half_range: f64,
}

impl DetailStats {
    /// Statistics of `path` (one sample per frame) about the polyline `trend` it follows: offsets across it, turns
    /// found by [`visible_turns`].
    pub fn of(path: &[DVec2], trend: &[DVec2], leaf: f64) -> Self {
        let projected: Vec<(f64, f64)> = path.iter().map(|p| project_onto_polyline(trend, *p)).collect();
        let offsets: Vec<f64> = projected.iter().map(|p| p.1).collect();
        let turns = visible_turns(&offsets);
        let swing_amplitude = if turns.len() >= 2 {
            turns
                .windows(2)
                .map(|w| (offsets[w[1]] - offsets[w[0]]).abs() / 2.0)
                .sum::<f64>()
                / (turns.len() - 1) as f64
                / leaf
        } else {
            0.0
        };
        let (lo, hi) = projected
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p.0), hi.max(p.0))
            });
        let travel = if hi > lo { hi - lo } else { 0.0 };
        Self {
            swing_amplitude,
            swings_per_length: turns.len() as f64 / (travel / leaf).max(1e-9),
            detail_half_range: robust_half_range(&offsets) / leaf,
        }
    }
}

/// Frame-step changes: heading change, speed change and posture change between consecutive frames.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct StepChange {
    /// Heading change, radians.
    pub angle: f64,
    /// |ln speed ratio|.
    pub speed: f64,
    /// RMS change of the drawn leaf (relative to its origin), leaf lengths.
    pub posture: f64,
}

/// The macro-movement of a path along a drawn trend D: its signed offset across D smoothed over one swing (with
/// the example's trend operator), and D moved across by it. This is what trend fidelity measures and what plots
/// draw as T's trend.
#[derive(Debug, Clone, PartialEq)]
pub struct MacroMovement {
    /// Smoothed offset across D, per sample (scene units, positive on the left of D's direction).
    pub offsets: Vec<f64>,
    /// D at each sample's nearest point, moved across by the smoothed offset.
    pub path: Vec<DVec2>,
}

impl MacroMovement {
    /// The macro-movement of `path` (sampled at the example's rate) about `trend`.
    pub fn of(lib: &UnitLibrary, path: &[DVec2], trend: &ArcPath) -> Self {
        let projected: Vec<(f64, f64)> = path.iter().map(|p| project_onto_polyline(trend.points(), *p)).collect();
        let raw: Vec<DVec2> = projected.iter().map(|p| DVec2::new(p.1, 0.0)).collect();
        let offsets: Vec<f64> = (lib.trajectory.operator.extract(&raw, lib.swing_frames).iter())
            .map(|o| o.x)
            .collect();
        let path = projected
            .iter()
            .zip(&offsets)
            .map(|((arc, _), o)| trend.at(*arc) + trend.tangent_at(*arc).perp() * *o)
            .collect();
        Self { offsets, path }
    }
}

/// The metrics of one plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Mean distance of T's macro-movement from D, leaf lengths: T's offset across D, smoothed over one swing.
    pub trend_mean: f64,
    /// Hausdorff distance between T's macro-movement (D plus the smoothed offset) and D, leaf lengths.
    pub trend_max: f64,
    /// Distance from where the leaf ends to D's end, leaf lengths.
    #[serde(default)]
    pub end_gap: f64,
    /// Largest C0 gap at a unit junction, leaf lengths (0 by construction).
    pub seam_gap_max: f64,
    /// Mean of the frame-step changes across junctions.
    pub seam_mean: StepChange,
    /// Largest frame-step changes across junctions.
    pub seam_max: StepChange,
    /// 95th percentile of the same changes between frames inside the example's units.
    pub within_p95: StepChange,
    /// Share of junctions where any change exceeds the example's own 95th percentile.
    pub seams_flagged: f64,
    /// Detail statistics of T.
    pub detail: DetailStats,
    /// Detail statistics of the example T'.
    pub example_detail: DetailStats,
    /// Longest run of consecutive units from the same example unit.
    pub longest_run: usize,
    /// Distinct example units used.
    pub distinct_sources: usize,
    /// Units in the plan.
    pub units: usize,
}

impl Metrics {
    /// Measures `plan` (made by `lib` along the drawn trend `trend`).
    pub fn measure(lib: &UnitLibrary, plan: &Plan, trend: &ArcPath) -> Self {
        let traj = &lib.trajectory;
        let leaf = lib.leaf_length();
        let fps = traj.fps;
        let dt = 1.0 / fps;
        // Sample at the example's rate in nominal time (the same places along the path whatever the music's time
        // warp: these statistics are spatial). The path's offset across D is smoothed over one swing with the
        // example's operator: what is left is how far the macro-movement strays from D. (Smoothing the path itself
        // would also smooth D's curvature away: on an S of 7 leaf lengths' sway, D alone, smoothed over a tumble's
        // swing, sits 0.4 leaf lengths off D.)
        let t_path = plan.sample_nominal(lib, fps);
        let MacroMovement {
            offsets: smooth,
            path: t_trend,
        } = MacroMovement::of(lib, &t_path, trend);
        let trend_mean = smooth.iter().map(|o| o.abs()).sum::<f64>() / smooth.len().max(1) as f64 / leaf;
        let from_d = trend.points().iter().map(|p| distance_to_polyline(&t_trend, *p));
        let trend_max = smooth.iter().map(|o| o.abs()).chain(from_d).fold(0.0, f64::max) / leaf;
        let end_gap = match (t_path.last(), trend.points().last()) {
            (Some(a), Some(b)) => a.distance(*b) / leaf,
            _ => f64::INFINITY,
        };

        let mut seams = Vec::new();
        let mut seam_gap_max: f64 = 0.0;
        for i in 1..plan.unit_count() {
            let prev = plan.unit(lib, i - 1);
            let t = plan.start_time(i);
            let end_prev = plan.unit_origin_at(lib, i - 1, (prev.example_start + prev.example_frames) as f64);
            let start_next = plan.origin_at(lib, t);
            seam_gap_max = seam_gap_max.max(end_prev.distance(start_next) / leaf);
            let before = plan.origin_at(lib, t - dt);
            let after = plan.origin_at(lib, t + dt);
            seams.push(StepChange {
                angle: angle_between(start_next - before, after - start_next),
                speed: speed_ratio(start_next - before, after - start_next),
                posture: rms_distance(&plan.shape_at(lib, t - dt), &plan.shape_at(lib, t)) / leaf,
            });
        }
        let mut within = Vec::new();
        for unit in traj.units.iter().filter(|u| u.complete) {
            for f in unit.frames.start + 1..unit.frames.end {
                let (a, b) = (lib.velocity(f - 1, false), lib.velocity(f, false));
                within.push(StepChange {
                    angle: angle_between(a, b),
                    speed: speed_ratio(a, b),
                    posture: rms_distance(&lib.shape_at(f as f64, false), &lib.shape_at((f + 1) as f64, false)) / leaf,
                });
            }
        }
        let within_p95 = StepChange {
            angle: percentile(within.iter().map(|w| w.angle), 0.95),
            speed: percentile(within.iter().map(|w| w.speed), 0.95),
            posture: percentile(within.iter().map(|w| w.posture), 0.95),
        };
        let flagged = seams
            .iter()
            .filter(|s| s.angle > within_p95.angle || s.speed > within_p95.speed || s.posture > within_p95.posture)
            .count();
        let mean = |f: fn(&StepChange) -> f64| {
            if seams.is_empty() {
                0.0
            } else {
                seams.iter().map(f).sum::<f64>() / seams.len() as f64
            }
        };
        let max = |f: fn(&StepChange) -> f64| seams.iter().map(f).fold(0.0, f64::max);

        let mut longest_run = 0;
        let mut run = 0;
        let spans: Vec<_> = plan.units(lib).collect();
        for (i, u) in spans.iter().enumerate() {
            run = if i > 0 && spans[i - 1].source == u.source {
                run + 1
            } else {
                1
            };
            longest_run = longest_run.max(run);
        }
        let mut sources: Vec<usize> = spans.iter().map(|u| u.source).collect();
        sources.sort_unstable();
        sources.dedup();

        Self {
            trend_mean,
            trend_max,
            end_gap,
            seam_gap_max,
            seam_mean: StepChange {
                angle: mean(|s| s.angle),
                speed: mean(|s| s.speed),
                posture: mean(|s| s.posture),
            },
            seam_max: StepChange {
                angle: max(|s| s.angle),
                speed: max(|s| s.speed),
                posture: max(|s| s.posture),
            },
            within_p95,
            seams_flagged: if seams.is_empty() {
                0.0
            } else {
                flagged as f64 / seams.len() as f64
            },
            detail: DetailStats::of(&t_path, trend.points(), leaf),
            // The example's own detail, about the trend its units' detail is laid relative to.
            example_detail: DetailStats::of(&traj.origins, lib.path_trend(), leaf),
            longest_run,
            distinct_sources: sources.len(),
            units: plan.unit_count(),
        }
    }
}

/// The `q` quantile (nearest rank) of the values; 0 for none.
fn percentile(values: impl Iterator<Item = f64>, q: f64) -> f64 {
    let mut v: Vec<f64> = values.collect();
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}
/// Features of a synthesized trajectory: the plan sampled at the example's rate, its origins and the midrib of
/// the example posture it shows.
pub fn plan_features(lib: &UnitLibrary, plan: &Plan) -> crate::example::classify::FallFeatures {
    let fps = lib.trajectory.fps;
    let n = plan.frame_count(fps);
    let times: Vec<f64> = (0..n).map(|k| Plan::frame_time(k, fps)).collect();
    let origins: Vec<DVec2> = times.iter().map(|&t| plan.origin_at(lib, t)).collect();
    let angles: Vec<f64> = times
        .iter()
        .map(|&t| lib.clip.midrib_angle(&plan.shape_at(lib, t)))
        .collect();
    crate::example::classify::FallFeatures::measure(&origins, &angles, fps, lib.leaf_length())
}
