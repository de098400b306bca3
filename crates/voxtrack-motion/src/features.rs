//! Pose features: body-relative positions of hands, head and feet in a heading-normalised
//! body frame, their velocities, root motion and (optionally) joint angles.
//!
//! # The body frame
//! At each frame the body frame has its origin at the pelvis, `x` forward, `y` to the
//! performer's left and `z` up (world up), so it is right-handed. The left direction is the
//! horizontal part of `(l_hip − r_hip) + (l_shoulder − r_shoulder)`; forward is
//! `left × up`. The heading `heading_rad` is the angle of forward from world `+x` about
//! world `+z`. Lengths are divided by the body scale: the running mean, over the valid
//! frames seen so far, of the pelvis→neck distance (`scale_m`, ≈ 0.5 m for an adult).
//! So `point_in_world = pelvis + scale_m · Rz(heading_rad) · point_in_body`
//! ([`BodyFrame::world_from_body`]).
//!
//! # Layout of a feature vector ([`feature_names`])
//! With [`ArmFeatures::Positions`]:
//! 1. `0..15`: positions of `l_wrist, r_wrist, head, l_ankle, r_ankle` in the body frame
//!    (x, y, z each), in body-scale units.
//! 2. `15..30`: their velocities (body-scale units per second): the causal difference of the
//!    body-frame positions over [`FeatureConfig::velocity_window_secs`], smoothed by an
//!    exponential moving average with time constant [`FeatureConfig::velocity_smoothing_secs`].
//!
//! With [`ArmFeatures::Invariant`] (default) the wrists' positions and velocities are
//! replaced by features that vary little with the performer's style (a small feminine wave
//! and a large masculine one look alike):
//! 1. `0..9`: positions of `head, l_ankle, r_ankle` in the body frame; `9..18` their
//!    smoothed velocities (as above).
//! 2. `18..28`: per wrist (left, then right) `lift, oscillation, vx, vy, vz`:
//!    - `lift = tanh(max(0, z − LIFT_START) / LIFT_SCALE)`, `z` the wrist's body-frame
//!      height ([`LIFT_START`], [`LIFT_SCALE`]): 0 with the arm down, ≈ 1 as soon as the hand is
//!      at chest height or higher, however high it goes;
//!    - `oscillation`: reversals of the wrist's body-frame velocity per second over the last
//!      [`OSCILLATION_WINDOW_SECS`] (a reversal: the velocity, faster than
//!      [`OSCILLATION_MIN_SPEED`], points more than 90° away from the last such velocity):
//!      a rate, so independent of the wave's amplitude (≈ 4 /s waving, ≤ 1 /s raising); with
//!      [`FeatureConfig::oscillation_amplitude`], turning points of the wrist's body-frame
//!      path instead, each stroke longer than that amplitude;
//!    - `vx, vy, vz`: the unsmoothed windowed velocity, compressed as
//!      `sign(v) · ln(1 + |v| / VELOCITY_LOG_SCALE)` so that small movements count.
//!
//! Then, in both layouts:
//! 3. if [`FeatureConfig::root_motion`]: pelvis velocity in the current body frame
//!    (3, body-scale units per second) and the turn rate `turn_rate` (rad/s, positive =
//!    turning left): the heading's change over the last [`FeatureConfig::turn_window_secs`]
//!    (about one gait cycle, so that the hips' and shoulders' swing with every step cancels),
//!    the two headings compared as axes (modulo π) so that a front/back flip of a tracked
//!    pose does not count as a turn.
//! 4. if [`FeatureConfig::joint_angles`]: flexion angles (rad, 0 = straight) of the left and
//!    right elbow and knee.
//! 5. if [`FeatureConfig::path_turn`]: the path's turn rate (rad/s), the change of the
//!    direction of travel over the turn window.
//!
//! Every frame also gives the *pose vector* ([`FrameFeatures::pose_values`]): body-frame
//! positions of all five joints and their unsmoothed windowed velocities, whatever the
//! layout; the prediction ([`crate::predict_ahead`]) works in it.
//!
//! Everything is causal (a frame's features use only it and earlier frames) so that the batch
//! [`sequence_features`] and the online [`FeatureExtractor`] give the same numbers.
//! Missing poses (`None`, non-finite coordinates, or a degenerate body such as a zero trunk)
//! give missing features; a velocity bridges a gap of at most [`FeatureConfig::max_gap_secs`].
//! At the sequence's first frame the velocities read zero and their smoothing starts from
//! there; the first frame after a longer gap (or after missing first frames) reads zero
//! too, but the smoothing restarts from the next frame's difference, not from that zero.

use crate::MotionError;
use nalgebra::{Point3, Rotation3, Vector3};
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use voxtrack_core::{CanonicalJoint, JointPositions};

/// The joints whose body-relative positions and velocities are features, in layout order.
pub const FEATURE_JOINTS: [CanonicalJoint; 5] = [
    CanonicalJoint::LWrist,
    CanonicalJoint::RWrist,
    CanonicalJoint::Head,
    CanonicalJoint::LAnkle,
    CanonicalJoint::RAnkle,
];

/// Number of position coordinates (and of velocity coordinates) in a pose vector.
pub const POSITION_DIMS: usize = 3 * FEATURE_JOINTS.len();

/// Length of a pose vector ([`FrameFeatures::pose_values`]): positions, then velocities.
pub const POSE_DIMS: usize = 2 * POSITION_DIMS;

/// Index of the wrists in [`FEATURE_JOINTS`].
const WRIST_SLOTS: [usize; 2] = [0, 1];

/// Index of the joints kept as positions with [`ArmFeatures::Invariant`].
const NON_WRIST_SLOTS: [usize; 3] = [2, 3, 4];

/// Features per wrist with [`ArmFeatures::Invariant`].
const INVARIANT_WRIST_DIMS: usize = 5;

/// Body-frame wrist height (body-scale units above the pelvis) where `lift` starts to grow:
/// above the hanging hand of every style (≈ 0 to 0.25), below a hand held at the chest.
pub const LIFT_START: f64 = 0.4;

/// Height (body-scale units) over which `lift` saturates (`tanh`).
pub const LIFT_SCALE: f64 = 0.2;

/// A wrist velocity counts for reversals only when faster than this (body-scale units per
/// second, ≈ 6 cm/s): slower movement is a hand at rest.
pub const OSCILLATION_MIN_SPEED: f64 = 0.12;

/// Window over which wrist reversals are counted (s).
pub const OSCILLATION_WINDOW_SECS: f64 = 1.0;

/// Below this horizontal pelvis speed (m/s) the direction of travel is undefined and the
/// path's turn rate is 0 ([`FeatureConfig::path_turn`]).
pub const PATH_TURN_MIN_SPEED_MPS: f64 = 0.3;

/// With [`FeatureConfig::facing_from_travel`]: below this horizontal pelvis speed (m/s) the
/// direction of travel says nothing about where the body faces.
pub const FACING_MIN_SPEED_MPS: f64 = 0.5;

/// With [`FeatureConfig::facing_from_travel`]: a pose whose heading is more than this (°)
/// from the direction of travel is taken as turned round.
pub const FACING_REVERSED_DEG: f64 = 120.0;

/// The pose with left and right exchanged (shoulders, elbows, wrists, hips, knees, ankles):
/// a model fitted turned round by half a turn, put the right way round. Its heading is the
/// original's plus π.
pub fn mirrored(pose: &JointPositions) -> JointPositions {
    use CanonicalJoint as J;
    let mut out = *pose;
    for (l, r) in [
        (J::LShoulder, J::RShoulder),
        (J::LElbow, J::RElbow),
        (J::LWrist, J::RWrist),
        (J::LHip, J::RHip),
        (J::LKnee, J::RKnee),
        (J::LAnkle, J::RAnkle),
    ] {
        out.set(l, pose.get(r));
        out.set(r, pose.get(l));
    }
    out
}

/// Scale of the log compression of the invariant wrist velocities (body-scale units per s).
pub const VELOCITY_LOG_SCALE: f64 = 0.2;

/// How the wrists enter the feature vector.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ArmFeatures {
    /// Body-frame positions and smoothed velocities, like the other joints.
    Positions,
    /// Lift, oscillation rate and log-compressed velocity (see the module docs).
    Invariant,
}

/// A trunk (pelvis→neck) shorter than this is a degenerate pose: its features are missing.
pub const MIN_TRUNK_M: f64 = 0.05;

/// A hip + shoulder left direction with a horizontal part shorter than this gives no heading.
pub const MIN_LEFT_HORIZONTAL_M: f64 = 0.02;

/// Feature extraction settings. The defaults are those the crossval figures were measured with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FeatureConfig {
    /// Velocity: difference against the latest valid frame at least this far back (s).
    /// Default 0.1 s (3 frames at 30 fps).
    pub velocity_window_secs: f64,
    /// Time constant of the velocity's exponential smoothing (s); 0 = none. Default 0.3 s.
    pub velocity_smoothing_secs: f64,
    /// Longest gap of missing poses a velocity is computed across (s). Default 0.5 s.
    pub max_gap_secs: f64,
    /// Append pelvis velocity (body frame) and yaw rate. Default true.
    pub root_motion: bool,
    /// Append elbow and knee flexion angles. Default false.
    pub joint_angles: bool,
    /// How the wrists are described. Default [`ArmFeatures::Invariant`].
    pub arms: ArmFeatures,
    /// Window of the turn-rate feature (s). Default 1 s.
    pub turn_window_secs: f64,
    /// Time constant (s) of an exponential smoothing of the joint positions before anything
    /// else (tracked poses jitter); 0 = none. Restarts after a gap longer than
    /// [`FeatureConfig::max_gap_secs`]. Default 0.
    pub pose_smoothing_secs: f64,
    /// Append the path's turn rate `path_turn_rate` (rad/s, positive = turning left): the
    /// change of the direction of travel (the smoothed horizontal pelvis velocity) over
    /// [`FeatureConfig::turn_window_secs`], 0 while slower than [`PATH_TURN_MIN_SPEED_MPS`].
    /// It needs only the pelvis, which a tracker places far better than the hips' and
    /// shoulders' heading. Default false.
    #[serde(default)]
    pub path_turn: bool,
    /// With [`FeatureConfig::root_motion`]: include the heading's turn rate `turn_rate`.
    /// Default true (false: the root velocity alone, e.g. with [`FeatureConfig::path_turn`]
    /// for tracked poses, whose hips and shoulders give a noisy heading).
    #[serde(default = "default_true")]
    pub heading_turn: bool,
    /// With [`ArmFeatures::Invariant`]: count a wrist's reversals from its body-frame path,
    /// a stroke counting only when longer than this (body-scale units, turning points with
    /// hysteresis), instead of from its velocity's direction; 0 = from the velocity. A
    /// tracker's jitter reverses the velocity of a hand at rest, not its path. Default 0.
    #[serde(default)]
    pub oscillation_amplitude: f64,
    /// Take a pose that faces away from where its pelvis is going (faster than
    /// [`FACING_MIN_SPEED_MPS`], heading more than [`FACING_REVERSED_DEG`] off) as a model
    /// turned round by the tracker, and read it [`mirrored`]. Nobody in the training data
    /// walks backwards; a clip that does would read as walking forwards with left and right
    /// exchanged. Default false.
    #[serde(default)]
    pub facing_from_travel: bool,
}

fn default_true() -> bool {
    true
}

impl Default for FeatureConfig {
    fn default() -> Self {
        Self {
            velocity_window_secs: 0.1,
            velocity_smoothing_secs: 0.3,
            max_gap_secs: 0.5,
            root_motion: true,
            joint_angles: false,
            arms: ArmFeatures::Invariant,
            turn_window_secs: 1.0,
            pose_smoothing_secs: 0.0,
            path_turn: false,
            heading_turn: true,
            oscillation_amplitude: 0.0,
            facing_from_travel: false,
        }
    }
}

impl FeatureConfig {
    /// Length of a feature vector under this configuration.
    pub fn dimension(&self) -> usize {
        let body = match self.arms {
            ArmFeatures::Positions => POSE_DIMS,
            ArmFeatures::Invariant => 6 * NON_WRIST_SLOTS.len() + INVARIANT_WRIST_DIMS * WRIST_SLOTS.len(),
        };
        body + if self.root_motion { 3 + usize::from(self.heading_turn) } else { 0 }
            + if self.joint_angles { 4 } else { 0 }
            + usize::from(self.path_turn)
    }

    /// Number of leading body-frame position coordinates in a feature vector (15 with
    /// [`ArmFeatures::Positions`], 9 with [`ArmFeatures::Invariant`]): the posture part.
    pub fn position_dimensions(&self) -> usize {
        match self.arms {
            ArmFeatures::Positions => POSITION_DIMS,
            ArmFeatures::Invariant => 3 * NON_WRIST_SLOTS.len(),
        }
    }

    /// Checks that the durations and the oscillation amplitude are finite and non-negative.
    pub fn validate(&self) -> Result<(), MotionError> {
        for (field, value) in [
            ("velocity_window_secs", self.velocity_window_secs),
            ("velocity_smoothing_secs", self.velocity_smoothing_secs),
            ("max_gap_secs", self.max_gap_secs),
            ("turn_window_secs", self.turn_window_secs),
            ("pose_smoothing_secs", self.pose_smoothing_secs),
            ("oscillation_amplitude", self.oscillation_amplitude),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(MotionError::InvalidParameter {
                    field,
                    value: value.to_string(),
                    why: "must be finite and >= 0",
                });
            }
        }
        Ok(())
    }
}

/// Names of the feature vector's components, in order (`l_wrist.x`, `l_wrist.vx`, `root.vx`,
/// `turn_rate`, `l_elbow.flexion`).
pub fn feature_names(config: &FeatureConfig) -> Vec<String> {
    let mut names = Vec::with_capacity(config.dimension());
    let slots: &[usize] = match config.arms {
        ArmFeatures::Positions => &[0, 1, 2, 3, 4],
        ArmFeatures::Invariant => &NON_WRIST_SLOTS,
    };
    for suffix in [["x", "y", "z"], ["vx", "vy", "vz"]] {
        for slot in slots {
            for s in suffix {
                names.push(format!("{}.{s}", FEATURE_JOINTS[*slot].name()));
            }
        }
    }
    if config.arms == ArmFeatures::Invariant {
        for slot in WRIST_SLOTS {
            for s in ["lift", "oscillation", "vx", "vy", "vz"] {
                names.push(format!("{}.{s}", FEATURE_JOINTS[slot].name()));
            }
        }
    }
    if config.root_motion {
        names.extend(["root.vx", "root.vy", "root.vz"].map(String::from));
        if config.heading_turn {
            names.push("turn_rate".into());
        }
    }
    if config.joint_angles {
        names.extend(
            ["l_elbow.flexion", "r_elbow.flexion", "l_knee.flexion", "r_knee.flexion"].map(String::from),
        );
    }
    if config.path_turn {
        names.push("path_turn_rate".into());
    }
    names
}

/// The heading-normalised frame at the pelvis of one pose (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyFrame {
    /// Pelvis, world metres.
    pub origin: Point3<f64>,
    /// Angle of the forward direction from world +x about world +z (rad, in (−π, π]).
    pub heading_rad: f64,
    /// Body scale (m): the running mean trunk length used to normalise lengths.
    pub scale_m: f64,
}

impl BodyFrame {
    /// Rotation `world_from_body` (about z by the heading); lengths are not scaled.
    pub fn world_from_body_rotation(&self) -> Rotation3<f64> {
        Rotation3::from_axis_angle(&Vector3::z_axis(), self.heading_rad)
    }

    /// Maps a body-frame point (body-scale units) to world metres.
    pub fn world_from_body(&self, point_in_body: &Point3<f64>) -> Point3<f64> {
        self.origin + self.world_from_body_rotation() * (point_in_body.coords * self.scale_m)
    }

    /// Maps a body-frame vector (body-scale units, e.g. per second) to world metres.
    pub fn world_vector_from_body(&self, vector_in_body: &Vector3<f64>) -> Vector3<f64> {
        self.world_from_body_rotation() * (vector_in_body * self.scale_m)
    }

    /// Maps a world point (m) into the body frame (body-scale units).
    pub fn body_from_world(&self, point_in_world: &Point3<f64>) -> Point3<f64> {
        Point3::from(
            self.world_from_body_rotation().inverse() * (point_in_world - self.origin) / self.scale_m,
        )
    }
}

/// The features of one frame together with the body frame they were taken in.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameFeatures {
    /// The feature vector (layout in the module docs).
    pub values: Vec<f64>,
    /// The pose vector: body-frame positions of [`FEATURE_JOINTS`], then their unsmoothed
    /// velocities (the windowed difference, before the exponential smoothing) ([`POSE_DIMS`]
    /// values, body-scale units and per second).
    pub pose_values: Vec<f64>,
    /// The body frame of this pose.
    pub frame: BodyFrame,
    /// Pelvis velocity in the world (m/s), smoothed as the other velocities.
    pub root_velocity_world_mps: Vector3<f64>,
    /// Yaw rate (rad/s), smoothed.
    pub yaw_rate_rad_per_s: f64,
}

/// Heading (rad) of a pose, or `None` when the hip and shoulder lines give none.
pub fn heading_rad(pose: &JointPositions) -> Option<f64> {
    let left = (pose.get(CanonicalJoint::LHip) - pose.get(CanonicalJoint::RHip))
        + (pose.get(CanonicalJoint::LShoulder) - pose.get(CanonicalJoint::RShoulder));
    let (lx, ly) = (left.x, left.y);
    if lx.hypot(ly).is_nan() || lx.hypot(ly) < MIN_LEFT_HORIZONTAL_M {
        return None;
    }
    // forward = left × up = (ly, −lx, 0).
    Some(wrap_angle(ly.atan2(lx) - std::f64::consts::FRAC_PI_2))
}

/// Wraps an angle into (−π, π].
pub fn wrap_angle(angle_rad: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    let mut a = angle_rad.rem_euclid(two_pi);
    if a > std::f64::consts::PI {
        a -= two_pi;
    }
    a
}

fn flexion_rad(a: Point3<f64>, b: Point3<f64>, c: Point3<f64>) -> f64 {
    let u = a - b;
    let v = c - b;
    let denom = u.norm() * v.norm();
    if denom <= f64::EPSILON {
        return 0.0;
    }
    std::f64::consts::PI - (u.dot(&v) / denom).clamp(-1.0, 1.0).acos()
}

#[derive(Debug, Clone)]
struct ValidFrame {
    index: usize,
    body_positions: [f64; POSITION_DIMS],
    pelvis: Point3<f64>,
    heading_rad: f64,
}

/// Online (causal) feature extraction, one pose at a time.
#[derive(Debug, Clone)]
pub struct FeatureExtractor {
    config: FeatureConfig,
    dt_secs: f64,
    window_frames: usize,
    max_gap_frames: usize,
    smoothing_alpha: f64,
    frame_index: usize,
    history: VecDeque<ValidFrame>,
    scale_sum_m: f64,
    scale_count: usize,
    smoothed: Option<SmoothedVelocity>,
    oscillation_window_frames: usize,
    oscillation: [Oscillation; 2],
    turn_window_frames: usize,
    /// `(frame, heading)` of the valid frames within the turn window.
    headings: VecDeque<(usize, f64)>,
    /// `(frame, direction of travel)` of the moving frames within the turn window.
    travel: VecDeque<(usize, f64)>,
    pose_alpha: f64,
    /// Last smoothed pose and its frame.
    smoothed_pose: Option<(usize, JointPositions)>,
}

/// Reversal counting of one wrist.
#[derive(Debug, Clone, Default)]
struct Oscillation {
    /// Last velocity faster than [`OSCILLATION_MIN_SPEED`].
    last_fast: Option<Vector3<f64>>,
    /// Frames of the reversals within the window.
    reversals: VecDeque<usize>,
    /// With an amplitude ([`FeatureConfig::oscillation_amplitude`]): the body-frame position
    /// at the last turning point, the point farthest from it since, and the frame of the
    /// last position pushed.
    turning: Option<(Vector3<f64>, Vector3<f64>, usize)>,
}

impl Oscillation {
    fn push(&mut self, index: usize, velocity: Option<Vector3<f64>>, window_frames: usize) {
        if let Some(v) = velocity.filter(|v| v.norm() > OSCILLATION_MIN_SPEED) {
            if self.last_fast.is_some_and(|last| last.dot(&v) < 0.0) {
                self.reversals.push_back(index);
            }
            self.last_fast = Some(v);
        }
        while self.reversals.front().is_some_and(|r| index - r >= window_frames) {
            self.reversals.pop_front();
        }
    }

    /// Turning points with hysteresis: the wrist at `position` (body frame) reverses when it
    /// has come back more than `amplitude` from the point farthest from the last turning
    /// point, itself more than `amplitude` from that turning point. A stroke shorter than
    /// `amplitude` (a tracker's jitter) never counts. After a gap of more than `max_gap`
    /// frames the positions before it are forgotten.
    fn push_position(
        &mut self,
        index: usize,
        position: Vector3<f64>,
        amplitude: f64,
        window_frames: usize,
        max_gap: usize,
    ) {
        self.turning = match self.turning {
            Some((anchor, far, last)) if index - last <= max_gap => {
                if (position - anchor).norm() >= (far - anchor).norm() {
                    Some((anchor, position, index))
                } else if (position - far).norm() > amplitude && (far - anchor).norm() > amplitude {
                    self.reversals.push_back(index);
                    Some((far, position, index))
                } else {
                    Some((anchor, far, index))
                }
            }
            _ => Some((position, position, index)),
        };
        while self.reversals.front().is_some_and(|r| index - r >= window_frames) {
            self.reversals.pop_front();
        }
    }
}

fn signed_log(v: f64) -> f64 {
    v.signum() * (v.abs() / VELOCITY_LOG_SCALE).ln_1p()
}

#[derive(Debug, Clone)]
struct SmoothedVelocity {
    joints: [f64; POSITION_DIMS],
    root_world: Vector3<f64>,
    yaw_rate: f64,
}

impl FeatureExtractor {
    /// A new extractor for poses sampled at `fps` frames per second.
    pub fn new(config: &FeatureConfig, fps: f64) -> Result<Self, MotionError> {
        config.validate()?;
        if !(fps.is_finite() && fps > 0.0) {
            return Err(MotionError::InvalidParameter {
                field: "fps",
                value: fps.to_string(),
                why: "must be finite and > 0",
            });
        }
        let dt_secs = 1.0 / fps;
        let window_frames = ((config.velocity_window_secs * fps).round() as usize).max(1);
        let max_gap_frames = ((config.max_gap_secs * fps).round() as usize).max(window_frames);
        let smoothing_alpha = if config.velocity_smoothing_secs > 0.0 {
            1.0 - (-dt_secs / config.velocity_smoothing_secs).exp()
        } else {
            1.0
        };
        Ok(Self {
            config: config.clone(),
            dt_secs,
            window_frames,
            max_gap_frames,
            smoothing_alpha,
            frame_index: 0,
            history: VecDeque::new(),
            scale_sum_m: 0.0,
            scale_count: 0,
            smoothed: None,
            oscillation_window_frames: ((OSCILLATION_WINDOW_SECS * fps).round() as usize).max(1),
            oscillation: Default::default(),
            turn_window_frames: ((config.turn_window_secs * fps).round() as usize).max(1),
            headings: VecDeque::new(),
            travel: VecDeque::new(),
            pose_alpha: if config.pose_smoothing_secs > 0.0 {
                1.0 - (-dt_secs / config.pose_smoothing_secs).exp()
            } else {
                1.0
            },
            smoothed_pose: None,
        })
    }

    /// Frame period (s).
    pub fn dt_secs(&self) -> f64 {
        self.dt_secs
    }

    /// The configuration.
    pub fn config(&self) -> &FeatureConfig {
        &self.config
    }

    /// Number of frames pushed so far.
    pub fn frames_seen(&self) -> usize {
        self.frame_index
    }

    fn smooth_pose(&mut self, index: usize, pose: &JointPositions) -> JointPositions {
        let mut out = *pose;
        if let Some((last, previous)) = &self.smoothed_pose
            && index - last <= self.max_gap_frames
        {
            for (o, p) in out.positions.iter_mut().zip(&previous.positions) {
                *o = p + (*o - p) * self.pose_alpha;
            }
        }
        self.smoothed_pose = Some((index, out));
        out
    }

    /// Whether `pose` faces away from the direction the pelvis travels
    /// ([`FeatureConfig::facing_from_travel`]): horizontal pelvis speed (the unsmoothed
    /// windowed difference, so that it is there from the second frame after a gap) above
    /// [`FACING_MIN_SPEED_MPS`] and the heading more than [`FACING_REVERSED_DEG`] from it.
    fn faces_against_travel(&self, index: usize, pose: &JointPositions) -> bool {
        let Some(heading) = heading_rad(pose) else { return false };
        let recent = |f: &&ValidFrame| index - f.index <= self.max_gap_frames;
        let reference = self
            .history
            .iter()
            .rev()
            .filter(recent)
            .find(|f| index - f.index >= self.window_frames)
            .or_else(|| self.history.iter().find(recent));
        let Some(r) = reference else { return false };
        let v = (pose.get(CanonicalJoint::Pelvis) - r.pelvis) / ((index - r.index) as f64 * self.dt_secs);
        let speed = v.x.hypot(v.y);
        if speed.is_nan() || speed <= FACING_MIN_SPEED_MPS {
            return false;
        }
        wrap_angle(v.y.atan2(v.x) - heading).abs() > FACING_REVERSED_DEG.to_radians()
    }

    /// Takes the next frame's pose (`None` when the tracker lost it) and returns its features,
    /// `None` when the pose is missing or degenerate.
    pub fn push(&mut self, pose: Option<&JointPositions>) -> Option<FrameFeatures> {
        let index = self.frame_index;
        self.frame_index += 1;
        let pose = pose.filter(|p| p.is_finite())?;
        let pose = &self.smooth_pose(index, pose);
        let turned;
        let pose = if self.config.facing_from_travel && self.faces_against_travel(index, pose) {
            turned = mirrored(pose);
            &turned
        } else {
            pose
        };
        let pelvis = pose.get(CanonicalJoint::Pelvis);
        let trunk_m = (pose.get(CanonicalJoint::Neck) - pelvis).norm();
        if trunk_m.is_nan() || trunk_m < MIN_TRUNK_M {
            return None;
        }
        let heading = heading_rad(pose)?;
        self.scale_sum_m += trunk_m;
        self.scale_count += 1;
        let scale_m = self.scale_sum_m / self.scale_count as f64;
        let frame = BodyFrame { origin: pelvis, heading_rad: heading, scale_m };

        let mut body_positions = [0.0; POSITION_DIMS];
        for (j, joint) in FEATURE_JOINTS.into_iter().enumerate() {
            let p = frame.body_from_world(&pose.get(joint));
            body_positions[3 * j..3 * j + 3].copy_from_slice(p.coords.as_slice());
        }

        // Drop history too old to bridge to.
        while self.history.front().is_some_and(|f| index - f.index > self.max_gap_frames) {
            self.history.pop_front();
        }
        // Latest valid frame at least `window_frames` back, else the oldest one kept.
        let reference = self
            .history
            .iter()
            .rev()
            .find(|f| index - f.index >= self.window_frames)
            .or_else(|| self.history.front());
        let raw = reference.map(|r| {
            let span_secs = (index - r.index) as f64 * self.dt_secs;
            let mut joints = [0.0; POSITION_DIMS];
            for (k, v) in joints.iter_mut().enumerate() {
                *v = (body_positions[k] - r.body_positions[k]) / span_secs;
            }
            let root_world = (pelvis - r.pelvis) / span_secs;
            let yaw_rate = wrap_angle(heading - r.heading_rad) / span_secs;
            SmoothedVelocity { joints, root_world, yaw_rate }
        });
        let raw_joints = raw.as_ref().map_or([0.0; POSITION_DIMS], |r| r.joints);
        let raw_wrists: [Option<Vector3<f64>>; 2] = WRIST_SLOTS.map(|slot| {
            raw.as_ref()
                .map(|r| Vector3::new(r.joints[3 * slot], r.joints[3 * slot + 1], r.joints[3 * slot + 2]))
        });
        let amplitude = self.config.oscillation_amplitude;
        for ((osc, v), slot) in self.oscillation.iter_mut().zip(raw_wrists).zip(WRIST_SLOTS) {
            if amplitude > 0.0 {
                let p = Vector3::from_column_slice(&body_positions[3 * slot..3 * slot + 3]);
                osc.push_position(index, p, amplitude, self.oscillation_window_frames, self.max_gap_frames);
            } else {
                osc.push(index, v, self.oscillation_window_frames);
            }
        }
        let alpha = self.smoothing_alpha;
        let velocity = match (raw, self.smoothed.take()) {
            (Some(raw), Some(mut s)) => {
                for (sv, rv) in s.joints.iter_mut().zip(raw.joints) {
                    *sv += alpha * (rv - *sv);
                }
                s.root_world += alpha * (raw.root_world - s.root_world);
                s.yaw_rate += alpha * (raw.yaw_rate - s.yaw_rate);
                self.smoothed = Some(s.clone());
                s
            }
            (Some(raw), None) => {
                self.smoothed = Some(raw.clone());
                raw
            }
            // No usable earlier frame: this frame's velocities read zero. At the sequence's
            // first frame the smoothing starts from these zeros (a movement starts from rest);
            // after missing frames it restarts from the next frame's difference instead (the
            // person was moving while the poses were missing: starting from zero would make
            // the first half second after every gap look slower than it is).
            (None, _) => {
                let zero = SmoothedVelocity {
                    joints: [0.0; POSITION_DIMS],
                    root_world: Vector3::zeros(),
                    yaw_rate: 0.0,
                };
                self.smoothed = (index == 0).then(|| zero.clone());
                zero
            }
        };
        while self.headings.front().is_some_and(|(i, _)| index - i > self.turn_window_frames) {
            self.headings.pop_front();
        }
        // Headings compared as axes (mod π): a pose seen turned round for a few frames (a
        // tracker's front/back confusion) does not read as a half turn. Real turns of less
        // than 90° per window are unchanged.
        let turn_rate = self.headings.front().map_or(0.0, |(i, h)| {
            0.5 * wrap_angle(2.0 * (heading - h)) / ((index - i) as f64 * self.dt_secs)
        });
        self.headings.push_back((index, heading));
        while self.travel.front().is_some_and(|(i, _)| index - i > self.turn_window_frames) {
            self.travel.pop_front();
        }
        let horizontal = Vector3::new(velocity.root_world.x, velocity.root_world.y, 0.0);
        let path_turn_rate = if horizontal.norm() > PATH_TURN_MIN_SPEED_MPS {
            let direction = horizontal.y.atan2(horizontal.x);
            let rate = self
                .travel
                .front()
                .map_or(0.0, |(i, d)| wrap_angle(direction - d) / ((index - i) as f64 * self.dt_secs));
            self.travel.push_back((index, direction));
            rate
        } else {
            self.travel.clear();
            0.0
        };

        // Keep at most what the window and gap need.
        self.history.push_back(ValidFrame { index, body_positions, pelvis, heading_rad: heading });
        while self.history.len() > self.max_gap_frames + 1 {
            self.history.pop_front();
        }

        let mut pose_values = Vec::with_capacity(POSE_DIMS);
        pose_values.extend_from_slice(&body_positions);
        pose_values.extend_from_slice(&raw_joints);
        let mut values = Vec::with_capacity(self.config.dimension());
        match self.config.arms {
            ArmFeatures::Positions => values.extend_from_slice(&pose_values),
            ArmFeatures::Invariant => {
                for block in [&body_positions, &velocity.joints] {
                    for slot in NON_WRIST_SLOTS {
                        values.extend_from_slice(&block[3 * slot..3 * slot + 3]);
                    }
                }
                let window_secs = self.oscillation_window_frames as f64 * self.dt_secs;
                for ((osc, slot), v) in self.oscillation.iter().zip(WRIST_SLOTS).zip(raw_wrists) {
                    let z = body_positions[3 * slot + 2];
                    values.push(((z - LIFT_START).max(0.0) / LIFT_SCALE).tanh());
                    values.push(osc.reversals.len() as f64 / window_secs);
                    let v = v.unwrap_or_else(Vector3::zeros);
                    values.extend(v.iter().map(|c| signed_log(*c)));
                }
            }
        }
        if self.config.root_motion {
            let root_body = frame.world_from_body_rotation().inverse() * velocity.root_world / scale_m;
            values.extend_from_slice(root_body.as_slice());
            if self.config.heading_turn {
                values.push(turn_rate);
            }
        }
        if self.config.joint_angles {
            use CanonicalJoint as J;
            for (a, b, c) in [
                (J::LShoulder, J::LElbow, J::LWrist),
                (J::RShoulder, J::RElbow, J::RWrist),
                (J::LHip, J::LKnee, J::LAnkle),
                (J::RHip, J::RKnee, J::RAnkle),
            ] {
                values.push(flexion_rad(pose.get(a), pose.get(b), pose.get(c)));
            }
        }
        if self.config.path_turn {
            values.push(path_turn_rate);
        }
        Some(FrameFeatures {
            values,
            pose_values,
            frame,
            root_velocity_world_mps: velocity.root_world,
            yaw_rate_rad_per_s: velocity.yaw_rate,
        })
    }
}

/// Features of a whole sequence with possibly missing poses (same numbers as pushing the
/// poses one by one into a [`FeatureExtractor`]).
pub fn sequence_features(
    poses: &[Option<JointPositions>],
    fps: f64,
    config: &FeatureConfig,
) -> Result<Vec<Option<Vec<f64>>>, MotionError> {
    let mut extractor = FeatureExtractor::new(config, fps)?;
    Ok(poses.iter().map(|p| extractor.push(p.as_ref()).map(|f| f.values)).collect())
}

/// Feature vectors and pose vectors of a sequence, frame by frame (`None`: missing).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FeatureSequence {
    /// Feature vectors ([`FrameFeatures::values`]).
    pub values: Vec<Option<Vec<f64>>>,
    /// Pose vectors ([`FrameFeatures::pose_values`]).
    pub poses: Vec<Option<Vec<f64>>>,
}

/// Feature and pose vectors of a complete sequence (as [`clip_features`]).
pub fn clip_feature_sequence(
    poses: &[JointPositions],
    fps: f64,
    config: &FeatureConfig,
) -> Result<FeatureSequence, MotionError> {
    let mut extractor = FeatureExtractor::new(config, fps)?;
    let mut out = FeatureSequence::default();
    for p in poses {
        let f = extractor.push(Some(p));
        out.poses.push(f.as_ref().map(|f| f.pose_values.clone()));
        out.values.push(f.map(|f| f.values));
    }
    Ok(out)
}

/// Feature and pose vectors of a sequence with possibly missing poses (as
/// [`sequence_features`]).
pub fn sequence_feature_sequence(
    poses: &[Option<JointPositions>],
    fps: f64,
    config: &FeatureConfig,
) -> Result<FeatureSequence, MotionError> {
    let mut extractor = FeatureExtractor::new(config, fps)?;
    let mut out = FeatureSequence::default();
    for p in poses {
        let f = extractor.push(p.as_ref());
        out.poses.push(f.as_ref().map(|f| f.pose_values.clone()));
        out.values.push(f.map(|f| f.values));
    }
    Ok(out)
}

/// Features of a complete sequence (no missing poses; degenerate poses still give `None`).
pub fn clip_features(
    poses: &[JointPositions],
    fps: f64,
    config: &FeatureConfig,
) -> Result<Vec<Option<Vec<f64>>>, MotionError> {
    let mut extractor = FeatureExtractor::new(config, fps)?;
    Ok(poses.iter().map(|p| extractor.push(Some(p)).map(|f| f.values)).collect())
}

/// Per-dimension standardisation `(x − mean) / std` learned from training features.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Normalizer {
    /// Mean per dimension.
    pub mean: Vec<f64>,
    /// Standard deviation per dimension (floored at [`Normalizer::MIN_STD`]).
    pub std: Vec<f64>,
}

impl Normalizer {
    /// Smallest standard deviation kept, so a constant feature does not blow up.
    pub const MIN_STD: f64 = 1e-3;

    /// Learns mean and standard deviation over every present frame of every sequence.
    pub fn fit<'a>(
        sequences: impl IntoIterator<Item = &'a [Option<Vec<f64>>]>,
        dimension: usize,
    ) -> Result<Self, MotionError> {
        let mut sum = vec![0.0; dimension];
        let mut sum_sq = vec![0.0; dimension];
        let mut n = 0usize;
        for seq in sequences {
            for x in seq.iter().flatten() {
                if x.len() != dimension {
                    return Err(MotionError::FeatureDimension { found: x.len(), expected: dimension });
                }
                for (d, v) in x.iter().enumerate() {
                    sum[d] += v;
                    sum_sq[d] += v * v;
                }
                n += 1;
            }
        }
        if n == 0 {
            return Err(MotionError::NotEnoughData {
                what: "feature normalisation".into(),
                why: "no valid frame".into(),
            });
        }
        let nf = n as f64;
        let mean: Vec<f64> = sum.iter().map(|s| s / nf).collect();
        let std = sum_sq
            .iter()
            .zip(&mean)
            .map(|(sq, m)| (sq / nf - m * m).max(0.0).sqrt().max(Self::MIN_STD))
            .collect();
        Ok(Self { mean, std })
    }

    /// Dimension.
    pub fn dimension(&self) -> usize {
        self.mean.len()
    }

    /// Standardises one vector.
    pub fn normalize(&self, x: &[f64]) -> Result<Vec<f64>, MotionError> {
        if x.len() != self.mean.len() {
            return Err(MotionError::FeatureDimension { found: x.len(), expected: self.mean.len() });
        }
        Ok(x.iter().zip(&self.mean).zip(&self.std).map(|((v, m), s)| (v - m) / s).collect())
    }

    /// Inverse of [`Normalizer::normalize`].
    pub fn denormalize(&self, z: &[f64]) -> Vec<f64> {
        z.iter().zip(&self.mean).zip(&self.std).map(|((v, m), s)| v * s + m).collect()
    }

    /// Standardises a sequence, keeping missing frames missing.
    pub fn normalize_sequence(&self, seq: &[Option<Vec<f64>>]) -> Result<Vec<Option<Vec<f64>>>, MotionError> {
        seq.iter().map(|x| x.as_ref().map(|x| self.normalize(x)).transpose()).collect()
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    /// A standing pose facing `heading` at `origin`.
    pub(crate) fn standing(origin: Vector3<f64>, heading: f64) -> JointPositions {
        use CanonicalJoint as J;
        let local: [(J, [f64; 3]); 16] = [
            (J::Pelvis, [0.0, 0.0, 1.0]),
            (J::Spine, [0.0, 0.0, 1.2]),
            (J::Neck, [0.0, 0.0, 1.5]),
            (J::Head, [0.0, 0.0, 1.65]),
            (J::LShoulder, [0.0, 0.2, 1.45]),
            (J::LElbow, [0.0, 0.25, 1.2]),
            (J::LWrist, [0.05, 0.25, 0.95]),
            (J::RShoulder, [0.0, -0.2, 1.45]),
            (J::RElbow, [0.0, -0.25, 1.2]),
            (J::RWrist, [0.05, -0.25, 0.95]),
            (J::LHip, [0.0, 0.1, 0.95]),
            (J::LKnee, [0.02, 0.1, 0.5]),
            (J::LAnkle, [0.0, 0.1, 0.08]),
            (J::RHip, [0.0, -0.1, 0.95]),
            (J::RKnee, [0.02, -0.1, 0.5]),
            (J::RAnkle, [0.0, -0.1, 0.08]),
        ];
        let r = Rotation3::from_axis_angle(&Vector3::z_axis(), heading);
        let mut pose = JointPositions::zeros();
        for (j, p) in local {
            pose.set(j, Point3::from(r * Vector3::from(p) + origin));
        }
        pose
    }

    /// Poses walking along +x at 1.2 m/s, facing `heading`.
    fn walking(heading: f64, frames: usize) -> Vec<Option<JointPositions>> {
        (0..frames).map(|t| Some(standing(Vector3::new(1.2 * t as f64 / 30.0, 0.0, 0.0), heading))).collect()
    }

    #[test]
    fn facing_from_travel_reads_a_turned_round_walker_mirrored() {
        let on = FeatureConfig { facing_from_travel: true, ..FeatureConfig::default() };
        let off = FeatureConfig::default();
        // Facing the way it goes: nothing changes.
        let forward = walking(0.0, 30);
        assert_eq!(
            sequence_features(&forward, 30.0, &on).unwrap(),
            sequence_features(&forward, 30.0, &off).unwrap()
        );
        // Turned round: from the second frame (the first has no velocity yet) the poses are
        // read mirrored, so that they face the way they go.
        let turned = walking(std::f64::consts::PI, 30);
        let mirrored_poses: Vec<Option<JointPositions>> = turned
            .iter()
            .enumerate()
            .map(|(t, p)| p.as_ref().map(|p| if t == 0 { *p } else { mirrored(p) }))
            .collect();
        let a = sequence_features(&turned, 30.0, &on).unwrap();
        let b = sequence_features(&mirrored_poses, 30.0, &off).unwrap();
        let plain = sequence_features(&turned, 30.0, &off).unwrap();
        let names = feature_names(&on);
        let vx = names.iter().position(|n| n == "root.vx").unwrap();
        for t in 1..30 {
            let (a, b) = (a[t].as_ref().unwrap(), b[t].as_ref().unwrap());
            for (x, y) in a.iter().zip(b) {
                assert!((x - y).abs() < 1e-9, "frame {t}: {a:?} vs {b:?}");
            }
            assert!(a[vx] > 0.0 && plain[t].as_ref().unwrap()[vx] < 0.0, "frame {t}");
        }
        // Standing still turned round: no direction of travel, no change.
        let still: Vec<Option<JointPositions>> =
            (0..30).map(|_| Some(standing(Vector3::zeros(), std::f64::consts::PI))).collect();
        assert_eq!(
            sequence_features(&still, 30.0, &on).unwrap(),
            sequence_features(&still, 30.0, &off).unwrap()
        );
        // Mirroring twice is the identity.
        let p = standing(Vector3::new(0.3, -0.2, 0.0), 0.7);
        assert_eq!(mirrored(&mirrored(&p)), p);
    }

    #[test]
    fn velocities_after_a_gap_do_not_restart_from_zero() {
        let config = FeatureConfig::default();
        let names = feature_names(&config);
        let vx = names.iter().position(|n| n == "root.vx").unwrap();
        let mut poses = walking(0.0, 60);
        for p in &mut poses[20..40] {
            *p = None;
        }
        let f = sequence_features(&poses, 30.0, &config).unwrap();
        // Body-scale units per second: 1.2 m/s over a 0.5 m trunk.
        let speed = 1.2 / 0.5;
        assert_eq!(f[40].as_ref().unwrap()[vx], 0.0, "first frame after the gap: no velocity yet");
        for t in 41..44 {
            let v = f[t].as_ref().unwrap()[vx];
            assert!((v - speed).abs() < 1e-6, "frame {t}: {v}");
        }
    }

    #[test]
    fn oscillation_amplitude_ignores_jitter_not_waves() {
        let jitter = FeatureConfig::default();
        let path = FeatureConfig { oscillation_amplitude: 0.1, ..FeatureConfig::default() };
        let names = feature_names(&path);
        let osc = names.iter().position(|n| n == "r_wrist.oscillation").unwrap();
        // A hand held at the chest jittering ±1.5 cm from frame to frame, and one waving at
        // 2 Hz with ±8 cm.
        let take = |amplitude_m: f64, jittering: bool, config: &FeatureConfig| -> f64 {
            let poses: Vec<Option<JointPositions>> = (0..90)
                .map(|t| {
                    let mut p = standing(Vector3::zeros(), 0.0);
                    let dy = if jittering {
                        if t % 2 == 0 { amplitude_m } else { -amplitude_m }
                    } else {
                        amplitude_m * (std::f64::consts::TAU * 2.0 * t as f64 / 30.0).sin()
                    };
                    p.set(CanonicalJoint::RWrist, Point3::new(0.1, -0.3 + dy, 1.4));
                    Some(p)
                })
                .collect();
            sequence_features(&poses, 30.0, config).unwrap()[80].as_ref().unwrap()[osc]
        };
        assert!(take(0.015, true, &jitter) > 10.0, "{}", take(0.015, true, &jitter));
        assert_eq!(take(0.015, true, &path), 0.0);
        let wave = take(0.08, false, &path);
        assert!((wave - 4.0).abs() <= 1.0, "{wave}");
    }

    #[test]
    fn heading_of_a_rotated_pose() {
        for h in [-3.0, -1.0, 0.0, 0.5, 2.0, 3.1] {
            let pose = standing(Vector3::new(1.0, -2.0, 0.0), h);
            assert!((wrap_angle(heading_rad(&pose).unwrap() - h)).abs() < 1e-12, "{h}");
        }
        // Rest pose of the mocap clips: facing −y with the left towards +x.
        let pose = standing(Vector3::zeros(), -std::f64::consts::FRAC_PI_2);
        assert!(pose.get(CanonicalJoint::LHip).x > 0.0);
    }

    #[test]
    fn features_are_invariant_to_heading_position_and_size() {
        for arms in [ArmFeatures::Positions, ArmFeatures::Invariant] {
            let config = FeatureConfig {
                joint_angles: true,
                velocity_smoothing_secs: 0.1,
                arms,
                ..FeatureConfig::default()
            };
            let base: Vec<JointPositions> = (0..20)
                .map(|t| {
                    let mut p = standing(Vector3::new(0.03 * t as f64, 0.0, 0.0), 0.02 * t as f64);
                    let w = p.get(CanonicalJoint::RWrist);
                    p.set(CanonicalJoint::RWrist, w + Vector3::new(0.0, 0.0, 0.02 * t as f64));
                    p
                })
                .collect();
            let moved: Vec<JointPositions> = base
                .iter()
                .map(|p| {
                    let r = Rotation3::from_axis_angle(&Vector3::z_axis(), 1.3);
                    let mut q = *p;
                    for x in q.positions.iter_mut() {
                        *x = Point3::from(r * (x.coords * 1.2) + Vector3::new(5.0, -3.0, 0.0));
                    }
                    q
                })
                .collect();
            let a = clip_features(&base, 30.0, &config).unwrap();
            let b = clip_features(&moved, 30.0, &config).unwrap();
            assert_eq!(a[0].as_ref().unwrap().len(), config.dimension());
            assert_eq!(feature_names(&config).len(), config.dimension());
            for (x, y) in a.iter().zip(&b) {
                for (u, v) in x.as_ref().unwrap().iter().zip(y.as_ref().unwrap()) {
                    assert!((u - v).abs() < 1e-9, "{u} vs {v}");
                }
            }
            let last = a[19].as_ref().unwrap();
            let names = feature_names(&config);
            if arms == ArmFeatures::Positions {
                // Raising the right wrist at 0.6 m/s shows as an upward velocity (0.6 / 0.5 units/s).
                assert!((last[15 + 3 + 2] - 1.2).abs() < 0.05, "{}", last[15 + 5]);
            }
            // Turning left at 0.6 rad/s.
            let yaw = names.iter().position(|n| n == "turn_rate").unwrap();
            assert!((last[yaw] - 0.6).abs() < 0.05);
        }
    }

    #[test]
    fn missing_and_degenerate_poses_give_missing_features() {
        let config = FeatureConfig::default();
        let good = standing(Vector3::zeros(), 0.0);
        let mut nan = good;
        nan.positions[3].x = f64::NAN;
        let poses = vec![Some(good), None, Some(nan), Some(JointPositions::zeros()), Some(good)];
        let f = sequence_features(&poses, 30.0, &config).unwrap();
        assert!(f[0].is_some() && f[1].is_none() && f[2].is_none() && f[3].is_none() && f[4].is_some());
        assert!(FeatureExtractor::new(&config, 0.0).is_err());
        assert!(FeatureExtractor::new(&config, f64::NAN).is_err());
    }

    /// Reference for [`Oscillation`]: reversals counted over the whole velocity history, then
    /// those within the window kept.
    fn reference_reversals(velocities: &[Option<Vector3<f64>>], window: usize) -> usize {
        let now = velocities.len() - 1;
        let mut last: Option<Vector3<f64>> = None;
        let mut count = 0;
        for (t, v) in velocities.iter().enumerate() {
            let Some(v) = v else { continue };
            if v.norm() <= OSCILLATION_MIN_SPEED {
                continue;
            }
            if last.is_some_and(|l| l.dot(v) < 0.0) && now - t < window {
                count += 1;
            }
            last = Some(*v);
        }
        count
    }

    proptest::proptest! {
        #[test]
        fn oscillation_count_matches_reference(
            raw in proptest::collection::vec(proptest::option::weighted(0.9, (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0)), 1..80),
            window in 1usize..40,
        ) {
            let velocities: Vec<Option<Vector3<f64>>> =
                raw.iter().map(|v| v.map(|(x, y, z)| Vector3::new(x, y, z) * 0.3)).collect();
            let mut osc = Oscillation::default();
            for (t, v) in velocities.iter().enumerate() {
                osc.push(t, *v, window);
                proptest::prop_assert_eq!(osc.reversals.len(), reference_reversals(&velocities[..=t], window));
            }
        }
    }

    #[test]
    fn invariant_arm_features_see_waving_not_its_size() {
        let config = FeatureConfig::default();
        assert_eq!(config.arms, ArmFeatures::Invariant);
        assert_eq!(feature_names(&config).len(), config.dimension());
        let names = feature_names(&config);
        let lift = names.iter().position(|n| n == "r_wrist.lift").unwrap();
        let osc = names.iter().position(|n| n == "r_wrist.oscillation").unwrap();
        // The right hand at head height waving side to side at 2 Hz, with a small and a large
        // amplitude; and the same hand raised slowly without waving.
        let take = |amplitude_m: f64, waving: bool| -> Vec<Vec<f64>> {
            let poses: Vec<JointPositions> = (0..90)
                .map(|t| {
                    let mut p = standing(Vector3::zeros(), 0.0);
                    let time = t as f64 / 30.0;
                    let (dy, z) = if waving {
                        (amplitude_m * (std::f64::consts::TAU * 2.0 * time).sin(), 1.6)
                    } else {
                        (0.0, 0.95 + 0.7 * time / 3.0)
                    };
                    p.set(CanonicalJoint::RWrist, Point3::new(0.1, -0.3 + dy, z));
                    p
                })
                .collect();
            clip_features(&poses, 30.0, &config).unwrap().into_iter().map(Option::unwrap).collect()
        };
        let small = take(0.03, true);
        let large = take(0.25, true);
        let raise = take(0.0, false);
        // 2 Hz = 4 reversals a second, whatever the amplitude.
        assert!((small[80][osc] - 4.0).abs() <= 1.0, "{}", small[80][osc]);
        assert!((large[80][osc] - 4.0).abs() <= 1.0, "{}", large[80][osc]);
        assert_eq!(raise[80][osc], 0.0);
        // A hand at head height is fully lifted, the hanging left hand is not.
        assert!(small[80][lift] > 0.99 && large[80][lift] > 0.99);
        let l_lift = names.iter().position(|n| n == "l_wrist.lift").unwrap();
        assert_eq!(small[80][l_lift], 0.0);
        // The pose vector keeps the wrists' positions in every layout.
        let mut extractor = FeatureExtractor::new(&config, 30.0).unwrap();
        let f = extractor.push(Some(&standing(Vector3::zeros(), 0.0))).unwrap();
        assert_eq!(f.pose_values.len(), POSE_DIMS);
        assert!((f.pose_values[3 + 2] * f.frame.scale_m - (0.95 - 1.0)).abs() < 1e-9);
    }

    #[test]
    fn path_turn_follows_the_direction_of_travel_not_the_heading() {
        let config = FeatureConfig { path_turn: true, heading_turn: false, ..FeatureConfig::default() };
        let names = feature_names(&config);
        assert_eq!(names.len(), config.dimension());
        assert!(!names.iter().any(|n| n == "turn_rate"));
        assert_eq!(names.last().map(String::as_str), Some("path_turn_rate"));
        let fps = 30.0;
        // Walking a circle of radius 2 m at 1 m/s, turning left (0.5 rad/s), while the
        // pose's heading stays fixed (a tracker's heading that does not follow).
        let (radius_m, rate) = (2.0, 0.5);
        let poses: Vec<Option<JointPositions>> = (0..90)
            .map(|t| {
                let a = rate * t as f64 / fps;
                Some(standing(Vector3::new(radius_m * a.sin(), radius_m * (1.0 - a.cos()), 0.0), 0.3))
            })
            .collect();
        let features = sequence_features(&poses, fps, &config).unwrap();
        let last = features.last().unwrap().as_ref().unwrap();
        assert!((last[last.len() - 1] - rate).abs() < 0.05, "path turn rate {}", last[last.len() - 1]);
        // Standing still: no direction of travel, rate 0.
        let still: Vec<Option<JointPositions>> =
            (0..40).map(|_| Some(standing(Vector3::zeros(), 0.0))).collect();
        let features = sequence_features(&still, fps, &config).unwrap();
        assert_eq!(features.last().unwrap().as_ref().unwrap().last().copied(), Some(0.0));
        // Old model files (no such fields) read with the defaults.
        let json = serde_json::to_value(FeatureConfig::default()).unwrap();
        let mut object = json.as_object().unwrap().clone();
        object.remove("path_turn");
        object.remove("heading_turn");
        let back: FeatureConfig = serde_json::from_value(serde_json::Value::Object(object)).unwrap();
        assert_eq!(back, FeatureConfig::default());
    }

    #[test]
    fn body_frame_round_trip() {
        let frame = BodyFrame { origin: Point3::new(1.0, 2.0, 0.9), heading_rad: 0.7, scale_m: 0.45 };
        let p = Point3::new(0.3, -0.2, 1.1);
        let q = frame.world_from_body(&frame.body_from_world(&p));
        assert!((p - q).norm() < 1e-12);
    }

    #[test]
    fn normalizer_round_trip() {
        let seq = vec![Some(vec![1.0, 2.0]), None, Some(vec![3.0, 2.0])];
        let n = Normalizer::fit([seq.as_slice()], 2).unwrap();
        assert_eq!(n.mean, vec![2.0, 2.0]);
        assert_eq!(n.std[1], Normalizer::MIN_STD);
        let z = n.normalize(&[3.0, 2.0]).unwrap();
        assert_eq!(n.denormalize(&z), vec![3.0, 2.0]);
        assert!(n.normalize(&[1.0]).is_err());
    }
}
