//! The filter with linear models is a plain Kalman filter; missing blocks are skipped.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{PlainKalman, gaussian, max_abs_diff, normal_vector, random_matrix, random_spd, rng};
use nalgebra::{DMatrix, DVector};
use voxtrack_filter::{
    BlockStatus, ConstantVelocity, EkfConfig, ExtendedKalmanFilter, LinearMeasurement, LinearProcess,
    MeasurementModel, ProcessModel,
};

fn no_gate() -> EkfConfig {
    EkfConfig { gate_probability: None, ..EkfConfig::default() }
}

#[test]
fn linear_case_equals_plain_kalman_filter() {
    let mut r = rng(8);
    let (n, c, blocks) = (6, 2, vec![2, 3, 1]);
    let m: usize = blocks.iter().sum();
    let f = DMatrix::identity(n, n) + random_matrix(&mut r, n, n, 0.1);
    let b = random_matrix(&mut r, n, c, 0.5);
    let q = random_spd(&mut r, n, 0.1, 0.01);
    let h = random_matrix(&mut r, m, n, 1.0);
    let rr = random_spd(&mut r, m, 0.2, 0.05);
    let process = LinearProcess::new(f.clone(), Some(b.clone()), q.clone()).unwrap();
    let sensor = LinearMeasurement::new(h.clone(), rr.clone(), blocks.clone()).unwrap();

    let x0 = normal_vector(&mut r, n);
    let p0 = random_spd(&mut r, n, 0.5, 0.1);
    let mut ekf = ExtendedKalmanFilter::new(x0.clone(), p0.clone(), no_gate()).unwrap();
    let mut plain = PlainKalman { x: x0, p: p0 };
    let mut truth = normal_vector(&mut r, n);
    let mut worst = (0.0_f64, 0.0_f64);
    for _ in 0..200 {
        let u = normal_vector(&mut r, c);
        truth = &f * &truth + &b * &u + gaussian(&mut r, &DVector::zeros(n), &q);
        let z = &h * &truth + gaussian(&mut r, &DVector::zeros(m), &rr);
        ekf.predict(&process, Some(&u), 0.04).unwrap();
        plain.predict(&f, Some((&b, &u)), &q);
        let report = ekf.update(&sensor, &z, &[true, true, true]).unwrap();
        plain.update(&h, &rr, &z);
        assert!(report.blocks.iter().all(|b| b.status == BlockStatus::Accepted));
        worst.0 = worst.0.max((ekf.state() - &plain.x).amax());
        worst.1 = worst.1.max(max_abs_diff(ekf.covariance(), &plain.p));
    }
    assert!(worst.0 < 1e-10 && worst.1 < 1e-10, "max |Δx| = {:e}, max |ΔP| = {:e}", worst.0, worst.1);
}

#[test]
fn constant_velocity_equals_plain_kalman_filter() {
    let mut r = rng(3);
    let (n, dt) = (4, 1.0 / 30.0);
    let process = ConstantVelocity::new(n, 2.0).unwrap();
    let x_any = DVector::zeros(2 * n);
    let f = process.jacobian(&x_any, None, dt);
    let q = process.process_noise(&x_any, dt);
    let sensor = LinearMeasurement::selecting(2 * n, &[0, 1, 2, 3], &[1e-3; 4], vec![2, 2]).unwrap();
    let h = sensor.observation_matrix().clone();
    let rr = sensor.noise_covariance().clone();
    let p0 = DMatrix::identity(2 * n, 2 * n);
    let mut ekf = ExtendedKalmanFilter::new(x_any.clone(), p0.clone(), no_gate()).unwrap();
    let mut plain = PlainKalman { x: x_any, p: p0 };
    for k in 0..300 {
        let t = k as f64 * dt;
        let z = DVector::from_fn(n, |i, _| (t * (1.0 + i as f64)).sin()) + normal_vector(&mut r, n) * 0.03;
        ekf.predict(&process, None, dt).unwrap();
        plain.predict(&f, None, &q);
        ekf.update(&sensor, &z, &[true, true]).unwrap();
        plain.update(&h, &rr, &z);
        assert!((ekf.state() - &plain.x).amax() < 1e-10, "step {k}");
        assert!(max_abs_diff(ekf.covariance(), &plain.p) < 1e-10, "step {k}");
    }
}

#[test]
fn missing_blocks_equal_a_model_without_their_rows() {
    let mut r = rng(11);
    let (n, blocks) = (5, vec![3, 3, 3]);
    let h = random_matrix(&mut r, 9, n, 1.0);
    let rr = random_spd(&mut r, 9, 0.2, 0.05);
    let sensor = LinearMeasurement::new(h.clone(), rr.clone(), blocks).unwrap();
    // Blocks 0 and 2 present: rows 0..3 and 6..9.
    let keep: Vec<usize> = (0..3).chain(6..9).collect();
    let reduced = LinearMeasurement::new(
        h.select_rows(keep.iter()),
        rr.select_rows(keep.iter()).select_columns(keep.iter()),
        vec![3, 3],
    )
    .unwrap();
    let x0 = normal_vector(&mut r, n);
    let p0 = random_spd(&mut r, n, 0.5, 0.1);
    let mut a = ExtendedKalmanFilter::new(x0.clone(), p0.clone(), no_gate()).unwrap();
    let mut b = ExtendedKalmanFilter::new(x0, p0, no_gate()).unwrap();
    let mut z = normal_vector(&mut r, 9);
    let z_reduced = z.select_rows(keep.iter());
    z[4] = f64::NAN; // values of a missing block are ignored
    let ra = a.update(&sensor, &z, &[true, false, true]).unwrap();
    b.update(&reduced, &z_reduced, &[true, true]).unwrap();
    assert!((a.state() - b.state()).amax() < 1e-12);
    assert!(max_abs_diff(a.covariance(), b.covariance()) < 1e-12);
    assert_eq!(ra.blocks[1].status, BlockStatus::Missing);
    assert_eq!(ra.blocks[1].mahalanobis_sq, None);
    assert!(ra.innovation.rows(3, 3).iter().all(|v| *v == 0.0));
    assert_eq!(ra.accepted_blocks(), vec![0, 2]);
}

#[test]
fn all_missing_leaves_the_prediction() {
    let process = ConstantVelocity::new(3, 1.0).unwrap();
    let sensor = LinearMeasurement::selecting(6, &[0, 1, 2], &[0.01; 3], vec![3]).unwrap();
    let x0 = DVector::from_column_slice(&[0.1, 0.2, 0.3, 1.0, -1.0, 0.5]);
    let mut ekf = ExtendedKalmanFilter::new(x0, DMatrix::identity(6, 6), EkfConfig::default()).unwrap();
    ekf.predict(&process, None, 0.1).unwrap();
    let (x_pred, p_pred) = (ekf.state().clone(), ekf.covariance().clone());
    let z = DVector::from_element(3, f64::NAN);
    let report = ekf.update(&sensor, &z, &[false]).unwrap();
    assert_eq!(ekf.state(), &x_pred);
    assert_eq!(ekf.covariance(), &p_pred);
    assert_eq!(report.solve, None);
    assert_eq!(report.blocks[0].status, BlockStatus::Missing);
    assert_eq!(sensor.measurement_dim(), 3);
}

#[test]
fn models_work_as_trait_objects() {
    let process: Box<dyn ProcessModel> = Box::new(ConstantVelocity::new(2, 1.0).unwrap());
    let sensor: Box<dyn MeasurementModel> =
        Box::new(LinearMeasurement::selecting(4, &[0, 1], &[0.01, 0.01], vec![2]).unwrap());
    let mut ekf =
        ExtendedKalmanFilter::new(DVector::zeros(4), DMatrix::identity(4, 4), EkfConfig::default()).unwrap();
    ekf.predict(process.as_ref(), None, 0.1).unwrap();
    let report = ekf.update(sensor.as_ref(), &DVector::from_element(2, 0.1), &[true]).unwrap();
    assert_eq!(report.accepted_blocks(), vec![0]);
}

#[test]
fn angle_rows_wrap_the_innovation() {
    use std::f64::consts::{PI, TAU};
    let plain = LinearMeasurement::selecting(2, &[0], &[0.01], vec![1]).unwrap();
    let wrapped = plain.clone().with_angle_rows(vec![0]).unwrap();
    let mut a = ExtendedKalmanFilter::new(
        DVector::from_element(2, 3.0),
        DMatrix::identity(2, 2) * 0.01,
        EkfConfig::default(),
    )
    .unwrap();
    let mut b = a.clone();
    // The fit says yaw = 3.1 − 2π (the same heading): wrapped, a small innovation.
    let z = DVector::from_element(1, 3.1 - TAU);
    let rb = b.update(&wrapped, &z, &[true]).unwrap();
    assert_eq!(rb.accepted_blocks(), vec![0]);
    assert!((rb.innovation[0] - 0.1).abs() < 1e-12);
    assert!(b.state()[0] > 3.0 && b.state()[0] < 3.1);
    let ra = a.update(&plain, &z, &[true]).unwrap();
    assert_eq!(ra.rejected_blocks(), vec![0]);
    for (v, w) in [(0.0, 0.0), (PI, PI), (-PI, PI), (3.0 * PI, PI), (TAU + 0.5, 0.5), (-TAU - 0.5, -0.5)] {
        assert!((voxtrack_filter::wrap_angle_rad(v) - w).abs() < 1e-12, "{v}");
    }
    assert!(plain.with_angle_rows(vec![1]).is_err());
}
