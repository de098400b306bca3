//! Known BVH skeletons, their units, and the tables mapping them onto the canonical joints.
//!
//! # Mapping tables
//!
//! A canonical joint is either one skeleton joint's centre or the midpoint of two joint
//! centres (a point on the bone between them). Chosen anatomically:
//!
//! | canonical | CMU (these files / cgspeed names) | Bandai Namco | meaning |
//! |---|---|---|---|
//! | pelvis | `Hips` | `Hips` | pelvis centre (root of the legs and spine) |
//! | spine | mid(`Chest`, `Chest2`) / mid(`Spine`, `Spine1`) | mid(`Spine`, `Chest`) | middle of the spine chain, ≈ 40–50 % of pelvis→neck |
//! | neck | `Neck` / `Neck1` | `Neck` | base of the neck, at shoulder height |
//! | head | mid(`Head`, `Head_end`) | mid(`Head`, `Head_end`) | head centre-ish: halfway from the skull base to the head End Site |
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
use nalgebra::Point3;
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
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CanonicalRule {
    /// The centre of the first of these joints that exists.
    Joint(&'static [&'static str]),
    /// The midpoint of two joints (each: first candidate that exists).
    Midpoint(&'static [&'static str], &'static [&'static str]),
}

use CanonicalRule::{Joint as J, Midpoint as M};

static CMU_RULES: [CanonicalRule; CANONICAL_JOINT_COUNT] = [
    J(&["Hips"]),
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
    J(&["Hips"]),
    M(&["Spine"], &["Chest"]),
    J(&["Neck"]),
    M(&["Head"], &["Head_end"]),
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
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CanonicalSource {
    /// This joint's centre.
    Joint(usize),
    /// Midpoint of these two joints' centres.
    Midpoint(usize, usize),
}

/// A resolved mapping from a skeleton's joints onto the 16 canonical joints
/// (index `k` is [`CanonicalJoint::ALL`]`[k]`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CanonicalMap {
    /// One source per canonical joint, in canonical order.
    pub sources: [CanonicalSource; CANONICAL_JOINT_COUNT],
}

impl CanonicalMap {
    /// Resolves the table of `kind` against the joint names of `joints`.
    pub fn for_skeleton(kind: SkeletonKind, joints: &[BvhJoint]) -> Result<Self, MocapError> {
        let rules = kind.canonical_rules().ok_or_else(|| MocapError::NoCanonicalMap {
            source_name: String::new(),
            why: format!("no table for skeleton kind {kind:?}"),
        })?;
        Self::from_rules(rules, joints)
    }

    /// Resolves any rule table against the joint names of `joints`.
    pub fn from_rules(
        rules: &[CanonicalRule; CANONICAL_JOINT_COUNT],
        joints: &[BvhJoint],
    ) -> Result<Self, MocapError> {
        let find = |canonical: CanonicalJoint, names: &[&str]| {
            names.iter().find_map(|n| joints.iter().position(|j| j.name == *n)).ok_or_else(|| {
                MocapError::NoCanonicalMap {
                    source_name: String::new(),
                    why: format!("{}: none of the joints {names:?}", canonical.name()),
                }
            })
        };
        let mut sources = [CanonicalSource::Joint(0); CANONICAL_JOINT_COUNT];
        for (k, rule) in rules.iter().enumerate() {
            let canonical = CanonicalJoint::ALL[k];
            sources[k] = match *rule {
                CanonicalRule::Joint(names) => CanonicalSource::Joint(find(canonical, names)?),
                CanonicalRule::Midpoint(a, b) => {
                    CanonicalSource::Midpoint(find(canonical, a)?, find(canonical, b)?)
                }
            };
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
            })
            .max()
    }

    /// Canonical positions from per-joint positions (a missing index gives the origin;
    /// [`crate::Motion`] checks indices when the map is set).
    pub fn positions(&self, joint_positions: &[Point3<f64>]) -> JointPositions {
        let at = |i: usize| joint_positions.get(i).copied().unwrap_or_else(Point3::origin);
        let mut out = JointPositions::zeros();
        for (k, source) in self.sources.iter().enumerate() {
            out.positions[k] = match *source {
                CanonicalSource::Joint(i) => at(i),
                CanonicalSource::Midpoint(a, b) => nalgebra::center(&at(a), &at(b)),
            };
        }
        out
    }
}
