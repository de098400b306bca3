//! The EKF on the real 43-DOF body model (`voxtrack-body`), as the tracker will use it.
//!
//! State `x = [q (43), q̇ (43)]`: constant velocity per DOF. Two measurement sources per frame:
//! - **fit**: the fitted pose observes `q` directly ([`LinearMeasurement::selecting`]), one
//!   block per DOF (so a single bad DOF is gated alone); simulated as truth + noise
//!   (σ = 0.05 rad per angle, 1 cm root position);
//! - **features**: 3-D left wrist, right wrist and head (blocks of 3), `h` = forward kinematics,
//!   `H` = the body crate's analytic `goal_jacobian` (zero for the velocity half); σ = 1 cm,
//!   each block missing in 10 % of frames.
//!
//! The true motion moves every revolute DOF sinusoidally within its limits and walks the root.
//! Printed: joint-angle RMS error of the raw fit vs the filter, wrist/head error of the raw
//! features vs the filter, the next frame's starting pose (EKF prediction `x⁻` vs the last
//! fitted pose, as without prediction), and the CPU time per frame (predict + both updates).
//!
//! Run: `cargo run --release -p voxtrack-filter --features body-example --example body`

use nalgebra::{DMatrix, DVector, Isometry3, Point3};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use std::time::Instant;
use voxtrack_body::{
    BodyDimensions, DofKind, Goal, Marker, Skeleton, goal_jacobian, human_skeleton, standing_pose,
};
use voxtrack_core::CanonicalJoint;
use voxtrack_filter::{
    ConstantVelocity, EkfConfig, ExtendedKalmanFilter, FilterError, LinearMeasurement,
    MeasurementLinearization, MeasurementModel,
};

const RATE_HZ: f64 = 60.0;
const DURATION_SECS: f64 = 20.0;
const FEATURE_NOISE_M: f64 = 0.01;
const FEATURE_MISSING_FRACTION: f64 = 0.10;
const FIT_NOISE_RAD: f64 = 0.05;
const FIT_ROOT_NOISE_M: f64 = 0.01;
/// Acceleration noise densities (units² / s³) of the constant-velocity model: angles and root
/// position. About (typical angular acceleration ≈ 3 rad/s²)² × 0.5 s, and (1 m/s²)² × 0.5 s.
const ANGLE_ACCEL_NOISE_DENSITY: f64 = 5.0;
const ROOT_ACCEL_NOISE_DENSITY: f64 = 0.5;
/// Largest amplitude of the simulated motion of one DOF (rad).
const MAX_AMPLITUDE_RAD: f64 = 0.5;

/// Hands (wrists) and head from forward kinematics: the adapter the tracker needs.
struct HandsHead {
    skeleton: Skeleton,
    markers: [Marker; 3],
    noise_var_m2: f64,
    block_dims: [usize; 3],
}

impl HandsHead {
    fn goals(&self) -> Vec<Goal> {
        self.markers.iter().map(|&marker| Goal { marker, target: Point3::origin(), weight: 1.0 }).collect()
    }
    fn frames(&self, x: &DVector<f64>) -> Vec<Isometry3<f64>> {
        self.skeleton.forward(&x.as_slice()[..self.skeleton.dof_count()])
    }
}

impl MeasurementModel for HandsHead {
    fn state_dim(&self) -> usize {
        2 * self.skeleton.dof_count()
    }
    fn block_dims(&self) -> &[usize] {
        &self.block_dims
    }
    fn measure(&self, x: &DVector<f64>) -> DVector<f64> {
        let frames = self.frames(x);
        DVector::from_iterator(
            9,
            self.markers.iter().flat_map(|m| {
                let p = self.skeleton.marker_position(&frames, m);
                [p.x, p.y, p.z]
            }),
        )
    }
    fn jacobian(&self, x: &DVector<f64>) -> DMatrix<f64> {
        self.linearize(x).jacobian
    }
    fn linearize(&self, x: &DVector<f64>) -> MeasurementLinearization {
        let n = self.skeleton.dof_count();
        let frames = self.frames(x);
        let predicted = DVector::from_iterator(
            9,
            self.markers.iter().flat_map(|m| {
                let p = self.skeleton.marker_position(&frames, m);
                [p.x, p.y, p.z]
            }),
        );
        let mut jacobian = DMatrix::zeros(9, 2 * n);
        jacobian.columns_mut(0, n).copy_from(&goal_jacobian(&self.skeleton, &frames, &self.goals()));
        MeasurementLinearization { predicted, jacobian }
    }
    fn noise(&self, _x: &DVector<f64>) -> DMatrix<f64> {
        DMatrix::identity(9, 9) * self.noise_var_m2
    }
}

fn normal(rng: &mut StdRng) -> f64 {
    let u1: f64 = rng.random::<f64>().max(f64::MIN_POSITIVE);
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// Per-DOF sinusoid: centre, amplitude, angular frequency, phase.
struct Motion {
    base: Vec<f64>,
    amplitude: Vec<f64>,
    omega: Vec<f64>,
    phase: Vec<f64>,
}

impl Motion {
    fn new(skeleton: &Skeleton, base: Vec<f64>, rng: &mut StdRng) -> Self {
        let n = skeleton.dof_count();
        let (mut amplitude, mut omega, mut phase) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let mut centre = base;
        for (j, dof) in skeleton.dofs().iter().enumerate() {
            omega[j] = 0.5 + 2.0 * rng.random::<f64>();
            phase[j] = std::f64::consts::TAU * rng.random::<f64>();
            match dof.kind {
                DofKind::Prismatic if j < 2 => amplitude[j] = 0.5, // walk about on the floor
                DofKind::Prismatic => {}
                DofKind::Revolute if j < 6 => amplitude[j] = if j == 3 { 0.8 } else { 0.0 },
                DofKind::Revolute => {
                    let span = dof.max - dof.min;
                    amplitude[j] = (0.3 * span).min(MAX_AMPLITUDE_RAD);
                    centre[j] = centre[j].clamp(dof.min + amplitude[j], dof.max - amplitude[j]);
                }
            }
        }
        Self { base: centre, amplitude, omega, phase }
    }
    fn at(&self, t: f64) -> Vec<f64> {
        (0..self.base.len())
            .map(|j| self.base[j] + self.amplitude[j] * (self.omega[j] * t + self.phase[j]).sin())
            .collect()
    }
}

fn thread_cpu_ns() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    text.split_whitespace().next()?.parse().ok()
}

struct Rms(f64, usize);
impl Rms {
    fn add(&mut self, e: f64) {
        self.0 += e * e;
        self.1 += 1;
    }
    fn get(&self) -> f64 {
        (self.0 / self.1.max(1) as f64).sqrt()
    }
}

fn main() -> Result<(), FilterError> {
    let dims = BodyDimensions::from_height(1.75);
    let Ok(skeleton) = human_skeleton(&dims) else {
        eprintln!("could not build the body model");
        std::process::exit(1);
    };
    let n = skeleton.dof_count();
    let mut rng = StdRng::seed_from_u64(3);
    let motion = Motion::new(&skeleton, standing_pose(&skeleton, &dims, 0.0, 0.0, 0.0), &mut rng);

    let markers = [CanonicalJoint::LWrist, CanonicalJoint::RWrist, CanonicalJoint::Head]
        .map(|j| skeleton.markers()[j.index()]);
    let prismatic: Vec<bool> = skeleton.dofs().iter().map(|d| d.kind == DofKind::Prismatic).collect();
    let features = HandsHead {
        skeleton: skeleton.clone(),
        markers,
        noise_var_m2: FEATURE_NOISE_M.powi(2),
        block_dims: [3; 3],
    };
    let fit_var: Vec<f64> =
        prismatic.iter().map(|&p| if p { FIT_ROOT_NOISE_M.powi(2) } else { FIT_NOISE_RAD.powi(2) }).collect();
    let indices: Vec<usize> = (0..n).collect();
    // The fitted yaw may jump by 2π on re-initialization: wrap its innovation.
    let yaw_rows: Vec<usize> = skeleton.dof_index("root_yaw").into_iter().collect();
    let fit =
        LinearMeasurement::selecting(2 * n, &indices, &fit_var, vec![1; n])?.with_angle_rows(yaw_rows)?;
    let q_noise: Vec<f64> = prismatic
        .iter()
        .map(|&p| if p { ROOT_ACCEL_NOISE_DENSITY } else { ANGLE_ACCEL_NOISE_DENSITY })
        .collect();
    let process = ConstantVelocity::with_noise_densities(q_noise)?;

    let dt = 1.0 / RATE_HZ;
    let mut x0 = DVector::zeros(2 * n);
    x0.rows_mut(0, n).copy_from_slice(&motion.at(0.0));
    let mut p0 = DMatrix::identity(2 * n, 2 * n);
    p0.view_mut((0, 0), (n, n)).fill_diagonal(0.01);
    let mut ekf = ExtendedKalmanFilter::new(x0, p0, EkfConfig::default())?;

    let (mut fit_raw, mut fit_filt, mut pred_q) = (Rms(0.0, 0), Rms(0.0, 0), Rms(0.0, 0));
    // Without prediction the next fit starts from the last fitted pose.
    let mut hold_q = Rms(0.0, 0);
    let mut last_fit: Option<DVector<f64>> = None;
    let (mut feat_raw, mut feat_filt, mut feat_pred) = (Rms(0.0, 0), Rms(0.0, 0), Rms(0.0, 0));
    let (mut rejected_fit, mut rejected_features) = (0usize, 0usize);
    let mut cpu_ns = 0u64;
    let wall = Instant::now();
    let frames = (DURATION_SECS * RATE_HZ) as usize;
    for k in 1..=frames {
        let t = k as f64 * dt;
        let q_true = DVector::from_vec(motion.at(t));
        let mut x_true = DVector::zeros(2 * n);
        x_true.rows_mut(0, n).copy_from(&q_true);
        let z_feat_true = features.measure(&x_true);
        let z_feat = DVector::from_fn(9, |i, _| z_feat_true[i] + FEATURE_NOISE_M * normal(&mut rng));
        let present: Vec<bool> = (0..3).map(|_| rng.random::<f64>() >= FEATURE_MISSING_FRACTION).collect();
        let z_fit = DVector::from_fn(n, |j, _| q_true[j] + fit_var[j].sqrt() * normal(&mut rng));

        let cpu0 = thread_cpu_ns();
        ekf.predict(&process, None, dt)?;
        let predicted_features = features.measure(ekf.state());
        let q_pred = ekf.state().rows(0, n).into_owned();
        let fit_report = ekf.update(&fit, &z_fit, &vec![true; n])?;
        let feat_report = ekf.update(&features, &z_feat, &present)?;
        if let (Some(a), Some(b)) = (cpu0, thread_cpu_ns()) {
            cpu_ns += b - a;
        }
        rejected_fit += fit_report.rejected_blocks().len();
        rejected_features += feat_report.rejected_blocks().len();

        if t < 1.0 {
            last_fit = Some(z_fit);
            continue;
        }
        let estimate = features.measure(ekf.state());
        for j in (0..n).filter(|&j| !prismatic[j]) {
            fit_raw.add(z_fit[j] - q_true[j]);
            fit_filt.add(ekf.state()[j] - q_true[j]);
            pred_q.add(q_pred[j] - q_true[j]);
            if let Some(last) = &last_fit {
                hold_q.add(last[j] - q_true[j]);
            }
        }
        for (b, &seen) in present.iter().enumerate() {
            let block = |v: &DVector<f64>| v.rows(3 * b, 3).into_owned();
            let truth = block(&z_feat_true);
            if seen {
                feat_raw.add((block(&z_feat) - &truth).norm());
            }
            feat_filt.add((block(&estimate) - &truth).norm());
            feat_pred.add((block(&predicted_features) - &truth).norm());
        }
        last_fit = Some(z_fit);
    }
    let wall_us = wall.elapsed().as_secs_f64() * 1e6 / frames as f64;
    println!(
        "43-DOF body, {frames} frames at {RATE_HZ} Hz; fit σ {FIT_NOISE_RAD} rad, features σ {:.0} mm, {:.0} % missing",
        FEATURE_NOISE_M * 1e3,
        FEATURE_MISSING_FRACTION * 1e2
    );
    println!(
        "joint-angle RMS error: raw fit {:.4} rad, filter {:.4} rad; next-frame start: EKF x⁻ {:.4} rad, last fit {:.4} rad",
        fit_raw.get(),
        fit_filt.get(),
        pred_q.get(),
        hold_q.get()
    );
    println!(
        "wrist/head RMS error: raw features {:.1} mm, filter {:.1} mm, prediction x⁻ {:.1} mm",
        feat_raw.get() * 1e3,
        feat_filt.get() * 1e3,
        feat_pred.get() * 1e3
    );
    println!("gate rejected {rejected_fit} of {} fit DOFs, {rejected_features} feature blocks", frames * n);
    println!(
        "per frame (predict + fit update + feature update): CPU {:.0} µs, wall {:.0} µs (whole loop incl. simulation)",
        cpu_ns as f64 / 1e3 / frames as f64,
        wall_us
    );
    Ok(())
}
