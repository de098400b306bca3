//! Motion prediction for the tracker: an extended Kalman filter (`voxtrack-filter`) over the
//! body model's pose (thesis §2.5, §5.1, §5.2).
//!
//! - State `x = [q, q̇]`: the 43 DOFs of the body model (root position in metres, root and
//!   joint angles in radians) and their rates.
//! - Process `f`: constant velocity per DOF ([`ConstantVelocity`]) plus a control input `u`
//!   (one value per DOF, meaning set by [`PredictionConfig::control`]; zero unless a caller,
//!   e.g. a movement recognizer, sets one with [`crate::Tracker::set_control`]).
//! - Measurements, each with its own adaptive trust (§3.2, [`AdaptiveTrust`]):
//!   1. the 3-D head and hands found by skin colour ([`HandsHeadMeasurement`]: `h` = forward
//!      kinematics of the three skin points, `H` = the body crate's analytic
//!      [`goal_jacobian`]; `R` = the triangulation covariance plus a floor), gated by their
//!      Mahalanobis distance;
//!   2. the fitted pose, observing `q` directly (one block per DOF, not gated: the fit is the
//!      main source and the filter must follow it after a re-initialization).
//! - Per frame: predict → update with the features → the estimate's `q` is the fit's start
//!   pose, and the hands the filter accepted (squared Mahalanobis distance ≤
//!   [`PredictionConfig::feature_goal_max_nis`]) are goals of the fit → fit → update with the
//!   fitted pose. Feature identities are kept from frame to frame (a feature the filter
//!   accepted predicts its own next position), hands found on the wrong sides of the body are
//!   swapped, and the head's skin offset from the model's head marker is learnt online.
//!
//! - Optionally, after an initialization the next [`PredictionConfig::race_after_init_frames`]
//!   frames race a fresh initialization against the tracked pose: a bad first model otherwise
//!   survives until a periodic race or a loss, and its skin features follow it (blob
//!   identities come from the model's predicted hands).
//!
//! # Measured (2-core machine shared with other builds; with vs `--no-predict`, same run)
//! By `RAYON_NUM_THREADS=1 cargo run --release -p voxtrack --example predict_study -- 5 4 CLIPS…`
//! (trackers in lockstep on the same rendered frames; lost = lost or over 150 mm; CPU = the
//! tracker steps' thread CPU time). "14 clips": the Bandai Namco clips that stay in the box
//! (dataset-1 bow, bye, byebye, call, guide, punch, respond, slash; dataset-2 raise-up-* and
//! wave-* `normal_001`); "held out": the 12 dataset-2 raise-up-* and wave-* `normal_002` /
//! `normal_003` clips; 5 s each, every 4th frame.
//! - At 3e54ca0 (all-round rig, no periodic re-initialization race), defaults as committed:
//!   14 clips 89.1 mm, lost 48 of 413 vs 111.1 mm, lost 36 (ratio 1.33: `call` is lost by
//!   both, 28 vs 29 frames; `slash` only with prediction, 19 vs 0), CPU 1.12×; held out
//!   60.6 mm, lost 0 of 316 vs 122.8 mm, lost 80, CPU 1.13×. With
//!   [`PredictionConfig::race_after_init_frames`] = 2: 88.1 mm, lost 48 and 64.1 mm, lost 0, at
//!   CPU 1.74× and 2.06×.
//! - Before f760363 (periodic race every 10 frames, old rig) the races after an initialization
//!   paid: 14 clips lost 18 → 10 of 413 (no prediction 53), held out 34 → 22 of 316 (no
//!   prediction 81); the same races without prediction did not (lost 58 and 41).
//! - Measured worse on the 14 clips before f760363 and left off: velocity damping 4 / 10 /
//!   25 s⁻¹ (lost 52 / 46 / 35 of 413), angle density 5 (lost 28), the per-DOF densities of
//!   [`MOTION_ACCEL_DENSITIES`] ×1 / ×0.3 (lost 25 / 27); a second fit from the last pose,
//!   kept when it scored better (lost 47: the voxel score prefers wrong arms), an IK step
//!   of an arm to its far hand feature and a race triggered by features far from the model
//!   (no change: after a bad initialization the features follow the wrong model).
//! - The prediction as a start pose is worse than the last fitted pose at every 4th frame
//!   (at 3e54ca0: 102.3 vs 96.3 mm over the joints, 14 clips; 77.6 vs 69.5 mm held out): the
//!   gain comes from the features (fit goals, filter update), not from extrapolation.
//! - Features (skin centroid): hands median 14 mm from the truth's skin point; head 34–74 mm
//!   from the truth's head joint but 2–24 mm (median per clip) from the head joint moved by
//!   the clip's mean offset of the feature in the head frame (the face's skin: 0–66 mm
//!   forward, 25–44 mm up of the head joint, depending on the skeleton and the head's pose).
//! - Earlier figures (old rig, `predict_tune`, `e0beefc`): demo 70.7 mm, lost 0 vs 74.2 mm, 17;
//!   CMU 10 s 92.8 mm, 27.34 % vs 109.0 mm, 27.82 %; Bandai `normal_001` 3 s 81.0 mm,
//!   11.78 % vs 102.4 mm, 18.05 %.

use nalgebra::{DMatrix, DVector, Matrix3, Point3, Vector3};
use voxtrack_body::{Goal, Marker, Skeleton, goal_jacobian};
use voxtrack_core::CanonicalJoint;
use voxtrack_features::{Feature3d, Features3d};
pub use voxtrack_filter::ControlInput;
use voxtrack_filter::{
    AdaptiveTrust, AdaptiveTrustConfig, ConstantVelocity, EkfConfig, ExtendedKalmanFilter, FilterError,
    LinearMeasurement, MeasurementLinearization, MeasurementModel, UpdateReport,
};

/// The centroid of a hand's visible skin lies this far beyond the wrist along the forearm
/// (measured on three skeletons by voxtrack-features' accuracy example).
pub const HAND_SKIN_BEYOND_WRIST_M: f64 = 0.036;

/// White-noise acceleration density per DOF (rad² / s³, root position m² / s³) that a
/// constant-velocity model needs at a tracking step of 4 clip frames (0.133 s), estimated
/// from the motion capture by `examples/predict_q.rs`: the model posed on the truth joints by
/// IK every 4th frame of the first 10 s of the 15 Bandai Namco dataset-1 clips and the 20
/// dataset-2 `normal_001`/`normal_002` clips, `q = 1.5 E[(Δ²q)²] / h³` (all clips pooled;
/// walks and runs included, so legs and root get large figures). Used with
/// [`PredictionConfig::motion_accel_densities`]; measured worse than the uniform default (see
/// the module docs).
/// DOFs the canonical joints do not determine (wrists, ankles) measure 0 and get
/// [`MIN_MOTION_ACCEL_DENSITY`]; shoulder twists are only loosely determined by the joints (their
/// figure includes IK noise).
pub const MOTION_ACCEL_DENSITIES: [(&str, f64); 43] = [
    ("root_x", 0.1),
    ("root_y", 0.4),
    ("root_z", 0.6),
    ("root_yaw", 10.6),
    ("root_pitch", 18.2),
    ("root_roll", 6.1),
    ("lumbar_twist", 113.8),
    ("lumbar_flex", 21.4),
    ("lumbar_bend", 79.6),
    ("thoracic_twist", 38.7),
    ("thoracic_flex", 4.3),
    ("thoracic_bend", 11.2),
    ("neck_twist", 4.9),
    ("neck_flex", 6.8),
    ("neck_bend", 4.5),
    ("l_clavicle_elevate", 4.0),
    ("l_clavicle_protract", 4.8),
    ("l_shoulder_flex", 27.4),
    ("l_shoulder_abduct", 6.6),
    ("l_shoulder_twist", 138.1),
    ("l_elbow_flex", 57.6),
    ("l_wrist_flex", 0.0),
    ("l_wrist_deviate", 0.0),
    ("l_hip_flex", 22.7),
    ("l_hip_abduct", 6.8),
    ("l_hip_twist", 65.5),
    ("l_knee_flex", 115.5),
    ("l_ankle_flex", 0.0),
    ("l_ankle_invert", 0.0),
    ("r_clavicle_elevate", 3.3),
    ("r_clavicle_protract", 5.2),
    ("r_shoulder_flex", 25.0),
    ("r_shoulder_abduct", 4.6),
    ("r_shoulder_twist", 124.1),
    ("r_elbow_flex", 23.2),
    ("r_wrist_flex", 0.0),
    ("r_wrist_deviate", 0.0),
    ("r_hip_flex", 22.1),
    ("r_hip_abduct", 6.0),
    ("r_hip_twist", 42.1),
    ("r_knee_flex", 97.0),
    ("r_ankle_flex", 0.0),
    ("r_ankle_invert", 0.0),
];

/// Floor of the per-DOF densities of [`MOTION_ACCEL_DENSITIES`] (rad² / s³).
pub const MIN_MOTION_ACCEL_DENSITY: f64 = 2.0;
/// Floor of the per-DOF root-position densities (m² / s³).
pub const MIN_MOTION_ROOT_ACCEL_DENSITY: f64 = 0.1;

/// Options of the motion prediction, with documented defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PredictionConfig {
    /// White-noise acceleration density of every joint angle (rad² / s³): over one step the
    /// angular velocity changes by about `sqrt(q dt)`.
    pub angle_accel_density: f64,
    /// Same for the root position (m² / s³).
    pub root_accel_density: f64,
    /// Use the per-DOF densities measured from motion capture ([`MOTION_ACCEL_DENSITIES`],
    /// times [`PredictionConfig::motion_accel_scale`]) instead of the two uniform ones.
    pub motion_accel_densities: bool,
    /// Factor on [`MOTION_ACCEL_DENSITIES`].
    pub motion_accel_scale: f64,
    /// Standard deviation of a fitted joint angle (rad).
    pub fit_sigma_rad: f64,
    /// Standard deviation of the fitted root position (m).
    pub fit_root_sigma_m: f64,
    /// Added to each axis of a feature's triangulation covariance (standard deviation, m):
    /// the skin centroid is not exactly the model's skin point.
    pub feature_floor_sigma_m: f64,
    /// Standard deviation of the initial angular velocity after an initialization (rad/s).
    pub initial_rate_sigma_rad_s: f64,
    /// Update the filter with the hands and head found by skin colour (frames only).
    pub features: bool,
    /// Pass the hands the filter accepted as goals to the fit.
    pub feature_goals: bool,
    /// Pass the head, when the filter accepted it, as a goal to the fit too.
    pub head_goal: bool,
    /// Weight of a feature goal in the fit, relative to one voxel residual.
    pub feature_goal_weight: f64,
    /// A feature is a fit goal only when its squared Mahalanobis distance to the filter's
    /// prediction is at most this (the filter predicts it well).
    pub feature_goal_max_nis: f64,
    /// Report the filter's estimate after the fit update as the tracked pose instead of the
    /// fitted pose.
    pub output_filtered: bool,
    /// What the control input means.
    pub control: ControlInput,
    /// Gate probability of the feature update (`None`: no gating).
    pub feature_gate_probability: Option<f64>,
    /// Adapt each source's `R` to its recent consistency.
    pub adaptive: bool,
    /// The rates decay at this rate between frames (1/s; 0: constant velocity), see
    /// [`ConstantVelocity::with_velocity_damping`].
    pub velocity_damping_per_s: f64,
    /// After an initialization, race a fresh initialization against the tracked pose in this
    /// many of the next tracked frames (besides the periodic race); 0: only the periodic race.
    pub race_after_init_frames: usize,
}

impl Default for PredictionConfig {
    fn default() -> Self {
        Self {
            angle_accel_density: 20.0,
            root_accel_density: 2.0,
            motion_accel_densities: false,
            motion_accel_scale: 1.0,
            // 0.15 rad measured better than 0.05 rad: quick set 68.2 vs 69.4 mm, Bandai subset
            // (24 clips, 3 s) 81.0 vs 85.9 mm and lost 11.78 vs 13.09 %.
            fit_sigma_rad: 0.15,
            fit_root_sigma_m: 0.01,
            feature_floor_sigma_m: 0.02,
            initial_rate_sigma_rad_s: 1.0,
            features: true,
            // Measured on demo --quick + 3 clips (3 s each, `examples/predict_tune.rs`):
            // 69.4 mm with, 81.1 mm without (no prediction: 86.6 mm).
            feature_goals: true,
            head_goal: false,
            feature_goal_weight: 150.0,
            feature_goal_max_nis: 7.8,
            output_filtered: false,
            control: ControlInput::PositionOffset,
            feature_gate_probability: Some(voxtrack_filter::DEFAULT_GATE_PROBABILITY),
            adaptive: true,
            velocity_damping_per_s: 0.0,
            // Helped before f760363 (periodic race on, old rig: 14 in-box clips lost 18 -> 10 of
            // 413); since then neutral or worse at twice the CPU (module docs): off.
            race_after_init_frames: 0,
        }
    }
}

/// The three skin points on the model, in [`voxtrack_features::FeatureKind`] order (head,
/// left hand, right hand): the head capsule's centre ([`voxtrack_body::head_centre_marker`]) and
/// the wrist markers moved along the forearm.
pub fn skin_markers(skeleton: &Skeleton) -> [Marker; 3] {
    let markers = skeleton.markers();
    let hand = |j: CanonicalJoint| {
        let m = markers[j.index()];
        // The forearm runs along −z of the wrist frame in the human model.
        Marker { dof: m.dof, local: m.local + Vector3::new(0.0, 0.0, -HAND_SKIN_BEYOND_WRIST_M) }
    };
    let head = voxtrack_body::head_centre_marker(skeleton).unwrap_or(markers[CanonicalJoint::Head.index()]);
    [head, hand(CanonicalJoint::LWrist), hand(CanonicalJoint::RWrist)]
}

/// `h(x)`: the head and hand skin points by forward kinematics, blocks `[3, 3, 3]`, over the
/// state `[q, q̇]`; `R` is block-diagonal from the given covariances.
#[derive(Debug, Clone)]
pub struct HandsHeadMeasurement<'a> {
    skeleton: &'a Skeleton,
    markers: [Marker; 3],
    covariances: [Matrix3<f64>; 3],
    block_dims: [usize; 3],
}

impl<'a> HandsHeadMeasurement<'a> {
    /// The measurement of `markers` (head, left hand, right hand) on `skeleton`, with one
    /// position covariance (m²) per block.
    pub fn new(skeleton: &'a Skeleton, markers: [Marker; 3], covariances: [Matrix3<f64>; 3]) -> Self {
        Self { skeleton, markers, covariances, block_dims: [3; 3] }
    }

    fn positions(&self, q: &[f64]) -> (Vec<nalgebra::Isometry3<f64>>, DVector<f64>) {
        let frames = self.skeleton.forward(q);
        let z = DVector::from_iterator(
            9,
            self.markers.iter().flat_map(|m| {
                let p = self.skeleton.marker_position(&frames, m);
                [p.x, p.y, p.z]
            }),
        );
        (frames, z)
    }

    fn pose<'x>(&self, x: &'x DVector<f64>) -> &'x [f64] {
        let n = self.skeleton.dof_count().min(x.len());
        &x.as_slice()[..n]
    }
}

impl MeasurementModel for HandsHeadMeasurement<'_> {
    fn state_dim(&self) -> usize {
        2 * self.skeleton.dof_count()
    }
    fn block_dims(&self) -> &[usize] {
        &self.block_dims
    }
    fn measure(&self, x: &DVector<f64>) -> DVector<f64> {
        self.positions(self.pose(x)).1
    }
    fn jacobian(&self, x: &DVector<f64>) -> DMatrix<f64> {
        self.linearize(x).jacobian
    }
    fn linearize(&self, x: &DVector<f64>) -> MeasurementLinearization {
        let n = self.skeleton.dof_count();
        let (frames, predicted) = self.positions(self.pose(x));
        let goals: Vec<Goal> = self
            .markers
            .iter()
            .map(|&marker| Goal { marker, target: Point3::origin(), weight: 1.0 })
            .collect();
        let mut jacobian = DMatrix::zeros(9, 2 * n);
        jacobian.columns_mut(0, n).copy_from(&goal_jacobian(self.skeleton, &frames, &goals));
        MeasurementLinearization { predicted, jacobian }
    }
    fn noise(&self, _x: &DVector<f64>) -> DMatrix<f64> {
        let mut r = DMatrix::zeros(9, 9);
        for (b, c) in self.covariances.iter().enumerate() {
            r.fixed_view_mut::<3, 3>(3 * b, 3 * b).copy_from(c);
        }
        r
    }
}

/// What the features update did, per feature (head, left hand, right hand).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FeatureVerdict {
    /// Measured this frame.
    pub present: bool,
    /// Accepted by the gate.
    pub accepted: bool,
    /// Squared Mahalanobis distance to the prediction.
    pub nis: Option<f64>,
}

/// The filter and its per-source trust.
#[derive(Debug, Clone)]
pub(crate) struct Predictor {
    config: PredictionConfig,
    dofs: usize,
    process: ConstantVelocity,
    fit_measurement: LinearMeasurement,
    fit_variances: Vec<f64>,
    ekf: Option<ExtendedKalmanFilter>,
    fit_trust: AdaptiveTrust,
    feature_trust: AdaptiveTrust,
    last_time_s: Option<f64>,
}

fn ekf_config(gate: Option<f64>) -> EkfConfig {
    EkfConfig { gate_probability: gate, ..EkfConfig::default() }
}

impl Predictor {
    /// A predictor for `skeleton`'s DOFs (prismatic root DOFs get the root densities).
    pub(crate) fn new(skeleton: &Skeleton, config: PredictionConfig) -> Result<Self, FilterError> {
        let n = skeleton.dof_count();
        let prismatic: Vec<bool> =
            skeleton.dofs().iter().map(|d| d.kind == voxtrack_body::DofKind::Prismatic).collect();
        let densities = skeleton
            .dofs()
            .iter()
            .zip(&prismatic)
            .map(|(dof, &p)| {
                let uniform = if p { config.root_accel_density } else { config.angle_accel_density };
                if !config.motion_accel_densities {
                    return uniform;
                }
                let floor = if p { MIN_MOTION_ROOT_ACCEL_DENSITY } else { MIN_MOTION_ACCEL_DENSITY };
                MOTION_ACCEL_DENSITIES
                    .iter()
                    .find(|(name, _)| *name == dof.name)
                    .map_or(uniform, |&(_, q)| (q * config.motion_accel_scale).max(floor))
            })
            .collect();
        let process = ConstantVelocity::with_noise_densities(densities)?
            .with_control(config.control)
            .with_velocity_damping(config.velocity_damping_per_s)?;
        let fit_variances: Vec<f64> = prismatic
            .iter()
            .map(|&p| if p { config.fit_root_sigma_m.powi(2) } else { config.fit_sigma_rad.powi(2) })
            .collect();
        let indices: Vec<usize> = (0..n).collect();
        let angle_rows: Vec<usize> = skeleton.dof_index("root_yaw").into_iter().collect();
        let fit_measurement = LinearMeasurement::selecting(2 * n, &indices, &fit_variances, vec![1; n])?
            .with_angle_rows(angle_rows)?;
        let trust = AdaptiveTrustConfig::default();
        Ok(Self {
            config,
            dofs: n,
            process,
            fit_measurement,
            fit_variances,
            ekf: None,
            fit_trust: AdaptiveTrust::new(n, trust.clone())?,
            feature_trust: AdaptiveTrust::new(3, trust)?,
            last_time_s: None,
        })
    }

    /// Starts over at pose `q` (zero velocity) at time `time_s`.
    pub(crate) fn reset(&mut self, q: &[f64], time_s: f64) -> Result<(), FilterError> {
        let n = self.dofs;
        let mut x = DVector::zeros(2 * n);
        x.rows_mut(0, n).copy_from_slice(&q[..n.min(q.len())]);
        let mut p = DMatrix::zeros(2 * n, 2 * n);
        for j in 0..n {
            p[(j, j)] = self.fit_variances[j];
            p[(n + j, n + j)] = self.config.initial_rate_sigma_rad_s.powi(2);
        }
        match self.ekf.as_mut() {
            Some(ekf) => ekf.reset(x, p)?,
            None => self.ekf = Some(ExtendedKalmanFilter::new(x, p, ekf_config(None))?),
        }
        self.last_time_s = Some(time_s);
        Ok(())
    }

    /// Forgets the state (the next step must [`reset`](Self::reset)).
    pub(crate) fn clear(&mut self) {
        self.ekf = None;
        self.last_time_s = None;
        self.fit_trust.reset();
        self.feature_trust.reset();
    }

    /// Whether the filter holds a state.
    pub(crate) fn is_running(&self) -> bool {
        self.ekf.is_some()
    }

    /// Predicts to `time_s` with control `u`; returns the predicted pose (not clamped).
    pub(crate) fn predict(
        &mut self,
        time_s: f64,
        u: Option<&[f64]>,
    ) -> Result<Option<Vec<f64>>, FilterError> {
        let Some(ekf) = self.ekf.as_mut() else { return Ok(None) };
        let dt = self.last_time_s.map_or(0.0, |t| (time_s - t).max(0.0));
        self.last_time_s = Some(time_s);
        let u = u.filter(|u| u.len() == self.dofs).map(DVector::from_column_slice);
        if dt > 0.0 || u.is_some() {
            ekf.predict(&self.process, u.as_ref(), dt)?;
        }
        Ok(Some(ekf.state().as_slice()[..self.dofs].to_vec()))
    }

    /// The pose part of the estimate.
    pub(crate) fn pose(&self) -> Option<Vec<f64>> {
        self.ekf.as_ref().map(|e| e.state().as_slice()[..self.dofs].to_vec())
    }

    /// The rates part of the estimate.
    pub(crate) fn rates(&self) -> Option<Vec<f64>> {
        self.ekf.as_ref().map(|e| e.state().as_slice()[self.dofs..].to_vec())
    }

    /// Overwrites the pose part of the estimate (after clamping to limits), keeping the rest.
    pub(crate) fn set_pose(&mut self, q: &[f64]) -> Result<(), FilterError> {
        let Some(ekf) = self.ekf.as_mut() else { return Ok(()) };
        let mut x = ekf.state().clone();
        x.rows_mut(0, self.dofs).copy_from_slice(&q[..self.dofs.min(q.len())]);
        let p = ekf.covariance().clone();
        ekf.reset(x, p)
    }

    /// Updates with the features (head, hands); returns one verdict per feature.
    pub(crate) fn update_features(
        &mut self,
        skeleton: &Skeleton,
        markers: [Marker; 3],
        features: &Features3d,
    ) -> Result<[FeatureVerdict; 3], FilterError> {
        let mut verdicts = [FeatureVerdict::default(); 3];
        let Some(ekf) = self.ekf.as_mut() else { return Ok(verdicts) };
        let found: [Option<Feature3d>; 3] = features.as_array();
        let floor = Matrix3::identity() * self.config.feature_floor_sigma_m.powi(2);
        let covariances = found.map(|f| f.map_or(floor, |f| f.covariance + floor));
        let mut z = DVector::from_element(9, f64::NAN);
        let mut present = [false; 3];
        for (b, f) in found.iter().enumerate() {
            if let Some(f) = f
                && f.position.coords.iter().all(|v| v.is_finite())
                && f.covariance.iter().all(|v| v.is_finite())
            {
                z.fixed_rows_mut::<3>(3 * b).copy_from(&f.position.coords);
                present[b] = true;
            }
        }
        if !present.iter().any(|&p| p) {
            return Ok(verdicts);
        }
        let model = HandsHeadMeasurement::new(skeleton, markers, covariances);
        ekf.set_config(ekf_config(self.config.feature_gate_probability))?;
        let scales: Vec<f64> =
            if self.config.adaptive { self.feature_trust.scales().to_vec() } else { vec![1.0; 3] };
        let report = ekf.update_scaled(&model, &z, &present, &scales)?;
        ekf.set_config(ekf_config(None))?;
        if self.config.adaptive {
            self.feature_trust.observe(&report)?;
        }
        fill_verdicts(&report, &present, &mut verdicts);
        Ok(verdicts)
    }

    /// Updates with the fitted pose.
    pub(crate) fn update_fit(&mut self, q: &[f64]) -> Result<(), FilterError> {
        let Some(ekf) = self.ekf.as_mut() else { return Ok(()) };
        let z = DVector::from_column_slice(&q[..self.dofs.min(q.len())]);
        if z.len() != self.dofs {
            return Ok(());
        }
        let scales: Vec<f64> =
            if self.config.adaptive { self.fit_trust.scales().to_vec() } else { vec![1.0; self.dofs] };
        let report = ekf.update_scaled(&self.fit_measurement, &z, &vec![true; self.dofs], &scales)?;
        if self.config.adaptive {
            self.fit_trust.observe(&report)?;
        }
        Ok(())
    }

    /// Current `R` scales of the feature sources (head, left hand, right hand).
    pub(crate) fn feature_scales(&self) -> [f64; 3] {
        let s = self.feature_trust.scales();
        [0, 1, 2].map(|i| s.get(i).copied().unwrap_or(1.0))
    }

    /// Propagates the process model once (for tests of the control input).
    #[cfg(test)]
    pub(crate) fn process(&self) -> &ConstantVelocity {
        &self.process
    }
}

fn fill_verdicts(report: &UpdateReport, present: &[bool; 3], out: &mut [FeatureVerdict; 3]) {
    for (b, block) in report.blocks.iter().enumerate().take(3) {
        out[b] = FeatureVerdict {
            present: present[b],
            accepted: present[b] && block.status == voxtrack_filter::BlockStatus::Accepted,
            nis: block.mahalanobis_sq,
        };
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use voxtrack_body::{BodyDimensions, human_skeleton, standing_pose};
    use voxtrack_filter::numerical_measurement_jacobian;

    #[test]
    fn hands_head_jacobian_matches_finite_differences() {
        let dims = BodyDimensions::from_height(1.7);
        let skeleton = human_skeleton(&dims).unwrap();
        let n = skeleton.dof_count();
        let mut q = standing_pose(&skeleton, &dims, 0.2, -0.1, 0.7);
        for (j, v) in q.iter_mut().enumerate().skip(6) {
            *v += 0.1 * ((j as f64) * 1.7).sin();
        }
        skeleton.clamp(&mut q);
        let model = HandsHeadMeasurement::new(&skeleton, skin_markers(&skeleton), [Matrix3::identity(); 3]);
        let mut x = DVector::zeros(2 * n);
        x.rows_mut(0, n).copy_from_slice(&q);
        let analytic = model.jacobian(&x);
        let numeric = numerical_measurement_jacobian(&model, &x);
        let diff = (&analytic - &numeric).abs().max();
        assert!(diff < 1e-6, "max difference {diff}");
        assert!(analytic.columns(n, n).abs().max() == 0.0);
    }

    #[test]
    fn motion_densities_name_every_dof_of_the_model() {
        let dims = BodyDimensions::from_height(1.7);
        let skeleton = human_skeleton(&dims).unwrap();
        for dof in skeleton.dofs() {
            let entry = MOTION_ACCEL_DENSITIES.iter().find(|(name, _)| *name == dof.name);
            assert!(entry.is_some_and(|(_, q)| q.is_finite() && *q >= 0.0), "{}", dof.name);
        }
        let config = PredictionConfig { motion_accel_densities: true, ..PredictionConfig::default() };
        let predictor = Predictor::new(&skeleton, config).unwrap();
        let densities = predictor.process().accel_noise_densities();
        let elbow = skeleton.dof_index("l_elbow_flex").unwrap();
        let wrist = skeleton.dof_index("l_wrist_flex").unwrap();
        assert!(densities[elbow] > MIN_MOTION_ACCEL_DENSITY);
        assert_eq!(densities[wrist], MIN_MOTION_ACCEL_DENSITY);
    }

    #[test]
    fn predictor_follows_a_constant_rate_and_applies_control() {
        let dims = BodyDimensions::from_height(1.7);
        let skeleton = human_skeleton(&dims).unwrap();
        let n = skeleton.dof_count();
        let q0 = standing_pose(&skeleton, &dims, 0.0, 0.0, 0.0);
        let mut predictor = Predictor::new(&skeleton, PredictionConfig::default()).unwrap();
        predictor.reset(&q0, 0.0).unwrap();
        let elbow = skeleton.dof_index("l_elbow").unwrap_or(n - 1);
        let dt = 1.0 / 30.0;
        let mut q = q0.clone();
        for k in 1..=60 {
            q[elbow] = q0[elbow] + 0.5 * k as f64 * dt;
            predictor.predict(k as f64 * dt, None).unwrap();
            predictor.update_fit(&q).unwrap();
        }
        let rate = predictor.rates().unwrap()[elbow];
        assert!((rate - 0.5).abs() < 0.05, "rate {rate}");
        let next = predictor.predict(61.0 * dt, None).unwrap().unwrap();
        assert!((next[elbow] - (q0[elbow] + 0.5 * 61.0 * dt)).abs() < 0.01);
        // A position-offset control moves the prediction by exactly u.
        let mut u = vec![0.0; n];
        u[elbow] = 0.1;
        let before = predictor.pose().unwrap()[elbow];
        let after = predictor.predict(62.0 * dt, Some(&u)).unwrap().unwrap()[elbow];
        let rate = predictor.rates().unwrap()[elbow];
        assert!((after - before - rate * dt - 0.1).abs() < 1e-9);
        assert_eq!(predictor.process().control(), ControlInput::PositionOffset);
    }

    #[test]
    fn features_pull_the_state_and_outliers_are_gated() {
        let dims = BodyDimensions::from_height(1.7);
        let skeleton = human_skeleton(&dims).unwrap();
        let q0 = standing_pose(&skeleton, &dims, 0.0, 0.0, 0.0);
        let markers = skin_markers(&skeleton);
        let frames = skeleton.forward(&q0);
        let truth = markers.map(|m| skeleton.marker_position(&frames, &m));
        let feature = |p: Point3<f64>| Feature3d {
            position: p,
            covariance: Matrix3::identity() * 1e-4,
            views: 3,
            view_bits: 7,
            rms_px: 1.0,
        };
        let mut predictor = Predictor::new(&skeleton, PredictionConfig::default()).unwrap();
        predictor.reset(&q0, 0.0).unwrap();
        predictor.predict(1.0 / 30.0, None).unwrap();
        // Left hand 5 cm off (plausible), right hand 1 m off (outlier).
        let features = Features3d {
            head: Some(feature(truth[0])),
            left_hand: Some(feature(truth[1] + Vector3::new(0.05, 0.0, 0.0))),
            right_hand: Some(feature(truth[2] + Vector3::new(1.0, 0.0, 0.0))),
        };
        let verdicts = predictor.update_features(&skeleton, markers, &features).unwrap();
        assert!(verdicts[0].accepted && verdicts[1].accepted);
        assert!(verdicts[2].present && !verdicts[2].accepted);
        let q = predictor.pose().unwrap();
        let moved = skeleton.forward(&q);
        let left = skeleton.marker_position(&moved, &markers[1]);
        assert!((left - truth[1]).x > 0.01, "the left hand moved towards its measurement");
        let right = skeleton.marker_position(&moved, &markers[2]);
        // Only through the ancestors it shares with the left hand (root, spine), not 1 m away.
        assert!((right - truth[2]).norm() < 0.03, "the gated right hand did not follow its outlier");
    }
}
