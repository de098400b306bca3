//! One EKF step (predict + update) at body-model size: 86 states (43 positions + 43
//! velocities, constant velocity) and 9 measurements (3 × 3-D: hands, head) or 40.
//!
//! The measurement model is synthetic but has the cost profile of forward kinematics: a
//! nonlinear `h(x) = W sin(p)` with a dense analytic Jacobian `[W diag(cos p), 0]`
//! (`W` seeded random, m × 43). Variants: default config (Cholesky check of `P` after the
//! update); no Cholesky check; Cholesky check after predict and update;
//! with the finite-difference `H`; with the dense `A P Aᵀ` instead of the block form.
//!
//! Run: `cargo bench -p voxtrack-filter --bench ekf`
#![allow(clippy::expect_used)] // a bench has nothing to recover from

#[path = "common/sine.rs"]
mod sine;

use criterion::{Criterion, criterion_group, criterion_main};
use sine::{DT_SECS, DenseCv, POSITIONS, setup};
use std::hint::black_box;
use voxtrack_filter::{ConstantVelocity, EkfConfig, PositiveDefiniteCheck, ProcessModel};

fn bench_step<P: ProcessModel>(
    c: &mut Criterion,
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
    c.bench_function(&format!("{name}/86x{m}"), |b| {
        b.iter(|| {
            ekf.predict(process, None, DT_SECS).expect("predict");
            let report = ekf.update(&sensor, black_box(&z), &present).expect("update");
            black_box(report);
        });
    });
}

fn benches(c: &mut Criterion) {
    let cv = ConstantVelocity::new(POSITIONS, 1.0).expect("model");
    let dense = DenseCv(cv.clone());
    let unchecked =
        EkfConfig { positive_definite_check: PositiveDefiniteCheck::DiagonalOnly, ..EkfConfig::default() };
    let every_step =
        EkfConfig { positive_definite_check: PositiveDefiniteCheck::EveryStep, ..EkfConfig::default() };
    for (m, block) in [(9, 3), (40, 4)] {
        bench_step(c, "ekf_step", &cv, m, block, EkfConfig::default(), true);
        bench_step(c, "ekf_step_no_pd_check", &cv, m, block, unchecked.clone(), true);
        bench_step(c, "ekf_step_pd_check_every_step", &cv, m, block, every_step.clone(), true);
        bench_step(c, "ekf_step_fd_jacobian", &cv, m, block, EkfConfig::default(), false);
        bench_step(c, "ekf_step_dense_propagation", &dense, m, block, EkfConfig::default(), true);
    }
}

criterion_group! {
    name = ekf;
    config = Criterion::default().sample_size(30).warm_up_time(std::time::Duration::from_millis(500)).measurement_time(std::time::Duration::from_secs(2));
    targets = benches
}
criterion_main!(ekf);
