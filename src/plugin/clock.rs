//! The music clock: scene time for the plugin's systems, from Bevy's virtual time, from an audio position, or one
//! scene frame per update.
//!
//! - [`ClockMode::Time`] (the default): scene time follows `Time<Virtual>`, so Bevy's pause and relative speed act
//!   on the leaves, and so do [`MusicClock`]'s own pause, seek and speed. It is computed from `Time<Virtual>`'s
//!   elapsed time (an exact `Duration`) since the last anchor (the start, a seek, a pause, a speed change), times
//!   the speed, plus the scene time at the anchor: never a running sum of frame deltas, so it does not drift and a
//!   30 Hz and a 144 Hz game show the same scene at the same time.
//! - An audio position, in either mode: a backend that plays the music sets
//!   [`MusicClock::set_audio_position`] each frame (the `window` feature's bevy_audio backend does; any other can,
//!   see `examples/kira_backend.rs`), and scene time is that position plus [`MusicClock::latency`]. When the
//!   backend clears it (the music ended, no device), the clock goes on from there in its mode.
//! - [`ClockMode::Step`]: exactly one scene frame per update, t = origin + frame / fps (the scene's fps): offline
//!   work and tests, bit for bit what the offline renderer shows at that frame.

use std::time::Duration;

use bevy::prelude::*;

/// The music clock's marker for `Time<Music>`: scene time, seconds.
#[derive(Debug, Default, Clone, Copy, Reflect)]
pub struct Music;

/// How [`MusicClock`] advances when no audio position is set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Reflect)]
pub enum ClockMode {
    /// Follow `Time<Virtual>` (times the clock's speed): what a game wants.
    #[default]
    Time,
    /// One scene frame per update, t = origin + frame / fps, whatever the update rate; the speed and
    /// `Time<Virtual>` are ignored.
    Step,
}

/// Why the clock refused a value.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum ClockError {
    /// A speed that is negative, or not a number.
    #[error("speed: must be a finite number >= 0, got {0}")]
    BadSpeed(f64),
    /// An audio position that is not a finite number.
    #[error("audio position: must be a finite number of seconds, got {0}")]
    BadPosition(f64),
}

/// Drives `Time<Music>` and every leaf: the scene time the plugin poses, spawns and ends leaves at. See the module
/// docs for the modes; [`LeafSongSet::Clock`](super::LeafSongSet::Clock) advances it once per update.
#[derive(Resource, Debug, Clone, Reflect)]
#[reflect(Resource)]
pub struct MusicClock {
    /// How the clock advances when no audio position is set.
    pub mode: ClockMode,
    /// Frames per second of [`ClockMode::Step`]; set from the scene when the clock starts.
    pub fps: f64,
    /// Seconds added to an audio position: the output latency of the audio device.
    pub latency: f64,
    /// While paused the clock stands still (a backend pauses its music).
    pub paused: bool,
    /// Playback speed relative to `Time<Virtual>` ([`ClockMode::Time`]).
    speed: f64,
    /// Scene time of the last seek (0 before any).
    target: f64,
    /// Scene time at the anchor: the start or last seek, moved by pauses, speed changes and audio positions.
    origin: f64,
    /// `Time<Virtual>`'s elapsed time at `origin`; none until the first update after a start or seek.
    anchor: Option<Duration>,
    /// Frames since `origin` ([`ClockMode::Step`]).
    frame: u64,
    /// The playback position an audio backend set, seconds of scene time before latency.
    audio: Option<f64>,
    /// Scene time as of the last update.
    now: f64,
    /// `Time<Virtual>`'s elapsed time at the last update.
    last_virtual: Duration,
    /// The furthest scene time reached since the last start or seek.
    reached: f64,
    /// Scene times the last update crossed: events at e with `crossing.0 < e <= crossing.1`.
    crossing: (f64, f64),
    /// Whether the next update shows the start or a seek target (rather than moving on from the last one).
    jumped: bool,
    /// Seeks so far.
    seeks: u64,
}

impl Default for MusicClock {
    fn default() -> Self {
        Self::with_mode(ClockMode::Time)
    }
}

impl MusicClock {
    /// A clock that follows `Time<Virtual>`, at time zero (the default).
    pub fn new() -> Self {
        Self::default()
    }

    /// A clock that advances one scene frame per update ([`ClockMode::Step`]), at time zero.
    pub fn stepped() -> Self {
        Self::with_mode(ClockMode::Step)
    }

    fn with_mode(mode: ClockMode) -> Self {
        Self {
            mode,
            fps: 30.0,
            latency: 0.0,
            paused: false,
            speed: 1.0,
            target: 0.0,
            origin: 0.0,
            anchor: None,
            frame: 0,
            audio: None,
            now: 0.0,
            last_virtual: Duration::ZERO,
            reached: 0.0,
            crossing: (0.0, 0.0),
            jumped: true,
            seeks: 0,
        }
    }

    /// Scene time now, seconds: as of the last update, or the target of a seek made since.
    pub fn now(&self) -> f64 {
        self.now
    }

    /// Jump to scene time `t`; the next update shows `t`. The audio position is cleared until the backend sets
    /// one again: it seeks its music when [`seek_count`](Self::seek_count) changes, to
    /// [`seek_target`](Self::seek_target).
    pub fn seek(&mut self, t: f64) {
        self.target = t;
        self.origin = t;
        self.now = t;
        self.anchor = None;
        self.frame = 0;
        self.audio = None;
        self.jumped = true;
        self.seeks += 1;
    }

    /// How many seeks there have been (an audio backend seeks its music when this changes).
    pub fn seek_count(&self) -> u64 {
        self.seeks
    }

    /// The scene time of the last seek (0 before any).
    pub fn seek_target(&self) -> f64 {
        self.target
    }

    /// Playback speed relative to `Time<Virtual>` (1 unless set).
    pub fn speed(&self) -> f64 {
        self.speed
    }

    /// Plays the scene `speed` times as fast as `Time<Virtual>` from now on ([`ClockMode::Time`]; Bevy's own
    /// `Time<Virtual>::set_relative_speed` multiplies with it). An audio position, while set, is the time instead.
    pub fn set_speed(&mut self, speed: f64) -> Result<(), ClockError> {
        if !(speed.is_finite() && speed >= 0.0) {
            return Err(ClockError::BadSpeed(speed));
        }
        if self.anchor.is_some() {
            // The old speed held up to the last update; the new one holds from there.
            self.origin = self.now;
            self.anchor = Some(self.last_virtual);
        }
        self.speed = speed;
        Ok(())
    }

    /// Frames shown since the last start or seek ([`ClockMode::Step`]).
    pub fn frame(&self) -> u64 {
        self.frame
    }

    /// Sets where the music is now, seconds of scene time (the music file's position less the scene's music
    /// offset), as read from an audio device; scene time is then this plus [`latency`](Self::latency), in either
    /// mode, until [`clear_audio_position`](Self::clear_audio_position). A backend calls it every frame, before
    /// [`LeafSongSet::Clock`](super::LeafSongSet::Clock).
    pub fn set_audio_position(&mut self, seconds: f64) -> Result<(), ClockError> {
        if !seconds.is_finite() {
            return Err(ClockError::BadPosition(seconds));
        }
        self.audio = Some(seconds);
        Ok(())
    }

    /// Stops following the audio (the music ended, or there is no device): the clock goes on in its mode from the
    /// last time the audio gave.
    pub fn clear_audio_position(&mut self) {
        self.audio = None;
    }

    /// The audio position a backend set, if any (seconds of scene time, before latency).
    pub fn audio_position(&self) -> Option<f64> {
        self.audio
    }

    /// The scene times the last update crossed, `(after, upto)`: an event at scene time e happened in it when
    /// `after < e <= upto`. A start or seek to t crosses t alone; a clock that went back crosses nothing until it
    /// passes the furthest time it had reached (so nothing is reported twice without a seek).
    pub fn crossing(&self) -> (f64, f64) {
        self.crossing
    }

    /// Whether the last update crossed scene time `t` (see [`crossing`](Self::crossing)).
    pub fn crossed(&self, t: f64) -> bool {
        self.crossing.0 < t && t <= self.crossing.1
    }

    /// One update: the new scene time, from the audio position, `Time<Virtual>`'s elapsed time `virtual_elapsed`,
    /// or one more frame of a scene at `scene_fps` (`scene_changed`: a reloaded scene, whose fps may differ).
    pub fn advance(&mut self, scene_fps: f64, scene_changed: bool, virtual_elapsed: Duration) {
        let first = self.jumped;
        if first {
            self.fps = scene_fps;
        }
        match (self.audio, self.mode) {
            (Some(p), _) => {
                self.now = on_nanoseconds(p + self.latency);
                // Without the audio the clock goes on from here.
                self.origin = self.now;
                self.anchor = Some(virtual_elapsed);
                self.frame = 0;
            }
            (None, ClockMode::Time) => {
                let anchor = *self.anchor.get_or_insert(virtual_elapsed);
                if self.paused {
                    self.origin = self.now;
                    self.anchor = Some(virtual_elapsed);
                } else {
                    // Elapsed virtual time since the anchor is an exact Duration: no sum of deltas to drift.
                    let run = virtual_elapsed.saturating_sub(anchor).as_secs_f64();
                    self.now = on_nanoseconds(self.origin + run * self.speed);
                }
            }
            (None, ClockMode::Step) => {
                if !first {
                    if scene_changed && self.fps != scene_fps {
                        // A reloaded scene with another frame rate: keep the time, count frames at the new rate.
                        self.origin = self.now;
                        self.frame = 0;
                        self.fps = scene_fps;
                    } else if !self.paused {
                        self.frame += 1;
                    }
                }
                self.now = self.origin + self.frame as f64 / self.fps;
            }
        }
        if first {
            self.crossing = (self.now.next_down(), self.now);
            self.reached = self.now;
        } else if self.now > self.reached {
            self.crossing = (self.reached, self.now);
            self.reached = self.now;
        } else {
            self.crossing = (self.now, self.now);
        }
        self.jumped = false;
        self.last_virtual = virtual_elapsed;
    }
}

/// `t` rounded to whole nanoseconds (as `Time<Music>` holds it), so the leaves are posed at exactly the time
/// `Time<Music>` reports; negative or huge times are left as they are.
fn on_nanoseconds(t: f64) -> f64 {
    if t < 0.0 {
        return t;
    }
    Duration::try_from_secs_f64(t).map_or(t, |d| d.as_secs_f64())
}

/// `t` as `Time<Music>`'s elapsed time: clamped at zero (a `Duration` has no sign), saturating.
pub(crate) fn as_duration(t: f64) -> Duration {
    Duration::try_from_secs_f64(t.max(0.0)).unwrap_or(Duration::MAX)
}

/// Advances the clock and `Time<Music>` once per update.
pub(crate) fn advance_clock(
    scene: Res<super::ActiveScene>,
    virt: Option<Res<Time<Virtual>>>,
    mut clock: ResMut<MusicClock>,
    mut time: ResMut<Time<Music>>,
) {
    let elapsed = virt.map_or(Duration::ZERO, |v| v.elapsed());
    clock.advance(scene.fps, scene.is_changed(), elapsed);
    let now = as_duration(clock.now());
    if now < time.elapsed() {
        // The clock went back (a seek): `Time` only moves forward, so it starts over at the new time.
        *time = Time::default();
    }
    time.advance_to(now);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ms(n: u64) -> Duration {
        Duration::from_millis(n)
    }

    #[test]
    fn time_mode_follows_virtual_time_with_pause_speed_and_seek() {
        let mut c = MusicClock::new();
        c.advance(30.0, true, ms(500));
        assert_eq!(c.now(), 0.0, "the first update shows the start");
        c.advance(30.0, false, ms(750));
        assert_eq!(c.now(), 0.25);
        c.paused = true;
        c.advance(30.0, false, ms(1750));
        assert_eq!(c.now(), 0.25);
        c.paused = false;
        c.advance(30.0, false, ms(2000));
        assert_eq!(c.now(), 0.5);
        c.set_speed(2.0).unwrap();
        c.advance(30.0, false, ms(2250));
        assert_eq!(c.now(), 1.0);
        c.seek(10.0);
        c.advance(30.0, false, ms(2500));
        assert_eq!(c.now(), 10.0);
        c.advance(30.0, false, ms(3000));
        assert_eq!(c.now(), 11.0);
        assert_eq!(c.set_speed(-1.0), Err(ClockError::BadSpeed(-1.0)));
        assert!(c.set_speed(f64::NAN).is_err());
    }

    #[test]
    fn an_audio_position_overrides_and_the_clock_goes_on_without_it() {
        let mut c = MusicClock::new();
        c.latency = 0.125;
        c.advance(30.0, true, ms(0));
        c.set_audio_position(2.0).unwrap();
        c.advance(30.0, false, ms(100));
        assert_eq!(c.now(), 2.125);
        c.clear_audio_position();
        c.advance(30.0, false, ms(350));
        assert_eq!(c.now(), 2.375);
        assert!(c.set_audio_position(f64::INFINITY).is_err());
        assert_eq!(c.audio_position(), None);
    }

    #[test]
    fn step_mode_counts_frames_and_crossings_report_each_time_once() {
        let mut c = MusicClock::stepped();
        c.advance(24.0, true, ms(0));
        assert!(c.crossed(0.0));
        for k in 1..=48 {
            c.advance(24.0, false, ms(999));
            assert_eq!(c.now(), k as f64 / 24.0);
            assert!(c.crossed(c.now()) && !c.crossed((k - 1) as f64 / 24.0));
        }
        assert_eq!(c.frame(), 48);
        // A clock that goes back without a seek crosses nothing until it passes where it was.
        let mut a = MusicClock::new();
        a.advance(30.0, true, ms(0));
        a.set_audio_position(1.0).unwrap();
        a.advance(30.0, false, ms(0));
        a.set_audio_position(0.9).unwrap();
        a.advance(30.0, false, ms(0));
        assert_eq!(a.crossing(), (0.9, 0.9));
        a.set_audio_position(1.1).unwrap();
        a.advance(30.0, false, ms(0));
        assert_eq!(a.crossing(), (1.0, 1.1));
        // A seek back crosses its target, then on from there.
        a.seek(0.5);
        a.advance(30.0, false, ms(0));
        assert!(a.crossed(0.5) && !a.crossed(0.4));
    }
}
