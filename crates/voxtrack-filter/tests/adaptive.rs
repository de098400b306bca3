//! Adaptive trust: an inconsistent source's R grows, a consistent one stays nominal.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{normal, rng};
use nalgebra::{DMatrix, DVector};
use voxtrack_filter::{
    AdaptiveTrust, AdaptiveTrustConfig, BlockReport, BlockStatus, ConstantVelocity, EkfConfig,
    ExtendedKalmanFilter, LinearMeasurement, UpdateReport, chi_square_quantile,
};

/// One 3-D position measured by two sources that claim the same noise (σ = 1 cm); source B's
/// real noise is 3× that (variance 9×). Returns (scales, estimate RMS error in m).
fn run(adapt: bool) -> (Vec<f64>, f64) {
    let mut r = rng(2026);
    let dt = 1.0 / 60.0;
    let sigma_m = 0.01;
    let process = ConstantVelocity::new(3, 1.0).unwrap();
    let sensor =
        LinearMeasurement::selecting(6, &[0, 1, 2, 0, 1, 2], &[sigma_m * sigma_m; 6], vec![3, 3]).unwrap();
    let mut ekf =
        ExtendedKalmanFilter::new(DVector::zeros(6), DMatrix::identity(6, 6) * 0.01, EkfConfig::default())
            .unwrap();
    let mut trust = AdaptiveTrust::new(2, AdaptiveTrustConfig::default()).unwrap();
    let mut sq_err = 0.0;
    let mut count = 0;
    let steps = 6_000;
    for k in 0..steps {
        let t = k as f64 * dt;
        let truth = [0.3 * t.sin(), 0.2 * (0.7 * t).cos(), 1.0 + 0.1 * (1.3 * t).sin()];
        let z = DVector::from_fn(6, |i, _| {
            let noise = if i < 3 { sigma_m } else { 3.0 * sigma_m };
            truth[i % 3] + noise * normal(&mut r)
        });
        ekf.predict(&process, None, dt).unwrap();
        let scales = trust.scales().to_vec();
        let report =
            ekf.update_scaled(&sensor, &z, &[true, true], if adapt { &scales } else { &[1.0, 1.0] }).unwrap();
        trust.observe(&report).unwrap();
        if k >= steps / 2 {
            for (i, truth_i) in truth.iter().enumerate() {
                sq_err += (ekf.state()[i] - truth_i).powi(2);
            }
            count += 3;
        }
    }
    (trust.scales().to_vec(), (sq_err / count as f64).sqrt())
}

#[test]
fn inconsistent_source_loses_trust_and_the_estimate_improves() {
    let (scales, rms_adaptive) = run(true);
    let (_, rms_nominal) = run(false);
    println!("scales {scales:?}; RMS adaptive {rms_adaptive:.5} m, nominal {rms_nominal:.5} m");
    assert!(scales[0] >= 1.0 && scales[0] < 1.5, "consistent source scale {}", scales[0]);
    assert!(scales[1] > 5.0 && scales[1] < 12.0, "noisy source scale {} (true factor 9)", scales[1]);
    assert!(rms_adaptive < rms_nominal);
}

fn report_with(nis: f64, r_scale: f64, status: BlockStatus) -> UpdateReport {
    UpdateReport {
        innovation: DVector::zeros(3),
        blocks: vec![BlockReport {
            status,
            dim: 3,
            offset: 0,
            mahalanobis_sq: (status != BlockStatus::Missing).then_some(nis),
            gate_threshold: None,
            r_scale,
        }],
        solve: None,
        covariance_repaired: false,
    }
}

#[test]
fn update_rule_forgetting_cap_and_missing() {
    let config = AdaptiveTrustConfig::default();
    let lambda = config.forgetting;
    let mut trust = AdaptiveTrust::new(1, config.clone()).unwrap();
    // A gross outlier moves the estimate by at most (1 − λ)(cap/d − 1).
    trust.observe(&report_with(1e6, 1.0, BlockStatus::Rejected)).unwrap();
    let cap = chi_square_quantile(config.nis_cap_probability, 3).unwrap();
    let expected = lambda + (1.0 - lambda) * cap / 3.0;
    assert!((trust.estimates()[0] - expected).abs() < 1e-12);
    assert!(trust.scales()[0] < 1.25);
    // Missing: unchanged.
    trust.observe(&report_with(0.0, 1.0, BlockStatus::Missing)).unwrap();
    assert!((trust.estimates()[0] - expected).abs() < 1e-12);
    // Consistent NIS (= d) at scale s estimates c = s.
    let mut t2 =
        AdaptiveTrust::new(1, AdaptiveTrustConfig { forgetting: 0.0, ..AdaptiveTrustConfig::default() })
            .unwrap();
    t2.observe(&report_with(3.0, 4.0, BlockStatus::Accepted)).unwrap();
    assert!((t2.scales()[0] - 4.0).abs() < 1e-12);
    // Better than nominal never drops below min_scale.
    t2.observe(&report_with(0.3, 1.0, BlockStatus::Accepted)).unwrap();
    assert_eq!(t2.scales()[0], 1.0);
    assert!((t2.estimates()[0] - 0.1).abs() < 1e-12);
    t2.reset();
    assert_eq!(t2.estimates(), &[1.0]);
    // Wrong number of blocks, bad config.
    let two = UpdateReport {
        blocks: vec![report_with(1.0, 1.0, BlockStatus::Accepted).blocks[0].clone(); 2],
        ..report_with(1.0, 1.0, BlockStatus::Accepted)
    };
    assert!(trust.observe(&two).is_err());
    assert!(
        AdaptiveTrust::new(1, AdaptiveTrustConfig { forgetting: 1.0, ..AdaptiveTrustConfig::default() })
            .is_err()
    );
    assert!(
        AdaptiveTrust::new(1, AdaptiveTrustConfig { max_scale: 0.5, ..AdaptiveTrustConfig::default() })
            .is_err()
    );
}
