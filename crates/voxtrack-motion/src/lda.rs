//! Linear discriminant analysis of frames: a projection of the standardised features onto
//! the directions that separate the classes best relative to their spread within a class
//! (Fisher; as in speech recognition's LDA front ends for HMMs). Within-class spread
//! includes the differences between the styles of the training clips, so the projection
//! also plays down what varies with style.

use crate::MotionError;
use nalgebra::{Cholesky, DMatrix, DVector, SymmetricEigen};
use serde::{Deserialize, Serialize};

/// A linear map `y = W z` from standardised features `z` (dimension `D`) to `p` components.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Projection {
    /// The `p` rows of `W`, each of length `D`, most discriminative first.
    pub rows: Vec<Vec<f64>>,
}

impl Projection {
    /// Input dimension `D`.
    pub fn input_dimension(&self) -> usize {
        self.rows.first().map_or(0, Vec::len)
    }

    /// Output dimension `p`.
    pub fn output_dimension(&self) -> usize {
        self.rows.len()
    }

    /// `W z`.
    pub fn apply(&self, z: &[f64]) -> Vec<f64> {
        self.rows.iter().map(|r| r.iter().zip(z).map(|(a, b)| a * b).sum()).collect()
    }
}

/// Fits LDA on labelled frames: `classes[s]` is the class of sequence `s`, every present
/// frame of it counts. Keeps `dims` components (at most `D`). `ridge` is added to the
/// diagonal of the within-class scatter (standardised units) so that it is invertible.
/// Components are scaled so that the within-class covariance of the output is the identity.
pub fn fit_lda(
    sequences: &[&[Option<Vec<f64>>]],
    classes: &[usize],
    dims: usize,
    ridge: f64,
) -> Result<Projection, MotionError> {
    let d = sequences.iter().flat_map(|s| s.iter().flatten()).next().map(Vec::len).ok_or_else(|| {
        MotionError::NotEnoughData { what: "discriminant analysis".into(), why: "no frame".into() }
    })?;
    let n_classes = classes.iter().copied().max().map_or(0, |m| m + 1);
    let mut sums = vec![DVector::<f64>::zeros(d); n_classes];
    let mut counts = vec![0usize; n_classes];
    for (s, c) in sequences.iter().zip(classes) {
        for x in s.iter().flatten() {
            sums[*c] += DVector::from_column_slice(x);
            counts[*c] += 1;
        }
    }
    let total: usize = counts.iter().sum();
    let grand = sums.iter().fold(DVector::zeros(d), |a, b| a + b) / total.max(1) as f64;
    let means: Vec<DVector<f64>> =
        sums.iter().zip(&counts).map(|(s, n)| if *n > 0 { s / *n as f64 } else { grand.clone() }).collect();
    let mut within = DMatrix::<f64>::zeros(d, d);
    for (s, c) in sequences.iter().zip(classes) {
        for x in s.iter().flatten() {
            let e = DVector::from_column_slice(x) - &means[*c];
            within.ger(1.0, &e, &e, 1.0);
        }
    }
    within /= total.max(1) as f64;
    for i in 0..d {
        within[(i, i)] += ridge;
    }
    let mut between = DMatrix::<f64>::zeros(d, d);
    for (m, n) in means.iter().zip(&counts) {
        let e = m - &grand;
        between.ger(*n as f64 / total.max(1) as f64, &e, &e, 1.0);
    }
    let chol = Cholesky::new(within).ok_or_else(|| MotionError::NotEnoughData {
        what: "discriminant analysis".into(),
        why: "within-class scatter not positive definite".into(),
    })?;
    // S_b w = λ S_w w with S_w = L Lᵀ: M = L⁻¹ S_b L⁻ᵀ, w = L⁻ᵀ u.
    let l = chol.l();
    let l_inv = l.clone().try_inverse().ok_or_else(|| MotionError::NotEnoughData {
        what: "discriminant analysis".into(),
        why: "singular within-class scatter".into(),
    })?;
    let m = &l_inv * between * l_inv.transpose();
    let m = (&m + m.transpose()) * 0.5;
    let eig = SymmetricEigen::new(m);
    let mut order: Vec<usize> = (0..d).collect();
    order.sort_by(|a, b| eig.eigenvalues[*b].total_cmp(&eig.eigenvalues[*a]));
    let lt_inv = l_inv.transpose();
    let rows = order
        .into_iter()
        .take(dims.min(d))
        .map(|k| {
            let w = &lt_inv * eig.eigenvectors.column(k);
            w.iter().copied().collect()
        })
        .collect();
    Ok(Projection { rows })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    #[test]
    fn finds_the_separating_direction() {
        // Classes differ along dimension 1 only; dimension 0 is large within-class noise.
        let mut a = Vec::new();
        let mut b = Vec::new();
        for t in 0..200 {
            let noise = ((t * 37) % 101) as f64 / 10.0 - 5.0;
            let small = ((t * 17) % 11) as f64 / 50.0 - 0.1;
            a.push(Some(vec![noise, 1.0 + small]));
            b.push(Some(vec![-noise, -1.0 + small]));
        }
        let p = fit_lda(&[&a, &b], &[0, 1], 1, 1e-6).unwrap();
        let w = &p.rows[0];
        assert!(w[1].abs() > 20.0 * w[0].abs(), "{w:?}");
        assert_eq!(p.apply(&[0.0, 1.0]).len(), 1);
    }
}
