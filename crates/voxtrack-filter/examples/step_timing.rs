//! Per-step CPU time of the EKF at body size, robust to a loaded machine: reads this thread's
//! on-CPU nanoseconds from `/proc/thread-self/schedstat` (Linux) around a batch of steps, and
//! also prints wall time. Same models as `benches/ekf.rs`.
//!
//! Run: `cargo run --release -p voxtrack-filter --example step_timing`
#![allow(clippy::expect_used)] // a timing tool has nothing to recover from

#[path = "../benches/common/sine.rs"]
mod sine;

use sine::{DT_SECS, DenseCv, POSITIONS, setup};
use std::time::Instant;
use voxtrack_filter::{ConstantVelocity, EkfConfig, PositiveDefiniteCheck, ProcessModel};

const STEPS: usize = 2_000;
const REPEATS: usize = 5;

/// This thread's time on CPU in ns, if the kernel exposes it.
fn thread_cpu_ns() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    text.split_whitespace().next()?.parse().ok()
}

fn time_steps<P: ProcessModel>(
    name: &str,
    process: &P,
    m: usize,
    block: usize,
    config: EkfConfig,
    analytic: bool,
) {
    let (mut ekf, mut sensor, z) = setup(m, block, config);
    sensor.analytic = analytic;
    let present = vec![true; sensor.block_dims.len()];
    let mut best_cpu = f64::INFINITY;
    let mut best_wall = f64::INFINITY;
    for _ in 0..REPEATS {
        let cpu0 = thread_cpu_ns();
        let wall0 = Instant::now();
        for _ in 0..STEPS {
            ekf.predict(process, None, DT_SECS).expect("predict");
            let report = ekf.update(&sensor, &z, &present).expect("update");
            std::hint::black_box(report);
        }
        let wall = wall0.elapsed().as_secs_f64() * 1e6 / STEPS as f64;
        best_wall = best_wall.min(wall);
        if let (Some(a), Some(b)) = (cpu0, thread_cpu_ns()) {
            best_cpu = best_cpu.min((b - a) as f64 / 1e3 / STEPS as f64);
        }
    }
    println!(
        "{name:<28} 86x{m:<3} CPU {best_cpu:7.1} µs/step   wall {best_wall:7.1} µs/step  (best of {REPEATS} × {STEPS})"
    );
}

fn main() {
    let cv = ConstantVelocity::new(POSITIONS, 1.0).expect("model");
    let dense = DenseCv(cv.clone());
    let cfg = |check| EkfConfig { positive_definite_check: check, ..EkfConfig::default() };
    for (m, block) in [(9, 3), (40, 4)] {
        time_steps("default", &cv, m, block, EkfConfig::default(), true);
        time_steps("no Cholesky check of P", &cv, m, block, cfg(PositiveDefiniteCheck::DiagonalOnly), true);
        time_steps("Cholesky check every step", &cv, m, block, cfg(PositiveDefiniteCheck::EveryStep), true);
        time_steps("finite-difference H", &cv, m, block, EkfConfig::default(), false);
        time_steps("dense A P Aᵀ (trait default)", &dense, m, block, EkfConfig::default(), true);
    }
}
