//! Quality metrics of a synthesized trajectory (ALGORITHMS.md section 5): trend fidelity, seams against the
//! example's own frame-to-frame changes, detail statistics kept, and variety.

use glam::DVec2;
use serde::{Deserialize, Serialize};

use super::library::{UnitLibrary, angle_between, rms_distance, speed_ratio};
use super::plan::Plan;
use crate::trajectory::ArcPath;
use crate::trajectory::path::distance_to_polyline;
use crate::trajectory::units::{lateral_turning_points, robust_half_range};

/// Swing statistics of a trajectory's detail.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DetailStats {
    /// Mean half peak-to-peak lateral swing between consecutive turning points, leaf lengths.
    pub swing_amplitude: f64,
    /// Lateral turning points per leaf length of descent.
    pub swings_per_length: f64,
    /// Robust lateral detail half-range, leaf lengths.
    pub detail_half_range: f64,
}

impl DetailStats {
    /// Statistics of the detail `path - trend`, both sampled per frame.
    pub fn of(path: &[DVec2], trend: &[DVec2], leaf: f64) -> Self {
        let detail: Vec<DVec2> = path.iter().zip(trend).map(|(p, d)| *p - *d).collect();
        let turns = lateral_turning_points(&detail, leaf);
        let swing_amplitude = if turns.len() >= 2 {
            turns
                .windows(2)
                .map(|w| (detail[w[1]].x - detail[w[0]].x).abs() / 2.0)
                .sum::<f64>()
                / (turns.len() - 1) as f64
                / leaf
        } else {
            0.0
        };
        let descent = match (trend.first(), trend.last()) {
            (Some(a), Some(b)) if a.y - b.y > 1e-9 => a.y - b.y,
            _ => ArcPath::new(trend).length(),
        };
        let xs: Vec<f64> = detail.iter().map(|d| d.x).collect();
        Self {
            swing_amplitude,
            swings_per_length: turns.len() as f64 / (descent / leaf).max(1e-9),
            detail_half_range: robust_half_range(&xs) / leaf,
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

/// The metrics of one plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Mean distance from T's re-extracted trend to D, leaf lengths.
    pub trend_mean: f64,
    /// Hausdorff distance between T's re-extracted trend and D, leaf lengths.
    pub trend_max: f64,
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
        // warp: these statistics are spatial) and re-extract the trend with the example's operator and period.
        let t_path = plan.sample_nominal(lib, fps);
        let t_trend = traj.operator.extract(&t_path, traj.period_frames);
        let to_d = t_trend.iter().map(|p| trend.distance_to(*p));
        let trend_mean = to_d.clone().sum::<f64>() / t_trend.len() as f64 / leaf;
        let from_d = trend.points().iter().map(|p| distance_to_polyline(&t_trend, *p));
        let trend_max = to_d.chain(from_d).fold(0.0, f64::max) / leaf;

        let mut seams = Vec::new();
        let mut seam_gap_max: f64 = 0.0;
        for i in 1..plan.units.len() {
            let prev = &plan.units[i - 1];
            let t = plan.units[i].start_time;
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
        for (i, u) in plan.units.iter().enumerate() {
            run = if i > 0 && plan.units[i - 1].source == u.source {
                run + 1
            } else {
                1
            };
            longest_run = longest_run.max(run);
        }
        let mut sources: Vec<usize> = plan.units.iter().map(|u| u.source).collect();
        sources.sort_unstable();
        sources.dedup();

        Self {
            trend_mean,
            trend_max,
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
            detail: DetailStats::of(&t_path, &t_trend, leaf),
            example_detail: DetailStats::of(&traj.origins, &traj.trend, leaf),
            longest_run,
            distinct_sources: sources.len(),
            units: plan.units.len(),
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
