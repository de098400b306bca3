//! Extended Kalman filter for motion prediction (thesis §2.5, §5.1; eqs. 2.8–2.23, 5.1–5.5).
//!
//! The filter knows nothing of skeletons: it works through two traits.
//! - [`ProcessModel`]: `f(x, u, dt)`, its Jacobian `A` (analytic, or the finite-difference
//!   default), process noise `Q(dt)`. [`ConstantVelocity`] is the generic one
//!   (`x = [positions, velocities]`, control `u` as an acceleration or a position offset);
//!   [`LinearProcess`] is `F x + B u`.
//! - [`MeasurementModel`]: `h(x)`, its Jacobian `H` (analytic or finite differences), noise
//!   `R`, and the split of the measurement into **blocks** (e.g. left hand, right hand, head,
//!   3 rows each). [`LinearMeasurement`] is `H x` (with [`LinearMeasurement::selecting`] for
//!   a fitted pose observing the state directly).
//!
//! Entry point: [`ExtendedKalmanFilter`] with [`predict`](ExtendedKalmanFilter::predict) and
//! [`update`](ExtendedKalmanFilter::update) / [`update_scaled`](ExtendedKalmanFilter::update_scaled),
//! which take a per-block presence mask (a hand not seen this frame), gate each present
//! block by its Mahalanobis distance, and return an [`UpdateReport`]. [`AdaptiveTrust`]
//! turns the reports into per-block `R` scales (§3.2: sources that predict well gain weight).
//!
//! # Conventions
//! - `f64` throughout, `nalgebra::DVector` / `DMatrix` (dynamic sizes measured faster than
//!   fixed sizes at 80 states / 40 measurements; see `shared/docs/CRATES.md`).
//! - Time steps in seconds (`dt_secs`); the models fix the units of the state.
//! - Noise is additive (`W = V = I` in eqs. 2.10, 2.15, as §2.5 notes is usual).
//! - `A` is evaluated at the previous estimate, `H` at the prediction (eqs. 2.11, 2.16).
//! - Covariance update in Joseph form, `P = (I − K H) P⁻ (I − K H)ᵀ + K R Kᵀ`, equal to
//!   eq. 5.5 for the optimal gain but positive semi-definite by construction; `P` is then
//!   symmetrized and, if its Cholesky fails, its eigenvalues are floored (Cholesky check after
//!   each update by default, see [`PositiveDefiniteCheck`]).
//! - `S` is solved by Cholesky; if that fails, or its pivots span more than 1e10 (numerically
//!   singular `S`), by the symmetric eigen decomposition with eigenvalues floored at
//!   `1e-10 · λ_max`
//!   ([`SolveMethod`] in the report says which).
//! - Gating: a block of size `d` is rejected when `yᵀ S_b⁻¹ y` exceeds the chi-square `d`
//!   quantile of [`EkfConfig::gate_probability`] (default [`DEFAULT_GATE_PROBABILITY`] = 99.7 %,
//!   so ≈ 0.3 % of consistent blocks are rejected). `S_b` is the block's marginal innovation
//!   covariance. Accepted blocks are then fused jointly (cross-correlations kept).
//! - Missing blocks: their rows are dropped from `H`, `R`, `z` before anything else; with no
//!   block present (or none accepted) the estimate stays the prediction.
//! - Errors, never panics, on bad dimensions, non-finite input or an unrepairable covariance
//!   ([`FilterError`]).
//!
//! # For the body tracker (issue 8)
//! State `[q (43), q̇ (43)]` with [`ConstantVelocity::with_noise_densities`] (angles and root
//! position get their own densities; the control `u` of the recognizer as
//! [`ControlInput::PositionOffset`] or [`ControlInput::Acceleration`], `None` until it exists).
//! Per frame: `predict` → `state()` rows `0..43` are the fit's starting pose → update with the
//! fitted pose ([`LinearMeasurement::selecting`] over the 43 DOFs, one block per DOF or per
//! limb, yaw row wrapped with [`LinearMeasurement::with_angle_rows`]) → update with hands and
//! head (a [`MeasurementModel`] over forward kinematics, blocks `[3, 3, 3]`, `R` from the
//! triangulation covariances stored in the model before the call, `present` = blob seen).
//! [`AdaptiveTrust`] per source gives the `r_scale` of [`ExtendedKalmanFilter::update_scaled`].
//! `examples/body.rs` (feature `body-example`) does all of this on `voxtrack-body`'s model.
//!
//! # Example
//! ```
//! use nalgebra::{DMatrix, DVector};
//! use voxtrack_filter::{ConstantVelocity, EkfConfig, ExtendedKalmanFilter, LinearMeasurement};
//!
//! // One coordinate: state [p, v]; measure p with variance 0.01.
//! let process = ConstantVelocity::new(1, 0.5)?;
//! let sensor = LinearMeasurement::selecting(2, &[0], &[0.01], vec![1])?;
//! let mut ekf = ExtendedKalmanFilter::new(DVector::zeros(2), DMatrix::identity(2, 2), EkfConfig::default())?;
//! for k in 1..=50 {
//!     ekf.predict(&process, None, 0.1)?;
//!     let z = DVector::from_element(1, 0.2 * f64::from(k) * 0.1); // moving at 0.2 /s
//!     ekf.update(&sensor, &z, &[true])?;
//! }
//! assert!((ekf.state()[1] - 0.2).abs() < 0.05);
//! # Ok::<(), voxtrack_filter::FilterError>(())
//! ```

mod adaptive;
mod chi2;
mod constant_velocity;
mod ekf;
mod error;
mod linalg;
mod linear;
mod model;

pub use adaptive::{
    AdaptiveTrust, AdaptiveTrustConfig, DEFAULT_MAX_R_SCALE, DEFAULT_MIN_R_SCALE,
    DEFAULT_NIS_CAP_PROBABILITY, DEFAULT_TRUST_FORGETTING,
};
pub use chi2::{chi_square_cdf, chi_square_quantile};
pub use constant_velocity::{ConstantVelocity, ControlInput};
pub use ekf::{
    BlockReport, BlockStatus, DEFAULT_COVARIANCE_ABS_EIGEN_FLOOR, DEFAULT_COVARIANCE_REL_EIGEN_FLOOR,
    DEFAULT_GATE_PROBABILITY, DEFAULT_INNOVATION_REL_EIGEN_FLOOR, EkfConfig, ExpectedMeasurement,
    ExtendedKalmanFilter, PositiveDefiniteCheck, PredictReport, UpdateReport,
};
pub use error::FilterError;
pub use linalg::SolveMethod;
pub use linear::{LinearMeasurement, LinearProcess, wrap_angle_rad};
pub use model::{
    FINITE_DIFFERENCE_REL_STEP, MeasurementLinearization, MeasurementModel, ProcessModel,
    numerical_measurement_jacobian, numerical_process_jacobian,
};
