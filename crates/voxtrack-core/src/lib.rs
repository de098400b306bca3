//! Types shared by every voxtrack stage.
//!
//! This crate holds only what several stages share (camera ids, timestamps, frame sets,
//! bit-packed masks, the canonical joint set and poses made of it). A type used by one stage
//! alone lives in that stage's crate.
//!
//! # Conventions
//! - World frame: right-handed, metres, **z up**, origin on the floor.
//! - Camera frame: OpenCV (x right, y down, z forward).
//! - Pixels: origin top-left, pixel centres at integer coordinates; images are row-major.
//! - Angles in radians, time in seconds ([`Timestamp`] is `f64` seconds).
//! - Geometry in `f64` (nalgebra); pixel data in `u8`.

mod frame;
mod joints;
mod mask;

pub use frame::{CameraId, FrameSet, RgbImage, Timestamp};
pub use joints::{CANONICAL_JOINT_COUNT, CanonicalJoint, JointPositions};
pub use mask::Mask;

/// Errors raised by the shared types when their inputs disagree.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CoreError {
    /// A pixel buffer does not have `width * height * channels` bytes.
    #[error("image buffer has {actual} bytes, expected {expected} for {width}x{height}")]
    BufferSize {
        /// Image width in pixels.
        width: usize,
        /// Image height in pixels.
        height: usize,
        /// Bytes expected.
        expected: usize,
        /// Bytes given.
        actual: usize,
    },
    /// An unknown canonical joint name.
    #[error("unknown canonical joint name {name:?}")]
    UnknownJoint {
        /// The name given.
        name: String,
    },
}
