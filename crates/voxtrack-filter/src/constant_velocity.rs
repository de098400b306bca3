//! Constant-velocity process model over `n` generalized positions.

use crate::FilterError;
use crate::model::ProcessModel;
use nalgebra::{DMatrix, DVector};

/// What the control input `u` (length `n`) of [`ConstantVelocity`] means.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ControlInput {
    /// `u` is an acceleration held over the step: `p' = p + v dt + ½ u dt²`,
    /// `v' = v + u dt` (units of position / s²).
    #[default]
    Acceleration,
    /// `u` is a position offset added after the constant-velocity step: `p' = p + v dt + u`,
    /// `v' = v` (units of position). Suits a recognizer that proposes "the next pose minus the
    /// inertial guess"; the velocity is left to the measurements to correct.
    PositionOffset,
}

/// Constant-velocity dynamics for `n` positions (angles, metres, …).
///
/// State layout: `x = [p_0 … p_{n−1}, v_0 … v_{n−1}]` (all positions, then all velocities:
/// for the body, 43 joint values then their 43 rates). `f(x) = [p + v dt, v]` plus the
/// control term of [`ControlInput`]; `A = [[I, dt I], [0, I]]`.
///
/// Process noise: continuous white-noise acceleration of spectral density `q_i` per
/// coordinate (units position² / s³), discretized exactly:
/// `Q_i(dt) = q_i [[dt³/3, dt²/2], [dt²/2, dt]]`. Rule of thumb: over one step the velocity
/// gets a random change of standard deviation `sqrt(q_i dt)`, so
/// `q_i ≈ (typical unmodelled velocity change per second)² / 1 s`.
#[derive(Debug, Clone, PartialEq)]
pub struct ConstantVelocity {
    accel_noise_density: Vec<f64>,
    control: ControlInput,
}

impl ConstantVelocity {
    /// `positions` coordinates sharing the acceleration noise density `q` (≥ 0, finite).
    pub fn new(positions: usize, accel_noise_density: f64) -> Result<Self, FilterError> {
        Self::with_noise_densities(vec![accel_noise_density; positions])
    }

    /// One acceleration noise density per coordinate (each ≥ 0 and finite; at least one
    /// coordinate).
    pub fn with_noise_densities(accel_noise_density: Vec<f64>) -> Result<Self, FilterError> {
        if accel_noise_density.is_empty() {
            return Err(FilterError::DimensionMismatch {
                what: "constant-velocity positions (must be non-empty)",
                expected: 1,
                actual: 0,
            });
        }
        for &q in &accel_noise_density {
            if !(q.is_finite() && q >= 0.0) {
                return Err(FilterError::InvalidParameter {
                    field: "accel_noise_density",
                    requirement: "finite and >= 0",
                    value: q,
                });
            }
        }
        Ok(Self { accel_noise_density, control: ControlInput::default() })
    }

    /// Same model with control input meaning `control`.
    pub fn with_control(mut self, control: ControlInput) -> Self {
        self.control = control;
        self
    }

    /// Number of positions `n` (the state has `2n` entries).
    pub fn positions(&self) -> usize {
        self.accel_noise_density.len()
    }

    /// Meaning of the control input.
    pub fn control(&self) -> ControlInput {
        self.control
    }

    /// Acceleration noise density per coordinate.
    pub fn accel_noise_densities(&self) -> &[f64] {
        &self.accel_noise_density
    }
}

impl ProcessModel for ConstantVelocity {
    fn state_dim(&self) -> usize {
        2 * self.positions()
    }

    fn control_dim(&self) -> usize {
        self.positions()
    }

    fn predict(&self, x: &DVector<f64>, u: Option<&DVector<f64>>, dt_secs: f64) -> DVector<f64> {
        let n = self.positions();
        let mut out = x.clone();
        for i in 0..n.min(x.len().saturating_sub(n)) {
            let ui = u.and_then(|u| u.get(i).copied()).unwrap_or(0.0);
            let (p, v) = (x[i], x[n + i]);
            match self.control {
                ControlInput::Acceleration => {
                    out[i] = p + v * dt_secs + 0.5 * ui * dt_secs * dt_secs;
                    out[n + i] = v + ui * dt_secs;
                }
                ControlInput::PositionOffset => {
                    out[i] = p + v * dt_secs + ui;
                }
            }
        }
        out
    }

    fn jacobian(&self, _x: &DVector<f64>, _u: Option<&DVector<f64>>, dt_secs: f64) -> DMatrix<f64> {
        let n = self.positions();
        let mut a = DMatrix::identity(2 * n, 2 * n);
        for i in 0..n {
            a[(i, n + i)] = dt_secs;
        }
        a
    }

    fn process_noise(&self, _x: &DVector<f64>, dt_secs: f64) -> DMatrix<f64> {
        let n = self.positions();
        let dt2 = dt_secs * dt_secs;
        let mut q = DMatrix::zeros(2 * n, 2 * n);
        for (i, &qi) in self.accel_noise_density.iter().enumerate() {
            q[(i, i)] = qi * dt2 * dt_secs / 3.0;
            q[(i, n + i)] = qi * dt2 / 2.0;
            q[(n + i, i)] = qi * dt2 / 2.0;
            q[(n + i, n + i)] = qi * dt_secs;
        }
        q
    }

    /// Block form of `A P Aᵀ + Q`, `O(n²)` instead of two dense `(2n)³` products:
    /// with `P = [[Ppp, Ppv], [Pvp, Pvv]]`,
    /// `A P Aᵀ = [[Ppp + dt (Ppv + Pvp) + dt² Pvv, Ppv + dt Pvv], [Pvp + dt Pvv, Pvv]]`.
    fn propagate_covariance(
        &self,
        x: &DVector<f64>,
        _u: Option<&DVector<f64>>,
        dt_secs: f64,
        p: &DMatrix<f64>,
    ) -> DMatrix<f64> {
        let n = self.positions();
        let mut out = p.clone();
        if p.nrows() == 2 * n && p.ncols() == 2 * n {
            let dt = dt_secs;
            for j in 0..n {
                for i in 0..n {
                    let ppv = p[(i, n + j)];
                    let pvp = p[(n + i, j)];
                    let pvv = p[(n + i, n + j)];
                    out[(i, j)] = p[(i, j)] + dt * (ppv + pvp) + dt * dt * pvv;
                    out[(i, n + j)] = ppv + dt * pvv;
                    out[(n + i, j)] = pvp + dt * pvv;
                }
            }
            out += self.process_noise(x, dt_secs);
        }
        out
    }
}
