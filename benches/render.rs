//! Rasterizing scene frames: 1920x1080 with 500 leaves, frames rendered in parallel on both cores (encoding
//! excluded): the figure for docs/benchmarks.md is frames per second = 30 frames / time.

use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use leafsong::render;
use leafsong::scene::{Scene, SceneLeaves};
use rayon::prelude::*;

const SCENE: &str = include_str!("../tests/common/dense_500.ron");

fn bench(c: &mut Criterion) {
    let scene = Scene::parse(SCENE, Path::new("bench.ron")).unwrap();
    let leaves = SceneLeaves::build(&scene, Path::new(".")).unwrap();
    let visible = leafsong::render::raster::sprites_at(&leaves, 5.0).len();
    assert_eq!(visible, 500, "all 500 leaves are on screen at t = 5 s");
    let settings = render::FrameSettings {
        size: (1920, 1080),
        fps: 30.0,
        transparent: false,
    };
    let mut group = c.benchmark_group("raster_1920x1080_500_leaves");
    group.sample_size(10);
    group.bench_function("30_frames_parallel", |b| {
        b.iter(|| {
            (150..180usize)
                .into_par_iter()
                .map(|k| render::frame(&leaves, &scene.canvas, &settings, k).data()[0] as usize)
                .sum::<usize>()
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
