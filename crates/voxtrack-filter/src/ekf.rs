//! The extended Kalman filter: predict (eqs. 5.1–5.2) and a gated Joseph-form update
//! (eqs. 5.3–5.5).

use crate::FilterError;
use crate::chi2::chi_square_quantile;
use crate::linalg::{
    SolveMethod, check_finite_matrix, check_finite_slice, repair_covariance, solve_symmetric,
};
use crate::model::{MeasurementModel, ProcessModel};
use nalgebra::{DMatrix, DVector};

/// Default gate: keep 99.7 % of consistent measurement blocks (the two-sided 3σ mass of a
/// 1-D Gaussian). Thresholds: 8.81 (1-D), 11.62 (2-D), 13.93 (3-D).
pub const DEFAULT_GATE_PROBABILITY: f64 = 0.997;
/// Default relative eigenvalue floor for a covariance being repaired (`λ ≥ 1e-12 · λ_max`).
pub const DEFAULT_COVARIANCE_REL_EIGEN_FLOOR: f64 = 1e-12;
/// Default absolute eigenvalue floor for a covariance being repaired (state units²).
pub const DEFAULT_COVARIANCE_ABS_EIGEN_FLOOR: f64 = 1e-12;
/// Default relative eigenvalue floor when `S` must be solved by the eigen fallback.
pub const DEFAULT_INNOVATION_REL_EIGEN_FLOOR: f64 = 1e-10;

/// When the filter verifies that `P` is positive definite (a Cholesky factorization, `n³/3`
/// multiply-adds: about as much as the rest of a step at 86 states and 9 measurements).
/// Whatever the choice, `P` is symmetrized every step and repaired (eigenvalues floored) when
/// the check fails or a diagonal entry is not positive.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PositiveDefiniteCheck {
    /// After every predict and every update.
    EveryStep,
    /// After every update; after a predict only the diagonal is checked, since `A P Aᵀ + Q`
    /// of a positive definite `P` and a PSD `Q` is positive definite up to rounding, and
    /// the next update repairs any rounding (its `S` includes `R`).
    #[default]
    AfterUpdate,
    /// Only the diagonal (cheapest; the Joseph form keeps `P` PSD in exact arithmetic).
    DiagonalOnly,
}

/// Filter settings. Defaults: gate at [`DEFAULT_GATE_PROBABILITY`], `P` verified positive
/// definite by Cholesky after each update, eigen floors as the `DEFAULT_*` constants.
#[derive(Debug, Clone, PartialEq)]
pub struct EkfConfig {
    /// Mahalanobis gate: a present block whose squared Mahalanobis distance
    /// `yᵀ S_b⁻¹ y` exceeds the chi-square quantile of this probability (degrees of freedom =
    /// block size) is rejected. `None` accepts every present block.
    pub gate_probability: Option<f64>,
    /// When to verify `P` by a Cholesky factorization (and floor its eigenvalues if that
    /// fails).
    pub positive_definite_check: PositiveDefiniteCheck,
    /// Relative eigenvalue floor of a repaired `P`.
    pub covariance_rel_eigen_floor: f64,
    /// Absolute eigenvalue floor of a repaired `P`.
    pub covariance_abs_eigen_floor: f64,
    /// Relative eigenvalue floor of `S` when its Cholesky fails.
    pub innovation_rel_eigen_floor: f64,
}

impl Default for EkfConfig {
    fn default() -> Self {
        Self {
            gate_probability: Some(DEFAULT_GATE_PROBABILITY),
            positive_definite_check: PositiveDefiniteCheck::default(),
            covariance_rel_eigen_floor: DEFAULT_COVARIANCE_REL_EIGEN_FLOOR,
            covariance_abs_eigen_floor: DEFAULT_COVARIANCE_ABS_EIGEN_FLOOR,
            innovation_rel_eigen_floor: DEFAULT_INNOVATION_REL_EIGEN_FLOOR,
        }
    }
}

impl EkfConfig {
    fn validate(&self) -> Result<(), FilterError> {
        if let Some(p) = self.gate_probability
            && !(p > 0.0 && p < 1.0)
        {
            return Err(FilterError::InvalidParameter {
                field: "gate_probability",
                requirement: "in (0, 1)",
                value: p,
            });
        }
        for (field, value) in [
            ("covariance_rel_eigen_floor", self.covariance_rel_eigen_floor),
            ("covariance_abs_eigen_floor", self.covariance_abs_eigen_floor),
            ("innovation_rel_eigen_floor", self.innovation_rel_eigen_floor),
        ] {
            if !(value.is_finite() && value > 0.0 && value < 1.0) {
                return Err(FilterError::InvalidParameter { field, requirement: "finite, in (0, 1)", value });
            }
        }
        Ok(())
    }
}

/// What happened to one measurement block in an update.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BlockStatus {
    /// Not present this frame: its rows were skipped.
    Missing,
    /// Passed the gate (or gating is off) and was used.
    Accepted,
    /// Present but failed the Mahalanobis gate: not used.
    Rejected,
}

/// One block's part of an [`UpdateReport`].
#[derive(Debug, Clone, PartialEq)]
pub struct BlockReport {
    /// Missing, accepted or rejected.
    pub status: BlockStatus,
    /// Block size (rows of the measurement).
    pub dim: usize,
    /// First row of the block in the measurement vector.
    pub offset: usize,
    /// Squared Mahalanobis distance `yᵀ S_b⁻¹ y` of the block's innovation against its
    /// marginal innovation covariance (the normalized innovation squared, NIS); `None` when
    /// missing. Computed with the scaled `R` actually used.
    pub mahalanobis_sq: Option<f64>,
    /// Gate threshold used (chi-square quantile); `None` when gating is off or the block
    /// is missing.
    pub gate_threshold: Option<f64>,
    /// Factor the block's `R` was multiplied by (1 unless adaptive trust scaled it).
    pub r_scale: f64,
}

/// Result of [`ExtendedKalmanFilter::update`].
#[derive(Debug, Clone, PartialEq)]
pub struct UpdateReport {
    /// `z − h(x⁻)` for every row; rows of missing blocks are 0.
    pub innovation: DVector<f64>,
    /// One entry per block, in block order.
    pub blocks: Vec<BlockReport>,
    /// How `S` of the accepted rows was solved; `None` when no block was accepted (then
    /// the state and covariance are unchanged).
    pub solve: Option<SolveMethod>,
    /// Whether `P` needed its eigenvalues floored after the update.
    pub covariance_repaired: bool,
}

impl UpdateReport {
    /// Indices of the accepted blocks, ascending.
    pub fn accepted_blocks(&self) -> Vec<usize> {
        self.blocks_with(BlockStatus::Accepted)
    }

    /// Indices of the rejected (gated-out) blocks, ascending.
    pub fn rejected_blocks(&self) -> Vec<usize> {
        self.blocks_with(BlockStatus::Rejected)
    }

    fn blocks_with(&self, status: BlockStatus) -> Vec<usize> {
        self.blocks.iter().enumerate().filter(|(_, b)| b.status == status).map(|(i, _)| i).collect()
    }
}

/// Use the column-restricted products when at most this fraction of `H`'s columns is
/// non-zero (below it the copies of the restricted matrices cost less than they save).
const ACTIVE_COLUMN_FRACTION: f64 = 0.75;

/// Indices of the non-zero columns of `h`, when few enough to be worth restricting to.
fn active_columns(h: &DMatrix<f64>) -> Option<Vec<usize>> {
    let cols: Vec<usize> = (0..h.ncols()).filter(|&j| h.column(j).iter().any(|v| *v != 0.0)).collect();
    ((cols.len() as f64) <= ACTIVE_COLUMN_FRACTION * h.ncols() as f64).then_some(cols)
}

/// `H X` where `h` holds only the `active` columns of `H` (all columns when `None`).
fn mul_h_x(h: &DMatrix<f64>, x: &DMatrix<f64>, active: Option<&[usize]>) -> DMatrix<f64> {
    match active {
        Some(cols) => h * x.select_rows(cols.iter()),
        None => h * x,
    }
}

/// `X Hᵀ` where `h` holds only the `active` columns of `H` (all columns when `None`).
fn mul_x_ht(x: &DMatrix<f64>, h: &DMatrix<f64>, active: Option<&[usize]>) -> DMatrix<f64> {
    match active {
        Some(cols) => x.select_columns(cols.iter()) * h.transpose(),
        None => x * h.transpose(),
    }
}

/// Result of [`ExtendedKalmanFilter::expected_measurement`].
#[derive(Debug, Clone, PartialEq)]
pub struct ExpectedMeasurement {
    /// `ẑ = h(x)`, all blocks.
    pub predicted: DVector<f64>,
    /// Innovation covariance `S = H P Hᵀ + R` (nominal `R`), all blocks.
    pub covariance: DMatrix<f64>,
}

/// Result of [`ExtendedKalmanFilter::predict`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PredictReport {
    /// Whether `P⁻` needed its eigenvalues floored.
    pub covariance_repaired: bool,
}

/// Extended Kalman filter state: estimate `x` and its covariance `P`.
#[derive(Debug, Clone, PartialEq)]
pub struct ExtendedKalmanFilter {
    x: DVector<f64>,
    p: DMatrix<f64>,
    config: EkfConfig,
    /// `gate_thresholds[d]`: chi-square quantile for `d` degrees of freedom, filled lazily.
    gate_thresholds: Vec<Option<f64>>,
}

fn check_len(what: &'static str, expected: usize, actual: usize) -> Result<(), FilterError> {
    if expected == actual { Ok(()) } else { Err(FilterError::DimensionMismatch { what, expected, actual }) }
}

fn check_finite_vector(what: &'static str, v: &DVector<f64>) -> Result<(), FilterError> {
    check_finite_slice(what, v.as_slice())
}

impl ExtendedKalmanFilter {
    /// A filter starting at estimate `x` with covariance `p` (square, `x.len()`, finite;
    /// it is symmetrized and, if needed, repaired to positive definite).
    pub fn new(x: DVector<f64>, p: DMatrix<f64>, config: EkfConfig) -> Result<Self, FilterError> {
        config.validate()?;
        let mut filter =
            Self { x: DVector::zeros(0), p: DMatrix::zeros(0, 0), config, gate_thresholds: Vec::new() };
        filter.reset(x, p)?;
        Ok(filter)
    }

    /// Replace estimate and covariance (same checks as [`new`](Self::new)); e.g. to
    /// re-initialize after the tracker is lost.
    pub fn reset(&mut self, x: DVector<f64>, mut p: DMatrix<f64>) -> Result<(), FilterError> {
        if x.is_empty() {
            return Err(FilterError::DimensionMismatch {
                what: "state x (must be non-empty)",
                expected: 1,
                actual: 0,
            });
        }
        check_finite_vector("state x", &x)?;
        check_len("covariance P rows", x.len(), p.nrows())?;
        check_len("covariance P columns", x.len(), p.ncols())?;
        repair_covariance(
            "state covariance P",
            &mut p,
            true,
            self.config.covariance_rel_eigen_floor,
            self.config.covariance_abs_eigen_floor,
        )?;
        self.x = x;
        self.p = p;
        Ok(())
    }

    /// Current estimate `x̂`.
    pub fn state(&self) -> &DVector<f64> {
        &self.x
    }

    /// Current covariance `P` (symmetric positive definite).
    pub fn covariance(&self) -> &DMatrix<f64> {
        &self.p
    }

    /// Settings in use.
    pub fn config(&self) -> &EkfConfig {
        &self.config
    }

    /// Change the settings.
    pub fn set_config(&mut self, config: EkfConfig) -> Result<(), FilterError> {
        config.validate()?;
        self.config = config;
        self.gate_thresholds.clear();
        Ok(())
    }

    /// Time update (eqs. 5.1–5.2): `x⁻ = f(x, u)`, `P⁻ = A P Aᵀ + Q(dt)` with `A` at the
    /// previous estimate. `u = None` means zero control. `dt_secs` must be finite and ≥ 0.
    pub fn predict<M: ProcessModel + ?Sized>(
        &mut self,
        model: &M,
        u: Option<&DVector<f64>>,
        dt_secs: f64,
    ) -> Result<PredictReport, FilterError> {
        let n = self.x.len();
        check_len("process model state_dim", n, model.state_dim())?;
        if !(dt_secs.is_finite() && dt_secs >= 0.0) {
            return Err(FilterError::InvalidParameter {
                field: "dt_secs",
                requirement: "finite and >= 0",
                value: dt_secs,
            });
        }
        if let Some(u) = u {
            check_len("control u", model.control_dim(), u.len())?;
            check_finite_vector("control u", u)?;
        }
        let x_pred = model.predict(&self.x, u, dt_secs);
        check_len("predicted state", n, x_pred.len())?;
        check_finite_vector("predicted state", &x_pred)?;
        let mut p_pred = model.propagate_covariance(&self.x, u, dt_secs, &self.p);
        check_len("propagated covariance rows", n, p_pred.nrows())?;
        check_len("propagated covariance columns", n, p_pred.ncols())?;
        let covariance_repaired = repair_covariance(
            "predicted covariance P",
            &mut p_pred,
            self.config.positive_definite_check == PositiveDefiniteCheck::EveryStep,
            self.config.covariance_rel_eigen_floor,
            self.config.covariance_abs_eigen_floor,
        )?;
        self.x = x_pred;
        self.p = p_pred;
        Ok(PredictReport { covariance_repaired })
    }

    /// Expected measurement `ẑ = h(x)` and its covariance `S = H P Hᵀ + R` at the current
    /// estimate (after [`predict`](Self::predict): the a priori ones), without updating. For
    /// data association before the update, e.g. which blob is the left hand: a candidate
    /// `z_b` for block `b` is plausible when `(z_b − ẑ_b)ᵀ S_bb⁻¹ (z_b − ẑ_b)` is below the gate.
    pub fn expected_measurement<M: MeasurementModel + ?Sized>(
        &self,
        model: &M,
    ) -> Result<ExpectedMeasurement, FilterError> {
        let n = self.x.len();
        check_len("measurement model state_dim", n, model.state_dim())?;
        let m = model.measurement_dim();
        let lin = model.linearize(&self.x);
        check_len("predicted measurement", m, lin.predicted.len())?;
        check_len("measurement Jacobian rows", m, lin.jacobian.nrows())?;
        check_len("measurement Jacobian columns", n, lin.jacobian.ncols())?;
        check_finite_vector("predicted measurement", &lin.predicted)?;
        check_finite_matrix("measurement Jacobian", &lin.jacobian)?;
        let r = model.noise(&self.x);
        check_len("measurement noise R rows", m, r.nrows())?;
        check_len("measurement noise R columns", m, r.ncols())?;
        check_finite_matrix("measurement noise R", &r)?;
        let hp = &lin.jacobian * &self.p;
        let mut covariance = &hp * lin.jacobian.transpose();
        covariance += r;
        crate::linalg::symmetrize(&mut covariance);
        Ok(ExpectedMeasurement { predicted: lin.predicted, covariance })
    }

    /// Measurement update (eqs. 5.3–5.5) with every block's `R` at its nominal scale.
    /// See [`update_scaled`](Self::update_scaled).
    pub fn update<M: MeasurementModel + ?Sized>(
        &mut self,
        model: &M,
        z: &DVector<f64>,
        present: &[bool],
    ) -> Result<UpdateReport, FilterError> {
        let ones = vec![1.0; model.block_dims().len()];
        self.update_scaled(model, z, present, &ones)
    }

    /// Measurement update with block `b`'s rows and columns of `R` multiplied by
    /// `r_scale[b]` (adaptive trust; see [`crate::AdaptiveTrust`]).
    ///
    /// `z` has `measurement_dim()` rows; `present[b]` says whether block `b` was measured
    /// this frame (values of missing blocks are ignored and may be NaN). Steps:
    /// 1. linearize `h` at `x⁻`; keep the rows of present blocks;
    /// 2. `S = H P Hᵀ + R` over those rows; each block's squared Mahalanobis distance uses
    ///    its diagonal sub-block of `S`, and the block is rejected above the gate;
    /// 3. with the accepted rows: `K = P Hᵀ S⁻¹` (Cholesky, eigen-floor fallback),
    ///    `x = x⁻ + K y`, Joseph form `P = (I − K H) P⁻ (I − K H)ᵀ + K R Kᵀ`,
    ///    then symmetrize and (if configured) verify / repair positive definiteness.
    ///
    /// With no accepted block, `x` is left unchanged, and so is `P` unless the check of
    /// [`EkfConfig::positive_definite_check`] finds it not positive definite.
    pub fn update_scaled<M: MeasurementModel + ?Sized>(
        &mut self,
        model: &M,
        z: &DVector<f64>,
        present: &[bool],
        r_scale: &[f64],
    ) -> Result<UpdateReport, FilterError> {
        let n = self.x.len();
        check_len("measurement model state_dim", n, model.state_dim())?;
        let dims = model.block_dims().to_vec();
        if dims.contains(&0) {
            return Err(FilterError::InvalidParameter {
                field: "block_dims",
                requirement: "at least 1 row per block",
                value: 0.0,
            });
        }
        let m: usize = dims.iter().sum();
        check_len("measurement z", m, z.len())?;
        check_len("present mask (one per block)", dims.len(), present.len())?;
        check_len("r_scale (one per block)", dims.len(), r_scale.len())?;
        for &s in r_scale {
            if !(s.is_finite() && s > 0.0) {
                return Err(FilterError::InvalidParameter {
                    field: "r_scale",
                    requirement: "finite and > 0",
                    value: s,
                });
            }
        }

        // Rows of present blocks, and each block's offset.
        let mut offsets = Vec::with_capacity(dims.len());
        let mut rows: Vec<usize> = Vec::with_capacity(m);
        let mut offset = 0;
        for (b, &d) in dims.iter().enumerate() {
            offsets.push(offset);
            if present[b] {
                rows.extend(offset..offset + d);
            }
            offset += d;
        }
        for &r in &rows {
            if !z[r].is_finite() {
                return Err(FilterError::NonFinite {
                    what: "measurement z (present block)",
                    index: r,
                    value: z[r],
                });
            }
        }

        let mut blocks: Vec<BlockReport> = dims
            .iter()
            .zip(&offsets)
            .zip(r_scale)
            .map(|((&dim, &offset), &scale)| BlockReport {
                status: BlockStatus::Missing,
                dim,
                offset,
                mahalanobis_sq: None,
                gate_threshold: None,
                r_scale: scale,
            })
            .collect();
        let mut innovation = DVector::zeros(m);
        if rows.is_empty() {
            let covariance_repaired = self.verify_unchanged_covariance()?;
            return Ok(UpdateReport { innovation, blocks, solve: None, covariance_repaired });
        }

        let lin = model.linearize(&self.x);
        check_len("predicted measurement", m, lin.predicted.len())?;
        check_len("measurement Jacobian rows", m, lin.jacobian.nrows())?;
        check_len("measurement Jacobian columns", n, lin.jacobian.ncols())?;
        check_finite_vector("predicted measurement", &lin.predicted)?;
        check_finite_matrix("measurement Jacobian", &lin.jacobian)?;
        let r_full = model.noise(&self.x);
        check_len("measurement noise R rows", m, r_full.nrows())?;
        check_len("measurement noise R columns", m, r_full.ncols())?;
        check_finite_matrix("measurement noise R", &r_full)?;

        // Innovation over all rows (missing rows are zeroed afterwards).
        let z_for_residual = {
            let mut zz = lin.predicted.clone();
            for &r in &rows {
                zz[r] = z[r];
            }
            zz
        };
        let y_full = model.residual(&z_for_residual, &lin.predicted);
        check_len("residual", m, y_full.len())?;
        for &r in &rows {
            innovation[r] = y_full[r];
        }
        check_finite_vector("innovation", &innovation)?;

        // Present rows only: H_p (k × n), R_p scaled, HP = H_p P (k × n), S = HP H_pᵀ + R_p.
        let row_scale: Vec<f64> =
            dims.iter().enumerate().flat_map(|(b, &d)| std::iter::repeat_n(r_scale[b].sqrt(), d)).collect();
        let h_p = lin.jacobian.select_rows(rows.iter());
        // Columns of H that are not all zero (a forward-kinematics H has zero velocity
        // columns, and each feature depends on one chain only): products skip the others.
        let active = active_columns(&h_p);
        let h_p = match &active {
            Some(cols) => h_p.select_columns(cols.iter()),
            None => h_p,
        };
        let mut r_p = r_full.select_rows(rows.iter()).select_columns(rows.iter());
        for (i, &ri) in rows.iter().enumerate() {
            for (j, &rj) in rows.iter().enumerate() {
                // sqrt(s_a) sqrt(s_b) keeps R PSD when blocks are correlated.
                r_p[(i, j)] *= row_scale[ri] * row_scale[rj];
            }
        }
        let hp = mul_h_x(&h_p, &self.p, active.as_deref());
        let mut s = mul_x_ht(&hp, &h_p, active.as_deref());
        s += &r_p;

        // Gate each present block on its marginal S_b.
        let mut accepted_local: Vec<usize> = Vec::with_capacity(rows.len());
        let mut local = 0;
        let mut gate_solve = None;
        for (b, report) in blocks.iter_mut().enumerate() {
            if !present[b] {
                continue;
            }
            let d = report.dim;
            let s_b = s.view((local, local), (d, d)).into_owned();
            let y_b = DMatrix::from_iterator(d, 1, (0..d).map(|i| innovation[report.offset + i]));
            let (sol, method) = solve_symmetric(&s_b, &y_b, self.config.innovation_rel_eigen_floor)?;
            if method == SolveMethod::EigenClamped {
                gate_solve = Some(SolveMethod::EigenClamped);
            }
            let d2 = y_b.dot(&sol);
            report.mahalanobis_sq = Some(d2);
            let threshold = match self.config.gate_probability {
                Some(p) => Some(self.gate_threshold(p, d)?),
                None => None,
            };
            report.gate_threshold = threshold;
            if threshold.is_some_and(|t| d2.is_nan() || d2 > t) {
                report.status = BlockStatus::Rejected;
            } else {
                report.status = BlockStatus::Accepted;
                accepted_local.extend(local..local + d);
            }
            local += d;
        }

        if accepted_local.is_empty() {
            let covariance_repaired = self.verify_unchanged_covariance()?;
            return Ok(UpdateReport { innovation, blocks, solve: None, covariance_repaired });
        }

        let all_present_accepted = accepted_local.len() == rows.len();
        let (s_a, hp_a, h_a, r_a) = if all_present_accepted {
            (s, hp, h_p, r_p)
        } else {
            let sel = accepted_local.iter();
            (
                s.select_rows(sel.clone()).select_columns(sel.clone()),
                hp.select_rows(sel.clone()),
                h_p.select_rows(sel.clone()),
                r_p.select_rows(sel.clone()).select_columns(sel),
            )
        };
        let y_a =
            DVector::from_iterator(accepted_local.len(), accepted_local.iter().map(|&l| innovation[rows[l]]));

        // Kᵀ = S⁻¹ (H P)  (S and P symmetric), K = n × k.
        let (k_t, method) = solve_symmetric(&s_a, &hp_a, self.config.innovation_rel_eigen_floor)?;
        let solve = if gate_solve.is_some() { SolveMethod::EigenClamped } else { method };
        let k = k_t.transpose();

        let x_new = &self.x + &k * &y_a;
        check_finite_vector("updated state", &x_new)?;

        // Joseph form without forming I − K H (O(n² k)):
        // M = P − K (H P);  P⁺ = M − (M Hᵀ) Kᵀ + K R Kᵀ = M − (M Hᵀ − K R) Kᵀ.
        let mut m_mat = self.p.clone();
        m_mat.gemm(-1.0, &k, &hp_a, 1.0);
        let mut d = mul_x_ht(&m_mat, &h_a, active.as_deref());
        d.gemm(-1.0, &k, &r_a, 1.0);
        let mut p_new = m_mat;
        p_new.gemm(-1.0, &d, &k_t, 1.0);
        let covariance_repaired = repair_covariance(
            "updated covariance P",
            &mut p_new,
            self.config.positive_definite_check != PositiveDefiniteCheck::DiagonalOnly,
            self.config.covariance_rel_eigen_floor,
            self.config.covariance_abs_eigen_floor,
        )?;
        self.x = x_new;
        self.p = p_new;
        Ok(UpdateReport { innovation, blocks, solve: Some(solve), covariance_repaired })
    }

    /// An update that used no block still owes the positive-definiteness check of its mode
    /// (the prediction before it may have been checked on its diagonal only).
    fn verify_unchanged_covariance(&mut self) -> Result<bool, FilterError> {
        if self.config.positive_definite_check == PositiveDefiniteCheck::DiagonalOnly {
            return Ok(false);
        }
        repair_covariance(
            "state covariance P",
            &mut self.p,
            true,
            self.config.covariance_rel_eigen_floor,
            self.config.covariance_abs_eigen_floor,
        )
    }

    fn gate_threshold(&mut self, probability: f64, dof: usize) -> Result<f64, FilterError> {
        if self.gate_thresholds.len() <= dof {
            self.gate_thresholds.resize(dof + 1, None);
        }
        if let Some(t) = self.gate_thresholds[dof] {
            return Ok(t);
        }
        let t = chi_square_quantile(probability, dof)?;
        self.gate_thresholds[dof] = Some(t);
        Ok(t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The column-restricted products equal the dense ones (the dense form is the reference),
    /// over random sizes and random zero-column patterns.
    #[test]
    fn restricted_products_equal_dense() {
        let mut state = 12345u64;
        let mut next = move || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut restricted_cases = 0;
        for _ in 0..300 {
            let k = 1 + (next() * 12.0) as usize;
            let n = 1 + (next() * 30.0) as usize;
            let zero_prob = next();
            let zero: Vec<bool> = (0..n).map(|_| next() < zero_prob).collect();
            let h = DMatrix::from_fn(k, n, |_, j| if zero[j] { 0.0 } else { next() - 0.5 });
            let p = DMatrix::from_fn(n, n, |_, _| next() - 0.5);
            let m = DMatrix::from_fn(n, n, |_, _| next() - 0.5);
            let active = active_columns(&h);
            let cols = active.as_deref();
            if let Some(c) = cols {
                restricted_cases += 1;
                assert_eq!(c.to_vec(), (0..n).filter(|&j| !zero[j]).collect::<Vec<_>>());
            }
            let h_r = match cols {
                Some(c) => h.select_columns(c.iter()),
                None => h.clone(),
            };
            let hp = mul_h_x(&h_r, &p, cols);
            assert!((&hp - &h * &p).amax() < 1e-13);
            assert!((mul_x_ht(&hp, &h_r, cols) - &hp * h.transpose()).amax() < 1e-13);
            assert!((mul_x_ht(&m, &h_r, cols) - &m * h.transpose()).amax() < 1e-13);
        }
        assert!(restricted_cases > 50, "{restricted_cases}");
    }
}
