//! Symmetric positive definite helpers: symmetrize, check, repair, solve with fallback.

use crate::FilterError;
use nalgebra::{Cholesky, DMatrix, SymmetricEigen};

/// Convergence tolerance of the symmetric eigen decomposition used by the fallbacks.
const EIGEN_EPS: f64 = 1e-14;
/// Iteration cap of the symmetric eigen decomposition (it converges in a few dozen sweeps;
/// the cap only guards against a pathological input looping forever).
const EIGEN_MAX_ITER: usize = 10_000;

/// How a linear system with the innovation covariance `S` was solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SolveMethod {
    /// `S` was positive definite: Cholesky.
    Cholesky,
    /// Cholesky failed (slightly indefinite `S`) or its pivots showed `S` numerically singular
    /// (pivot ratio below [`crate::EkfConfig::innovation_rel_eigen_floor`]): the symmetric
    /// eigen decomposition with eigenvalues floored at that fraction of the largest.
    EigenClamped,
}

/// `(M + Mᵀ) / 2` in place.
pub(crate) fn symmetrize(m: &mut DMatrix<f64>) {
    let n = m.nrows();
    for j in 0..n {
        for i in (j + 1)..n {
            let mean = 0.5 * (m[(i, j)] + m[(j, i)]);
            m[(i, j)] = mean;
            m[(j, i)] = mean;
        }
    }
}

/// Whether every value is finite. Branch-free (`x · 0` is NaN exactly for NaN and ±∞), so it
/// vectorizes; a short-circuiting `all(is_finite)` is several times slower on 86 × 86.
pub(crate) fn all_finite(values: &[f64]) -> bool {
    // Independent lanes: a single running sum could not be reordered into SIMD.
    const LANES: usize = 8;
    let mut acc = [0.0_f64; LANES];
    let chunks = values.chunks_exact(LANES);
    let tail = chunks.remainder();
    for chunk in chunks {
        for (a, v) in acc.iter_mut().zip(chunk) {
            *a += v * 0.0;
        }
    }
    let tail_sum: f64 = tail.iter().map(|v| v * 0.0).sum();
    acc.iter().sum::<f64>() + tail_sum == 0.0
}

/// First non-finite entry of a slice, as an error about `what`.
pub(crate) fn check_finite_slice(what: &'static str, values: &[f64]) -> Result<(), FilterError> {
    if all_finite(values) {
        return Ok(());
    }
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(FilterError::NonFinite { what, index, value: values[index] }),
        None => Ok(()),
    }
}

/// First non-finite entry of a matrix (column-major index), as an error about `what`.
pub(crate) fn check_finite_matrix(what: &'static str, m: &DMatrix<f64>) -> Result<(), FilterError> {
    check_finite_slice(what, m.as_slice())
}

/// Eigen decomposition of a symmetric matrix with all eigenvalues floored at
/// `max(abs_floor, rel_floor · λ_max)`. Fails when the decomposition does not converge or
/// no eigenvalue is positive.
fn clamped_eigen(
    what: &'static str,
    m: &DMatrix<f64>,
    rel_floor: f64,
    abs_floor: f64,
) -> Result<SymmetricEigen<f64, nalgebra::Dyn>, FilterError> {
    let mut eig =
        m.clone().try_symmetric_eigen(EIGEN_EPS, EIGEN_MAX_ITER).ok_or(FilterError::NotPositiveDefinite {
            what,
            reason: "the symmetric eigen decomposition did not converge",
        })?;
    let lambda_max = eig.eigenvalues.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let floor = abs_floor.max(rel_floor * lambda_max);
    if !(floor > 0.0 && floor.is_finite()) {
        return Err(FilterError::NotPositiveDefinite { what, reason: "no positive eigenvalue" });
    }
    for l in eig.eigenvalues.iter_mut() {
        *l = l.max(floor);
    }
    Ok(eig)
}

/// Whether the Cholesky pivots `L_ii²` span less than `1 / rel_floor`. Each pivot lies in
/// `[λ_min, λ_max]`, so a smaller ratio proves `λ_min / λ_max < rel_floor`: `S` is numerically
/// singular and a "successful" Cholesky has pivots made of rounding noise (two nearly equal
/// rows with no noise give a gain off by O(1)). Such an `S` goes to the eigen-floor path.
fn pivots_well_conditioned(chol: &Cholesky<f64, nalgebra::Dyn>, rel_floor: f64) -> bool {
    let l = chol.l_dirty();
    let (mut lo, mut hi) = (f64::INFINITY, 0.0_f64);
    for i in 0..l.nrows() {
        let d = l[(i, i)] * l[(i, i)];
        lo = lo.min(d);
        hi = hi.max(d);
    }
    lo >= rel_floor * hi
}

/// Solve `S X = B` for symmetric `S`: Cholesky (when its pivots show `S` is not numerically
/// singular, see [`pivots_well_conditioned`]), else eigen decomposition with floored
/// eigenvalues (`λ ← max(λ, rel_floor · λ_max)`), which solves the nearest well-conditioned
/// SPD system instead of failing or blowing up as LU would on an indefinite `S`.
pub(crate) fn solve_symmetric(
    s: &DMatrix<f64>,
    b: &DMatrix<f64>,
    rel_floor: f64,
) -> Result<(DMatrix<f64>, SolveMethod), FilterError> {
    check_finite_matrix("innovation covariance S", s)?;
    if let Some(chol) = Cholesky::new(s.clone())
        && pivots_well_conditioned(&chol, rel_floor)
    {
        // S⁻¹ from the factor, then one matrix product: for B with many columns (k × 86)
        // this is 2–3× faster than nalgebra's column-by-column triangular solves, and as
        // accurate as the rest of the update needs (the Joseph form is first-order
        // insensitive to gain errors).
        let x = if b.ncols() > s.nrows() {
            // S⁻¹ = L⁻ᵀ L⁻¹ (as LAPACK's potri): one triangular solve and one product
            // instead of nalgebra's two triangular solves for `inverse()`.
            let mut l_inv = DMatrix::identity(s.nrows(), s.nrows());
            chol.l_dirty().solve_lower_triangular_unchecked_mut(&mut l_inv);
            let mut s_inv = l_inv.tr_mul(&l_inv);
            symmetrize(&mut s_inv);
            &s_inv * b
        } else {
            chol.solve(b)
        };
        if all_finite(x.as_slice()) {
            return Ok((x, SolveMethod::Cholesky));
        }
    }
    let mut sym = s.clone();
    symmetrize(&mut sym);
    let eig = clamped_eigen("innovation covariance S", &sym, rel_floor, 0.0)?;
    // X = V Λ⁻¹ Vᵀ B
    let mut vt_b = eig.eigenvectors.tr_mul(b);
    for (i, l) in eig.eigenvalues.iter().enumerate() {
        let mut row = vt_b.row_mut(i);
        row /= *l;
    }
    Ok((&eig.eigenvectors * vt_b, SolveMethod::EigenClamped))
}

/// Make a covariance symmetric positive definite: symmetrize, then if Cholesky fails (or
/// `verify` is false and the diagonal is not positive) floor its eigenvalues at
/// `max(abs_floor, rel_floor · λ_max)`. Returns whether the eigenvalues had to be floored.
pub(crate) fn repair_covariance(
    what: &'static str,
    p: &mut DMatrix<f64>,
    verify: bool,
    rel_floor: f64,
    abs_floor: f64,
) -> Result<bool, FilterError> {
    check_finite_matrix(what, p)?;
    symmetrize(p);
    let diagonal_ok = p.diagonal().iter().all(|d| *d > 0.0);
    let ok = if verify { diagonal_ok && Cholesky::new(p.clone()).is_some() } else { diagonal_ok };
    if ok {
        return Ok(false);
    }
    let eig = clamped_eigen(what, p, rel_floor, abs_floor)?;
    let mut repaired = eig.recompose();
    symmetrize(&mut repaired);
    *p = repaired;
    Ok(true)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The branch-free finite check agrees with the plain `all(is_finite)` at every position
    /// and length (including the chunk remainder).
    #[test]
    fn all_finite_matches_plain_check() {
        for len in 0..40 {
            for bad_at in 0..len {
                for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                    let mut v: Vec<f64> = (0..len).map(|i| i as f64 * 1e300 - 3.0).collect();
                    assert_eq!(all_finite(&v), v.iter().all(|x| x.is_finite()));
                    v[bad_at] = bad;
                    assert!(!all_finite(&v));
                    assert_eq!(
                        check_finite_slice("v", &v)
                            .err()
                            .map(|e| matches!(e, FilterError::NonFinite { index, .. } if index == bad_at)),
                        Some(true)
                    );
                }
            }
        }
        assert!(all_finite(&[f64::MAX, -f64::MAX, f64::MIN_POSITIVE]));
    }
}
