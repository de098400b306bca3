//! voxtrack: markerless full-body motion capture from calibrated cameras.
//!
//! [`Tracker`] runs the pipeline one frame set at a time: silhouettes → voxel hull → body fit
//! (with automatic initialization and re-initialization when lost), with motion prediction by
//! an extended Kalman filter fed by the hands and head found by skin colour and by the fitted
//! pose ([`prediction`]). A camera that goes black, freezes, drops its frames or floods its
//! silhouette is excluded from carving until it recovers ([`health`]); [`robustness`] measures
//! that, a subject who leaves the workspace and comes back, and long runs. The stage crates are
//! re-exported for direct use.
//!
//! # Conventions
//! World frame right-handed, metres, z up, floor at z = 0; see each stage crate for its own.

pub mod health;
pub mod overlay;
pub mod prediction;
pub mod recognition;
pub mod robustness;
pub mod suite;
mod tracker;

pub use tracker::{
    DEFAULT_MAX_FIT_POINTS, DEFAULT_REINIT_EVERY, REMEMBER_BODY_S, StageTimings, TrackState, Tracker,
    TrackerConfig, TrackerError, dimensions_for_height,
};
pub use voxtrack_body as body;
pub use voxtrack_camera as camera;
pub use voxtrack_core as core;
pub use voxtrack_features as features;
pub use voxtrack_filter as filter;
pub use voxtrack_hull as hull;
pub use voxtrack_mocap as mocap;
pub use voxtrack_motion as motion;
pub use voxtrack_synth as synth;
