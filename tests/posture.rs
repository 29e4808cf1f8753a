//! Posture fitting and retargeting: recovery of known parameters, constraints, retarget invariances, the QP
//! against a real solver.

use glam::{DAffine2, DMat2, DVec2};
use leafsong::example::{DetailKind, ExampleClip, Sketch, builtin, builtin_names};
use leafsong::posture::fit::{blend, centred_frame};
use leafsong::posture::qp::{simplex_qp, simplex_qp_from};
use leafsong::posture::{FitModel, KeyChoice, PostureFit, Retarget};
use nalgebra::{DMatrix, DVector};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Clarabel's answer to min 0.5 w^T H w - f^T w, sum w = 1, w >= 0.
fn clarabel_simplex(h: &DMatrix<f64>, f: &DVector<f64>) -> Vec<f64> {
    use clarabel::algebra::CscMatrix;
    use clarabel::solver::*;
    let m = f.len();
    let upper: Vec<Vec<f64>> = (0..m)
        .map(|r| (0..m).map(|c| if c >= r { h[(r, c)] } else { 0.0 }).collect())
        .collect();
    let p = CscMatrix::from(&upper);
    let q: Vec<f64> = f.iter().map(|x| -x).collect();
    let mut rows = vec![vec![1.0; m]];
    for i in 0..m {
        rows.push((0..m).map(|j| if i == j { -1.0 } else { 0.0 }).collect());
    }
    let a = CscMatrix::from(&rows);
    let mut b = vec![1.0];
    b.extend(vec![0.0; m]);
    let cones = [ZeroConeT(1), NonnegativeConeT(m)];
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-12)
        .tol_gap_rel(1e-12)
        .tol_feas(1e-12)
        .build()
        .unwrap();
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings).unwrap();
    solver.solve();
    solver.solution.x.clone()
}

fn objective(h: &DMatrix<f64>, f: &DVector<f64>, w: &[f64]) -> f64 {
    let w = DVector::from_column_slice(w);
    0.5 * (w.transpose() * h * &w)[0] - f.dot(&w)
}

#[test]
fn active_set_qp_matches_clarabel() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for trial in 0..200 {
        let m = 1 + trial % 7;
        let rows = 3 + trial % 11;
        let g = DMatrix::from_fn(rows, m, |_, _| rng.random_range(-1.0..1.0));
        let b = DVector::from_fn(rows, |_, _| rng.random_range(-1.0..1.0));
        let (h, f) = (g.transpose() * &g, g.transpose() * &b);
        let ours: Vec<f64> = simplex_qp(&h, &f).iter().copied().collect();
        assert!(ours.iter().all(|w| *w >= 0.0));
        assert!((ours.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        if m == 1 {
            continue;
        }
        let theirs = clarabel_simplex(&h, &f);
        let (o1, o2) = (objective(&h, &f, &ours), objective(&h, &f, &theirs));
        // Never worse than the interior-point optimum (which is feasible only to its tolerance).
        assert!(o1 <= o2 + 1e-8, "trial {trial}: ours {o1} vs clarabel {o2}");
        if rows >= m {
            // Strictly convex: the optimum is unique, so the points agree too.
            let d = ours.iter().zip(&theirs).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            assert!(d < 1e-5, "trial {trial}: {ours:?} vs {theirs:?}");
        }
    }
}

/// The paths the fit takes, against Clarabel: warm starts (from a random feasible point, from a vertex, from the
/// optimum itself, and from a neighbouring problem's answer, as the fit's alternation and its frame-to-frame start
/// do) and duplicate keys (two equal columns of G, so H is singular and the optimum's split between them is free).
#[test]
fn warm_started_qp_with_duplicate_keys_matches_clarabel() {
    let mut rng = ChaCha8Rng::seed_from_u64(29);
    for trial in 0..200 {
        let m = 2 + trial % 6;
        let rows = 3 + trial % 9;
        let mut g = DMatrix::from_fn(rows, m, |_, _| rng.random_range(-1.0..1.0));
        let duplicate = trial % 2 == 1;
        if duplicate {
            // Key m-1 is key 0 again.
            let c = g.column(0).clone_owned();
            g.set_column(m - 1, &c);
        }
        let b = DVector::from_fn(rows, |_, _| rng.random_range(-1.0..1.0));
        let (h, f) = (g.transpose() * &g, g.transpose() * &b);
        let theirs = clarabel_simplex(&h, &f);
        let best = objective(&h, &f, &theirs);
        let cold: Vec<f64> = simplex_qp(&h, &f).iter().copied().collect();
        let mut random: Vec<f64> = (0..m).map(|_| rng.random_range(0.0..1.0)).collect();
        let sum: f64 = random.iter().sum();
        random.iter_mut().for_each(|x| *x /= sum);
        let vertex: Vec<f64> = (0..m).map(|i| if i == trial % m { 1.0 } else { 0.0 }).collect();
        // A neighbouring problem: b moved a little.
        let b2 = &b + DVector::from_fn(rows, |_, _| rng.random_range(-0.05..0.05));
        let near: Vec<f64> = simplex_qp(&h, &(g.transpose() * &b2)).iter().copied().collect();
        for (name, start) in [
            ("random", &random),
            ("vertex", &vertex),
            ("optimum", &cold),
            ("neighbour", &near),
        ] {
            let ours: Vec<f64> = simplex_qp_from(&h, &f, Some(start)).iter().copied().collect();
            assert!(ours.iter().all(|w| *w >= 0.0), "trial {trial} {name}: {ours:?}");
            assert!((ours.iter().sum::<f64>() - 1.0).abs() < 1e-12, "trial {trial} {name}");
            let o = objective(&h, &f, &ours);
            assert!(
                o <= best + 1e-8,
                "trial {trial} {name} (duplicate {duplicate}): {o} vs clarabel {best}"
            );
            if duplicate {
                // The duplicated pair may split its weight freely; together they match.
                let (a, z) = (ours[0] + ours[m - 1], theirs[0] + theirs[m - 1]);
                assert!(
                    (a - z).abs() < 1e-4 || rows < m,
                    "trial {trial} {name}: pair {a} vs {z}"
                );
            }
        }
    }
}

/// A clip whose frames are exactly A sum w KL: the first M frames are the keys themselves (canonical), the rest
/// random simplex blends under random affines. The keys are the rest leaf with every point moved at random, so
/// they are affinely independent (the sketch clips' own extremes differ mostly by an affine and a bend, which
/// leaves the products w_m A_m underdetermined).
fn clip_from_model(m: usize, noise: f64, seed: u64) -> (ExampleClip, Vec<Vec<f64>>) {
    let base = builtin("flutter_sketch").unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let rest = leafsong::posture::canonical::canonical(&base.rest, &base.parts);
    let keys: Vec<Vec<DVec2>> = (0..m)
        .map(|_| {
            let moved: Vec<DVec2> = rest
                .iter()
                .map(|p| *p + DVec2::new(rng.random_range(-0.1..0.1), rng.random_range(-0.1..0.1)))
                .collect();
            leafsong::posture::canonical::canonical(&moved, &base.parts)
        })
        .collect();
    let mut frames: Vec<Vec<DVec2>> = keys.clone();
    let mut weights: Vec<Vec<f64>> = (0..m)
        .map(|i| (0..m).map(|j| if i == j { 1.0 } else { 0.0 }).collect())
        .collect();
    for _ in 0..60 {
        let mut w: Vec<f64> = (0..m).map(|_| rng.random_range(0.0..1.0f64).powi(2)).collect();
        let s: f64 = w.iter().sum();
        w.iter_mut().for_each(|x| *x /= s);
        let a = DAffine2 {
            matrix2: DMat2::from_angle(rng.random_range(-3.0..3.0))
                // A leaf seen from any side: turned and foreshortened, never stretched past its length (the shared
                // fit bounds the affine's stretch by the example's own growth, here 1).
                * DMat2::from_diagonal(DVec2::new(
                    rng.random_range(0.4..1.0),
                    rng.random_range(0.3..1.0) * if rng.random::<bool>() { 1.0 } else { -1.0 },
                )),
            translation: DVec2::new(rng.random_range(-50.0..50.0), rng.random_range(-50.0..50.0)),
        };
        let shape = blend(&w, &vec![a; m], &keys);
        frames.push(
            shape
                .iter()
                .map(|p| *p + DVec2::new(rng.random_range(-noise..=noise), rng.random_range(-noise..=noise)))
                .collect(),
        );
        weights.push(w);
    }
    let clip = ExampleClip {
        name: "model".into(),
        frames,
        ..base
    };
    (clip, weights)
}

#[test]
fn shared_fit_recovers_known_weights_exactly() {
    for m in [2, 3, 4] {
        let (clip, truth) = clip_from_model(m, 0.0, 5 + m as u64);
        let keys: Vec<usize> = (0..m).collect();
        let fit = PostureFit::fit(&clip, &KeyChoice::Frames(keys), FitModel::Shared).unwrap();
        for (f, (frame, w)) in fit.frames.iter().zip(&truth).enumerate() {
            let d = frame
                .weights
                .iter()
                .zip(w)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(d < 1e-6, "M={m} frame {f}: {:?} vs {w:?}", frame.weights);
            assert!(frame.residual < 1e-9, "M={m} frame {f}: residual {}", frame.residual);
        }
        // The paper's two-step fit reconstructs the same frames, with a residual of its own.
        let paper = PostureFit::fit(&clip, &KeyChoice::Frames((0..m).collect()), FitModel::Paper).unwrap();
        eprintln!(
            "M={m}: paper fit mean residual {:.3e}, max {:.3e}",
            paper.mean_residual(),
            paper.max_residual()
        );
        assert!(
            paper.mean_residual() < 0.05,
            "M={m}: paper residual {}",
            paper.mean_residual()
        );
    }
}

#[test]
fn with_noise_the_residual_tracks_the_noise() {
    let mut last = 0.0;
    for noise in [1e-4, 1e-3, 1e-2] {
        let (clip, _) = clip_from_model(3, noise, 3);
        let fit = PostureFit::fit(&clip, &KeyChoice::Frames(vec![0, 1, 2]), FitModel::Shared).unwrap();
        let r = fit.mean_residual();
        // Leaf-sized shapes (norm about 1-4 per frame of 26 points): residual of the order of the noise.
        assert!(r > 0.1 * noise && r < 10.0 * noise, "noise {noise}: residual {r}");
        assert!(r > last);
        last = r;
    }
}

#[test]
fn constraints_hold_on_every_frame_of_every_clip() {
    for kind in DetailKind::ALL {
        let clip = Sketch::of_kind(kind).build().clip;
        for model in [FitModel::Paper, FitModel::Shared] {
            let fit = PostureFit::fit(&clip, &KeyChoice::default(), model).unwrap();
            for (f, frame) in fit.frames.iter().enumerate() {
                let min = frame.weights.iter().copied().fold(f64::INFINITY, f64::min);
                let sum: f64 = frame.weights.iter().sum();
                assert!(
                    min >= 0.0 && (sum - 1.0).abs() < 1e-9,
                    "{kind:?} {model:?} frame {f}: {:?}",
                    frame.weights
                );
                assert!(frame.residual.is_finite());
            }
        }
    }
}

/// The side between two frames from the fit's derived terms is the sum over the interpolated keys (as a pose
/// interpolates them: the products w_m A_m), on every frame of every library clip and sketch, at shares across each
/// interval.
#[test]
fn the_side_between_frames_is_the_sum_over_the_interpolated_keys() {
    let mut compared = 0;
    let library = builtin_names().map(|name| (name.to_string(), builtin(name).expect("a library clip")));
    let sketches = DetailKind::ALL
        .into_iter()
        .map(|kind| (format!("{kind:?} sketch"), Sketch::of_kind(kind).build().clip));
    for (name, clip) in library.chain(sketches) {
        for model in [FitModel::Paper, FitModel::Shared] {
            let fit = PostureFit::fit(&clip, &KeyChoice::default(), model).unwrap();
            let last = fit.frames.len() - 1;
            for k in 0..last.max(1) {
                let (a, b) = (&fit.frames[k], &fit.frames[(k + 1).min(last)]);
                for u in [0.0, 1e-9, 0.125, 0.3, 0.5, 0.77, 0.999_999] {
                    let keys = (0..a.weights.len()).map(|j| {
                        let w = a.weights[j] + (b.weights[j] - a.weights[j]) * u;
                        let (p, q) = (a.affines[j].matrix2, b.affines[j].matrix2);
                        if u == 0.0 || w <= 1e-12 {
                            return (w, p);
                        }
                        let (sp, sq) = (a.weights[j] * (1.0 - u) / w, b.weights[j] * u / w);
                        (
                            w,
                            DMat2::from_cols(p.x_axis * sp + q.x_axis * sq, p.y_axis * sp + q.y_axis * sq),
                        )
                    });
                    let expected = fit.side_of(keys);
                    let got = fit
                        .side_between(k, u)
                        .expect("every frame has one weight and affine per key");
                    // The same sum in another order of operations: equal to rounding, so the same side.
                    let scale = fit.key_sides.iter().map(|s| s.abs()).sum::<f64>().max(1.0);
                    assert!(
                        (got - expected).abs() <= 1e-12 * scale * (1.0 + expected.abs()),
                        "{name} {model:?} frame {k} u {u}: {got} vs {expected}"
                    );
                    compared += 1;
                }
            }
            assert_eq!(fit.side_between(fit.frames.len(), 0.0), None);
        }
    }
    assert!(compared > 1000, "{compared} sides compared");
}

#[test]
fn sketch_clips_fit_with_a_small_residual() {
    for kind in DetailKind::ALL {
        let clip = Sketch::of_kind(kind).build().clip;
        let fit = PostureFit::fit(&clip, &KeyChoice::Count(6), FitModel::Shared).unwrap();
        // Fewer keys only when every other frame is an affine image of the chosen ones.
        assert!(
            fit.keys.len() == 6 || fit.max_residual() < 1e-6,
            "{kind:?}: {:?}",
            fit.keys
        );
        assert!(fit.mean_residual() < 0.02, "{kind:?}: {}", fit.mean_residual());
    }
}

#[test]
fn retargeting_onto_the_examples_own_keys_reproduces_it() {
    let clip = builtin("flutter_sketch").unwrap();
    let fit = PostureFit::fit(&clip, &KeyChoice::Count(5), FitModel::Shared).unwrap();
    let own: Vec<Vec<DVec2>> = fit.keys.iter().map(|&k| clip.frames[k].clone()).collect();
    let by_keys = Retarget::from_keys(&own, &clip.parts, &fit).unwrap();
    let by_drawing = Retarget::from_drawing(&clip.rest, &clip.parts, &clip.rest, &clip.parts, &fit);
    for (f, frame) in fit.frames.iter().enumerate() {
        let l = centred_frame(&clip, f);
        let fitted = fit.frames[f].residual;
        for r in [&by_keys, &by_drawing] {
            let pose = r.pose(frame);
            let err = pose
                .iter()
                .zip(&l)
                .map(|(p, q)| p.distance_squared(*q))
                .sum::<f64>()
                .sqrt()
                / l.iter().map(|p| p.length_squared()).sum::<f64>().sqrt();
            assert!(err <= fitted + 1e-6, "frame {f}: {err} vs fit residual {fitted}");
        }
    }
}

/// Where a drawing is and how it is turned do not matter; its size does: the leaf is posed as large as it is drawn
/// (its coordinates are in the example's units), so a drawing 3.5 times larger poses 3.5 times larger about O.
#[test]
fn a_leaf_drawn_elsewhere_moves_the_same_and_keeps_its_drawn_size() {
    let clip = builtin("spiral_sketch").unwrap();
    let fit = PostureFit::fit(&clip, &KeyChoice::Count(4), FitModel::Paper).unwrap();
    let place = |scale: f64| -> Vec<DVec2> {
        clip.rest
            .iter()
            .map(|p| {
                DAffine2::from_scale_angle_translation(DVec2::splat(scale), 0.8, DVec2::new(40.0, -7.0))
                    .transform_point2(*p)
            })
            .collect()
    };
    let a = Retarget::from_drawing(&clip.rest, &clip.parts, &clip.rest, &clip.parts, &fit);
    let b = Retarget::from_drawing(&place(1.0), &clip.parts, &clip.rest, &clip.parts, &fit);
    let c = Retarget::from_drawing(&place(3.5), &clip.parts, &clip.rest, &clip.parts, &fit);
    for frame in &fit.frames {
        // The leaf's origin O, where the keys' canonical origin is posed: sum_m w_m t_m.
        let o: DVec2 = frame
            .weights
            .iter()
            .zip(&frame.affines)
            .map(|(w, a)| a.translation * *w)
            .sum();
        for ((p, q), r) in a.pose(frame).iter().zip(b.pose(frame)).zip(c.pose(frame)) {
            assert!(p.distance(q) < 1e-9, "{p} vs {q}");
            assert!(((*p - o) * 3.5).distance(r - o) < 1e-9, "{p} x 3.5 vs {r} about {o}");
        }
    }
    // Hand-drawn keys too: every key moved and scaled differently.
    let keys: Vec<Vec<DVec2>> = fit
        .keys
        .iter()
        .enumerate()
        .map(|(i, &k)| {
            clip.frames[k]
                .iter()
                .map(|p| *p * (1.0 + i as f64) + DVec2::new(10.0 * i as f64, 3.0))
                .collect()
        })
        .collect();
    let own: Vec<Vec<DVec2>> = fit.keys.iter().map(|&k| clip.frames[k].clone()).collect();
    let (c, d) = (
        Retarget::from_keys(&keys, &clip.parts, &fit).unwrap(),
        Retarget::from_keys(&own, &clip.parts, &fit).unwrap(),
    );
    for frame in &fit.frames {
        for (p, q) in c.pose(frame).iter().zip(d.pose(frame)) {
            assert!(p.distance(q) < 1e-9);
        }
    }
}

#[test]
fn collinear_keys_are_reported_not_nan() {
    // A tumbling sketch passes edge-on: its midrib-only frames are collinear.
    let mut clip = builtin("tumble_sketch").unwrap();
    let flat: Vec<DVec2> = clip.frames[0]
        .iter()
        .enumerate()
        .map(|(i, _)| DVec2::new(i as f64 * 0.04, 0.0))
        .collect();
    clip.frames[0] = flat;
    let fit = PostureFit::fit(&clip, &KeyChoice::Frames(vec![0, 10]), FitModel::Paper).unwrap();
    assert_eq!(fit.rank_deficient_keys, vec![0]);
    assert!(
        fit.frames
            .iter()
            .all(|f| f.residual.is_finite() && f.weights.iter().all(|w| w.is_finite()))
    );
}

#[test]
fn builtin_leaves_are_valid_and_differ() {
    use leafsong::leaf::{BUILTIN_NAMES, builtin};
    let mut signatures = Vec::new();
    for name in BUILTIN_NAMES {
        let leaf = builtin(name).unwrap();
        leaf.validate().unwrap();
        // Shape signature in the canonical frame: area of the outline and its width across the midrib.
        let c = leafsong::posture::canonical::canonical(&leaf.points, &leaf.parts);
        let outline = leaf.outline_of(&c);
        let area = 0.5
            * outline
                .iter()
                .zip(outline.iter().cycle().skip(1))
                .map(|(a, b)| a.perp_dot(*b))
                .sum::<f64>()
                .abs();
        let width =
            outline.iter().map(|p| p.y).fold(f64::MIN, f64::max) - outline.iter().map(|p| p.y).fold(f64::MAX, f64::min);
        assert!(area > 0.05, "{name}: area {area}");
        signatures.push((name, area, width));
    }
    for (i, a) in signatures.iter().enumerate() {
        for b in &signatures[i + 1..] {
            let d = (a.1 - b.1).abs() / a.1.max(b.1) + (a.2 - b.2).abs() / a.2.max(b.2);
            assert!(d > 0.05, "{} and {} look alike: {a:?} {b:?}", a.0, b.0);
        }
    }
}

#[test]
fn a_single_drawing_retargets_with_its_own_point_count_and_veins() {
    let clip = builtin("flutter_sketch").unwrap();
    let fit = PostureFit::fit(&clip, &KeyChoice::Count(4), FitModel::Shared).unwrap();
    let maple = leafsong::leaf::builtin("maple").unwrap();
    let r = Retarget::from_drawing(&maple.points, &maple.parts, &clip.rest, &clip.parts, &fit);
    assert!(r.keys.iter().all(|k| k.len() == maple.points.len()));
    // The retargeted leaf turns and foreshortens with the example: its midrib direction follows the example's.
    let dir = |pts: &[DVec2], parts: &leafsong::example::Parts| {
        let m = &pts[parts.midrib.0..parts.midrib.1];
        (m[m.len() - 1] - m[0]).normalize()
    };
    for (f, frame) in fit.frames.iter().enumerate().step_by(15) {
        let pose = r.pose(frame);
        let a = dir(&pose, &maple.parts);
        let b = dir(&clip.frames[f], &clip.parts);
        assert!(a.dot(b) > 0.98, "frame {f}: {a} vs {b}");
        assert!(pose.iter().all(|p| p.is_finite()));
    }
}
