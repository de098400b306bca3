//! Motion capture: BVH read/write, forward kinematics, the canonical joint tables,
//! track files and evaluation metrics.
//!
//! # Entry points
//! - [`Motion::from_bvh_file`] / [`Motion::from_bvh_str`] read a BVH clip; [`Motion::new`]
//!   builds one in code; [`Motion::to_bvh_string`] / [`Motion::write_bvh`] write it.
//! - [`Motion::world_transforms`] (forward kinematics, `world_from_joint` per joint),
//!   [`Motion::canonical_positions`], [`Motion::canonical_track`].
//! - [`skeletons`]: skeleton kinds (CMU 31-joint, Bandai Namco 22-joint), units, and the
//!   tables mapping them onto the 16 canonical joints.
//!
//! # Conventions
//! - A [`Motion`] stores BVH data as written: y up, file units, Euler angles in degrees,
//!   each joint's rotation the product of its rotation channels in the order listed
//!   (`Zrotation Yrotation Xrotation` → `Rz · Ry · Rx`), applied after the joint's
//!   translation (its `OFFSET`, with position channels replacing components).
//! - World (every FK output): right-handed, metres, **z up**, floor at z = 0.
//!   `world = R · (s · bvh) − (0, 0, floor)`, with `R` = [`world_from_bvh_rotation`]
//!   (`(x, y, z)_bvh ↦ (x, −z, y)`, +90° about x, det +1), `s` metres per unit
//!   ([`skeletons::CMU_METRES_PER_UNIT`] ≈ 0.056444, [`skeletons::BANDAI_NAMCO_METRES_PER_UNIT`]
//!   = 0.01, or [`MotionOptions::metres_per_unit`]), and the floor from [`FloorPolicy`].
//!   In the rest pose CMU and Bandai Namco performers face world **−y**, with their left
//!   towards **+x** (as the MakeHuman avatar rig).
//! - Floor: both datasets already stand on BVH y = 0 (the lowest foot joint over each clip
//!   is a few centimetres above it: the joints are ankle/toe centres), so the default
//!   [`FloorPolicy::KeepBvhFloor`] keeps it.
//! - Geometry in `f64`; time in seconds.

mod bvh;
mod error;
mod motion;
pub mod skeletons;
mod stats;

pub use bvh::{MAX_HIERARCHY_DEPTH, STRING_SOURCE};
pub use error::MocapError;
pub use motion::{BvhJoint, Channel, FloorPolicy, Motion, MotionOptions, world_from_bvh_rotation};
pub use skeletons::{CanonicalMap, CanonicalRule, CanonicalSource, SkeletonKind};
pub use stats::ClipStats;
pub mod eval;
pub mod track;

pub use eval::{EvalReport, evaluate};
pub use track::{Track, TrackFrame, track_from_motion};
