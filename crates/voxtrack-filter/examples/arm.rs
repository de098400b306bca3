//! Track a simulated 2-link planar arm from noisy end-point measurements.
//!
//! State `[θ1, θ2, ω1, ω2]`, constant-velocity prediction, `h` = end point of the arm
//! (upper arm 0.30 m, forearm 0.25 m). The true angles follow smooth sinusoids at 60 Hz for
//! 20 s; each frame the end point is measured with σ = 1 cm noise, 10 % of frames have no
//! measurement, 2 % carry a 20 cm outlier. Printed: RMS end-point error of the raw
//! measurements and of the filter (a posteriori), and of two one-frame-ahead predictions
//! (all outside the gap)
//! (hold the last measurement, vs the EKF's prediction `x⁻`), how many measurements the
//! gate rejected, and how the filter rides through a 0.5 s gap with no measurement.
//!
//! Run: `cargo run --release -p voxtrack-filter --example arm [q_rad2_per_s3]`

#[path = "../tests/common/arm.rs"]
mod arm;

use arm::ArmEndPoint;
use nalgebra::{DMatrix, DVector};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use voxtrack_filter::{
    BlockStatus, ConstantVelocity, EkfConfig, ExtendedKalmanFilter, FilterError, MeasurementModel,
};

const RATE_HZ: f64 = 60.0;
const DURATION_SECS: f64 = 20.0;
const NOISE_M: f64 = 0.01;
const MISSING_FRACTION: f64 = 0.10;
const OUTLIER_FRACTION: f64 = 0.02;
const OUTLIER_M: f64 = 0.20;
/// A gap with no measurement at all (like hands hidden for 0.5 s), start and length in s.
const GAP_START_SECS: f64 = 10.0;
const GAP_SECS: f64 = 0.5;
/// After the gap, "recovered" = filtered end-point error below this many times the run's
/// median filtered error, for 3 frames in a row.
const RECOVERED_FACTOR: f64 = 2.0;
/// Angular acceleration noise density of the constant-velocity model (rad² / s³): about the
/// mean squared angular acceleration of the simulated motion (≈ 2 rad²/s⁴) times its
/// correlation time (≈ 1 s). Pass another value as the first argument to compare.
const ACCEL_NOISE_DENSITY: f64 = 2.0;

fn normal(rng: &mut StdRng) -> f64 {
    let u1: f64 = rng.random::<f64>().max(f64::MIN_POSITIVE);
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

fn true_angles(t: f64) -> [f64; 2] {
    [0.6 + 0.8 * (1.1 * t).sin() + 0.2 * (3.1 * t).sin(), 1.0 + 0.6 * (1.7 * t).cos()]
}

fn dist(a: [f64; 2], b: &DVector<f64>) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

struct Rms {
    sum_sq: f64,
    count: usize,
}

impl Rms {
    fn new() -> Self {
        Self { sum_sq: 0.0, count: 0 }
    }
    fn add(&mut self, e: f64) {
        self.sum_sq += e * e;
        self.count += 1;
    }
    fn mm(&self) -> f64 {
        1e3 * (self.sum_sq / self.count.max(1) as f64).sqrt()
    }
}

fn main() -> Result<(), FilterError> {
    let mut rng = StdRng::seed_from_u64(1);
    let arm = ArmEndPoint::new(0.30, 0.25, NOISE_M * NOISE_M);
    // Optional first argument: the acceleration noise density (rad² / s³).
    let q = std::env::args().nth(1).and_then(|a| a.parse::<f64>().ok()).unwrap_or(ACCEL_NOISE_DENSITY);
    let process = ConstantVelocity::new(2, q)?;
    let dt = 1.0 / RATE_HZ;
    let [a0, b0] = true_angles(0.0);
    // Start near the truth (as after an initialization), velocities unknown.
    let x0 = DVector::from_column_slice(&[a0 + 0.05, b0 - 0.05, 0.0, 0.0]);
    let p0 = DMatrix::from_diagonal(&DVector::from_column_slice(&[0.01, 0.01, 1.0, 1.0]));
    let mut ekf = ExtendedKalmanFilter::new(x0, p0, EkfConfig::default())?;

    let mut raw_inliers = Rms::new();
    let (mut raw, mut filtered, mut hold_pred, mut ekf_pred, mut angle) =
        (Rms::new(), Rms::new(), Rms::new(), Rms::new(), Rms::new());
    let (mut measured, mut outliers, mut rejected, mut rejected_outliers) = (0, 0, 0, 0);
    let mut last_z: Option<DVector<f64>> = None;
    let mut errors: Vec<(f64, f64)> = Vec::new();
    let frames = (DURATION_SECS * RATE_HZ) as usize;
    for k in 1..=frames {
        let t = k as f64 * dt;
        let [t1, t2] = true_angles(t);
        let truth = arm.end_point(t1, t2);

        let in_gap = (GAP_START_SECS..GAP_START_SECS + GAP_SECS).contains(&t);
        ekf.predict(&process, None, dt)?;
        let predicted = arm.measure(ekf.state());
        if !in_gap {
            ekf_pred.add(dist(truth, &predicted));
            if let Some(z) = &last_z {
                hold_pred.add(dist(truth, z));
            }
        }

        let present = rng.random::<f64>() >= MISSING_FRACTION && !in_gap;
        let is_outlier = present && rng.random::<f64>() < OUTLIER_FRACTION;
        let mut z = DVector::from_column_slice(&[
            truth[0] + NOISE_M * normal(&mut rng),
            truth[1] + NOISE_M * normal(&mut rng),
        ]);
        if is_outlier {
            let dir = rng.random::<f64>() * std::f64::consts::TAU;
            z[0] += OUTLIER_M * dir.cos();
            z[1] += OUTLIER_M * dir.sin();
            outliers += 1;
        }
        let report = ekf.update(&arm, &z, &[present])?;
        if present {
            measured += 1;
            raw.add(dist(truth, &z));
            if !is_outlier {
                raw_inliers.add(dist(truth, &z));
            }
            last_z = Some(z);
            if report.blocks[0].status == BlockStatus::Rejected {
                rejected += 1;
                rejected_outliers += usize::from(is_outlier);
            }
        }
        let err_m = dist(truth, &arm.measure(ekf.state()));
        if !in_gap {
            filtered.add(err_m);
        }
        errors.push((t, err_m));
        if t > 1.0 && !in_gap {
            angle.add(((ekf.state()[0] - t1).powi(2) + (ekf.state()[1] - t2).powi(2)).sqrt());
        }
    }

    println!(
        "2-link arm, {frames} frames at {RATE_HZ} Hz, noise σ = {:.0} mm per axis, {:.0} % missing, {:.0} % outliers of {:.0} mm",
        NOISE_M * 1e3,
        MISSING_FRACTION * 1e2,
        OUTLIER_FRACTION * 1e2,
        OUTLIER_M * 1e3
    );
    println!("acceleration noise density q = {q} rad²/s³");
    println!("end-point RMS error, raw measurements (present frames): {:6.2} mm", raw.mm());
    println!("end-point RMS error, raw measurements without outliers: {:6.2} mm", raw_inliers.mm());
    println!("end-point RMS error, EKF a posteriori (outside the gap):{:6.2} mm", filtered.mm());
    println!("one-frame-ahead prediction RMS, hold last measurement:  {:6.2} mm", hold_pred.mm());
    println!("one-frame-ahead prediction RMS, EKF x⁻:                 {:6.2} mm", ekf_pred.mm());
    println!("joint-angle RMS error (norm of both, after 1 s), EKF:   {:6.4} rad", angle.mm() / 1e3);
    let mut sorted: Vec<f64> = errors.iter().map(|e| e.1).collect();
    sorted.sort_by(f64::total_cmp);
    let median_m = sorted.get(sorted.len() / 2).copied().unwrap_or(0.0);
    let gap_end = GAP_START_SECS + GAP_SECS;
    let worst_gap_m =
        errors.iter().filter(|(t, _)| (GAP_START_SECS..gap_end).contains(t)).map(|e| e.1).fold(0.0, f64::max);
    let after: Vec<f64> = errors.iter().filter(|(t, _)| *t >= gap_end).map(|e| e.1).collect();
    let recovered_after = after
        .windows(3)
        .position(|w| w.iter().all(|e| *e < RECOVERED_FACTOR * median_m))
        .map_or_else(|| "never".to_string(), |f| format!("{} frames", f + 1));
    println!(
        "{GAP_SECS:.1} s gap at {GAP_START_SECS} s: worst error in the gap {:.1} mm (median of the run {:.1} mm); \
         below {RECOVERED_FACTOR}× median {recovered_after} after measurements return",
        worst_gap_m * 1e3,
        median_m * 1e3
    );
    println!(
        "measured {measured}, outliers {outliers}, gate rejected {rejected} ({rejected_outliers} of them outliers)"
    );
    Ok(())
}
