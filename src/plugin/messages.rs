//! What the plugin tells game logic, as Bevy messages (read them with a `MessageReader` after
//! [`LeafSongSet::Lifecycle`](super::LeafSongSet::Lifecycle)).
//!
//! The timed ones (beats, downbeats, accents) are sent once per crossing of their scene time
//! ([`MusicClock::crossing`]): an update that crosses several (a low frame rate, a hitch) sends each, in time
//! order; a seek is a jump, not a crossing (a seek to t sends what is at t itself), and after a seek back nothing
//! is sent again until the clock crosses it again.

use bevy::prelude::*;
use glam::DVec2;

use super::{ActiveScene, MusicClock};

/// Sent when the emitter spawns a leaf.
#[derive(Message, Debug, Clone, Copy, PartialEq, Reflect)]
pub struct LeafSpawned {
    /// The leaf entity.
    pub entity: Entity,
    /// Its scene index.
    pub index: usize,
}

/// Sent when one of a leaf's swings lands: the planned accent of one unit of its plan, on the beat when the scene
/// is synced to its music ([`crate::frame::accents`]).
#[derive(Message, Debug, Clone, Copy, PartialEq, Reflect)]
pub struct LeafAccent {
    /// The leaf entity.
    pub entity: Entity,
    /// Its scene index.
    pub index: usize,
    /// Which of the leaf's accents (0 is its first).
    pub accent: usize,
    /// Scene time of the accent, seconds.
    pub time: f64,
}

/// Sent when a leaf's trend ends and it lands (it then fades).
#[derive(Message, Debug, Clone, Copy, PartialEq, Reflect)]
pub struct LeafLanded {
    /// The leaf entity.
    pub entity: Entity,
    /// Its scene index.
    pub index: usize,
    /// Where it landed.
    pub at: DVec2,
}

/// Sent when a leaf leaves the scene (despawned at its end, or after fading).
#[derive(Message, Debug, Clone, Copy, PartialEq, Reflect)]
pub struct LeafDespawned {
    /// The leaf entity.
    pub entity: Entity,
    /// Its scene index.
    pub index: usize,
}

/// Sent on every beat of the scene's music ([`crate::scene::SceneLeaves::beats`]).
#[derive(Message, Debug, Clone, Copy, PartialEq, Reflect)]
pub struct OnBeat {
    /// Index of the beat among the music's beats.
    pub index: usize,
    /// Its scene time, seconds.
    pub time: f64,
    /// Whether it starts a bar (an [`OnDownbeat`] is sent with it).
    pub downbeat: bool,
}

/// Sent on every downbeat of the scene's music, after its [`OnBeat`].
#[derive(Message, Debug, Clone, Copy, PartialEq, Reflect)]
pub struct OnDownbeat {
    /// Index of the beat among the music's beats.
    pub beat: usize,
    /// Index of the bar it starts.
    pub bar: usize,
    /// Its scene time, seconds.
    pub time: f64,
}

/// The indices of `items` (in increasing time) whose time the clock's last update crossed.
pub(crate) fn crossed_range<T>(clock: &MusicClock, items: &[T], time: impl Fn(&T) -> f64) -> std::ops::Range<usize> {
    let (after, upto) = clock.crossing();
    let first = items.partition_point(|x| time(x) <= after);
    let end = items.partition_point(|x| time(x) <= upto);
    first..end.max(first)
}

/// Sends the beats and downbeats the clock crossed in this update.
pub(crate) fn send_beats(
    scene: Res<ActiveScene>,
    clock: Res<MusicClock>,
    mut beats: MessageWriter<OnBeat>,
    mut downbeats: MessageWriter<OnDownbeat>,
) {
    let all = &scene.leaves.beats;
    for index in crossed_range(&clock, all, |b| b.time) {
        let beat = all[index];
        beats.write(OnBeat {
            index,
            time: beat.time,
            downbeat: beat.downbeat(),
        });
        if let Some(bar) = beat.bar {
            downbeats.write(OnDownbeat {
                beat: index,
                bar,
                time: beat.time,
            });
        }
    }
}
