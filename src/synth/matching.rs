//! Unit matching (paper eq. 1) in two modes: the paper's greedy choice per trend part, and a global beam search
//! over the unit sequence with a seam cost (the motion-graph way, Kovar et al. 2002).
//!
//! Both chain units end to start, so T is continuous: unit i is translated so it starts where unit i-1 ended, and
//! its trend piece then starts at that point minus its own start detail. The part D_i of the drawn trend it is
//! compared with starts at the arc length the previous units' trends have covered, and the distance d(D_i, D'_tj) of
//! eq. (1) is Kovar's path error: squared distance between the two at equal arc lengths, in leaf lengths. Any
//! sideways drift of the chain away from D therefore shows up in the cost of the next unit, which corrects it.

use std::collections::{BTreeMap, BTreeSet};
use std::sync::Arc;

use glam::DVec2;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::SynthError;
use super::library::{Placement, TREND_SAMPLES, UnitLibrary};
use super::plan::Plan;
use crate::rhythm::track::{GridState, Landing, RhythmTrack};
use crate::trajectory::{ArcPath, UniformPath};

/// Which matcher to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
// Command-line values only with the `cli` feature: the core does not depend on clap otherwise.
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum MatchMode {
    /// Paper eq. (1): each trend part takes the unit whose trend matches best, one after another.
    Paper,
    /// Beam search over whole unit sequences, cost = trend match + lambda x seam cost.
    #[default]
    Global,
}

/// Matcher settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SynthOptions {
    /// Matcher.
    pub mode: MatchMode,
    /// Weight of the seam cost against the trend match (global mode).
    pub lambda: f64,
    /// Partial sequences kept per step (global mode).
    pub beam_width: usize,
    /// Seeded jitter added to every candidate's cost, in the units of the trend match: near-equal candidates are
    /// chosen by the seed, so leaves on the same trend differ. Zero makes the choice the pure minimum.
    pub variety: f64,
    /// Seed of the jitter.
    pub seed: u64,
    /// How units are placed along D: detail laid along the trend (default) or the paper's rigid translation.
    #[serde(default)]
    pub placement: Placement,
}

impl Default for SynthOptions {
    fn default() -> Self {
        Self {
            mode: MatchMode::default(),
            lambda: 0.02,
            beam_width: 6,
            variety: 0.01,
            seed: 0,
            placement: Placement::default(),
        }
    }
}

/// Interactive edits: pin a unit at a place in the sequence, or exclude example units, then re-synthesize the rest.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Edits {
    /// Step index of the output sequence -> (example unit, mirrored) that must be used there.
    pub pins: BTreeMap<usize, (usize, bool)>,
    /// Example units never to use (unless pinned).
    pub excluded: BTreeSet<usize>,
}

/// The drawn trend D, sampled for O(1) evaluation by arc length.
#[derive(Debug, Clone)]
pub struct TrendTrack {
    path: Arc<UniformPath>,
    /// Where the last unit may end: within half a typical unit of D's end.
    stop_at: f64,
}

/// Safety cap on units per leaf, far above any real trend (a 20 s fall is 10-40 units).
const MAX_UNITS: usize = 10_000;

impl TrendTrack {
    /// Prepares D for matching units of `lib`.
    pub fn new(trend: &ArcPath, lib: &UnitLibrary) -> Self {
        let path = trend.clone().indexed();
        let stop_at = (path.length() - 0.5 * lib.median_trend_len).max(0.0);
        Self {
            path: Arc::new(path),
            stop_at,
        }
    }

    /// D, sampled.
    pub fn path(&self) -> &UniformPath {
        &self.path
    }

    /// D, sampled, shared (plans keep it to evaluate along).
    pub fn shared(&self) -> Arc<UniformPath> {
        self.path.clone()
    }

    /// D at arc length `s`.
    #[inline]
    pub fn at(&self, s: f64) -> DVec2 {
        self.path.at(s)
    }

    /// Arc length of D.
    pub fn length(&self) -> f64 {
        self.path.length()
    }
}

/// Where a partial chain stands: the end point of T so far and the arc length of D its trend has covered.
#[derive(Debug, Clone, Copy)]
struct Head {
    /// End of T; `None` before the first unit, whose trend starts exactly at D(0).
    end: Option<DVec2>,
    arc: f64,
    last: Option<usize>,
    /// Where the chain stands on the beat grid (music sync only).
    grid: GridState,
    /// Example units of the last few picks, newest first (`usize::MAX`: none yet).
    recent: [usize; RECENT],
}

impl Head {
    const START: Self = Self {
        end: None,
        arc: 0.0,
        last: None,
        grid: GridState::START,
        recent: [usize::MAX; RECENT],
    };

    /// The head after picking a unit of example unit `source`.
    fn then(&self, end: DVec2, arc: f64, c: usize, source: usize, grid: GridState) -> Self {
        let mut recent = [source; RECENT];
        recent[1..].copy_from_slice(&self.recent[..RECENT - 1]);
        Self {
            end: Some(end),
            arc,
            last: Some(c),
            grid,
            recent,
        }
    }

    /// Times example unit `source` was among the last few picks.
    fn reuses(&self, source: usize) -> usize {
        self.recent.iter().filter(|&&r| r == source).count()
    }
}

/// Weight of the trend match along the trend, against rigid placement's. Laid along D, a unit follows D whatever
/// its own drift; the match only prefers units whose drift needs the least turning of their detail, so it weighs
/// half, and the reuse cost, the rhythm term and jitter spread the choice over more of the example's units.
/// Measured on every example x six trend families x eight seeds (720 plans): 719 meet the goals (the one miss is
/// chaotic_gusty on a hook, its swing 26% small). Weaker for every kind (0.1) also meets 719, but lets a swaying
/// none clip flip between mirrored units (the classifier then calls it chaotic).
const ALONG_MATCH: f64 = 0.5;
/// The same for a chaotic clip, whose units' drift wanders from unit to unit: a direction preference would keep
/// it to the few units that happen to drift D's way.
const ALONG_MATCH_CHAOTIC: f64 = 0.1;

/// Picks remembered for the reuse cost.
const RECENT: usize = 4;

/// Cost per recent reuse of an example unit, in the units of the trend match (leaf lengths squared), along the
/// trend. A deterministic matcher otherwise settles into the cheapest few units and repeats them, and their detail
/// is not the example's (a chaotic clip's calmest swings, say); cycling through more units keeps its statistics.
const REUSE: f64 = 0.05;

/// One chosen unit: the candidate, the arc length of D where its trend starts, and the grid point its accent
/// lands on (music sync only).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Pick {
    pub(crate) candidate: usize,
    pub(crate) arc_start: f64,
    pub(crate) landed: Option<usize>,
}

/// The landing choices for a candidate after `head`, written into `out` (cleared first; the matchers reuse one
/// list): one free choice without a rhythm track. Each is (the part of the weighted rhythm cost that prices the
/// rate, the part paid per accent, the grid state after it, the grid point).
fn landings(lib: &UnitLibrary, rhythm: Option<&RhythmTrack>, head: &Head, c: usize, out: &mut Vec<Landing>) {
    match rhythm {
        None => {
            out.clear();
            out.push(Landing {
                cost: 0.0,
                accent: 0.0,
                state: head.grid,
                point: None,
            });
        }
        Some(r) => {
            // A swing the same way as the one before leaves no turning point at the seam: the accent landed there
            // is lost to the eye, so it costs what a miss costs.
            let lost = head
                .last
                .is_some_and(|p| lib.swing_way(p) != 0.0 && lib.swing_way(p) == lib.swing_way(c));
            let extra = if lost { RhythmTrack::MISS } else { 0.0 };
            let w = r.options().weight;
            r.landings_into(&head.grid, c, out);
            for l in out.iter_mut() {
                // Weighted: `cost` the part that prices the rate, `accent` the part paid per accent.
                (l.cost, l.accent) = (w * (l.cost - l.accent), w * (l.accent + extra));
            }
        }
    }
}

/// Per-step jitter, drawn in step order from one seeded stream so both modes see the same values.
struct Jitter {
    rng: ChaCha8Rng,
    table: Vec<Vec<f64>>,
    scale: f64,
    width: usize,
}

impl Jitter {
    fn new(seed: u64, scale: f64, width: usize) -> Self {
        Self {
            rng: ChaCha8Rng::seed_from_u64(seed),
            table: Vec::new(),
            scale,
            width,
        }
    }

    fn step(&mut self, step: usize) -> &[f64] {
        while self.table.len() <= step {
            let row = (0..self.width).map(|_| self.scale * self.rng.random::<f64>()).collect();
            self.table.push(row);
        }
        &self.table[step]
    }
}

impl UnitLibrary {
    /// Mean squared distance, in leaf lengths squared, between the candidate's trend placed after `head` and the
    /// drawn trend at equal arc lengths: d(D_i, D'_tj) of eq. (1). Also returns where T and the arc end. `None` as
    /// soon as the distance is known to exceed `bound`: the matchers only need candidates that can still win.
    /// `d0` is D at the head's arc length, `track.at(head.arc)` (the same for every candidate after one head).
    #[inline]
    fn match_cost(
        &self,
        c: usize,
        head: &Head,
        d0: DVec2,
        track: &TrendTrack,
        placement: Placement,
        bound: f64,
    ) -> Option<(f64, DVec2, f64)> {
        let cand = &self.candidates[c];
        // Laid along the trend, a unit's trend starts on D where the chain has reached: the match compares its
        // direction and bend with D_i there. Placed rigidly, it starts where the chain's end puts it, so any drift
        // so far is in the cost.
        let trend_start = match head.end {
            Some(end) if !placement.along_trend() => end - cand.start_detail,
            _ => d0,
        };
        let leaf = self.leaf_length();
        let norm = TREND_SAMPLES as f64 * leaf * leaf;
        let limit = bound * norm / self.match_weight(placement);
        // Along the trend the unit covers its swing-smoothed trend's arc; its trend's shape is compared over it.
        let len = cand.arc_len(placement);
        let stretch = len / cand.trend_len;
        let step = len / (TREND_SAMPLES - 1) as f64;
        let mut err = 0.0;
        for (k, s) in cand.trend_samples.iter().enumerate() {
            let on_d = if k == 0 {
                d0
            } else {
                track.at(head.arc + step * k as f64)
            };
            let d = trend_start + *s * stretch - on_d;
            err += d.length_squared();
            if err > limit {
                return None;
            }
        }
        let end = trend_start + cand.start_detail + cand.end_offset;
        let w = self.match_weight(placement);
        Some((w * err / norm, end, head.arc + len))
    }

    /// Median arc length of D a candidate covers, placed as `placement` says.
    fn median_arc(&self, placement: Placement) -> f64 {
        let mut lens: Vec<f64> = self.candidates.iter().map(|c| c.arc_len(placement)).collect();
        lens.sort_by(f64::total_cmp);
        lens.get(lens.len() / 2).copied().unwrap_or(0.0)
    }

    /// Weight of the trend match for `placement` (see [`ALONG_MATCH`]).
    #[inline]
    fn match_weight(&self, placement: Placement) -> f64 {
        match (placement.along_trend(), self.clip.kind) {
            (false, _) => 1.0,
            (true, crate::example::DetailKind::Chaotic) => ALONG_MATCH_CHAOTIC,
            (true, _) => ALONG_MATCH,
        }
    }

    /// The reuse cost of picking `c` after `head` (along the trend, for clips cut at swings; rigid placement is the
    /// paper's matcher).
    #[inline]
    fn reuse_cost(&self, placement: Placement, head: &Head, c: usize) -> f64 {
        // A swingless clip (cut at fixed lengths) has no swing statistics to keep; cycling its units would only add
        // posture jumps at the seams.
        if placement.along_trend() && self.trajectory.swings {
            REUSE * head.reuses(self.candidates[c].source) as f64
        } else {
            0.0
        }
    }

    /// The candidates allowed at `step`: the pinned one, or all but the excluded.
    fn allowed(&self, step: usize, edits: &Edits) -> Result<Allowed, SynthError> {
        if let Some(&(source, mirrored)) = edits.pins.get(&step) {
            let c = self
                .candidates
                .iter()
                .position(|c| c.source == source && c.mirrored == mirrored)
                .ok_or(SynthError::BadPin { step, unit: source })?;
            return Ok(Allowed::One(c));
        }
        Ok(Allowed::AllBut)
    }

    fn is_excluded(&self, c: usize, edits: &Edits) -> bool {
        edits.excluded.contains(&self.candidates[c].source)
    }

    /// Whether `c` may come after `last` here: it follows it (see [`UnitLibrary::follows`]), unless nothing
    /// allowed does, when the constraint gives way rather than the plan failing.
    fn may_follow(
        &self,
        placement: Placement,
        last: Option<usize>,
        c: usize,
        allowed: &Allowed,
        edits: &Edits,
    ) -> bool {
        let Some(p) = last else {
            return true;
        };
        self.follows(placement, p, c)
            || !allowed.iter(self.candidates.len()).any(|d| {
                self.follows(placement, p, d) && (matches!(allowed, Allowed::One(_)) || !self.is_excluded(d, edits))
            })
    }

    /// Plans one leaf along the drawn trend.
    pub fn plan(&self, trend: &TrendTrack, options: &SynthOptions, edits: &Edits) -> Result<Plan, SynthError> {
        let picks = self.picks(trend, options, edits, None)?;
        Ok(Plan::chain(self, &picks, trend, options.placement))
    }

    /// Plans one leaf along the drawn trend in time with its beat grid: the match gains the rhythm term of
    /// [`crate::rhythm::track`], and the plan is retimed so each landed accent falls on its grid point.
    pub fn plan_synced(
        &self,
        trend: &TrendTrack,
        options: &SynthOptions,
        edits: &Edits,
        rhythm: &RhythmTrack,
    ) -> Result<Plan, SynthError> {
        let o = SynthOptions {
            beam_width: rhythm.options().beam_width.max(options.beam_width),
            ..options.clone()
        };
        let picks = self.picks(trend, &o, edits, Some(rhythm))?;
        let mut plan = Plan::chain(self, &picks, trend, options.placement);
        // Each grid point takes the accent where the placed path turns, not the example's frame of it.
        plan.settle_accents(self);
        let fps = self.trajectory.fps;
        // (A hair inside the rate bounds: a mean at a bound, rounded, would leave it.)
        let (lo, hi) = rhythm.options().rate;
        let (lo, hi) = (lo * (1.0 + 1e-6), hi * (1.0 - 1e-6));
        let mut knots = vec![(0.0, 0.0)];
        // The knot before's nominal time as the match planned it (the accent's example frame).
        let mut planned_before = 0.0;
        for (i, p) in picks.iter().enumerate() {
            // A unit cut short where the leaf comes to rest (the last, along the trend) may end before its accent.
            let (Some(j), Some(nominal)) = (p.landed, plan.accent_nominal(self, i)) else {
                continue;
            };
            let (t, c) = (rhythm.grid()[j].time, &self.candidates[p.candidate]);
            // The match chose this landing for the accent's example frame; the nudged accent may not take the mean
            // rate from the knot before outside the bounds where the match's own plan stayed inside them.
            let planned = plan.nominal_start(i) + c.accent_frames as f64 / fps;
            let &(t0, u0) = knots.last().unwrap_or(&(0.0, 0.0));
            let mean = (planned - planned_before) / (t - t0);
            let (min, max) = (u0 + lo.min(mean) * (t - t0), u0 + hi.max(mean) * (t - t0));
            knots.push((t, nominal.max(min).min(max)));
            planned_before = planned;
        }
        // After the last landed accent the rest plays at rate 1, so leaves leave the music's grid gently.
        if let Some(&(t, u)) = knots.last() {
            let end = plan.nominal_duration;
            if end > u + 0.5 / fps {
                knots.push((t + (end - u), end));
            }
        }
        plan.retime(&knots, rhythm.options().rate);
        Ok(plan)
    }

    fn picks(
        &self,
        trend: &TrendTrack,
        options: &SynthOptions,
        edits: &Edits,
        rhythm: Option<&RhythmTrack>,
    ) -> Result<Vec<Pick>, SynthError> {
        // An exclusion of a unit the example does not have would be silently ignored: it is the user's mistake.
        if let Some(&unit) = edits
            .excluded
            .iter()
            .find(|&&u| !self.candidates.iter().any(|c| c.source == u))
        {
            return Err(SynthError::BadExclusion(unit));
        }
        match options.mode {
            MatchMode::Paper => self.greedy(trend, options, edits, rhythm),
            MatchMode::Global => self.beam(trend, options, edits, rhythm),
        }
    }

    /// Plans many leaves in parallel, leaf `i` along `trends[i]` with seed `options.seed + i`. Each leaf is planned
    /// on its own from the shared library, so the result is the same whatever the thread count.
    pub fn plan_many(&self, trends: &[TrendTrack], options: &SynthOptions) -> Result<Vec<Plan>, SynthError> {
        use rayon::prelude::*;
        let edits = Edits::default();
        trends
            .par_iter()
            .enumerate()
            .map(|(i, t)| {
                let o = SynthOptions {
                    seed: options.seed.wrapping_add(i as u64),
                    ..options.clone()
                };
                self.plan(t, &o, &edits)
            })
            .collect()
    }

    fn greedy(
        &self,
        track: &TrendTrack,
        o: &SynthOptions,
        edits: &Edits,
        rhythm: Option<&RhythmTrack>,
    ) -> Result<Vec<Pick>, SynthError> {
        let mut jitter = Jitter::new(o.seed, o.variety, self.candidates.len());
        let mut head = Head::START;
        let mut picks = Vec::new();
        let mut choices = Vec::new();
        for step in 0..MAX_UNITS {
            let allowed = self.allowed(step, edits)?;
            let jit = jitter.step(step);
            let mut best: Option<(f64, usize, DVec2, f64, GridState, Option<usize>)> = None;
            let d0 = track.at(head.arc);
            for c in allowed.iter(self.candidates.len()) {
                if matches!(allowed, Allowed::AllBut) && self.is_excluded(c, edits) {
                    continue;
                }
                if !self.may_follow(o.placement, head.last, c, &allowed, edits) {
                    continue;
                }
                let bound = best.map_or(f64::INFINITY, |b| b.0 - jit[c]);
                if let Some((cost, end, arc)) = self.match_cost(c, &head, d0, track, o.placement, bound) {
                    landings(self, rhythm, &head, c, &mut choices);
                    for &Landing {
                        cost: rate,
                        accent,
                        state: grid,
                        point: landed,
                    } in &choices
                    {
                        let cost = cost + jit[c] + rate + accent + self.reuse_cost(o.placement, &head, c);
                        if best.is_none_or(|b| cost < b.0) {
                            best = Some((cost, c, end, arc, grid, landed));
                        }
                    }
                }
            }
            let (_, c, end, arc, grid, landed) = best.ok_or(SynthError::AllExcluded)?;
            picks.push(Pick {
                candidate: c,
                arc_start: head.arc,
                landed,
            });
            head = head.then(end, arc, c, self.candidates[c].source, grid);
            if arc >= track.stop_at {
                return Ok(picks);
            }
        }
        Err(SynthError::TrendTooLong(MAX_UNITS))
    }

    fn beam(
        &self,
        track: &TrendTrack,
        o: &SynthOptions,
        edits: &Edits,
        rhythm: Option<&RhythmTrack>,
    ) -> Result<Vec<Pick>, SynthError> {
        struct Node {
            head: Head,
            cost: f64,
            parent: usize,
            arc_start: f64,
            landed: Option<usize>,
        }
        const ROOT: usize = usize::MAX;
        let n = self.candidates.len();
        let leaf = self.leaf_length();
        let mut jitter = Jitter::new(o.seed, o.variety, n);
        let typical = self.median_arc(o.placement) / leaf;
        let mut arena: Vec<Node> = Vec::new();
        let mut choices = Vec::new();
        let mut beam: Vec<usize> = vec![ROOT];
        let mut best_done: Option<(f64, usize)> = None;
        // With music the beam keeps partial chains of both grid phases: those whose last accent landed on a beat
        // (or none yet) and those on a half beat. A chain on the half-beat phase stays there while its units span
        // whole beats, so its cost shows only later; ranked together, a leaf whose first accent can only reach a
        // half beat fills the beam with chains on that phase, and the one that lets that accent go and lands the
        // rest on beats is lost.
        let classes = if rhythm.is_some() { 2 } else { 1 };
        let mut kept: Vec<TopK> = (0..classes)
            .map(|_| TopK::new(o.beam_width.div_ceil(classes).max(1)))
            .collect();
        for step in 0..MAX_UNITS {
            if beam.is_empty() {
                break;
            }
            let allowed = self.allowed(step, edits)?;
            let jit = jitter.step(step).to_vec();
            kept.iter_mut().for_each(|k| k.items.clear());
            for &b in &beam {
                let (head, cost0) = if b == ROOT {
                    (Head::START, 0.0)
                } else {
                    (arena[b].head, arena[b].cost)
                };
                let d0 = track.at(head.arc);
                for c in allowed.iter(n) {
                    if matches!(allowed, Allowed::AllBut) && self.is_excluded(c, edits) {
                        continue;
                    }
                    if !self.may_follow(o.placement, head.last, c, &allowed, edits) {
                        continue;
                    }
                    let cand = &self.candidates[c];
                    let seam = head.last.map_or(0.0, |p| self.seam(o.placement, p, c));
                    let fixed = cost0 + o.lambda * seam;
                    let weight = cand.arc_len(o.placement) / leaf;
                    let arc_new = head.arc + cand.arc_len(o.placement);
                    // The largest match that could still enter the beam (or beat the best finished chain).
                    let budget = if arc_new >= track.stop_at {
                        best_done.map_or(f64::INFINITY, |d| d.0)
                    } else {
                        kept.iter().map(TopK::threshold).fold(0.0, f64::max) * arc_new.max(1e-9)
                    };
                    let bound = (budget - fixed) / weight - jit[c];
                    let Some((m, end, arc)) = self.match_cost(c, &head, d0, track, o.placement, bound) else {
                        continue;
                    };
                    // Match integrated over the arc length it covers, so sequences of different unit counts compare.
                    let matched = fixed + (m + jit[c] + self.reuse_cost(o.placement, &head, c)) * weight;
                    landings(self, rhythm, &head, c, &mut choices);
                    for &Landing {
                        cost: rate,
                        accent,
                        state: grid,
                        point: landed,
                    } in &choices
                    {
                        // The rate is priced over the arc the unit covers (the goal weighs it by time); what is
                        // paid per accent is priced as if over a typical unit, so a short unit's miss costs what
                        // any miss costs (weighted by its own arc, a 0.2 s chaotic swing missed the grid cheaply).
                        let cost = matched + rate * weight + accent * typical;
                        arena.push(Node {
                            head: head.then(end, arc, c, cand.source, grid),
                            cost,
                            parent: b,
                            arc_start: head.arc,
                            landed,
                        });
                        let id = arena.len() - 1;
                        if arc >= track.stop_at {
                            if best_done.is_none_or(|d| cost < d.0) {
                                best_done = Some((cost, id));
                            }
                        } else {
                            // Rank partial chains by cost per arc length covered, per grid phase.
                            let class = rhythm.is_some_and(|r| r.on_half_beat(&grid)) as usize;
                            kept[class.min(classes - 1)].offer(cost / arc.max(1e-9), id);
                        }
                    }
                }
            }
            if kept.iter().all(|k| k.items.is_empty()) && best_done.is_none() {
                return Err(SynthError::AllExcluded);
            }
            // Costs only grow: once a finished chain is cheaper than every open one, nothing can beat it.
            beam = kept
                .iter()
                .flat_map(|k| k.items.iter())
                .map(|&(_, id)| id)
                .filter(|&id| best_done.is_none_or(|d| arena[id].cost < d.0))
                .collect();
        }
        // The beam ran its MAX_UNITS steps without reaching D's end.
        let (_, mut id) = best_done.ok_or(SynthError::TrendTooLong(MAX_UNITS))?;
        let mut picks = Vec::new();
        while id != ROOT {
            let node = &arena[id];
            picks.push(Pick {
                candidate: node.head.last.unwrap_or_default(),
                arc_start: node.arc_start,
                landed: node.landed,
            });
            id = node.parent;
        }
        picks.reverse();
        Ok(picks)
    }
}

/// The k best (rank, id) pairs seen, sorted; ties go to the earlier id.
struct TopK {
    k: usize,
    items: Vec<(f64, usize)>,
}

impl TopK {
    fn new(k: usize) -> Self {
        Self {
            k,
            items: Vec::with_capacity(k + 1),
        }
    }

    /// The rank an item must beat to be kept.
    fn threshold(&self) -> f64 {
        if self.items.len() < self.k {
            f64::INFINITY
        } else {
            self.items[self.k - 1].0
        }
    }

    fn offer(&mut self, rank: f64, id: usize) {
        if rank >= self.threshold() {
            return;
        }
        let at = self.items.partition_point(|&(r, _)| r <= rank);
        self.items.insert(at, (rank, id));
        self.items.truncate(self.k);
    }
}

enum Allowed {
    One(usize),
    AllBut,
}

impl Allowed {
    fn iter(&self, n: usize) -> std::ops::Range<usize> {
        match *self {
            Allowed::One(c) => c..c + 1,
            Allowed::AllBut => 0..n,
        }
    }
}
