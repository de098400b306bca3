//! `track.bvh`: the tracked body model as a BVH hierarchy with its pose per frame.
//!
//! # Hierarchy: from the body model, channels: from the pose
//! The hierarchy is derived from the tracker's [`Skeleton`] (`voxtrack-body`): the
//! 1-DOF chains that share a centre and a name prefix (`l_shoulder_flex`, `_abduct`,
//! `_twist`) become one BVH joint (`l_shoulder`), its `OFFSET` the model's offset (so bone
//! lengths are the model's dimensions), and each DOF one rotation channel with the DOF's
//! angle (exact: every model axis is a coordinate axis). Joints with fewer than three
//! DOFs are padded with zero rotation channels, so every `JOINT` has three rotation
//! channels and the `ROOT` six (Blender's importer derives each joint's Euler order from
//! its channel order). A leaf joint ends in an `End Site`: the neck's is the head centre
//! (the canonical head), the others the farthest end of the leaf's bone capsule (hand tip,
//! toe). A canonical joint that sits off its joint's centre (the model's hips, spine,
//! shoulders and ankles: `voxtrack_body::JOINT_CENTRE_OFFSETS_M`) is a child joint
//! `<canonical name>_centre` with zero rotations and a zero End Site.
//! [`BVH_CANONICAL_RULES`] reads the canonical joints back by joint name, without the model;
//! [`BvhWriter::canonical_map`] gives them exactly. With the same skeleton, our reader's
//! forward kinematics of the file reproduces the tracker's canonical joints to the rounding
//! of the file's 6 decimals (see the crate tests).
//!
//! The hierarchy is written once, for the skeleton of the first tracked frame. When the
//! tracker later re-initializes with other body dimensions, the pose is retargeted onto
//! the file's skeleton by damped-least-squares IK (`voxtrack-body`) to the tracked
//! canonical joints, starting from the tracked angles; [`BvhFrameReport`] says so and
//! gives the remaining error.
//!
//! # Conventions (Blender's)
//! - **y up**, right-handed, **metres** (1 BVH unit = 1 m: Blender imports it at life
//!   size with its default scale 1.0; our reader reads an unknown skeleton as 1 m/unit).
//! - World (z up) to BVH: `(x, y, z) ↦ (x, z, −y)`, the inverse of
//!   [`voxtrack_mocap::world_from_bvh_rotation`], so our reader puts every joint back
//!   where the tracker had it.
//! - Rest pose (all channels zero): standing, facing BVH **+z**, left towards **+x**, as
//!   the CMU files (the model's forward +x, left +y, up +z map to BVH +z, +x, +y). The
//!   root's yaw channel therefore carries a constant +90°.
//! - Angles in degrees, 6 decimals; the root position is the pelvis frame's origin.
//! - BVH has no "missing" frame: lost frames repeat the last tracked pose, and frames
//!   before the first tracked one repeat the first tracked pose (the JSON, CSV, TRC and
//!   C3D files say which frames were lost).
//!
//! # Valid after every frame
//! `Frames:` is padded with spaces to a fixed width and rewritten in place after each
//! motion line is written. Between those two writes (microseconds) the file holds one
//! motion line more than it declares: Blender (which reads every line) takes it, our
//! strict reader reports the extra line.

use crate::ExportError;
use crate::target::{Target, check_fps, create_file};
use nalgebra::{Isometry3, Matrix3, Vector3};
use std::fmt::Write as _;
use std::fs::File;
use std::io::{Seek, Write};
use std::path::Path;
use voxtrack_body::{DampedLeastSquares, DofKind, Goal, IkSolver, Skeleton};
use voxtrack_core::{CANONICAL_JOINT_COUNT, CanonicalJoint, JointPositions};
use voxtrack_mocap::{CanonicalMap, CanonicalRule, CanonicalSource, Channel};

/// Decimals of offsets and channel values.
pub const BVH_DECIMALS: usize = 6;
/// Width the frame count is padded to (spaces), so it can be rewritten in place.
const FRAME_COUNT_WIDTH: usize = 12;
/// Offsets and axis components below this (metres, unitless) count as zero.
const ZERO_TOLERANCE: f64 = 1e-9;
/// The constant yaw (degrees) that turns the model's rest pose (facing +x) to face BVH +z.
const REST_YAW_DEG: f64 = 90.0;

/// The canonical joints by joint name in a file written from
/// [`voxtrack_body::human_skeleton`] (for [`voxtrack_mocap::CanonicalMap::from_rules`]):
/// the pelvis is the midpoint of the hips, the head the neck's End Site; the others, and each
/// hip, are their `<name>_centre` joint where the file has one (off the kinematic centre), else
/// the spine the thoracic joint and the rest the joints of the same name.
pub static BVH_CANONICAL_RULES: [CanonicalRule; CANONICAL_JOINT_COUNT] = [
    CanonicalRule::Midpoint(&["l_hip_centre", "l_hip"], &["r_hip_centre", "r_hip"]),
    CanonicalRule::Joint(&["spine_centre", "thoracic"]),
    CanonicalRule::Joint(&["neck_centre", "neck"]),
    CanonicalRule::Joint(&["neck_end"]),
    CanonicalRule::Joint(&["l_shoulder_centre", "l_shoulder"]),
    CanonicalRule::Joint(&["l_elbow_centre", "l_elbow"]),
    CanonicalRule::Joint(&["l_wrist_centre", "l_wrist"]),
    CanonicalRule::Joint(&["r_shoulder_centre", "r_shoulder"]),
    CanonicalRule::Joint(&["r_elbow_centre", "r_elbow"]),
    CanonicalRule::Joint(&["r_wrist_centre", "r_wrist"]),
    CanonicalRule::Joint(&["l_hip_centre", "l_hip"]),
    CanonicalRule::Joint(&["l_knee_centre", "l_knee"]),
    CanonicalRule::Joint(&["l_ankle_centre", "l_ankle"]),
    CanonicalRule::Joint(&["r_hip_centre", "r_hip"]),
    CanonicalRule::Joint(&["r_knee_centre", "r_knee"]),
    CanonicalRule::Joint(&["r_ankle_centre", "r_ankle"]),
];

/// `bvh_from_world`: world (z up) to BVH (y up), `(x, y, z) ↦ (x, z, −y)`.
pub fn bvh_from_world() -> Matrix3<f64> {
    Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, -1.0, 0.0)
}

/// `bvh_from_model`: the model's local axes (forward x, left y, up z) to BVH joint axes
/// (forward z, left x, up y), `(x, y, z) ↦ (y, z, x)`.
pub fn bvh_from_model() -> Matrix3<f64> {
    Matrix3::new(0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0)
}

/// Where one channel's value comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Source {
    /// Component `axis` of the root origin in BVH axes (metres).
    Position(usize),
    /// `sign · q[dof]` in degrees plus `bias_deg` (`dof` `None`: a padding channel).
    Rotation { dof: Option<usize>, sign: f64, bias_deg: f64 },
}

/// One joint (or End Site) of the written hierarchy, in file order.
#[derive(Debug, Clone, PartialEq)]
struct OutJoint {
    name: String,
    offset: Vector3<f64>,
    channels: Vec<(Channel, Source)>,
    end_site: bool,
    depth: usize,
    /// How many scopes close after this joint's line block (for the braces).
    closes: usize,
}

/// A group of DOFs that becomes one BVH joint.
#[derive(Debug, Clone)]
struct Group {
    name: String,
    dofs: Vec<usize>,
    children: Vec<usize>,
}

/// What [`BvhWriter::write_pose`] did with a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BvhFrameReport {
    /// The tracker's skeleton differed from the file's, so the pose was retargeted by IK.
    pub retargeted: bool,
    /// Largest distance (metres) between the file skeleton's canonical joints at the written
    /// (rounded) pose and the tracked joints, when those were given.
    pub max_error_m: Option<f64>,
}

/// Writes a BVH file of one body model, one pose per frame.
#[derive(Debug)]
pub struct BvhWriter<W: Write + Seek> {
    target: Target<W>,
    skeleton: Skeleton,
    joints: Vec<OutJoint>,
    /// The DOF whose frame origin is the root position.
    root_dof: usize,
    canonical: [CanonicalSource; CANONICAL_JOINT_COUNT],
    count_pos: u64,
    end: u64,
    frames: usize,
    last_line: Option<String>,
    frames_buffer: Vec<Isometry3<f64>>,
}

impl BvhWriter<File> {
    /// Creates `path` and writes the hierarchy of `skeleton` (no frames yet).
    pub fn create(path: &Path, fps: f64, skeleton: &Skeleton) -> Result<Self, ExportError> {
        let file = create_file(path)?;
        Self::new(file, path.display().to_string(), fps, skeleton)
    }
}

fn prefix(name: &str) -> &str {
    name.rsplit_once('_').map_or(name, |(p, _)| p)
}

/// `±e_j` for a unit vector that is a signed coordinate axis.
fn signed_axis(v: &Vector3<f64>) -> Option<(usize, f64)> {
    let j = v.iamax();
    let others_zero = (0..3).filter(|&k| k != j).all(|k| v[k].abs() < ZERO_TOLERANCE);
    (others_zero && (v[j].abs() - 1.0).abs() < ZERO_TOLERANCE).then(|| (j, v[j].signum()))
}

fn rotation_channel(axis: usize) -> Channel {
    [Channel::Xrotation, Channel::Yrotation, Channel::Zrotation][axis]
}

impl<W: Write + Seek> BvhWriter<W> {
    /// Writes the hierarchy of `skeleton` and an empty `MOTION` section to `inner`
    /// (positioned at its start); `name` names it in errors.
    pub fn new(
        inner: W,
        name: impl Into<String>,
        fps: f64,
        skeleton: &Skeleton,
    ) -> Result<Self, ExportError> {
        let mut target = Target::new(inner, name);
        check_fps(&target.name, fps)?;
        let unsupported =
            |reason: String| ExportError::UnsupportedSkeleton { file: target.name.clone(), reason };
        let groups = group_dofs(skeleton).map_err(unsupported)?;
        let mut joints = Vec::new();
        let mut group_joint = vec![0usize; groups.len()];
        let mut marker_node = [None; CANONICAL_JOINT_COUNT];
        let mut out =
            Emitted { joints: &mut joints, group_joint: &mut group_joint, marker_node: &mut marker_node };
        emit(skeleton, &groups, 0, 0, &mut out)
            .map_err(|reason| ExportError::UnsupportedSkeleton { file: target.name.clone(), reason })?;
        let root_dof = *groups[0].dofs.last().unwrap_or(&0);
        let mut group_of = vec![0usize; skeleton.dof_count()];
        for (g, group) in groups.iter().enumerate() {
            for &d in &group.dofs {
                group_of[d] = g;
            }
        }
        let mut canonical = [CanonicalSource::Joint(0); CANONICAL_JOINT_COUNT];
        for (k, marker) in skeleton.markers().iter().enumerate() {
            let g = group_of[marker.dof];
            let joint = group_joint[g];
            canonical[k] = if marker.local.norm() < ZERO_TOLERANCE {
                CanonicalSource::Joint(joint)
            } else if let Some(node) = marker_node[k] {
                CanonicalSource::Joint(node)
            } else {
                return Err(ExportError::UnsupportedSkeleton {
                    file: target.name.clone(),
                    reason: format!(
                        "canonical marker {k} sits off-centre on a middle DOF of {}",
                        groups[g].name
                    ),
                });
            };
        }
        let mut text = String::from("HIERARCHY\n");
        for j in &joints {
            let pad = "  ".repeat(j.depth);
            if j.end_site {
                text.push_str(&format!("{pad}End Site\n"));
            } else if j.depth == 0 {
                text.push_str(&format!("ROOT {}\n", j.name));
            } else {
                text.push_str(&format!("{pad}JOINT {}\n", j.name));
            }
            text.push_str(&format!("{pad}{{\n"));
            let o = j.offset;
            text.push_str(&format!("{pad}  OFFSET {:.d$} {:.d$} {:.d$}\n", o.x, o.y, o.z, d = BVH_DECIMALS));
            if !j.end_site {
                let names: Vec<&str> = j.channels.iter().map(|(c, _)| c.name()).collect();
                text.push_str(&format!("{pad}  CHANNELS {} {}\n", names.len(), names.join(" ")));
            }
            for c in 0..j.closes {
                text.push_str(&format!("{}}}\n", "  ".repeat(j.depth - c.min(j.depth))));
            }
        }
        text.push_str("MOTION\nFrames: ");
        let count_pos = text.len() as u64;
        text.push_str(&format!("{:<FRAME_COUNT_WIDTH$}\n", 0));
        text.push_str(&format!("Frame Time: {:.9}\n", 1.0 / fps));
        target.write_at(0, text.as_bytes(), "writing the hierarchy")?;
        Ok(Self {
            target,
            skeleton: skeleton.clone(),
            joints,
            root_dof,
            canonical,
            count_pos,
            end: text.len() as u64,
            frames: 0,
            last_line: None,
            frames_buffer: Vec::new(),
        })
    }

    /// The skeleton the hierarchy was made from.
    pub fn skeleton(&self) -> &Skeleton {
        &self.skeleton
    }

    /// Joint names in file order (End Sites as `<parent>_end`, as our reader names them).
    pub fn joint_names(&self) -> Vec<String> {
        let mut names: Vec<String> = Vec::with_capacity(self.joints.len());
        for (i, j) in self.joints.iter().enumerate() {
            if j.end_site {
                let parent = names.get(i.wrapping_sub(1)).cloned().unwrap_or_default();
                names.push(format!("{parent}_end"));
            } else {
                names.push(j.name.clone());
            }
        }
        names
    }

    /// Where each canonical joint is on the file's skeleton, by joint index in file order
    /// (for [`voxtrack_mocap::Motion::set_canonical_map`] after reading the file back).
    pub fn canonical_map(&self) -> CanonicalMap {
        CanonicalMap { sources: self.canonical }
    }

    /// Appends the pose `q` of `skeleton` (the tracker's current model); `joints` are the
    /// tracked canonical joints, used to retarget when `skeleton` is not the file's and to
    /// report the error.
    pub fn write_pose(
        &mut self,
        frame: usize,
        skeleton: &Skeleton,
        q: &[f64],
        joints: Option<&JointPositions>,
    ) -> Result<BvhFrameReport, ExportError> {
        let file = &self.target.name;
        if q.len() != skeleton.dof_count() {
            return Err(ExportError::PoseLength {
                file: file.clone(),
                frame,
                got: q.len(),
                expected: skeleton.dof_count(),
            });
        }
        if let Some(k) = q.iter().position(|v| !v.is_finite()) {
            return Err(ExportError::NonFinite {
                file: file.clone(),
                frame,
                field: format!("pose[{k}]"),
                value: q[k],
            });
        }
        let mut q_file = q.to_vec();
        let retargeted = !same_dofs_and_markers(&self.skeleton, skeleton);
        if retargeted {
            same_tree(&self.skeleton, skeleton).map_err(|reason| ExportError::SkeletonChanged {
                file: file.clone(),
                frame,
                reason,
            })?;
            if let Some(targets) = joints {
                let goals: Vec<Goal> = self
                    .skeleton
                    .markers()
                    .iter()
                    .zip(&targets.positions)
                    .map(|(marker, target)| Goal { marker: *marker, target: *target, weight: 1.0 })
                    .collect();
                DampedLeastSquares::default().solve(&self.skeleton, &mut q_file, &goals);
            }
        }
        let line = self.motion_line(&q_file);
        self.append(&line, frame)?;
        let max_error_m = joints.map(|targets| {
            let rounded = self.parse_line_pose(&q_file, &line);
            self.skeleton.forward_into(&rounded, &mut self.frames_buffer);
            let got = self.skeleton.canonical_positions(&self.frames_buffer);
            got.positions.iter().zip(&targets.positions).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max)
        });
        Ok(BvhFrameReport { retargeted, max_error_m })
    }

    /// Appends a copy of the last motion line (a lost frame holds the last pose); does
    /// nothing and returns `false` before the first pose.
    pub fn repeat_last(&mut self, frame: usize) -> Result<bool, ExportError> {
        match self.last_line.clone() {
            Some(line) => self.append(&line, frame).map(|()| true),
            None => Ok(false),
        }
    }

    /// Frames written.
    pub fn frame_count(&self) -> usize {
        self.frames
    }

    /// The output back.
    pub fn into_inner(self) -> W {
        self.target.inner
    }

    fn append(&mut self, line: &str, frame: usize) -> Result<(), ExportError> {
        let action = format!("writing frame {frame}");
        self.target.write_at(self.end, line.as_bytes(), &action)?;
        self.end += line.len() as u64;
        self.frames += 1;
        let count = format!("{:<FRAME_COUNT_WIDTH$}", self.frames);
        self.target.write_at(self.count_pos, count.as_bytes(), &action)?;
        self.last_line = Some(line.to_string());
        Ok(())
    }

    /// One motion line for pose `q` of the file's skeleton.
    fn motion_line(&mut self, q: &[f64]) -> String {
        self.skeleton.forward_into(q, &mut self.frames_buffer);
        let origin = self.frames_buffer.get(self.root_dof).map(|f| f.translation.vector).unwrap_or_default();
        let root_bvh = bvh_from_world() * origin;
        let mut line = String::new();
        for j in &self.joints {
            for (_, source) in &j.channels {
                let v = match *source {
                    Source::Position(axis) => root_bvh[axis],
                    Source::Rotation { dof, sign, bias_deg } => {
                        dof.and_then(|d| q.get(d)).map_or(0.0, |v| sign * v.to_degrees()) + bias_deg
                    }
                };
                if !line.is_empty() {
                    line.push(' ');
                }
                let _ = write!(line, "{v:.BVH_DECIMALS$}");
            }
        }
        line.push('\n');
        line
    }

    /// The pose as the file states it: `q` with the rotation DOFs replaced by the rounded
    /// channel values (root translation is taken from `q`: the check is on rotations and
    /// offsets; the root position is rounded to 1 µm only).
    fn parse_line_pose(&self, q: &[f64], line: &str) -> Vec<f64> {
        let mut out = q.to_vec();
        let values: Vec<f64> = line.split_whitespace().filter_map(|t| t.parse().ok()).collect();
        let mut k = 0;
        for j in &self.joints {
            for (_, source) in &j.channels {
                if let (Source::Rotation { dof: Some(d), sign, bias_deg }, Some(v)) = (source, values.get(k))
                    && let Some(slot) = out.get_mut(*d)
                {
                    *slot = ((v - bias_deg) / sign).to_radians();
                }
                k += 1;
            }
        }
        out
    }
}

/// Same DOF offsets/axes/kinds and markers (bone radii may differ).
fn same_dofs_and_markers(a: &Skeleton, b: &Skeleton) -> bool {
    a.dofs() == b.dofs() && a.markers() == b.markers()
}

/// Same tree: DOF names, parents, axes and kinds (offsets may differ).
fn same_tree(a: &Skeleton, b: &Skeleton) -> Result<(), String> {
    if a.dof_count() != b.dof_count() {
        return Err(format!("{} DOFs, the file has {}", b.dof_count(), a.dof_count()));
    }
    for (x, y) in a.dofs().iter().zip(b.dofs()) {
        if x.name != y.name || x.parent != y.parent || x.kind != y.kind || x.axis != y.axis {
            return Err(format!("DOF {} differs", y.name));
        }
    }
    Ok(())
}

/// Splits the DOF tree into joints (see the module docs).
fn group_dofs(skeleton: &Skeleton) -> Result<Vec<Group>, String> {
    let dofs = skeleton.dofs();
    let mut groups: Vec<Group> = Vec::new();
    let mut group_of = vec![0usize; dofs.len()];
    for (d, dof) in dofs.iter().enumerate() {
        let name = prefix(&dof.name).to_string();
        match dof.parent {
            None if d == 0 => groups.push(Group { name, dofs: vec![d], children: Vec::new() }),
            None => return Err(format!("DOF {} is a second root", dof.name)),
            Some(p) => {
                let g = group_of[p];
                let at_end = groups[g].dofs.last() == Some(&p);
                if !at_end {
                    return Err(format!("DOF {} hangs off the middle of joint {}", dof.name, groups[g].name));
                }
                let joins = dof.offset.norm() < ZERO_TOLERANCE
                    && groups[g].name == name
                    && groups[g].children.is_empty();
                if joins {
                    groups[g].dofs.push(d);
                    group_of[d] = g;
                    continue;
                }
                groups.push(Group { name, dofs: vec![d], children: Vec::new() });
                let new = groups.len() - 1;
                groups[g].children.push(new);
                group_of[d] = new;
                continue;
            }
        }
        group_of[d] = groups.len() - 1;
    }
    Ok(groups)
}

/// What [`emit`] fills in.
struct Emitted<'a> {
    joints: &'a mut Vec<OutJoint>,
    /// Each group's joint index.
    group_joint: &'a mut [usize],
    /// For an off-centre canonical marker, the joint index of the node at it: the End Site of
    /// a leaf, else a `<name>_centre` joint without rotation of its own.
    marker_node: &'a mut [Option<usize>; CANONICAL_JOINT_COUNT],
}

/// Emits group `g` and its subtree in depth-first pre-order.
fn emit(
    skeleton: &Skeleton,
    groups: &[Group],
    g: usize,
    depth: usize,
    out: &mut Emitted,
) -> Result<(), String> {
    let dofs = skeleton.dofs();
    let group = &groups[g];
    let m = bvh_from_model();
    let is_root = depth == 0;
    let first = group.dofs[0];
    let offset = if is_root { Vector3::zeros() } else { m * dofs[first].offset };
    let mut channels = Vec::new();
    if is_root {
        channels.push((Channel::Xposition, Source::Position(0)));
        channels.push((Channel::Yposition, Source::Position(1)));
        channels.push((Channel::Zposition, Source::Position(2)));
    }
    let mut used = [false; 3];
    let mut seen_revolute = false;
    for &d in &group.dofs {
        let dof = &dofs[d];
        match dof.kind {
            DofKind::Prismatic if is_root && !seen_revolute => {}
            DofKind::Prismatic => {
                return Err(format!("prismatic DOF {} outside the root's translation", dof.name));
            }
            DofKind::Revolute => {
                seen_revolute = true;
                if !is_root && dof.offset.norm() >= ZERO_TOLERANCE && d != first {
                    return Err(format!("DOF {} is off its joint's centre", dof.name));
                }
                let axis = m * dof.axis.into_inner();
                let (j, sign) = signed_axis(&axis)
                    .ok_or_else(|| format!("DOF {} turns about a tilted axis", dof.name))?;
                if used[j] {
                    return Err(format!("joint {} turns twice about one axis", group.name));
                }
                used[j] = true;
                channels.push((rotation_channel(j), Source::Rotation { dof: Some(d), sign, bias_deg: 0.0 }));
            }
        }
    }
    // Pad to three rotations; the root's first rotation must be about up (BVH y) and
    // carries the rest-pose yaw.
    let padding = if is_root { [1, 0, 2] } else { [0, 1, 2] };
    for j in padding {
        if !used[j] {
            channels.push((rotation_channel(j), Source::Rotation { dof: None, sign: 1.0, bias_deg: 0.0 }));
        }
    }
    if is_root {
        match channels.get_mut(3) {
            Some((Channel::Yrotation, Source::Rotation { bias_deg, .. })) => *bias_deg = REST_YAW_DEG,
            _ => return Err("the root's first rotation is not about the model's up axis".into()),
        }
    }
    out.group_joint[g] = out.joints.len();
    out.joints.push(OutJoint {
        name: group.name.clone(),
        offset,
        channels,
        end_site: false,
        depth,
        closes: 0,
    });
    if group.children.is_empty() {
        // The End Site: an off-centre canonical marker on this leaf (the head centre), else
        // the farthest end of the leaf's bone capsules (hand tip, toe).
        let last = *group.dofs.last().unwrap_or(&first);
        let marker =
            skeleton.markers().iter().position(|mk| mk.dof == last && mk.local.norm() >= ZERO_TOLERANCE);
        let tip = match marker {
            Some(k) => {
                out.marker_node[k] = Some(out.joints.len());
                skeleton.markers()[k].local
            }
            None => skeleton
                .bones()
                .iter()
                .filter(|b| b.dof == last)
                .flat_map(|b| [b.start, b.end])
                .max_by(|a, b| a.norm().total_cmp(&b.norm()))
                .unwrap_or_default(),
        };
        out.joints.push(OutJoint {
            name: String::new(),
            offset: m * tip,
            channels: Vec::new(),
            end_site: true,
            depth: depth + 1,
            closes: 1,
        });
    }
    // Off-centre canonical markers on the joint's own frame (not the leaf's End Site): a child
    // joint at each, its rotations zero, ending in a zero End Site.
    let last = *group.dofs.last().unwrap_or(&first);
    for (k, marker) in skeleton.markers().iter().enumerate() {
        if marker.dof != last || marker.local.norm() < ZERO_TOLERANCE || out.marker_node[k].is_some() {
            continue;
        }
        if group.children.is_empty() {
            return Err(format!("a second off-centre canonical marker on the leaf {}", group.name));
        }
        let name = CanonicalJoint::ALL[k].name();
        out.marker_node[k] = Some(out.joints.len());
        let still =
            (0..3).map(|j| (rotation_channel(j), Source::Rotation { dof: None, sign: 1.0, bias_deg: 0.0 }));
        out.joints.push(OutJoint {
            name: format!("{name}_centre"),
            offset: m * marker.local,
            channels: still.collect(),
            end_site: false,
            depth: depth + 1,
            closes: 0,
        });
        out.joints.push(OutJoint {
            name: String::new(),
            offset: Vector3::zeros(),
            channels: Vec::new(),
            end_site: true,
            depth: depth + 2,
            closes: 2,
        });
    }
    for &c in &group.children {
        emit(skeleton, groups, c, depth + 1, out)?;
    }
    if let Some(last) = out.joints.last_mut() {
        last.closes += 1;
    }
    Ok(())
}
