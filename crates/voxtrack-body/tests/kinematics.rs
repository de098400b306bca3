//! Forward kinematics, Jacobian and inverse kinematics of the human model.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::{Point3, Vector3};
use proptest::prelude::*;
use rand::{Rng, SeedableRng, rngs::StdRng};
use voxtrack_body::{
    BodyDimensions, Ccd, DampedLeastSquares, DofKind, Goal, IkSolver, Skeleton, goal_jacobian,
    human_skeleton, standing_pose,
};
use voxtrack_core::CanonicalJoint;

fn model() -> (Skeleton, BodyDimensions) {
    let d = BodyDimensions::from_height(1.75);
    (human_skeleton(&d).unwrap(), d)
}

/// A pose drawn uniformly inside `fraction` of every revolute DOF's range around zero
/// (clamped), with the root at (x, y) and a random heading.
fn random_pose(skeleton: &Skeleton, d: &BodyDimensions, unit: &[f64], fraction: f64) -> Vec<f64> {
    let mut q = standing_pose(skeleton, d, 0.3, -0.2, 0.0);
    for (j, dof) in skeleton.dofs().iter().enumerate() {
        if dof.kind == DofKind::Revolute {
            let u = unit[j % unit.len()] * 2.0 - 1.0;
            let span = if u >= 0.0 { dof.max.min(3.0) } else { -dof.min.max(-3.0) };
            q[j] = dof.clamp(u * fraction * span);
        }
    }
    q
}

#[test]
fn model_has_expected_shape() {
    let (skeleton, d) = model();
    assert!((35..=45).contains(&skeleton.dof_count()), "{} DOFs", skeleton.dof_count());
    assert!(skeleton.bones().len() >= 15);
    assert!((d.height_m() - 1.75).abs() < 0.02, "height {}", d.height_m());
    let q = standing_pose(&skeleton, &d, 0.0, 0.0, 0.0);
    let joints = skeleton.canonical_positions(&skeleton.forward(&q));
    assert!(joints.get(CanonicalJoint::LShoulder).y > 0.1);
    assert!(joints.get(CanonicalJoint::RShoulder).y < -0.1);
    assert!(joints.get(CanonicalJoint::Head).z > 1.5);
    assert!((joints.get(CanonicalJoint::LAnkle).z - d.ankle_height_m).abs() < 1e-12);
    assert!(joints.get(CanonicalJoint::LWrist).z < joints.get(CanonicalJoint::LElbow).z);
}

#[test]
fn positive_angles_mean_the_same_motion_on_both_sides() {
    let (skeleton, d) = model();
    let mut q = standing_pose(&skeleton, &d, 0.0, 0.0, 0.0);
    for name in ["l_shoulder_abduct", "r_shoulder_abduct"] {
        q[skeleton.dof_index(name).unwrap()] = 90f64.to_radians();
    }
    for name in ["l_shoulder_flex", "r_shoulder_flex"] {
        q[skeleton.dof_index(name).unwrap()] = 0.0;
    }
    let joints = skeleton.canonical_positions(&skeleton.forward(&q));
    let (l, r) = (joints.get(CanonicalJoint::LWrist), joints.get(CanonicalJoint::RWrist));
    assert!(l.y > 0.6 && r.y < -0.6, "T-pose wrists {l} {r}");
    assert!((l.y + r.y).abs() < 1e-9 && (l.z - r.z).abs() < 1e-9);
}

#[test]
fn jacobian_matches_finite_differences() {
    let (skeleton, d) = model();
    let mut rng = StdRng::seed_from_u64(7);
    for _ in 0..20 {
        let unit: Vec<f64> = (0..skeleton.dof_count()).map(|_| rng.random::<f64>()).collect();
        let q = random_pose(&skeleton, &d, &unit, 0.8);
        let goals: Vec<Goal> = skeleton
            .markers()
            .iter()
            .map(|m| Goal { marker: *m, target: Point3::origin(), weight: 1.0 })
            .collect();
        let analytic = goal_jacobian(&skeleton, &skeleton.forward(&q), &goals);
        let h = 1e-6;
        for j in 0..skeleton.dof_count() {
            let (mut plus, mut minus) = (q.clone(), q.clone());
            plus[j] += h;
            minus[j] -= h;
            let (fp, fm) = (skeleton.forward(&plus), skeleton.forward(&minus));
            for (g, goal) in goals.iter().enumerate() {
                let numeric = (skeleton.marker_position(&fp, &goal.marker)
                    - skeleton.marker_position(&fm, &goal.marker))
                    / (2.0 * h);
                let column: Vector3<f64> = analytic.fixed_view::<3, 1>(3 * g, j).into();
                assert!((numeric - column).norm() < 1e-7, "dof {j} goal {g}: {numeric} vs {column}");
            }
        }
    }
}

fn all_marker_goals(skeleton: &Skeleton, target_q: &[f64]) -> Vec<Goal> {
    let frames = skeleton.forward(target_q);
    skeleton
        .markers()
        .iter()
        .map(|m| Goal { marker: *m, target: skeleton.marker_position(&frames, m), weight: 1.0 })
        .collect()
}

#[test]
fn reachable_goals_are_reached_within_a_millimetre() {
    let (skeleton, d) = model();
    let mut rng = StdRng::seed_from_u64(7);
    let solvers: [(&str, Box<dyn IkSolver>); 2] = [
        ("dls", Box::new(DampedLeastSquares::default())),
        ("ccd", Box::new(Ccd { max_passes: 20_000, ..Ccd::default() })),
    ];
    for _ in 0..10 {
        let unit: Vec<f64> = (0..skeleton.dof_count()).map(|_| rng.random::<f64>()).collect();
        let target = random_pose(&skeleton, &d, &unit, 0.25);
        // Wrists, ankles and head: one goal per chain end.
        let goals: Vec<Goal> = all_marker_goals(&skeleton, &target)
            .into_iter()
            .enumerate()
            .filter(|(i, _)| {
                [
                    CanonicalJoint::Head,
                    CanonicalJoint::LWrist,
                    CanonicalJoint::RWrist,
                    CanonicalJoint::LAnkle,
                    CanonicalJoint::RAnkle,
                    CanonicalJoint::Pelvis,
                ]
                .iter()
                .any(|j| j.index() == *i)
            })
            .map(|(_, g)| g)
            .collect();
        for (name, solver) in &solvers {
            let mut q = standing_pose(&skeleton, &d, 0.3, -0.2, 0.0);
            let report = solver.solve(&skeleton, &mut q, &goals);
            assert!(report.max_error_m < 1e-3, "{name}: {report:?}");
            assert!(skeleton.within_limits(&q, 1e-12), "{name} left the limits");
        }
    }
}

#[test]
fn unreachable_goal_gives_the_compromise() {
    let (skeleton, d) = model();
    let q0 = standing_pose(&skeleton, &d, 0.0, 0.0, 0.0);
    let frames = skeleton.forward(&q0);
    let wrist = skeleton.markers()[CanonicalJoint::LWrist.index()];
    let shoulder = skeleton.markers()[CanonicalJoint::LShoulder.index()];
    let shoulder_at = skeleton.marker_position(&frames, &shoulder);
    // Far out to the left at shoulder height; the root is pinned so only the arm can reach.
    let target = shoulder_at + Vector3::new(0.0, 3.0, 0.0);
    let goals = [
        Goal { marker: wrist, target, weight: 1.0 },
        Goal { marker: shoulder, target: shoulder_at, weight: 100.0 },
    ];
    for solver in [&DampedLeastSquares::default() as &dyn IkSolver, &Ccd::default()] {
        let mut q = q0.clone();
        let report = solver.solve(&skeleton, &mut q, &goals);
        let frames = skeleton.forward(&q);
        let reached = skeleton.marker_position(&frames, &wrist);
        let reach = d.upper_arm_m + d.forearm_m;
        let error = (reached - target).norm();
        assert!(skeleton.within_limits(&q, 1e-12));
        // The arm points at the goal, stretched out: error close to distance minus reach.
        assert!(error < 3.0 - reach + 0.15, "error {error}, report {report:?}");
        assert!(!report.converged);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    #[test]
    fn limits_are_never_violated(
        goal_offsets in proptest::collection::vec((-2.0..2.0f64, -2.0..2.0f64, -1.0..2.5f64), 1..6),
        which in proptest::collection::vec(0usize..16, 6),
        use_ccd in any::<bool>(),
    ) {
        let (skeleton, d) = model();
        let mut q = standing_pose(&skeleton, &d, 0.0, 0.0, 0.0);
        let goals: Vec<Goal> = goal_offsets.iter().zip(&which).map(|((x, y, z), w)| Goal {
            marker: skeleton.markers()[*w],
            target: Point3::new(*x, *y, *z),
            weight: 1.0,
        }).collect();
        let before = voxtrack_body::goal_errors(&skeleton, &skeleton.forward(&q), &goals).0;
        let report = if use_ccd {
            Ccd { max_passes: 50, ..Ccd::default() }.solve(&skeleton, &mut q, &goals)
        } else {
            DampedLeastSquares { max_iterations: 50, ..DampedLeastSquares::default() }.solve(&skeleton, &mut q, &goals)
        };
        prop_assert!(skeleton.within_limits(&q, 1e-12));
        prop_assert!(report.rms_error_m <= before + 1e-9);
    }
}
