//! Emission models: Gaussian (diagonal or full covariance) over feature vectors, and
//! discrete over the symbols of a vector-quantization alphabet.

use crate::MotionError;
use crate::hmm::{Emission, TrainableEmission};
use nalgebra::{Cholesky, DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// A state with less posterior mass than this keeps its parameters in the M step.
pub const MIN_STATE_WEIGHT: f64 = 1e-6;

/// Covariance structure of a Gaussian state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum CovarianceKind {
    /// Independent dimensions: one variance per dimension.
    #[default]
    Diagonal,
    /// A full `D × D` covariance.
    Full,
}

/// One Gaussian per state. Serialized as kind, floor, means and covariances; the Cholesky
/// factors and normalising constants are rebuilt (and checked) when loaded.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "GaussianFile", into = "GaussianFile")]
pub struct GaussianEmission {
    kind: CovarianceKind,
    min_variance: f64,
    means: Vec<Vec<f64>>,
    covariances: Vec<Vec<f64>>,
    log_norm: Vec<f64>,
    /// Diagonal: inverse variances. Full: lower Cholesky factor, row-major.
    factors: Vec<Vec<f64>>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct GaussianFile {
    kind: CovarianceKind,
    min_variance: f64,
    means: Vec<Vec<f64>>,
    covariances: Vec<Vec<f64>>,
}

impl TryFrom<GaussianFile> for GaussianEmission {
    type Error = MotionError;
    fn try_from(f: GaussianFile) -> Result<Self, MotionError> {
        GaussianEmission::new(f.kind, f.means, f.covariances, f.min_variance)
    }
}

impl From<GaussianEmission> for GaussianFile {
    fn from(g: GaussianEmission) -> Self {
        Self { kind: g.kind, min_variance: g.min_variance, means: g.means, covariances: g.covariances }
    }
}

const LN_2PI: f64 = 1.837_877_066_409_345_5;

fn state_cache(kind: CovarianceKind, cov: &[f64], dim: usize) -> Option<(f64, Vec<f64>)> {
    match kind {
        CovarianceKind::Diagonal => {
            if cov.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
                return None;
            }
            let log_det: f64 = cov.iter().map(|v| v.ln()).sum();
            Some((-0.5 * (dim as f64 * LN_2PI + log_det), cov.iter().map(|v| 1.0 / v).collect()))
        }
        CovarianceKind::Full => {
            if cov.iter().any(|v| !v.is_finite()) {
                return None;
            }
            let m = DMatrix::from_row_slice(dim, dim, cov);
            let chol = Cholesky::new(m)?;
            let l = chol.l();
            let log_det: f64 = 2.0 * (0..dim).map(|i| l[(i, i)].ln()).sum::<f64>();
            let mut rows = Vec::with_capacity(dim * dim);
            for r in 0..dim {
                for c in 0..dim {
                    rows.push(l[(r, c)]);
                }
            }
            Some((-0.5 * (dim as f64 * LN_2PI + log_det), rows))
        }
    }
}

impl GaussianEmission {
    /// Builds the model: `means[i]` of length `D`; `covariances[i]` holds `D` variances
    /// (diagonal) or `D × D` row-major entries (full, symmetric positive definite).
    /// `min_variance` is the floor the M step keeps variances at (and, for a full
    /// covariance, the ridge added to its diagonal).
    pub fn new(
        kind: CovarianceKind,
        means: Vec<Vec<f64>>,
        covariances: Vec<Vec<f64>>,
        min_variance: f64,
    ) -> Result<Self, MotionError> {
        let bad = |field: String, why: String| MotionError::InvalidModel { field, why };
        if means.is_empty() || means.len() != covariances.len() {
            return Err(bad(
                "gaussian".into(),
                format!("{} means, {} covariances", means.len(), covariances.len()),
            ));
        }
        if !(min_variance.is_finite() && min_variance > 0.0) {
            return Err(bad("gaussian.min_variance".into(), format!("{min_variance} must be > 0")));
        }
        let dim = means[0].len();
        let cov_len = match kind {
            CovarianceKind::Diagonal => dim,
            CovarianceKind::Full => dim * dim,
        };
        let mut log_norm = Vec::with_capacity(means.len());
        let mut factors = Vec::with_capacity(means.len());
        for (i, (m, c)) in means.iter().zip(&covariances).enumerate() {
            if m.len() != dim || c.len() != cov_len || m.iter().any(|v| !v.is_finite()) {
                return Err(bad(
                    format!("gaussian state {i}"),
                    format!(
                        "mean of length {} / covariance of length {} for dimension {dim}",
                        m.len(),
                        c.len()
                    ),
                ));
            }
            let (ln, f) = state_cache(kind, c, dim).ok_or_else(|| {
                bad(format!("gaussian state {i}"), "covariance not positive definite or not finite".into())
            })?;
            log_norm.push(ln);
            factors.push(f);
        }
        Ok(Self { kind, min_variance, means, covariances, log_norm, factors })
    }

    /// Covariance structure.
    pub fn kind(&self) -> CovarianceKind {
        self.kind
    }

    /// Feature dimension.
    pub fn dimension(&self) -> usize {
        self.means[0].len()
    }

    /// Mean of each state.
    pub fn means(&self) -> &[Vec<f64>] {
        &self.means
    }

    /// Covariance of each state (variances, or row-major `D × D`).
    pub fn covariances(&self) -> &[Vec<f64>] {
        &self.covariances
    }

    /// Variance floor.
    pub fn min_variance(&self) -> f64 {
        self.min_variance
    }
}

impl Emission for GaussianEmission {
    type Obs = Vec<f64>;

    fn n_states(&self) -> usize {
        self.means.len()
    }

    fn log_prob(&self, state: usize, x: &Vec<f64>) -> f64 {
        let mean = &self.means[state];
        let f = &self.factors[state];
        let dim = mean.len();
        if x.len() != dim {
            return f64::NEG_INFINITY;
        }
        match self.kind {
            CovarianceKind::Diagonal => {
                let q: f64 = x.iter().zip(mean).zip(f).map(|((v, m), iv)| (v - m) * (v - m) * iv).sum();
                self.log_norm[state] - 0.5 * q
            }
            CovarianceKind::Full => {
                // Forward substitution L y = x − μ; the Mahalanobis term is |y|².
                let mut y = vec![0.0; dim];
                let mut q = 0.0;
                for r in 0..dim {
                    let mut s = x[r] - mean[r];
                    for c in 0..r {
                        s -= f[r * dim + c] * y[c];
                    }
                    y[r] = s / f[r * dim + r];
                    q += y[r] * y[r];
                }
                self.log_norm[state] - 0.5 * q
            }
        }
    }

    fn validate(&self) -> Result<(), MotionError> {
        // `new` is the only constructor and checks everything.
        Ok(())
    }
}

impl TrainableEmission for GaussianEmission {
    fn reestimate(&mut self, sequences: &[&[Option<Vec<f64>>]], gammas: &[Vec<f64>]) {
        let n = self.n_states();
        let dim = self.dimension();
        for i in 0..n {
            let mut weight = 0.0;
            let mut sum = DVector::<f64>::zeros(dim);
            for (seq, g) in sequences.iter().zip(gammas) {
                for (t, obs) in seq.iter().enumerate() {
                    if let Some(x) = obs {
                        let w = g[t * n + i];
                        weight += w;
                        for d in 0..dim {
                            sum[d] += w * x[d];
                        }
                    }
                }
            }
            if weight < MIN_STATE_WEIGHT {
                continue;
            }
            let mean = sum / weight;
            let cov = match self.kind {
                CovarianceKind::Diagonal => {
                    let mut var = vec![0.0; dim];
                    for (seq, g) in sequences.iter().zip(gammas) {
                        for (t, obs) in seq.iter().enumerate() {
                            if let Some(x) = obs {
                                let w = g[t * n + i];
                                for d in 0..dim {
                                    let e = x[d] - mean[d];
                                    var[d] += w * e * e;
                                }
                            }
                        }
                    }
                    var.iter().map(|v| (v / weight).max(self.min_variance)).collect::<Vec<f64>>()
                }
                CovarianceKind::Full => {
                    let mut c = DMatrix::<f64>::zeros(dim, dim);
                    for (seq, g) in sequences.iter().zip(gammas) {
                        for (t, obs) in seq.iter().enumerate() {
                            if let Some(x) = obs {
                                let w = g[t * n + i];
                                let e = DVector::from_iterator(
                                    dim,
                                    x.iter().zip(mean.iter()).map(|(a, b)| a - b),
                                );
                                c.ger(w, &e, &e, 1.0);
                            }
                        }
                    }
                    c /= weight;
                    for d in 0..dim {
                        c[(d, d)] += self.min_variance;
                    }
                    let mut rows = Vec::with_capacity(dim * dim);
                    for r in 0..dim {
                        for col in 0..dim {
                            rows.push(0.5 * (c[(r, col)] + c[(col, r)]));
                        }
                    }
                    rows
                }
            };
            if let Some((ln, f)) = state_cache(self.kind, &cov, dim) {
                self.means[i] = mean.iter().copied().collect();
                self.covariances[i] = cov;
                self.log_norm[i] = ln;
                self.factors[i] = f;
            }
        }
    }
}

/// One categorical distribution over `M` symbols per state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DiscreteEmission {
    symbols: usize,
    /// Row-major `N × M`.
    probs: Vec<f64>,
    /// Added to every symbol count in the M step (Laplace smoothing) so that an unseen symbol
    /// does not make a sequence impossible.
    pseudocount: f64,
}

impl DiscreteEmission {
    /// Builds the model from row-major `N × M` probabilities (rows summing to one).
    pub fn new(symbols: usize, probs: Vec<f64>, pseudocount: f64) -> Result<Self, MotionError> {
        let e = Self { symbols, probs, pseudocount };
        e.validate()?;
        Ok(e)
    }

    /// Uniform emissions for `n` states.
    pub fn uniform(n: usize, symbols: usize, pseudocount: f64) -> Result<Self, MotionError> {
        Self::new(symbols, vec![1.0 / symbols.max(1) as f64; n * symbols], pseudocount)
    }

    /// Number of symbols `M`.
    pub fn symbols(&self) -> usize {
        self.symbols
    }

    /// Probabilities, row-major `N × M`.
    pub fn probs(&self) -> &[f64] {
        &self.probs
    }
}

impl Emission for DiscreteEmission {
    type Obs = usize;

    fn n_states(&self) -> usize {
        self.probs.len() / self.symbols.max(1)
    }

    fn log_prob(&self, state: usize, obs: &usize) -> f64 {
        if *obs >= self.symbols {
            return f64::NEG_INFINITY;
        }
        self.probs[state * self.symbols + obs].ln()
    }

    fn validate(&self) -> Result<(), MotionError> {
        let bad = |why: String| Err(MotionError::InvalidModel { field: "discrete emission".into(), why });
        if self.symbols == 0 || self.probs.is_empty() || !self.probs.len().is_multiple_of(self.symbols) {
            return bad(format!("{} probabilities for {} symbols", self.probs.len(), self.symbols));
        }
        if !(self.pseudocount.is_finite() && self.pseudocount >= 0.0) {
            return bad(format!("pseudocount {}", self.pseudocount));
        }
        for (i, row) in self.probs.chunks(self.symbols).enumerate() {
            let s: f64 = row.iter().sum();
            if row.iter().any(|p| !(0.0..=1.0).contains(p)) || (s - 1.0).abs() > 1e-6 {
                return bad(format!("row {i} is not a distribution (sum {s})"));
            }
        }
        Ok(())
    }
}

impl TrainableEmission for DiscreteEmission {
    fn reestimate(&mut self, sequences: &[&[Option<usize>]], gammas: &[Vec<f64>]) {
        let n = self.n_states();
        let m = self.symbols;
        let mut counts = vec![self.pseudocount; n * m];
        for (seq, g) in sequences.iter().zip(gammas) {
            for (t, obs) in seq.iter().enumerate() {
                if let Some(o) = obs
                    && *o < m
                {
                    for i in 0..n {
                        counts[i * m + o] += g[t * n + i];
                    }
                }
            }
        }
        for (i, row) in counts.chunks_mut(m).enumerate() {
            let s: f64 = row.iter().sum();
            if s >= MIN_STATE_WEIGHT {
                for (p, c) in self.probs[i * m..(i + 1) * m].iter_mut().zip(row.iter()) {
                    *p = c / s;
                }
            }
        }
    }
}
