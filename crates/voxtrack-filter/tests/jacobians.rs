//! Analytic Jacobians vs the finite-difference defaults; structured covariance propagation vs
//! the dense product.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::arm::ArmEndPoint;
use common::{max_abs_diff, random_spd, rng};
use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;
use voxtrack_filter::{
    ConstantVelocity, ControlInput, MeasurementModel, ProcessModel, numerical_measurement_jacobian,
    numerical_process_jacobian,
};

/// Damped pendulum per coordinate, `θ'' = −(g/l) sin θ − c ω`, explicit Euler step:
/// a nonlinear process model with an analytic `A`.
struct Pendulum {
    n: usize,
    g_over_l: f64,
    damping: f64,
    analytic: bool,
}

impl ProcessModel for Pendulum {
    fn state_dim(&self) -> usize {
        2 * self.n
    }
    fn predict(&self, x: &DVector<f64>, _u: Option<&DVector<f64>>, dt: f64) -> DVector<f64> {
        let n = self.n;
        let mut out = x.clone();
        for i in 0..n {
            let (th, w) = (x[i], x[n + i]);
            out[i] = th + w * dt;
            out[n + i] = w + dt * (-self.g_over_l * th.sin() - self.damping * w);
        }
        out
    }
    fn jacobian(&self, x: &DVector<f64>, u: Option<&DVector<f64>>, dt: f64) -> DMatrix<f64> {
        if !self.analytic {
            return numerical_process_jacobian(self, x, u, dt);
        }
        let n = self.n;
        let mut a = DMatrix::identity(2 * n, 2 * n);
        for i in 0..n {
            a[(i, n + i)] = dt;
            a[(n + i, i)] = -dt * self.g_over_l * x[i].cos();
            a[(n + i, n + i)] = 1.0 - dt * self.damping;
        }
        a
    }
    fn process_noise(&self, _x: &DVector<f64>, dt: f64) -> DMatrix<f64> {
        DMatrix::identity(2 * self.n, 2 * self.n) * dt
    }
}

/// Tolerance of a central difference with step ~6e-6 on O(1) smooth functions.
const FD_TOL: f64 = 1e-8;

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn arm_end_point_jacobian_matches_finite_differences(
        t1 in -3.2f64..3.2, t2 in -3.2f64..3.2, w1 in -5.0f64..5.0, w2 in -5.0f64..5.0,
        l1 in 0.1f64..0.5, l2 in 0.1f64..0.5,
    ) {
        let arm = ArmEndPoint::new(l1, l2, 1e-4);
        let x = DVector::from_column_slice(&[t1, t2, w1, w2]);
        let analytic = arm.jacobian(&x);
        let numeric = numerical_measurement_jacobian(&arm, &x);
        prop_assert!(max_abs_diff(&analytic, &numeric) < FD_TOL, "{analytic} vs {numeric}");
        // The trait default (no override) is the same finite difference.
        let mut fd_arm = ArmEndPoint::new(l1, l2, 1e-4);
        fd_arm.analytic = false;
        prop_assert!(max_abs_diff(&fd_arm.jacobian(&x), &numeric) == 0.0);
        prop_assert!(max_abs_diff(&fd_arm.linearize(&x).jacobian, &numeric) == 0.0);
    }

    #[test]
    fn pendulum_jacobian_matches_finite_differences(
        th in proptest::collection::vec(-3.0f64..3.0, 3), w in proptest::collection::vec(-4.0f64..4.0, 3),
        dt in 0.001f64..0.1,
    ) {
        let model = Pendulum { n: 3, g_over_l: 9.81 / 0.4, damping: 0.3, analytic: true };
        let x = DVector::from_iterator(6, th.into_iter().chain(w));
        let a = model.jacobian(&x, None, dt);
        let fd = numerical_process_jacobian(&model, &x, None, dt);
        prop_assert!(max_abs_diff(&a, &fd) < FD_TOL);
    }

    #[test]
    fn constant_velocity_jacobian_matches_finite_differences(
        x in proptest::collection::vec(-10.0f64..10.0, 8), u in proptest::collection::vec(-3.0f64..3.0, 4),
        dt in 0.0f64..0.2, offset in any::<bool>(), damping in prop_oneof![Just(0.0), 0.0f64..20.0],
    ) {
        let control = if offset { ControlInput::PositionOffset } else { ControlInput::Acceleration };
        let model =
            ConstantVelocity::new(4, 1.0).unwrap().with_control(control).with_velocity_damping(damping).unwrap();
        let x = DVector::from_vec(x);
        let u = DVector::from_vec(u);
        let a = model.jacobian(&x, Some(&u), dt);
        let fd = numerical_process_jacobian(&model, &x, Some(&u), dt);
        prop_assert!(max_abs_diff(&a, &fd) < FD_TOL);
    }

    #[test]
    fn constant_velocity_block_propagation_equals_dense(
        seed in any::<u64>(), n in 1usize..10, dt in 0.0f64..0.5, q in 0.0f64..5.0,
        damping in prop_oneof![Just(0.0), 0.0f64..20.0],
    ) {
        let mut r = rng(seed);
        let model = ConstantVelocity::new(n, q).unwrap().with_velocity_damping(damping).unwrap();
        let x = DVector::zeros(2 * n);
        let p = random_spd(&mut r, 2 * n, 1.0, 0.01);
        let fast = model.propagate_covariance(&x, None, dt, &p);
        let a = model.jacobian(&x, None, dt);
        let dense = &a * &p * a.transpose() + model.process_noise(&x, dt);
        prop_assert!(max_abs_diff(&fast, &dense) < 1e-12 * (1.0 + dense.amax()));
    }
}

/// Plain reference for the damped `Q`: `∫₀^dt Φ(τ) [0; 1] q [0, 1] Φ(τ)ᵀ dτ` with
/// `Φ(τ) = [[1, (1 − e^{−cτ}) / c], [0, e^{−cτ}]]`, by composite Simpson quadrature.
fn damped_noise_by_quadrature(q: f64, c: f64, dt: f64) -> [f64; 3] {
    const STEPS: usize = 2000;
    let column = |t: f64| {
        let g = if c == 0.0 { t } else { -(-c * t).exp_m1() / c };
        [g, (-c * t).exp()]
    };
    let h = dt / STEPS as f64;
    let mut sum = [0.0; 3];
    for k in 0..=STEPS {
        let w = if k == 0 || k == STEPS {
            1.0
        } else if k % 2 == 1 {
            4.0
        } else {
            2.0
        };
        let [g, a] = column(k as f64 * h);
        sum[0] += w * g * g;
        sum[1] += w * g * a;
        sum[2] += w * a * a;
    }
    sum.map(|s| q * s * h / 3.0)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn damped_process_noise_equals_quadrature(
        dt in 0.001f64..0.5, c in prop_oneof![Just(0.0), 1e-6f64..1e-3, 0.0f64..30.0], q in 0.01f64..5.0,
    ) {
        let model = ConstantVelocity::new(1, q).unwrap().with_velocity_damping(c).unwrap();
        let x = DVector::zeros(2);
        let fast = model.process_noise(&x, dt);
        let [pp, pv, vv] = damped_noise_by_quadrature(q, c, dt);
        let scale = q * dt;
        prop_assert!((fast[(0, 0)] - pp).abs() < 1e-9 * scale, "pp {} vs {pp}", fast[(0, 0)]);
        prop_assert!((fast[(0, 1)] - pv).abs() < 1e-9 * scale, "pv {} vs {pv}", fast[(0, 1)]);
        prop_assert!((fast[(1, 0)] - pv).abs() < 1e-9 * scale);
        prop_assert!((fast[(1, 1)] - vv).abs() < 1e-9 * scale, "vv {} vs {vv}", fast[(1, 1)]);
        // The propagated state: the velocity decays, the position takes its integral.
        let y = model.predict(&DVector::from_column_slice(&[0.5, 2.0]), None, dt);
        let g = if c == 0.0 { dt } else { -(-c * dt).exp_m1() / c };
        prop_assert!((y[0] - (0.5 + 2.0 * g)).abs() < 1e-12);
        prop_assert!((y[1] - 2.0 * (-c * dt).exp()).abs() < 1e-12);
    }
}

#[test]
fn velocity_damping_is_validated() {
    let model = ConstantVelocity::new(2, 1.0).unwrap();
    assert_eq!(model.velocity_damping(), 0.0);
    assert!(model.clone().with_velocity_damping(-1.0).is_err());
    assert!(model.clone().with_velocity_damping(f64::NAN).is_err());
    assert_eq!(model.with_velocity_damping(3.0).unwrap().velocity_damping(), 3.0);
}

#[test]
fn constant_velocity_control_semantics() {
    let x = DVector::from_column_slice(&[1.0, 2.0]); // p = 1, v = 2
    let u = DVector::from_column_slice(&[4.0]);
    let acc = ConstantVelocity::new(1, 0.0).unwrap();
    let y = acc.predict(&x, Some(&u), 0.5);
    assert!((y[0] - (1.0 + 2.0 * 0.5 + 0.5 * 4.0 * 0.25)).abs() < 1e-15);
    assert!((y[1] - (2.0 + 4.0 * 0.5)).abs() < 1e-15);
    let off = acc.clone().with_control(ControlInput::PositionOffset);
    let y = off.predict(&x, Some(&u), 0.5);
    assert!((y[0] - (1.0 + 1.0 + 4.0)).abs() < 1e-15);
    assert!((y[1] - 2.0).abs() < 1e-15);
    // No control = zero control.
    assert_eq!(acc.predict(&x, None, 0.5), acc.predict(&x, Some(&DVector::zeros(1)), 0.5));
    // Q(dt) of the white-noise acceleration model.
    let q = ConstantVelocity::new(1, 3.0).unwrap().process_noise(&x, 0.1);
    assert!((q[(0, 0)] - 3.0 * 1e-3 / 3.0).abs() < 1e-15);
    assert!((q[(0, 1)] - 3.0 * 1e-2 / 2.0).abs() < 1e-15);
    assert!((q[(1, 1)] - 0.3).abs() < 1e-15);
    assert!(ConstantVelocity::new(2, -1.0).is_err());
    assert!(ConstantVelocity::new(0, 1.0).is_err());
}
