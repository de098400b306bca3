//! Profiling loop: octree carving of the synthetic scene on one thread, best of 20 batches of 100 carves.
//! `cargo run --release -p voxtrack-hull --example profile -- CAMERAS RESOLUTION` (default 4 128).
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]
use voxtrack_hull::{Occupancy, OctreeCarver, ViewPolicy};
fn main() {
    let cams: usize = std::env::args().nth(1).map(|a| a.parse().unwrap()).unwrap_or(4);
    let res: usize = std::env::args().nth(2).map(|a| a.parse().unwrap()).unwrap_or(128);
    let s = voxtrack_hull::synth::scene(cams, res, 7).unwrap();
    let mut c = OctreeCarver::new(&s.grid, &s.rig, ViewPolicy::default()).unwrap();
    let mut out = Occupancy::new(&s.grid);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    pool.install(|| {
        let batches: usize = std::env::var("BATCHES").ok().and_then(|b| b.parse().ok()).unwrap_or(20);
        let mut best = f64::INFINITY;
        for _ in 0..batches {
            let t = std::time::Instant::now();
            for _ in 0..(if batches < 20 { 10 } else { 100 }) {
                c.carve(&s.masks, &mut out).unwrap();
            }
            best = best.min(t.elapsed().as_secs_f64() * 1e3 / (if batches < 20 { 10.0 } else { 100.0 }));
        }
        println!("{best:.3} ms/carve (min of 20 batches of 100), {} voxels", out.count_ones());
    });
}
