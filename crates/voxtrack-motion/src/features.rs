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
//! 1. `0..15`: positions of `l_wrist, r_wrist, head, l_ankle, r_ankle` in the body frame
//!    (x, y, z each), in body-scale units.
//! 2. `15..30`: their velocities (body-scale units per second): the causal difference of the
//!    body-frame positions over [`FeatureConfig::velocity_window_secs`], smoothed by an
//!    exponential moving average with time constant [`FeatureConfig::velocity_smoothing_secs`].
//! 3. if [`FeatureConfig::root_motion`]: pelvis velocity in the current body frame
//!    (3, body-scale units per second) and the yaw rate (rad/s, positive = turning left).
//! 4. if [`FeatureConfig::joint_angles`]: flexion angles (rad, 0 = straight) of the left and
//!    right elbow and knee.
//!
//! Everything is causal (a frame's features use only it and earlier frames) so that the batch
//! [`sequence_features`] and the online [`FeatureExtractor`] give the same numbers.
//! Missing poses (`None`, non-finite coordinates, or a degenerate body such as a zero trunk)
//! give missing features; a velocity bridges a gap of at most [`FeatureConfig::max_gap_secs`],
//! after a longer gap velocities restart at zero.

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

/// Number of position coordinates (and of velocity coordinates) in a feature vector.
pub const POSITION_DIMS: usize = 3 * FEATURE_JOINTS.len();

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
}

impl Default for FeatureConfig {
    fn default() -> Self {
        Self {
            velocity_window_secs: 0.1,
            velocity_smoothing_secs: 0.3,
            max_gap_secs: 0.5,
            root_motion: true,
            joint_angles: false,
        }
    }
}

impl FeatureConfig {
    /// Length of a feature vector under this configuration.
    pub fn dimension(&self) -> usize {
        2 * POSITION_DIMS + if self.root_motion { 4 } else { 0 } + if self.joint_angles { 4 } else { 0 }
    }

    /// Checks that the durations are finite and non-negative.
    pub fn validate(&self) -> Result<(), MotionError> {
        for (field, value) in [
            ("velocity_window_secs", self.velocity_window_secs),
            ("velocity_smoothing_secs", self.velocity_smoothing_secs),
            ("max_gap_secs", self.max_gap_secs),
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
/// `yaw_rate`, `l_elbow.flexion`).
pub fn feature_names(config: &FeatureConfig) -> Vec<String> {
    let mut names = Vec::with_capacity(config.dimension());
    for suffix in [["x", "y", "z"], ["vx", "vy", "vz"]] {
        for joint in FEATURE_JOINTS {
            for s in suffix {
                names.push(format!("{}.{s}", joint.name()));
            }
        }
    }
    if config.root_motion {
        names.extend(["root.vx", "root.vy", "root.vz", "yaw_rate"].map(String::from));
    }
    if config.joint_angles {
        names.extend(
            ["l_elbow.flexion", "r_elbow.flexion", "l_knee.flexion", "r_knee.flexion"].map(String::from),
        );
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

    /// Takes the next frame's pose (`None` when the tracker lost it) and returns its features,
    /// `None` when the pose is missing or degenerate.
    pub fn push(&mut self, pose: Option<&JointPositions>) -> Option<FrameFeatures> {
        let index = self.frame_index;
        self.frame_index += 1;
        let pose = pose.filter(|p| p.is_finite())?;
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
        let alpha = self.smoothing_alpha;
        self.smoothed = match (raw, self.smoothed.take()) {
            (Some(raw), Some(mut s)) => {
                for (sv, rv) in s.joints.iter_mut().zip(raw.joints) {
                    *sv += alpha * (rv - *sv);
                }
                s.root_world += alpha * (raw.root_world - s.root_world);
                s.yaw_rate += alpha * (raw.yaw_rate - s.yaw_rate);
                Some(s)
            }
            (Some(raw), None) => Some(raw),
            // No usable earlier frame: velocities restart at zero.
            (None, _) => Some(SmoothedVelocity {
                joints: [0.0; POSITION_DIMS],
                root_world: Vector3::zeros(),
                yaw_rate: 0.0,
            }),
        };
        let velocity = self.smoothed.clone()?;

        // Keep at most what the window and gap need.
        self.history.push_back(ValidFrame { index, body_positions, pelvis, heading_rad: heading });
        while self.history.len() > self.max_gap_frames + 1 {
            self.history.pop_front();
        }

        let mut values = Vec::with_capacity(self.config.dimension());
        values.extend_from_slice(&body_positions);
        values.extend_from_slice(&velocity.joints);
        if self.config.root_motion {
            let root_body = frame.world_from_body_rotation().inverse() * velocity.root_world / scale_m;
            values.extend_from_slice(root_body.as_slice());
            values.push(velocity.yaw_rate);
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
        Some(FrameFeatures {
            values,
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

/// Features of a complete sequence (no missing poses; degenerate poses still give `None`).
pub fn clip_features(
    poses: &[JointPositions],
    fps: f64,
    config: &FeatureConfig,
) -> Result<Vec<Option<Vec<f64>>>, MotionError> {
    let mut extractor = FeatureExtractor::new(config, fps)?;
    Ok(poses.iter().map(|p| extractor.push(Some(p)).map(|f| f.values)).collect())
}

/// A copy of a raw feature sequence whose hands, head and feet move `factor` times as far:
/// body-frame positions become `first + factor · (x − first)` (`first`: the first present
/// frame) and their velocities `factor · v`; root motion and joint angles are kept. Used to
/// make training data cover smaller and larger versions of a movement (styles differ mostly
/// in amplitude).
pub fn augment_amplitude(sequence: &[Option<Vec<f64>>], factor: f64) -> Vec<Option<Vec<f64>>> {
    let Some(first) = sequence.iter().flatten().next().cloned() else {
        return sequence.to_vec();
    };
    sequence
        .iter()
        .map(|x| {
            x.as_ref().map(|x| {
                let mut y = x.clone();
                for d in 0..POSITION_DIMS.min(y.len()) {
                    y[d] = first[d] + factor * (x[d] - first[d]);
                }
                for v in y.iter_mut().take((2 * POSITION_DIMS).min(x.len())).skip(POSITION_DIMS) {
                    *v *= factor;
                }
                y
            })
        })
        .collect()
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
        let config =
            FeatureConfig { joint_angles: true, velocity_smoothing_secs: 0.1, ..FeatureConfig::default() };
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
        // Raising the right wrist at 0.6 m/s shows as an upward velocity (0.6 / 0.5 units/s).
        let last = a[19].as_ref().unwrap();
        assert!((last[15 + 3 + 2] - 1.2).abs() < 0.05, "{}", last[15 + 5]);
        // Turning left at 0.6 rad/s.
        assert!((last[2 * POSITION_DIMS + 3] - 0.6).abs() < 0.05);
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
