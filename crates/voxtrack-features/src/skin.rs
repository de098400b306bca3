//! The skin colour model: a Gaussian in normalized rg chromaticity (thesis §2.1: Pfinder's
//! colour class; Yang & Waibel 1996 for skin in rg), classified by Mahalanobis distance.

use nalgebra::{Matrix2, Point2, Vector2};
use voxtrack_core::{Mask, RgbImage};

use crate::FeaturesError;

/// Pixels whose R + G + B is below this are never skin: their chromaticity is dominated by
/// sensor noise (σ = 2 levels gives ±0.02 in r at a sum of 100), and dark hair, shoes and
/// deep shadow would otherwise pass.
pub const MIN_BRIGHTNESS_SUM: u32 = 150;
/// The generic prior's mean chromaticity (r, g) = (R, G) / (R + G + B): the centre of the
/// light-to-medium skin-tone cluster in rg (Yang & Waibel 1996 report r ≈ 0.40–0.50, g ≈
/// 0.28–0.34 under white light).
pub const GENERIC_MEAN_RG: [f64; 2] = [0.44, 0.31];
/// The generic prior's standard deviations in r and g (wide: it only bootstraps).
pub const GENERIC_SIGMA_RG: [f64; 2] = [0.04, 0.02];
/// Classification threshold on the squared Mahalanobis distance: the χ²(2) 99 % quantile.
pub const DEFAULT_THRESHOLD_MAHALANOBIS2: f64 = 9.21;
/// Samples farther than this (squared Mahalanobis, χ²(2) 99.9 %) from the generic prior are
/// dropped before learning (shirt, hair and background pixels in the sample window).
pub const PRIOR_GATE_MAHALANOBIS2: f64 = 13.8;
/// Standard deviation added (in quadrature) to each learned chromaticity axis, so a model
/// learned on a flat-coloured synthetic skin still accepts sensor noise and shading.
pub const MIN_CHROMA_SIGMA: f64 = 0.008;
/// Minimum usable samples to learn a model.
pub const MIN_LEARN_SAMPLES: usize = 20;
/// Re-estimation rounds of the trimmed fit in [`SkinModel::learn`].
const LEARN_ROUNDS: usize = 3;

/// A Gaussian skin-colour class in rg chromaticity.
#[derive(Debug, Clone, PartialEq)]
pub struct SkinModel {
    mean_rg: Vector2<f64>,
    covariance_rg: Matrix2<f64>,
    information_rg: Matrix2<f64>,
    /// Squared Mahalanobis distance at or below which a pixel is skin.
    pub threshold_mahalanobis2: f64,
    /// R + G + B below which a pixel is never skin.
    pub min_brightness_sum: u32,
}

impl Default for SkinModel {
    fn default() -> Self {
        Self::generic()
    }
}

/// The chromaticity (r, g) of a pixel, `None` below `min_sum`.
#[inline]
pub fn chromaticity_from_rgb(rgb: [u8; 3], min_sum: u32) -> Option<Vector2<f64>> {
    let sum = u32::from(rgb[0]) + u32::from(rgb[1]) + u32::from(rgb[2]);
    if sum < min_sum.max(1) {
        return None;
    }
    let inv = 1.0 / f64::from(sum);
    Some(Vector2::new(f64::from(rgb[0]) * inv, f64::from(rgb[1]) * inv))
}

impl SkinModel {
    /// The documented generic prior ([`GENERIC_MEAN_RG`], [`GENERIC_SIGMA_RG`]), for
    /// bootstrapping before a model is learned.
    pub fn generic() -> Self {
        let covariance = Matrix2::new(GENERIC_SIGMA_RG[0].powi(2), 0.0, 0.0, GENERIC_SIGMA_RG[1].powi(2));
        Self::from_gaussian(Vector2::new(GENERIC_MEAN_RG[0], GENERIC_MEAN_RG[1]), covariance).unwrap_or_else(
            || Self {
                mean_rg: Vector2::new(GENERIC_MEAN_RG[0], GENERIC_MEAN_RG[1]),
                covariance_rg: covariance,
                information_rg: Matrix2::identity(),
                threshold_mahalanobis2: DEFAULT_THRESHOLD_MAHALANOBIS2,
                min_brightness_sum: MIN_BRIGHTNESS_SUM,
            },
        )
    }

    /// A model from a mean and covariance in rg; `None` if the covariance is not invertible.
    pub fn from_gaussian(mean_rg: Vector2<f64>, covariance_rg: Matrix2<f64>) -> Option<Self> {
        let information_rg = covariance_rg.try_inverse()?;
        if !(covariance_rg.determinant() > 0.0 && covariance_rg[(0, 0)] > 0.0) {
            return None;
        }
        Some(Self {
            mean_rg,
            covariance_rg,
            information_rg,
            threshold_mahalanobis2: DEFAULT_THRESHOLD_MAHALANOBIS2,
            min_brightness_sum: MIN_BRIGHTNESS_SUM,
        })
    }

    /// Learns the model from sample pixels (e.g. inside the person mask near where the head
    /// projects): pixels darker than [`MIN_BRIGHTNESS_SUM`] or farther than
    /// [`PRIOR_GATE_MAHALANOBIS2`] from the generic prior are dropped, then mean and
    /// covariance are re-estimated three times on the samples within
    /// [`DEFAULT_THRESHOLD_MAHALANOBIS2`] of the current estimate, with [`MIN_CHROMA_SIGMA`]
    /// added to each axis.
    pub fn learn(samples: &[[u8; 3]]) -> Result<Self, FeaturesError> {
        let prior = Self::generic();
        let chroma: Vec<Vector2<f64>> = samples
            .iter()
            .filter_map(|&rgb| chromaticity_from_rgb(rgb, MIN_BRIGHTNESS_SUM))
            .filter(|c| prior.mahalanobis2_rg(c) <= PRIOR_GATE_MAHALANOBIS2)
            .collect();
        let too_few =
            |usable| FeaturesError::TooFewSamples { given: samples.len(), usable, needed: MIN_LEARN_SAMPLES };
        if chroma.len() < MIN_LEARN_SAMPLES {
            return Err(too_few(chroma.len()));
        }
        let mut model = prior;
        let mut gate = PRIOR_GATE_MAHALANOBIS2;
        for _ in 0..LEARN_ROUNDS {
            let inside: Vec<&Vector2<f64>> =
                chroma.iter().filter(|c| model.mahalanobis2_rg(c) <= gate).collect();
            if inside.len() < MIN_LEARN_SAMPLES {
                return Err(too_few(inside.len()));
            }
            let n = inside.len() as f64;
            let mean = inside.iter().fold(Vector2::zeros(), |acc, c| acc + **c) / n;
            let mut covariance = inside.iter().fold(Matrix2::zeros(), |acc, c| {
                let d = **c - mean;
                acc + d * d.transpose()
            }) / n;
            covariance[(0, 0)] += MIN_CHROMA_SIGMA.powi(2);
            covariance[(1, 1)] += MIN_CHROMA_SIGMA.powi(2);
            model = Self::from_gaussian(mean, covariance)
                .ok_or(FeaturesError::DegenerateCovariance { determinant: covariance.determinant() })?;
            gate = DEFAULT_THRESHOLD_MAHALANOBIS2;
        }
        Ok(model)
    }

    /// Mean chromaticity (r, g).
    pub fn mean_rg(&self) -> Vector2<f64> {
        self.mean_rg
    }

    /// Chromaticity covariance.
    pub fn covariance_rg(&self) -> Matrix2<f64> {
        self.covariance_rg
    }

    /// Squared Mahalanobis distance of a chromaticity from the mean.
    #[inline]
    pub fn mahalanobis2_rg(&self, rg: &Vector2<f64>) -> f64 {
        let d = rg - self.mean_rg;
        (d.transpose() * self.information_rg * d)[(0, 0)]
    }

    /// Squared Mahalanobis distance of a pixel; `None` when it is too dark to say.
    #[inline]
    pub fn mahalanobis2(&self, rgb: [u8; 3]) -> Option<f64> {
        chromaticity_from_rgb(rgb, self.min_brightness_sum).map(|c| self.mahalanobis2_rg(&c))
    }

    /// Whether a pixel is skin.
    #[inline]
    pub fn is_skin(&self, rgb: [u8; 3]) -> bool {
        self.mahalanobis2(rgb).is_some_and(|m2| m2 <= self.threshold_mahalanobis2)
    }
}

/// Appends to `out` the pixels of `image` inside `mask` within `radius_px` of `centre_px`
/// (every `step` pixels): the sample window for [`SkinModel::learn`].
pub fn sample_pixels_in_disc(
    image: &RgbImage,
    mask: &Mask,
    centre_px: Point2<f64>,
    radius_px: f64,
    step: usize,
    out: &mut Vec<[u8; 3]>,
) {
    let step = step.max(1);
    if !(centre_px.x.is_finite() && centre_px.y.is_finite() && radius_px.is_finite() && radius_px > 0.0) {
        return;
    }
    let clamp = |v: f64, hi: usize| v.max(0.0).min(hi.saturating_sub(1) as f64) as usize;
    let (x0, x1) = (
        clamp((centre_px.x - radius_px).floor(), image.width()),
        clamp((centre_px.x + radius_px).ceil(), image.width()),
    );
    let (y0, y1) = (
        clamp((centre_px.y - radius_px).floor(), image.height()),
        clamp((centre_px.y + radius_px).ceil(), image.height()),
    );
    let r2 = radius_px * radius_px;
    for y in (y0..=y1).step_by(step) {
        for x in (x0..=x1).step_by(step) {
            let (dx, dy) = (x as f64 - centre_px.x, y as f64 - centre_px.y);
            if dx * dx + dy * dy <= r2
                && mask.get(x, y)
                && let Some(rgb) = image.get(x, y)
            {
                out.push(rgb);
            }
        }
    }
}
