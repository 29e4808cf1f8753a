//! Music-driven motion (the paper's named future work): unit choice and playback rate retimed to the music's
//! rhythm, and the motion shaped by its dynamics.
//!
//! - [`crate::rhythm`] (below the synthesis): the music's beats and dynamics ([`Rhythm`]), the rhythm term the
//!   matcher adds to eq. (1), the time warp and the swing gain a plan holds.
//! - [`detect`]: accents found again in the output motion, and how well they sit on the beats.
//!
//! [`MusicSync`] joins them: one per piece of music, shared by every leaf that hears it.

pub mod detect;
pub mod sweep;

use std::sync::Arc;

use serde::{Deserialize, Serialize};

pub use crate::rhythm::{
    Dynamics, GridError, GridPoint, IntensityOptions, LeafIntensity, Level, Marker, Overrides, Rhythm, RhythmError,
    RhythmOptions, RhythmTrack, TimeWarp,
};
pub use detect::{SyncReport, output_accents};

use crate::synth::{Edits, Plan, SynthError, SynthOptions, TrendTrack, UnitLibrary};

/// Settings of music sync.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SyncOptions {
    /// Rhythm term and rate bounds.
    pub rhythm: RhythmOptions,
    /// Swing gain and gusts.
    pub intensity: IntensityOptions,
}

/// Music sync for one piece of music: its rhythm and dynamics, shared by every leaf.
#[derive(Debug, Clone)]
pub struct MusicSync {
    /// The rhythm (beats, markers, onsets, loudness).
    pub rhythm: Arc<Rhythm>,
    /// Its dynamics.
    pub dynamics: Arc<Dynamics>,
    /// Settings.
    pub options: SyncOptions,
}

impl MusicSync {
    /// Prepares sync to `rhythm`.
    pub fn new(rhythm: Rhythm, options: SyncOptions) -> Self {
        let dynamics = Dynamics::new(&rhythm, &options.intensity);
        Self {
            rhythm: Arc::new(rhythm),
            dynamics: Arc::new(dynamics),
            options,
        }
    }

    /// The rhythm track of a leaf of `lib` that starts at music time `music_start`.
    pub fn track(&self, lib: &UnitLibrary, music_start: f64, seed: u64) -> RhythmTrack {
        let grid = self.rhythm.local_grid(music_start, self.options.rhythm.half_beats);
        RhythmTrack::new(lib.accents(), grid, &self.options.rhythm, seed)
    }

    /// Plans a leaf of `lib` along `trend` that starts at music time `music_start`, in time with the music: its
    /// accents land on the beats (see [`crate::rhythm`]) and its swing and gusts follow the dynamics (see [`crate::rhythm::intensity`]).
    pub fn plan(
        &self,
        lib: &UnitLibrary,
        trend: &TrendTrack,
        options: &SynthOptions,
        edits: &Edits,
        music_start: f64,
    ) -> Result<Plan, SynthError> {
        // A clip without accents (a swingless sway cut at fixed lengths) has nothing to land: it keeps its timing
        // and only the intensity follows the music.
        let mut plan = if lib.has_accents() {
            lib.plan_synced(trend, options, edits, &self.track(lib, music_start, options.seed))?
        } else {
            lib.plan(trend, options, edits)?
        };
        let o = &self.options.intensity;
        if o.swing > 0.0 || o.gust > 0.0 {
            plan.intensity = Some(LeafIntensity {
                dynamics: self.dynamics.clone(),
                music_start,
            });
        }
        Ok(plan)
    }
}
