//! Planning throughput: 10,000 leaves, 20 s each at 30 fps, in both matching modes. The unit library (candidates,
//! seam costs) is built once and shared; each leaf resamples its own trend and runs the matcher.

use criterion::{Criterion, criterion_group, criterion_main};
use leafsong::prelude::*;
use leafsong::trajectory::curve;

const LEAVES: usize = 10_000;

fn trends(lib: &UnitLibrary) -> Vec<TrendTrack> {
    // Three trend shapes, each leaf's shifted sideways: a flurry over a wide canvas.
    let shapes: Vec<TrendCurve> = curve::BUILTIN_NAMES
        .iter()
        .map(|n| curve::builtin(n).unwrap())
        .collect();
    (0..LEAVES)
        .map(|i| {
            let c = shapes[i % shapes.len()].translated(DVec2::new(i as f64 * 0.37 % 40.0, 0.0));
            TrendTrack::new(&c.to_path().unwrap(), lib)
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let clip = leafsong::example::builtin("flutter_sketch").unwrap();
    let lib = UnitLibrary::new(clip, TrendOperator::default()).unwrap();
    let mut group = c.benchmark_group("plan_10000_leaves_20s");
    group.sample_size(10);
    for mode in [MatchMode::Paper, MatchMode::Global] {
        let options = SynthOptions {
            mode,
            ..SynthOptions::default()
        };
        // Check the workload is what the name says before timing it.
        let plans = lib.plan_many(&trends(&lib)[..30], &options).unwrap();
        let mean_s = plans.iter().map(|p| p.duration).sum::<f64>() / plans.len() as f64;
        eprintln!(
            "{mode:?}: mean planned duration {mean_s:.1} s per leaf, {} units",
            plans[0].unit_count()
        );
        group.bench_function(format!("{mode:?}"), |b| {
            b.iter(|| lib.plan_many(&trends(&lib), &options).unwrap())
        });
    }
    group.finish();
}

/// Music sync: 1,000 leaves planned in time with a 60 s synthesized song (118 BPM), each spawned at its own time,
/// rhythm term and time warp included. The analysis is done once, outside the timing, as a scene does it.
fn bench_sync(c: &mut Criterion) {
    use leafsong::sync::{MusicSync, Rhythm, SyncOptions};
    use rayon::prelude::*;
    let clip = leafsong::example::builtin("flutter_sketch").unwrap();
    let lib = UnitLibrary::new(clip, TrendOperator::default()).unwrap();
    let song = leafsong::audio::testsong::song(22_050, 60.0, 118.0, 118.0);
    let analysis =
        leafsong::audio::analyze_samples(&song.mono(), song.rate, &leafsong::audio::AnalysisParams::default()).unwrap();
    let sync = MusicSync::new(Rhythm::from_analysis(&analysis), SyncOptions::default());
    let tracks: Vec<TrendTrack> = trends(&lib).into_iter().take(1000).collect();
    let plan_all = || -> Vec<Plan> {
        tracks
            .par_iter()
            .enumerate()
            .map(|(i, t)| {
                let o = SynthOptions {
                    seed: i as u64,
                    ..SynthOptions::default()
                };
                sync.plan(&lib, t, &o, &Edits::default(), (i % 40) as f64).unwrap()
            })
            .collect()
    };
    let plans = plan_all();
    eprintln!("sync: {} units in the first plan", plans[0].unit_count());
    let mut group = c.benchmark_group("plan_1000_leaves_synced");
    group.sample_size(10);
    group.bench_function("global_with_music", |b| b.iter(plan_all));
    group.finish();
}

criterion_group!(benches, bench, bench_sync);
criterion_main!(benches);
