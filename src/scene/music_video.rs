//! A music video's scene made from a song's analysis (issue 17): the scene lasts the song; leaf density follows
//! its loudness; its sections change the mix (which example, leaf and trend spawn); a group spawns on the
//! downbeats of the livelier sections; gusts blow on the strongest hits. Every spawn is written out as `Times`, so
//! the scene is plain RON a user can edit and render again, giving the same frames.
//!
//! `docs/music-video.md` shows the styles.

use glam::DVec2;

use super::{AtEnd, Canvas, Group, Rgb, Scene, SceneMusic, Spawn};
use crate::audio::MusicAnalysis;
use crate::audio::sections::{Section, SectionLabel};
use crate::sync::SyncOptions;
use crate::trajectory::{CurveKind, TrendCurve};

/// The look and motion of a music video.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Style {
    /// Few leaves floating and drifting straight down, small swings, hardly any gusts.
    Calm,
    /// Swooping and spiralling leaves on S-curves, swings and flips on the beat, gusts on the hits (the default).
    #[default]
    Dance,
    /// Many leaves tumbling and whirling along a slanted wind, big swings, strong gusts.
    Storm,
}

/// What a style sets. Examples and leaves come in three layers: the quiet sections' leaves, the loud sections'
/// leaves, and the downbeat leaves.
struct Look {
    background: Rgb,
    examples: [&'static str; 3],
    leaves: [&'static str; 3],
    /// Leaves per second at full loudness (quiet and loud layers together).
    rate: f64,
    /// Least share of [`Look::rate`] in a silence, so the frame is never empty for long.
    floor: f64,
    /// Sideways travel over one fall, in view heights.
    slant: f64,
    kind: CurveKind,
    scale: (f64, f64),
    jitter: f64,
    swing: f64,
    gust: f64,
    gust_quantile: f64,
    at_end: AtEnd,
}

impl Style {
    /// Every style, for docs and tests.
    pub const ALL: [Style; 3] = [Style::Calm, Style::Dance, Style::Storm];

    /// Its name, as `--style` takes it.
    pub fn name(self) -> &'static str {
        match self {
            Style::Calm => "calm",
            Style::Dance => "dance",
            Style::Storm => "storm",
        }
    }

    fn look(self) -> Look {
        match self {
            Style::Calm => Look {
                background: (22, 34, 44),
                examples: ["none_float", "flutter_gentle", "spiral_slow"],
                leaves: ["ginkgo", "willow", "birch"],
                rate: 1.2,
                floor: 0.1,
                slant: 0.08,
                kind: CurveKind::Polyline,
                scale: (1.0, 1.4),
                jitter: 0.3,
                swing: 0.1,
                gust: 0.2,
                gust_quantile: 0.99,
                at_end: AtEnd::LandAndFade(2.0),
            },
            Style::Dance => Look {
                background: (34, 24, 44),
                examples: ["spiral_slow", "flutter_swoop", "tumble_steady"],
                leaves: ["ginkgo", "maple", "birch"],
                rate: 2.5,
                floor: 0.05,
                slant: 0.15,
                kind: CurveKind::Bezier,
                scale: (1.1, 1.6),
                jitter: 1.0,
                swing: 0.2,
                gust: 0.6,
                gust_quantile: 0.98,
                at_end: AtEnd::LandAndFade(1.5),
            },
            Style::Storm => Look {
                background: (18, 20, 26),
                examples: ["tumble_cartoon", "chaotic_wild", "chaotic_gusty"],
                leaves: ["oak", "maple", "elm"],
                rate: 5.0,
                floor: 0.1,
                slant: 0.6,
                kind: CurveKind::Polyline,
                scale: (0.9, 1.4),
                jitter: 2.0,
                swing: 0.3,
                gust: 1.5,
                gust_quantile: 0.95,
                at_end: AtEnd::Despawn,
            },
        }
    }
}

/// How a music video's scene is made.
#[derive(Debug, Clone, PartialEq)]
pub struct MusicVideo {
    /// The style.
    pub style: Style,
    /// Leaf species (built-in names or drawing files) for the three layers in turn; empty: the style's.
    pub leaves: Vec<String>,
    /// Picture size, pixels.
    pub size: (u32, u32),
    /// Frames per second.
    pub fps: f64,
    /// The scene's seed.
    pub seed: u64,
}

impl Default for MusicVideo {
    fn default() -> Self {
        Self {
            style: Style::Dance,
            leaves: Vec::new(),
            size: (1280, 720),
            fps: 30.0,
            seed: 0,
        }
    }
}

/// Scene units from the bottom to the top of the picture (a library leaf is one unit long at scale 1).
const VIEW_HEIGHT: f64 = 18.0;
/// Seconds between loudness samples of the density.
const DENSITY_STEP: f64 = 0.1;
/// Loudness range mapped to density 0..1, dB below the song's loudest second.
const DENSITY_RANGE_DB: f64 = 30.0;

/// The music-video scene of the song at `music_path` (written into the scene as given) with analysis `a` and
/// sections `sections` (from [`crate::audio::sections::find`]).
pub fn scene(music_path: &str, a: &MusicAnalysis, sections: &[Section], o: &MusicVideo) -> Scene {
    let look = o.style.look();
    let leaves: Vec<String> = if o.leaves.is_empty() {
        look.leaves.iter().map(|s| s.to_string()).collect()
    } else {
        o.leaves.clone()
    };
    let leaf = |k: usize| leaves[k % leaves.len()].clone();
    let aspect = o.size.0 as f64 / o.size.1.max(1) as f64;
    let center = (0.0, -6.0);
    let width = VIEW_HEIGHT * aspect;
    let top = center.1 + 0.5 * VIEW_HEIGHT + 1.5;
    let bottom = center.1 - 0.5 * VIEW_HEIGHT + 0.8;
    let duration = a.duration;
    let level = loudness_level(a);
    let quiet = |s: &Section| s.label != SectionLabel::Chorus;
    // The quiet and loud layers share the loudness-following stream of spawns, by section; the downbeat layer takes
    // the downbeats of choruses (every one) and verses (every second one).
    let stream = density_times(&level, duration, look.rate, look.floor);
    let in_section = |t: f64, want: &dyn Fn(&Section) -> bool| crate::audio::sections::at(sections, t).is_none_or(want);
    let soft_times: Vec<f64> = stream.iter().copied().filter(|t| in_section(*t, &quiet)).collect();
    let loud_times: Vec<f64> = stream.iter().copied().filter(|t| !in_section(*t, &quiet)).collect();
    let mut verse_downbeat = 0usize;
    let downbeat_times: Vec<f64> = a
        .downbeats
        .iter()
        .copied()
        .filter(|t| *t < duration)
        .filter(|t| match crate::audio::sections::at(sections, *t).map(|s| s.label) {
            Some(SectionLabel::Chorus) => true,
            Some(SectionLabel::Verse) => {
                verse_downbeat += 1;
                verse_downbeat % 2 == 1
            }
            _ => false,
        })
        .collect();
    let trend = |layer: usize| {
        // Each layer crosses the frame its own way: a slant that flips between layers, S-curves for Bezier styles.
        let dir = if layer.is_multiple_of(2) { 1.0 } else { -1.0 };
        let dx = dir * look.slant * VIEW_HEIGHT;
        let start = DVec2::new(-0.5 * dx, top);
        let end = DVec2::new(0.5 * dx, bottom);
        let points = match look.kind {
            CurveKind::Bezier => {
                let h = top - bottom;
                let wave = 0.12 * VIEW_HEIGHT * dir;
                vec![
                    start,
                    DVec2::new(start.x + wave, top - h / 3.0),
                    DVec2::new(end.x - wave, top - 2.0 * h / 3.0),
                    end,
                ]
            }
            CurveKind::Polyline => vec![start, end],
        };
        TrendCurve {
            kind: look.kind,
            points,
        }
    };
    let group = |layer: usize, times: Vec<f64>| Group {
        example: look.examples[layer].into(),
        leaf: leaf(layer),
        trend: trend(layer),
        spread: (0.5 * width + 0.5 * look.slant * VIEW_HEIGHT, 1.0),
        jitter: look.jitter,
        palette: palette(&leaf(layer)),
        scale: look.scale,
        spawn: Spawn::Times(times),
        count: 1,
        seed: layer as u64,
        at_end: look.at_end.clone(),
        ..Group::default()
    };
    let groups: Vec<Group> = [soft_times, loud_times, downbeat_times]
        .into_iter()
        .enumerate()
        .filter(|(_, t)| !t.is_empty())
        .map(|(k, t)| group(k, t))
        .collect();
    let mut settings = SyncOptions::default();
    settings.intensity.swing = look.swing;
    settings.intensity.gust = look.gust;
    settings.intensity.gust_quantile = look.gust_quantile;
    settings.intensity.gust_gap = 4.0;
    Scene {
        version: super::VERSION,
        canvas: Canvas {
            size: o.size,
            background: look.background,
            center,
            view_height: VIEW_HEIGHT,
        },
        fps: o.fps,
        duration,
        seed: o.seed,
        music: Some(SceneMusic {
            path: music_path.into(),
            offset: 0.0,
            sync: true,
            settings,
            beats: None,
            tempo: None,
            bar: None,
            markers: None,
        }),
        // A silent song still gets a leaf, so the scene is valid.
        groups: if groups.is_empty() {
            vec![group(0, vec![0.0])]
        } else {
            groups
        },
    }
}

/// `scene` with its music replaced by the song at `music_path`, `duration` seconds long: the groups are kept (those
/// spawned on beats follow the new song's), the old song's beat, tempo, bar and marker overrides dropped (they
/// belonged to it), and the scene lasts the new song.
pub fn with_music(mut scene: Scene, music_path: &str, duration: f64) -> Scene {
    let (sync, settings) = scene
        .music
        .take()
        .map_or((true, SyncOptions::default()), |m| (m.sync, m.settings));
    scene.music = Some(SceneMusic {
        path: music_path.into(),
        offset: 0.0,
        sync,
        settings,
        beats: None,
        tempo: None,
        bar: None,
        markers: None,
    });
    scene.duration = duration;
    scene
}

/// Loudness as density 0..1 every [`DENSITY_STEP`] seconds: dB of the mean RMS, over the [`DENSITY_RANGE_DB`]
/// below the song's loudest step.
fn loudness_level(a: &MusicAnalysis) -> Vec<f64> {
    let w = &a.waveform;
    if !(w.rate.is_finite() && w.rate > 0.0) || w.rms.is_empty() {
        return Vec::new();
    }
    let per = ((DENSITY_STEP * w.rate).round() as usize).max(1);
    let db: Vec<f64> = w
        .rms
        .chunks(per)
        .map(|c| {
            let r = (c.iter().map(|x| (*x as f64).powi(2)).sum::<f64>() / c.len() as f64).sqrt();
            if r > 1e-6 { 20.0 * r.log10() } else { -120.0 }
        })
        .collect();
    let top = db.iter().copied().fold(-120.0, f64::max);
    db.iter()
        .map(|d| ((d - (top - DENSITY_RANGE_DB)) / DENSITY_RANGE_DB).clamp(0.0, 1.0))
        .collect()
}

/// Spawn times whose rate follows the loudness: rate(t) = `rate` (`floor` + (1 - `floor`) level(t)); a leaf
/// each time its integral passes a whole number (deterministic: no randomness, so the density is exact).
fn density_times(level: &[f64], duration: f64, rate: f64, floor: f64) -> Vec<f64> {
    let mut out = Vec::new();
    // Half a leaf before the first, so the first appears soon after the music starts.
    let mut acc = 0.5;
    for (k, l) in level.iter().enumerate() {
        let t = k as f64 * DENSITY_STEP;
        if t >= duration {
            break;
        }
        let r = rate * (floor + (1.0 - floor) * l);
        let before = acc;
        acc += r * DENSITY_STEP;
        let mut next = before.floor() + 1.0;
        while next <= acc {
            // Where within the step the integral passes `next`.
            let at = t + DENSITY_STEP * (next - before) / (acc - before);
            if at < duration {
                out.push(at);
            }
            next += 1.0;
        }
    }
    out
}

/// Autumn colours of a species (a drawing file gets the maple's).
fn palette(leaf: &str) -> Vec<Rgb> {
    match leaf {
        "ginkgo" => vec![(238, 196, 64), (226, 176, 52), (244, 212, 96)],
        "birch" => vec![(226, 178, 48), (236, 200, 90), (210, 170, 60)],
        "willow" => vec![(196, 186, 84), (170, 160, 70), (214, 200, 110)],
        "oak" => vec![(150, 84, 40), (128, 70, 36), (176, 110, 52)],
        "elm" => vec![(206, 150, 50), (186, 120, 44), (222, 172, 72)],
        _ => vec![(214, 64, 30), (196, 44, 36), (232, 104, 40), (180, 40, 50)],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::audio::analysis::Waveform;
    use crate::audio::sections::SectionLabel;

    /// An analysis of a song that is quiet for 10 s then loud for 10 s, a downbeat every 2 s.
    fn quiet_then_loud() -> MusicAnalysis {
        let rms: Vec<f32> = (0..1000).map(|k| if k < 500 { 0.02 } else { 0.5 }).collect();
        MusicAnalysis {
            analyser_version: 0,
            duration: 20.0,
            sample_rate: 16_000,
            channels: 1,
            hop: 0.005,
            onset_envelope: Vec::new(),
            onsets: Vec::new(),
            beats: (0..40).map(|k| k as f64 * 0.5).collect(),
            downbeats: (0..10).map(|k| k as f64 * 2.0).collect(),
            meter: None,
            tempo: Vec::new(),
            waveform: Waveform {
                rate: 50.0,
                min: Vec::new(),
                max: Vec::new(),
                rms,
            },
            bands: Default::default(),
        }
    }

    fn sections() -> Vec<Section> {
        vec![
            Section {
                start_s: 0.0,
                end_s: 10.0,
                label: SectionLabel::Intro,
                energy: 0.04,
            },
            Section {
                start_s: 10.0,
                end_s: 20.0,
                label: SectionLabel::Chorus,
                energy: 1.0,
            },
        ]
    }

    #[test]
    fn density_follows_loudness_and_sections_change_the_mix() {
        let a = quiet_then_loud();
        for style in Style::ALL {
            let s = scene(
                "/song.ogg",
                &a,
                &sections(),
                &MusicVideo {
                    style,
                    ..Default::default()
                },
            );
            assert_eq!(s.duration, 20.0);
            assert!(
                s.problems(std::path::Path::new("/"))
                    .iter()
                    .all(|p| p.field == "music.path")
            );
            let times = |g: &Group| match &g.spawn {
                Spawn::Times(t) => t.clone(),
                other => panic!("{other:?}"),
            };
            // Quiet layer only in the intro, loud layer and downbeats only in the chorus.
            assert_eq!(s.groups.len(), 3, "{style:?}");
            assert!(times(&s.groups[0]).iter().all(|t| *t < 10.0));
            assert!(times(&s.groups[1]).iter().all(|t| *t >= 10.0));
            assert_eq!(times(&s.groups[2]), vec![10.0, 12.0, 14.0, 16.0, 18.0]);
            assert!(times(&s.groups[1]).len() > 3 * times(&s.groups[0]).len(), "{style:?}");
            assert_ne!(s.groups[0].example, s.groups[1].example);
        }
    }

    #[test]
    fn leaves_replace_the_styles_and_music_is_replaced_keeping_groups() {
        let a = quiet_then_loud();
        let o = MusicVideo {
            leaves: vec!["oak".into()],
            ..Default::default()
        };
        let s = scene("a.ogg", &a, &sections(), &o);
        assert!(s.groups.iter().all(|g| g.leaf == "oak"));
        let groups = s.groups.clone();
        let t = with_music(s, "b.mp3", 7.5);
        assert_eq!(t.groups, groups);
        assert_eq!(t.duration, 7.5);
        assert_eq!(t.music.map(|m| m.path), Some("b.mp3".into()));
    }

    #[test]
    fn density_times_integrate_the_rate() {
        let t = density_times(&vec![1.0; 100], 10.0, 2.0, 0.0);
        assert_eq!(t.len(), 20);
        assert!(t.windows(2).all(|w| (w[1] - w[0] - 0.5).abs() < 1e-9));
    }
}
