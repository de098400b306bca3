//! Profiling loop: carving the benchmark scene on a rayon pool of THREADS.
//! `cargo run --release -p voxtrack-hull --example profile -- CAMERAS RESOLUTION [CARVES [THREADS [octree|lut|reference]]]`
//! (default 4 128 2000 1 octree). Prints wall time (best of 10 batches) and this thread's CPU time
//! (from /proc/thread-self/stat, 10 ms ticks), which a loaded machine inflates much less.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]
use voxtrack_hull::{LutCarver, Occupancy, OctreeCarver, ViewPolicy, carve_reference};

/// utime + stime of the calling thread, seconds (Linux; 0 elsewhere).
fn thread_cpu_s() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/thread-self/stat") else { return 0.0 };
    let Some(after) = stat.rsplit(')').next() else { return 0.0 };
    let fields: Vec<&str> = after.split_whitespace().collect();
    // After the command: state is field 3, utime 14, stime 15 (1-based over the whole line).
    let ticks: f64 = fields[11].parse::<f64>().unwrap() + fields[12].parse::<f64>().unwrap();
    ticks / 100.0
}

fn main() {
    let arg = |n: usize, d: usize| std::env::args().nth(n).map_or(d, |a| a.parse().unwrap());
    let (cams, res, carves, threads) = (arg(1, 4), arg(2, 128), arg(3, 2000), arg(4, 1));
    let method = std::env::args().nth(5).unwrap_or_else(|| "octree".into());
    let s = voxtrack_hull::synth::scene(cams, res, voxtrack_hull::bench::BENCH_SEED).unwrap();
    let mut octree = OctreeCarver::new(&s.grid, &s.rig, ViewPolicy::default()).unwrap();
    let mut lut = (method == "lut").then(|| LutCarver::new(&s.grid, &s.rig, ViewPolicy::default()).unwrap());
    let mut out = Occupancy::new(&s.grid);
    let mut carve = |out: &mut Occupancy| match (method.as_str(), &mut lut) {
        ("lut", Some(l)) => l.carve(&s.masks, out).unwrap(),
        ("reference", _) => carve_reference(&s.grid, &s.rig, &s.masks, ViewPolicy::default(), out).unwrap(),
        _ => octree.carve(&s.masks, out).unwrap(),
    };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        carve(&mut out);
        let batch = (carves / 10).max(1);
        let mut best = f64::INFINITY;
        let cpu0 = thread_cpu_s();
        for _ in 0..10 {
            let t = std::time::Instant::now();
            for _ in 0..batch {
                carve(&mut out);
            }
            best = best.min(t.elapsed().as_secs_f64() * 1e3 / batch as f64);
        }
        let cpu_ms = (thread_cpu_s() - cpu0) * 1e3 / (10 * batch) as f64;
        // With more than one thread, cpu is only the calling thread's share.
        println!(
            "{method} {res}^3 x {cams}, {threads} thread(s): wall {best:.3} ms/carve (best batch), cpu {cpu_ms:.3} ms/carve; {} voxels",
            out.count_ones()
        );
    });
}
