//! Fitting the model to points sampled on its own capsules (a unit test of the optimiser; the
//! honest test, against rendered meshes, runs through the tracker).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::{Point3, Vector3};
use rand::{Rng, SeedableRng, rngs::StdRng};
use voxtrack_body::{
    AttractionConfig, BodyDimensions, FitConfig, Skeleton, fit_attraction, fit_levenberg_marquardt,
    human_skeleton, standing_pose,
};

fn surface_points(skeleton: &Skeleton, q: &[f64], rng: &mut StdRng, per_bone: usize) -> Vec<Point3<f64>> {
    let frames = skeleton.forward(q);
    let mut points = Vec::new();
    for bone in skeleton.bones() {
        let (a, b) = skeleton.bone_segment(&frames, bone);
        let axis = (b - a).try_normalize(1e-12).unwrap_or(Vector3::z());
        let helper = if axis.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
        let u = axis.cross(&helper).normalize();
        let v = axis.cross(&u);
        for _ in 0..per_bone {
            let t: f64 = rng.random();
            let phi: f64 = rng.random::<f64>() * std::f64::consts::TAU;
            points.push(a + (b - a) * t + (u * phi.cos() + v * phi.sin()) * bone.radius_m);
        }
    }
    points
}

fn joint_error_mm(skeleton: &Skeleton, q: &[f64], truth: &[f64]) -> f64 {
    let a = skeleton.canonical_positions(&skeleton.forward(q));
    let b = skeleton.canonical_positions(&skeleton.forward(truth));
    a.positions.iter().zip(&b.positions).map(|(x, y)| (x - y).norm()).sum::<f64>() / 16.0 * 1000.0
}

#[test]
fn levenberg_marquardt_recovers_a_perturbed_pose() {
    let d = BodyDimensions::from_height(1.75);
    let skeleton = human_skeleton(&d).unwrap();
    let mut rng = StdRng::seed_from_u64(3);
    let mut truth = standing_pose(&skeleton, &d, 0.1, 0.2, 0.4);
    for (name, deg) in [
        ("l_shoulder_abduct", 60.0),
        ("r_shoulder_flex", 45.0),
        ("r_elbow_flex", 60.0),
        ("l_hip_flex", 30.0),
        ("l_knee_flex", 40.0),
    ] {
        truth[skeleton.dof_index(name).unwrap()] = f64::to_radians(deg);
    }
    let points = surface_points(&skeleton, &truth, &mut rng, 120);
    let mut start = truth.clone();
    start[0] += 0.04;
    start[3] += 0.1;
    for name in ["l_shoulder_abduct", "r_shoulder_flex", "l_knee_flex"] {
        start[skeleton.dof_index(name).unwrap()] += 0.2;
    }
    let before = joint_error_mm(&skeleton, &start, &truth);
    let mut q = start.clone();
    let report = fit_levenberg_marquardt(
        &skeleton,
        &mut q,
        &points,
        None,
        &FitConfig {
            max_iterations: 200,
            prior_weight: 0.0,
            // Exact surface points: a symmetric loss.
            outside_huber_m: 0.02,
            penetration_weight: 1.0,
            ..FitConfig::default()
        },
    );
    let after = joint_error_mm(&skeleton, &q, &truth);
    if std::env::var("FIT_DEBUG").is_ok() {
        let a = skeleton.canonical_positions(&skeleton.forward(&q));
        let b = skeleton.canonical_positions(&skeleton.forward(&truth));
        for j in voxtrack_core::CanonicalJoint::ALL {
            eprintln!("{:12} {:.1}", j.name(), (a.get(j) - b.get(j)).norm() * 1000.0);
        }
        for (i, dof) in skeleton.dofs().iter().enumerate() {
            eprintln!("{:20} {:+.3} {:+.3}", dof.name, q[i], truth[i]);
        }
    }
    // Noise-free points still leave shallow valleys (root roll traded against lumbar bend and
    // the legs) where the nearest-capsule assignment flips; the end-to-end figure is what counts.
    assert!(after < 10.0 && after < 0.2 * before, "LM: {before:.1} mm → {after:.1} mm ({report:?})");
    assert!(skeleton.within_limits(&q, 1e-12));

    let mut q = start.clone();
    let report = fit_attraction(&skeleton, &mut q, &points, &AttractionConfig::default());
    let attraction = joint_error_mm(&skeleton, &q, &truth);
    assert!(attraction < before, "attraction: {before:.1} mm → {attraction:.1} mm ({report:?})");
    assert!(skeleton.within_limits(&q, 1e-12));
}

#[test]
fn fast_normal_equations_match_the_reference() {
    use voxtrack_body::{DistanceField, normal_equations, normal_equations_reference};
    let d = BodyDimensions::from_height(1.7);
    let skeleton = human_skeleton(&d).unwrap();
    let mut rng = StdRng::seed_from_u64(11);
    for trial in 0..5 {
        let mut truth = standing_pose(&skeleton, &d, 0.2, -0.1, trial as f64);
        for (value, dof) in truth.iter_mut().zip(skeleton.dofs()).skip(6) {
            *value = dof.clamp(rng.random::<f64>() - 0.5);
        }
        let points = surface_points(&skeleton, &truth, &mut rng, 60);
        let mut field = DistanceField::new(Point3::new(-1.5, -1.5, 0.0), 0.05, [60, 60, 46]);
        field.rebuild(points.iter().copied());
        let mut q = truth.clone();
        for v in q.iter_mut().skip(3) {
            *v += 0.05 * (rng.random::<f64>() - 0.5);
        }
        skeleton.clamp(&mut q);
        let frames = skeleton.forward(&q);
        let config = FitConfig::default();
        let (a, ga) = normal_equations(&skeleton, &frames, &q, &truth, &points, Some(&field), &config);
        let (b, gb) =
            normal_equations_reference(&skeleton, &frames, &q, &truth, &points, Some(&field), &config);
        let scale = b.amax().max(1e-12);
        assert!((&a - &b).amax() / scale < 1e-9, "normal matrices differ by {}", (&a - &b).amax());
        assert!((&ga - &gb).amax() / gb.amax().max(1e-12) < 1e-9, "gradients differ");
    }
}

proptest::proptest! {
    #[test]
    fn fast_nearest_capsule_matches_the_reference(
        seed in 0u64..1000,
        px in -1.0..1.0f64, py in -1.0..1.0f64, pz in 0.0..2.0f64,
    ) {
        use voxtrack_body::{Capsules, nearest_capsule};
        let d = BodyDimensions::from_height(1.7);
        let skeleton = human_skeleton(&d).unwrap();
        let mut rng = StdRng::seed_from_u64(seed);
        let mut q = standing_pose(&skeleton, &d, 0.0, 0.0, rng.random::<f64>() * 6.0);
        for (value, dof) in q.iter_mut().zip(skeleton.dofs()).skip(6) {
            *value = dof.clamp(rng.random::<f64>() - 0.5);
        }
        let frames = skeleton.forward(&q);
        let segments: Vec<_> = skeleton.bones().iter().map(|b| skeleton.bone_segment(&frames, b)).collect();
        let p = Point3::new(px, py, pz);
        let fast = Capsules::new(skeleton.bones(), &segments).nearest(&p).unwrap();
        let plain = nearest_capsule(skeleton.bones(), &segments, &p).unwrap();
        proptest::prop_assert!((fast.2 - plain.2).abs() < 1e-12);
        proptest::prop_assert!(nalgebra::distance(&fast.1, &plain.1) < 1e-9 || fast.0 != plain.0);
    }
}
