//! Movement recognition in the tracking loop (thesis §5.1, §5.3): the online label of every
//! tracked frame, and the movement model's predicted pose as the motion filter's control
//! input.
//!
//! [`OnlineMotion`] feeds the tracker's output, frame by frame, to a
//! [`voxtrack_motion::OnlineRecognizer`] (frames not tracked, with `--every K`, or lost, are
//! missing observations, so the HMMs keep the clip's frame rate). After each tracked frame,
//! [`OnlineMotion::control`] turns the recognizer's expected pose `K` frames ahead into the
//! control input `u` of [`crate::Tracker::set_control`]:
//!
//! 1. the constant-velocity prediction of the filter, `q_cv = q + q̇ · K dt` (what the
//!    filter would predict alone), gives the wrists' positions `w_cv` by forward kinematics;
//! 2. the recognizer's anchored prediction gives `w_hmm` (the last tracked wrist plus the
//!    displacement the movement's states expect over the `K` frames, in the predicted body
//!    frame);
//! 3. the targets are `w_cv + gain · (w_hmm − w_cv)`, each shift capped at
//!    [`RecognitionConfig::max_shift_m`];
//! 4. damped least squares over the arms' DOFs (shoulders and elbows) moves `q_cv` towards
//!    the targets; `u` is that change of pose (the filter's
//!    [`crate::prediction::ControlInput::PositionOffset`]: added to the constant-velocity
//!    prediction; zero on every other DOF).
//!
//! No control is given while the recognizer's best class is less probable than
//! [`RecognitionConfig::min_confidence`], before the filter runs, or when the filter's
//! control is not a position offset.
//!
//! # Measured
//! `voxtrack suite --motions WAVES --every 4 --seconds 10 --hmm-control MODEL` on the 9
//! held-out wave clips (`dataset-2/wave-*_001`: 3 classes × 3 styles), MODEL learned from the
//! truth of the other 110 dataset-2 clips (`voxtrack learn --motions TRAIN`), same run:
//! MPJPE 60.3 mm with the control against 57.6 mm with constant velocity alone (+4.7 %; the
//! issue asks 15 % lower); the predicted wrists are 105 mm from the truth against 97 mm
//! without control. Four frames ahead the movement model predicts the wrists no better than
//! constant velocity (as on truth poses in `voxtrack-motion`'s prediction example).
//!
//! The ceiling (`voxtrack suite ... --oracle-control --control-gain 1`: the truth wrists of
//! the next tracked frame as the targets, no cap, 10 Gauss–Newton steps): predicted wrists
//! 22 mm from the truth, MPJPE 54.7 mm against 57.6 (−4.9 %). Even a perfect prediction of
//! the wrists lowers the error by 5 %: the fit to the hull, not its start, sets the error at
//! this frame rate. Both at commit 7036f5e + the ceiling test, all-round rig, 128³.

use crate::Tracker;
use crate::prediction::ControlInput;
use nalgebra::{DMatrix, DVector};
use voxtrack_body::{Goal, goal_jacobian};
use voxtrack_core::{CanonicalJoint, JointPositions};
use voxtrack_motion::{MotionError, MotionModelSet, OnlineRecognizer};

/// Options of the recognizer in the loop, with documented defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecognitionConfig {
    /// Give the filter the movement model's prediction as its control input.
    pub control: bool,
    /// How far the control moves the wrists from the constant-velocity prediction towards
    /// the movement model's (0 = not at all, 1 = all the way). Default 0.5 (on truth poses
    /// four frames ahead, the mean of the two predictions beat either: `voxtrack-motion`'s
    /// prediction example).
    pub gain: f64,
    /// No control while the best class's posterior is below this. Default 0.6.
    pub min_confidence: f64,
    /// Largest wrist shift the control asks for (m). Default 0.15.
    pub max_shift_m: f64,
    /// Damping of the arms' least squares (m² per rad²). Default 0.01.
    pub damping: f64,
    /// Gauss–Newton steps of the arms' least squares. Default 3.
    pub iterations: usize,
}

impl Default for RecognitionConfig {
    fn default() -> Self {
        Self {
            control: false,
            gain: DEFAULT_CONTROL_GAIN,
            min_confidence: DEFAULT_MIN_CONFIDENCE,
            max_shift_m: DEFAULT_MAX_SHIFT_M,
            damping: DEFAULT_DAMPING,
            iterations: DEFAULT_IK_ITERATIONS,
        }
    }
}

/// Default [`RecognitionConfig::gain`].
pub const DEFAULT_CONTROL_GAIN: f64 = 0.5;
/// Default [`RecognitionConfig::min_confidence`].
pub const DEFAULT_MIN_CONFIDENCE: f64 = 0.6;
/// Default [`RecognitionConfig::max_shift_m`].
pub const DEFAULT_MAX_SHIFT_M: f64 = 0.15;
/// Default [`RecognitionConfig::damping`].
pub const DEFAULT_DAMPING: f64 = 0.01;
/// Default [`RecognitionConfig::iterations`].
pub const DEFAULT_IK_ITERATIONS: usize = 3;

/// The joints of the arms the control may move (DOF name prefixes of the human model).
const ARM_JOINTS: [&str; 4] = ["l_shoulder", "l_elbow", "r_shoulder", "r_elbow"];

/// The wrists the control steers, with the movement model's joint of the same name.
const CONTROLLED: [CanonicalJoint; 2] = [CanonicalJoint::LWrist, CanonicalJoint::RWrist];

/// The online recognizer beside a tracker (see the module docs).
#[derive(Debug, Clone)]
pub struct OnlineMotion {
    recognizer: OnlineRecognizer,
    labels: Vec<String>,
    fps: f64,
    every: usize,
    next_index: usize,
    config: RecognitionConfig,
    last_label: Option<usize>,
}

impl OnlineMotion {
    /// A recognizer for a sequence at `fps` frames per second tracked every `every`-th frame.
    pub fn new(
        model: &MotionModelSet,
        fps: f64,
        every: usize,
        config: RecognitionConfig,
    ) -> Result<Self, MotionError> {
        let invalid = |field, value: String, why| Err(MotionError::InvalidParameter { field, value, why });
        if !(0.0..=1.0).contains(&config.gain) {
            return invalid("gain", config.gain.to_string(), "must be in [0, 1]");
        }
        if !(config.max_shift_m.is_finite() && config.max_shift_m >= 0.0) {
            return invalid("max_shift_m", config.max_shift_m.to_string(), "must be finite and >= 0");
        }
        if !(config.damping.is_finite() && config.damping > 0.0) {
            return invalid("damping", config.damping.to_string(), "must be finite and > 0");
        }
        let recognizer = OnlineRecognizer::new(model, fps)?;
        let labels = recognizer.labels().into_iter().map(String::from).collect();
        Ok(Self { recognizer, labels, fps, every: every.max(1), next_index: 0, config, last_label: None })
    }

    /// The options.
    pub fn config(&self) -> &RecognitionConfig {
        &self.config
    }

    /// Takes the tracker's output for sequence frame `index` (`None` when lost); frames
    /// skipped since the last call count as missing. Returns the online label after it.
    /// An index not after the last one is ignored (the label stays).
    pub fn observe(&mut self, index: usize, joints: Option<&JointPositions>) -> Option<&str> {
        if index >= self.next_index {
            while self.next_index < index {
                self.recognizer.push_pose(None);
                self.next_index += 1;
            }
            self.recognizer.push_pose(joints);
            self.next_index = index + 1;
            self.last_label = self.recognizer.best_class();
        }
        self.label()
    }

    /// The online label now (`None` before the first usable pose).
    pub fn label(&self) -> Option<&str> {
        self.last_label.and_then(|k| self.labels.get(k)).map(String::as_str)
    }

    /// Posterior of the online label.
    pub fn confidence(&self) -> f64 {
        self.last_label.and_then(|k| self.recognizer.posteriors().get(k).copied()).unwrap_or(0.0)
    }

    /// The recognizer.
    pub fn recognizer(&self) -> &OnlineRecognizer {
        &self.recognizer
    }

    /// The control input for the tracker's next step (`every` frames after the last observed
    /// one), or `None` (see the module docs).
    pub fn control(&self, tracker: &Tracker) -> Option<Vec<f64>> {
        if !self.config.control || tracker.config().prediction.control != ControlInput::PositionOffset {
            return None;
        }
        let predicted = self.recognizer.predict_pose(self.every)?;
        if predicted.confidence < self.config.min_confidence {
            return None;
        }
        let targets = CONTROLLED.map(|joint| predicted.joints.get(joint));
        steer_wrists(tracker, &targets, self.every as f64 / self.fps, &self.config)
    }
}

/// The control input that moves the filter's constant-velocity prediction `dt_secs` ahead so
/// that its wrists go `config.gain` of the way towards `targets` (left, right wrist; each
/// shift capped at [`RecognitionConfig::max_shift_m`]) by damped least squares over the arms
/// (steps 1, 3 and 4 of the module docs). `None` before the filter runs, or when the targets
/// or the solution are not finite. [`OnlineMotion::control`] passes the movement model's
/// prediction; the suite's ceiling test (`SuiteConfig::oracle_control`) the truth.
pub fn steer_wrists(
    tracker: &Tracker,
    targets: &[nalgebra::Point3<f64>; 2],
    dt_secs: f64,
    config: &RecognitionConfig,
) -> Option<Vec<f64>> {
    let skeleton = tracker.skeleton()?;
    let (q, rates) = tracker.filter_state()?;
    let goals: Vec<_> = CONTROLLED.iter().copied().zip(targets.iter().copied()).collect();
    steer(
        skeleton,
        &q,
        &rates,
        &goals,
        |name| ARM_JOINTS.iter().any(|j| name.starts_with(j)),
        dt_secs,
        config,
    )
}

/// Steps 1, 3 and 4 of the module docs from the filter's pose `q` and `rates`, for `goals`
/// (joint, target) over the DOFs whose name `moves` accepts.
fn steer(
    skeleton: &voxtrack_body::Skeleton,
    q: &[f64],
    rates: &[f64],
    goals: &[(CanonicalJoint, nalgebra::Point3<f64>)],
    moves: impl Fn(&str) -> bool,
    dt_secs: f64,
    config: &RecognitionConfig,
) -> Option<Vec<f64>> {
    let n = skeleton.dof_count();
    if q.len() != n || rates.len() != n {
        return None;
    }
    let q_cv: Vec<f64> = q.iter().zip(rates).map(|(p, v)| p + v * dt_secs).collect();
    let dofs: Vec<usize> =
        skeleton.dofs().iter().enumerate().filter(|(_, d)| moves(&d.name)).map(|(i, _)| i).collect();
    if dofs.is_empty() {
        return None;
    }
    let frames = skeleton.forward(&q_cv);
    let markers = skeleton.markers();
    let goals: Vec<Goal> = goals
        .iter()
        .map(|&(joint, target)| {
            let marker = markers[joint.index()];
            let cv = skeleton.marker_position(&frames, &marker);
            let mut shift = (target - cv) * config.gain;
            let norm = shift.norm();
            if norm > config.max_shift_m {
                shift *= config.max_shift_m / norm;
            }
            Goal { marker, target: cv + shift, weight: 1.0 }
        })
        .collect();
    if goals.iter().any(|g| !g.target.coords.iter().all(|v| v.is_finite())) {
        return None;
    }
    let mut q_new = q_cv.clone();
    least_squares(skeleton, &mut q_new, &goals, &dofs, config);
    let u: Vec<f64> = q_new.iter().zip(&q_cv).map(|(a, b)| a - b).collect();
    u.iter().all(|v| v.is_finite()).then_some(u)
}

/// Damped Gauss–Newton over the DOFs `dofs` only: `Δ = (JᵀJ + λI)⁻¹ Jᵀ r`.
fn least_squares(
    skeleton: &voxtrack_body::Skeleton,
    q: &mut [f64],
    goals: &[Goal],
    dofs: &[usize],
    config: &RecognitionConfig,
) {
    for _ in 0..config.iterations {
        let frames = skeleton.forward(q);
        let full = goal_jacobian(skeleton, &frames, goals);
        let jacobian = DMatrix::from_fn(full.nrows(), dofs.len(), |r, c| full[(r, dofs[c])]);
        let residual = DVector::from_iterator(
            3 * goals.len(),
            goals.iter().flat_map(|g| {
                let d = g.target - skeleton.marker_position(&frames, &g.marker);
                [d.x, d.y, d.z]
            }),
        );
        let normal = jacobian.transpose() * &jacobian
            + DMatrix::<f64>::identity(dofs.len(), dofs.len()) * config.damping;
        let Some(step) = normal.cholesky().map(|c| c.solve(&(jacobian.transpose() * residual))) else {
            return;
        };
        for (&j, s) in dofs.iter().zip(step.iter()) {
            q[j] = skeleton.dofs()[j].clamp(q[j] + s);
        }
    }
}

/// The online labels as runs of frames: `0-12 walk, 13-89 run` (`-` before the first label).
pub fn label_runs(frames: &[Option<String>]) -> String {
    let mut out: Vec<String> = Vec::new();
    let mut start = 0;
    for t in 1..=frames.len() {
        if t == frames.len() || frames[t] != frames[start] {
            let label = frames[start].as_deref().unwrap_or("-");
            out.push(format!("{start}-{} {label}", t - 1));
            start = t;
        }
    }
    out.join(", ")
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    use nalgebra::{Point3, Vector3};
    use voxtrack_motion::{LabelledClip, LearnConfig, learn_supervised};

    fn clip(label: &str, wave: bool, phase: f64) -> LabelledClip {
        let poses = (0..60)
            .map(|t| {
                let s = (t as f64 * 0.3 + phase).sin();
                let mut p = JointPositions::zeros();
                for (j, xyz) in [
                    (CanonicalJoint::Pelvis, [0.0, 0.0, 1.0]),
                    (CanonicalJoint::Neck, [0.0, 0.0, 1.5]),
                    (CanonicalJoint::Head, [0.0, 0.0, 1.65]),
                    (CanonicalJoint::LHip, [0.0, 0.1, 0.95]),
                    (CanonicalJoint::RHip, [0.0, -0.1, 0.95]),
                    (CanonicalJoint::LShoulder, [0.0, 0.2, 1.45]),
                    (CanonicalJoint::RShoulder, [0.0, -0.2, 1.45]),
                    (CanonicalJoint::LWrist, [0.0, 0.25, 0.95]),
                    (
                        CanonicalJoint::RWrist,
                        [0.0, -0.25, if wave { 1.7 + 0.1 * s } else { 0.95 + 0.02 * s }],
                    ),
                    (CanonicalJoint::LAnkle, [0.0, 0.1, 0.08]),
                    (CanonicalJoint::RAnkle, [0.0, -0.1, 0.08]),
                ] {
                    p.set(j, Point3::new(xyz[0], xyz[1], xyz[2]));
                }
                p
            })
            .collect();
        LabelledClip { label: label.into(), poses, fps: 30.0, style: None, path: None }
    }

    #[test]
    fn online_labels_with_skipped_frames_and_checked_options() {
        let clips = [
            clip("rest", false, 0.0),
            clip("rest", false, 1.0),
            clip("wave", true, 0.0),
            clip("wave", true, 2.0),
        ];
        let model = learn_supervised(&clips, &LearnConfig { states: 3, ..LearnConfig::default() }).unwrap();
        let test = clip("wave", true, 0.7);
        let mut online = OnlineMotion::new(&model, 30.0, 4, RecognitionConfig::default()).unwrap();
        assert_eq!(online.label(), None);
        for index in (0..test.poses.len()).step_by(4) {
            online.observe(index, Some(&test.poses[index]));
        }
        assert_eq!(online.label(), Some("wave"));
        assert!(online.confidence() > 0.5);
        // Frames not tracked were pushed as missing: the recognizer kept the clip's rate.
        assert_eq!(online.recognizer().frames(), (57, 15));
        // An index not after the last is ignored.
        online.observe(3, None);
        assert_eq!(online.recognizer().frames().0, 57);
        for bad in [
            RecognitionConfig { gain: 1.5, ..RecognitionConfig::default() },
            RecognitionConfig { max_shift_m: f64::NAN, ..RecognitionConfig::default() },
            RecognitionConfig { damping: 0.0, ..RecognitionConfig::default() },
        ] {
            assert!(OnlineMotion::new(&model, 30.0, 1, bad).is_err());
        }
    }

    #[test]
    fn steering_moves_the_predicted_wrists_towards_their_targets() {
        use voxtrack_body::{BodyDimensions, human_skeleton, standing_pose};
        let d = BodyDimensions::from_height(1.75);
        let skeleton = human_skeleton(&d).unwrap();
        let q = standing_pose(&skeleton, &d, 0.0, 0.0, 0.0);
        let rates = vec![0.0; q.len()];
        let wrists = |q: &[f64]| {
            let p = skeleton.canonical_positions(&skeleton.forward(q));
            CONTROLLED.map(|j| p.get(j))
        };
        let start = wrists(&q);
        let targets = [start[0] + Vector3::new(0.05, 0.0, 0.15), start[1] + Vector3::new(0.1, 0.0, 0.1)];
        let goals: Vec<_> = CONTROLLED.iter().copied().zip(targets).collect();
        let arms = |name: &str| ARM_JOINTS.iter().any(|j| name.starts_with(j));
        let config = RecognitionConfig { gain: 1.0, max_shift_m: 1.0, iterations: 10, ..Default::default() };
        let u = steer(&skeleton, &q, &rates, &goals, arms, 0.1, &config).unwrap();
        let moved: Vec<f64> = q.iter().zip(&u).map(|(a, b)| a + b).collect();
        for (k, (w, t)) in wrists(&moved).iter().zip(&targets).enumerate() {
            assert!((w - t).norm() < 0.02, "wrist {k} {:.3} m from its target", (w - t).norm());
        }
        // Only the arms move, and gain 0 asks for nothing.
        for (i, dof) in skeleton.dofs().iter().enumerate() {
            if !arms(&dof.name) {
                assert_eq!(u[i], 0.0, "{}", dof.name);
            }
        }
        let still = RecognitionConfig { gain: 0.0, ..config };
        let u0 = steer(&skeleton, &q, &rates, &goals, arms, 0.1, &still).unwrap();
        assert!(u0.iter().all(|v| v.abs() < 1e-9));
        // The shift cap holds the wrists back.
        let capped = RecognitionConfig { max_shift_m: 0.05, ..config };
        let u = steer(&skeleton, &q, &rates, &goals, arms, 0.1, &capped).unwrap();
        let moved: Vec<f64> = q.iter().zip(&u).map(|(a, b)| a + b).collect();
        for (w, s) in wrists(&moved).iter().zip(&start) {
            assert!((w - s).norm() < 0.06);
        }
    }

    #[test]
    fn runs_of_labels() {
        let f = |s: &str| Some(s.to_string());
        assert_eq!(label_runs(&[None, f("a"), f("a"), f("b")]), "0-0 -, 1-2 a, 3-3 b");
        assert_eq!(label_runs(&[]), "");
    }
}
