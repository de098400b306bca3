//! voxtrack: markerless full-body motion capture from calibrated cameras.
//!
//! This facade re-exports the stage crates.

pub use voxtrack_camera as camera;
pub use voxtrack_core as core;
pub use voxtrack_mocap as mocap;
