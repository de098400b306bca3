//! Shared test helpers: seeded Gaussian draws, random SPD matrices, a plain Kalman filter.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

pub mod arm;

use nalgebra::{DMatrix, DVector};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

pub fn rng(seed: u64) -> StdRng {
    StdRng::seed_from_u64(seed)
}

/// Standard normal by Box–Muller.
pub fn normal(rng: &mut StdRng) -> f64 {
    let u1: f64 = rng.random::<f64>().max(f64::MIN_POSITIVE);
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

pub fn normal_vector(rng: &mut StdRng, n: usize) -> DVector<f64> {
    DVector::from_fn(n, |_, _| normal(rng))
}

/// Draw from N(mean, cov) (cov SPD).
pub fn gaussian(rng: &mut StdRng, mean: &DVector<f64>, cov: &DMatrix<f64>) -> DVector<f64> {
    let l = cov.clone().cholesky().expect("SPD covariance").l();
    mean + l * normal_vector(rng, mean.len())
}

pub fn random_matrix(rng: &mut StdRng, rows: usize, cols: usize, scale: f64) -> DMatrix<f64> {
    DMatrix::from_fn(rows, cols, |_, _| scale * (2.0 * rng.random::<f64>() - 1.0))
}

/// `L Lᵀ + floor I`, a random SPD matrix.
pub fn random_spd(rng: &mut StdRng, n: usize, scale: f64, floor: f64) -> DMatrix<f64> {
    let l = random_matrix(rng, n, n, scale);
    &l * l.transpose() + DMatrix::identity(n, n) * floor
}

/// Textbook Kalman filter (eqs. 2.21–2.23 with an explicit inverse), the reference for the
/// linear case.
pub struct PlainKalman {
    pub x: DVector<f64>,
    pub p: DMatrix<f64>,
}

impl PlainKalman {
    pub fn predict(&mut self, f: &DMatrix<f64>, b: Option<(&DMatrix<f64>, &DVector<f64>)>, q: &DMatrix<f64>) {
        self.x = f * &self.x;
        if let Some((b, u)) = b {
            self.x += b * u;
        }
        self.p = f * &self.p * f.transpose() + q;
    }

    pub fn update(&mut self, h: &DMatrix<f64>, r: &DMatrix<f64>, z: &DVector<f64>) {
        let s = h * &self.p * h.transpose() + r;
        let k = &self.p * h.transpose() * s.try_inverse().expect("invertible S");
        self.x = &self.x + &k * (z - h * &self.x);
        let n = self.x.len();
        self.p = (DMatrix::identity(n, n) - &k * h) * &self.p;
    }
}

pub fn max_abs_diff(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).amax()
}
