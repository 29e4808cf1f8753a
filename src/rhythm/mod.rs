//! The music's time, as the motion needs it: where the beats, downbeats, markers and loudness are, and what a
//! plan holds to move in time with them. Below the synthesis (a plan holds a [`TimeWarp`] and a [`LeafIntensity`],
//! and the matcher prices accents with a [`RhythmTrack`]), above the audio analysis it reads.
//!
//! - [`grid`]: beats, downbeats, markers and dynamics of the music ([`Rhythm`]), from the analyser or overrides.
//! - [`track`]: the rhythm term the matcher adds to eq. (1), so chosen units land their accents on beats.
//! - [`warp`]: the smooth time warp that puts each landed accent exactly on its beat, rate within bounds.
//! - [`intensity`]: swing gain from loudness, gusts from strong onsets.
//!
//! `sync` joins them with the synthesis ([`crate::sync::MusicSync`]).

pub mod grid;
pub mod intensity;
pub mod track;
pub mod warp;

pub use grid::{GridError, GridPoint, Level, Marker, Overrides, Rhythm, RhythmError};
pub use intensity::{Dynamics, IntensityOptions, LeafIntensity};
pub use track::{RhythmOptions, RhythmTrack};
pub use warp::TimeWarp;
