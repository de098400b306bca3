//! Camera calibration from checkerboards (issue #10).
//!
//! Work in progress.

mod board;
#[cfg(feature = "opencv")]
pub mod cv;
pub mod detect;
mod error;
mod extrinsics;
pub mod frames;
pub mod geometry;
mod intrinsics;
mod lm;

pub use board::{Board, MIN_CORNERS_PER_SIDE};
pub use detect::{DetectorConfig, canonical_order, detect_board};
pub use error::CalibError;
pub use extrinsics::{
    CameraFit, CameraObservations, ExtrinsicCalibration, ExtrinsicsConfig, board_pose, calibrate_extrinsics,
};
pub use frames::{Detections, Detector, NamedFrame, detect_all, read_inputs};
pub use intrinsics::{
    BoardView, DEFAULT_MAX_ITERATIONS, DEFAULT_MIN_VIEWS, DEFAULT_REJECT_FACTOR, DEFAULT_REJECT_MIN_RMS_PX,
    DEFAULT_REJECT_ROUNDS, IntrinsicCalibration, IntrinsicsConfig, ViewFit, calibrate_intrinsics,
};
