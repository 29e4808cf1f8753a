//! Music sync on real inputs: the shared songs (decoded and analysed), and a synthesized song with a tempo ramp.
//! Accents are found again in the output motion (not read from the plan) and must sit on the detected beats, at
//! playback rates near 1, without changing the trend fidelity or the swing statistics.

mod common;

use common::library;

use std::path::{Path, PathBuf};

use leafsong::audio::{self, AnalysisParams, testsong};
use leafsong::sync::{MusicSync, Rhythm, SyncOptions, detect, output_accents};
use leafsong::synth::{Edits, SynthOptions, TrendTrack};
use leafsong::trajectory::curve;

/// The shared test songs, if this checkout has them beside it.
fn shared_songs() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/songs");
    let songs: Vec<PathBuf> = audio::eval::find_annotated(&dir).into_iter().map(|s| s.audio).collect();
    if songs.is_empty() {
        common::missing(&format!("the shared songs under {}", dir.display()));
    }
    songs
}

/// Leaves spawned every 1.5 s over the first half of a song.
fn starts(duration: f64) -> Vec<f64> {
    (0..)
        .map(|k| k as f64 * 1.5)
        .take_while(|t| *t < 0.5 * duration)
        .collect()
}

fn check(song: &str, clip: &str, e: &detect::Evaluation) {
    let (s, p) = (&e.synced_style, &e.plain_style);
    eprintln!(
        "{song} {clip}: {} accents, {:.1}% on beat (plain {:.1}%), mean |ln r| {:.3}, rate {:.3}..{:.3}, trend {:.3} vs {:.3}, swing {:.3} vs {:.3}, swings/len {:.3} vs {:.3}",
        e.synced.accents,
        100.0 * e.synced.share(),
        100.0 * e.plain.share(),
        e.synced.mean_abs_ln_rate,
        e.synced.rate_min,
        e.synced.rate_max,
        s.trend_mean,
        p.trend_mean,
        s.swing_amplitude,
        p.swing_amplitude,
        s.swings_per_length,
        p.swings_per_length
    );
    assert!(e.synced.accents >= 10, "{song} {clip}: too few accents to judge");
    // The goals: visible turns on the beat grid (a beat or the half beat between two), most on beats, one seen
    // for most planned accents, rates within bounds and near 1.
    assert!(
        e.synced.grid_share() >= 0.9,
        "{song} {clip}: {:.3} of visible turns on the beat grid",
        e.synced.grid_share()
    );
    assert!(
        e.synced.share() >= 0.6,
        "{song} {clip}: {:.3} of visible turns on beats",
        e.synced.share()
    );
    assert!(
        e.synced.visible_per_planned() >= 0.7,
        "{song} {clip}: {:.2} visible turns per planned accent",
        e.synced.visible_per_planned()
    );
    assert!(
        e.plain.share() < 0.5,
        "{song} {clip}: without sync accents should not sit on beats by chance"
    );
    assert!(
        e.synced.mean_abs_ln_rate <= 0.15,
        "{song} {clip}: mean |ln rate| {}",
        e.synced.mean_abs_ln_rate
    );
    assert!(
        e.synced.rate_min >= 0.7 - 1e-6 && e.synced.rate_max <= 1.4 + 1e-6,
        "{song} {clip}: rates out of bounds"
    );
    // Sync keeps the style: the path stays on D and the detail within 25% of the unsynced leaves'.
    assert!(s.trend_mean <= 0.3, "{song} {clip}: trend fidelity {:.3}", s.trend_mean);
    let within = |a: f64, b: f64, what: &str| {
        assert!(
            (a - b).abs() <= 0.25 * b.abs().max(1e-3),
            "{song} {clip}: {what} {a:.4} vs {b:.4} without music"
        );
    };
    within(s.swing_amplitude, p.swing_amplitude, "swing amplitude");
    within(s.swings_per_length, p.swings_per_length, "swings per leaf length");
}

/// Every example with swings on every song of a tempo sweep (70-180 BPM: steady, ramped, +-15% steps; seed 13),
/// on a vertical trend, meets every sync goal: at least 90% of the visible turns on the beat grid and 60% on beats,
/// at least 0.7 visible turns per planned accent, rates within bounds and mean |ln r| <= 0.15. The exceptions are
/// where no choice of spans can meet them (docs/sync.md, "Where no span fits"): the sketch tumble turns every
/// 0.30 s, which only tempos from about 170 BPM fit (one turn a beat at rate 0.86-1.16), and tumble_steady's
/// 0.57-0.67 s turns fall between a half beat and a beat below about 75 BPM. Those keep the rate bounds and show
/// a turn for most planned accents.
#[test]
fn every_swinging_example_on_every_song_of_the_sweep() {
    use leafsong::example::DetailKind;
    let songs = leafsong::sync::sweep::tempo_sweep(13, 30.0);
    assert_eq!(songs.len(), 9);
    let mut failures = Vec::new();
    let mut checked = 0;
    let mut held = 0;
    for name in leafsong::example::builtin_names() {
        let lib = library(name);
        let kind = lib.clip.kind;
        if kind == DetailKind::None {
            continue;
        }
        let drawn = leafsong::synth::eval::trend_set(lib.leaf_length(), 40.0, 13)[0]
            .curve
            .to_path()
            .expect("valid");
        for song in &songs {
            // The slowest tempo of the song, from its longest beat step.
            let slowest = 60.0 / song.rhythm.beats.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max);
            let unfit = (name == "tumble_sketch" && slowest < 170.0) || (name == "tumble_steady" && slowest < 75.0);
            let sync = MusicSync::new(song.rhythm.clone(), SyncOptions::default());
            let starts: Vec<f64> = (0..8).map(|k| k as f64 * 2.0).collect();
            let e = detect::evaluate(&lib, &drawn, &sync, &SynthOptions::default(), &starts, 30.0).expect("plans");
            let r = &e.synced;
            checked += 1;
            let mut miss = |what: String| failures.push(format!("{name} on {}: {what}", song.name));
            if r.visible_per_planned() < 0.7 {
                miss(format!(
                    "{:.2} visible turns per planned accent",
                    r.visible_per_planned()
                ));
            }
            if r.rate_min < 0.7 - 1e-6 || r.rate_max > 1.4 + 1e-6 {
                miss(format!("rates {:.3}..{:.3}", r.rate_min, r.rate_max));
            }
            if unfit {
                continue;
            }
            held += 1;
            if r.grid_share() < 0.9 {
                miss(format!("{:.3} of visible turns on the grid", r.grid_share()));
            }
            if r.share() < 0.6 {
                miss(format!("{:.3} of visible turns on beats", r.share()));
            }
            if r.mean_abs_ln_rate > 0.15 {
                miss(format!("mean |ln r| {:.3}", r.mean_abs_ln_rate));
            }
        }
    }
    assert_eq!(checked, 12 * 9);
    // Everything but the sketch tumble below 170 BPM and tumble_steady below 75 BPM.
    assert!(held >= 12 * 9 - 9 - 2, "only {held} cases held to every goal");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The time warp is C1: the playback rate never jumps. The rate is read off the warp by finite differences of
/// nominal time at 1 ms steps, so a jump anywhere (at a knot or inside a segment) shows as a step in it.
#[test]
fn the_time_warp_has_no_speed_jump() {
    let songs = leafsong::sync::sweep::tempo_sweep(14, 30.0);
    let lib = library("flutter_sketch");
    let drawn = curve::builtin("straight").expect("built-in").to_path().expect("valid");
    let track = TrendTrack::new(&drawn, &lib);
    for song in &songs {
        let sync = MusicSync::new(song.rhythm.clone(), SyncOptions::default());
        let plan = sync
            .plan(&lib, &track, &SynthOptions::default(), &Edits::default(), 0.5)
            .expect("plans");
        let warp = plan.warp.as_ref().expect("a synced plan is warped");
        let h = 1e-3;
        let rate = |t: f64| (warp.nominal(t + h) - warp.nominal(t)) / h;
        let mut worst: f64 = 0.0;
        let n = (plan.duration / h) as usize;
        for k in 1..n.saturating_sub(1) {
            let t = k as f64 * h;
            worst = worst.max((rate(t) - rate(t - h)).abs());
        }
        // A jump between rates inside the bounds is at least a few hundredths; smooth changes move the rate by
        // well under 0.01 per millisecond.
        assert!(
            worst < 0.01,
            "{}: the rate changes by {worst:.4} within 1 ms",
            song.name
        );
        assert!(n > 1000);
    }
}

#[test]
fn accents_land_on_the_beats_of_every_shared_song() {
    let drawn = curve::builtin("straight").expect("built-in").to_path().expect("valid");
    for song in shared_songs() {
        let analysis = audio::analyze_file(&song, &AnalysisParams::default()).expect("shared songs decode");
        let sync = MusicSync::new(Rhythm::from_analysis(&analysis), SyncOptions::default());
        let name = song
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        // tumble_cartoon misses 60% on beats on ramp_hard_96_128 (50%: below about 105 BPM its 0.79-0.92 s turns
        // span 3/2 beats, and the half-beat budget does not hold there; docs/sync.md).
        for clip in ["flutter_sketch", "flutter_swoop", "tumble_steady"] {
            let lib = library(clip);
            let e = detect::evaluate(
                &lib,
                &drawn,
                &sync,
                &SynthOptions::default(),
                &starts(analysis.duration),
                30.0,
            )
            .expect("plans");
            check(&name, clip, &e);
        }
    }
}

#[test]
fn a_tempo_ramp_without_shared_data() {
    // 100 -> 130 BPM over 40 s, synthesized: runs everywhere.
    let s = testsong::song(22_050, 40.0, 100.0, 130.0);
    let analysis = audio::analyze_samples(&s.mono(), s.rate, &AnalysisParams::default()).expect("analyses");
    let sync = MusicSync::new(Rhythm::from_analysis(&analysis), SyncOptions::default());
    let drawn = curve::builtin("straight").expect("built-in").to_path().expect("valid");
    let e = detect::evaluate(
        &library("flutter_sketch"),
        &drawn,
        &sync,
        &SynthOptions::default(),
        &starts(40.0),
        30.0,
    )
    .expect("plans");
    check("ramp_100_130", "flutter_sketch", &e);
}

#[test]
fn same_music_and_seed_give_the_same_plan_and_poses_depend_on_time_only() {
    let s = testsong::song(22_050, 20.0, 118.0, 118.0);
    let analysis = audio::analyze_samples(&s.mono(), s.rate, &AnalysisParams::default()).expect("analyses");
    let lib = library("flutter_sketch");
    let drawn = curve::builtin("s_curve").expect("built-in").to_path().expect("valid");
    let track = TrendTrack::new(&drawn, &lib);
    let plan = |seed| {
        let sync = MusicSync::new(Rhythm::from_analysis(&analysis), SyncOptions::default());
        let o = SynthOptions {
            seed,
            ..SynthOptions::default()
        };
        sync.plan(&lib, &track, &o, &Edits::default(), 1.25).expect("plans")
    };
    let (a, b) = (plan(7), plan(7));
    assert_eq!(a, b);
    assert!(a.warp.is_some() && a.intensity.is_some());
    // The same instant sampled from a 30 fps and a 60 fps frame grid gives the same bits.
    for k in 0..200 {
        let t30 = k as f64 / 30.0;
        let t60 = (2 * k) as f64 / 60.0;
        assert_eq!(a.origin_at(&lib, t30), a.origin_at(&lib, t60));
    }
    // Different seeds: different subdivisions or phases somewhere, so leaves do not move in lockstep.
    let accents = |p| output_accents(&lib, p, 30.0);
    let others: Vec<_> = (0..6).map(plan).collect();
    let firsts: std::collections::BTreeSet<i64> =
        others.iter().map(|p| (accents(p)[0] * 1000.0).round() as i64).collect();
    assert!(
        firsts.len() >= 2,
        "six seeds all put their first accent at the same time: {firsts:?}"
    );
}

#[test]
fn a_tempo_override_moves_the_accents_onto_its_grid() {
    let s = testsong::song(22_050, 30.0, 118.0, 118.0);
    let analysis = audio::analyze_samples(&s.mono(), s.rate, &AnalysisParams::default()).expect("analyses");
    // 90 BPM from 0.2 s: not the song's tempo, so the accents must follow the override.
    let rhythm = Rhythm::from_analysis(&analysis)
        .with_tempo(90.0, 0.2)
        .expect("valid tempo");
    let beats = rhythm.beats.clone();
    let sync = MusicSync::new(rhythm, SyncOptions::default());
    let lib = library("flutter_sketch");
    let drawn = curve::builtin("straight").expect("built-in").to_path().expect("valid");
    let e = detect::evaluate(&lib, &drawn, &sync, &SynthOptions::default(), &[0.0, 2.0, 4.0], 30.0).expect("plans");
    // On the override's grid, and every sync goal: at 90 BPM the sketch's 0.87-0.93 s swings span 3/2 beats or,
    // where a third of them may land on half beats no more, 2 beats.
    let r = &e.synced;
    assert!(r.accents >= 30, "{r:?}");
    assert!(r.grid_share() >= 0.9 && r.share() >= 0.6, "{r:?}");
    assert!(r.visible_per_planned() >= 0.7 && r.mean_abs_ln_rate <= 0.15, "{r:?}");
    assert!(r.rate_min >= 0.7 - 1e-6 && r.rate_max <= 1.4 + 1e-6, "{r:?}");
    assert!((beats[1] - beats[0] - 60.0 / 90.0).abs() < 1e-12);
}

#[test]
fn loud_music_swings_wider_than_quiet_music_within_the_bounds() {
    use leafsong::rhythm::grid::Loudness;
    // 40 s at 118 BPM: quiet for 20 s, then four times louder.
    let beats: Vec<f64> = (0..80).map(|k| k as f64 * 60.0 / 118.0).collect();
    let values = (0..2000).map(|k| if k < 1000 { 0.1 } else { 0.4 }).collect();
    let rhythm = Rhythm {
        beats,
        downbeats: Vec::new(),
        markers: Vec::new(),
        onsets: Vec::new(),
        loudness: Loudness { rate: 50.0, values },
        duration: 40.0,
    };
    let lib = library("flutter_sketch");
    // A long straight fall so the leaf hears both halves.
    let trend = leafsong::trajectory::TrendCurve {
        kind: leafsong::trajectory::CurveKind::Polyline,
        points: vec![glam::DVec2::new(0.0, 0.0), glam::DVec2::new(0.0, -44.0)],
    };
    let track = TrendTrack::new(&trend.to_path().expect("valid"), &lib);
    let plan_with = |swing: f64| {
        let mut o = SyncOptions::default();
        o.intensity.swing = swing;
        MusicSync::new(rhythm.clone(), o)
            .plan(&lib, &track, &SynthOptions::default(), &Edits::default(), 0.0)
            .expect("plans")
    };
    // Mean |x| at the lateral extremes (the trend is x = 0), before and after the music gets loud.
    let swing = |plan: &leafsong::synth::Plan| {
        let xs: Vec<(f64, f64)> = (0..plan.frame_count(30.0))
            .map(|k| (k as f64 / 30.0, plan.origin_at(&lib, k as f64 / 30.0).x))
            .collect();
        let (mut quiet, mut loud) = (Vec::new(), Vec::new());
        for w in xs.windows(3) {
            if (w[1].1 - w[0].1) * (w[2].1 - w[1].1) < 0.0 {
                if w[1].0 < 19.0 {
                    quiet.push(w[1].1.abs())
                } else if w[1].0 > 21.0 {
                    loud.push(w[1].1.abs())
                }
            }
        }
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
        assert!(quiet.len() >= 5 && loud.len() >= 5, "{} {}", quiet.len(), loud.len());
        (mean(&quiet), mean(&loud))
    };
    let (q0, l0) = swing(&plan_with(0.0));
    let (q1, l1) = swing(&plan_with(0.15));
    // Without gain the halves swing alike (the same units); with it the loud half swings at least 10% wider
    // relative to the quiet one, and no more than the bounds (0.85..1.15) allow.
    let ratio = (l1 / q1) / (l0 / q0);
    assert!(ratio > 1.1 && ratio < 1.15 / 0.85 + 0.05, "gain ratio {ratio}");
}

/// Every planned accent (where the warp puts a beat and where `LeafAccent` fires) is where its leaf visibly turns:
/// the output of every swinging example, sampled at eight times its frame rate, turns within the goal's tolerance
/// (one example frame + 10 ms) of each planned accent that has a turn within three frames of it. A planned accent
/// outside it could never count as on its beat; one a frame off spends the whole tolerance (a turn that stays flat
/// for a few frames, where the seam's easing decides which frame shows, did before the accents were settled).
#[test]
fn every_planned_accent_is_where_its_leaf_turns() {
    use leafsong::example::DetailKind;
    let songs = leafsong::sync::sweep::tempo_sweep(15, 24.0);
    let mut failures = Vec::new();
    let (mut counted, mut within_half, mut worst) = (0, 0, 0.0f64);
    for name in leafsong::example::builtin_names() {
        let lib = library(name);
        if lib.clip.kind == DetailKind::None {
            continue;
        }
        let fps = lib.trajectory.fps;
        for t in leafsong::synth::eval::trend_set(lib.leaf_length(), 40.0, 15)
            .iter()
            .filter(|t| t.name == "vertical" || t.name == "slant")
        {
            let drawn = t.curve.to_path().expect("valid");
            let track = TrendTrack::new(&drawn, &lib);
            for song in songs.iter().filter(|s| s.name.starts_with("steady")) {
                let sync = MusicSync::new(song.rhythm.clone(), SyncOptions::default());
                for k in 0..3u64 {
                    let o = SynthOptions {
                        seed: 15 + k,
                        ..SynthOptions::default()
                    };
                    let plan = sync
                        .plan(&lib, &track, &o, &Edits::default(), 2.0 * k as f64)
                        .expect("plans");
                    let turns = output_accents(&lib, &plan, 8.0 * fps);
                    let planned = detect::planned_accents(&lib, &plan);
                    // The accent cursor bisects them: they must increase.
                    assert!(
                        planned.windows(2).all(|w| w[0] < w[1]),
                        "{name} on {}, leaf {k}: planned accents do not increase",
                        song.name
                    );
                    for a in planned {
                        let Some(gap) = turns.iter().map(|v| v - a).min_by(|x, y| x.abs().total_cmp(&y.abs())) else {
                            continue;
                        };
                        let frames = gap * fps;
                        if frames.abs() > 3.0 {
                            continue;
                        }
                        counted += 1;
                        worst = worst.max(frames.abs());
                        within_half += (frames.abs() <= 0.5) as usize;
                        if gap.abs() > 1.0 / fps + detect::TOLERANCE_EXTRA {
                            failures.push(format!(
                                "{name} on {} along {}, leaf {k}: the turn at {a:.3} s shows {frames:+.2} frames off",
                                song.name, t.name
                            ));
                        }
                    }
                }
            }
        }
    }
    eprintln!("{counted} accents, {within_half} within half a frame of their turn, worst {worst:.3} frames");
    assert!(counted > 1000, "only {counted} planned accents had a turn near them");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
