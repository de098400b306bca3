//! Mahalanobis gating: chi-square thresholds, outlier rejection, nominal false-reject rate.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{gaussian, max_abs_diff, random_matrix, random_spd, rng};
use nalgebra::DVector;
use voxtrack_filter::{
    BlockStatus, DEFAULT_GATE_PROBABILITY, EkfConfig, ExtendedKalmanFilter, LinearMeasurement,
    chi_square_cdf, chi_square_quantile,
};

#[test]
fn chi_square_quantiles_match_tables() {
    // (probability, dof, reference): closed forms of the chi-square survival function
    // (even dof: e^{-x/2} Σ (x/2)^i / i!; odd dof: erfc and a finite series), inverted by
    // bisection in Python, independently of this crate's incomplete-gamma code.
    let table = [
        (0.95, 1, 3.841_458_820_7),
        (0.99, 1, 6.634_896_601_0),
        (0.997, 1, 8.807_468_393_5),
        (0.95, 2, 5.991_464_547_1),
        (0.997, 2, 11.618_285_980_6),
        (0.95, 3, 7.814_727_903_3),
        (0.99, 3, 11.344_866_730_1),
        (0.997, 3, 13.931_422_665_5),
        (0.997, 6, 19.804_652_358_8),
        (0.997, 9, 24.974_068_452_8),
        (0.99, 10, 23.209_251_159_0),
        (0.5, 40, 39.335_344_846_6),
    ];
    for (p, dof, expected) in table {
        let q = chi_square_quantile(p, dof).unwrap();
        assert!((q - expected).abs() < 1e-9 * expected, "p {p} dof {dof}: {q} vs {expected}");
        assert!((chi_square_cdf(q, dof).unwrap() - p).abs() < 1e-10);
    }
    // 2-dof closed form: CDF = 1 − exp(−x/2).
    for x in [0.1, 1.0, 5.0, 20.0] {
        assert!((chi_square_cdf(x, 2).unwrap() - (1.0 - (-x / 2.0_f64).exp())).abs() < 1e-13);
    }
    assert!(chi_square_quantile(1.0, 3).is_err());
    assert!(chi_square_quantile(0.5, 0).is_err());
}

/// Three 3-D blocks over a 6-D state; the filter's prior is exact (truth drawn from it), so
/// each block's innovation is exactly N(0, S_b).
fn setup(seed: u64) -> (ExtendedKalmanFilter, LinearMeasurement, rand::rngs::StdRng) {
    let mut r = rng(seed);
    let h = random_matrix(&mut r, 9, 6, 1.0);
    let rr = random_spd(&mut r, 9, 0.1, 0.01);
    let sensor = LinearMeasurement::new(h, rr, vec![3, 3, 3]).unwrap();
    let p0 = random_spd(&mut r, 6, 0.3, 0.05);
    let ekf = ExtendedKalmanFilter::new(DVector::zeros(6), p0, EkfConfig::default()).unwrap();
    (ekf, sensor, r)
}

fn draw_z(
    ekf: &ExtendedKalmanFilter,
    sensor: &LinearMeasurement,
    r: &mut rand::rngs::StdRng,
) -> DVector<f64> {
    let truth = gaussian(r, ekf.state(), ekf.covariance());
    sensor.observation_matrix() * truth + gaussian(r, &DVector::zeros(9), sensor.noise_covariance())
}

#[test]
fn false_reject_rate_is_near_nominal() {
    let (ekf, sensor, mut r) = setup(42);
    let draws = 20_000;
    let mut rejected = 0usize;
    for _ in 0..draws {
        let z = draw_z(&ekf, &sensor, &mut r);
        let mut f = ekf.clone();
        let report = f.update(&sensor, &z, &[true; 3]).unwrap();
        rejected += report.rejected_blocks().len();
    }
    let trials = 3 * draws;
    let nominal = 1.0 - DEFAULT_GATE_PROBABILITY;
    let expected = nominal * trials as f64;
    let sd = (expected * (1.0 - nominal)).sqrt();
    let rate = rejected as f64 / trials as f64;
    println!("false-reject rate {rate:.5} ({rejected}/{trials}), nominal {nominal}");
    // Within 4 binomial standard deviations (expected 180 ± 13).
    assert!((rejected as f64 - expected).abs() < 4.0 * sd, "{rejected} rejections, expected {expected:.0}");
}

#[test]
fn gross_outlier_is_rejected_and_the_rest_is_used() {
    let (ekf, sensor, mut r) = setup(7);
    let mut outliers_rejected = 0;
    let mut others_accepted = 0;
    for _ in 0..200 {
        let mut z = draw_z(&ekf, &sensor, &mut r);
        z[4] += 50.0; // block 1
        let mut f = ekf.clone();
        let report = f.update(&sensor, &z, &[true; 3]).unwrap();
        outliers_rejected += usize::from(report.blocks[1].status == BlockStatus::Rejected);
        others_accepted += usize::from(report.blocks[0].status == BlockStatus::Accepted)
            + usize::from(report.blocks[2].status == BlockStatus::Accepted);
        assert!(report.blocks[1].mahalanobis_sq.unwrap() > report.blocks[1].gate_threshold.unwrap());
        // Same result as if block 1 had been missing.
        if report.rejected_blocks() == vec![1] {
            let mut g = ekf.clone();
            g.update(&sensor, &z, &[true, false, true]).unwrap();
            assert!((f.state() - g.state()).amax() < 1e-12);
            assert!(max_abs_diff(f.covariance(), g.covariance()) < 1e-12);
        }
    }
    assert_eq!(outliers_rejected, 200);
    assert!(others_accepted >= 396, "{others_accepted} of 400 normal blocks accepted");
}

#[test]
fn gating_off_accepts_everything() {
    let (ekf, sensor, mut r) = setup(9);
    let mut f = ekf.clone();
    f.set_config(EkfConfig { gate_probability: None, ..EkfConfig::default() }).unwrap();
    let mut z = draw_z(&ekf, &sensor, &mut r);
    z[0] += 1e3;
    let report = f.update(&sensor, &z, &[true; 3]).unwrap();
    assert_eq!(report.accepted_blocks(), vec![0, 1, 2]);
    assert!(report.blocks.iter().all(|b| b.gate_threshold.is_none()));
    let mut bad = ekf.clone();
    assert!(bad.set_config(EkfConfig { gate_probability: Some(1.0), ..EkfConfig::default() }).is_err());
}

#[test]
fn expected_measurement_matches_the_update_gate() {
    let (ekf, sensor, mut r) = setup(21);
    let expected = ekf.expected_measurement(&sensor).unwrap();
    let h = sensor.observation_matrix();
    let s = h * ekf.covariance() * h.transpose() + sensor.noise_covariance();
    assert!(max_abs_diff(&expected.covariance, &s) < 1e-12);
    assert!((&expected.predicted - h * ekf.state()).amax() < 1e-12);
    // The block Mahalanobis distance from it equals the one the update reports.
    let z = draw_z(&ekf, &sensor, &mut r);
    let y = z.rows(3, 3) - expected.predicted.rows(3, 3);
    let s_b = expected.covariance.view((3, 3), (3, 3)).into_owned();
    let d2 = (y.transpose() * s_b.try_inverse().unwrap() * &y)[0];
    let mut f = ekf.clone();
    let report = f.update(&sensor, &z, &[true; 3]).unwrap();
    assert!((report.blocks[1].mahalanobis_sq.unwrap() - d2).abs() < 1e-9 * (1.0 + d2));
}
