//! The kinematic tree: 1-DOF joints composed into 2-, 3- and 6-DOF joints, with capsule bones.

use crate::BodyError;
use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector3};
use voxtrack_core::{CANONICAL_JOINT_COUNT, CanonicalJoint, JointPositions};

/// How a single degree of freedom moves its frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DofKind {
    /// Rotation by `value` radians about `axis`.
    Revolute,
    /// Translation by `value` metres along `axis` (the root's position).
    Prismatic,
}

/// One degree of freedom (thesis §4.3.1: a rotation axis fixed at creation, an angle, limits).
///
/// Its frame is `world_from_parent * Translation(offset) * Motion(axis, value)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Dof {
    /// Name, e.g. `l_shoulder_flex`.
    pub name: String,
    /// Index of the parent DOF; `None` for the first root DOF. Always smaller than this DOF's index.
    pub parent: Option<usize>,
    /// Translation from the parent frame's origin to this frame's origin, in the parent frame (metres).
    pub offset: Vector3<f64>,
    /// Axis of rotation or translation, in the frame before this DOF's motion.
    pub axis: Unit<Vector3<f64>>,
    /// Revolute or prismatic.
    pub kind: DofKind,
    /// Lower limit (radians or metres).
    pub min: f64,
    /// Upper limit (radians or metres).
    pub max: f64,
}

impl Dof {
    /// The local motion of this DOF at `value` (limits not applied).
    pub fn local_motion(&self, value: f64) -> Isometry3<f64> {
        let at_origin = Translation3::from(self.offset);
        match self.kind {
            DofKind::Revolute => {
                Isometry3::from_parts(at_origin, UnitQuaternion::from_axis_angle(&self.axis, value))
            }
            DofKind::Prismatic => Isometry3::from_parts(
                Translation3::from(self.offset + self.axis.into_inner() * value),
                UnitQuaternion::identity(),
            ),
        }
    }

    /// `value` clamped to the limits.
    pub fn clamp(&self, value: f64) -> f64 {
        value.clamp(self.min, self.max)
    }
}

/// A rigid body part drawn as a capsule between two points of one DOF frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Bone {
    /// Name, e.g. `l_upper_arm`.
    pub name: String,
    /// The DOF whose frame the bone is rigid in.
    pub dof: usize,
    /// Capsule axis start, in the DOF frame (metres).
    pub start: Vector3<f64>,
    /// Capsule axis end, in the DOF frame (metres).
    pub end: Vector3<f64>,
    /// Capsule radius (metres).
    pub radius_m: f64,
}

impl Bone {
    /// Length of the capsule axis (metres).
    pub fn length_m(&self) -> f64 {
        (self.end - self.start).norm()
    }
}

/// Where a canonical joint sits on the model: a point fixed in one DOF frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Marker {
    /// The DOF frame.
    pub dof: usize,
    /// The point in that frame (metres).
    pub local: Vector3<f64>,
}

/// An index-based kinematic tree of single DOFs with bones and canonical-joint markers.
#[derive(Debug, Clone, PartialEq)]
pub struct Skeleton {
    dofs: Vec<Dof>,
    bones: Vec<Bone>,
    markers: [Marker; CANONICAL_JOINT_COUNT],
    /// `ancestry[k]` lists the DOFs on the path root → k (inclusive), in order.
    ancestry: Vec<Vec<usize>>,
}

impl Skeleton {
    /// Builds a skeleton, checking that parents come before children, limits are ordered and
    /// every index is valid.
    pub fn new(
        dofs: Vec<Dof>,
        bones: Vec<Bone>,
        markers: [Marker; CANONICAL_JOINT_COUNT],
    ) -> Result<Self, BodyError> {
        let mut ancestry: Vec<Vec<usize>> = Vec::with_capacity(dofs.len());
        for (i, dof) in dofs.iter().enumerate() {
            if !dof.min.is_finite() || !dof.max.is_finite() || dof.min > dof.max {
                return Err(BodyError::InvalidSkeleton {
                    reason: format!("DOF {} has limits [{}, {}]", dof.name, dof.min, dof.max),
                });
            }
            let mut path = match dof.parent {
                None => Vec::new(),
                Some(p) if p < i => ancestry[p].clone(),
                Some(p) => {
                    return Err(BodyError::InvalidSkeleton {
                        reason: format!("DOF {} (index {i}) has parent index {p}, not before it", dof.name),
                    });
                }
            };
            path.push(i);
            ancestry.push(path);
        }
        let in_range = |dof: usize, what: &str| {
            if dof < dofs.len() {
                Ok(())
            } else {
                Err(BodyError::InvalidSkeleton { reason: format!("{what} refers to DOF {dof}") })
            }
        };
        for bone in &bones {
            in_range(bone.dof, &format!("bone {}", bone.name))?;
        }
        for (joint, marker) in CanonicalJoint::ALL.iter().zip(&markers) {
            in_range(marker.dof, &format!("marker {}", joint.name()))?;
        }
        Ok(Self { dofs, bones, markers, ancestry })
    }

    /// The DOFs, parents before children.
    pub fn dofs(&self) -> &[Dof] {
        &self.dofs
    }

    /// Number of DOFs (length of a pose vector).
    pub fn dof_count(&self) -> usize {
        self.dofs.len()
    }

    /// The bones.
    pub fn bones(&self) -> &[Bone] {
        &self.bones
    }

    /// The bones, mutable (sizes only; the tree is fixed).
    pub fn bones_mut(&mut self) -> &mut [Bone] {
        &mut self.bones
    }

    /// Where each canonical joint sits.
    pub fn markers(&self) -> &[Marker; CANONICAL_JOINT_COUNT] {
        &self.markers
    }

    /// Index of the DOF with this name.
    pub fn dof_index(&self, name: &str) -> Option<usize> {
        self.dofs.iter().position(|d| d.name == name)
    }

    /// The DOFs on the path from the root to `dof`, inclusive, root first.
    pub fn ancestry(&self, dof: usize) -> &[usize] {
        &self.ancestry[dof]
    }

    /// Whether `ancestor` lies on the path from the root to `dof` (a DOF is its own ancestor).
    pub fn is_ancestor(&self, ancestor: usize, dof: usize) -> bool {
        self.ancestry[dof].binary_search(&ancestor).is_ok()
    }

    /// Clamps every value of `q` to its DOF's limits.
    pub fn clamp(&self, q: &mut [f64]) {
        for (value, dof) in q.iter_mut().zip(&self.dofs) {
            *value = dof.clamp(*value);
        }
    }

    /// Whether every value of `q` is within its limits (with `tolerance`).
    pub fn within_limits(&self, q: &[f64], tolerance: f64) -> bool {
        q.iter().zip(&self.dofs).all(|(v, d)| *v >= d.min - tolerance && *v <= d.max + tolerance)
    }

    /// Forward kinematics: the world frame of every DOF for pose `q`, written into `out`.
    ///
    /// `q` must have [`Skeleton::dof_count`] values; limits are not applied here.
    pub fn forward_into(&self, q: &[f64], out: &mut Vec<Isometry3<f64>>) {
        out.clear();
        for (dof, value) in self.dofs.iter().zip(q) {
            let local = dof.local_motion(*value);
            let world = match dof.parent {
                Some(p) => out[p] * local,
                None => local,
            };
            out.push(world);
        }
    }

    /// Forward kinematics, allocating.
    pub fn forward(&self, q: &[f64]) -> Vec<Isometry3<f64>> {
        let mut out = Vec::with_capacity(self.dofs.len());
        self.forward_into(q, &mut out);
        out
    }

    /// World position of a marker given the DOF frames from [`Skeleton::forward`].
    pub fn marker_position(&self, frames: &[Isometry3<f64>], marker: &Marker) -> Point3<f64> {
        frames[marker.dof] * Point3::from(marker.local)
    }

    /// The 16 canonical joints given the DOF frames.
    pub fn canonical_positions(&self, frames: &[Isometry3<f64>]) -> JointPositions {
        let mut out = JointPositions::zeros();
        for (slot, marker) in out.positions.iter_mut().zip(&self.markers) {
            *slot = self.marker_position(frames, marker);
        }
        out
    }

    /// World end points of a bone's capsule axis.
    pub fn bone_segment(&self, frames: &[Isometry3<f64>], bone: &Bone) -> (Point3<f64>, Point3<f64>) {
        let frame = &frames[bone.dof];
        (frame * Point3::from(bone.start), frame * Point3::from(bone.end))
    }

    /// d(world point)/d(q_j) for a point currently at `point` that moves rigidly with DOF frame
    /// `attached_to`; zero when `j` is not on its path to the root.
    pub fn point_derivative(
        &self,
        frames: &[Isometry3<f64>],
        attached_to: usize,
        point: &Point3<f64>,
        j: usize,
    ) -> Vector3<f64> {
        if !self.is_ancestor(j, attached_to) {
            return Vector3::zeros();
        }
        let frame = &frames[j];
        let axis = frame.rotation * self.dofs[j].axis.into_inner();
        match self.dofs[j].kind {
            DofKind::Revolute => axis.cross(&(point - Point3::from(frame.translation.vector))),
            DofKind::Prismatic => axis,
        }
    }
}
