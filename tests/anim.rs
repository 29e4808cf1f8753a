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

/// Between two example frames the pose is the blend of the two frames' poses (eq. 3 fixes only the products
/// w_m A_m, so those interpolate): never larger than either. Interpolating weights and affines separately let a
/// key's unconstrained affine (its weight near zero) through, and a ginkgo on spiral_slow grew to 5.4 times its
/// drawing whenever music slowed or sped the playback.
#[test]
fn poses_between_example_frames_blend_the_two_frames() {
    let extent = |p: &[DVec2]| {
        p.iter()
            .flat_map(|a| p.iter().map(move |b| a.distance(*b)))
            .fold(0.0, f64::max)
    };
    for example in ["spiral_slow", "tumble_cartoon", "flutter_swoop"] {
        let anim = animation(example, "ginkgo", 1.0);
        let frames = &anim.posture.frames;
        let posed = |f: f64| {
            let k = (f.floor() as usize).min(frames.len() - 2);
            let u = f - k as f64;
            let (a, b) = (anim.leaf.pose(&frames[k]), anim.leaf.pose(&frames[k + 1]));
            (a, b, u)
        };
        // Through the animation: every output frame of a plan played at a rate other than 1 falls between example
        // frames; the pose there is the blend, point for point.
        let fps = anim.library.trajectory.fps;
        let mut checked = 0;
        for k in 0..anim.plan.frame_count(2.3 * fps) {
            let t = anim.start + k as f64 / (2.3 * fps);
            let pose = anim.pose_at(t);
            let (i, f) = anim.plan.locate(t - anim.start);
            let (a, b, u) = posed(f);
            if u == 0.0 {
                continue;
            }
            checked += 1;
            let mirrored = anim.plan.units[i].mirrored;
            for ((p, qa), qb) in pose.points.iter().zip(&a).zip(&b) {
                let q = qa.lerp(*qb, u);
                let q = if mirrored { DVec2::new(-q.x, q.y) } else { q };
                assert!((*p - pose.origin).distance(q) < 1e-9, "{example} at frame {f}");
            }
            assert!(extent(&pose.points) <= extent(&a).max(extent(&b)) * (1.0 + 1e-9));
        }
        assert!(checked > 100, "{example}: {checked}");
    }
}
