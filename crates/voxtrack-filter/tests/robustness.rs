//! Near-singular systems, bad input, and long random runs: no panic, `P` stays SPD.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::arm::ArmEndPoint;
use common::{normal, normal_vector, random_matrix, random_spd, rng};
use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;
use rand::Rng;
use voxtrack_filter::{
    ConstantVelocity, EkfConfig, ExtendedKalmanFilter, FilterError, LinearMeasurement, LinearProcess,
    SolveMethod,
};

fn is_spd(p: &DMatrix<f64>) -> bool {
    p == &p.transpose() && p.clone().cholesky().is_some()
}

#[test]
fn singular_innovation_covariance_falls_back_without_panic() {
    // Two identical rows with zero noise: S = H P Hᵀ has rank 1, Cholesky fails.
    let h = DMatrix::from_row_slice(2, 3, &[1.0, 2.0, 0.0, 1.0, 2.0, 0.0]);
    let sensor = LinearMeasurement::new(h, DMatrix::zeros(2, 2), vec![1, 1]).unwrap();
    let config = EkfConfig { gate_probability: None, ..EkfConfig::default() };
    let mut ekf = ExtendedKalmanFilter::new(DVector::zeros(3), DMatrix::identity(3, 3), config).unwrap();
    let z = DVector::from_column_slice(&[1.0, 1.0]);
    let report = ekf.update(&sensor, &z, &[true, true]).unwrap();
    assert_eq!(report.solve, Some(SolveMethod::EigenClamped));
    assert!(ekf.state().iter().all(|v| v.is_finite()));
    // The measured combination x0 + 2 x1 is pinned to the measurement.
    let x = ekf.state();
    assert!((x[0] + 2.0 * x[1] - 1.0).abs() < 1e-6, "{x}");
    assert!(is_spd(ekf.covariance()));
    // Also with the default gate on.
    let mut gated =
        ExtendedKalmanFilter::new(DVector::zeros(3), DMatrix::identity(3, 3), EkfConfig::default()).unwrap();
    let report = gated.update(&sensor, &z, &[true, true]).unwrap();
    assert!(report.solve.is_some());
    assert!(is_spd(gated.covariance()));
}

#[test]
fn near_singular_covariance_is_repaired() {
    // P with a tiny negative eigenvalue (rounding): repaired to SPD on construction.
    let v = DVector::from_column_slice(&[1.0, 1.0, 0.0]);
    let p = &v * v.transpose() - DMatrix::identity(3, 3) * 1e-15;
    let ekf = ExtendedKalmanFilter::new(DVector::zeros(3), p, EkfConfig::default()).unwrap();
    assert!(is_spd(ekf.covariance()));
    // A perfect measurement (R = 0) of a state entry: P becomes singular; kept SPD.
    let sensor = LinearMeasurement::new(
        DMatrix::from_row_slice(1, 3, &[0.0, 0.0, 1.0]),
        DMatrix::zeros(1, 1),
        vec![1],
    )
    .unwrap();
    let mut ekf =
        ExtendedKalmanFilter::new(DVector::zeros(3), DMatrix::identity(3, 3), EkfConfig::default()).unwrap();
    let report = ekf.update(&sensor, &DVector::from_element(1, 0.5), &[true]).unwrap();
    assert!(report.covariance_repaired);
    assert!(is_spd(ekf.covariance()));
    assert!((ekf.state()[2] - 0.5).abs() < 1e-12);
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let process = ConstantVelocity::new(2, 1.0).unwrap();
    let sensor = LinearMeasurement::selecting(4, &[0, 1], &[0.01, 0.01], vec![2]).unwrap();
    let mut ekf =
        ExtendedKalmanFilter::new(DVector::zeros(4), DMatrix::identity(4, 4), EkfConfig::default()).unwrap();
    assert!(matches!(
        ekf.predict(&process, None, -0.1),
        Err(FilterError::InvalidParameter { field: "dt_secs", .. })
    ));
    assert!(matches!(ekf.predict(&process, None, f64::NAN), Err(FilterError::InvalidParameter { .. })));
    assert!(matches!(
        ekf.predict(&process, Some(&DVector::zeros(3)), 0.1),
        Err(FilterError::DimensionMismatch { .. })
    ));
    assert!(matches!(
        ekf.predict(&process, Some(&DVector::from_element(2, f64::NAN)), 0.1),
        Err(FilterError::NonFinite { .. })
    ));
    let wrong = ConstantVelocity::new(3, 1.0).unwrap();
    assert!(matches!(ekf.predict(&wrong, None, 0.1), Err(FilterError::DimensionMismatch { .. })));
    assert!(matches!(
        ekf.update(&sensor, &DVector::zeros(3), &[true]),
        Err(FilterError::DimensionMismatch { .. })
    ));
    assert!(matches!(
        ekf.update(&sensor, &DVector::zeros(2), &[true, true]),
        Err(FilterError::DimensionMismatch { .. })
    ));
    let nan = DVector::from_column_slice(&[0.0, f64::NAN]);
    assert!(matches!(ekf.update(&sensor, &nan, &[true]), Err(FilterError::NonFinite { index: 1, .. })));
    assert!(ekf.update_scaled(&sensor, &DVector::zeros(2), &[true], &[0.0]).is_err());
    assert!(
        ExtendedKalmanFilter::new(DVector::zeros(2), DMatrix::identity(3, 3), EkfConfig::default()).is_err()
    );
    assert!(
        ExtendedKalmanFilter::new(DVector::zeros(0), DMatrix::zeros(0, 0), EkfConfig::default()).is_err()
    );
    let nan_p = DMatrix::from_element(2, 2, f64::NAN);
    assert!(ExtendedKalmanFilter::new(DVector::zeros(2), nan_p, EkfConfig::default()).is_err());
    // The failed calls left the filter untouched.
    assert_eq!(ekf.state(), &DVector::zeros(4));
    assert_eq!(ekf.covariance(), &DMatrix::identity(4, 4));
    assert!(LinearMeasurement::new(DMatrix::zeros(2, 3), DMatrix::zeros(2, 2), vec![1]).is_err());
    assert!(LinearMeasurement::selecting(3, &[3], &[1.0], vec![1]).is_err());
    assert!(LinearProcess::new(DMatrix::zeros(2, 3), None, DMatrix::zeros(2, 2)).is_err());
}

#[test]
fn nonlinear_arm_long_run_stays_spd() {
    let mut r = rng(5);
    let process = ConstantVelocity::new(2, 4.0).unwrap();
    let arm = ArmEndPoint::new(0.3, 0.25, 1e-4);
    let mut ekf = ExtendedKalmanFilter::new(
        DVector::from_column_slice(&[0.3, 0.5, 0.0, 0.0]),
        DMatrix::identity(4, 4) * 0.1,
        EkfConfig::default(),
    )
    .unwrap();
    for k in 0..5_000 {
        ekf.predict(&process, None, 0.01).unwrap();
        let t = k as f64 * 0.01;
        let [x, y] = arm.end_point(0.3 + t.sin(), 0.5 + 0.5 * (2.0 * t).cos());
        let z = DVector::from_column_slice(&[x + 0.01 * normal(&mut r), y + 0.01 * normal(&mut r)]);
        let present = k % 7 != 0;
        ekf.update(&arm, &z, &[present]).unwrap();
        assert!(is_spd(ekf.covariance()), "step {k}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, failure_persistence: None, ..ProptestConfig::default() })]

    /// Random linear systems, random masks, noise variances from 1e-12 to 1, 300 steps each:
    /// `P` is exactly symmetric and Cholesky-factorizable after every step.
    #[test]
    fn covariance_stays_symmetric_positive_definite(seed in any::<u64>(), n in 1usize..8, blocks in 1usize..4) {
        let mut r = rng(seed);
        let dims: Vec<usize> = (0..blocks).map(|_| r.random_range(1..4)).collect();
        let m: usize = dims.iter().sum();
        let f = DMatrix::identity(n, n) + random_matrix(&mut r, n, n, 0.3);
        let q_scale = 10f64.powf(r.random_range(-6.0..0.0));
        let q = random_spd(&mut r, n, q_scale, 0.0);
        let h = random_matrix(&mut r, m, n, 2.0);
        let r_scale = 10f64.powf(r.random_range(-6.0..0.0));
        let rr = random_spd(&mut r, m, r_scale, 0.0);
        let process = LinearProcess::new(f, None, q).unwrap();
        let sensor = LinearMeasurement::new(h, rr, dims.clone()).unwrap();
        let gate = if r.random::<bool>() { EkfConfig::default().gate_probability } else { None };
        let config = EkfConfig { gate_probability: gate, ..EkfConfig::default() };
        let mut ekf = ExtendedKalmanFilter::new(normal_vector(&mut r, n), random_spd(&mut r, n, 1.0, 1e-3), config).unwrap();
        for _ in 0..300 {
            ekf.predict(&process, None, 0.02).unwrap();
            let present: Vec<bool> = (0..blocks).map(|_| r.random::<f64>() < 0.8).collect();
            let z = normal_vector(&mut r, m) * 3.0;
            match ekf.update(&sensor, &z, &present) {
                Ok(_) => {}
                // A diverging random system may overflow: that must be an error, not a panic.
                Err(FilterError::NonFinite { .. } | FilterError::NotPositiveDefinite { .. }) => break,
                Err(e) => prop_assert!(false, "{e}"),
            }
            let p = ekf.covariance();
            prop_assert!(p == &p.transpose());
            prop_assert!(p.clone().cholesky().is_some());
        }
    }
}

#[test]
fn nearly_duplicate_rows_with_tiny_noise_stay_finite() {
    // Two nearly parallel measurements with almost no noise: S is near-singular (Cholesky may
    // pass with a tiny pivot or fail and fall back); the result must stay finite and SPD.
    for eps in [1e-6, 1e-9, 1e-12, 1e-15] {
        let h = DMatrix::from_row_slice(2, 3, &[1.0, 2.0, 0.0, 1.0, 2.0 + eps, 0.0]);
        let sensor = LinearMeasurement::new(h, DMatrix::identity(2, 2) * 1e-20, vec![1, 1]).unwrap();
        let config = EkfConfig { gate_probability: None, ..EkfConfig::default() };
        let mut ekf = ExtendedKalmanFilter::new(DVector::zeros(3), DMatrix::identity(3, 3), config).unwrap();
        let z = DVector::from_column_slice(&[1.0, 1.0]);
        let report = ekf.update(&sensor, &z, &[true, true]).unwrap();
        let x = ekf.state();
        assert!(x.iter().all(|v| v.is_finite() && v.abs() < 10.0), "eps {eps}: {x} ({:?})", report.solve);
        // S has condition ≥ 1e13: the eigen floor treats it as rank 1, so the common
        // combination is pinned and the nearly unobservable difference left alone.
        println!("eps {eps:e}: x = {:?}, solve {:?}", x.as_slice(), report.solve);
        assert_eq!(report.solve, Some(SolveMethod::EigenClamped));
        assert!((x[0] + 2.0 * x[1] - 1.0).abs() < 1e-6, "eps {eps}: {x}");
        assert!(x[2].abs() < 1e-9);
        assert!(is_spd(ekf.covariance()), "eps {eps}");
    }
}
