//! The two model traits the filter works through, and finite-difference Jacobians.

use nalgebra::{DMatrix, DVector};

/// Relative step of the central finite differences: the cube root of machine epsilon
/// balances truncation error (∝ h²) against rounding error (∝ ε / h).
pub const FINITE_DIFFERENCE_REL_STEP: f64 = 6.055_454_452_393_343e-6; // f64::EPSILON.cbrt()

/// Step used for coordinate `value`: relative to its magnitude, but at least the relative step
/// itself so that coordinates at zero are still perturbed.
fn finite_difference_step(value: f64) -> f64 {
    FINITE_DIFFERENCE_REL_STEP * value.abs().max(1.0)
}

/// Process (dynamics) model: the `f`, `A` and `Q` of eqs. 2.8–2.12 / 5.1–5.2.
///
/// `x_k = f(x_{k−1}, u_k) + w`, `w ~ N(0, Q(dt))`; the noise enters additively (`W = I`,
/// as the thesis notes is usual, §2.5).
pub trait ProcessModel {
    /// Length of the state vector `x`.
    fn state_dim(&self) -> usize;

    /// Length of the control vector `u`; 0 for a model without control. The filter passes
    /// `None` for "no control this step", which a model must treat as a zero control.
    fn control_dim(&self) -> usize {
        0
    }

    /// `f(x, u, 0)`: the state after `dt_secs` (eq. 2.9). Must return `state_dim()` values.
    fn predict(&self, x: &DVector<f64>, u: Option<&DVector<f64>>, dt_secs: f64) -> DVector<f64>;

    /// `A = ∂f/∂x` at `(x, u)` (eq. 2.11), `state_dim() × state_dim()`.
    ///
    /// The default is central finite differences ([`numerical_process_jacobian`]); models
    /// should override it with the analytic form when they have one.
    fn jacobian(&self, x: &DVector<f64>, u: Option<&DVector<f64>>, dt_secs: f64) -> DMatrix<f64> {
        numerical_process_jacobian(self, x, u, dt_secs)
    }

    /// Process noise covariance `Q(dt)` at `x`, `state_dim() × state_dim()`, symmetric PSD.
    fn process_noise(&self, x: &DVector<f64>, dt_secs: f64) -> DMatrix<f64>;

    /// `A P Aᵀ + Q` (eq. 2.22), with `A` evaluated at the prior state `x`.
    ///
    /// The default forms the dense product; a model with a structured `A` (e.g. the
    /// constant-velocity block form) may override it with a cheaper exact equivalent.
    fn propagate_covariance(
        &self,
        x: &DVector<f64>,
        u: Option<&DVector<f64>>,
        dt_secs: f64,
        p: &DMatrix<f64>,
    ) -> DMatrix<f64> {
        let a = self.jacobian(x, u, dt_secs);
        let mut out = &a * p * a.transpose();
        out += self.process_noise(x, dt_secs);
        out
    }
}

/// `h(x)` and its Jacobian `H`, computed together (forward kinematics gives both in one pass).
#[derive(Debug, Clone, PartialEq)]
pub struct MeasurementLinearization {
    /// `ẑ = h(x)` (eq. 2.14), `measurement_dim()` values.
    pub predicted: DVector<f64>,
    /// `H = ∂h/∂x` (eq. 2.16), `measurement_dim() × state_dim()`.
    pub jacobian: DMatrix<f64>,
}

/// Measurement model: the `h`, `H` and `R` of eqs. 2.13–2.16.
///
/// The measurement vector is a concatenation of **blocks** (e.g. left hand xyz, right hand
/// xyz, head xyz). A block is the unit of presence (a hand not seen this frame), of gating,
/// and of adaptive trust. The noise enters additively (`V = I`).
pub trait MeasurementModel {
    /// Length of the state vector `x` this model reads.
    fn state_dim(&self) -> usize;

    /// Size of each block, in order; the measurement vector is the blocks concatenated.
    fn block_dims(&self) -> &[usize];

    /// Total measurement length: the sum of [`block_dims`](Self::block_dims).
    fn measurement_dim(&self) -> usize {
        self.block_dims().iter().sum()
    }

    /// `h(x, 0)` (eq. 2.14): the expected measurement, `measurement_dim()` values.
    fn measure(&self, x: &DVector<f64>) -> DVector<f64>;

    /// `H = ∂h/∂x` at `x` (eq. 2.16). Default: central finite differences
    /// ([`numerical_measurement_jacobian`]); override with the analytic form when available.
    fn jacobian(&self, x: &DVector<f64>) -> DMatrix<f64> {
        numerical_measurement_jacobian(self, x)
    }

    /// `h(x)` and `H(x)` together. The default calls [`measure`](Self::measure) and
    /// [`jacobian`](Self::jacobian); override it when both share work.
    fn linearize(&self, x: &DVector<f64>) -> MeasurementLinearization {
        MeasurementLinearization { predicted: self.measure(x), jacobian: self.jacobian(x) }
    }

    /// Measurement noise covariance `R` at `x`, `measurement_dim()` square, symmetric PSD.
    /// Correlations between blocks are allowed; rows of missing blocks are dropped.
    fn noise(&self, x: &DVector<f64>) -> DMatrix<f64>;

    /// Innovation `z − ẑ`. Override for measurements on a manifold (e.g. wrap angles).
    fn residual(&self, z: &DVector<f64>, predicted: &DVector<f64>) -> DVector<f64> {
        z - predicted
    }
}

/// Central finite-difference `∂f/∂x` of a process model at `(x, u, dt_secs)`.
///
/// Column `j` is `(f(x + h e_j) − f(x − h e_j)) / 2h` with
/// `h = FINITE_DIFFERENCE_REL_STEP · max(1, |x_j|)`. Costs `2 · state_dim()` calls of `f`.
pub fn numerical_process_jacobian<M: ProcessModel + ?Sized>(
    model: &M,
    x: &DVector<f64>,
    u: Option<&DVector<f64>>,
    dt_secs: f64,
) -> DMatrix<f64> {
    central_difference(x, |xp| model.predict(xp, u, dt_secs))
}

/// Central finite-difference `∂h/∂x` of a measurement model at `x` (same step rule as
/// [`numerical_process_jacobian`]).
pub fn numerical_measurement_jacobian<M: MeasurementModel + ?Sized>(
    model: &M,
    x: &DVector<f64>,
) -> DMatrix<f64> {
    central_difference(x, |xp| model.measure(xp))
}

fn central_difference(x: &DVector<f64>, mut func: impl FnMut(&DVector<f64>) -> DVector<f64>) -> DMatrix<f64> {
    let n = x.len();
    let mut xp = x.clone();
    let mut columns: Vec<DVector<f64>> = Vec::with_capacity(n);
    for j in 0..n {
        let step = finite_difference_step(x[j]);
        xp[j] = x[j] + step;
        let plus = func(&xp);
        xp[j] = x[j] - step;
        let minus = func(&xp);
        xp[j] = x[j];
        columns.push((plus - minus) / (2.0 * step));
    }
    let rows = columns.first().map_or(0, |c| c.len());
    let mut jac = DMatrix::zeros(rows, n);
    for (j, col) in columns.iter().enumerate() {
        if col.len() == rows {
            jac.set_column(j, col);
        }
    }
    jac
}
