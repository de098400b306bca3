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
//! # Measured (2-core machine shared with other builds; with vs `--no-predict`)
//! Defaults as committed (goals on, fitted-angle σ 0.15 rad), by
//! `VT_ONLY=1 cargo run --release -p voxtrack --example predict_tune -- SECONDS CLIPS…`;
//! the `--no-predict` figures by `voxtrack … --compare` (prediction plays no part in them):
//! - demo (766 frames): 70.7 mm, lost 0 vs 74.2 mm, lost 17.
//! - CMU, 10 s: 92.8 mm, lost 27.34 % vs 109.0 mm, 27.82 % (the hops leave the 2.5 m box).
//! - Bandai Namco `normal_001`, 3 s: 81.0 mm, lost 11.78 % vs 102.4 mm, 18.05 %.
//! - 14 Bandai clips that stay in the box, 6 s, every 4th frame: 88.3 mm, lost 30 vs
//!   105.7 mm, lost 55 of 453.
//! - Features (skin centroid vs the truth's skin point): hands median 10–15 mm, head 46–92 mm
//!   from the truth's head joint (the face's skin is not at the head joint).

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

/// Options of the motion prediction, with documented defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PredictionConfig {
    /// White-noise acceleration density of every joint angle (rad² / s³): over one step the
    /// angular velocity changes by about `sqrt(q dt)`.
    pub angle_accel_density: f64,
    /// Same for the root position (m² / s³).
    pub root_accel_density: f64,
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
}

impl Default for PredictionConfig {
    fn default() -> Self {
        Self {
            angle_accel_density: 20.0,
            root_accel_density: 2.0,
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
        }
    }
}

/// The three skin points on the model, in [`voxtrack_features::FeatureKind`] order (head,
/// left hand, right hand): the head marker and the wrist markers moved along the forearm.
pub fn skin_markers(skeleton: &Skeleton) -> [Marker; 3] {
    let markers = skeleton.markers();
    let hand = |j: CanonicalJoint| {
        let m = markers[j.index()];
        // The forearm runs along −z of the wrist frame in the human model.
        Marker { dof: m.dof, local: m.local + Vector3::new(0.0, 0.0, -HAND_SKIN_BEYOND_WRIST_M) }
    };
    [markers[CanonicalJoint::Head.index()], hand(CanonicalJoint::LWrist), hand(CanonicalJoint::RWrist)]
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
        let densities = prismatic
            .iter()
            .map(|&p| if p { config.root_accel_density } else { config.angle_accel_density })
            .collect();
        let process = ConstantVelocity::with_noise_densities(densities)?.with_control(config.control);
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
