//! `Animation::pose_at`: the plan's trajectory carrying the retargeted postures.

use std::sync::Arc;

use glam::DVec2;
use leafsong::anim::Animation;
use leafsong::example::builtin;
use leafsong::posture::{FitModel, KeyChoice, PostureFit, Retarget};
use leafsong::prelude::*;
use leafsong::trajectory::curve;

fn animation(example: &str, leaf: &str, scale: f64) -> Animation {
    let clip = builtin(example).unwrap();
    let posture = PostureFit::fit(&clip, &KeyChoice::Auto { max: 6 }, FitModel::Shared).unwrap();
    let drawing = leafsong::leaf::builtin(leaf).unwrap();
    let retarget = Retarget::from_drawing(&drawing.points, &drawing.parts, &clip.rest, &clip.parts, &posture);
    let library = UnitLibrary::new(clip, TrendOperator::default()).unwrap();
    let trend = curve::builtin("curved").unwrap();
    let trend = TrendCurve {
        points: trend.points.iter().map(|p| *p / scale).collect(),
        ..trend
    };
    let plan = library
        .plan(
            &TrendTrack::new(&trend.to_path().unwrap(), &library),
            &SynthOptions::default(),
            &Edits::default(),
        )
        .unwrap();
    Animation {
        library: Arc::new(library),
        posture: Arc::new(posture),
        leaf: Arc::new(retarget),
        plan,
        scale,
        start: 0.5,
    }
}

#[test]
fn poses_follow_the_plan_and_the_example_postures() {
    let anim = animation("flutter_gentle", "birch", 1.0);
    let fps = anim.library.trajectory.fps;
    for k in (0..anim.plan.frame_count(fps)).step_by(7) {
        let t = anim.start + k as f64 / fps;
        let pose = anim.pose_at(t);
        assert_eq!(pose.origin, anim.plan.origin_at(&anim.library, t - anim.start));
        // At whole example frames the pose is eq. (7) of that frame, mirrored with its unit.
        let (i, f) = anim.plan.locate(t - anim.start);
        let f = f.round() as usize;
        let expected = anim.leaf.pose(&anim.posture.frames[f]);
        for (p, q) in pose.points.iter().zip(&expected) {
            let q = if anim.plan.units[i].mirrored {
                DVec2::new(-q.x, q.y)
            } else {
                *q
            };
            assert!((*p - pose.origin).distance(q) < 1e-9, "t {t}");
        }
    }
    // Outside its plan a leaf holds its first and last pose.
    assert_eq!(anim.pose_at(0.0).points, anim.pose_at(anim.start).points);
    assert_eq!(anim.pose_at(anim.end() + 5.0).points, anim.pose_at(anim.end()).points);
}

#[test]
fn scale_multiplies_drawing_and_swing_and_keeps_the_trend() {
    let (one, two) = (
        animation("flutter_gentle", "oak", 1.0),
        animation("flutter_gentle", "oak", 2.0),
    );
    let t = 3.0;
    let (a, b) = (one.pose_at(t), two.pose_at(t));
    let size = |p: &leafsong::anim::LeafPose| p.points.iter().map(|q| q.distance(p.origin)).fold(0.0, f64::max);
    assert!((size(&b) / size(&a) - 2.0).abs() < 0.2, "{} vs {}", size(&b), size(&a));
    // Both follow the same drawn trend: they end near its end.
    let end = curve::builtin("curved").unwrap().to_path().unwrap();
    let goal = end.at(end.length());
    for anim in [&one, &two] {
        let last = anim.pose_at(anim.end()).origin;
        assert!(last.distance(goal) < 6.0, "{last} vs {goal}");
    }
}

#[test]
fn a_tumbling_leaf_shows_its_back_half_the_time() {
    let anim = animation("tumble_steady", "ginkgo", 1.0);
    let fps = 30.0;
    let n = (anim.plan.duration * fps) as usize;
    let flipped = (0..n)
        .filter(|k| anim.pose_at(anim.start + *k as f64 / fps).flipped)
        .count();
    let share = flipped as f64 / n as f64;
    assert!((0.2..0.8).contains(&share), "flipped {share}");
    let calm = animation("none_drift", "ginkgo", 1.0);
    assert!((0..n).all(|k| !calm.pose_at(calm.start + k as f64 / fps).flipped));
}

#[test]
fn a_unit_hint_never_changes_the_pose() {
    // Whatever unit the search starts from (the runtime passes the last one), the answer is the plan's.
    let a = animation("flutter_sketch", "maple", 1.0);
    let plan = &a.plan;
    let n = plan.units.len();
    for k in 0..400 {
        let t = -1.0 + k as f64 * (plan.duration + 2.0) / 400.0;
        let truth = plan.locate(t);
        for hint in [0, 1, n / 2, n.saturating_sub(1), n, n + 5] {
            assert_eq!(plan.locate_near(t, hint), truth, "t {t}, hint {hint}");
        }
    }
    // Stepping forward, backward and jumping with one reused pose gives pose_at's bits each time.
    let mut pose = a.pose_at(0.0);
    for t in [0.5, 0.6, 7.0, 3.0, 3.01, 19.0, 0.0, plan.duration + 1.0] {
        a.pose_into(t, &mut pose);
        let fresh = a.pose_at(t);
        assert_eq!(
            (pose.origin, pose.flipped, pose.unit),
            (fresh.origin, fresh.flipped, fresh.unit)
        );
        assert_eq!(pose.points, fresh.points);
    }
}
