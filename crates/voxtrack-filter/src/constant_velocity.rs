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
///
/// Optional velocity damping ([`ConstantVelocity::with_velocity_damping`], rate `c` in 1/s,
/// default 0): the velocity decays as `e^{−c t}` between measurements (an
/// Ornstein–Uhlenbeck velocity), so a prediction over a long step does not extrapolate a
/// noisy velocity in full: with `a = e^{−c dt}` and `g = (1 − a) / c`,
/// `f(x) = [p + g v, a v]`, `A = [[I, g I], [0, a I]]`, and `Q` is the exact discretization
/// of white acceleration noise through these dynamics (see [`ConstantVelocity::process_noise`]).
/// With `c = 0` all of this is the constant-velocity model above.
#[derive(Debug, Clone, PartialEq)]
pub struct ConstantVelocity {
    accel_noise_density: Vec<f64>,
    control: ControlInput,
    damping_per_s: f64,
}

/// Below this `c · dt` the damped `Q` blocks come from their Taylor series (the closed forms
/// cancel catastrophically as `c → 0`; the series' truncation error is below 1e-9 relative).
const SMALL_DAMPING_STEP: f64 = 1e-2;

/// The damped step's coefficients `(a, g, qpp, qpv, qvv)` per unit noise density:
/// `a = e^{−c dt}`, `g = (1 − a) / c` (`dt` at `c = 0`), and the exact `Q` blocks of an
/// Ornstein–Uhlenbeck velocity integrated into the position, `qvv = (1 − a²) / 2c`,
/// `qpv = ((1 − a) − (1 − a²) / 2) / c²`, `qpp = (dt − 2 (1 − a) / c + (1 − a²) / 2c) / c²`.
fn damped_coefficients(c: f64, dt: f64) -> (f64, f64, f64, f64, f64) {
    let x = c * dt;
    let a = (-x).exp();
    let g = if c > 0.0 { -(-x).exp_m1() / c } else { dt };
    if x < SMALL_DAMPING_STEP {
        // Series in x = c dt (exact constant-velocity terms at c = 0).
        let dt2 = dt * dt;
        let qpp = dt2 * dt * (1.0 / 3.0 - x / 4.0 + 7.0 * x * x / 60.0 - x * x * x / 24.0);
        let qpv = dt2 * (0.5 - x / 2.0 + 7.0 * x * x / 24.0 - x * x * x / 8.0);
        let qvv = dt * (1.0 - x + 2.0 * x * x / 3.0 - x * x * x / 3.0);
        return (a, g, qpp, qpv, qvv);
    }
    let one_a = -(-x).exp_m1();
    let one_a2 = -(-2.0 * x).exp_m1();
    let qvv = one_a2 / (2.0 * c);
    let qpv = (one_a - 0.5 * one_a2) / (c * c);
    let qpp = (dt - 2.0 * one_a / c + one_a2 / (2.0 * c)) / (c * c);
    (a, g, qpp, qpv, qvv)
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
        Ok(Self { accel_noise_density, control: ControlInput::default(), damping_per_s: 0.0 })
    }

    /// Same model with the velocity decaying at rate `damping_per_s` (1/s, finite, ≥ 0; 0 is
    /// constant velocity).
    pub fn with_velocity_damping(mut self, damping_per_s: f64) -> Result<Self, FilterError> {
        if !(damping_per_s.is_finite() && damping_per_s >= 0.0) {
            return Err(FilterError::InvalidParameter {
                field: "damping_per_s",
                requirement: "finite and >= 0",
                value: damping_per_s,
            });
        }
        self.damping_per_s = damping_per_s;
        Ok(self)
    }

    /// The velocity damping rate (1/s).
    pub fn velocity_damping(&self) -> f64 {
        self.damping_per_s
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
        let (a, g, ..) = damped_coefficients(self.damping_per_s, dt_secs);
        let mut out = x.clone();
        for i in 0..n.min(x.len().saturating_sub(n)) {
            let ui = u.and_then(|u| u.get(i).copied()).unwrap_or(0.0);
            let (p, v) = (x[i], x[n + i]);
            match self.control {
                ControlInput::Acceleration => {
                    out[i] = p + v * g + 0.5 * ui * dt_secs * dt_secs;
                    out[n + i] = a * v + ui * dt_secs;
                }
                ControlInput::PositionOffset => {
                    out[i] = p + v * g + ui;
                    out[n + i] = a * v;
                }
            }
        }
        out
    }

    fn jacobian(&self, _x: &DVector<f64>, _u: Option<&DVector<f64>>, dt_secs: f64) -> DMatrix<f64> {
        let n = self.positions();
        let (decay, g, ..) = damped_coefficients(self.damping_per_s, dt_secs);
        let mut a = DMatrix::identity(2 * n, 2 * n);
        for i in 0..n {
            a[(i, n + i)] = g;
            a[(n + i, n + i)] = decay;
        }
        a
    }

    /// `Q_i(dt) = q_i [[dt³/3, dt²/2], [dt²/2, dt]]` without damping; with damping `c` the
    /// exact blocks of [`ConstantVelocity`]'s Ornstein–Uhlenbeck velocity (which tend to these
    /// as `c → 0`).
    fn process_noise(&self, _x: &DVector<f64>, dt_secs: f64) -> DMatrix<f64> {
        let n = self.positions();
        let (_, _, qpp, qpv, qvv) = damped_coefficients(self.damping_per_s, dt_secs);
        let mut q = DMatrix::zeros(2 * n, 2 * n);
        for (i, &qi) in self.accel_noise_density.iter().enumerate() {
            q[(i, i)] = qi * qpp;
            q[(i, n + i)] = qi * qpv;
            q[(n + i, i)] = qi * qpv;
            q[(n + i, n + i)] = qi * qvv;
        }
        q
    }

    /// Block form of `A P Aᵀ + Q`, `O(n²)` instead of two dense `(2n)³` products:
    /// with `P = [[Ppp, Ppv], [Pvp, Pvv]]` and `A = [[I, g I], [0, a I]]`,
    /// `A P Aᵀ = [[Ppp + g (Ppv + Pvp) + g² Pvv, a (Ppv + g Pvv)], [a (Pvp + g Pvv), a² Pvv]]`
    /// (`g = dt`, `a = 1` without damping).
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
            let (a, g, ..) = damped_coefficients(self.damping_per_s, dt_secs);
            for j in 0..n {
                for i in 0..n {
                    let ppv = p[(i, n + j)];
                    let pvp = p[(n + i, j)];
                    let pvv = p[(n + i, n + j)];
                    out[(i, j)] = p[(i, j)] + g * (ppv + pvp) + g * g * pvv;
                    out[(i, n + j)] = a * (ppv + g * pvv);
                    out[(n + i, j)] = a * (pvp + g * pvv);
                    out[(n + i, n + j)] = a * a * pvv;
                }
            }
            out += self.process_noise(x, dt_secs);
        }
        out
    }
}
