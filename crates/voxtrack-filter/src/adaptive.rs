//! Adaptive trust in measurement sources (§3.2: "the sources leading to accurate predictions
//! will be more and more trusted while the others will have their weight diminished").
//!
//! Each measurement block is a source. After every update the block's normalized innovation
//! squared (NIS, `yᵀ S_b⁻¹ y`, the report's `mahalanobis_sq`) is compared with its
//! expectation, the block size `d`, for a consistent filter. With `s` the `R` scale used in
//! that update, `ĉ = s · min(NIS, cap) / d` estimates the factor by which the block's nominal
//! `R` must be multiplied to be consistent: exactly when `H P Hᵀ ≪ R`, and otherwise an
//! underestimate that moves monotonically towards the consistent value (scalar case:
//! `ĉ = s (h + c r) / (h + s r)` lies between `s` and the true factor `c`). The estimate is an
//! exponentially forgetting mean, `c̄ ← λ c̄ + (1 − λ) ĉ`, and the scale to apply next is
//! `clamp(c̄, min_scale, max_scale)`; with the default `min_scale = 1` a source is never
//! trusted more than its nominal `R`, so "gaining weight" means "relative to the inconsistent
//! sources", whose `R` grows.
//!
//! The cap (the chi-square quantile of `nis_cap_probability`, winsorizing) keeps one gross
//! outlier from inflating a source's `R` by more than `(1 − λ) · cap / d` of a step; a source
//! that is wrong every frame still loses trust, and as its `R` grows, the gate (computed with
//! the scaled `R`) lets it back in. Missing blocks leave their estimate unchanged.

use crate::FilterError;
use crate::chi2::chi_square_quantile;
use crate::ekf::UpdateReport;

/// Default forgetting factor λ: memory of about `1 / (1 − λ) = 20` updates.
pub const DEFAULT_TRUST_FORGETTING: f64 = 0.95;
/// Default lower bound on the `R` scale: never trust a source more than its nominal `R`.
pub const DEFAULT_MIN_R_SCALE: f64 = 1.0;
/// Default upper bound on the `R` scale.
pub const DEFAULT_MAX_R_SCALE: f64 = 100.0;
/// Default NIS cap: the chi-square quantile of this probability (block size degrees of freedom).
pub const DEFAULT_NIS_CAP_PROBABILITY: f64 = 0.997;

/// Settings of [`AdaptiveTrust`]; defaults are the `DEFAULT_*` constants of this module.
#[derive(Debug, Clone, PartialEq)]
pub struct AdaptiveTrustConfig {
    /// Forgetting factor λ in [0, 1): weight of the previous estimate.
    pub forgetting: f64,
    /// Smallest `R` scale returned (> 0).
    pub min_scale: f64,
    /// Largest `R` scale returned (≥ `min_scale`).
    pub max_scale: f64,
    /// NIS values are capped at the chi-square quantile of this probability, in (0, 1).
    pub nis_cap_probability: f64,
}

impl Default for AdaptiveTrustConfig {
    fn default() -> Self {
        Self {
            forgetting: DEFAULT_TRUST_FORGETTING,
            min_scale: DEFAULT_MIN_R_SCALE,
            max_scale: DEFAULT_MAX_R_SCALE,
            nis_cap_probability: DEFAULT_NIS_CAP_PROBABILITY,
        }
    }
}

/// Per-block `R` scales that follow each source's recent consistency. Use:
/// `filter.update_scaled(&model, &z, &present, trust.scales())` then `trust.observe(&report)`.
#[derive(Debug, Clone, PartialEq)]
pub struct AdaptiveTrust {
    config: AdaptiveTrustConfig,
    estimate: Vec<f64>,
    scales: Vec<f64>,
    /// `caps[d]`: NIS cap for block size `d`, filled lazily.
    caps: Vec<Option<f64>>,
}

impl AdaptiveTrust {
    /// Trust for `blocks` sources, all starting at scale `clamp(1, min, max)`.
    pub fn new(blocks: usize, config: AdaptiveTrustConfig) -> Result<Self, FilterError> {
        let c = &config;
        if !(c.forgetting >= 0.0 && c.forgetting < 1.0) {
            return Err(FilterError::InvalidParameter {
                field: "forgetting",
                requirement: "in [0, 1)",
                value: c.forgetting,
            });
        }
        if !(c.min_scale.is_finite() && c.min_scale > 0.0) {
            return Err(FilterError::InvalidParameter {
                field: "min_scale",
                requirement: "finite and > 0",
                value: c.min_scale,
            });
        }
        if !(c.max_scale.is_finite() && c.max_scale >= c.min_scale) {
            return Err(FilterError::InvalidParameter {
                field: "max_scale",
                requirement: "finite and >= min_scale",
                value: c.max_scale,
            });
        }
        if !(c.nis_cap_probability > 0.0 && c.nis_cap_probability < 1.0) {
            return Err(FilterError::InvalidParameter {
                field: "nis_cap_probability",
                requirement: "in (0, 1)",
                value: c.nis_cap_probability,
            });
        }
        let start = 1.0_f64.clamp(c.min_scale, c.max_scale);
        Ok(Self { estimate: vec![1.0; blocks], scales: vec![start; blocks], caps: Vec::new(), config })
    }

    /// `R` scale per block, to pass to [`crate::ExtendedKalmanFilter::update_scaled`].
    pub fn scales(&self) -> &[f64] {
        &self.scales
    }

    /// Unclamped consistency estimate `c̄` per block (1 = consistent with nominal `R`).
    pub fn estimates(&self) -> &[f64] {
        &self.estimate
    }

    /// Settings in use.
    pub fn config(&self) -> &AdaptiveTrustConfig {
        &self.config
    }

    /// Forget everything: all estimates back to 1.
    pub fn reset(&mut self) {
        let start = 1.0_f64.clamp(self.config.min_scale, self.config.max_scale);
        self.estimate.fill(1.0);
        self.scales.fill(start);
    }

    /// Fold in one update's NIS per block (accepted and rejected blocks alike; missing blocks
    /// are skipped). The report must have one block per source.
    pub fn observe(&mut self, report: &UpdateReport) -> Result<(), FilterError> {
        if report.blocks.len() != self.estimate.len() {
            return Err(FilterError::DimensionMismatch {
                what: "update report blocks (one per trust source)",
                expected: self.estimate.len(),
                actual: report.blocks.len(),
            });
        }
        let lambda = self.config.forgetting;
        for (b, block) in report.blocks.iter().enumerate() {
            let Some(nis) = block.mahalanobis_sq else {
                continue;
            };
            if !nis.is_finite() || block.dim == 0 {
                continue;
            }
            let cap = self.cap(block.dim)?;
            let c_hat = block.r_scale * nis.clamp(0.0, cap) / block.dim as f64;
            self.estimate[b] = lambda * self.estimate[b] + (1.0 - lambda) * c_hat;
            self.scales[b] = self.estimate[b].clamp(self.config.min_scale, self.config.max_scale);
        }
        Ok(())
    }

    fn cap(&mut self, dof: usize) -> Result<f64, FilterError> {
        if self.caps.len() <= dof {
            self.caps.resize(dof + 1, None);
        }
        if let Some(c) = self.caps[dof] {
            return Ok(c);
        }
        let c = chi_square_quantile(self.config.nis_cap_probability, dof)?;
        self.caps[dof] = Some(c);
        Ok(c)
    }
}
