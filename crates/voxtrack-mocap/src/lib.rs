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
//! - [`Motion::clip_stats`]: plausibility figures (standing height, floor contact, bone
//!   lengths, handedness); `cargo run -p voxtrack-mocap --example mocap_report` prints
//!   them for every shared clip.
//! - [`track`]: the `voxtrack-track` JSON file (truth and tracker output);
//!   [`track_from_motion`] makes ground truth from a clip.
//! - [`eval`]: [`evaluate`] / [`evaluate_paths`] → [`EvalReport`] (MPJPE, PCK@50/100,
//!   lost frames, per-joint error).
//!
//! BVH is read by our own parser, not `bvh_anim` 0.4.0: that crate keeps channel values as
//! `f32` (a write → read → FK round trip at 1e-9 m needs `f64`) and its errors carry
//! neither the file name nor the offending value. Every error here names file, line
//! (or JSON field and frame) and value; see [`MocapError`].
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
//! - Floor: the default [`FloorPolicy::KeepBvhFloor`] keeps the clip's own floor (BVH
//!   y = 0 is world z = 0). Measured over every shared clip (`cargo test -p voxtrack-mocap
//!   --test dataset -- --nocapture`), the lowest foot joint over a clip is at
//!   +0.042…+0.054 m in Bandai Namco dataset 2, −0.001…+0.042 m in dataset 1 (the toe
//!   joints sit ≈ 4 cm above the sole, so these floors are right), and −0.059…+0.014 m
//!   in the three CMU clips (CMU floors are off by a few centimetres; use
//!   [`FloorPolicy::LowestFootOverClip`] to put the lowest foot joint exactly on z = 0).
//! - Joint order: depth-first pre-order, as in the file; End Sites are kept as leaf
//!   joints named `<parent>_end`.
//! - Geometry in `f64`; time in seconds.
//!
//! # Example
//! ```
//! use voxtrack_mocap::Motion;
//! let bvh = "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n \
//!            End Site\n {\n  OFFSET 0 10 0\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.5\n0 90 0 0 0 0\n";
//! let motion = Motion::from_bvh_str(bvh)?;
//! let world_from_joint = motion.world_transforms(0)?;
//! // BVH y = 90 units (1 m per unit for an unknown skeleton) is world z = 90 m.
//! assert!((world_from_joint[0].translation.z - 90.0).abs() < 1e-12);
//! assert!((world_from_joint[1].translation.z - 100.0).abs() < 1e-12);
//! # Ok::<(), voxtrack_mocap::MocapError>(())
//! ```

mod bvh;
mod error;
pub mod eval;
mod motion;
pub mod skeletons;
mod stats;
pub mod track;

pub use bvh::{MAX_HIERARCHY_DEPTH, STRING_SOURCE};
pub use error::MocapError;
pub use eval::{EvalReport, evaluate, evaluate_paths};
pub use motion::{BvhJoint, Channel, FloorPolicy, Motion, MotionOptions, world_from_bvh_rotation};
pub use skeletons::{CanonicalMap, CanonicalRule, CanonicalSource, SkeletonKind};
pub use stats::ClipStats;
pub use track::{Track, TrackFrame, track_from_motion};
