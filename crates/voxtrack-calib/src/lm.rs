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

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use proptest::prelude::*;

    /// Residual groups over overlapping parameter subsets: group g uses parameters g and g+1
    /// (and the shared parameter 0), with smooth nonlinear residuals.
    struct Chain {
        n: usize,
    }

    impl Problem for Chain {
        fn parameter_count(&self) -> usize {
            self.n
        }
        fn group_count(&self) -> usize {
            self.n - 1
        }
        fn group_parameters(&self, group: usize) -> Vec<usize> {
            let mut v = vec![0, group, group + 1];
            v.sort_unstable();
            v.dedup();
            v
        }
        fn group_residuals(&self, group: usize, p: &[f64], out: &mut Vec<f64>) {
            out.clear();
            let (a, b, s) = (p[group], p[group + 1], p[0]);
            out.push((a * b).sin() + s * s - 0.3);
            out.push(a - 2.0 * b + (s * a).cos());
        }
    }

    /// Plain reference: the full residual vector and a dense central-difference Jacobian.
    fn dense_normal_equations(problem: &Chain, x: &[f64]) -> (DMatrix<f64>, DVector<f64>) {
        let all = |x: &[f64]| {
            let mut r = Vec::new();
            let mut out = Vec::new();
            for g in 0..problem.group_count() {
                problem.group_residuals(g, x, &mut r);
                out.extend_from_slice(&r);
            }
            DVector::from_vec(out)
        };
        let r0 = all(x);
        let mut j = DMatrix::zeros(r0.len(), x.len());
        for p in 0..x.len() {
            let h = (x[p].abs() * RELATIVE_STEP).max(MIN_STEP);
            let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
            xp[p] += h;
            xm[p] -= h;
            j.set_column(p, &((all(&xp) - all(&xm)) / (2.0 * h)));
        }
        (j.transpose() * &j, j.transpose() * r0)
    }

    proptest! {
        #[test]
        fn grouped_normal_equations_match_the_dense_reference(x in prop::collection::vec(-2.0f64..2.0, 5)) {
            let problem = Chain { n: 5 };
            let (jtj, jtr, _) = normal_equations(&problem, &x);
            let (djtj, djtr) = dense_normal_equations(&problem, &x);
            prop_assert!((jtj - djtj).abs().max() < 1e-6);
            prop_assert!((jtr - djtr).abs().max() < 1e-6);
        }
    }

    #[test]
    fn minimize_reaches_a_zero_residual() {
        // Rosenbrock as residuals: (1 − a, 10 (b − a²)), minimum 0 at (1, 1).
        struct Rosenbrock;
        impl Problem for Rosenbrock {
            fn parameter_count(&self) -> usize {
                2
            }
            fn group_count(&self) -> usize {
                1
            }
            fn group_parameters(&self, _: usize) -> Vec<usize> {
                vec![0, 1]
            }
            fn group_residuals(&self, _: usize, p: &[f64], out: &mut Vec<f64>) {
                out.clear();
                out.push(1.0 - p[0]);
                out.push(10.0 * (p[1] - p[0] * p[0]));
            }
        }
        let mut x = [-1.2, 1.0];
        let report = minimize(&Rosenbrock, &mut x, LmSettings::default());
        assert!(report.cost < 1e-12, "{report:?}");
        assert!((x[0] - 1.0).abs() < 1e-5 && (x[1] - 1.0).abs() < 1e-5, "{x:?}");
    }
}
