//! The rhythm term of the unit match (the paper's future work: "improve the match function for rate curve and
//! rhythm of background music").
//!
//! The matcher extends a chain unit by unit; with a [`RhythmTrack`] each extension also decides where the new
//! unit's accent lands: on a grid point j (a beat, or a half-beat where allowed) or nowhere ("free", a penalty).
//! Landing on j fixes the mean playback rate of the stretch since the previous landed accent,
//! `r = (nominal seconds since that accent) / (t_j - t_prev)`, which must lie in the rate bounds. The cost of the
//! choice is
//!
//! `w_rate ln(r)^2 + w_smooth (ln r - ln r_prev)^2 + level(j) + w_span [span != preferred] + w_phase [odd phase]`
//!
//! so units whose own duration fits a whole number of beats at a rate near 1 win, the rate changes slowly, and each
//! leaf keeps to its own seeded subdivision and phase (leaves share the grid without moving in lockstep).

use serde::{Deserialize, Serialize};

use super::grid::{GridPoint, Level, median_step};

/// Settings of the rhythm term and the time warp.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RhythmOptions {
    /// Slowest and fastest playback rate (example seconds per output second).
    pub rate: (f64, f64),
    /// Weight of the rhythm cost against the trend match of eq. (1).
    pub weight: f64,
    /// Let accents land on half-beats where whole beats cannot fit the units (slow music, quick units).
    pub half_beats: bool,
    /// Most beats one unit may span.
    pub max_span: usize,
    /// Partial chains the beam search keeps (the rhythm multiplies the choices, so it keeps more).
    pub beam_width: usize,
}

impl Default for RhythmOptions {
    fn default() -> Self {
        Self {
            rate: (0.7, 1.4),
            weight: 0.4,
            half_beats: true,
            max_span: 4,
            beam_width: 12,
        }
    }
}

/// Cost weights of a landing choice (see the module docs). A free accent costs `MISS`; every landing costs less.
/// The rate goal is a mean of |ln r| (issue 12: mean |ln r| <= 0.15), so the rate is priced linearly in |ln r|,
/// with a quadratic part that keeps single stretches away from the bounds.
const W_ABS: f64 = 1.0;
const W_RATE: f64 = 1.0;
const W_SMOOTH: f64 = 0.3;
/// Cost of landing on a downbeat, a beat, or a half beat. A half beat is the way to fit units that no whole number
/// of beats fits near rate 1 (a 0.9 s swing at 160 BPM: 2 beats need rate 1.2, 2.5 beats 0.96), so it costs about
/// what a rate 0.1 off 1 costs; how many may be used is budgeted by [`HALF_SHARE`].
const LEVEL_COST: [f64; 3] = [0.0, 0.005, 0.08];
/// Most of a leaf's landed accents that may sit on half beats before each further one costs [`HALF_OVER`]: the
/// goal is at least 60% of the visible turns on beats, and a third leaves room for turns that miss the grid.
const HALF_SHARE: f64 = 1.0 / 3.0;
/// Cost of a half-beat landing past the budget: more than a rate 0.6 off 1 on a beat, less than a miss.
const HALF_OVER: f64 = 0.5;
const W_SPAN: f64 = 0.02;
const W_PHASE: f64 = 0.01;

/// Landing options kept per extension (the cheapest few; the beam sorts them out): a rate a little off 1 now may
/// let the next units land at 1.
const OPTIONS_KEPT: usize = 3;

/// Where a chain stands on the grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridState {
    /// Leaf time of the last landed accent (0 before the first).
    pub time: f64,
    /// Grid index of the last landed accent.
    pub last: Option<usize>,
    /// Nominal seconds played since it.
    pub pending: f64,
    /// Mean rate of the stretch that ended there (0 before the first).
    pub rate: f64,
    /// Accents landed so far.
    pub landed: u32,
    /// Of those, on half beats.
    pub halves: u32,
}

impl GridState {
    /// A chain that has not started.
    pub const START: Self = Self {
        time: 0.0,
        last: None,
        pending: 0.0,
        rate: 0.0,
        landed: 0,
        halves: 0,
    };
}

/// One way to land a unit's accent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Landing {
    /// Rhythm cost (before the weight): `rate` plus `accent`.
    pub cost: f64,
    /// The part of it that is paid per accent, whatever the unit's length: the level landed on, the span and
    /// phase preferences, a miss. The rest prices the rate, which the goal weighs by time.
    pub accent: f64,
    /// The chain's state after the unit.
    pub state: GridState,
    /// Grid index the accent lands on; `None` for a free accent.
    pub point: Option<usize>,
}

/// One leaf's rhythm: its grid, its seeded preferences, and each candidate's accent timing.
#[derive(Debug, Clone)]
pub struct RhythmTrack {
    grid: Vec<GridPoint>,
    options: RhythmOptions,
    /// Per candidate: nominal seconds from its start to its accent, and its nominal length.
    accents: Vec<(f64, f64)>,
    /// Beats per accent this leaf prefers.
    span: usize,
    /// Preferred parity of the beat index of its accents (for even spans).
    phase: usize,
}

impl RhythmTrack {
    /// Cost of an accent that does not land on the grid.
    pub const MISS: f64 = 2.0;

    /// The rhythm of one leaf on `grid` (its own time), whose library's candidate units have `accents`: per
    /// candidate, its accent's time from the unit's start and the unit's length, seconds
    /// (`synth::UnitLibrary::accents`). `seed` picks the leaf's subdivision among those that fit the units at a
    /// rate near 1, and its phase.
    pub fn new(accents: Vec<(f64, f64)>, grid: Vec<GridPoint>, options: &RhythmOptions, seed: u64) -> Self {
        let beats: Vec<f64> = grid
            .iter()
            .filter(|p| p.level != Level::HalfBeat)
            .map(|p| p.time)
            .collect();
        let period = median_step(&beats).unwrap_or(0.5);
        let mut lens: Vec<f64> = accents.iter().map(|a| a.1).collect();
        lens.sort_by(f64::total_cmp);
        let unit = lens.get(lens.len() / 2).copied().unwrap_or(period);
        // Spans whose rate at the median unit is inside the bounds, best first; the seed picks the best or, one
        // time in three, the runner-up when it is close to 1 as well.
        let (lo, hi) = options.rate;
        let mut spans: Vec<(f64, usize)> = (1..=options.max_span.max(1))
            .map(|k| ((unit / (k as f64 * period)).ln().abs(), k))
            .filter(|&(l, _)| l.exp() <= hi / lo)
            .collect();
        spans.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mix = splitmix(seed);
        let span = match spans.as_slice() {
            [] => 1,
            [only] => only.1,
            [best, next, ..] => {
                if mix.is_multiple_of(3) && next.0 < 0.2 {
                    next.1
                } else {
                    best.1
                }
            }
        };
        Self {
            grid,
            options: options.clone(),
            accents,
            span,
            phase: ((mix >> 8) % 2) as usize,
        }
    }

    /// The leaf's grid.
    pub fn grid(&self) -> &[GridPoint] {
        &self.grid
    }

    /// Settings.
    pub fn options(&self) -> &RhythmOptions {
        &self.options
    }

    /// Nominal seconds from candidate `c`'s start to its accent.
    pub fn accent_offset(&self, c: usize) -> f64 {
        self.accents[c].0
    }

    /// Whether the last accent `state` landed sits on a half beat.
    pub fn on_half_beat(&self, state: &GridState) -> bool {
        state.last.is_some_and(|j| self.grid[j].level == Level::HalfBeat)
    }

    /// The leaf's preferred beats per accent.
    pub fn preferred_span(&self) -> usize {
        self.span
    }

    /// The ways to land candidate `c`'s accent after `state`, cheapest first: up to a few grid points, and the free
    /// accent.
    pub fn landings(&self, state: &GridState, c: usize) -> Vec<Landing> {
        let mut out = Vec::with_capacity(OPTIONS_KEPT + 1);
        self.landings_into(state, c, &mut out);
        out
    }

    /// [`RhythmTrack::landings`] written into `out` (cleared first): the beam asks once per candidate and head, and
    /// reuses one list.
    pub fn landings_into(&self, state: &GridState, c: usize, out: &mut Vec<Landing>) {
        out.clear();
        let (a, len) = self.accents[c];
        let seg = state.pending + a;
        let (lo, hi) = self.options.rate;
        if seg > 0.0 {
            let earliest = state.time + seg / hi;
            let latest = state.time + seg / lo;
            let from = self.grid.partition_point(|p| p.time < earliest - 1e-9);
            let last_beat = state.last.map(|j| self.grid[j].beat);
            for (j, p) in self.grid.iter().enumerate().skip(from) {
                if p.time > latest + 1e-9 {
                    break;
                }
                if state.last.is_some_and(|l| j <= l) || p.time <= state.time {
                    continue;
                }
                let r = seg / (p.time - state.time);
                let ln = r.ln();
                let mut rate = W_ABS * ln.abs() + W_RATE * ln * ln;
                if state.rate > 0.0 {
                    rate += W_SMOOTH * (ln - state.rate.ln()).powi(2);
                }
                let mut accent = LEVEL_COST[p.level as usize];
                let half = p.level == Level::HalfBeat;
                // The budget counts this landing; the first may be a half beat (a leaf spawns at any phase).
                if half && f64::from(state.halves + 1) > HALF_SHARE * f64::from(state.landed + 3) {
                    accent += HALF_OVER;
                }
                if !half {
                    if let Some(b) = last_beat
                        && p.beat.saturating_sub(b) != self.span
                    {
                        accent += W_SPAN;
                    }
                    if self.span.is_multiple_of(2) && p.beat % 2 != self.phase {
                        accent += W_PHASE;
                    }
                }
                out.push(Landing {
                    cost: rate + accent,
                    accent,
                    state: GridState {
                        time: p.time,
                        last: Some(j),
                        pending: len - a,
                        rate: r,
                        landed: state.landed + 1,
                        halves: state.halves + half as u32,
                    },
                    point: Some(j),
                });
            }
        }
        out.sort_by(|x, y| x.cost.total_cmp(&y.cost));
        out.truncate(OPTIONS_KEPT);
        out.push(Landing {
            cost: Self::MISS,
            accent: Self::MISS,
            state: GridState {
                pending: seg + (len - a),
                ..*state
            },
            point: None,
        });
    }
}

/// SplitMix64: a well-mixed 64-bit value from a seed, for the leaf's few discrete choices.
fn splitmix(seed: u64) -> u64 {
    let mut z = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}
