//! Online recognition (the forward algorithm one frame at a time), whole-clip recognition
//! and the high-level prediction of the next pose (thesis §5.1, §5.3).

use crate::MotionError;
use crate::features::{BodyFrame, FEATURE_JOINTS, FeatureExtractor, FrameFeatures, POSE_DIMS, POSITION_DIMS};
use crate::hmm::log_sum_exp;
use crate::model::{ChainTables, MotionModelSet};
use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use voxtrack_core::{CanonicalJoint, JointPositions};

/// Online recognition settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OnlineConfig {
    /// Probability per frame that the movement class changes (0 = one movement per
    /// sequence: the class posterior is then exactly `p(class | all frames so far)`). For a
    /// continuous stream of several movements use a small value such as 1e-3: the class
    /// posterior is then predicted as `(1 − ε) p + ε / C` before each frame (an
    /// interacting-multiple-model approximation; each class keeps its own state filter).
    pub switch_probability: f64,
}

impl Default for OnlineConfig {
    fn default() -> Self {
        Self { switch_probability: 0.0 }
    }
}

/// Incremental recognizer: push one pose (or feature vector) per frame, read the class
/// posteriors. Owns a copy of the model (a few hundred kilobytes at most).
#[derive(Debug, Clone)]
pub struct OnlineRecognizer {
    model: MotionModelSet,
    config: OnlineConfig,
    extractor: FeatureExtractor,
    tables: Vec<ChainTables>,
    state_means: Vec<Vec<Vec<f64>>>,
    /// Per class: `log p(s_t | o_1..t, class)`; empty before the first frame.
    log_filter: Vec<Vec<f64>>,
    /// Per class: `log p(o_1..t | class)`.
    log_evidence: Vec<f64>,
    /// `log p(class | o_1..t)`.
    log_posterior: Vec<f64>,
    frames: usize,
    observed_frames: usize,
    last_features: Option<FrameFeatures>,
    last_pose: Option<JointPositions>,
    frames_since_features: usize,
}

impl OnlineRecognizer {
    /// A recognizer for poses at `fps` frames per second, with default settings.
    pub fn new(model: &MotionModelSet, fps: f64) -> Result<Self, MotionError> {
        Self::with_config(model, fps, &OnlineConfig::default())
    }

    /// A recognizer with explicit settings.
    pub fn with_config(model: &MotionModelSet, fps: f64, config: &OnlineConfig) -> Result<Self, MotionError> {
        model.validate()?;
        if !(0.0..1.0).contains(&config.switch_probability) {
            return Err(MotionError::InvalidParameter {
                field: "switch_probability",
                value: config.switch_probability.to_string(),
                why: "must be in [0, 1)",
            });
        }
        let c = model.class_count();
        Ok(Self {
            model: model.clone(),
            config: config.clone(),
            extractor: FeatureExtractor::new(&model.features, fps)?,
            tables: model.chain_tables(),
            state_means: (0..c).map(|k| model.state_means(k)).collect(),
            log_filter: vec![Vec::new(); c],
            log_evidence: vec![0.0; c],
            log_posterior: vec![-(c as f64).ln(); c],
            frames: 0,
            observed_frames: 0,
            last_features: None,
            last_pose: None,
            frames_since_features: 0,
        })
    }

    /// The model.
    pub fn model(&self) -> &MotionModelSet {
        &self.model
    }

    /// Class labels, in the order of [`OnlineRecognizer::posteriors`].
    pub fn labels(&self) -> Vec<&str> {
        self.model.labels()
    }

    /// Takes the next frame's pose (`None` when the tracker lost it) and returns the class
    /// posteriors `p(class | frames so far)` in label order.
    pub fn push_pose(&mut self, pose: Option<&JointPositions>) -> Vec<f64> {
        let features = self.extractor.push(pose);
        let z = features.as_ref().and_then(|f| self.model.observation(&f.values).ok());
        match features {
            Some(f) => {
                self.last_features = Some(f);
                self.last_pose = pose.copied();
                self.frames_since_features = 0;
            }
            None => self.frames_since_features += 1,
        }
        self.step(z.as_ref());
        self.posteriors()
    }

    /// Takes the next frame's raw (not standardised) feature vector, laid out as
    /// [`crate::features`] describes, or `None` when missing. Prediction needs poses, so
    /// after this [`predict_next`] returns `None`.
    pub fn push_features(&mut self, features: Option<&[f64]>) -> Result<Vec<f64>, MotionError> {
        let z = features.map(|x| self.model.observation(x)).transpose()?;
        self.last_features = None;
        self.last_pose = None;
        self.step(z.as_ref());
        Ok(self.posteriors())
    }

    fn step(&mut self, z: Option<&Vec<f64>>) {
        let c = self.tables.len();
        let emissions = z.map(|z| self.model.frame_log_emissions(z));
        let eps = self.config.switch_probability;
        let mut step_ll = vec![0.0; c];
        for k in 0..c {
            let tab = &self.tables[k];
            let n = tab.log_initial.len();
            let predicted: Vec<f64> = if self.log_filter[k].is_empty() {
                tab.log_initial.clone()
            } else {
                let prev = &self.log_filter[k];
                let mut terms = vec![0.0; n];
                (0..n)
                    .map(|j| {
                        for i in 0..n {
                            terms[i] = prev[i] + tab.log_transition[i * n + j];
                        }
                        log_sum_exp(&terms)
                    })
                    .collect()
            };
            self.log_filter[k] = match &emissions {
                Some(e) => {
                    let joint: Vec<f64> = predicted.iter().zip(&e[k]).map(|(p, b)| p + b).collect();
                    let ll = log_sum_exp(&joint);
                    step_ll[k] = ll;
                    joint.iter().map(|v| v - ll).collect()
                }
                None => predicted,
            };
            self.log_evidence[k] += step_ll[k];
        }
        if eps > 0.0 {
            let post: Vec<f64> = self.log_posterior.iter().map(|l| l.exp()).collect();
            for k in 0..c {
                self.log_posterior[k] = ((1.0 - eps) * post[k] + eps / c as f64).ln() + step_ll[k];
            }
        } else {
            for k in 0..c {
                self.log_posterior[k] += step_ll[k];
            }
        }
        let norm = log_sum_exp(&self.log_posterior);
        if norm.is_finite() {
            for l in &mut self.log_posterior {
                *l -= norm;
            }
        }
        self.frames += 1;
        if z.is_some() {
            self.observed_frames += 1;
        }
    }

    /// `p(class | frames so far)`, label order.
    pub fn posteriors(&self) -> Vec<f64> {
        self.log_posterior.iter().map(|l| l.exp()).collect()
    }

    /// `log p(frames so far | class)`, label order (the forward log-likelihood).
    pub fn log_likelihoods(&self) -> &[f64] {
        &self.log_evidence
    }

    /// Index of the most probable class, `None` before any observed frame.
    pub fn best_class(&self) -> Option<usize> {
        if self.observed_frames == 0 {
            return None;
        }
        let mut best = (0, f64::NEG_INFINITY);
        for (k, l) in self.log_posterior.iter().enumerate() {
            if *l > best.1 {
                best = (k, *l);
            }
        }
        Some(best.0)
    }

    /// Label of the most probable class, `None` before any observed frame.
    pub fn current_label(&self) -> Option<&str> {
        let labels = self.labels();
        self.best_class().map(|k| labels[k])
    }

    /// Frames pushed, and frames with features.
    pub fn frames(&self) -> (usize, usize) {
        (self.frames, self.observed_frames)
    }

    /// The expected whole pose `horizon_frames` after the last pushed frame (1 = the next
    /// frame; with a tracker that steps every K-th frame, pass K and push only the tracked
    /// frames with `fps / K`): the high-level prediction for the tracking filter's control
    /// input (thesis §5.1). `None` before the first usable pose or after
    /// [`OnlineRecognizer::push_features`].
    ///
    /// Every joint of the last usable pose is carried with the predicted body frame (pelvis
    /// moved on with its smoothed velocity, heading turned on with the yaw rate); wrists, head
    /// and ankles then take the HMM's anchored prediction
    /// ([`PredictedJoint::anchored_position_world_m`]).
    pub fn predict_pose(&self, horizon_frames: usize) -> Option<PredictedPose> {
        let last = self.last_features.as_ref()?;
        let pose = self.last_pose.as_ref()?;
        let predicted = predict_ahead(self, horizon_frames)?;
        let mut joints = JointPositions::zeros();
        for joint in CanonicalJoint::ALL {
            let in_body = last.frame.body_from_world(&pose.get(joint));
            joints.set(joint, predicted.body_frame.world_from_body(&in_body));
        }
        for j in &predicted.joints {
            joints.set(j.joint, j.anchored_position_world_m);
        }
        let best = self.best_class();
        let labels = self.labels();
        Some(PredictedPose {
            horizon_frames: predicted.horizon_frames,
            joints,
            label: best.map(|k| labels[k].to_owned()),
            confidence: best.map_or(0.0, |k| predicted.class_posteriors[k]),
        })
    }
}

/// What [`OnlineRecognizer::predict_pose`] returns.
#[derive(Debug, Clone, PartialEq)]
pub struct PredictedPose {
    /// Frames ahead of the last pushed frame.
    pub horizon_frames: usize,
    /// The expected pose, every canonical joint (world metres, z up).
    pub joints: JointPositions,
    /// The most probable movement class now (the online label).
    pub label: Option<String>,
    /// Its posterior probability.
    pub confidence: f64,
}

/// The result of recognizing one clip (the `voxtrack recognize --json` object, less `clip`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Recognition {
    /// Most likely class over the whole clip.
    pub label: String,
    /// `log p(clip | class)` per class (natural log).
    pub scores: BTreeMap<String, f64>,
    /// Online label after each frame (`None` before the first frame with a pose).
    pub frames: Vec<Option<String>>,
    /// Frames from the clip start until the online label equals `label` and stays so.
    pub latency_frames: usize,
}

/// A [`Recognition`] with the clip it is of: the `voxtrack recognize --json` object, fields
/// in the order `clip, label, scores, frames, latency_frames`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClipRecognition {
    /// The clip's file name.
    pub clip: String,
    /// Most likely class over the whole clip.
    pub label: String,
    /// `log p(clip | class)` per class (natural log).
    pub scores: BTreeMap<String, f64>,
    /// Online label after each frame (`null` before the first frame with a pose).
    pub frames: Vec<Option<String>>,
    /// Frames from the clip start until the online label equals `label` and stays so.
    pub latency_frames: usize,
}

impl Recognition {
    /// The result named after its clip.
    pub fn for_clip(self, clip: impl Into<String>) -> ClipRecognition {
        ClipRecognition {
            clip: clip.into(),
            label: self.label,
            scores: self.scores,
            frames: self.frames,
            latency_frames: self.latency_frames,
        }
    }
}

/// Frames from the start until `frames[t..]` all equal `label`; `None` if the last frame
/// differs (or the sequence is empty).
pub fn latency_frames(frames: &[Option<String>], label: &str) -> Option<usize> {
    if frames.last().and_then(|l| l.as_deref()) != Some(label) {
        return None;
    }
    let stable = frames.iter().rev().take_while(|l| l.as_deref() == Some(label)).count();
    Some(frames.len() - stable)
}

/// Recognizes a complete clip (`voxtrack recognize --model MODEL --motion CLIP.bvh`).
pub fn recognize(
    model: &MotionModelSet,
    poses: &[JointPositions],
    fps: f64,
) -> Result<Recognition, MotionError> {
    let with_gaps: Vec<Option<JointPositions>> = poses.iter().copied().map(Some).collect();
    recognize_with_gaps(model, &with_gaps, fps)
}

/// Recognizes a tracked sequence in which some poses are missing (`--through-tracker`).
pub fn recognize_with_gaps(
    model: &MotionModelSet,
    poses: &[Option<JointPositions>],
    fps: f64,
) -> Result<Recognition, MotionError> {
    let mut rec = OnlineRecognizer::new(model, fps)?;
    let labels: Vec<String> = model.labels().into_iter().map(String::from).collect();
    let mut frames = Vec::with_capacity(poses.len());
    for p in poses {
        rec.push_pose(p.as_ref());
        frames.push(rec.best_class().map(|k| labels[k].clone()));
    }
    let best = rec.best_class().ok_or_else(|| MotionError::NotEnoughData {
        what: "recognition".into(),
        why: format!("none of the {} frames has a usable pose", poses.len()),
    })?;
    let label = labels[best].clone();
    let scores = labels.iter().cloned().zip(rec.log_likelihoods().iter().copied()).collect();
    // With switch probability 0 the last online label is the whole-clip label, so this is Some.
    let latency = latency_frames(&frames, &label).unwrap_or(frames.len());
    Ok(Recognition { label, scores, frames, latency_frames: latency })
}

/// A predicted joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PredictedJoint {
    /// Which joint (one of [`FEATURE_JOINTS`]).
    pub joint: CanonicalJoint,
    /// Expected world position (m, z up) at the predicted frame: the state means' body-frame
    /// position mapped with the predicted body frame (coarse: a state covers a range of poses).
    pub position_world_m: Point3<f64>,
    /// The last observed body-frame position plus the displacement the HMM expects,
    /// `dt · Σ_{s=1..h} E[v_{t+s}]` (the state means' body-frame velocities under the
    /// propagated state distribution), mapped with the predicted body frame: the prediction
    /// anchored on the measurement. A wave's turn-round is in it when the state distribution
    /// moves on to the states of the opposite stroke.
    pub anchored_position_world_m: Point3<f64>,
    /// Expected world velocity (m/s) at the predicted frame.
    pub velocity_world_mps: Vector3<f64>,
}

/// What [`predict_next`] / [`predict_ahead`] return.
///
/// The expected pose vector is `E[x_{t+h} | o_1..t] = Σ_c p(c | o_1..t) Σ_j p(s_{t+h} = j |
/// o_1..t, c) μ_{c,j}`, with the state distribution propagated `h` steps through each class's
/// transition matrix (`μ_{c,j}`: [`crate::ClassModel::state_pose_means`]). It (positions and
/// velocities in the body frame, body-scale units) is mapped to the world with the
/// *predicted* body frame: the
/// current pelvis moved by `h · dt` times the current smoothed pelvis velocity, the current
/// heading turned by `h · dt` times the current yaw rate, the current body scale.
#[derive(Debug, Clone, PartialEq)]
pub struct PredictedFeatures {
    /// Frames ahead of the last pushed frame (1 = the next frame).
    pub horizon_frames: usize,
    /// Frames since the last frame with a pose (0 when the last frame had one).
    pub frames_since_observation: usize,
    /// Expected pose vector ([`crate::features::FrameFeatures::pose_values`] layout).
    pub features: Vec<f64>,
    /// The predicted body frame used to map it to the world.
    pub body_frame: BodyFrame,
    /// Expected world positions and velocities of `l_wrist, r_wrist, head, l_ankle, r_ankle`.
    pub joints: Vec<PredictedJoint>,
    /// `p(class | o_1..t)`, label order.
    pub class_posteriors: Vec<f64>,
}

impl PredictedFeatures {
    /// The predicted world position of one of [`FEATURE_JOINTS`].
    pub fn position_world_m(&self, joint: CanonicalJoint) -> Option<Point3<f64>> {
        self.joints.iter().find(|j| j.joint == joint).map(|j| j.position_world_m)
    }
}

/// Prediction of the next frame (see [`PredictedFeatures`]); `None` before the first pose.
pub fn predict_next(recognizer: &OnlineRecognizer) -> Option<PredictedFeatures> {
    predict_ahead(recognizer, 1)
}

/// Prediction `horizon_frames` ahead of the last pushed frame (≥ 1).
pub fn predict_ahead(recognizer: &OnlineRecognizer, horizon_frames: usize) -> Option<PredictedFeatures> {
    let last = recognizer.last_features.as_ref()?;
    let dim = POSE_DIMS;
    let posteriors = recognizer.posteriors();
    let h = horizon_frames.max(1);
    let dt_secs = recognizer.extractor.dt_secs();
    let mut z = vec![0.0; dim];
    // Σ_{s=1..h} E[v_{t+s}] of the joints (body frame, body-scale units per second).
    let mut summed_velocity = [0.0; POSITION_DIMS];
    for (k, (tab, means)) in recognizer.tables.iter().zip(&recognizer.state_means).enumerate() {
        let n = tab.log_initial.len();
        let mut p: Vec<f64> = if recognizer.log_filter[k].is_empty() {
            tab.log_initial.iter().map(|l| l.exp()).collect()
        } else {
            recognizer.log_filter[k].iter().map(|l| l.exp()).collect()
        };
        // Frames already missed count as steps too.
        for step in 0..h + recognizer.frames_since_features {
            p = (0..n).map(|j| (0..n).map(|i| p[i] * tab.transition[i * n + j]).sum()).collect();
            let last_step = step + 1 == h + recognizer.frames_since_features;
            for (pj, mean) in p.iter().zip(means) {
                let w = posteriors[k] * pj;
                for (sv, m) in summed_velocity.iter_mut().zip(&mean[POSITION_DIMS..]) {
                    *sv += w * m;
                }
                if last_step {
                    for (v, m) in z.iter_mut().zip(mean) {
                        *v += w * m;
                    }
                }
            }
        }
    }
    let features = z;
    let ahead_secs = (h + recognizer.frames_since_features) as f64 * recognizer.extractor.dt_secs();
    let body_frame = BodyFrame {
        origin: last.frame.origin + last.root_velocity_world_mps * ahead_secs,
        heading_rad: crate::features::wrap_angle(
            last.frame.heading_rad + last.yaw_rate_rad_per_s * ahead_secs,
        ),
        scale_m: last.frame.scale_m,
    };
    let joints = FEATURE_JOINTS
        .iter()
        .enumerate()
        .map(|(j, joint)| {
            let p = Point3::new(features[3 * j], features[3 * j + 1], features[3 * j + 2]);
            let v = POSITION_DIMS + 3 * j;
            let vel = Vector3::new(features[v], features[v + 1], features[v + 2]);
            let position_world_m = body_frame.world_from_body(&p);
            let change =
                Vector3::new(summed_velocity[3 * j], summed_velocity[3 * j + 1], summed_velocity[3 * j + 2])
                    * dt_secs;
            let observed = Point3::new(
                last.pose_values[3 * j],
                last.pose_values[3 * j + 1],
                last.pose_values[3 * j + 2],
            );
            let anchored_position_world_m = body_frame.world_from_body(&(observed + change));
            // World velocity = root velocity + yaw rate × lever arm + body-relative velocity.
            let omega = Vector3::new(0.0, 0.0, last.yaw_rate_rad_per_s);
            let velocity_world_mps = last.root_velocity_world_mps
                + omega.cross(&(position_world_m - body_frame.origin))
                + body_frame.world_vector_from_body(&vel);
            PredictedJoint { joint: *joint, position_world_m, anchored_position_world_m, velocity_world_mps }
        })
        .collect();
    Some(PredictedFeatures {
        horizon_frames: h,
        frames_since_observation: recognizer.frames_since_features,
        features,
        body_frame,
        joints,
        class_posteriors: posteriors,
    })
}

/// The current (last observed) body frame and features of the recognizer, if any.
pub fn last_observation(recognizer: &OnlineRecognizer) -> Option<&FrameFeatures> {
    recognizer.last_features.as_ref()
}
