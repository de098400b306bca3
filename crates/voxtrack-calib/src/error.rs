//! The crate's one error type.

use std::path::PathBuf;

/// Everything that can go wrong while detecting boards and calibrating.
#[derive(Debug, thiserror::Error)]
pub enum CalibError {
    /// A board description that cannot be a checkerboard.
    #[error("board {field} = {value}: {reason}")]
    InvalidBoard {
        /// The field (`cols`, `rows`, `square_m`, `spec`).
        field: &'static str,
        /// The value given.
        value: String,
        /// Why it is refused.
        reason: &'static str,
    },
    /// An image or video could not be read or decoded.
    #[error("{file}: {message}")]
    Read {
        /// The file.
        file: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// A view's corners do not match the board (count or image size).
    #[error("view `{view}`: {field} = {value}, expected {expected}")]
    ViewMismatch {
        /// The view's name (usually its file).
        view: String,
        /// The field that disagrees (`corners`, `image size`).
        field: &'static str,
        /// The value found.
        value: String,
        /// The value expected.
        expected: String,
    },
    /// Too few views with a detected board to calibrate.
    #[error(
        "{context}: the board ({cols}x{rows} inner corners) was found in {found} of {total} views, \
         at least {needed} needed{hint}"
    )]
    TooFewViews {
        /// What was being calibrated (`intrinsics`, `camera cam1`).
        context: String,
        /// Inner corners per row.
        cols: usize,
        /// Inner corners per column.
        rows: usize,
        /// Views with a full board.
        found: usize,
        /// Views given.
        total: usize,
        /// Views needed.
        needed: usize,
        /// A hint at the likely cause (a wrong `--board`, no board in the images).
        hint: String,
    },
    /// The closed-form initialization or the optimization failed (degenerate views: all
    /// boards parallel, or collinear points).
    #[error("{stage}: {reason}")]
    Degenerate {
        /// The step that failed (`homography`, `zhang`, `pose`, `refinement`).
        stage: &'static str,
        /// Why.
        reason: String,
    },
    /// A camera named in the extrinsic input is missing from the intrinsics, or twice there.
    #[error("camera `{camera}`: {reason}")]
    Camera {
        /// The camera's name.
        camera: String,
        /// What is wrong.
        reason: String,
    },
    /// An OpenCV call failed (feature `opencv`).
    #[error("opencv {call}: {message}")]
    OpenCv {
        /// The OpenCV function.
        call: &'static str,
        /// OpenCV's message.
        message: String,
    },
}
