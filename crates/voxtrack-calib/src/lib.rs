//! Camera calibration from checkerboards (issue #10).
//!
//! Work in progress.

mod board;
mod error;
pub mod geometry;
mod intrinsics;
mod lm;

pub use board::{Board, MIN_CORNERS_PER_SIDE};
pub use error::CalibError;
pub use intrinsics::{
    BoardView, DEFAULT_MAX_ITERATIONS, DEFAULT_MIN_VIEWS, DEFAULT_REJECT_FACTOR, DEFAULT_REJECT_MIN_RMS_PX,
    DEFAULT_REJECT_ROUNDS, IntrinsicCalibration, IntrinsicsConfig, ViewFit, calibrate_intrinsics,
};
