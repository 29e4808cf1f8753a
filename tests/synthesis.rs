//! Trajectory synthesis on real clips: units, mirroring, continuity, determinism, fidelity, edits.

mod common;

use common::library;

use glam::DVec2;
use leafsong::example::{DetailKind, Sketch, builtin};
use leafsong::prelude::*;
use leafsong::synth::eval::{TrendGoals, trend_set};
use leafsong::synth::library::Candidate;
use leafsong::trajectory::curve;
use leafsong::trajectory::units::mirror;
use proptest::prelude::*;

fn track(lib: &UnitLibrary, trend: &TrendCurve) -> TrendTrack {
    TrendTrack::new(&trend.to_path().unwrap(), lib)
}

/// Largest origin step between consecutive frames inside the example's units (their whole span).
fn largest_example_step(lib: &UnitLibrary) -> f64 {
    let o = &lib.trajectory.origins;
    lib.trajectory
        .units
        .iter()
        .flat_map(|u| {
            let span = u.span(o.len());
            (span.start..span.end - 1).map(move |f| o[f].distance(o[f + 1]))
        })
        .fold(0.0, f64::max)
}

fn kind_strategy() -> impl Strategy<Value = DetailKind> {
    prop::sample::select(DetailKind::ALL.to_vec())
}

/// A downward trend: 2-4 points, each lower than the last.
fn trend_strategy() -> impl Strategy<Value = TrendCurve> {
    prop::collection::vec((-4.0f64..4.0, 3.0f64..9.0), 1..4).prop_map(|steps| {
        let mut p = DVec2::ZERO;
        let mut pts = vec![p];
        for (dx, dy) in steps {
            p += DVec2::new(dx, -dy);
            pts.push(p);
        }
        TrendCurve::polyline(pts)
    })
}

fn mode_strategy() -> impl Strategy<Value = MatchMode> {
    prop::sample::select(vec![MatchMode::Paper, MatchMode::Global])
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    #[test]
    fn mirroring_twice_is_the_identity(x in -1e6f64..1e6, y in -1e6f64..1e6) {
        let p = DVec2::new(x, y);
        prop_assert_eq!(mirror(mirror(p, true), true), p);
        prop_assert_eq!(mirror(p, false), p);
        prop_assert_eq!(mirror(p, true).y, p.y);
    }

    #[test]
    fn units_cover_the_examples_frames_exactly(
        kind in kind_strategy(), period in 0.6f64..3.0, amplitude in 0.2f64..2.0, seconds in 3.0f64..15.0, seed in 0u64..1000,
    ) {
        let sketch = Sketch { period, amplitude, seconds, seed, ..Sketch::of_kind(kind) };
        let clip = sketch.build().clip;
        let traj = ExampleTrajectory::analyze(&clip, TrendOperator::default());
        let mut next = 0;
        for u in &traj.units {
            prop_assert_eq!(u.frames.start, next);
            prop_assert!(u.frames.end > u.frames.start);
            prop_assert!(u.accent >= u.frames.start && u.accent <= u.frames.end);
            next = u.frames.end;
        }
        prop_assert_eq!(next, clip.frame_count());
    }

    #[test]
    fn output_is_continuous(name in prop::sample::select(vec!["flutter_sketch", "spiral_sketch", "chaotic_sketch", "tumble_sketch"]),
                            trend in trend_strategy(), seed in 0u64..1000, mode in mode_strategy()) {
        let lib = library(name);
        let options = SynthOptions { mode, seed, ..SynthOptions::default() };
        let plan = lib.plan(&track(&lib, &trend), &options, &Edits::default()).unwrap();
        // Along the trend a step can be longer than the example's own largest: the speed along D is scaled (by at
        // most 4/3) so the leaf ends on D's end, the detail is joined across each seam (eased in over the next
        // unit) and it turns with D through a corner. A jump would be many steps long.
        let bound = 2.0 * largest_example_step(&lib) + 1e-12;
        for fps in [lib.trajectory.fps, 2.0 * lib.trajectory.fps] {
            let path = plan.sample(&lib, fps);
            let scale = lib.trajectory.fps / fps;
            for w in path.windows(2) {
                prop_assert!(w[0].distance(w[1]) <= bound * scale, "step {} > {}", w[0].distance(w[1]), bound * scale);
            }
        }
        // Each junction: the unit ends exactly where the next begins.
        for i in 1..plan.unit_count() {
            let prev = plan.unit(&lib, i - 1);
            let end = plan.unit_origin_at(&lib, i - 1, (prev.example_start + prev.example_frames) as f64);
            prop_assert!(end.distance(plan.unit_start(&lib, i)) < 1e-9);
        }
    }

    #[test]
    fn same_seed_same_output(trend in trend_strategy(), seed in 0u64..1000, mode in mode_strategy()) {
        let lib = library("chaotic_sketch");
        let options = SynthOptions { mode, seed, ..SynthOptions::default() };
        let a = lib.plan(&track(&lib, &trend), &options, &Edits::default()).unwrap();
        let b = lib.plan(&track(&lib, &trend), &options, &Edits::default()).unwrap();
        prop_assert_eq!(&a, &b);
        let (pa, pb) = (a.sample(&lib, 30.0), b.sample(&lib, 30.0));
        prop_assert!(pa.iter().zip(&pb).all(|(p, q)| p.x.to_bits() == q.x.to_bits() && p.y.to_bits() == q.y.to_bits()));
    }
}

#[test]
fn poses_at_the_same_times_whatever_the_frame_rate() {
    let lib = library("flutter_sketch");
    let plan = lib
        .plan(
            &track(&lib, &curve::builtin("curved").unwrap()),
            &SynthOptions::default(),
            &Edits::default(),
        )
        .unwrap();
    let at24 = plan.sample(&lib, 24.0);
    let at30 = plan.sample(&lib, 30.0);
    // t = k/6 s is frame 4k at 24 fps and frame 5k at 30 fps.
    for k in 0..at24.len() / 4 {
        if 5 * k < at30.len() {
            assert_eq!(at24[4 * k], at30[5 * k], "t = {k}/6 s");
        }
    }
}

#[test]
fn many_leaves_plan_the_same_as_one_at_a_time() {
    let lib = library("flutter_sketch");
    let tracks: Vec<TrendTrack> = curve::BUILTIN_NAMES
        .iter()
        .map(|n| track(&lib, &curve::builtin(n).unwrap()))
        .collect();
    let options = SynthOptions {
        seed: 40,
        ..SynthOptions::default()
    };
    let many = lib.plan_many(&tracks, &options).unwrap();
    for (i, t) in tracks.iter().enumerate() {
        let one = lib
            .plan(
                t,
                &SynthOptions {
                    seed: 40 + i as u64,
                    ..options.clone()
                },
                &Edits::default(),
            )
            .unwrap();
        assert_eq!(many[i], one);
    }
}

#[test]
fn units_are_cut_at_turning_points_and_half_turns() {
    let lib = library("flutter_sketch");
    let traj = &lib.trajectory;
    let complete: Vec<_> = traj.units.iter().filter(|u| u.complete).collect();
    // 14 s of a 1.8 s swing cycle: two swings per cycle.
    assert!((13..=16).contains(&complete.len()), "{}", complete.len());
    for u in &complete {
        // The accent is a lateral extreme of the detail: farther out than its neighbours a few frames away.
        let x = |f: usize| traj.detail(f).x;
        let a = u.accent;
        let side = x(a).signum();
        assert!(
            side * x(a) >= side * x(a - 3) && side * x(a) >= side * x(a + 3),
            "accent {a}"
        );
        // And each unit swings across: its detail changes side.
        assert!(x(u.frames.start).signum() != x(u.frames.end).signum());
    }
    // A tumble is cut where its path turns across its trend: the turns alternate sides, two a half-turn.
    let tumble = library("tumble_sketch");
    let traj = &tumble.trajectory;
    let across = |f: usize| {
        let d = &traj.trend;
        let t = (d[(f + 1).min(d.len() - 1)] - d[f.saturating_sub(1)]).normalize();
        traj.detail(f).dot(t.perp())
    };
    let complete: Vec<_> = traj.units.iter().filter(|u| u.complete).collect();
    assert!(complete.len() >= 10, "{}", complete.len());
    for u in &complete {
        let a = u.accent;
        let side = across(a).signum();
        assert!(
            side * across(a) >= side * across(a - 2) && side * across(a) >= side * across(a + 2),
            "accent {a}"
        );
        assert!(
            across(u.frames.start).signum() != across(u.frames.end).signum(),
            "{:?}",
            u.frames
        );
    }
    // The sketch turns once per 1.2 s: a half-turn every 18 frames, so units of about 9.
    let mean = complete.iter().map(|u| u.frames.len()).sum::<usize>() as f64 / complete.len() as f64;
    assert!((7.0..=11.0).contains(&mean), "{mean}");
}

#[test]
fn mirrored_candidates_mirror_the_example_unit() {
    let lib = library("spiral_sketch");
    let pairs: Vec<(&Candidate, &Candidate)> = lib.candidates.chunks(2).map(|c| (&c[0], &c[1])).collect();
    assert!(!pairs.is_empty());
    for (a, b) in pairs {
        assert_eq!((a.source, a.mirrored, b.mirrored), (b.source, false, true));
        assert_eq!(b.end_offset, DVec2::new(-a.end_offset.x, a.end_offset.y));
        assert_eq!(b.start_detail.x, -a.start_detail.x);
    }
}

#[test]
fn global_mode_follows_the_trend_better_than_the_paper_mode() {
    let lib = library("flutter_sketch");
    for name in curve::BUILTIN_NAMES {
        let drawn = curve::builtin(name).unwrap().to_path().unwrap();
        let t = TrendTrack::new(&drawn, &lib);
        let measure = |mode| {
            let plan = lib
                .plan(
                    &t,
                    &SynthOptions {
                        mode,
                        ..SynthOptions::default()
                    },
                    &Edits::default(),
                )
                .unwrap();
            Metrics::measure(&lib, &plan, &drawn)
        };
        let (paper, global) = (measure(MatchMode::Paper), measure(MatchMode::Global));
        assert!(
            global.trend_mean < paper.trend_mean,
            "{name}: {} vs {}",
            global.trend_mean,
            paper.trend_mean
        );
        // Both stay close to the drawn trend, and keep the example's swing.
        for m in [&paper, &global] {
            assert!(m.trend_mean < 0.12 && m.trend_max < 0.5, "{name}: {m:?}");
            assert!(m.seam_gap_max < 1e-9);
            let ratio = m.detail.swing_amplitude / m.example_detail.swing_amplitude;
            assert!((0.9..1.1).contains(&ratio), "{name}: swing ratio {ratio}");
            let ratio = m.detail.swings_per_length / m.example_detail.swings_per_length;
            assert!((0.85..1.15).contains(&ratio), "{name}: swings per length ratio {ratio}");
        }
    }
}

#[test]
fn pins_and_exclusions_resynthesize_the_rest() {
    let lib = library("chaotic_sketch");
    let t = track(&lib, &curve::builtin("s_curve").unwrap());
    for mode in [MatchMode::Paper, MatchMode::Global] {
        let options = SynthOptions {
            mode,
            ..SynthOptions::default()
        };
        let base = lib.plan(&t, &options, &Edits::default()).unwrap();
        // Pin a unit different from the one chosen at step 4.
        let chosen = base.unit(&lib, 4);
        let pin = lib.candidates.iter().find(|c| c.source != chosen.source).unwrap();
        let mut edits = Edits::default();
        edits.pins.insert(4, (pin.source, pin.mirrored));
        let pinned = lib.plan(&t, &options, &edits).unwrap();
        assert_eq!(
            (pinned.unit(&lib, 4).source, pinned.unit(&lib, 4).mirrored),
            (pin.source, pin.mirrored)
        );
        if mode == MatchMode::Paper {
            // The greedy matcher decides step by step: every unit before the pin stays.
            let picks = |p: &leafsong::synth::Plan| -> Vec<(usize, bool)> {
                p.units(&lib).take(4).map(|u| (u.source, u.mirrored)).collect()
            };
            assert_eq!(picks(&pinned), picks(&base));
        }
        // Exclude the most used example unit: it is gone, and the plan still covers the trend.
        let mut counts = std::collections::BTreeMap::new();
        for u in base.units(&lib) {
            *counts.entry(u.source).or_insert(0) += 1;
        }
        let (&most, _) = counts.iter().max_by_key(|(_, n)| **n).unwrap();
        let mut edits = Edits::default();
        edits.excluded.insert(most);
        let ex = lib.plan(&t, &options, &edits).unwrap();
        assert!(ex.units(&lib).all(|u| u.source != most));
        assert!((ex.duration - base.duration).abs() < 0.25 * base.duration);
    }
    let mut bad = Edits::default();
    bad.pins.insert(0, (999, false));
    assert!(lib.plan(&t, &SynthOptions::default(), &bad).is_err());
}

#[test]
fn clip_round_trips_through_ron() {
    let clip = builtin("tumble_sketch").unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("tumble.ron");
    clip.save(&path).unwrap();
    let back = ExampleClip::load(&path).unwrap();
    assert_eq!(back, clip);
}

/// Every built-in example on every trend family of the evaluation set (vertical, slant, diagonal, bend, S, hook;
/// 40 leaf lengths), drawn with seeds 21 and 22, picked after the code was written: the macro-movement within 0.3 leaf
/// lengths of D on average, the leaf ending within 1 leaf length of D's end, and the swing's amplitude and turns
/// per leaf length of travel within 25% of the example's (a swingless clip within 0.1 leaf lengths).
#[test]
fn every_example_follows_every_trend_of_the_set() {
    let goals = TrendGoals::default();
    let mut failures = Vec::new();
    let mut checked = 0;
    for name in leafsong::example::builtin_names() {
        let lib = library(name);
        for seed in [21, 22] {
            for t in trend_set(lib.leaf_length(), 40.0, seed) {
                let drawn = t.curve.to_path().unwrap();
                let options = SynthOptions {
                    seed,
                    ..SynthOptions::default()
                };
                let plan = lib
                    .plan(&TrendTrack::new(&drawn, &lib), &options, &Edits::default())
                    .unwrap();
                let m = Metrics::measure(&lib, &plan, &drawn);
                checked += 1;
                let misses = goals.misses(&m);
                if !misses.is_empty() {
                    failures.push(format!("{name} on {} (seed {seed}): {}", t.name, misses.join("; ")));
                }
            }
        }
    }
    assert_eq!(checked, 15 * 6 * 2);
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Rigid placement (the paper's translated units) stays available, and does what it did: each unit carries its
/// own drift, so a tumble glides off a vertical trend that the default placement follows.
#[test]
fn rigid_placement_carries_the_example_drift_and_the_default_does_not() {
    let lib = library("tumble_steady");
    let drawn = TrendCurve::polyline(vec![DVec2::ZERO, DVec2::new(0.0, -40.0 * lib.leaf_length())])
        .to_path()
        .unwrap();
    let track = TrendTrack::new(&drawn, &lib);
    let measure = |placement| {
        let options = SynthOptions {
            placement,
            ..SynthOptions::default()
        };
        Metrics::measure(&lib, &lib.plan(&track, &options, &Edits::default()).unwrap(), &drawn)
    };
    let (trend, rigid) = (measure(Placement::Trend), measure(Placement::Rigid));
    assert!(trend.trend_mean < 0.3 && trend.end_gap < 1.0, "{trend:?}");
    assert!(rigid.trend_mean > 2.0, "rigid placement drifts: {}", rigid.trend_mean);
}
