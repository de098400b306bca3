//! The crate's error type.

/// Errors of the skin-feature stage.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum FeaturesError {
    /// Too few usable sample pixels to learn a skin model.
    #[error("skin model: {usable} usable sample pixels of {given} given, need at least {needed}")]
    TooFewSamples {
        /// Pixels given.
        given: usize,
        /// Pixels left after the brightness and prior gates.
        usable: usize,
        /// Minimum needed.
        needed: usize,
    },
    /// The learned chromaticity covariance is not positive definite.
    #[error("skin model: degenerate chromaticity covariance (determinant {determinant})")]
    DegenerateCovariance {
        /// Its determinant.
        determinant: f64,
    },
    /// The frame set or the masks do not have one entry per camera of the rig.
    #[error("{what}: {given} given, the rig has {cameras} cameras")]
    ViewCount {
        /// "images" or "masks".
        what: &'static str,
        /// Entries given.
        given: usize,
        /// Cameras in the rig.
        cameras: usize,
    },
    /// An image or mask does not have its camera's size.
    #[error("camera {camera}: {what} is {width}x{height}, the camera is {expected_width}x{expected_height}")]
    ViewSize {
        /// Camera index.
        camera: usize,
        /// "image" or "mask".
        what: &'static str,
        /// Given width, pixels.
        width: usize,
        /// Given height, pixels.
        height: usize,
        /// Camera width, pixels.
        expected_width: usize,
        /// Camera height, pixels.
        expected_height: usize,
    },
}
