//! Camera calibration from checkerboards (issue #10): corner detection, intrinsics by Zhang's
//! method and Levenberg–Marquardt, extrinsics by planar PnP and bundle adjustment. Pure Rust
//! by default; OpenCV's detector, `calibrateCamera` and `VideoCapture` sit beside it behind the
//! feature `opencv` (module `cv`) for comparison and as a fallback.
//!
//! Entry points:
//! - [`read_inputs`] (images, folders, videos) → [`detect_all`] / [`detect_board`] → one
//!   [`BoardView`] per frame with a full board; [`detect_board_corners`] also returns boards
//!   partly washed out by glare ([`DetectorConfig::min_corner_fraction`]): the grid must span
//!   the whole board, so every corner kept has its board index ([`BoardView::corner_ids`]);
//! - [`calibrate_intrinsics`] → [`IntrinsicCalibration`] (camera matrix, OpenCV distortion,
//!   per-view and overall RMS, rejected views);
//! - [`calibrate_extrinsics`] → [`ExtrinsicCalibration`] (a [`voxtrack_camera::CameraRig`] in
//!   the board's world, per-camera RMS); [`board_pose`] for one view.
//!
//! # Conventions
//! - Boards count inner corners ([`Board`]: 8×6 for a board of 9×7 squares); square size in
//!   metres. Board frame: origin at the first corner, x along a row of `cols` corners, y along
//!   a column, z = x × y out of the printed face (towards the camera).
//! - Corner order: `row * cols + col`; the detector picks, of the orders with z towards the
//!   camera, the one whose first corner is highest in the image ([`canonical_order`]). A board
//!   with an odd number of squares both ways looks the same turned by 180°, so cameras on
//!   opposite sides may pick opposite origins: [`CameraObservations::turn_board`] or
//!   [`ExtrinsicsConfig::reference`] settle it.
//! - Extrinsic world: board pose 0, origin at its first corner, z up (a board lying on the
//!   floor face up), metres; `camera_from_world` into the OpenCV camera frame.
//! - Pixels: origin top-left, pixel centres at integer coordinates (as `voxtrack-camera`).
//! - Distortion: OpenCV's k1 k2 p1 p2 k3; skew fixed at zero. RMS is OpenCV's
//!   √(Σ |reprojection error|² / corners).
//! - All geometry in `f64`. Errors: one enum, [`CalibError`].
//!
//! # Measured (utrecht-4cam, see the crate's examples and the closing note)
//! With `min_corner_fraction` 0.5 (the CLI's default for intrinsics) boards are found in
//! 36/38, 39/43, 36/37 and 58/62 intrinsics frames of cam1–4 (94.7 / 90.7 / 97.3 / 93.5 %),
//! every view kept in the fit at most 0.5 px RMS (the cap [`IntrinsicsConfig::max_view_rms_px`]).
//!
//! Extrinsics (`utrecht_extrinsics` example): the board lying on the floor in
//! `camN/checkerboard.avi` (in cam1 and cam4 ~170×60 px, seen along its diagonal) is found in
//! 126 of 126 frames of every camera (by its black squares, [`detect_board_blobs`]; OpenCV's
//! `findChessboardCorners` finds it in none of their first frames, even upsampled ×3). With
//! config.xml's intrinsics each camera's pose fits the corners at 0.21 / 0.19 / 0.16 / 0.19 px
//! RMS (cam1–4); the centres lie
//! 16.4 / 7.4 / 3.4 / 10.4 cm from config.xml's (orientations 1.7 / 1.4 / 1.2 / 1.5° apart),
//! but config.xml's own poses reproject our corners at 1.69 / 1.28 / 0.94 / 1.94 px RMS (in
//! cam1 its board is 3.8 % larger in the image than the one seen): most of the distance is
//! config.xml's error, a student calibration.
//!
//! The corners of ours and OpenCV's `findChessboardCorners` + `cornerSubPix` agree to about
//! 0.1 px on the intrinsics frames; on the same corners our solver and OpenCV's
//! `calibrateCamera` agree (cam3: RMS 0.198 px both, fx 490.58 both).

mod blobs;
mod board;
mod compare;
#[cfg(feature = "opencv")]
pub mod cv;
pub mod detect;
mod error;
mod extrinsics;
pub mod frames;
pub mod geometry;
mod intrinsics;
mod lm;

pub use blobs::detect_board_blobs;
pub use board::{Board, MIN_CORNERS_PER_SIDE};
pub use compare::{CameraComparison, RigComparison, board_symmetry, compare_rigs};
pub use detect::{
    BoardCorners, DetectorConfig, MIN_PARTIAL_CORNERS, canonical_order, detect_board, detect_board_corners,
};
pub use error::CalibError;
pub use extrinsics::{
    CameraFit, CameraObservations, ExtrinsicCalibration, ExtrinsicsConfig, board_pose, calibrate_extrinsics,
};
pub use frames::{Detections, Detector, NamedFrame, detect_all, read_inputs};
pub use intrinsics::{
    BoardView, DEFAULT_CORNER_OUTLIER_PX, DEFAULT_MAX_ITERATIONS, DEFAULT_MAX_VIEW_RMS_PX, DEFAULT_MIN_VIEWS,
    DEFAULT_REJECT_FACTOR, DEFAULT_REJECT_MIN_RMS_PX, DEFAULT_REJECT_ROUNDS, IntrinsicCalibration,
    IntrinsicsConfig, ViewFit, calibrate_intrinsics,
};
