//! Body-sized synthetic models shared by `benches/ekf.rs` and `examples/step_timing.rs`.
#![allow(dead_code, clippy::expect_used)]

use nalgebra::{DMatrix, DVector};
use voxtrack_filter::{
    ConstantVelocity, EkfConfig, ExtendedKalmanFilter, MeasurementLinearization, MeasurementModel,
    ProcessModel, numerical_measurement_jacobian,
};

pub const POSITIONS: usize = 43;
pub const DT_SECS: f64 = 1.0 / 60.0;

/// Deterministic pseudo-random numbers in [-1, 1) (splitmix64), so the bench needs no rng crate.
pub fn pseudo_random(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
}

pub struct SineSensor {
    pub w: DMatrix<f64>,
    pub block_dims: Vec<usize>,
    pub noise_var: f64,
    pub analytic: bool,
}

impl SineSensor {
    pub fn new(m: usize, block: usize, seed: u64) -> Self {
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
pub struct DenseCv(pub ConstantVelocity);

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

/// A filter at a seeded random state, the sensor, and a noise-free measurement of that state.
pub fn setup(m: usize, block: usize, config: EkfConfig) -> (ExtendedKalmanFilter, SineSensor, DVector<f64>) {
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
