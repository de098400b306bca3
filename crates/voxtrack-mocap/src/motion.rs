//! [`Motion`]: a BVH skeleton with per-frame channel values, and its forward kinematics.

use crate::MocapError;
use crate::skeletons::{CanonicalMap, SkeletonKind};
use nalgebra::{Isometry3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use voxtrack_core::JointPositions;

/// One BVH channel: a translation or an Euler rotation about one of the joint's local axes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Channel {
    /// Translation along local x, in BVH units.
    Xposition,
    /// Translation along local y, in BVH units.
    Yposition,
    /// Translation along local z, in BVH units.
    Zposition,
    /// Rotation about local x, in degrees.
    Xrotation,
    /// Rotation about local y, in degrees.
    Yrotation,
    /// Rotation about local z, in degrees.
    Zrotation,
}

impl Channel {
    /// All six channels.
    pub const ALL: [Channel; 6] = [
        Self::Xposition,
        Self::Yposition,
        Self::Zposition,
        Self::Xrotation,
        Self::Yrotation,
        Self::Zrotation,
    ];

    /// The name as written in BVH files (`Zrotation`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Xposition => "Xposition",
            Self::Yposition => "Yposition",
            Self::Zposition => "Zposition",
            Self::Xrotation => "Xrotation",
            Self::Yrotation => "Yrotation",
            Self::Zrotation => "Zrotation",
        }
    }

    /// Parses a BVH channel name (ASCII case-insensitive), `None` if unknown.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|c| c.name().eq_ignore_ascii_case(name))
    }

    /// The local axis index (0 = x, 1 = y, 2 = z).
    pub fn axis(self) -> usize {
        match self {
            Self::Xposition | Self::Xrotation => 0,
            Self::Yposition | Self::Yrotation => 1,
            Self::Zposition | Self::Zrotation => 2,
        }
    }

    /// Whether this is a rotation channel.
    pub fn is_rotation(self) -> bool {
        matches!(self, Self::Xrotation | Self::Yrotation | Self::Zrotation)
    }
}

/// One joint of a BVH skeleton (an `End Site` is a joint with no channels and no children).
#[derive(Debug, Clone, PartialEq)]
pub struct BvhJoint {
    /// Joint name; End Sites are named `<parent>_end`.
    pub name: String,
    /// Index of the parent in the joint list; `None` for a root. Joints are in depth-first
    /// pre-order, as in a BVH file: a parent comes before its children and each subtree
    /// is contiguous.
    pub parent: Option<usize>,
    /// Offset from the parent joint, in the parent's frame, BVH units.
    pub offset: Vector3<f64>,
    /// Channels in the order their values appear in a motion line.
    pub channels: Vec<Channel>,
    /// Whether this joint was (or is to be written as) an `End Site`.
    pub end_site: bool,
}

/// How to put a clip's floor at world z = 0.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum FloorPolicy {
    /// Keep the clip's own floor (BVH y = 0 becomes world z = 0). The default: both the
    /// CMU and the Bandai Namco clips already stand on y = 0 (see the crate docs for figures).
    #[default]
    KeepBvhFloor,
    /// Shift vertically so that the lowest foot joint over the whole clip is at z = 0
    /// (joint centres, so the sole of a real foot ends up slightly below the floor).
    LowestFootOverClip,
    /// Subtract this height (metres, after scaling) from every world z.
    FloorHeightM(f64),
}

/// Options for turning BVH units and axes into world metres.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MotionOptions {
    /// Metres per BVH unit; `None`: by skeleton kind ([`SkeletonKind::default_metres_per_unit`]).
    pub metres_per_unit: Option<f64>,
    /// Where world z = 0 is.
    pub floor: FloorPolicy,
}

/// The rotation that takes BVH axes (y up) to world axes (z up): `(x, y, z)_bvh ↦ (x, −z, y)`.
///
/// It is +90° about x (determinant +1). BVH's +z (the way CMU and Bandai Namco performers
/// face in the rest pose) becomes world −y; BVH +x (the performer's left in the rest
/// pose) stays +x. This matches the MakeHuman avatar rig (`rig position = (x, −z, y)`).
pub fn world_from_bvh_rotation() -> Rotation3<f64> {
    Rotation3::from_matrix_unchecked(nalgebra::Matrix3::new(
        1.0, 0.0, 0.0, //
        0.0, 0.0, -1.0, //
        0.0, 1.0, 0.0,
    ))
}

/// A motion clip: skeleton, frame rate and the channel values of every frame.
///
/// The data is kept exactly as in BVH (y up, file units, Euler angles in degrees); the
/// world mapping (scale, axes, floor) is applied by the forward-kinematics methods.
#[derive(Debug, Clone)]
pub struct Motion {
    source_name: String,
    joints: Vec<BvhJoint>,
    /// Index of each joint's first channel in a frame's values.
    channel_start: Vec<usize>,
    channel_count: usize,
    frame_time_secs: f64,
    /// Frame-major: `values[frame * channel_count + channel]`.
    values: Vec<f64>,
    kind: SkeletonKind,
    metres_per_unit: f64,
    floor_height_m: f64,
    canonical: Option<CanonicalMap>,
}

impl Motion {
    /// Builds a motion from a skeleton and frame-major channel values
    /// (`values.len() == frame_count * Σ joint channels`).
    ///
    /// The skeleton is in BVH conventions (y up, file units, Euler degrees, channel
    /// order as listed per joint); `options` says how it maps to world metres. The
    /// skeleton kind (and so the default scale and canonical mapping) is detected from
    /// the joint names, exactly as when reading a file, so writing a motion to BVH and
    /// reading it back with the same options gives the same world transforms.
    ///
    /// Errors ([`MocapError::InvalidMotion`]) when the joints are not in depth-first
    /// pre-order (see [`BvhJoint::parent`]), names repeat, an End Site has channels, a value is not finite, or the
    /// lengths do not match.
    pub fn new(
        source_name: impl Into<String>,
        joints: Vec<BvhJoint>,
        frame_time_secs: f64,
        values: Vec<f64>,
        options: &MotionOptions,
    ) -> Result<Self, MocapError> {
        let source_name = source_name.into();
        let invalid = |what: String| MocapError::InvalidMotion { source_name: source_name.clone(), what };
        if joints.is_empty() {
            return Err(invalid("no joints".into()));
        }
        if !(frame_time_secs.is_finite() && frame_time_secs > 0.0) {
            return Err(invalid(format!("frame time {frame_time_secs} s is not a positive number")));
        }
        let mut channel_start = Vec::with_capacity(joints.len());
        let mut channel_count = 0;
        // The path from the current root to the previous joint: a joint's parent must be on
        // it (depth-first pre-order, as in a BVH file).
        let mut path: Vec<usize> = Vec::new();
        for (i, joint) in joints.iter().enumerate() {
            match joint.parent {
                None => path.clear(),
                Some(p) => {
                    while path.last().is_some_and(|&top| top != p) {
                        path.pop();
                    }
                    if path.is_empty() {
                        return Err(invalid(format!(
                            "joint {i} ({}) has parent {p}, which is not on the path from \
                             its root to joint {}: joints must be in depth-first order, \
                             as in a BVH file",
                            joint.name,
                            i.saturating_sub(1)
                        )));
                    }
                }
            }
            path.push(i);
            if joints[..i].iter().any(|j| j.name == joint.name) {
                return Err(invalid(format!("joint name {:?} repeats", joint.name)));
            }
            if joint.end_site && joint.parent.is_none() {
                return Err(invalid(format!("End Site {} has no parent", joint.name)));
            }
            if joint.end_site && !joint.channels.is_empty() {
                return Err(invalid(format!("End Site {} has channels", joint.name)));
            }
            if joint.end_site && joints.iter().any(|j| j.parent == Some(i)) {
                return Err(invalid(format!("End Site {} has children", joint.name)));
            }
            if !joint.offset.iter().all(|v| v.is_finite()) {
                return Err(invalid(format!("offset of {} is not finite", joint.name)));
            }
            channel_start.push(channel_count);
            channel_count += joint.channels.len();
        }
        if channel_count == 0 {
            if !values.is_empty() {
                return Err(invalid("values given but no channels".into()));
            }
        } else if !values.len().is_multiple_of(channel_count) {
            return Err(invalid(format!(
                "{} values is not a whole number of frames of {channel_count} channels",
                values.len()
            )));
        }
        if let Some(k) = values.iter().position(|v| !v.is_finite()) {
            return Err(invalid(format!(
                "value {} (frame {}, channel {}) is not finite",
                values[k],
                k / channel_count.max(1),
                k % channel_count.max(1)
            )));
        }
        let kind = SkeletonKind::detect(&joints);
        let metres_per_unit = options.metres_per_unit.unwrap_or_else(|| kind.default_metres_per_unit());
        if !(metres_per_unit.is_finite() && metres_per_unit > 0.0) {
            return Err(invalid(format!("metres per unit {metres_per_unit} is not a positive number")));
        }
        if let FloorPolicy::FloorHeightM(h) = options.floor
            && !h.is_finite()
        {
            return Err(invalid(format!("floor height {h} m is not finite")));
        }
        let canonical = CanonicalMap::for_skeleton(kind, &joints).ok();
        let mut motion = Self {
            source_name,
            joints,
            channel_start,
            channel_count,
            frame_time_secs,
            values,
            kind,
            metres_per_unit,
            floor_height_m: 0.0,
            canonical,
        };
        motion.floor_height_m = match options.floor {
            FloorPolicy::KeepBvhFloor => 0.0,
            FloorPolicy::FloorHeightM(h) => h,
            FloorPolicy::LowestFootOverClip => motion.lowest_foot_z_m().unwrap_or(0.0),
        };
        Ok(motion)
    }

    /// Name of the file (or the caller-given name) the motion came from.
    pub fn source_name(&self) -> &str {
        &self.source_name
    }

    /// The skeleton, in depth-first pre-order (file order).
    pub fn joints(&self) -> &[BvhJoint] {
        &self.joints
    }

    /// Index of the joint with this exact name.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Index of `joint`'s first channel within a frame's values.
    pub fn channel_start(&self, joint: usize) -> Option<usize> {
        self.channel_start.get(joint).copied()
    }

    /// Channels per frame.
    pub fn channel_count(&self) -> usize {
        self.channel_count
    }

    /// Seconds between frames (the header's `Frame Time`).
    pub fn frame_time_secs(&self) -> f64 {
        self.frame_time_secs
    }

    /// Frames per second (`1 / frame_time_secs`).
    pub fn fps(&self) -> f64 {
        1.0 / self.frame_time_secs
    }

    /// Number of frames.
    pub fn frame_count(&self) -> usize {
        self.values.len().checked_div(self.channel_count).unwrap_or(0)
    }

    /// Channel values of one frame (BVH units and degrees), `None` past the end.
    pub fn frame(&self, frame: usize) -> Option<&[f64]> {
        let n = self.channel_count;
        self.values.get(frame * n..(frame + 1) * n)
    }

    /// All channel values, frame-major.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// The skeleton kind detected from the joint names.
    pub fn skeleton_kind(&self) -> SkeletonKind {
        self.kind
    }

    /// Metres per BVH unit in use.
    pub fn metres_per_unit(&self) -> f64 {
        self.metres_per_unit
    }

    /// The height (metres, after scaling) subtracted from world z to put the floor at 0.
    pub fn floor_height_m(&self) -> f64 {
        self.floor_height_m
    }

    /// The canonical joint mapping in use, if the skeleton has one.
    pub fn canonical_map(&self) -> Option<&CanonicalMap> {
        self.canonical.as_ref()
    }

    /// Replaces the canonical joint mapping (for skeletons with names no table knows).
    pub fn set_canonical_map(&mut self, map: CanonicalMap) -> Result<(), MocapError> {
        if let Some(bad) = map.max_joint_index().filter(|&i| i >= self.joints.len()) {
            return Err(MocapError::NoCanonicalMap {
                source_name: self.source_name.clone(),
                why: format!("map refers to joint {bad}, skeleton has {}", self.joints.len()),
            });
        }
        self.canonical = Some(map);
        Ok(())
    }

    fn out_of_range(&self, frame: usize) -> MocapError {
        MocapError::FrameOutOfRange {
            source_name: self.source_name.clone(),
            frame,
            frame_count: self.frame_count(),
        }
    }

    /// `world_from_joint` for every joint at `frame` (index-aligned with [`Self::joints`]).
    ///
    /// World: metres, z up, floor at z = 0. The rotation is the joint's global orientation
    /// in the world (BVH global orientation, pre-multiplied by [`world_from_bvh_rotation`]);
    /// the joint's local frame is scaled to metres, so `world_from_joint * p` maps a point
    /// `p` given in metres along the joint's local BVH axes to world metres.
    pub fn world_transforms(&self, frame: usize) -> Result<Vec<Isometry3<f64>>, MocapError> {
        let mut out = Vec::with_capacity(self.joints.len());
        self.world_transforms_into(frame, &mut out)?;
        Ok(out)
    }

    /// [`Self::world_transforms`] into a reused buffer (cleared first).
    pub fn world_transforms_into(
        &self,
        frame: usize,
        out: &mut Vec<Isometry3<f64>>,
    ) -> Result<(), MocapError> {
        let values = self.frame(frame).ok_or_else(|| self.out_of_range(frame))?;
        self.pose_world_transforms_into(values, out)
    }

    /// World transforms for arbitrary channel values (one frame, BVH units and degrees);
    /// all zeros gives the rest pose. Errors when `values` has the wrong length.
    pub fn pose_world_transforms(&self, values: &[f64]) -> Result<Vec<Isometry3<f64>>, MocapError> {
        let mut out = Vec::with_capacity(self.joints.len());
        self.pose_world_transforms_into(values, &mut out)?;
        Ok(out)
    }

    /// World transforms of the rest pose: every joint at its `OFFSET`, no rotation, and
    /// position channels ignored (for binding a mesh; note the Bandai Namco rest pose is
    /// not a standing pose: its joint frames are rotated by the channels of every frame).
    pub fn rest_world_transforms(&self) -> Vec<Isometry3<f64>> {
        let mut out: Vec<Isometry3<f64>> = Vec::with_capacity(self.joints.len());
        for joint in &self.joints {
            let local = Isometry3::from_parts(Translation3::from(joint.offset), UnitQuaternion::identity());
            let global = match joint.parent.and_then(|p| out.get(p)) {
                Some(parent) => parent * local,
                None => local,
            };
            out.push(global);
        }
        self.bvh_to_world(&mut out);
        out
    }

    /// Maps `bvh_from_joint` transforms (file units) in place to `world_from_joint`.
    fn bvh_to_world(&self, transforms: &mut [Isometry3<f64>]) {
        let world_from_bvh = UnitQuaternion::from_rotation_matrix(&world_from_bvh_rotation());
        let s = self.metres_per_unit;
        let floor = Vector3::new(0.0, 0.0, self.floor_height_m);
        for t in transforms.iter_mut() {
            let translation = world_from_bvh * (t.translation.vector * s) - floor;
            *t = Isometry3::from_parts(Translation3::from(translation), world_from_bvh * t.rotation);
        }
    }

    fn pose_world_transforms_into(
        &self,
        values: &[f64],
        out: &mut Vec<Isometry3<f64>>,
    ) -> Result<(), MocapError> {
        if values.len() != self.channel_count {
            return Err(MocapError::InvalidMotion {
                source_name: self.source_name.clone(),
                what: format!(
                    "pose has {} values, skeleton has {} channels",
                    values.len(),
                    self.channel_count
                ),
            });
        }
        out.clear();
        // First in BVH units (bvh_from_joint), then map all to the world in one pass.
        for (i, joint) in self.joints.iter().enumerate() {
            let local = self.local_transform(i, joint, values);
            let global = match joint.parent.and_then(|p| out.get(p)) {
                Some(parent) => parent * local,
                None => local,
            };
            out.push(global);
        }
        self.bvh_to_world(out);
        Ok(())
    }

    /// `parent_from_joint` in BVH units: translation (the offset, with any position
    /// channel replacing its component), then the Euler rotations in channel order.
    fn local_transform(&self, i: usize, joint: &BvhJoint, values: &[f64]) -> Isometry3<f64> {
        let start = self.channel_start[i];
        let mut translation = joint.offset;
        let mut rotation = UnitQuaternion::identity();
        for (k, channel) in joint.channels.iter().enumerate() {
            let v = values[start + k];
            if channel.is_rotation() {
                let axis = match channel.axis() {
                    0 => Vector3::x_axis(),
                    1 => Vector3::y_axis(),
                    _ => Vector3::z_axis(),
                };
                rotation *= UnitQuaternion::from_axis_angle(&axis, v.to_radians());
            } else {
                translation[channel.axis()] = v;
            }
        }
        Isometry3::from_parts(Translation3::from(translation), rotation)
    }

    /// World positions (metres, z up) of every joint at `frame`.
    pub fn world_positions(&self, frame: usize) -> Result<Vec<Point3<f64>>, MocapError> {
        Ok(self.world_transforms(frame)?.iter().map(|t| Point3::from(t.translation.vector)).collect())
    }

    /// The 16 canonical joints at `frame`, world metres.
    pub fn canonical_positions(&self, frame: usize) -> Result<JointPositions, MocapError> {
        let map = self.require_canonical()?;
        Ok(map.positions(&self.world_transforms(frame)?))
    }

    /// The 16 canonical joints for every frame.
    pub fn canonical_track(&self) -> Result<Vec<JointPositions>, MocapError> {
        let map = self.require_canonical()?;
        let mut transforms = Vec::with_capacity(self.joints.len());
        let mut track = Vec::with_capacity(self.frame_count());
        for frame in 0..self.frame_count() {
            self.world_transforms_into(frame, &mut transforms)?;
            track.push(map.positions(&transforms));
        }
        Ok(track)
    }

    fn require_canonical(&self) -> Result<&CanonicalMap, MocapError> {
        self.canonical.as_ref().ok_or_else(|| MocapError::NoCanonicalMap {
            source_name: self.source_name.clone(),
            why: format!("skeleton kind {:?} has no table; use set_canonical_map", self.kind),
        })
    }

    /// Indices of the joints that count as feet (ankles, toes and toe End Sites) for this
    /// skeleton kind; for an unknown skeleton, every joint.
    pub fn foot_joints(&self) -> Vec<usize> {
        let names = self.kind.foot_joint_names();
        if names.is_empty() {
            return (0..self.joints.len()).collect();
        }
        (0..self.joints.len()).filter(|&i| names.contains(&self.joints[i].name.as_str())).collect()
    }

    /// Per-frame minimum world z (metres) over [`Self::foot_joints`].
    pub fn lowest_foot_z_per_frame_m(&self) -> Vec<f64> {
        let feet = self.foot_joints();
        let mut transforms = Vec::with_capacity(self.joints.len());
        (0..self.frame_count())
            .filter_map(|frame| {
                self.world_transforms_into(frame, &mut transforms).ok()?;
                feet.iter().filter_map(|&i| transforms.get(i)).map(|t| t.translation.z).reduce(f64::min)
            })
            .collect()
    }

    /// Lowest foot z over the clip (metres), `None` for a clip without frames.
    pub fn lowest_foot_z_m(&self) -> Option<f64> {
        self.lowest_foot_z_per_frame_m().into_iter().reduce(f64::min)
    }
}
