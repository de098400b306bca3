//! Carving benchmarks on the seeded synthetic scene (`voxtrack_hull::synth::scene`, seed
//! `bench::BENCH_SEED`): octree and lookup table at 128³ × 4 VGA cameras on one thread, the
//! reference on the same masks in the same run, and the octree at 256³ × 8 on two threads;
//! the largest component of the 128³ hull (fast and reference).
//!
//! `cargo bench -p voxtrack-hull --bench carve`
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used)]

use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use voxtrack_hull::bench::{BENCH_SEED, THREADS_128_4, THREADS_256_8};
use voxtrack_hull::synth::scene;
use voxtrack_hull::{
    LutCarver, Occupancy, OctreeCarver, ViewPolicy, carve_reference, largest_component,
    largest_component_reference,
};

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap()
}

fn carve(c: &mut Criterion) {
    let small = scene(4, 128, BENCH_SEED).unwrap();
    let large = scene(8, 256, BENCH_SEED).unwrap();
    let mut group = c.benchmark_group("hull");
    group.warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(4));

    let one = pool(THREADS_128_4);
    let mut octree = OctreeCarver::new(&small.grid, &small.rig, ViewPolicy::default()).unwrap();
    let mut out = Occupancy::new(&small.grid);
    group.bench_function("octree_128_4_1thread", |b| {
        one.install(|| b.iter(|| octree.carve(&small.masks, &mut out).unwrap()));
    });
    let mut lut = LutCarver::new(&small.grid, &small.rig, ViewPolicy::default()).unwrap();
    group.bench_function("lut_128_4_1thread", |b| {
        one.install(|| b.iter(|| lut.carve(&small.masks, &mut out).unwrap()));
    });
    drop(lut);

    let two = pool(THREADS_256_8);
    let mut octree = OctreeCarver::new(&large.grid, &large.rig, ViewPolicy::default()).unwrap();
    let mut out_large = Occupancy::new(&large.grid);
    group.bench_function("octree_256_8_2threads", |b| {
        two.install(|| b.iter(|| octree.carve(&large.masks, &mut out_large).unwrap()));
    });
    let mut octree1 = OctreeCarver::new(&large.grid, &large.rig, ViewPolicy::default()).unwrap();
    group.bench_function("octree_256_8_1thread", |b| {
        one.install(|| b.iter(|| octree1.carve(&large.masks, &mut out_large).unwrap()));
    });

    // The tracker keeps the largest component of every hull.
    OctreeCarver::new(&small.grid, &small.rig, ViewPolicy::default())
        .unwrap()
        .carve(&small.masks, &mut out)
        .unwrap();
    group.bench_function("largest_component_128_4", |b| b.iter(|| largest_component(&out)));
    group.bench_function("largest_component_reference_128_4", |b| {
        b.iter(|| largest_component_reference(&out))
    });

    group.sample_size(10).measurement_time(Duration::from_secs(5));
    group.bench_function("reference_128_4", |b| {
        b.iter(|| {
            carve_reference(&small.grid, &small.rig, &small.masks, ViewPolicy::default(), &mut out).unwrap()
        });
    });
    group.finish();
}

criterion_group!(benches, carve);
criterion_main!(benches);
