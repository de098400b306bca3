//! Avatars: the skinned MakeHuman mesh (the default) and a fast capsule body.
//!
//! # Retargeting (how any clip drives the MakeHuman rig)
//! The avatar is driven by the clip's 16 canonical joints (the same points that are written as
//! ground truth) plus, where the clip has them, its toe joints. That makes one method work for
//! every skeleton the mocap crate maps (CMU in both namings, Bandai Namco, the embedded
//! choreography), whatever its rest pose or joint axes:
//!
//! 1. *Body frames from bone directions.* The canonical `pelvis`, `neck` and `head` points
//!    mean different places on different skeletons (the CMU pelvis joint is 10 cm above its
//!    hip joints, its `head` is at chin height, while the rig's neck is above the shoulders),
//!    so the torso uses only points that are anatomically the same everywhere: the hip
//!    midpoint, the shoulder midpoint and the `spine` point between. The pelvis frame is
//!    built from hip-midpoint→spine (up) and right-hip→left-hip (lateral); the chest frame
//!    from spine→shoulder-midpoint and right→left shoulder; the mid-torso frame from
//!    hip-midpoint→shoulder-midpoint and both laterals. The same frames are built from the
//!    rig's rest landmarks, and the bone rotation is `R = F_clip · F_rigᵀ`.
//! 2. *Limbs by swing.* Each limb bone takes its parent's rotation and then the smallest
//!    rotation (swing) that turns the rig's rest bone direction, carried by the parent, onto
//!    the clip's bone direction: upper arm from the chest, forearm from the upper arm, thigh
//!    from the pelvis, shin from the thigh, foot from the shin (towards the toe when the clip
//!    has one; otherwise the foot keeps the shin's rotation about a vertical axis only, so it
//!    stays flat). The head swings from the chest frame towards neck→head, then turns about
//!    its own axis as the clip's head joint does (relative to the chest, calibrated per clip,
//!    see [`AvatarFit::head_forward_local`]). Twist about a limb's own axis is inherited (not
//!    measured), which is invisible on round limbs.
//! 3. *Pinned joints.* Every rig bone is attached to an anchor point: a limb joint (shoulder
//!    for the upper arm, elbow for the forearm, wrist for the hand, hip, knee, ankle), the hip
//!    or shoulder midpoint or the mid-torso point for the trunk, and for the neck and head the
//!    rig's neck base carried by the chest transform. A bone's skinning transform is
//!    `v ↦ anchor_clip + s · R · (v − anchor_rig)`, with `s` the body scale: the ratio of the
//!    clip's summed torso (hip to shoulder midpoint), arm and leg segment lengths to the
//!    rig's. So the mesh's limb joint centres sit exactly on the truth joints, the mesh takes
//!    the clip's size, and bones whose lengths differ from the rig's stretch smoothly through
//!    the blended weights. The truth `pelvis`, `spine`, `neck` and `head` points then lie
//!    inside the trunk, neck or head of the mesh (tested for every clip).
//!
//! Linear blend skinning uses each vertex's (at most [`MAX_INFLUENCES`]) largest weights from
//! `weights.cmu_mb.json`, renormalised. Only the `body` group (the first 13,380 vertices; the
//! rest are helper geometry) is drawn.
//!
//! The capsule avatar ([`CapsuleAvatar`]) draws capsules between the canonical joints: cheap,
//! but close to the kind of body model a tracker fits, so it is not the honest default.

use crate::SynthError;
use crate::raster::Cull;
use nalgebra::{Matrix3, Point3, Rotation3, Unit, UnitQuaternion, Vector3};
use rayon::prelude::*;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use voxtrack_core::{CanonicalJoint as CJ, JointPositions};

/// Number of vertices of the MakeHuman `body` group (they come first in `base.obj`).
pub const BODY_VERTEX_COUNT: usize = 13_380;
/// Skinning influences kept per vertex (the largest weights, renormalised).
pub const MAX_INFLUENCES: usize = 4;
/// Vertices per parallel skinning task.
const SKINNING_CHUNK: usize = 2048;
/// Rest-pose height (rig frame, metres) above which the torso is shirt rather than trousers.
const WAISTBAND_Z_M: f64 = 0.10;
/// Directions shorter than this (metres) are treated as undefined.
const MIN_DIRECTION_M: f64 = 1e-6;

/// Shirt albedo (sRGB 0–255).
pub const SHIRT_RGB: [f32; 3] = [46.0, 92.0, 168.0];
/// Trousers albedo.
pub const TROUSERS_RGB: [f32; 3] = [58.0, 58.0, 66.0];
/// Shoe albedo.
pub const SHOES_RGB: [f32; 3] = [34.0, 28.0, 26.0];
/// Skin albedo (face, neck, forearms, hands).
pub const SKIN_RGB: [f32; 3] = [226.0, 170.0, 136.0];
/// Hair albedo.
pub const HAIR_RGB: [f32; 3] = [62.0, 42.0, 30.0];

/// The default avatar folder: `<repo>/../shared/data/avatar/makehuman`, located from this
/// crate's source directory at compile time. A fresh clone has no `../shared`; callers then
/// fall back to the capsule avatar (see [`crate::AvatarChoice`]).
pub fn default_makehuman_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/avatar/makehuman")
}

/// What drives an avatar at one instant: the canonical joints and optional toes (world metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveFrame {
    /// The 16 canonical joints (also the ground truth).
    pub joints: JointPositions,
    /// The clip's left toe joint, if it has one.
    pub left_toe: Option<Point3<f64>>,
    /// The clip's right toe joint, if it has one.
    pub right_toe: Option<Point3<f64>>,
    /// World rotation of the clip's head joint (`world_from_joint`), if it has one: gives the
    /// head's turn about its own axis, which the joint positions do not.
    pub head_rotation: Option<UnitQuaternion<f64>>,
}

/// How an avatar is fitted to one clip (computed once per clip by [`Avatar::fit`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AvatarFit {
    /// Uniform body scale (see [`MeshAvatar::body_scale_for`]).
    pub body_scale: f64,
    /// The clip's neutral neck→head direction in the (rig rest) chest frame: the mean over
    /// the clip. The head is turned only by its deviation from this, because skeletons put
    /// their `head` point differently relative to the neck (the CMU one is at chin height).
    pub head_neutral: Vector3<f64>,
    /// The clip's mean pelvis and chest rotations relative to its mid-torso rotation.
    /// The pelvis and chest are turned only by their deviation from these, for the same
    /// reason: the `spine` point sits differently along the back on different skeletons.
    pub torso_neutral: [UnitQuaternion<f64>; 2],
    /// Which axis of the clip's head joint points where the face looks, in the joint's own
    /// frame: the mean over the clip of the chest's forward direction seen from the head
    /// joint (`None` without head rotations). Skeletons orient their joint axes differently;
    /// this makes the head's turn relative to the chest, with the clip's mean as neutral.
    pub head_forward_local: Option<Vector3<f64>>,
}

impl Default for AvatarFit {
    fn default() -> Self {
        Self {
            body_scale: 1.0,
            head_neutral: Vector3::z(),
            torso_neutral: [UnitQuaternion::identity(); 2],
            head_forward_local: None,
        }
    }
}

/// Mean of unit quaternions (normalized sum after aligning signs with the first; fine for
/// rotations that stay within a few tens of degrees of each other).
fn mean_rotation(qs: &[UnitQuaternion<f64>]) -> UnitQuaternion<f64> {
    let Some(first) = qs.first() else { return UnitQuaternion::identity() };
    let mut sum = nalgebra::Vector4::zeros();
    for q in qs {
        let v = q.as_ref().coords;
        sum += if v.dot(&first.as_ref().coords) < 0.0 { -v } else { v };
    }
    match sum.try_normalize(1e-12) {
        Some(v) => UnitQuaternion::new_unchecked(nalgebra::Quaternion::from(v)),
        None => *first,
    }
}

/// A posed triangle mesh in world coordinates, ready to shade and rasterize.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PosedMesh {
    /// Vertex positions, world metres.
    pub positions: Vec<Point3<f32>>,
    /// Unit vertex normals (area-weighted face normals), world.
    pub normals: Vec<Vector3<f32>>,
    /// Vertex albedo, 0–255.
    pub albedo: Vec<[f32; 3]>,
    /// Triangles, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
}

impl PosedMesh {
    /// Recomputes `normals` from `positions` and `triangles`.
    pub fn update_normals(&mut self) {
        self.normals.clear();
        self.normals.resize(self.positions.len(), Vector3::zeros());
        for t in &self.triangles {
            let [a, b, c] = t.map(|i| i as usize);
            let (Some(pa), Some(pb), Some(pc)) =
                (self.positions.get(a), self.positions.get(b), self.positions.get(c))
            else {
                continue;
            };
            let n = (pb - pa).cross(&(pc - pa));
            self.normals[a] += n;
            self.normals[b] += n;
            self.normals[c] += n;
        }
        for n in &mut self.normals {
            *n = n.try_normalize(1e-12).unwrap_or_else(Vector3::z);
        }
    }
}

/// The canonical landmarks the retargeting uses, as indices into [`JointPositions`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Rot {
    Pelvis,
    SpineMid,
    Chest,
    NeckBlend,
    Head,
    UpperArm(usize),
    Forearm(usize),
    Thigh(usize),
    Shin(usize),
    Foot(usize),
}

const ROT_COUNT: usize = 15;

impl Rot {
    fn index(self) -> usize {
        match self {
            Rot::Pelvis => 0,
            Rot::SpineMid => 1,
            Rot::Chest => 2,
            Rot::NeckBlend => 3,
            Rot::Head => 4,
            Rot::UpperArm(s) => 5 + s,
            Rot::Forearm(s) => 7 + s,
            Rot::Thigh(s) => 9 + s,
            Rot::Shin(s) => 11 + s,
            Rot::Foot(s) => 13 + s,
        }
    }
}

const LEFT: usize = 0;
const RIGHT: usize = 1;

/// Where a bone is pinned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Anchor {
    /// A canonical limb joint.
    Joint(CJ),
    /// Midpoint of the hip joints.
    HipMid,
    /// Midpoint of the shoulder joints.
    ShoulderMid,
    /// Midpoint of the hip and shoulder midpoints.
    TorsoMid,
    /// The rig's neck base, carried from the shoulder midpoint by the chest transform.
    NeckBase,
}

fn mid(a: Point3<f64>, b: Point3<f64>) -> Point3<f64> {
    Point3::from((a.coords + b.coords) / 2.0)
}

fn hip_mid(j: &JointPositions) -> Point3<f64> {
    mid(j.get(CJ::LHip), j.get(CJ::RHip))
}

fn shoulder_mid(j: &JointPositions) -> Point3<f64> {
    mid(j.get(CJ::LShoulder), j.get(CJ::RShoulder))
}

/// Rig bone → (anchor, rotation). Every bone of `rig.cmu_mb.json` is listed.
fn bone_binding(name: &str) -> Option<(Anchor, Rot)> {
    let pin = |(j, r): (CJ, Rot)| (Anchor::Joint(j), r);
    let side = |left: bool| if left { LEFT } else { RIGHT };
    let l = name.starts_with("Left") || name.starts_with("LHip") || name.starts_with("LThumb");
    let (shoulder, elbow, wrist, hip, knee, ankle) = if l {
        (CJ::LShoulder, CJ::LElbow, CJ::LWrist, CJ::LHip, CJ::LKnee, CJ::LAnkle)
    } else {
        (CJ::RShoulder, CJ::RElbow, CJ::RWrist, CJ::RHip, CJ::RKnee, CJ::RAnkle)
    };
    let s = side(l);
    let stripped = name.trim_start_matches("Left").trim_start_matches("Right");
    Some(match (name, stripped) {
        ("Hips" | "LHipJoint" | "RHipJoint", _) => (Anchor::HipMid, Rot::Pelvis),
        ("LowerBack", _) => (Anchor::HipMid, Rot::SpineMid),
        ("Spine", _) => (Anchor::TorsoMid, Rot::SpineMid),
        ("Spine1", _) => (Anchor::ShoulderMid, Rot::Chest),
        ("Neck", _) => (Anchor::NeckBase, Rot::NeckBlend),
        ("Neck1" | "Head", _) => (Anchor::NeckBase, Rot::Head),
        ("LThumb" | "RThumb", _) => pin((wrist, Rot::Forearm(s))),
        (_, "Shoulder") => (Anchor::ShoulderMid, Rot::Chest),
        (_, "Arm") => pin((shoulder, Rot::UpperArm(s))),
        (_, "ForeArm") => pin((elbow, Rot::Forearm(s))),
        (_, "Hand" | "FingerBase" | "HandFinger1" | "HandIndex1") => pin((wrist, Rot::Forearm(s))),
        (_, "UpLeg") => pin((hip, Rot::Thigh(s))),
        (_, "Leg") => pin((knee, Rot::Shin(s))),
        (_, "Foot" | "ToeBase") => pin((ankle, Rot::Foot(s))),
        _ => return None,
    })
}

/// The rig's rest landmarks (rig frame = world frame of the rest pose: z up, metres, facing −y).
#[derive(Debug, Clone, PartialEq)]
struct RigLandmarks {
    joints: JointPositions,
    toes: [Point3<f64>; 2],
    /// Base of the rig's neck (head of the `Neck` bone).
    neck_base: Point3<f64>,
}

#[derive(serde::Deserialize)]
struct RigJoint {
    default_position: [f64; 3],
}

#[derive(serde::Deserialize)]
struct RigBone {
    head: RigJoint,
    tail: RigJoint,
}

#[derive(serde::Deserialize)]
struct WeightsFile {
    weights: HashMap<String, Vec<(u32, f32)>>,
}

/// The skinned MakeHuman body: rest mesh, weights, colours and rest landmarks.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshAvatar {
    rest_positions: Vec<Point3<f32>>,
    albedo: Vec<[f32; 3]>,
    triangles: Vec<[u32; 3]>,
    /// Per vertex: up to [`MAX_INFLUENCES`] (bone, weight) pairs, weights summing to 1.
    influences: Vec<[(u16, f32); MAX_INFLUENCES]>,
    /// Per bone: anchor joint and rotation source.
    bindings: Vec<(Anchor, Rot)>,
    bone_names: Vec<String>,
    landmarks: RigLandmarks,
}

fn read_text(path: &Path) -> Result<String, SynthError> {
    std::fs::read_to_string(path).map_err(|source| SynthError::Io { path: path.to_owned(), source })
}

fn parse_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, SynthError> {
    serde_json::from_str(&read_text(path)?)
        .map_err(|source| SynthError::Json { path: path.to_owned(), source })
}

/// Reads the `body` group of a MakeHuman `base.obj`: rest vertices in the rig frame
/// (`(x, −z, y) / 10` of the OBJ's decimetres, y up) and triangles (quads split).
/// Rest vertices and triangles of a mesh.
type RestMesh = (Vec<Point3<f32>>, Vec<[u32; 3]>);

fn read_body_obj(path: &Path) -> Result<RestMesh, SynthError> {
    let text = read_text(path)?;
    let obj_err = |line: usize, message: String| SynthError::Obj { path: path.to_owned(), line, message };
    let mut vertices = Vec::new();
    let mut triangles = Vec::new();
    let mut in_body = false;
    for (n, line) in text.lines().enumerate() {
        let mut parts = line.split_whitespace();
        match parts.next() {
            Some("v") => {
                let mut c = [0.0f64; 3];
                for v in &mut c {
                    *v = parts
                        .next()
                        .and_then(|s| s.parse().ok())
                        .ok_or_else(|| obj_err(n + 1, format!("bad vertex line {line:?}")))?;
                }
                vertices.push(Point3::new((c[0] / 10.0) as f32, (-c[2] / 10.0) as f32, (c[1] / 10.0) as f32));
            }
            Some("g") => in_body = parts.next() == Some("body"),
            Some("f") if in_body => {
                let mut idx = Vec::with_capacity(4);
                for p in parts {
                    let i: usize = p
                        .split('/')
                        .next()
                        .and_then(|s| s.parse().ok())
                        .filter(|i| *i >= 1)
                        .ok_or_else(|| obj_err(n + 1, format!("bad face index {p:?}")))?;
                    if i > BODY_VERTEX_COUNT {
                        return Err(obj_err(n + 1, format!("body face uses vertex {i} past the body group")));
                    }
                    idx.push((i - 1) as u32);
                }
                for k in 1..idx.len().saturating_sub(1) {
                    triangles.push([idx[0], idx[k], idx[k + 1]]);
                }
            }
            _ => {}
        }
    }
    if vertices.len() < BODY_VERTEX_COUNT || triangles.is_empty() {
        return Err(SynthError::Avatar {
            path: path.to_owned(),
            message: format!(
                "{} vertices and {} body triangles: not the MakeHuman base mesh",
                vertices.len(),
                triangles.len()
            ),
        });
    }
    vertices.truncate(BODY_VERTEX_COUNT);
    Ok((vertices, triangles))
}

fn midpoint(a: [f64; 3], b: [f64; 3]) -> Point3<f64> {
    Point3::new((a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0, (a[2] + b[2]) / 2.0)
}

fn rig_landmarks(rig: &HashMap<String, RigBone>, path: &Path) -> Result<RigLandmarks, SynthError> {
    let bone = |name: &str| {
        rig.get(name).ok_or_else(|| SynthError::Avatar {
            path: path.to_owned(),
            message: format!("rig has no bone {name:?}"),
        })
    };
    let head = |name: &str| bone(name).map(|b| Point3::from(b.head.default_position));
    let mut j = JointPositions::zeros();
    j.set(CJ::Pelvis, head("Hips")?);
    j.set(CJ::Spine, midpoint(bone("Spine")?.head.default_position, bone("Spine1")?.head.default_position));
    j.set(CJ::Neck, head("Neck")?);
    let h = bone("Head")?;
    j.set(CJ::Head, midpoint(h.head.default_position, h.tail.default_position));
    for (side, prefix) in [("L", "Left"), ("R", "Right")] {
        let pick = |l: CJ, r: CJ| if side == "L" { l } else { r };
        j.set(pick(CJ::LShoulder, CJ::RShoulder), head(&format!("{prefix}Arm"))?);
        j.set(pick(CJ::LElbow, CJ::RElbow), head(&format!("{prefix}ForeArm"))?);
        j.set(pick(CJ::LWrist, CJ::RWrist), head(&format!("{prefix}Hand"))?);
        j.set(pick(CJ::LHip, CJ::RHip), head(&format!("{prefix}UpLeg"))?);
        j.set(pick(CJ::LKnee, CJ::RKnee), head(&format!("{prefix}Leg"))?);
        j.set(pick(CJ::LAnkle, CJ::RAnkle), head(&format!("{prefix}Foot"))?);
    }
    Ok(RigLandmarks {
        joints: j,
        toes: [head("LeftToeBase")?, head("RightToeBase")?],
        neck_base: head("Neck")?,
    })
}

/// Colour of a rest vertex from its dominant bone group and rest position.
fn albedo_of(
    bones: &[(u16, f32)],
    names: &[String],
    rest: &Point3<f32>,
    head_centre: &Point3<f64>,
) -> [f32; 3] {
    #[derive(Clone, Copy, PartialEq, Eq, Hash)]
    enum Region {
        Head,
        Skin,
        Torso,
        Legs,
        Feet,
    }
    let region_of = |name: &str| -> Region {
        match name {
            "Head" | "Neck1" | "Neck" => Region::Head,
            "Hips" | "LHipJoint" | "RHipJoint" | "LeftUpLeg" | "RightUpLeg" | "LeftLeg" | "RightLeg" => {
                Region::Legs
            }
            "LeftFoot" | "RightFoot" | "LeftToeBase" | "RightToeBase" => Region::Feet,
            // Long sleeves: skin shows on the hands, face and neck only.
            n if n.contains("Hand") || n.contains("Finger") || n.contains("Thumb") => Region::Skin,
            _ => Region::Torso,
        }
    };
    let mut totals: Vec<(Region, f32)> = Vec::with_capacity(4);
    for &(b, w) in bones {
        let r = names.get(b as usize).map_or(Region::Torso, |n| region_of(n));
        match totals.iter_mut().find(|(tr, _)| *tr == r) {
            Some((_, tw)) => *tw += w,
            None => totals.push((r, w)),
        }
    }
    let region = totals.iter().max_by(|a, b| a.1.total_cmp(&b.1)).map_or(Region::Torso, |(r, _)| *r);
    let (z, y) = (f64::from(rest.z), f64::from(rest.y));
    match region {
        // Hair on the crown and the back of the head; the face looks towards −y.
        Region::Head
            if z > head_centre.z + 0.035 || (z > head_centre.z - 0.04 && y > head_centre.y + 0.035) =>
        {
            HAIR_RGB
        }
        Region::Head | Region::Skin => SKIN_RGB,
        Region::Legs if z > WAISTBAND_Z_M => SHIRT_RGB,
        Region::Legs => TROUSERS_RGB,
        Region::Feet => SHOES_RGB,
        Region::Torso => SHIRT_RGB,
    }
}

impl MeshAvatar {
    /// Loads `base.obj`, `rig.cmu_mb.json` and `weights.cmu_mb.json` from a MakeHuman folder.
    pub fn load(dir: &Path) -> Result<Self, SynthError> {
        let (rest_positions, triangles) = read_body_obj(&dir.join("base.obj"))?;
        let rig_path = dir.join("rig.cmu_mb.json");
        let rig: HashMap<String, RigBone> = parse_json(&rig_path)?;
        let landmarks = rig_landmarks(&rig, &rig_path)?;
        let weights_path = dir.join("weights.cmu_mb.json");
        let weights: WeightsFile = parse_json(&weights_path)?;
        let mut bone_names: Vec<String> = weights.weights.keys().cloned().collect();
        bone_names.sort();
        let mut bindings = Vec::with_capacity(bone_names.len());
        for name in &bone_names {
            bindings.push(bone_binding(name).ok_or_else(|| SynthError::Avatar {
                path: weights_path.clone(),
                message: format!("no retargeting rule for bone {name:?}"),
            })?);
        }
        let mut per_vertex: Vec<Vec<(u16, f32)>> = vec![Vec::new(); BODY_VERTEX_COUNT];
        for (b, name) in bone_names.iter().enumerate() {
            for &(v, w) in weights.weights.get(name).map(Vec::as_slice).unwrap_or(&[]) {
                if let Some(list) = per_vertex.get_mut(v as usize)
                    && w > 0.0
                    && w.is_finite()
                {
                    list.push((b as u16, w));
                }
            }
        }
        let hips = bone_names.iter().position(|n| n == "Hips").unwrap_or(0) as u16;
        let head_centre = landmarks.joints.get(CJ::Head);
        let mut influences = Vec::with_capacity(BODY_VERTEX_COUNT);
        let mut albedo = Vec::with_capacity(BODY_VERTEX_COUNT);
        for (v, list) in per_vertex.iter_mut().enumerate() {
            list.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
            albedo.push(albedo_of(list, &bone_names, &rest_positions[v], &head_centre));
            list.truncate(MAX_INFLUENCES);
            let total: f32 = list.iter().map(|(_, w)| w).sum();
            let mut inf = [(hips, 0.0f32); MAX_INFLUENCES];
            if total > 0.0 {
                for (slot, (b, w)) in inf.iter_mut().zip(list.iter()) {
                    *slot = (*b, w / total);
                }
            } else {
                inf[0] = (hips, 1.0);
            }
            influences.push(inf);
        }
        let mut avatar =
            Self { rest_positions, albedo, triangles, influences, bindings, bone_names, landmarks };
        avatar.centre_limb_landmarks();
        Ok(avatar)
    }

    /// Moves the rig's knee, ankle, elbow and wrist points onto the centre of the mesh's cross
    /// section there: the rig's default joint positions do not all lie inside this mesh (its
    /// ankles are about 1 cm medial of the skin), and a pinned joint must be inside the body.
    fn centre_limb_landmarks(&mut self) {
        /// Half thickness of the cross-section slab, metres.
        const SLAB_HALF_M: f64 = 0.01;
        /// Farthest a cross-section vertex may be from the joint, metres.
        const SLICE_RADIUS_M: f64 = 0.12;
        let limbs = [
            (CJ::LKnee, CJ::LHip, &["LeftUpLeg", "LeftLeg"][..]),
            (CJ::RKnee, CJ::RHip, &["RightUpLeg", "RightLeg"]),
            (CJ::LAnkle, CJ::LKnee, &["LeftLeg", "LeftFoot"]),
            (CJ::RAnkle, CJ::RKnee, &["RightLeg", "RightFoot"]),
            (CJ::LElbow, CJ::LShoulder, &["LeftArm", "LeftForeArm"]),
            (CJ::RElbow, CJ::RShoulder, &["RightArm", "RightForeArm"]),
            // The skin around the wrist is mostly weighted to the finger base bone.
            (CJ::LWrist, CJ::LElbow, &["LeftForeArm", "LeftHand", "LeftFingerBase"]),
            (CJ::RWrist, CJ::RElbow, &["RightForeArm", "RightHand", "RightFingerBase"]),
        ];
        for (joint, parent, bones) in limbs {
            let ids: Vec<u16> = bones
                .iter()
                .filter_map(|b| self.bone_names.iter().position(|n| n == b))
                .map(|i| i as u16)
                .collect();
            let p = self.landmarks.joints.get(joint);
            let Some(axis) = (p - self.landmarks.joints.get(parent)).try_normalize(MIN_DIRECTION_M) else {
                continue;
            };
            let (mut lo, mut hi) = (Vector3::repeat(f64::INFINITY), Vector3::repeat(f64::NEG_INFINITY));
            let mut n = 0;
            for (v, inf) in self.rest_positions.iter().zip(&self.influences) {
                let rel = v.cast::<f64>() - p;
                let along = rel.dot(&axis);
                if along.abs() > SLAB_HALF_M
                    || (rel - axis * along).norm() > SLICE_RADIUS_M
                    || !ids.contains(&inf[0].0)
                {
                    continue;
                }
                lo = lo.inf(&rel);
                hi = hi.sup(&rel);
                n += 1;
            }
            const MIN_SLICE_VERTICES: usize = 8;
            if n >= MIN_SLICE_VERTICES {
                let centre = (lo + hi) / 2.0;
                self.landmarks.joints.set(joint, p + (centre - axis * centre.dot(&axis)));
            }
        }
    }

    /// Number of vertices drawn.
    pub fn vertex_count(&self) -> usize {
        self.rest_positions.len()
    }

    /// Number of triangles drawn.
    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// The rig's bone names, in the order skinning uses.
    pub fn bone_names(&self) -> &[String] {
        &self.bone_names
    }

    /// Rest-pose height of the body mesh (lowest to highest vertex), metres.
    pub fn rest_height_m(&self) -> f64 {
        let (lo, hi) = self
            .rest_positions
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), p| (lo.min(p.z), hi.max(p.z)));
        f64::from(hi - lo)
    }

    /// The body scale `s` that sizes the mesh to a clip: the ratio of the clip's summed spine,
    /// arm and leg segment lengths to the rig's.
    pub fn body_scale_for(&self, drive: &DriveFrame) -> f64 {
        let clip = chain_length_m(&drive.joints);
        let rig = chain_length_m(&self.landmarks.joints);
        if clip.is_finite() && clip > 0.0 && rig > 0.0 { clip / rig } else { 1.0 }
    }

    /// Fits the avatar to a clip: body scale from the first frame, neutral head direction
    /// from the mean over (up to 200 evenly spread) frames.
    pub fn fit(&self, frames: &[DriveFrame]) -> AvatarFit {
        const HEAD_SAMPLES: usize = 200;
        let Some(first) = frames.first() else { return AvatarFit::default() };
        let body_scale = self.body_scale_for(first);
        let stride = frames.len().div_ceil(HEAD_SAMPLES).max(1);
        let mut pelvis_rel = Vec::new();
        let mut chest_rel = Vec::new();
        for d in frames.iter().step_by(stride) {
            let [pelvis, mid, chest] =
                torso_rotations(&self.landmarks, d, &AvatarFit::default().torso_neutral);
            pelvis_rel.push(mid.inverse() * pelvis);
            chest_rel.push(mid.inverse() * chest);
        }
        let torso_neutral = [mean_rotation(&pelvis_rel), mean_rotation(&chest_rel)];
        let mut sum = Vector3::zeros();
        for d in frames.iter().step_by(stride) {
            let chest = torso_rotations(&self.landmarks, d, &torso_neutral)[2];
            if let Some(u) = (d.joints.get(CJ::Head) - d.joints.get(CJ::Neck)).try_normalize(MIN_DIRECTION_M)
            {
                sum += chest.inverse() * u;
            }
        }
        let rig_neutral = (self.landmarks.joints.get(CJ::Head) - self.landmarks.joints.get(CJ::Neck))
            .try_normalize(MIN_DIRECTION_M)
            .unwrap_or(Vector3::z());
        let sampled: Vec<DriveFrame> = frames.iter().step_by(stride).copied().collect();
        AvatarFit {
            body_scale,
            head_neutral: sum.try_normalize(MIN_DIRECTION_M).unwrap_or(rig_neutral),
            torso_neutral,
            head_forward_local: head_forward_local(&self.landmarks, &sampled, &torso_neutral),
        }
    }

    /// Poses the mesh for one frame into `out` (allocation-free once `out` has its size).
    pub fn pose(&self, drive: &DriveFrame, fit: &AvatarFit, out: &mut PosedMesh) {
        let body_scale = fit.body_scale;
        let rotations = retarget_rotations(&self.landmarks, drive, fit);
        let (c, r) = (&drive.joints, &self.landmarks.joints);
        let rig_neck = self.landmarks.neck_base;
        let clip_neck =
            shoulder_mid(c) + rotations[Rot::Chest.index()] * ((rig_neck - shoulder_mid(r)) * body_scale);
        let anchor = |a: Anchor| -> (Point3<f64>, Point3<f64>) {
            match a {
                Anchor::Joint(j) => (c.get(j), r.get(j)),
                Anchor::HipMid => (hip_mid(c), hip_mid(r)),
                Anchor::ShoulderMid => (shoulder_mid(c), shoulder_mid(r)),
                Anchor::TorsoMid => (mid(hip_mid(c), shoulder_mid(c)), mid(hip_mid(r), shoulder_mid(r))),
                Anchor::NeckBase => (clip_neck, rig_neck),
            }
        };
        // Per bone: v' = A v + t with A = s R, t = anchor_clip − A anchor_rig.
        let mut bones: Vec<(Matrix3<f32>, Vector3<f32>)> = Vec::with_capacity(self.bindings.len());
        for &(a, rot) in &self.bindings {
            let m = rotations[rot.index()].to_rotation_matrix().into_inner() * body_scale;
            let (clip_p, rig_p) = anchor(a);
            let t = clip_p.coords - m * rig_p.coords;
            bones.push((m.cast::<f32>(), t.cast::<f32>()));
        }
        // Linear blend skinning, in parallel chunks (reuses `out.positions`' allocation).
        self.rest_positions
            .par_iter()
            .zip(self.influences.par_iter())
            .with_min_len(SKINNING_CHUNK)
            .map(|(p, inf)| {
                let mut acc = Vector3::<f32>::zeros();
                for &(b, w) in inf {
                    if w > 0.0 {
                        let (a, t) = &bones[b as usize];
                        acc += (a * p.coords + t) * w;
                    }
                }
                Point3::from(acc)
            })
            .collect_into_vec(&mut out.positions);
        if out.triangles.len() != self.triangles.len() {
            out.triangles.clone_from(&self.triangles);
            out.albedo.clone_from(&self.albedo);
        }
        out.update_normals();
    }
}

fn chain_length_m(j: &JointPositions) -> f64 {
    let d = |a: CJ, b: CJ| (j.get(a) - j.get(b)).norm();
    (shoulder_mid(j) - hip_mid(j)).norm()
        + d(CJ::LShoulder, CJ::LElbow)
        + d(CJ::LElbow, CJ::LWrist)
        + d(CJ::RShoulder, CJ::RElbow)
        + d(CJ::RElbow, CJ::RWrist)
        + d(CJ::LHip, CJ::LKnee)
        + d(CJ::LKnee, CJ::LAnkle)
        + d(CJ::RHip, CJ::RKnee)
        + d(CJ::RKnee, CJ::RAnkle)
}

/// The smallest rotation taking direction `from` onto `to` (identity if either is degenerate;
/// a half turn about a perpendicular axis if they are opposite).
fn swing(from: &Vector3<f64>, to: &Vector3<f64>) -> UnitQuaternion<f64> {
    let (Some(a), Some(b)) = (from.try_normalize(MIN_DIRECTION_M), to.try_normalize(MIN_DIRECTION_M)) else {
        return UnitQuaternion::identity();
    };
    UnitQuaternion::rotation_between(&a, &b).unwrap_or_else(|| {
        let helper = if a.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
        UnitQuaternion::from_axis_angle(&Unit::new_normalize(a.cross(&helper)), std::f64::consts::PI)
    })
}

/// Orthonormal frame [lateral, forward, up] from an up direction and a lateral hint.
fn body_frame(up: &Vector3<f64>, lateral: &Vector3<f64>) -> Option<Rotation3<f64>> {
    let e_up = up.try_normalize(MIN_DIRECTION_M)?;
    let e_lat = (lateral - e_up * lateral.dot(&e_up)).try_normalize(MIN_DIRECTION_M)?;
    let e_fwd = e_up.cross(&e_lat);
    Some(Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[e_lat, e_fwd, e_up])))
}

fn frame_rotation(clip: Option<Rotation3<f64>>, rig: Option<Rotation3<f64>>) -> UnitQuaternion<f64> {
    match (clip, rig) {
        (Some(c), Some(r)) => UnitQuaternion::from_rotation_matrix(&(c * r.transpose())),
        _ => UnitQuaternion::identity(),
    }
}

fn blend(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>, t: f64) -> UnitQuaternion<f64> {
    a.try_slerp(b, t, 1e-9).unwrap_or(*a)
}

/// The rig's forward direction (it faces −y in its rest pose).
const RIG_FORWARD: Vector3<f64> = Vector3::new(0.0, -1.0, 0.0);
/// Largest head turn about its own axis relative to the chest applied, radians.
const MAX_HEAD_TWIST_RAD: f64 = 1.4;

/// The mean, over `frames`, of the chest's forward direction in the head joint's frame.
fn head_forward_local(
    rig: &RigLandmarks,
    frames: &[DriveFrame],
    torso_neutral: &[UnitQuaternion<f64>; 2],
) -> Option<Vector3<f64>> {
    let mut sum = Vector3::zeros();
    for d in frames {
        let q = d.head_rotation?;
        let chest = torso_rotations(rig, d, torso_neutral)[2];
        sum += q.inverse() * (chest * RIG_FORWARD);
    }
    sum.try_normalize(MIN_DIRECTION_M)
}

/// Adds to `head` (a rotation of the rig's head) the turn about the head's own axis that
/// makes the rig's face look where the clip's head joint says.
fn twist_head(
    head: UnitQuaternion<f64>,
    rig_head_dir: &Vector3<f64>,
    drive: &DriveFrame,
    fit: &AvatarFit,
) -> UnitQuaternion<f64> {
    const MIN_PROJECTED: f64 = 0.2;
    let (Some(q), Some(local)) = (drive.head_rotation, fit.head_forward_local) else { return head };
    let axis = head * rig_head_dir;
    let flat = |v: Vector3<f64>| (v - axis * v.dot(&axis)).try_normalize(MIN_PROJECTED);
    let (Some(have), Some(want)) = (flat(head * RIG_FORWARD), flat(q * local)) else { return head };
    let angle =
        axis.dot(&have.cross(&want)).atan2(have.dot(&want)).clamp(-MAX_HEAD_TWIST_RAD, MAX_HEAD_TWIST_RAD);
    UnitQuaternion::from_axis_angle(&Unit::new_unchecked(axis), angle) * head
}

/// Pelvis, mid-torso and chest rotations (see the module docs).
fn torso_rotations(
    rig: &RigLandmarks,
    drive: &DriveFrame,
    neutral: &[UnitQuaternion<f64>; 2],
) -> [UnitQuaternion<f64>; 3] {
    let (c, r) = (&drive.joints, &rig.joints);
    #[derive(Clone, Copy)]
    enum Up {
        Pelvis,
        Torso,
        Chest,
    }
    #[derive(Clone, Copy)]
    enum Lateral {
        Hips,
        Shoulders,
        Both,
    }
    let frame = |j: &JointPositions, up: Up, lat: Lateral| {
        let hips = j.get(CJ::LHip) - j.get(CJ::RHip);
        let shoulders = j.get(CJ::LShoulder) - j.get(CJ::RShoulder);
        let l = match lat {
            Lateral::Hips => hips,
            Lateral::Shoulders => shoulders,
            Lateral::Both => hips + shoulders,
        };
        let u = match up {
            Up::Pelvis => j.get(CJ::Spine) - hip_mid(j),
            Up::Torso => shoulder_mid(j) - hip_mid(j),
            Up::Chest => shoulder_mid(j) - j.get(CJ::Spine),
        };
        body_frame(&u, &l)
    };
    let pelvis = frame_rotation(frame(c, Up::Pelvis, Lateral::Hips), frame(r, Up::Pelvis, Lateral::Hips));
    let mid = frame_rotation(frame(c, Up::Torso, Lateral::Both), frame(r, Up::Torso, Lateral::Both));
    let chest =
        frame_rotation(frame(c, Up::Chest, Lateral::Shoulders), frame(r, Up::Chest, Lateral::Shoulders));
    // Keep only the deviation of pelvis and chest from the clip's neutral (relative to mid).
    [
        mid * neutral[0].inverse() * mid.inverse() * pelvis,
        mid,
        mid * neutral[1].inverse() * mid.inverse() * chest,
    ]
}

/// The rotations of the retargeting (see the module docs), indexed by `Rot::index`.
fn retarget_rotations(
    rig: &RigLandmarks,
    drive: &DriveFrame,
    fit: &AvatarFit,
) -> [UnitQuaternion<f64>; ROT_COUNT] {
    let (c, r) = (&drive.joints, &rig.joints);
    let head_neutral = &fit.head_neutral;
    let [pelvis, mid, chest] = torso_rotations(rig, drive, &fit.torso_neutral);
    let limb = |parent: &UnitQuaternion<f64>, a: CJ, b: CJ| {
        swing(&(parent * (r.get(b) - r.get(a))), &(c.get(b) - c.get(a))) * parent
    };
    // The head turns by the clip's deviation from its neutral head direction (in the chest
    // frame), applied to the rig's own neutral direction.
    let rig_head = (r.get(CJ::Head) - r.get(CJ::Neck)).try_normalize(MIN_DIRECTION_M).unwrap_or(Vector3::z());
    let clip_head = chest.inverse() * (c.get(CJ::Head) - c.get(CJ::Neck));
    let corrected = swing(head_neutral, &rig_head) * clip_head;
    let head = twist_head(chest * swing(&rig_head, &corrected), &rig_head, drive, fit);
    let mut out = [UnitQuaternion::identity(); ROT_COUNT];
    out[Rot::Pelvis.index()] = pelvis;
    out[Rot::SpineMid.index()] = mid;
    out[Rot::Chest.index()] = chest;
    out[Rot::NeckBlend.index()] = blend(&chest, &head, 0.5);
    out[Rot::Head.index()] = head;
    let sides = [
        (LEFT, CJ::LShoulder, CJ::LElbow, CJ::LWrist, CJ::LHip, CJ::LKnee, CJ::LAnkle, drive.left_toe),
        (RIGHT, CJ::RShoulder, CJ::RElbow, CJ::RWrist, CJ::RHip, CJ::RKnee, CJ::RAnkle, drive.right_toe),
    ];
    for (s, sh, el, wr, hip, knee, ankle, toe) in sides {
        let upper = limb(&chest, sh, el);
        out[Rot::UpperArm(s).index()] = upper;
        out[Rot::Forearm(s).index()] = limb(&upper, el, wr);
        let thigh = limb(&pelvis, hip, knee);
        let shin = limb(&thigh, knee, ankle);
        out[Rot::Thigh(s).index()] = thigh;
        out[Rot::Shin(s).index()] = shin;
        out[Rot::Foot(s).index()] = match toe {
            Some(t) => swing(&(shin * (rig.toes[s] - r.get(ankle))), &(t - c.get(ankle))) * shin,
            None => {
                // Keep only the heading of the shin's rotation, so the foot stays flat.
                let fwd = shin * Vector3::new(0.0, -1.0, 0.0);
                let heading = fwd.y.atan2(fwd.x) - (-std::f64::consts::FRAC_PI_2);
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), heading)
            }
        };
    }
    out
}

/// One capsule of the capsule avatar: between two canonical joints, or a sphere when equal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CapsuleSpec {
    /// One end.
    pub from: CJ,
    /// Other end.
    pub to: CJ,
    /// Radius, metres (before body scaling).
    pub radius_m: f64,
    /// Albedo.
    pub albedo: [f32; 3],
}

/// Rings per hemisphere of a capsule.
const CAPSULE_RINGS: usize = 4;
/// Vertices around a capsule ring.
const CAPSULE_SEGMENTS: usize = 12;

/// A fast avatar of capsules between the canonical joints (plus hands and feet).
#[derive(Debug, Clone, PartialEq)]
pub struct CapsuleAvatar {
    /// The capsules drawn.
    pub capsules: Vec<CapsuleSpec>,
}

impl Default for CapsuleAvatar {
    fn default() -> Self {
        let c = |from, to, radius_m, albedo| CapsuleSpec { from, to, radius_m, albedo };
        Self {
            capsules: vec![
                c(CJ::Pelvis, CJ::Neck, 0.13, SHIRT_RGB),
                c(CJ::LShoulder, CJ::RShoulder, 0.065, SHIRT_RGB),
                c(CJ::LHip, CJ::RHip, 0.1, TROUSERS_RGB),
                c(CJ::Neck, CJ::Head, 0.05, SKIN_RGB),
                c(CJ::Head, CJ::Head, 0.1, SKIN_RGB),
                c(CJ::LShoulder, CJ::LElbow, 0.05, SHIRT_RGB),
                c(CJ::RShoulder, CJ::RElbow, 0.05, SHIRT_RGB),
                c(CJ::LElbow, CJ::LWrist, 0.04, SHIRT_RGB),
                c(CJ::RElbow, CJ::RWrist, 0.04, SHIRT_RGB),
                c(CJ::LHip, CJ::LKnee, 0.075, TROUSERS_RGB),
                c(CJ::RHip, CJ::RKnee, 0.075, TROUSERS_RGB),
                c(CJ::LKnee, CJ::LAnkle, 0.055, TROUSERS_RGB),
                c(CJ::RKnee, CJ::RAnkle, 0.055, TROUSERS_RGB),
            ],
        }
    }
}

/// A capsule to draw: ends, radius (metres), albedo.
type Segment = (Point3<f64>, Point3<f64>, f64, [f32; 3]);

/// Length of the capsule feet, metres; hands are spheres this fraction of it past the wrist.
const FOOT_LENGTH_M: f64 = 0.16;

impl CapsuleAvatar {
    /// Poses the capsules (plus a hand sphere past each wrist and a foot towards each toe, or
    /// forward of the pelvis when the clip has no toes) into `out`.
    pub fn pose(&self, drive: &DriveFrame, fit: &AvatarFit, out: &mut PosedMesh) {
        let body_scale = fit.body_scale;
        let j = &drive.joints;
        let mut segments: Vec<Segment> = self
            .capsules
            .iter()
            .map(|c| (j.get(c.from), j.get(c.to), c.radius_m * body_scale, c.albedo))
            .collect();
        let forward =
            body_frame(&(j.get(CJ::Spine) - j.get(CJ::Pelvis)), &(j.get(CJ::LHip) - j.get(CJ::RHip)))
                .map_or(Vector3::x(), |f| f * Vector3::y());
        let flat_forward =
            Vector3::new(forward.x, forward.y, 0.0).try_normalize(MIN_DIRECTION_M).unwrap_or(Vector3::x());
        for (el, wr, ankle, toe) in [
            (CJ::LElbow, CJ::LWrist, CJ::LAnkle, drive.left_toe),
            (CJ::RElbow, CJ::RWrist, CJ::RAnkle, drive.right_toe),
        ] {
            let dir = (j.get(wr) - j.get(el)).try_normalize(MIN_DIRECTION_M).unwrap_or(-Vector3::z());
            let hand = j.get(wr) + dir * 0.5 * FOOT_LENGTH_M * body_scale;
            segments.push((hand, hand, 0.05 * body_scale, SKIN_RGB));
            let a = j.get(ankle);
            let tip = match toe {
                Some(t) => {
                    a + (t - a).try_normalize(MIN_DIRECTION_M).unwrap_or(flat_forward)
                        * FOOT_LENGTH_M
                        * body_scale
                }
                None => a + flat_forward * FOOT_LENGTH_M * body_scale,
            };
            segments.push((a, tip, 0.045 * body_scale, SHOES_RGB));
        }
        let per = capsule_vertex_count();
        let n = segments.len() * per;
        if out.positions.len() != n {
            out.triangles.clear();
            for k in 0..segments.len() {
                capsule_triangles((k * per) as u32, &mut out.triangles);
            }
        }
        out.positions.clear();
        out.albedo.clear();
        for (a, b, radius, albedo) in segments {
            push_capsule(&a, &b, radius, &mut out.positions);
            out.albedo.extend(std::iter::repeat_n(albedo, per));
        }
        out.update_normals();
    }
}

fn capsule_vertex_count() -> usize {
    // Two hemispheres of CAPSULE_RINGS rings each (equators included) plus two poles.
    2 * CAPSULE_RINGS * CAPSULE_SEGMENTS + 2
}

fn push_capsule(a: &Point3<f64>, b: &Point3<f64>, radius: f64, out: &mut Vec<Point3<f32>>) {
    let axis = (b - a).try_normalize(MIN_DIRECTION_M).unwrap_or(Vector3::z());
    let helper = if axis.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
    let u = axis.cross(&helper).normalize();
    let v = axis.cross(&u);
    out.push((a - axis * radius).cast::<f32>());
    // Rings from the `a` pole to the `b` pole; latitude −90°…0° around a, 0°…90° around b.
    for ring in 0..2 * CAPSULE_RINGS {
        let (centre, lat) = if ring < CAPSULE_RINGS {
            (a, -std::f64::consts::FRAC_PI_2 * (1.0 - (ring + 1) as f64 / CAPSULE_RINGS as f64))
        } else {
            (b, std::f64::consts::FRAC_PI_2 * (ring - CAPSULE_RINGS) as f64 / CAPSULE_RINGS as f64)
        };
        for s in 0..CAPSULE_SEGMENTS {
            let lon = std::f64::consts::TAU * s as f64 / CAPSULE_SEGMENTS as f64;
            let dir = (u * lon.cos() + v * lon.sin()) * lat.cos() + axis * lat.sin();
            out.push((centre + dir * radius).cast::<f32>());
        }
    }
    out.push((b + axis * radius).cast::<f32>());
}

fn capsule_triangles(base: u32, out: &mut Vec<[u32; 3]>) {
    let seg = CAPSULE_SEGMENTS as u32;
    let rings = (2 * CAPSULE_RINGS) as u32;
    let ring = |r: u32, s: u32| base + 1 + r * seg + (s % seg);
    let last = base + 1 + rings * seg;
    // Outward winding: u, v, axis is right-handed, and longitude turns from u to v.
    for s in 0..seg {
        out.push([base, ring(0, s + 1), ring(0, s)]);
        for r in 0..rings - 1 {
            out.push([ring(r, s), ring(r, s + 1), ring(r + 1, s + 1)]);
            out.push([ring(r, s), ring(r + 1, s + 1), ring(r + 1, s)]);
        }
        out.push([ring(rings - 1, s), ring(rings - 1, s + 1), last]);
    }
}

/// An avatar ready to pose: the MakeHuman mesh or capsules.
#[derive(Debug, Clone, PartialEq)]
pub enum Avatar {
    /// The skinned MakeHuman mesh (boxed: it holds the whole rest mesh).
    Mesh(Box<MeshAvatar>),
    /// Capsules between the canonical joints.
    Capsule(CapsuleAvatar),
}

impl Avatar {
    /// Poses the avatar for one frame.
    pub fn pose(&self, drive: &DriveFrame, fit: &AvatarFit, out: &mut PosedMesh) {
        match self {
            Avatar::Mesh(m) => m.pose(drive, fit, out),
            Avatar::Capsule(c) => c.pose(drive, fit, out),
        }
    }

    /// Fits the avatar to a clip ([`MeshAvatar::fit`]; capsules keep their radii).
    pub fn fit(&self, frames: &[DriveFrame]) -> AvatarFit {
        match self {
            Avatar::Mesh(m) => m.fit(frames),
            Avatar::Capsule(_) => AvatarFit::default(),
        }
    }

    /// Culling mode for this avatar's triangles.
    pub fn cull(&self) -> Cull {
        // The MakeHuman body is closed except at the eyes and mouth (helpers there are not
        // drawn); culling back faces halves the work and leaves no visible holes.
        Cull::BackFacesOfCcwMesh
    }

    /// A short name for reports: `makehuman` or `capsules`.
    pub fn name(&self) -> &'static str {
        match self {
            Avatar::Mesh(_) => "makehuman",
            Avatar::Capsule(_) => "capsules",
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
    use super::*;

    #[test]
    fn capsule_is_closed_and_outward() {
        let mut mesh = PosedMesh::default();
        let mut joints = JointPositions::zeros();
        for (i, p) in joints.positions.iter_mut().enumerate() {
            *p = Point3::new(0.1 * (i % 4) as f64, 0.05 * i as f64, 0.1 * i as f64);
        }
        let drive = DriveFrame { joints, left_toe: None, right_toe: None, head_rotation: None };
        CapsuleAvatar::default().pose(&drive, &AvatarFit::default(), &mut mesh);
        assert_eq!(mesh.positions.len(), mesh.albedo.len());
        // Each edge is shared by exactly two triangles, in opposite directions.
        let mut edges = std::collections::HashMap::new();
        for t in &mesh.triangles {
            for k in 0..3 {
                *edges.entry((t[k], t[(k + 1) % 3])).or_insert(0) += 1;
            }
        }
        for ((a, b), n) in &edges {
            assert_eq!(*n, 1);
            assert_eq!(edges.get(&(*b, *a)), Some(&1));
        }
        // Normals point away from the capsule axis: check the first capsule's equator.
        let a = joints.get(CJ::Pelvis);
        let b = joints.get(CJ::Neck);
        let axis = (b - a).normalize();
        for k in 1..capsule_vertex_count() - 1 {
            let p = mesh.positions[k].cast::<f64>();
            let rel = p - a;
            let radial = rel - axis * rel.dot(&axis);
            if radial.norm() > 0.05 {
                assert!(mesh.normals[k].cast::<f64>().dot(&radial) > 0.0, "vertex {k}");
            }
        }
    }

    /// A head joint turned 0.5 rad left of its neutral turns the rig's face 0.5 rad left.
    #[test]
    fn head_turns_with_the_clip_head_joint() {
        let mut j = JointPositions::zeros();
        for (c, p) in [
            (CJ::Pelvis, [0.0, 0.0, 1.0]),
            (CJ::Spine, [0.0, 0.0, 1.25]),
            (CJ::Neck, [0.0, 0.0, 1.5]),
            (CJ::Head, [0.0, 0.0, 1.65]),
            (CJ::LShoulder, [0.18, 0.0, 1.45]),
            (CJ::RShoulder, [-0.18, 0.0, 1.45]),
            (CJ::LHip, [0.1, 0.0, 0.95]),
            (CJ::RHip, [-0.1, 0.0, 0.95]),
        ] {
            j.set(c, Point3::from(p));
        }
        let rig =
            RigLandmarks { joints: j, toes: [Point3::origin(); 2], neck_base: Point3::new(0.0, 0.0, 1.5) };
        // The clip's head joint has arbitrary local axes: a fixed offset rotation.
        let axes = UnitQuaternion::from_euler_angles(0.3, -1.1, 2.0);
        let frame = |yaw: f64| DriveFrame {
            joints: j,
            left_toe: None,
            right_toe: None,
            head_rotation: Some(UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw) * axes),
        };
        let neutral = [UnitQuaternion::identity(); 2];
        let calibration: Vec<DriveFrame> = [-0.2, 0.0, 0.2].into_iter().map(frame).collect();
        let fit = AvatarFit {
            head_forward_local: head_forward_local(&rig, &calibration, &neutral),
            head_neutral: (j.get(CJ::Head) - j.get(CJ::Neck)).normalize(),
            ..AvatarFit::default()
        };
        let turned = retarget_rotations(&rig, &frame(0.5), &fit)[Rot::Head.index()];
        let expected = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.5) * RIG_FORWARD;
        assert!(
            (turned * RIG_FORWARD - expected).norm() < 1e-9,
            "{:?} vs {expected:?}",
            turned * RIG_FORWARD
        );
        let still = retarget_rotations(&rig, &frame(0.0), &fit)[Rot::Head.index()];
        assert!((still * RIG_FORWARD - RIG_FORWARD).norm() < 1e-9);
    }

    #[test]
    fn swing_and_frames() {
        let q = swing(&Vector3::x(), &Vector3::y());
        assert!((q * Vector3::x() - Vector3::y()).norm() < 1e-12);
        let q = swing(&Vector3::x(), &-Vector3::x());
        assert!((q * Vector3::x() + Vector3::x()).norm() < 1e-12);
        let f = body_frame(&Vector3::z(), &Vector3::x()).unwrap();
        assert!((f.matrix() - Matrix3::identity()).norm() < 1e-12);
    }

    #[test]
    fn every_rig_bone_has_a_binding() {
        for name in [
            "Head",
            "Hips",
            "LHipJoint",
            "LThumb",
            "LeftArm",
            "LeftFingerBase",
            "LeftFoot",
            "LeftForeArm",
            "LeftHand",
            "LeftHandFinger1",
            "LeftLeg",
            "LeftShoulder",
            "LeftToeBase",
            "LeftUpLeg",
            "LowerBack",
            "Neck",
            "Neck1",
            "RHipJoint",
            "RThumb",
            "RightArm",
            "RightFingerBase",
            "RightFoot",
            "RightForeArm",
            "RightHand",
            "RightHandFinger1",
            "RightLeg",
            "RightShoulder",
            "RightToeBase",
            "RightUpLeg",
            "Spine",
            "Spine1",
        ] {
            let (anchor, rot) = bone_binding(name).unwrap();
            let left = name.starts_with('L');
            if let Rot::UpperArm(s) | Rot::Forearm(s) | Rot::Thigh(s) | Rot::Shin(s) | Rot::Foot(s) = rot {
                assert_eq!(s == LEFT, left, "{name}");
                let Anchor::Joint(j) = anchor else { panic!("{name}: limb bones pin to a joint") };
                assert!(j.name().starts_with(if left { "l_" } else { "r_" }), "{name}");
            }
        }
    }
}
