//! The human body model: 19 capsule bones on 43 DOFs, sized by [`BodyDimensions`].
//!
//! Model frame (all angles zero): standing upright, arms hanging at the sides, facing +x,
//! left side towards +y, z up. The root is six DOFs (x, y, z translation, then yaw about z,
//! pitch about y, roll about x) at the pelvis centre. Every 3-DOF joint is three 1-DOF joints
//! with coincident centres; the right side mirrors the left (axes mirrored through the
//! sagittal plane), so a positive angle means the same anatomical motion on both sides.

use crate::BodyError;
use crate::skeleton::{Bone, Dof, DofKind, Marker, Skeleton};
use nalgebra::{Unit, Vector3};
use voxtrack_core::{CANONICAL_JOINT_COUNT, CanonicalJoint};

/// Segment lengths and radii of a person (metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyDimensions {
    /// Pelvis centre above the line joining the hip joints.
    pub pelvis_up_m: f64,
    /// Half the distance between the hip joints.
    pub hip_half_width_m: f64,
    /// Pelvis centre to the mid-spine joint.
    pub lumbar_m: f64,
    /// Mid-spine joint to the base of the neck.
    pub thoracic_m: f64,
    /// Base of the neck to the head joint (top of the neck).
    pub neck_m: f64,
    /// Head joint to the head centre.
    pub head_centre_m: f64,
    /// Head radius.
    pub head_radius_m: f64,
    /// Base of the neck down to the clavicle root (sternum height below the neck base).
    pub clavicle_drop_m: f64,
    /// Clavicle root to shoulder joint (lateral).
    pub shoulder_half_width_m: f64,
    /// Shoulder to elbow.
    pub upper_arm_m: f64,
    /// Elbow to wrist.
    pub forearm_m: f64,
    /// Wrist to the hand's end.
    pub hand_m: f64,
    /// Hip to knee.
    pub thigh_m: f64,
    /// Knee to ankle.
    pub shin_m: f64,
    /// Ankle height above the sole.
    pub ankle_height_m: f64,
    /// Ankle to toe tip (forward).
    pub foot_m: f64,
    /// Torso capsule radius (abdomen and chest).
    pub torso_radius_m: f64,
    /// Upper-arm radius.
    pub upper_arm_radius_m: f64,
    /// Forearm radius.
    pub forearm_radius_m: f64,
    /// Hand radius.
    pub hand_radius_m: f64,
    /// Thigh radius.
    pub thigh_radius_m: f64,
    /// Shin radius.
    pub shin_radius_m: f64,
    /// Foot radius.
    pub foot_radius_m: f64,
}

impl BodyDimensions {
    /// Average adult proportions scaled to a standing height (top of head to sole).
    pub fn from_height(height_m: f64) -> Self {
        // Proportions of a 1.75 m adult (Drillis & Contini style segment fractions).
        let s = height_m / 1.75;
        Self {
            pelvis_up_m: 0.09 * s,
            hip_half_width_m: 0.09 * s,
            lumbar_m: 0.20 * s,
            thoracic_m: 0.25 * s,
            neck_m: 0.09 * s,
            head_centre_m: 0.085 * s,
            head_radius_m: 0.105 * s,
            clavicle_drop_m: 0.05 * s,
            shoulder_half_width_m: 0.18 * s,
            upper_arm_m: 0.29 * s,
            forearm_m: 0.26 * s,
            hand_m: 0.17 * s,
            thigh_m: 0.43 * s,
            shin_m: 0.42 * s,
            ankle_height_m: 0.08 * s,
            foot_m: 0.18 * s,
            torso_radius_m: 0.13 * s,
            upper_arm_radius_m: 0.05 * s,
            forearm_radius_m: 0.04 * s,
            hand_radius_m: 0.04 * s,
            thigh_radius_m: 0.08 * s,
            shin_radius_m: 0.055 * s,
            foot_radius_m: 0.045 * s,
        }
    }

    /// Pelvis-centre height when standing straight.
    pub fn standing_pelvis_height_m(&self) -> f64 {
        self.pelvis_up_m + self.thigh_m + self.shin_m + self.ankle_height_m
    }

    /// Standing height (sole to top of head).
    pub fn height_m(&self) -> f64 {
        self.standing_pelvis_height_m()
            + self.lumbar_m
            + self.thoracic_m
            + self.neck_m
            + self.head_centre_m
            + self.head_radius_m
    }

    fn check(&self) -> Result<(), BodyError> {
        let values = [
            ("pelvis_up_m", self.pelvis_up_m),
            ("hip_half_width_m", self.hip_half_width_m),
            ("lumbar_m", self.lumbar_m),
            ("thoracic_m", self.thoracic_m),
            ("neck_m", self.neck_m),
            ("head_centre_m", self.head_centre_m),
            ("head_radius_m", self.head_radius_m),
            ("clavicle_drop_m", self.clavicle_drop_m),
            ("shoulder_half_width_m", self.shoulder_half_width_m),
            ("upper_arm_m", self.upper_arm_m),
            ("forearm_m", self.forearm_m),
            ("hand_m", self.hand_m),
            ("thigh_m", self.thigh_m),
            ("shin_m", self.shin_m),
            ("ankle_height_m", self.ankle_height_m),
            ("foot_m", self.foot_m),
            ("torso_radius_m", self.torso_radius_m),
            ("upper_arm_radius_m", self.upper_arm_radius_m),
            ("forearm_radius_m", self.forearm_radius_m),
            ("hand_radius_m", self.hand_radius_m),
            ("thigh_radius_m", self.thigh_radius_m),
            ("shin_radius_m", self.shin_radius_m),
            ("foot_radius_m", self.foot_radius_m),
        ];
        for (field, value) in values {
            if !(value.is_finite() && value > 0.0) {
                return Err(BodyError::InvalidDimension { field, value });
            }
        }
        Ok(())
    }
}

/// Which side of the body a limb is on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Side {
    Left,
    Right,
}

impl Side {
    fn prefix(self) -> &'static str {
        match self {
            Side::Left => "l",
            Side::Right => "r",
        }
    }

    /// +1 for left (towards +y), −1 for right.
    fn sign(self) -> f64 {
        match self {
            Side::Left => 1.0,
            Side::Right => -1.0,
        }
    }

    /// Mirrors an axis defined for the left side (an axial vector: x and z flip under y → −y).
    fn axis(self, left: Vector3<f64>) -> Unit<Vector3<f64>> {
        match self {
            Side::Left => Unit::new_normalize(left),
            Side::Right => Unit::new_normalize(Vector3::new(-left.x, left.y, -left.z)),
        }
    }

    /// Mirrors a position defined for the left side.
    fn point(self, left: Vector3<f64>) -> Vector3<f64> {
        Vector3::new(left.x, self.sign() * left.y, left.z)
    }
}

/// One revolute axis of a joint: name suffix, axis, limits in degrees.
type AxisSpec<'a> = (&'a str, Unit<Vector3<f64>>, (f64, f64));

struct Builder {
    dofs: Vec<Dof>,
    bones: Vec<Bone>,
}

impl Builder {
    fn dof(
        &mut self,
        name: String,
        parent: Option<usize>,
        offset: Vector3<f64>,
        axis: Unit<Vector3<f64>>,
        kind: DofKind,
        (min_deg, max_deg): (f64, f64),
    ) -> usize {
        let (min, max) = match kind {
            DofKind::Revolute => (min_deg.to_radians(), max_deg.to_radians()),
            DofKind::Prismatic => (min_deg, max_deg),
        };
        self.dofs.push(Dof { name, parent, offset, axis, kind, min, max });
        self.dofs.len() - 1
    }

    /// A chain of revolute DOFs at one centre; returns the last (the joint's frame).
    fn joint(&mut self, name: &str, parent: usize, offset: Vector3<f64>, axes: &[AxisSpec]) -> usize {
        let mut parent = parent;
        let mut offset = offset;
        for (suffix, axis, limits) in axes {
            parent =
                self.dof(format!("{name}_{suffix}"), Some(parent), offset, *axis, DofKind::Revolute, *limits);
            offset = Vector3::zeros();
        }
        parent
    }

    fn bone(&mut self, name: String, dof: usize, start: Vector3<f64>, end: Vector3<f64>, radius_m: f64) {
        self.bones.push(Bone { name, dof, start, end, radius_m });
    }
}

/// Stature the joint-centre offsets were measured at.
const REFERENCE_HEIGHT_M: f64 = 1.75;

/// Where the motion-capture skeletons put each canonical joint relative to the model's
/// kinematic centre of it (forward, left, up on the left side; the right side mirrored), metres
/// at 1.75 m stature: the hip joints lie behind and above the pelvis capsule's axis
/// (the canonical pelvis is their midpoint), the spine's joints near the back rather than
/// mid-trunk, the shoulder joints below the top of the arm's capsule, the ankles in front of
/// the shin's end, the head joint below the head's centre. Measured as the median error of the
/// tracked joints (model minus truth, in the body's heading frame, left and right pooled;
/// non-lost frames, commit 35b1a64) on four sets: Bandai Namco dataset-1 (15 clips) and
/// dataset-2 `*_001` (30 clips) and CMU 131_01–03, first 2 s each, and the embedded
/// choreography (26 s); the offset is their mean, kept only where all four agree in sign and
/// the mean is at least 15 mm.
///
/// The head is the exception: the three motion-capture sets agree (the model's head centre
/// 55–63 mm above their head joint: `voxtrack suite --per-joint`, commit 7036f5e), the
/// embedded choreography, whose skeleton puts its head joint at the rendered head's centre,
/// does not (65 mm below). The offset follows the motion-capture data (the renderer places the
/// mesh's head from its chest, so the datasets' head points sit low in it); the skin of the
/// head is still measured from the capsule's centre ([`head_centre_marker`]).
///
/// Left at the model's centres: the neck (the sets disagree), the widths of hips and shoulders
/// (Bandai Namco only), the knees' and ankles' heights and the elbows and wrists (below 15 mm
/// or disagreeing).
pub const JOINT_CENTRE_OFFSETS_M: [[f64; 3]; CANONICAL_JOINT_COUNT] = [
    [0.0, 0.0, 0.0],      // pelvis: the midpoint of the hips
    [-0.046, 0.0, 0.0],   // spine
    [0.0, 0.0, 0.0],      // neck
    [0.0, 0.0, -0.058],   // head, on the neck
    [0.0, 0.0, -0.026],   // left shoulder
    [0.0, 0.0, 0.0],      // left elbow
    [0.0, 0.0, 0.0],      // left wrist
    [0.0, 0.0, -0.026],   // right shoulder (mirrored)
    [0.0, 0.0, 0.0],      // right elbow
    [0.0, 0.0, 0.0],      // right wrist
    [-0.033, 0.0, 0.018], // left hip
    [0.0, 0.0, 0.0],      // left knee
    [0.035, 0.0, 0.0],    // left ankle
    [-0.033, 0.0, 0.018], // right hip (mirrored)
    [0.0, 0.0, 0.0],      // right knee
    [0.035, 0.0, 0.0],    // right ankle
];

/// Lateral offset of the twin trunk capsules, as a fraction of the torso radius.
const TRUNK_HALF_SPREAD: f64 = 0.45;

/// Workspace limits of the root translation (metres); wide enough for any capture volume.
const ROOT_TRANSLATION_LIMIT_M: f64 = 100.0;

/// The centre of the human model's head capsule (on the neck's DOF), whatever the canonical
/// head's offset: where the head's skin is measured from ([`JOINT_CENTRE_OFFSETS_M`] moves the
/// canonical head below it). `None` for a skeleton without a `head` bone.
pub fn head_centre_marker(skeleton: &Skeleton) -> Option<Marker> {
    let bone = skeleton.bones().iter().find(|b| b.name == "head")?;
    Some(Marker { dof: bone.dof, local: (bone.start + bone.end) / 2.0 })
}

/// Builds the human model for the given dimensions, its canonical joints moved off the
/// kinematic centres by [`JOINT_CENTRE_OFFSETS_M`].
pub fn human_skeleton(d: &BodyDimensions) -> Result<Skeleton, BodyError> {
    human_skeleton_with_offsets(d, &JOINT_CENTRE_OFFSETS_M)
}

/// Builds the human model with the given joint-centre offsets (forward, left, up on the left
/// side, metres at 1.75 m stature; see [`JOINT_CENTRE_OFFSETS_M`]); all zero puts every
/// canonical joint on its kinematic centre.
pub fn human_skeleton_with_offsets(
    d: &BodyDimensions,
    offsets: &[[f64; 3]; CANONICAL_JOINT_COUNT],
) -> Result<Skeleton, BodyError> {
    d.check()?;
    let x = Vector3::x();
    let y = Vector3::y();
    let z = Vector3::z();
    let zero = Vector3::zeros();
    let unit = Unit::new_normalize;
    let mut b = Builder { dofs: Vec::new(), bones: Vec::new() };

    let t = (-ROOT_TRANSLATION_LIMIT_M, ROOT_TRANSLATION_LIMIT_M);
    let tx = b.dof("root_x".into(), None, zero, unit(x), DofKind::Prismatic, t);
    let ty = b.dof("root_y".into(), Some(tx), zero, unit(y), DofKind::Prismatic, t);
    let tz = b.dof("root_z".into(), Some(ty), zero, unit(z), DofKind::Prismatic, t);
    let yaw = b.dof("root_yaw".into(), Some(tz), zero, unit(z), DofKind::Revolute, (-1e4, 1e4));
    let pitch = b.dof("root_pitch".into(), Some(yaw), zero, unit(y), DofKind::Revolute, (-90.0, 90.0));
    let pelvis = b.dof("root_roll".into(), Some(pitch), zero, unit(x), DofKind::Revolute, (-60.0, 60.0));

    let lumbar = b.joint(
        "lumbar",
        pelvis,
        zero,
        &[
            ("twist", unit(z), (-40.0, 40.0)),
            ("flex", unit(y), (-30.0, 80.0)),
            ("bend", unit(x), (-35.0, 35.0)),
        ],
    );
    let thoracic = b.joint(
        "thoracic",
        lumbar,
        Vector3::new(0.0, 0.0, d.lumbar_m),
        &[
            ("twist", unit(z), (-30.0, 30.0)),
            ("flex", unit(y), (-25.0, 50.0)),
            ("bend", unit(x), (-25.0, 25.0)),
        ],
    );
    let neck = b.joint(
        "neck",
        thoracic,
        Vector3::new(0.0, 0.0, d.thoracic_m),
        &[
            ("twist", unit(z), (-70.0, 70.0)),
            ("flex", unit(y), (-50.0, 60.0)),
            ("bend", unit(x), (-40.0, 40.0)),
        ],
    );

    b.bone(
        "pelvis".into(),
        pelvis,
        Vector3::new(0.0, -d.hip_half_width_m, -0.3 * d.pelvis_up_m),
        Vector3::new(0.0, d.hip_half_width_m, -0.3 * d.pelvis_up_m),
        d.torso_radius_m * 0.85,
    );
    // The trunk is wider than it is deep: each of abdomen and chest is two parallel capsules,
    // left and right of the spine (together about 0.30 × 0.20 of the height scale).
    for (side, name) in [(1.0, "l"), (-1.0, "r")] {
        let y = side * TRUNK_HALF_SPREAD * d.torso_radius_m;
        b.bone(
            format!("{name}_abdomen"),
            lumbar,
            Vector3::new(0.0, y, 0.0),
            Vector3::new(0.0, y, d.lumbar_m),
            d.torso_radius_m * 0.75,
        );
        b.bone(
            format!("{name}_chest"),
            thoracic,
            Vector3::new(0.0, y, 0.15 * d.thoracic_m),
            Vector3::new(0.0, y, d.thoracic_m - d.clavicle_drop_m),
            d.torso_radius_m * 0.8,
        );
    }
    b.bone("neck".into(), neck, zero, Vector3::new(0.0, 0.0, d.neck_m), d.head_radius_m * 0.45);
    b.bone(
        "head".into(),
        neck,
        Vector3::new(0.0, 0.0, d.neck_m + d.head_centre_m - 0.3 * d.head_radius_m),
        Vector3::new(0.0, 0.0, d.neck_m + d.head_centre_m + 0.3 * d.head_radius_m),
        d.head_radius_m * 0.9,
    );

    let mut clavicles = [0usize; 2];
    let mut elbows = [0usize; 2];
    let mut wrists = [0usize; 2];
    let mut hips = [0usize; 2];
    let mut knees = [0usize; 2];
    for (i, side) in [Side::Left, Side::Right].into_iter().enumerate() {
        let p = side.prefix();
        // Clavicle: its bone points laterally from the sternum to the shoulder.
        let clavicle = b.joint(
            &format!("{p}_clavicle"),
            thoracic,
            Vector3::new(0.0, 0.0, d.thoracic_m - d.clavicle_drop_m),
            &[("elevate", side.axis(x), (-10.0, 30.0)), ("protract", side.axis(-z), (-20.0, 25.0))],
        );
        let shoulder = b.joint(
            &format!("{p}_shoulder"),
            clavicle,
            side.point(Vector3::new(0.0, d.shoulder_half_width_m, 0.0)),
            &[
                ("flex", side.axis(-y), (-70.0, 185.0)),
                ("abduct", side.axis(x), (-35.0, 185.0)),
                ("twist", side.axis(z), (-95.0, 95.0)),
            ],
        );
        let elbow = b.joint(
            &format!("{p}_elbow"),
            shoulder,
            Vector3::new(0.0, 0.0, -d.upper_arm_m),
            &[("flex", side.axis(-y), (0.0, 155.0))],
        );
        let wrist = b.joint(
            &format!("{p}_wrist"),
            elbow,
            Vector3::new(0.0, 0.0, -d.forearm_m),
            &[("flex", side.axis(-y), (-70.0, 70.0)), ("deviate", side.axis(x), (-30.0, 30.0))],
        );
        b.bone(
            format!("{p}_upper_arm"),
            shoulder,
            zero,
            Vector3::new(0.0, 0.0, -d.upper_arm_m),
            d.upper_arm_radius_m,
        );
        b.bone(format!("{p}_forearm"), elbow, zero, Vector3::new(0.0, 0.0, -d.forearm_m), d.forearm_radius_m);
        b.bone(
            format!("{p}_hand"),
            wrist,
            Vector3::new(0.0, 0.0, -0.25 * d.hand_m),
            Vector3::new(0.0, 0.0, -(d.hand_m - d.hand_radius_m)),
            d.hand_radius_m,
        );

        let hip = b.joint(
            &format!("{p}_hip"),
            pelvis,
            side.point(Vector3::new(0.0, d.hip_half_width_m, -d.pelvis_up_m)),
            &[
                ("flex", side.axis(-y), (-35.0, 125.0)),
                ("abduct", side.axis(x), (-30.0, 70.0)),
                ("twist", side.axis(z), (-50.0, 50.0)),
            ],
        );
        let knee = b.joint(
            &format!("{p}_knee"),
            hip,
            Vector3::new(0.0, 0.0, -d.thigh_m),
            &[("flex", side.axis(y), (0.0, 155.0))],
        );
        let ankle = b.joint(
            &format!("{p}_ankle"),
            knee,
            Vector3::new(0.0, 0.0, -d.shin_m),
            &[("flex", side.axis(y), (-50.0, 40.0)), ("invert", side.axis(x), (-30.0, 30.0))],
        );
        b.bone(format!("{p}_thigh"), hip, zero, Vector3::new(0.0, 0.0, -d.thigh_m), d.thigh_radius_m);
        b.bone(format!("{p}_shin"), knee, zero, Vector3::new(0.0, 0.0, -d.shin_m), d.shin_radius_m);
        b.bone(
            format!("{p}_foot"),
            ankle,
            Vector3::new(-0.2 * d.foot_m, 0.0, d.foot_radius_m - d.ankle_height_m),
            Vector3::new(d.foot_m - d.foot_radius_m, 0.0, d.foot_radius_m - d.ankle_height_m),
            d.foot_radius_m,
        );
        clavicles[i] = clavicle;
        elbows[i] = elbow;
        wrists[i] = wrist;
        hips[i] = hip;
        knees[i] = knee;
    }

    // The canonical joints: each kinematic centre moved by the measured offset of the datasets'
    // joint centres from it ([`JOINT_CENTRE_OFFSETS_M`], scaled by stature), on the frame of
    // the segment that carries it (hips on the pelvis, shoulders on the clavicles, ankles on
    // the shins), so that the offset does not swing with the joint's own rotation.
    let scale = d.height_m() / REFERENCE_HEIGHT_M;
    let offset = |j: CanonicalJoint, side: Side| {
        let [fwd, left, up] = offsets[j.index()];
        side.point(Vector3::new(fwd, left, up) * scale)
    };
    let marker = |dof: usize, centre: Vector3<f64>, j: CanonicalJoint, side: Side| Marker {
        dof,
        local: side.point(centre) + offset(j, side),
    };
    let mut markers = [Marker { dof: pelvis, local: zero }; CANONICAL_JOINT_COUNT];
    let mut put = |joint: CanonicalJoint, m: Marker| markers[joint.index()] = m;
    let l = Side::Left;
    put(CanonicalJoint::Spine, marker(thoracic, zero, CanonicalJoint::Spine, l));
    put(CanonicalJoint::Neck, marker(neck, zero, CanonicalJoint::Neck, l));
    put(
        CanonicalJoint::Head,
        marker(neck, Vector3::new(0.0, 0.0, d.neck_m + d.head_centre_m), CanonicalJoint::Head, l),
    );
    let sides = [Side::Left, Side::Right];
    let joints = [
        [CanonicalJoint::LShoulder, CanonicalJoint::LElbow, CanonicalJoint::LWrist],
        [CanonicalJoint::RShoulder, CanonicalJoint::RElbow, CanonicalJoint::RWrist],
    ];
    let legs = [
        [CanonicalJoint::LHip, CanonicalJoint::LKnee, CanonicalJoint::LAnkle],
        [CanonicalJoint::RHip, CanonicalJoint::RKnee, CanonicalJoint::RAnkle],
    ];
    for i in 0..2 {
        let side = sides[i];
        let [shoulder, elbow, wrist] = joints[i];
        put(shoulder, marker(clavicles[i], Vector3::new(0.0, d.shoulder_half_width_m, 0.0), shoulder, side));
        put(elbow, marker(elbows[i], zero, elbow, side));
        put(wrist, marker(wrists[i], zero, wrist, side));
        let [hip, knee, ankle] = legs[i];
        put(hip, marker(pelvis, Vector3::new(0.0, d.hip_half_width_m, -d.pelvis_up_m), hip, side));
        put(knee, marker(knees[i], zero, knee, side));
        put(ankle, marker(knees[i], Vector3::new(0.0, 0.0, -d.shin_m), ankle, side));
    }
    // The canonical pelvis is the midpoint of the hip-joint centres.
    let (lh, rh) = (markers[CanonicalJoint::LHip.index()].local, markers[CanonicalJoint::RHip.index()].local);
    markers[CanonicalJoint::Pelvis.index()] = Marker { dof: pelvis, local: (lh + rh) / 2.0 };

    Skeleton::new(b.dofs, b.bones, markers)
}

/// A standing pose at (x, y) on the floor, facing `heading_rad` (0 = +x).
pub fn standing_pose(skeleton: &Skeleton, d: &BodyDimensions, x: f64, y: f64, heading_rad: f64) -> Vec<f64> {
    let mut q = vec![0.0; skeleton.dof_count()];
    q[0] = x;
    q[1] = y;
    q[2] = d.standing_pelvis_height_m();
    q[3] = heading_rad;
    q
}
