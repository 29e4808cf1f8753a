//! Posture fitting and evaluation: fitting a 10 s, 30 fps clip (N = 40 points, M = 6 keys) in both models, and
//! evaluating 100,000 retargeted leaf poses (N = 32, M = 6) on both cores.

use criterion::{Criterion, criterion_group, criterion_main};
use glam::DVec2;
use leafsong::example::{DetailKind, ExampleClip, Sketch};
use leafsong::posture::{FitModel, KeyChoice, PostureFit, Retarget};
use rayon::prelude::*;

/// The chaotic sketch, 10 s, with 14 margin midpoints added: 40 points a frame.
fn clip40() -> ExampleClip {
    let mut clip = Sketch {
        seconds: 10.0,
        ..Sketch::of_kind(DetailKind::Chaotic)
    }
    .build()
    .clip;
    let (m0, m1) = clip.parts.margin;
    let widen = |pts: &[DVec2]| -> Vec<DVec2> {
        let mut out = pts[..m0].to_vec();
        for i in m0..m1 {
            out.push(pts[i]);
            if i + 1 < m1 && i - m0 < 14 {
                out.push((pts[i] + pts[i + 1]) * 0.5);
            }
        }
        out
    };
    clip.rest = widen(&clip.rest);
    clip.frames = clip.frames.iter().map(|f| widen(f)).collect();
    clip.parts.margin = (m0, clip.rest.len());
    clip
}

fn bench(c: &mut Criterion) {
    let clip = clip40();
    assert_eq!((clip.point_count(), clip.frame_count()), (40, 301), "workload");
    let mut group = c.benchmark_group("posture");
    group.sample_size(20);
    // The fit with its six keys given (eq. 6 + QP; the shared model's starts, bounded alternation and continuity
    // refits), then the default key choice: greedy keys and the residual knee, every key count up to the knee fitted.
    let keys = PostureFit::fit(&clip, &KeyChoice::Count(6), FitModel::Shared)
        .unwrap()
        .keys;
    for model in [FitModel::Paper, FitModel::Shared] {
        group.bench_function(format!("fit_10s_30fps_n40_m6_{model:?}"), |b| {
            b.iter(|| PostureFit::fit(&clip, &KeyChoice::Frames(keys.clone()), model).unwrap())
        });
    }
    group.bench_function("fit_10s_30fps_n40_default_keys_Shared", |b| {
        b.iter(|| PostureFit::fit(&clip, &KeyChoice::default(), FitModel::Shared).unwrap())
    });
    let fit = PostureFit::fit(&clip, &KeyChoice::Count(6), FitModel::Shared).unwrap();
    let keys: Vec<Vec<DVec2>> = fit.key_shapes.iter().map(|k| k[..32].to_vec()).collect();
    let retarget = Retarget { keys };
    let frames = &fit.frames;
    group.bench_function("evaluate_100000_poses_n32_m6", |b| {
        b.iter(|| {
            (0..100_000usize)
                .into_par_iter()
                .map(|i| retarget.pose(&frames[i % frames.len()])[7].x)
                .sum::<f64>()
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
