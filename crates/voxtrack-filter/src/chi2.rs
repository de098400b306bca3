//! Chi-square distribution: CDF and quantile, for Mahalanobis gating.
//!
//! The squared Mahalanobis distance of a `d`-dimensional Gaussian innovation follows a
//! chi-square law with `d` degrees of freedom, so the gate for "keep `p` of consistent
//! measurements" is the `p` quantile of that law. The CDF is the regularized lower incomplete
//! gamma function `P(d/2, x/2)`, evaluated by its series for `x < a + 1` and by its continued
//! fraction otherwise (Numerical Recipes §6.2); the quantile is found by bisection.

use crate::FilterError;

/// Relative accuracy of the incomplete-gamma series and continued fraction.
const GAMMA_EPS: f64 = 1e-15;
/// Iteration cap of the series and continued fraction (they converge in far fewer for the
/// degrees of freedom used by a filter, below a few hundred).
const GAMMA_MAX_ITER: usize = 10_000;
/// Smallest magnitude kept in the modified Lentz continued fraction.
const LENTZ_TINY: f64 = 1e-300;
/// Bisection stops when the bracket is this small relative to its upper end.
const QUANTILE_REL_TOL: f64 = 1e-13;
/// Bisection iteration cap (the bracket halves each time).
const QUANTILE_MAX_ITER: usize = 200;

/// Natural log of the gamma function for `z > 0` (Lanczos, g = 7, 9 terms; ~1e-15 relative).
fn ln_gamma(z: f64) -> f64 {
    const G: f64 = 7.0;
    const COEF: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if z < 0.5 {
        // Reflection: Γ(z) Γ(1 − z) = π / sin(π z).
        let pi = std::f64::consts::PI;
        return (pi / (pi * z).sin()).ln() - ln_gamma(1.0 - z);
    }
    let z = z - 1.0;
    let mut sum = COEF[0];
    for (i, c) in COEF.iter().enumerate().skip(1) {
        sum += c / (z + i as f64);
    }
    let t = z + G + 0.5;
    0.5 * (2.0 * std::f64::consts::PI).ln() + (z + 0.5) * t.ln() - t + sum.ln()
}

/// Regularized lower incomplete gamma function `P(a, x)` for `a > 0`, `x >= 0`.
fn lower_regularized_gamma(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    let log_prefactor = a * x.ln() - x - ln_gamma(a);
    if x < a + 1.0 {
        // Series: P = e^{-x} x^a / Γ(a+1) Σ x^n / ((a+1)…(a+n)).
        let mut term = 1.0 / a;
        let mut sum = term;
        let mut ap = a;
        for _ in 0..GAMMA_MAX_ITER {
            ap += 1.0;
            term *= x / ap;
            sum += term;
            if term.abs() < sum.abs() * GAMMA_EPS {
                break;
            }
        }
        (sum.ln() + log_prefactor).exp().min(1.0)
    } else {
        // Continued fraction for Q = 1 − P (modified Lentz).
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / LENTZ_TINY;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..=GAMMA_MAX_ITER {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < LENTZ_TINY {
                d = LENTZ_TINY;
            }
            c = b + an / c;
            if c.abs() < LENTZ_TINY {
                c = LENTZ_TINY;
            }
            d = 1.0 / d;
            let delta = d * c;
            h *= delta;
            if (delta - 1.0).abs() < GAMMA_EPS {
                break;
            }
        }
        let q = (h.ln() + log_prefactor).exp();
        (1.0 - q).clamp(0.0, 1.0)
    }
}

/// Chi-square CDF: probability that a chi-square variable with `dof` degrees of freedom is
/// at most `x`. Returns 0 for `x <= 0`. `dof` must be at least 1.
pub fn chi_square_cdf(x: f64, dof: usize) -> Result<f64, FilterError> {
    if dof == 0 {
        return Err(FilterError::InvalidParameter { field: "dof", requirement: "at least 1", value: 0.0 });
    }
    if x.is_nan() {
        return Err(FilterError::NonFinite { what: "chi-square argument", index: 0, value: x });
    }
    if x == f64::INFINITY {
        return Ok(1.0);
    }
    Ok(lower_regularized_gamma(0.5 * dof as f64, 0.5 * x))
}

/// Chi-square quantile: the `x` with `chi_square_cdf(x, dof) = probability`.
///
/// `probability` must lie in (0, 1); `dof` at least 1. Accurate to about 1e-12 relative.
/// Examples: `dof = 1, p = 0.997` → 8.807; `dof = 3, p = 0.997` → 13.93;
/// `dof = 3, p = 0.95` → 7.815.
pub fn chi_square_quantile(probability: f64, dof: usize) -> Result<f64, FilterError> {
    if !(probability > 0.0 && probability < 1.0) {
        return Err(FilterError::InvalidParameter {
            field: "probability",
            requirement: "in (0, 1)",
            value: probability,
        });
    }
    // Bracket: the CDF is increasing; grow the upper end until it passes `probability`.
    let mut lo = 0.0_f64;
    let mut hi = (dof as f64).max(1.0);
    while chi_square_cdf(hi, dof)? < probability {
        lo = hi;
        hi *= 2.0;
        if !hi.is_finite() {
            return Err(FilterError::InvalidParameter {
                field: "probability",
                requirement: "a quantile below f64::MAX",
                value: probability,
            });
        }
    }
    for _ in 0..QUANTILE_MAX_ITER {
        let mid = 0.5 * (lo + hi);
        if chi_square_cdf(mid, dof)? < probability {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= QUANTILE_REL_TOL * hi {
            break;
        }
    }
    Ok(0.5 * (lo + hi))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[allow(clippy::unwrap_used)]
    fn ln_gamma_matches_factorials() {
        let mut fact = 1.0_f64;
        for n in 1..20 {
            // Γ(n) = (n−1)!
            assert!((ln_gamma(n as f64) - fact.ln()).abs() < 1e-12, "n = {n}");
            fact *= n as f64;
        }
        // Γ(1/2) = √π
        let half = ln_gamma(0.5) - 0.5 * std::f64::consts::PI.ln();
        assert!(half.abs() < 1e-13);
        assert!(chi_square_cdf(1.0, 0).is_err());
    }
}
