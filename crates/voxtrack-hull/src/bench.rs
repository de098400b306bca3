//! Timings for `voxtrack bench`: fast and reference carving of the same seeded synthetic
//! masks in the same run.
//!
//! Scenes come from [`crate::synth::scene`] (VGA cameras, f = 500 px, ring of 3.5 m, default
//! workspace). Each figure is the median wall time of `repeats` carves into a pre-allocated
//! [`Occupancy`], inside a rayon pool of the stated number of threads.

use std::time::Instant;

use crate::synth::{Scene, scene};
use crate::{HullError, LutCarver, Occupancy, OctreeCarver, ViewPolicy, carve_reference};

/// Seed of the benchmark body.
pub const BENCH_SEED: u64 = 7;
/// Threads for the 128³ × 4 figures (one core).
pub const THREADS_128_4: usize = 1;
/// Threads for the 256³ × 8 figure (two cores allowed).
pub const THREADS_256_8: usize = 2;

/// The figures `voxtrack bench --json` reports for the hull stage.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HullTimings {
    /// Octree carving, 128³ voxels, 4 VGA cameras, 1 thread, ms per carve.
    pub hull_128_4_ms: f64,
    /// Octree carving, 256³ voxels, 8 VGA cameras, 2 threads, ms per carve.
    pub hull_256_8_ms: f64,
    /// Reference carving of the same 128³ × 4 masks, ms per carve.
    pub hull_reference_128_4_ms: f64,
    /// Lookup-table carving of the same 128³ × 4 masks, 1 thread, ms per carve.
    pub hull_lut_128_4_ms: f64,
}

fn pool(threads: usize) -> Result<rayon::ThreadPool, HullError> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| HullError::ThreadPool { threads, reason: e.to_string() })
}

fn median_ms(repeats: usize, mut f: impl FnMut() -> Result<(), HullError>) -> Result<f64, HullError> {
    let mut times = Vec::with_capacity(repeats.max(1));
    for _ in 0..repeats.max(1) {
        let t = Instant::now();
        f()?;
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    times.sort_by(f64::total_cmp);
    Ok(times[times.len() / 2])
}

/// Median ms per octree carve of `scene` on `threads` threads (one warm-up carve first).
pub fn time_octree_ms(scene: &Scene, threads: usize, repeats: usize) -> Result<f64, HullError> {
    let mut carver = OctreeCarver::new(&scene.grid, &scene.rig, ViewPolicy::default())?;
    let mut out = Occupancy::new(&scene.grid);
    pool(threads)?.install(|| {
        carver.carve(&scene.masks, &mut out)?;
        median_ms(repeats, || carver.carve(&scene.masks, &mut out))
    })
}

/// Median ms per lookup-table carve of `scene` (tables built before timing).
pub fn time_lut_ms(scene: &Scene, threads: usize, repeats: usize) -> Result<f64, HullError> {
    let mut carver = LutCarver::new(&scene.grid, &scene.rig, ViewPolicy::default())?;
    let mut out = Occupancy::new(&scene.grid);
    pool(threads)?.install(|| {
        carver.carve(&scene.masks, &mut out)?;
        median_ms(repeats, || carver.carve(&scene.masks, &mut out))
    })
}

/// Median ms per reference carve of `scene` (single-threaded by construction).
pub fn time_reference_ms(scene: &Scene, repeats: usize) -> Result<f64, HullError> {
    let mut out = Occupancy::new(&scene.grid);
    median_ms(repeats, || {
        carve_reference(&scene.grid, &scene.rig, &scene.masks, ViewPolicy::default(), &mut out)
    })
}

/// All hull figures for `voxtrack bench --json`, `repeats` carves each for the fast paths
/// (the reference runs `max(1, repeats / 20)` times: it is ~100× slower).
pub fn hull_timings(repeats: usize) -> Result<HullTimings, HullError> {
    let small = scene(4, 128, BENCH_SEED)?;
    let large = scene(8, 256, BENCH_SEED)?;
    Ok(HullTimings {
        hull_128_4_ms: time_octree_ms(&small, THREADS_128_4, repeats)?,
        hull_256_8_ms: time_octree_ms(&large, THREADS_256_8, repeats)?,
        hull_reference_128_4_ms: time_reference_ms(&small, (repeats / 20).max(1))?,
        hull_lut_128_4_ms: time_lut_ms(&small, THREADS_128_4, repeats)?,
    })
}
