//! A small Levenberg–Marquardt solver for sparse least squares, with central-difference
//! Jacobians computed per residual group over only the parameters that group depends on.
//!
//! The normal equations are assembled densely: calibration problems have at most a few
//! hundred parameters (9 intrinsics + 6 per view, or 6 per camera and per board pose).

use nalgebra::{DMatrix, DVector};

/// A least-squares problem split into residual groups (one per view, or per camera × board).
pub(crate) trait Problem {
    /// Number of parameters.
    fn parameter_count(&self) -> usize;
    /// Number of residual groups.
    fn group_count(&self) -> usize;
    /// The free parameters group `group` depends on (fixed ones left out).
    fn group_parameters(&self, group: usize) -> Vec<usize>;
    /// Writes group `group`'s residuals (pixels) at `params` into `out` (cleared first).
    fn group_residuals(&self, group: usize, params: &[f64], out: &mut Vec<f64>);
}

/// Settings of [`minimize`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct LmSettings {
    /// Iteration cap.
    pub max_iterations: usize,
    /// Stop when an accepted step lowers the cost by less than this fraction.
    pub relative_cost_tolerance: f64,
}

impl Default for LmSettings {
    fn default() -> Self {
        Self { max_iterations: 200, relative_cost_tolerance: 1e-12 }
    }
}

/// What [`minimize`] did.
#[derive(Debug, Clone)]
#[allow(dead_code)] // read by tests and when debugging convergence
pub(crate) struct LmReport {
    /// Sum of squared residuals at the end.
    pub cost: f64,
    /// Iterations run.
    pub iterations: usize,
}

/// Initial damping, relative to the diagonal of JᵀJ (Marquardt scaling).
const INITIAL_LAMBDA: f64 = 1e-3;
/// Damping multiplier on a rejected step / divisor on an accepted one.
const LAMBDA_FACTOR: f64 = 10.0;
/// Give up when the damping grows past this (no descent direction found).
const MAX_LAMBDA: f64 = 1e12;
/// Relative central-difference step.
const RELATIVE_STEP: f64 = 1e-6;
/// Absolute floor of the central-difference step.
const MIN_STEP: f64 = 1e-8;

/// Total sum of squared residuals.
pub(crate) fn cost(problem: &impl Problem, params: &[f64]) -> f64 {
    let mut r = Vec::new();
    let mut total = 0.0;
    for g in 0..problem.group_count() {
        problem.group_residuals(g, params, &mut r);
        total += r.iter().map(|v| v * v).sum::<f64>();
    }
    total
}

/// JᵀJ and Jᵀr at `params`, and the cost.
fn normal_equations(problem: &impl Problem, params: &[f64]) -> (DMatrix<f64>, DVector<f64>, f64) {
    let n = problem.parameter_count();
    let mut jtj = DMatrix::<f64>::zeros(n, n);
    let mut jtr = DVector::<f64>::zeros(n);
    let mut total = 0.0;
    let mut x = params.to_vec();
    let (mut r, mut rp, mut rm) = (Vec::new(), Vec::new(), Vec::new());
    for g in 0..problem.group_count() {
        let idx = problem.group_parameters(g);
        problem.group_residuals(g, &x, &mut r);
        total += r.iter().map(|v| v * v).sum::<f64>();
        let m = r.len();
        let mut jac = DMatrix::<f64>::zeros(m, idx.len());
        for (col, &p) in idx.iter().enumerate() {
            let h = (x[p].abs() * RELATIVE_STEP).max(MIN_STEP);
            let orig = x[p];
            x[p] = orig + h;
            problem.group_residuals(g, &x, &mut rp);
            x[p] = orig - h;
            problem.group_residuals(g, &x, &mut rm);
            x[p] = orig;
            for row in 0..m.min(rp.len()).min(rm.len()) {
                jac[(row, col)] = (rp[row] - rm[row]) / (2.0 * h);
            }
        }
        let rv = DVector::from_column_slice(&r);
        let local_jtj = jac.transpose() * &jac;
        let local_jtr = jac.transpose() * rv;
        for (a, &pa) in idx.iter().enumerate() {
            jtr[pa] += local_jtr[a];
            for (b, &pb) in idx.iter().enumerate() {
                jtj[(pa, pb)] += local_jtj[(a, b)];
            }
        }
    }
    (jtj, jtr, total)
}

/// Minimizes the sum of squared residuals from `params` (updated in place).
pub(crate) fn minimize(problem: &impl Problem, params: &mut [f64], settings: LmSettings) -> LmReport {
    let n = problem.parameter_count();
    let mut lambda = INITIAL_LAMBDA;
    let mut current = cost(problem, params);
    let mut iterations = 0;
    while iterations < settings.max_iterations {
        iterations += 1;
        let (jtj, jtr, _) = normal_equations(problem, params);
        let mut accepted = false;
        while lambda < MAX_LAMBDA {
            let mut a = jtj.clone();
            for i in 0..n {
                // Marquardt's scaling; a free parameter no group touches keeps a unit diagonal.
                let d = jtj[(i, i)];
                a[(i, i)] += lambda * if d > 0.0 { d } else { 1.0 };
            }
            let Some(chol) = a.cholesky() else {
                lambda *= LAMBDA_FACTOR;
                continue;
            };
            let delta = chol.solve(&(-&jtr));
            let trial: Vec<f64> = params.iter().zip(delta.iter()).map(|(p, d)| p + d).collect();
            let trial_cost = cost(problem, &trial);
            if trial_cost.is_finite() && trial_cost < current {
                let improvement = (current - trial_cost) / current.max(f64::MIN_POSITIVE);
                params.copy_from_slice(&trial);
                current = trial_cost;
                lambda = (lambda / LAMBDA_FACTOR).max(1e-12);
                accepted = true;
                if improvement < settings.relative_cost_tolerance {
                    return LmReport { cost: current, iterations };
                }
                break;
            }
            lambda *= LAMBDA_FACTOR;
        }
        if !accepted {
            break;
        }
    }
    LmReport { cost: current, iterations }
}
