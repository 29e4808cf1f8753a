//! Every leaf's placement as one flat table of f32 rows: what a GPU reads to place the leaves itself, at any time,
//! as [`Animation::frame_into`](crate::anim::Animation::frame_into) places them without their points: T(t) through
//! the plan's units and time warp (section III, eq. 1's chain), the music's swing gain and gust, the frame position
//! in the posture fit, the side shown, the mirror, scale and squash, the wind's drift and the fade. A plan is static
//! data, so the table is built once per scene; each frame then needs only the time, the wind and which leaves are out.
//!
//! Rows are `[f32; 4]`; a `u32` is stored as its bits ([`f32::from_bits`]). The layout, which
//! `src/plugin/place.wgsl` reads (keep the two in step):
//! - rows `LEAF_ROWS i ..`: scene leaf `i` ([`LEAF_ROWS`] rows): `[start hi, start lo, scale, plan row]`,
//!   `[fade seconds (negative: despawns at its end), fit row, fit keys, fit frames]`, `[stretch amount (0: none),
//!   stretch reference speed, half an example frame (s), 0]`. The start is split in two f32 (hi + lo), so a leaf's
//!   local time keeps its precision however late in a long session it spawns.
//! - a plan ([`PLAN_ROWS`] rows): `[duration, nominal duration, example fps, flags]` (flags: bits 0-1 the
//!   placement, 0 trend, 1 upright, 2 rigid; bit 2 a time warp; bit 3 the music's intensity),
//!   `[units row, units, trend row, trend points]`, `[warp row, warp knots, example row, example frames]`,
//!   `[tangent half-window, leaf length, 0, 0]`.
//! - a unit ([`UNIT_ROWS`] rows, [`UnitPlace`](crate::synth::plan::UnitPlace)): `[nominal start, lo, hi, flags]`
//!   (bit 0 mirrored, bit 1 by trend), `[arc start, arc scale, trend arc at lo, per frame]`, `[shift, rigid start]`,
//!   `[gain at start, gain at end, gust at start, gust at end]`.
//! - a trend point: `[x, y, arc length, 0]`.
//! - a warp knot: `[t, u, rate at the segment's start, rate at its end]` (the last knot repeats the last rates).
//! - an example frame (2 rows): `[detail in D's frame, detail upright]`, `[example origin, example trend arc, 0]`.
//! - a posture fit: per frame and key `[w, det term, mixed term, 0]` ([`PostureFit::side_rows`]).
//!
//! Leaves, plans, trends, examples and fits shared by several leaves are stored once.

use std::collections::HashMap;
use std::sync::Arc;

use crate::posture::PostureFit;
use crate::scene::{AtEnd, SceneLeaves};
use crate::synth::{Placement, Plan, UnitLibrary};

/// Rows of a scene leaf's record.
pub const LEAF_ROWS: usize = 3;
/// Rows of a plan's record.
pub const PLAN_ROWS: usize = 4;
/// Rows of a unit's record.
pub const UNIT_ROWS: usize = 4;
/// The most rows a table holds: 128 MiB, the storage buffer binding every WebGPU device allows.
pub const MAX_ROWS: usize = 1 << 23;

/// The table (see the module's documentation).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PackedPlacement {
    /// Every row, the scene leaves' records first.
    pub rows: Vec<[f32; 4]>,
}

/// Why a scene's leaves cannot be placed from the table (the CPU then places them).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PackError {
    /// A posture fit has no side table (its frames do not all carry one weight and affine per key).
    #[error("leaf {0}'s posture fit has no side table")]
    NoSideTable(usize),
    /// The table would pass [`MAX_ROWS`] rows.
    #[error("the placement table passes {MAX_ROWS} rows (128 MiB)")]
    TooLarge,
}

/// A plan's library and trend (their addresses), duration (its bits) and unit count.
type PlanKey = (usize, usize, u64, u64);

fn bits(x: usize) -> f32 {
    f32::from_bits(x as u32)
}

/// `x` as two f32 (hi, lo) whose sum is `x` to about 1e-14 relative.
pub fn split(x: f64) -> (f32, f32) {
    let hi = x as f32;
    (hi, (x - hi as f64) as f32)
}

impl PackedPlacement {
    /// The table of every leaf of `leaves`.
    pub fn of(leaves: &SceneLeaves) -> Result<Self, PackError> {
        let n = leaves.leaves.len();
        let mut rows = vec![[0.0f32; 4]; LEAF_ROWS * n];
        let mut examples: HashMap<*const UnitLibrary, usize> = HashMap::new();
        let mut fits: HashMap<*const PostureFit, (usize, usize)> = HashMap::new();
        let mut trends: HashMap<*const crate::path::UniformPath, usize> = HashMap::new();
        // Plans bucketed by a cheap key (library, trend, duration, units), then told apart by equality: each
        // bucket's (leaf, record row) pairs.
        let mut plans: HashMap<PlanKey, Vec<(usize, usize)>> = HashMap::new();
        for (i, leaf) in leaves.leaves.iter().enumerate() {
            let a = &leaf.animation;
            let lib = &*a.library;
            let example_row = *examples.entry(Arc::as_ptr(&a.library)).or_insert_with(|| {
                let at = rows.len();
                for (local, upright, origin, arc) in lib.frame_rows() {
                    rows.push([local.x as f32, local.y as f32, upright.x as f32, upright.y as f32]);
                    rows.push([origin.x as f32, origin.y as f32, arc as f32, 0.0]);
                }
                at
            });
            let (fit_row, keys) = match fits.get(&Arc::as_ptr(&a.posture)) {
                Some(&fit) => fit,
                None => {
                    let (keys, side) = a.posture.side_rows().ok_or(PackError::NoSideTable(i))?;
                    let at = rows.len();
                    rows.extend(side.iter().map(|r| [r[0] as f32, r[1] as f32, r[2] as f32, 0.0]));
                    fits.insert(Arc::as_ptr(&a.posture), (at, keys));
                    (at, keys)
                }
            };
            let plan = &a.plan;
            let key = (
                Arc::as_ptr(&a.library) as usize,
                Arc::as_ptr(&plan.trend) as usize,
                plan.duration.to_bits(),
                plan.unit_count() as u64,
            );
            let bucket = plans.entry(key).or_default();
            let plan_row = match bucket
                .iter()
                .find(|(leaf, _)| leaves.leaves[*leaf].animation.plan == *plan)
            {
                Some(&(_, row)) => row,
                None => {
                    let trend_row = *trends.entry(Arc::as_ptr(&plan.trend)).or_insert_with(|| {
                        let at = rows.len();
                        let path = &plan.trend;
                        for (p, arc) in path.points().iter().zip(path.arc_lengths()) {
                            rows.push([p.x as f32, p.y as f32, *arc as f32, 0.0]);
                        }
                        at
                    });
                    let row = Self::push_plan(&mut rows, plan, lib, trend_row, example_row);
                    bucket.push((i, row));
                    row
                }
            };
            let (hi, lo) = split(a.start);
            let fade = match leaf.at_end {
                AtEnd::Despawn => -1.0,
                AtEnd::LandAndFade(s) => s.max(0.0) as f32,
            };
            let (amount, reference) = a
                .stretch
                .map_or((0.0, 0.0), |s| (s.amount as f32, s.reference_speed as f32));
            let half_frame = 0.5 / lib.trajectory.fps.max(1e-9);
            rows[LEAF_ROWS * i] = [hi, lo, a.scale as f32, bits(plan_row)];
            rows[LEAF_ROWS * i + 1] = [fade, bits(fit_row), bits(keys), bits(a.posture.frames.len())];
            rows[LEAF_ROWS * i + 2] = [amount, reference, half_frame as f32, 0.0];
        }
        if rows.len() > MAX_ROWS {
            return Err(PackError::TooLarge);
        }
        Ok(Self { rows })
    }

    /// Appends `plan`'s record, its units and its warp; returns the record's row.
    fn push_plan(
        rows: &mut Vec<[f32; 4]>,
        plan: &Plan,
        lib: &UnitLibrary,
        trend_row: usize,
        example_row: usize,
    ) -> usize {
        let units_row = rows.len();
        for u in plan.unit_places(lib) {
            let flags = u32::from(u.mirrored) | (u32::from(u.by_trend) << 1);
            rows.push([u.start as f32, bits(u.lo), bits(u.hi), f32::from_bits(flags)]);
            rows.push([
                u.arc_start as f32,
                u.arc_scale as f32,
                u.trend_arc_start as f32,
                u.per_frame as f32,
            ]);
            rows.push([
                u.shift.x as f32,
                u.shift.y as f32,
                u.rigid_start.x as f32,
                u.rigid_start.y as f32,
            ]);
            rows.push([u.gain.0 as f32, u.gain.1 as f32, u.gust.0 as f32, u.gust.1 as f32]);
        }
        let warp_row = rows.len();
        let knots = match &plan.warp {
            Some(w) => {
                let (t, u, ends) = w.segments();
                for k in 0..t.len() {
                    let (a, b) = ends.get(k).or(ends.last()).copied().unwrap_or((1.0, 1.0));
                    rows.push([t[k] as f32, u[k] as f32, a as f32, b as f32]);
                }
                t.len()
            }
            None => 0,
        };
        let placement = match plan.placement {
            Placement::Trend => 0u32,
            Placement::Upright => 1,
            Placement::Rigid => 2,
        };
        let flags = placement | (u32::from(knots >= 2) << 2) | (u32::from(plan.intensity.is_some()) << 3);
        let row = rows.len();
        rows.push([
            plan.duration as f32,
            plan.nominal_duration as f32,
            plan.example_fps as f32,
            f32::from_bits(flags),
        ]);
        rows.push([
            bits(units_row),
            bits(plan.unit_count()),
            bits(trend_row),
            bits(plan.trend.points().len()),
        ]);
        rows.push([
            bits(warp_row),
            bits(knots),
            bits(example_row),
            bits(lib.trajectory.frame_count()),
        ]);
        rows.push([plan.tangent_window(lib) as f32, lib.leaf_length() as f32, 0.0, 0.0]);
        row
    }

    /// Bytes the table holds.
    pub fn bytes(&self) -> usize {
        self.rows.len() * std::mem::size_of::<[f32; 4]>()
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;
    use crate::scene::Scene;

    fn leaves() -> SceneLeaves {
        let scene = Scene::parse(
            r#"(
                fps: 24.0,
                duration: 10.0,
                seed: 4,
                groups: [
                    (example: "flutter_gentle", leaf: "birch", count: 3, at_end: LandAndFade(0.5),
                     trend: (kind: Polyline, points: [(0.0, 0.0), (1.0, -6.0)])),
                    (example: "chaotic_gusty", leaf: "oak", count: 2, placement: Rigid, at_end: Despawn,
                     trend: (kind: Polyline, points: [(4.0, 0.0), (4.0, -6.0)])),
                ],
            )"#,
            Path::new("packed.ron"),
        )
        .unwrap();
        SceneLeaves::build(&scene, Path::new(".")).unwrap()
    }

    /// A row index stored as its bits.
    fn at(row: f32) -> usize {
        row.to_bits() as usize
    }

    #[test]
    fn every_leaf_record_names_its_plan_units_trend_and_example() {
        let leaves = leaves();
        let table = PackedPlacement::of(&leaves).unwrap();
        let rows = &table.rows;
        for (i, leaf) in leaves.leaves.iter().enumerate() {
            let a = &leaf.animation;
            let [hi, lo, scale, plan] = rows[LEAF_ROWS * i];
            assert_eq!(hi as f64 + lo as f64, a.start, "leaf {i}: start");
            assert_eq!(scale, a.scale as f32);
            let fade = rows[LEAF_ROWS * i + 1][0];
            assert_eq!(fade < 0.0, matches!(leaf.at_end, AtEnd::Despawn));
            let p = at(plan);
            assert_eq!(rows[p][0], a.plan.duration as f32);
            let placement = rows[p][3].to_bits() & 3;
            assert_eq!(placement, if a.plan.placement == Placement::Rigid { 2 } else { 0 });
            let [units_at, units, trend_at, points] = rows[p + 1].map(|x| x.to_bits() as usize);
            assert_eq!(units, a.plan.unit_count());
            for (k, u) in a.plan.unit_places(&a.library).enumerate() {
                let r = units_at + UNIT_ROWS * k;
                assert_eq!(rows[r][0], u.start as f32);
                assert_eq!(
                    (rows[r][1].to_bits() as usize, rows[r][2].to_bits() as usize),
                    (u.lo, u.hi)
                );
                assert_eq!(rows[r][3].to_bits() & 1 == 1, u.mirrored);
                assert_eq!(rows[r + 1][0], u.arc_start as f32);
            }
            assert_eq!(points, a.plan.trend.points().len());
            let last = a.plan.trend.points()[points - 1];
            assert_eq!(rows[trend_at + points - 1][..2], [last.x as f32, last.y as f32]);
            let frames = rows[p + 2][3].to_bits() as usize;
            assert_eq!(frames, a.library.trajectory.frame_count());
        }
    }

    #[test]
    fn leaves_that_share_a_plan_share_its_rows() {
        let leaves = leaves();
        let one = PackedPlacement::of(&leaves).unwrap().rows.len();
        let n = leaves.leaves.len();
        // Ten times the leaves, the same plans: only the leaves' own records are new.
        let many = PackedPlacement::of(&leaves.repeated(10 * n)).unwrap().rows.len();
        assert_eq!(many - one, LEAF_ROWS * 9 * n);
    }
}
