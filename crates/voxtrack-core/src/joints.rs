//! The 16 canonical joints every skeleton maps onto, for evaluation and export.

use crate::CoreError;
use nalgebra::Point3;
use serde::{Deserialize, Serialize};

/// Number of canonical joints.
pub const CANONICAL_JOINT_COUNT: usize = 16;

/// The canonical joints, in the fixed order used by track files and metrics.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[allow(missing_docs)] // the names say it
pub enum CanonicalJoint {
    Pelvis,
    Spine,
    Neck,
    Head,
    LShoulder,
    LElbow,
    LWrist,
    RShoulder,
    RElbow,
    RWrist,
    LHip,
    LKnee,
    LAnkle,
    RHip,
    RKnee,
    RAnkle,
}

impl CanonicalJoint {
    /// All joints in canonical order.
    pub const ALL: [CanonicalJoint; CANONICAL_JOINT_COUNT] = [
        Self::Pelvis,
        Self::Spine,
        Self::Neck,
        Self::Head,
        Self::LShoulder,
        Self::LElbow,
        Self::LWrist,
        Self::RShoulder,
        Self::RElbow,
        Self::RWrist,
        Self::LHip,
        Self::LKnee,
        Self::LAnkle,
        Self::RHip,
        Self::RKnee,
        Self::RAnkle,
    ];

    /// Position of this joint in [`CanonicalJoint::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }

    /// The snake_case name used in files (`l_shoulder`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Pelvis => "pelvis",
            Self::Spine => "spine",
            Self::Neck => "neck",
            Self::Head => "head",
            Self::LShoulder => "l_shoulder",
            Self::LElbow => "l_elbow",
            Self::LWrist => "l_wrist",
            Self::RShoulder => "r_shoulder",
            Self::RElbow => "r_elbow",
            Self::RWrist => "r_wrist",
            Self::LHip => "l_hip",
            Self::LKnee => "l_knee",
            Self::LAnkle => "l_ankle",
            Self::RHip => "r_hip",
            Self::RKnee => "r_knee",
            Self::RAnkle => "r_ankle",
        }
    }

    /// Parses a snake_case name.
    pub fn from_name(name: &str) -> Result<Self, CoreError> {
        Self::ALL
            .into_iter()
            .find(|j| j.name() == name)
            .ok_or_else(|| CoreError::UnknownJoint { name: name.to_owned() })
    }
}

/// World positions (metres, z up) of the 16 canonical joints at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointPositions {
    /// Positions indexed by [`CanonicalJoint::index`].
    pub positions: [Point3<f64>; CANONICAL_JOINT_COUNT],
}

impl JointPositions {
    /// All joints at the origin.
    pub fn zeros() -> Self {
        Self { positions: [Point3::origin(); CANONICAL_JOINT_COUNT] }
    }

    /// Position of one joint.
    pub fn get(&self, joint: CanonicalJoint) -> Point3<f64> {
        self.positions[joint.index()]
    }

    /// Sets the position of one joint.
    pub fn set(&mut self, joint: CanonicalJoint, position: Point3<f64>) {
        self.positions[joint.index()] = position;
    }

    /// Whether every coordinate is finite.
    pub fn is_finite(&self) -> bool {
        self.positions.iter().all(|p| p.coords.iter().all(|c| c.is_finite()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_in_order() {
        for (i, joint) in CanonicalJoint::ALL.into_iter().enumerate() {
            assert_eq!(joint.index(), i);
            assert_eq!(CanonicalJoint::from_name(joint.name()), Ok(joint));
        }
        assert!(CanonicalJoint::from_name("tail").is_err());
    }
}
