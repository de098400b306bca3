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

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{DMatrix, DVector};
use std::hint::black_box;
use voxtrack_filter::{
    ConstantVelocity, EkfConfig, ExtendedKalmanFilter, MeasurementLinearization, MeasurementModel,
    PositiveDefiniteCheck, ProcessModel, numerical_measurement_jacobian,
};

const POSITIONS: usize = 43;
const DT_SECS: f64 = 1.0 / 60.0;

/// Deterministic pseudo-random numbers in [-1, 1) (splitmix64), so the bench needs no rng crate.
fn pseudo_random(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
}

struct SineSensor {
    w: DMatrix<f64>,
    block_dims: Vec<usize>,
    noise_var: f64,
    analytic: bool,
}

impl SineSensor {
    fn new(m: usize, block: usize, seed: u64) -> Self {
        let mut s = seed;
        Self {
            w: DMatrix::from_fn(m, POSITIONS, |_, _| 0.1 * pseudo_random(&mut s)),
            block_dims: vec![block; m / block],
            noise_var: 1e-4,
            analytic: true,
        }
    }
}

impl MeasurementModel for SineSensor {
    fn state_dim(&self) -> usize {
        2 * POSITIONS
    }
    fn block_dims(&self) -> &[usize] {
        &self.block_dims
    }
    fn measure(&self, x: &DVector<f64>) -> DVector<f64> {
        let s = DVector::from_fn(POSITIONS, |i, _| x[i].sin());
        &self.w * s
    }
    fn jacobian(&self, x: &DVector<f64>) -> DMatrix<f64> {
        if !self.analytic {
            return numerical_measurement_jacobian(self, x);
        }
        let mut h = DMatrix::zeros(self.w.nrows(), 2 * POSITIONS);
        for j in 0..POSITIONS {
            let c = x[j].cos();
            for i in 0..self.w.nrows() {
                h[(i, j)] = self.w[(i, j)] * c;
            }
        }
        h
    }
    fn linearize(&self, x: &DVector<f64>) -> MeasurementLinearization {
        MeasurementLinearization { predicted: self.measure(x), jacobian: self.jacobian(x) }
    }
    fn noise(&self, _x: &DVector<f64>) -> DMatrix<f64> {
        DMatrix::identity(self.w.nrows(), self.w.nrows()) * self.noise_var
    }
}

/// Constant velocity with the generic dense `A P Aᵀ + Q` (trait default).
struct DenseCv(ConstantVelocity);

impl ProcessModel for DenseCv {
    fn state_dim(&self) -> usize {
        self.0.state_dim()
    }
    fn control_dim(&self) -> usize {
        self.0.control_dim()
    }
    fn predict(&self, x: &DVector<f64>, u: Option<&DVector<f64>>, dt: f64) -> DVector<f64> {
        self.0.predict(x, u, dt)
    }
    fn jacobian(&self, x: &DVector<f64>, u: Option<&DVector<f64>>, dt: f64) -> DMatrix<f64> {
        self.0.jacobian(x, u, dt)
    }
    fn process_noise(&self, x: &DVector<f64>, dt: f64) -> DMatrix<f64> {
        self.0.process_noise(x, dt)
    }
}

fn setup(m: usize, block: usize, config: EkfConfig) -> (ExtendedKalmanFilter, SineSensor, DVector<f64>) {
    let mut s = 99;
    let truth = DVector::from_fn(2 * POSITIONS, |_, _| 0.5 * pseudo_random(&mut s));
    let sensor = SineSensor::new(m, block, 7);
    let z = sensor.measure(&truth);
    let ekf = ExtendedKalmanFilter::new(
        truth.clone(),
        DMatrix::identity(2 * POSITIONS, 2 * POSITIONS) * 0.01,
        config,
    )
    .expect("bench setup");
    (ekf, sensor, z)
}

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
