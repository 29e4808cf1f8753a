//! The wind the game blows, as a function of scene time.
//!
//! The game sets [`Wind`] whenever it likes; each update the plugin notes a change in [`WindHistory`] at that
//! update's scene time (the velocity holds from there until the next change, and a change at t replaces whatever
//! the history said after t). A leaf's wind displacement at t is the integral of that piecewise-constant velocity
//! from its spawn time to t (to its end once it has ended), computed exactly from the history: it depends on scene
//! time alone, not on how many updates there were, and a seek back to t gives the same drift as arriving at t
//! forward (as long as the game does not blow differently after the seek).

use bevy::prelude::*;
use glam::DVec2;

/// A sideways wind the game controls: scene units per second. Leaves drift with its integral over scene time (see
/// [`WindHistory`]).
#[derive(Resource, Debug, Clone, Copy, Default, PartialEq, Reflect)]
#[reflect(Resource)]
pub struct Wind(pub DVec2);

/// A change of the wind: from scene time `at` on, it blows at `velocity`.
#[derive(Debug, Clone, Copy, PartialEq, Reflect)]
pub struct WindChange {
    /// Scene time of the change, seconds.
    pub at: f64,
    /// Velocity from then on, scene units per second.
    pub velocity: DVec2,
    /// Displacement from the first change up to `at` (so a lookup is one search, not a sum).
    before: DVec2,
}

/// Every change of [`Wind`] so far, in scene time: the wind is zero before the first and piecewise constant after.
#[derive(Resource, Debug, Clone, Default, PartialEq, Reflect)]
#[reflect(Resource)]
pub struct WindHistory {
    changes: Vec<WindChange>,
}

impl WindChange {
    /// The wind's displacement from the first change up to this one.
    pub fn displacement_before(&self) -> DVec2 {
        self.before
    }
}

impl WindHistory {
    /// The changes, in time order.
    pub fn changes(&self) -> &[WindChange] {
        &self.changes
    }

    /// The velocity at scene time `t`.
    pub fn velocity_at(&self, t: f64) -> DVec2 {
        self.last_at(t).map_or(DVec2::ZERO, |c| c.velocity)
    }

    /// The wind blows at `velocity` from scene time `at` on: later changes are dropped (a change after a seek back
    /// rewrites the future), and a change to the velocity already blowing is not noted.
    pub fn set(&mut self, at: f64, velocity: DVec2) {
        if at.is_nan() {
            return;
        }
        let keep = self.changes.partition_point(|c| c.at < at);
        self.changes.truncate(keep);
        if self.changes.last().map_or(DVec2::ZERO, |c| c.velocity) == velocity {
            return;
        }
        let before = self.integral(at);
        self.changes.push(WindChange { at, velocity, before });
    }

    /// The displacement the wind gives from scene time `from` to `to` (negative when `to < from`).
    pub fn displacement(&self, from: f64, to: f64) -> DVec2 {
        if from == to {
            return DVec2::ZERO;
        }
        self.integral(to) - self.integral(from)
    }

    /// The displacement from the first change to `t`.
    fn integral(&self, t: f64) -> DVec2 {
        self.last_at(t)
            .map_or(DVec2::ZERO, |c| c.before + c.velocity * (t - c.at))
    }

    /// The last change at or before `t`.
    fn last_at(&self, t: f64) -> Option<&WindChange> {
        let i = self.changes.partition_point(|c| c.at <= t);
        i.checked_sub(1).map(|i| &self.changes[i])
    }
}

/// Notes a change of [`Wind`] at the clock's time.
pub(crate) fn record_wind(clock: Res<super::MusicClock>, wind: Res<Wind>, mut history: ResMut<WindHistory>) {
    let t = clock.now();
    if history.velocity_at(t) != wind.0 {
        history.set(t, wind.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_displacement_is_the_integral_of_the_changes() {
        let mut h = WindHistory::default();
        h.set(1.0, DVec2::new(2.0, 0.0));
        h.set(3.0, DVec2::new(-1.0, 1.0));
        assert_eq!(h.velocity_at(0.5), DVec2::ZERO);
        assert_eq!(h.velocity_at(3.0), DVec2::new(-1.0, 1.0));
        assert_eq!(h.displacement(0.0, 2.0), DVec2::new(2.0, 0.0));
        assert_eq!(h.displacement(2.0, 4.0), DVec2::new(1.0, 1.0));
        assert_eq!(h.displacement(0.0, 0.5), DVec2::ZERO);
        // The same velocity again is no change; a change at 2 rewrites what came after.
        h.set(3.5, DVec2::new(-1.0, 1.0));
        assert_eq!(h.changes().len(), 2);
        h.set(2.0, DVec2::ZERO);
        assert_eq!(h.changes().len(), 2);
        assert_eq!(h.displacement(0.0, 10.0), DVec2::new(2.0, 0.0));
    }
}
