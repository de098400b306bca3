//! Triangulation: exact recovery on random rigs, the error at 0.5 px noise, weights, and
//! refusals of degenerate input.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::{Point2, Point3, Vector3};
use proptest::prelude::*;
use rand::{Rng, SeedableRng, rngs::StdRng};
use rand_distr::{Distribution, Normal};
use voxtrack_camera::{
    Camera, CameraError, CameraRig, Distortion, Intrinsics, Observation, triangulate, triangulate_dlt,
    triangulate_weighted,
};
use voxtrack_core::CameraId;

/// Exact projections must give the point back to this, metres.
const EXACT_TOLERANCE_M: f64 = 1e-6;

/// `count` cameras on a ring of `radius_m` at height `height_m`, looking at (0, 0, 1).
fn ring(count: usize, radius_m: f64, height_m: f64, focal_px: f64, width: u32, height: u32) -> CameraRig {
    let k = Intrinsics {
        fx_px: focal_px,
        fy_px: focal_px,
        cx_px: (f64::from(width) - 1.0) / 2.0,
        cy_px: (f64::from(height) - 1.0) / 2.0,
        skew_px: 0.0,
    };
    let cameras = (0..count)
        .map(|i| {
            let a = std::f64::consts::TAU * i as f64 / count as f64;
            let eye = Point3::new(radius_m * a.cos(), radius_m * a.sin(), height_m);
            Camera::look_at(
                format!("cam{i:02}"),
                width,
                height,
                k,
                &eye,
                &Point3::new(0.0, 0.0, 1.0),
                &Vector3::z(),
            )
            .unwrap()
        })
        .collect();
    CameraRig::new(cameras)
}

/// A random rig: 2–8 cameras 2–6 m from the workspace, random intrinsics and mild-to-strong
/// barrel distortion.
fn random_rig(rng: &mut StdRng) -> CameraRig {
    let count = rng.random_range(2..=8);
    let cameras = (0..count)
        .map(|i| {
            let a = rng.random_range(0.0..std::f64::consts::TAU);
            let r = rng.random_range(2.0..6.0);
            let eye = Point3::new(r * a.cos(), r * a.sin(), rng.random_range(0.3..3.5));
            let target = Point3::new(
                rng.random_range(-0.3..0.3),
                rng.random_range(-0.3..0.3),
                rng.random_range(0.5..1.5),
            );
            let focal = rng.random_range(300.0..1500.0);
            let (width, height) = (rng.random_range(320..1920), rng.random_range(240..1080));
            let k = Intrinsics {
                fx_px: focal,
                fy_px: focal * rng.random_range(0.98..1.02),
                cx_px: f64::from(width) / 2.0 + rng.random_range(-20.0..20.0),
                cy_px: f64::from(height) / 2.0 + rng.random_range(-20.0..20.0),
                skew_px: 0.0,
            };
            let mut camera =
                Camera::look_at(format!("c{i}"), width, height, k, &eye, &target, &Vector3::z()).unwrap();
            camera.distortion = Distortion {
                k1: rng.random_range(-0.35..0.05),
                k2: rng.random_range(-0.05..0.2),
                p1: rng.random_range(-1e-3..1e-3),
                p2: rng.random_range(-1e-3..1e-3),
                k3: rng.random_range(-0.05..0.0),
            };
            camera
        })
        .collect();
    CameraRig::new(cameras)
}

/// The point's exact projections in the cameras that see it (inside the image, and inside
/// the lens model's one-to-one region).
fn exact_observations(rig: &CameraRig, point: &Point3<f64>) -> Vec<(CameraId, Point2<f64>)> {
    rig.cameras
        .iter()
        .enumerate()
        .filter_map(|(i, c)| {
            let pixel = c.project(point)?;
            (c.contains(&pixel) && c.try_unproject(&pixel).is_some()).then_some((CameraId(i), pixel))
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn random_points_on_random_rigs_are_recovered_exactly(seed in any::<u64>()) {
        let mut rng = StdRng::seed_from_u64(seed);
        let rig = random_rig(&mut rng);
        let point = Point3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(0.0..2.0));
        let observations = exact_observations(&rig, &point);
        prop_assume!(observations.len() >= 2);
        let t = triangulate(&rig, &observations).unwrap();
        prop_assert!((t.point - point).norm() < EXACT_TOLERANCE_M, "error {} m", (t.point - point).norm());
        prop_assert!(t.rms_px < 1e-6);
        prop_assert_eq!(t.residuals_px.len(), observations.len());
    }

    /// Reference check: without distortion, the plain linear DLT already recovers exact
    /// points, and the refinement agrees with it.
    #[test]
    fn dlt_alone_is_exact_without_distortion(seed in any::<u64>()) {
        let mut rng = StdRng::seed_from_u64(seed);
        let mut rig = random_rig(&mut rng);
        for c in &mut rig.cameras {
            c.distortion = Distortion::default();
        }
        let point = Point3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(0.0..2.0));
        let observations = exact_observations(&rig, &point);
        prop_assume!(observations.len() >= 2);
        let weighted: Vec<Observation> = observations.iter().map(|(c, p)| Observation::new(*c, *p)).collect();
        let dlt = triangulate_dlt(&rig, &weighted).unwrap();
        let refined = triangulate(&rig, &observations).unwrap();
        prop_assert!((dlt - point).norm() < 1e-8);
        prop_assert!((refined.point - dlt).norm() < 1e-8);
    }
}

/// 3D error statistics at a given pixel noise on the 4-camera ring.
fn noise_experiment(noise_px: f64, points: usize, seed: u64) -> (f64, f64, f64, f64) {
    let rig = ring(4, 3.5, 2.0, 500.0, 640, 480);
    let mut rng = StdRng::seed_from_u64(seed);
    let noise = Normal::new(0.0, noise_px).unwrap();
    let (mut refined_errors, mut dlt_errors) = (Vec::new(), Vec::new());
    while refined_errors.len() < points {
        let point =
            Point3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(0.0..2.0));
        let observations = exact_observations(&rig, &point);
        if observations.len() < rig.len() {
            continue; // only points all four cameras see
        }
        let noisy: Vec<Observation> = observations
            .iter()
            .map(|(c, p)| {
                Observation::new(*c, Point2::new(p.x + noise.sample(&mut rng), p.y + noise.sample(&mut rng)))
            })
            .collect();
        refined_errors.push((triangulate_weighted(&rig, &noisy).unwrap().point - point).norm());
        dlt_errors.push((triangulate_dlt(&rig, &noisy).unwrap() - point).norm());
    }
    let stats = |mut e: Vec<f64>| {
        e.sort_by(f64::total_cmp);
        let mean = e.iter().sum::<f64>() / e.len() as f64;
        let p95 = e[(0.95 * (e.len() - 1) as f64).round() as usize];
        (mean, p95)
    };
    let (mean, p95) = stats(refined_errors);
    let (dlt_mean, dlt_p95) = stats(dlt_errors);
    (mean, p95, dlt_mean, dlt_p95)
}

/// The figure: run with
/// `cargo test -p voxtrack-camera --test triangulation noise -- --nocapture`.
#[test]
fn noise_half_pixel_on_a_four_camera_ring() {
    let points = 2000;
    let (mean, p95, dlt_mean, dlt_p95) = noise_experiment(0.5, points, 7);
    println!(
        "0.5 px noise, 4 cameras on a 3.5 m ring (2 m high), f = 500 px, 640x480, {points} points in \
         [-1,1]x[-1,1]x[0,2] m seen by all four: 3D error mean {:.2} mm, 95th percentile {:.2} mm \
         (DLT alone: mean {:.2} mm, p95 {:.2} mm)",
        mean * 1e3,
        p95 * 1e3,
        dlt_mean * 1e3,
        dlt_p95 * 1e3
    );
    // Loose sanity bounds (σ·depth/f ≈ 0.5 · 3.5 / 500 = 3.5 mm per ray).
    assert!(mean < 5e-3 && p95 < 1e-2);
    assert!(mean <= dlt_mean * 1.05);
}

#[test]
fn a_down_weighted_outlier_barely_moves_the_point() {
    let rig = ring(4, 3.5, 2.0, 500.0, 640, 480);
    let point = Point3::new(0.2, -0.3, 1.1);
    let mut observations: Vec<Observation> =
        exact_observations(&rig, &point).iter().map(|(c, p)| Observation::new(*c, *p)).collect();
    observations[0].pixel.x += 30.0;
    let equal = triangulate_weighted(&rig, &observations).unwrap();
    observations[0].weight = 1e-6;
    let down = triangulate_weighted(&rig, &observations).unwrap();
    assert!((equal.point - point).norm() > 1e-2, "the outlier moves an unweighted fit");
    assert!((down.point - point).norm() < 1e-4, "down-weighted: {}", (down.point - point).norm());
    assert!(down.residuals_px[0] > 29.0 && down.residuals_px[1] < 1e-3);
}

#[test]
fn refuses_bad_observations() {
    let rig = ring(4, 3.5, 2.0, 500.0, 640, 480);
    let p = Point2::new(320.0, 240.0);
    assert!(matches!(triangulate(&rig, &[]), Err(CameraError::TooFewViews { views: 0 })));
    assert!(matches!(
        triangulate(&rig, &[(CameraId(1), p), (CameraId(1), p)]),
        Err(CameraError::TooFewViews { views: 1 })
    ));
    let e = triangulate(&rig, &[(CameraId(0), p), (CameraId(9), p)]).unwrap_err();
    assert!(matches!(e, CameraError::UnknownCamera { index: 1, camera: 9, rig_len: 4 }), "{e}");
    let e = triangulate(&rig, &[(CameraId(0), Point2::new(f64::NAN, 1.0)), (CameraId(1), p)]).unwrap_err();
    assert!(matches!(e, CameraError::InvalidObservation { index: 0, .. }), "{e}");
    let zero_weight =
        [Observation { weight: 0.0, ..Observation::new(CameraId(0), p) }, Observation::new(CameraId(1), p)];
    assert!(matches!(triangulate_weighted(&rig, &zero_weight), Err(CameraError::InvalidObservation { .. })));
    println!("{e}");
}

#[test]
fn parallel_rays_are_degenerate() {
    // Two cameras side by side looking the same way, both seeing their principal point.
    let k = Intrinsics { fx_px: 500.0, fy_px: 500.0, cx_px: 320.0, cy_px: 240.0, skew_px: 0.0 };
    let a = Camera::look_at(
        "a",
        640,
        480,
        k,
        &Point3::new(0.0, 0.0, 1.0),
        &Point3::new(0.0, 5.0, 1.0),
        &Vector3::z(),
    );
    let b = Camera::look_at(
        "b",
        640,
        480,
        k,
        &Point3::new(1.0, 0.0, 1.0),
        &Point3::new(1.0, 5.0, 1.0),
        &Vector3::z(),
    );
    let rig = CameraRig::new(vec![a.unwrap(), b.unwrap()]);
    let centre = Point2::new(320.0, 240.0);
    let e = triangulate(&rig, &[(CameraId(0), centre), (CameraId(1), centre)]).unwrap_err();
    assert!(matches!(e, CameraError::Degenerate { .. }), "{e}");
}
