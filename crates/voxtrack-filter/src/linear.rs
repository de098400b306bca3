//! Linear models: `f(x, u) = F x + B u` and `h(x) = H x`. With both, the filter is exactly a
//! Kalman filter. [`LinearMeasurement::selecting`] is the "fitted pose corrects the filter"
//! measurement: it observes chosen state entries directly.

use crate::FilterError;
use crate::model::{MeasurementLinearization, MeasurementModel, ProcessModel};
use nalgebra::{DMatrix, DVector};

fn check_square(what: &'static str, m: &DMatrix<f64>, n: usize) -> Result<(), FilterError> {
    for actual in [m.nrows(), m.ncols()] {
        if actual != n {
            return Err(FilterError::DimensionMismatch { what, expected: n, actual });
        }
    }
    Ok(())
}

fn check_finite(what: &'static str, m: &DMatrix<f64>) -> Result<(), FilterError> {
    match m.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(FilterError::NonFinite { what, index, value: m.as_slice()[index] }),
        None => Ok(()),
    }
}

/// `x' = F x + B u + w`, `w ~ N(0, Q)`; `F`, `B`, `Q` fixed (they do not depend on `dt`).
#[derive(Debug, Clone, PartialEq)]
pub struct LinearProcess {
    f: DMatrix<f64>,
    b: Option<DMatrix<f64>>,
    q: DMatrix<f64>,
}

impl LinearProcess {
    /// Transition `f` (n × n), optional control matrix `b` (n × control_dim), noise `q` (n × n).
    pub fn new(f: DMatrix<f64>, b: Option<DMatrix<f64>>, q: DMatrix<f64>) -> Result<Self, FilterError> {
        let n = f.nrows();
        check_square("linear process F", &f, n)?;
        check_square("linear process Q", &q, n)?;
        check_finite("linear process F", &f)?;
        check_finite("linear process Q", &q)?;
        if let Some(b) = &b {
            if b.nrows() != n {
                return Err(FilterError::DimensionMismatch {
                    what: "linear process B rows",
                    expected: n,
                    actual: b.nrows(),
                });
            }
            check_finite("linear process B", b)?;
        }
        Ok(Self { f, b, q })
    }
}

impl ProcessModel for LinearProcess {
    fn state_dim(&self) -> usize {
        self.f.nrows()
    }

    fn control_dim(&self) -> usize {
        self.b.as_ref().map_or(0, |b| b.ncols())
    }

    fn predict(&self, x: &DVector<f64>, u: Option<&DVector<f64>>, _dt_secs: f64) -> DVector<f64> {
        let mut out = &self.f * x;
        if let (Some(b), Some(u)) = (&self.b, u) {
            out += b * u;
        }
        out
    }

    fn jacobian(&self, _x: &DVector<f64>, _u: Option<&DVector<f64>>, _dt_secs: f64) -> DMatrix<f64> {
        self.f.clone()
    }

    fn process_noise(&self, _x: &DVector<f64>, _dt_secs: f64) -> DMatrix<f64> {
        self.q.clone()
    }
}

/// `z = H x + v`, `v ~ N(0, R)`, split into blocks of the given sizes.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearMeasurement {
    h: DMatrix<f64>,
    r: DMatrix<f64>,
    block_dims: Vec<usize>,
    /// Rows whose residual is an angle difference, wrapped to (−π, π].
    angle_rows: Vec<usize>,
}

impl LinearMeasurement {
    /// `h` (m × n), `r` (m × m), `block_dims` summing to m (each ≥ 1).
    pub fn new(h: DMatrix<f64>, r: DMatrix<f64>, block_dims: Vec<usize>) -> Result<Self, FilterError> {
        let m = h.nrows();
        check_square("linear measurement R", &r, m)?;
        check_finite("linear measurement H", &h)?;
        check_finite("linear measurement R", &r)?;
        let total: usize = block_dims.iter().sum();
        if total != m || block_dims.contains(&0) {
            return Err(FilterError::DimensionMismatch {
                what: "linear measurement block_dims sum (each block >= 1)",
                expected: m,
                actual: total,
            });
        }
        Ok(Self { h, r, block_dims, angle_rows: Vec::new() })
    }

    /// Observe state entries `indices` directly (row `i` of `H` picks `x[indices[i]]`), with
    /// independent noise variances `variances` (one per index, > 0).
    pub fn selecting(
        state_dim: usize,
        indices: &[usize],
        variances: &[f64],
        block_dims: Vec<usize>,
    ) -> Result<Self, FilterError> {
        if variances.len() != indices.len() {
            return Err(FilterError::DimensionMismatch {
                what: "selection variances (one per index)",
                expected: indices.len(),
                actual: variances.len(),
            });
        }
        let mut h = DMatrix::zeros(indices.len(), state_dim);
        for (row, &col) in indices.iter().enumerate() {
            if col >= state_dim {
                return Err(FilterError::DimensionMismatch {
                    what: "selection index (must be < state_dim)",
                    expected: state_dim,
                    actual: col,
                });
            }
            h[(row, col)] = 1.0;
        }
        for &v in variances {
            if !(v.is_finite() && v > 0.0) {
                return Err(FilterError::InvalidParameter {
                    field: "selection variance",
                    requirement: "finite and > 0",
                    value: v,
                });
            }
        }
        let r = DMatrix::from_diagonal(&DVector::from_column_slice(variances));
        Self::new(h, r, block_dims)
    }

    /// `H`.
    pub fn observation_matrix(&self) -> &DMatrix<f64> {
        &self.h
    }

    /// Treat measurement rows `rows` as angles: their innovation `z − ẑ` is wrapped to
    /// (−π, π], so a fitted yaw that jumped by 2π (re-initialization) is not an outlier.
    pub fn with_angle_rows(mut self, rows: Vec<usize>) -> Result<Self, FilterError> {
        if let Some(&bad) = rows.iter().find(|&&r| r >= self.h.nrows()) {
            return Err(FilterError::DimensionMismatch {
                what: "angle row (must be < measurement rows)",
                expected: self.h.nrows(),
                actual: bad,
            });
        }
        self.angle_rows = rows;
        Ok(self)
    }

    /// `R`.
    pub fn noise_covariance(&self) -> &DMatrix<f64> {
        &self.r
    }
}

impl MeasurementModel for LinearMeasurement {
    fn state_dim(&self) -> usize {
        self.h.ncols()
    }

    fn block_dims(&self) -> &[usize] {
        &self.block_dims
    }

    fn measure(&self, x: &DVector<f64>) -> DVector<f64> {
        &self.h * x
    }

    fn jacobian(&self, _x: &DVector<f64>) -> DMatrix<f64> {
        self.h.clone()
    }

    fn linearize(&self, x: &DVector<f64>) -> MeasurementLinearization {
        MeasurementLinearization { predicted: &self.h * x, jacobian: self.h.clone() }
    }

    fn residual(&self, z: &DVector<f64>, predicted: &DVector<f64>) -> DVector<f64> {
        let mut y = z - predicted;
        for &row in &self.angle_rows {
            if let Some(v) = y.get_mut(row) {
                *v = wrap_angle_rad(*v);
            }
        }
        y
    }

    fn noise(&self, _x: &DVector<f64>) -> DMatrix<f64> {
        self.r.clone()
    }
}

/// `angle_rad` wrapped to (−π, π].
pub fn wrap_angle_rad(angle_rad: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    let wrapped = angle_rad - tau * (angle_rad / tau).round();
    if wrapped <= -std::f64::consts::PI { wrapped + tau } else { wrapped }
}
