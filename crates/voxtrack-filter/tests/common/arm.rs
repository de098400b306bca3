//! A 2-link planar arm: state `[θ1, θ2, ω1, ω2]` (rad, rad/s), measured by its end point
//! `(x, y)` in metres. Shared by the tests and `examples/arm.rs`.
#![allow(dead_code)]

use nalgebra::{DMatrix, DVector};
use voxtrack_filter::MeasurementModel;

/// End-point measurement of a 2-link planar arm with shoulder at the origin.
pub struct ArmEndPoint {
    pub upper_length_m: f64,
    pub fore_length_m: f64,
    /// Variance of each end-point coordinate (m²).
    pub noise_var_m2: f64,
    /// When false, `jacobian` is not overridden: the trait's finite-difference default is used.
    pub analytic: bool,
    block_dims: [usize; 1],
}

impl ArmEndPoint {
    pub fn new(upper_length_m: f64, fore_length_m: f64, noise_var_m2: f64) -> Self {
        Self { upper_length_m, fore_length_m, noise_var_m2, analytic: true, block_dims: [2] }
    }

    /// End point for angles `(θ1, θ2)`.
    pub fn end_point(&self, theta1: f64, theta2: f64) -> [f64; 2] {
        let (l1, l2) = (self.upper_length_m, self.fore_length_m);
        [l1 * theta1.cos() + l2 * (theta1 + theta2).cos(), l1 * theta1.sin() + l2 * (theta1 + theta2).sin()]
    }

    pub fn analytic_jacobian(&self, x: &DVector<f64>) -> DMatrix<f64> {
        let (l1, l2) = (self.upper_length_m, self.fore_length_m);
        let (s1, c1) = x[0].sin_cos();
        let (s12, c12) = (x[0] + x[1]).sin_cos();
        let mut h = DMatrix::zeros(2, 4);
        h[(0, 0)] = -l1 * s1 - l2 * s12;
        h[(0, 1)] = -l2 * s12;
        h[(1, 0)] = l1 * c1 + l2 * c12;
        h[(1, 1)] = l2 * c12;
        h
    }
}

impl MeasurementModel for ArmEndPoint {
    fn state_dim(&self) -> usize {
        4
    }

    fn block_dims(&self) -> &[usize] {
        &self.block_dims
    }

    fn measure(&self, x: &DVector<f64>) -> DVector<f64> {
        let [px, py] = self.end_point(x[0], x[1]);
        DVector::from_column_slice(&[px, py])
    }

    fn jacobian(&self, x: &DVector<f64>) -> DMatrix<f64> {
        if self.analytic {
            self.analytic_jacobian(x)
        } else {
            voxtrack_filter::numerical_measurement_jacobian(self, x)
        }
    }

    fn noise(&self, _x: &DVector<f64>) -> DMatrix<f64> {
        DMatrix::identity(2, 2) * self.noise_var_m2
    }
}
