//! Criterion benches: one 640×480 RGB frame, single core, each model beside the naive
//! abs-diff baseline and its plain per-pixel reference, and the clean-up.
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use voxtrack_core::Mask;
use voxtrack_silhouette::bench::{
    ABS_DIFF_THRESHOLD, BENCH_FRAMES, abs_diff_threshold, bench_frame, vga_frames,
};
use voxtrack_silhouette::mixture::reference::PlainMixture;
use voxtrack_silhouette::running_average::reference::PlainRunningAverage;
use voxtrack_silhouette::{
    BackgroundModel, Cleaner, CleanupConfig, Mixture, MixtureConfig, RunningAverage, RunningAverageConfig,
};

fn bench_models(c: &mut Criterion) {
    let (plate, images) = vga_frames(BENCH_FRAMES);
    let mut mask = Mask::new(plate.width(), plate.height());
    let mut group = c.benchmark_group("silhouette_vga");

    group.bench_function("baseline_abs_diff", |b| {
        let mut i = 0;
        b.iter(|| {
            abs_diff_threshold(black_box(&images[bench_frame(i)]), &plate, ABS_DIFF_THRESHOLD, &mut mask);
            i += 1;
        })
    });

    let mut average = RunningAverage::new(RunningAverageConfig::default()).unwrap();
    average.learn(&plate).unwrap();
    for i in 0..2 * BENCH_FRAMES {
        average.apply(&images[bench_frame(i)], &mut mask).unwrap();
    }
    group.bench_function("running_average", |b| {
        let mut i = 0;
        b.iter(|| {
            average.apply(black_box(&images[bench_frame(i)]), &mut mask).unwrap();
            i += 1;
        })
    });

    let mut mixture = Mixture::new(MixtureConfig::default()).unwrap();
    mixture.learn(&plate).unwrap();
    for i in 0..2 * BENCH_FRAMES {
        mixture.apply(&images[bench_frame(i)], &mut mask).unwrap();
    }
    group.bench_function("mixture", |b| {
        let mut i = 0;
        b.iter(|| {
            mixture.apply(black_box(&images[bench_frame(i)]), &mut mask).unwrap();
            i += 1;
        })
    });

    // The plain per-pixel references (the same algorithms, bit for bit), as baselines.
    let mut plain_average = PlainRunningAverage::new(RunningAverageConfig::default());
    plain_average.apply(&plate, &mut mask);
    group.bench_function("running_average_reference", |b| {
        let mut i = 0;
        b.iter(|| {
            plain_average.apply(black_box(&images[bench_frame(i)]), &mut mask);
            i += 1;
        })
    });
    let mut plain_mixture = PlainMixture::new(MixtureConfig::default());
    plain_mixture.learn(&plate);
    for i in 0..2 * BENCH_FRAMES {
        plain_mixture.apply(&images[bench_frame(i)], &mut mask);
    }
    group.bench_function("mixture_reference", |b| {
        let mut i = 0;
        b.iter(|| {
            plain_mixture.apply(black_box(&images[bench_frame(i)]), &mut mask);
            i += 1;
        })
    });

    let mut cleaner = Cleaner::new(CleanupConfig::default()).unwrap();
    mixture.apply(&images[0], &mut mask).unwrap();
    let raw = mask.clone();
    let mut work = mask.clone();
    group.bench_function("cleanup_default", |b| {
        b.iter(|| {
            for y in 0..raw.height() {
                work.row_mut(y).copy_from_slice(raw.row(y));
            }
            cleaner.clean(black_box(&mut work));
        })
    });
    group.finish();
}

criterion_group!(benches, bench_models);
criterion_main!(benches);
