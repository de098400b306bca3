//! Known BVH skeletons, their units, and the tables mapping them onto the canonical joints.
//!
//! # Mapping tables
//!
//! A canonical joint is either one skeleton joint's centre or the midpoint of two joint
//! centres (a point on the bone between them). Chosen anatomically:
//!
//! | canonical | CMU (these files / cgspeed names) | Bandai Namco | meaning |
//! |---|---|---|---|
//! | pelvis | mid(`LeftHip`, `RightHip`) / mid(`LeftUpLeg`, `RightUpLeg`) | mid(`UpperLeg_L`, `UpperLeg_R`) | pelvis centre = midpoint of the hip-joint centres (the skeletons' own `Hips` root sits 2 cm (Bandai Namco) to 10 cm (CMU) above it, so the root joint is not comparable across skeletons) |
//! | spine | mid(`Chest`, `Chest2`) / mid(`Spine`, `Spine1`) | mid(`Spine`, `Chest`) | middle of the spine chain, ≈ 40–50 % of pelvis→neck |
//! | neck | `Neck` / `Neck1` | `Neck` | base of the neck, at shoulder height |
//! | head | mid(`Head`, `Head_end`) | `Head` + 5 cm along its local +x | head centre-ish: CMU halfway from the skull base to the head End Site (≈ 4.6 cm); Bandai Namco 5 cm above the skull base (most of its files have a zero-length head End Site, so a fixed local offset is used) |
//! | l_shoulder | `LeftShoulder` / `LeftArm` | `UpperArm_L` | gleno-humeral joint (not the clavicle) |
//! | l_elbow | `LeftElbow` / `LeftForeArm` | `LowerArm_L` | elbow |
//! | l_wrist | `LeftWrist` / `LeftHand` | `Hand_L` | wrist |
//! | l_hip | `LeftHip` / `LeftUpLeg` | `UpperLeg_L` | hip joint (femur head) |
//! | l_knee | `LeftKnee` / `LeftLeg` | `LowerLeg_L` | knee |
//! | l_ankle | `LeftAnkle` / `LeftFoot` | `Foot_L` | ankle |
//!
//! and the same with `Right…` / `…_R` for the right side. (In the CMU files here
//! `lowerneck` sits exactly on `Chest2` (zero offset), and `LeftCollar` is the clavicle, so
//! neither is used.) "Left" is the performer's left; a test checks it on every clip.

use crate::MocapError;
use crate::motion::BvhJoint;
use nalgebra::{Isometry3, Point3, Vector3};
use voxtrack_core::{CANONICAL_JOINT_COUNT, CanonicalJoint, JointPositions};

/// Metres per CMU BVH unit: the CMU ASF files use length unit 1/0.45 inch
/// (`0.0254 / 0.45 ≈ 0.056444` m), which the common BVH conversions keep.
pub const CMU_METRES_PER_UNIT: f64 = 0.0254 / 0.45;
/// Metres per Bandai Namco BVH unit (centimetres).
pub const BANDAI_NAMCO_METRES_PER_UNIT: f64 = 0.01;

/// A skeleton family recognised from its joint names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SkeletonKind {
    /// CMU Graphics Lab 31-joint skeleton (either the `LeftHip/LeftKnee` names of the
    /// shared files or the cgspeed `LeftUpLeg/LeftLeg` names).
    Cmu,
    /// Bandai Namco Research Motion Dataset 22-joint skeleton (`joint_Root`, `Hips`, …).
    BandaiNamco,
    /// Anything else: 1 unit = 1 metre unless overridden, no canonical table.
    Unknown,
}

const CMU_MARKERS: [&str; 2] = ["LHipJoint", "RHipJoint"];
const BANDAI_MARKERS: [&str; 3] = ["joint_Root", "UpperLeg_L", "LowerArm_R"];

impl SkeletonKind {
    /// Detects the kind from the joint names.
    pub fn detect(joints: &[BvhJoint]) -> Self {
        let has = |name: &str| joints.iter().any(|j| j.name == name);
        if CMU_MARKERS.iter().all(|n| has(n)) {
            Self::Cmu
        } else if BANDAI_MARKERS.iter().all(|n| has(n)) {
            Self::BandaiNamco
        } else {
            Self::Unknown
        }
    }

    /// Metres per file unit when no override is given.
    pub fn default_metres_per_unit(self) -> f64 {
        match self {
            Self::Cmu => CMU_METRES_PER_UNIT,
            Self::BandaiNamco => BANDAI_NAMCO_METRES_PER_UNIT,
            Self::Unknown => 1.0,
        }
    }

    /// Joints counted as feet (ankles, toes, toe End Sites); empty for [`Self::Unknown`].
    pub fn foot_joint_names(self) -> &'static [&'static str] {
        match self {
            Self::Cmu => &[
                "LeftAnkle",
                "LeftToe",
                "LeftToe_end",
                "RightAnkle",
                "RightToe",
                "RightToe_end",
                "LeftFoot",
                "LeftToeBase",
                "LeftToeBase_end",
                "RightFoot",
                "RightToeBase",
                "RightToeBase_end",
            ],
            Self::BandaiNamco => &["Foot_L", "Toes_L", "Toes_L_end", "Foot_R", "Toes_R", "Toes_R_end"],
            Self::Unknown => &[],
        }
    }

    /// The top of the head (for the standing-height check): CMU `Head_end`; Bandai Namco
    /// `Head` + [`BANDAI_HEAD_TOP_M`] along its local +x. `None` for [`Self::Unknown`].
    pub fn head_top_rule(self) -> Option<CanonicalRule> {
        match self {
            Self::Cmu => Some(J(&["Head_end"])),
            Self::BandaiNamco => Some(L(&["Head"], [BANDAI_HEAD_TOP_M, 0.0, 0.0])),
            Self::Unknown => None,
        }
    }

    /// The mapping table: for each canonical joint, the rule with candidate joint names
    /// (the first name present in the skeleton is used). `None` for [`Self::Unknown`].
    pub fn canonical_rules(self) -> Option<&'static [CanonicalRule; CANONICAL_JOINT_COUNT]> {
        match self {
            Self::Cmu => Some(&CMU_RULES),
            Self::BandaiNamco => Some(&BANDAI_RULES),
            Self::Unknown => None,
        }
    }
}

/// How one canonical joint is taken from a named skeleton.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CanonicalRule {
    /// The centre of the first of these joints that exists.
    Joint(&'static [&'static str]),
    /// The midpoint of two joints (each: first candidate that exists).
    Midpoint(&'static [&'static str], &'static [&'static str]),
    /// A point fixed in a joint's local frame, given in metres along the joint's BVH axes.
    Local(&'static [&'static str], [f64; 3]),
}

use CanonicalRule::{Joint as J, Local as L, Midpoint as M};

/// Head centre above the Bandai Namco `Head` joint (skull base) along its local +x, metres:
/// half the 10 cm head End Site that some of the files give (most give a zero End Site).
pub const BANDAI_HEAD_CENTRE_M: f64 = 0.05;
/// Head top above the Bandai Namco `Head` joint along its local +x, metres (the End Site
/// length of the files that have a non-zero one).
pub const BANDAI_HEAD_TOP_M: f64 = 0.10;

static CMU_RULES: [CanonicalRule; CANONICAL_JOINT_COUNT] = [
    M(&["LeftHip", "LeftUpLeg"], &["RightHip", "RightUpLeg"]),
    M(&["Chest", "Spine"], &["Chest2", "Spine1"]),
    J(&["Neck", "Neck1"]),
    M(&["Head"], &["Head_end"]),
    J(&["LeftShoulder", "LeftArm"]),
    J(&["LeftElbow", "LeftForeArm"]),
    J(&["LeftWrist", "LeftHand"]),
    J(&["RightShoulder", "RightArm"]),
    J(&["RightElbow", "RightForeArm"]),
    J(&["RightWrist", "RightHand"]),
    J(&["LeftHip", "LeftUpLeg"]),
    J(&["LeftKnee", "LeftLeg"]),
    J(&["LeftAnkle", "LeftFoot"]),
    J(&["RightHip", "RightUpLeg"]),
    J(&["RightKnee", "RightLeg"]),
    J(&["RightAnkle", "RightFoot"]),
];

static BANDAI_RULES: [CanonicalRule; CANONICAL_JOINT_COUNT] = [
    M(&["UpperLeg_L"], &["UpperLeg_R"]),
    M(&["Spine"], &["Chest"]),
    J(&["Neck"]),
    L(&["Head"], [BANDAI_HEAD_CENTRE_M, 0.0, 0.0]),
    J(&["UpperArm_L"]),
    J(&["LowerArm_L"]),
    J(&["Hand_L"]),
    J(&["UpperArm_R"]),
    J(&["LowerArm_R"]),
    J(&["Hand_R"]),
    J(&["UpperLeg_L"]),
    J(&["LowerLeg_L"]),
    J(&["Foot_L"]),
    J(&["UpperLeg_R"]),
    J(&["LowerLeg_R"]),
    J(&["Foot_R"]),
];

/// Where one canonical joint comes from, by joint index.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CanonicalSource {
    /// This joint's centre.
    Joint(usize),
    /// Midpoint of these two joints' centres.
    Midpoint(usize, usize),
    /// `world_from_joint * offset_m`: a point fixed in the joint's (metre-scaled) frame.
    Local {
        /// The joint.
        joint: usize,
        /// Offset in metres along the joint's local BVH axes.
        offset_m: Vector3<f64>,
    },
}

impl CanonicalSource {
    /// Resolves a rule against joint names; the error names the candidates not found.
    pub fn resolve(rule: &CanonicalRule, joints: &[BvhJoint]) -> Result<Self, String> {
        let find = |names: &[&str]| {
            names
                .iter()
                .find_map(|n| joints.iter().position(|j| j.name == *n))
                .ok_or_else(|| format!("none of the joints {names:?}"))
        };
        Ok(match *rule {
            CanonicalRule::Joint(names) => Self::Joint(find(names)?),
            CanonicalRule::Midpoint(a, b) => Self::Midpoint(find(a)?, find(b)?),
            CanonicalRule::Local(names, o) => Self::Local { joint: find(names)?, offset_m: Vector3::from(o) },
        })
    }

    /// The point, given per-joint `world_from_joint` transforms (origin for a missing index).
    pub fn position(&self, world_from_joint: &[Isometry3<f64>]) -> Point3<f64> {
        let at = |i: usize| {
            world_from_joint.get(i).map(|t| Point3::from(t.translation.vector)).unwrap_or_else(Point3::origin)
        };
        match *self {
            Self::Joint(i) => at(i),
            Self::Midpoint(a, b) => nalgebra::center(&at(a), &at(b)),
            Self::Local { joint, offset_m } => {
                world_from_joint.get(joint).map(|t| t * Point3::from(offset_m)).unwrap_or_else(Point3::origin)
            }
        }
    }
}

/// A resolved mapping from a skeleton's joints onto the 16 canonical joints
/// (index `k` is [`CanonicalJoint::ALL`]`[k]`).
#[derive(Debug, Clone, PartialEq)]
pub struct CanonicalMap {
    /// One source per canonical joint, in canonical order.
    pub sources: [CanonicalSource; CANONICAL_JOINT_COUNT],
}

impl CanonicalMap {
    /// Resolves the table of `kind` against the joint names of `joints`.
    pub fn for_skeleton(kind: SkeletonKind, joints: &[BvhJoint]) -> Result<Self, MocapError> {
        let rules = kind.canonical_rules().ok_or_else(|| MocapError::NoCanonicalMap {
            source_name: "skeleton".into(),
            why: format!("no table for skeleton kind {kind:?}"),
        })?;
        Self::from_rules(rules, joints)
    }

    /// Resolves any rule table against the joint names of `joints`.
    pub fn from_rules(
        rules: &[CanonicalRule; CANONICAL_JOINT_COUNT],
        joints: &[BvhJoint],
    ) -> Result<Self, MocapError> {
        let mut sources = [CanonicalSource::Joint(0); CANONICAL_JOINT_COUNT];
        for (k, rule) in rules.iter().enumerate() {
            sources[k] =
                CanonicalSource::resolve(rule, joints).map_err(|why| MocapError::NoCanonicalMap {
                    source_name: "skeleton".into(),
                    why: format!("{}: {why}", CanonicalJoint::ALL[k].name()),
                })?;
        }
        Ok(Self { sources })
    }

    /// The largest joint index the map uses.
    pub fn max_joint_index(&self) -> Option<usize> {
        self.sources
            .iter()
            .map(|s| match *s {
                CanonicalSource::Joint(i) => i,
                CanonicalSource::Midpoint(a, b) => a.max(b),
                CanonicalSource::Local { joint, .. } => joint,
            })
            .max()
    }

    /// Canonical positions from per-joint `world_from_joint` transforms (as
    /// [`crate::Motion::world_transforms`] gives; a missing index gives the origin,
    /// [`crate::Motion`] checks indices when the map is set).
    pub fn positions(&self, world_from_joint: &[Isometry3<f64>]) -> JointPositions {
        let mut out = JointPositions::zeros();
        for (k, source) in self.sources.iter().enumerate() {
            out.positions[k] = source.position(world_from_joint);
        }
        out
    }
}
