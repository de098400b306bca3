//! The body: a kinematic model, inverse kinematics, and fitting to voxels.
//!
//! Entry points: [`human_skeleton`] builds the 43-DOF, 17-bone model from [`BodyDimensions`];
//! [`Skeleton::forward`] gives every DOF's world frame for a pose vector `q`;
//! [`Ccd`] and [`DampedLeastSquares`] implement [`IkSolver`]; [`estimate_shape`] measures the
//! body's segment lengths and radii from the hull over several frames.
//!
//! # Conventions
//! - World frame: right-handed, metres, z up. Model frame at zero angles: standing, arms down,
//!   facing +x, left towards +y.
//! - A pose is a `&[f64]` with one value per DOF: radians for revolute DOFs, metres for the
//!   root's three prismatic DOFs. Limits are hard: solvers clamp to them.
//! - Rotations are unit quaternions (nalgebra `Isometry3`), geometry in `f64`.

mod distance;
mod fit;
mod human;
mod ik;
mod init;
mod shape;
mod skeleton;

pub use distance::DistanceField;
pub use fit::{
    AttractionConfig, Capsules, FitConfig, FitReport, ShapeDistance, attraction_weight, closest_on_segment,
    fit_attraction, fit_levenberg_marquardt, fit_levenberg_marquardt_with_goals, fit_quality,
    fit_residual_jacobian, fit_residuals, fit_score, nearest_capsule, normal_equations,
    normal_equations_reference,
};
pub use human::{
    BodyDimensions, JOINT_CENTRE_OFFSETS_M, head_centre_marker, human_skeleton, human_skeleton_with_offsets,
    standing_pose,
};
pub use ik::{
    Ccd, DampedLeastSquares, Goal, GoalCombination, IkReport, IkSolver, goal_errors, goal_jacobian,
    joint_goals,
};
pub use init::{
    InitConfig, Initialization, Posture, estimate_radii, initialize, seated_pose, seated_top_fraction,
};
pub use shape::{
    LENGTH_GROUPS, RADIUS_GROUPS, ShapeConfig, ShapeEstimate, ShapeFrame, dimensions_from_joints,
    estimate_shape, length_group_mut, pose_floor, scaled_dimensions, subsample_points, worth_collecting,
};
pub use skeleton::{Bone, Dof, DofKind, Marker, Skeleton};

/// Errors of the body crate.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum BodyError {
    /// A body dimension is not a positive finite number.
    #[error("body dimension {field} must be positive and finite, got {value}")]
    InvalidDimension {
        /// Field of `BodyDimensions`.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// The skeleton's structure is inconsistent.
    #[error("invalid skeleton: {reason}")]
    InvalidSkeleton {
        /// What is wrong.
        reason: String,
    },
}
