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
    let posture = PostureFit::fit(&clip, &KeyChoice::default(), FitModel::Shared).unwrap();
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
        stretch: None,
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
        let (i, f) = anim.plan.locate(&anim.library, t - anim.start);
        let f = f.round() as usize;
        let expected = anim.leaf.pose(&anim.posture.frames[f]);
        for (p, q) in pose.points.iter().zip(&expected) {
            let q = if anim.plan.unit(&anim.library, i).mirrored {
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
    let n = plan.unit_count();
    for k in 0..400 {
        let t = -1.0 + k as f64 * (plan.duration + 2.0) / 400.0;
        let truth = plan.locate(&a.library, t);
        for hint in [0, 1, n / 2, n.saturating_sub(1), n, n + 5] {
            assert_eq!(plan.locate_near(&a.library, t, hint), truth, "t {t}, hint {hint}");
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
            let (i, f) = anim.plan.locate(&anim.library, t - anim.start);
            let (a, b, u) = posed(f);
            if u == 0.0 {
                continue;
            }
            checked += 1;
            let mirrored = anim.plan.unit(&anim.library, i).mirrored;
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

/// The growth bound of issue 13 on one built scene: every leaf, at every frame of its plan at the scene's frame
/// rate and at times between frames, posed no larger than its drawing's extent times its scale times
/// max(1.2, 1.05 x its example's own growth). Returns the number of poses checked.
fn assert_scene_within_growth_bound(what: &str, leaves: &leafsong::scene::SceneLeaves, fps: f64) -> usize {
    use leafsong::posture::plausible::{extent, growth_bound};
    let mut checked = 0;
    for leaf in &leaves.leaves {
        let anim = &leaf.animation;
        let bound = growth_bound(anim.posture.own_growth, anim.stretch.map(|s| s.amount));
        let drawn = extent(&leaf.drawing.points) * anim.scale;
        let n = (anim.plan.duration * fps).ceil() as usize;
        // Whole output frames, and times a third of a frame later (between example frames at any rate).
        for k in 0..=n {
            for offset in [0.0, 1.0 / 3.0] {
                let t = anim.start + (k as f64 + offset) / fps;
                let got = extent(&anim.pose_at(t).points);
                assert!(
                    got <= bound * drawn * (1.0 + 1e-9),
                    "{what}: group {} leaf {} at {t:.3} s: {:.3} x its drawing (bound {bound:.3})",
                    leaf.group,
                    leaf.index,
                    got / drawn
                );
                checked += 1;
            }
        }
    }
    checked
}

/// Every example with every built-in leaf, plain and synced to the bundled song with the swing gain at its upper
/// bound (0.9), in one scene each: no posed leaf exceeds the growth bound.
#[test]
fn every_example_and_leaf_poses_within_the_growth_bound_with_and_without_music() {
    use leafsong::scene::{Scene, SceneLeaves};
    let leaves = ["maple", "oak", "ginkgo", "birch", "willow", "elm"];
    for music in [false, true] {
        let mut groups = String::new();
        for (e, example) in leafsong::example::builtin_names().enumerate() {
            for (l, leaf) in leaves.iter().enumerate() {
                let x = (e * leaves.len() + l) as f64 * 0.5 - 20.0;
                let spawn = if music { "Beats(every: 8, first: 1)" } else { "AtStart" };
                groups += &format!(
                    "(example: \"{example}\", leaf: \"{leaf}\", spawn: {spawn}, count: 1, scale: (1.0, 1.3),
                      trend: (kind: Polyline, points: [({x}, 6.0), ({x2}, -10.0)])),\n",
                    x2 = x + 3.0
                );
            }
        }
        let music_field = if music {
            r#"music: Some((path: "assets/music/falling_light.ogg", tempo: Some((112.0, 0.0)),
                settings: (intensity: (swing: 0.9, gust: 0.6)))),"#
        } else {
            ""
        };
        let text = format!("(duration: 8.0, seed: 5, {music_field} groups: [{groups}])");
        let scene = Scene::parse(&text, std::path::Path::new("growth.ron")).unwrap();
        let built = SceneLeaves::build(&scene, std::path::Path::new(env!("CARGO_MANIFEST_DIR"))).unwrap();
        assert!(built.leaves.len() >= 90, "{} leaves", built.leaves.len());
        let checked = assert_scene_within_growth_bound(if music { "music" } else { "plain" }, &built, 30.0);
        assert!(checked > 10_000, "{checked} poses");
    }
}

/// Every frame of the default video (`scenes/music_dance.ron`, what `cargo run --release` renders) is within the
/// growth bound: its ginkgo leaves once stretched to 5.4 times their drawing.
#[test]
fn every_frame_of_the_default_video_is_within_the_growth_bound() {
    use leafsong::scene::{Scene, SceneLeaves};
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let scene = Scene::load(&dir.join("music_dance.ron")).unwrap();
    let built = SceneLeaves::build(&scene, &dir).unwrap();
    let checked = assert_scene_within_growth_bound("music_dance", &built, scene.fps);
    assert!(checked > 10_000, "{checked} poses");
}

/// `stretch` (issue 13): squash-and-stretch along the motion, explicit and bounded. A leaf keeps its origin and its
/// area, grows by at most the factor asked for, and visibly stretches where it moves fast; 1 to 2 is accepted, and
/// a scene asking for more is refused at the field.
#[test]
fn stretch_is_bounded_squash_and_stretch_along_the_motion() {
    use leafsong::anim::Stretch;
    use leafsong::posture::fit::signed_area;
    use leafsong::posture::plausible::extent;
    let plain = animation("flutter_swoop", "maple", 1.0);
    let parts = leafsong::leaf::builtin("maple").unwrap().parts;
    let mut stretched = plain.clone();
    stretched.stretch = Stretch::for_library(Some(1.3), &plain.library);
    assert!(stretched.stretch.is_some());
    let fps = 30.0;
    let mut largest = 0.0f64;
    for k in 0..(plain.plan.duration * fps) as usize {
        let t = plain.start + k as f64 / fps;
        let (a, b) = (plain.pose_at(t), stretched.pose_at(t));
        assert_eq!(a.origin, b.origin);
        let (area_a, area_b) = (signed_area(&a.points, &parts), signed_area(&b.points, &parts));
        assert!(
            (area_a - area_b).abs() <= 1e-9 * area_a.abs().max(1.0),
            "t {t}: area {area_a} vs {area_b}"
        );
        let ratio = extent(&b.points) / extent(&a.points);
        assert!((1.0 / 1.3 - 1e-9..=1.3 + 1e-9).contains(&ratio), "t {t}: {ratio}");
        largest = largest.max(ratio);
    }
    assert!(largest > 1.1, "largest stretch {largest}");
    assert!(Stretch::for_library(None, &plain.library).is_none());
    let text = r#"(groups: [(example: "flutter_swoop", stretch: Some(2.5))])"#;
    let scene = leafsong::scene::Scene::parse(text, std::path::Path::new("s.ron")).unwrap();
    let problems = scene.problems(std::path::Path::new("."));
    assert!(
        problems.iter().any(|p| p.to_string().contains("groups[0].stretch")),
        "{problems:?}"
    );
}
