//! The crate's single error type.

/// Errors of the filter crate. Every variant says which quantity was wrong and by how much.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FilterError {
    /// A vector or matrix has the wrong size.
    #[error("{what}: expected size {expected}, got {actual}")]
    DimensionMismatch {
        /// The quantity, e.g. `"measurement z"` or `"process Jacobian rows"`.
        what: &'static str,
        /// Size required by the filter or model.
        expected: usize,
        /// Size received.
        actual: usize,
    },
    /// A vector or matrix holds a NaN or an infinity.
    #[error("{what} has a non-finite value {value} at index {index}")]
    NonFinite {
        /// The quantity, e.g. `"predicted state"`.
        what: &'static str,
        /// Flat (column-major for matrices) index of the first bad value.
        index: usize,
        /// The bad value.
        value: f64,
    },
    /// A scalar parameter is out of its allowed range.
    #[error("{field} must be {requirement}, got {value}")]
    InvalidParameter {
        /// Name of the parameter, e.g. `"dt_secs"`.
        field: &'static str,
        /// The allowed range in words.
        requirement: &'static str,
        /// Value received.
        value: f64,
    },
    /// A covariance could not be made symmetric positive definite.
    #[error("{what} cannot be repaired to a positive definite matrix: {reason}")]
    NotPositiveDefinite {
        /// The matrix, e.g. `"state covariance P"` or `"innovation covariance S"`.
        what: &'static str,
        /// Why the repair failed.
        reason: &'static str,
    },
}
