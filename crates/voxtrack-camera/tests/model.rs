//! The camera model: project / unproject round trips with the real (strong) utrecht lens
//! distortions, analytic Jacobians against finite differences, `look_at`, the projection matrix.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::{Isometry3, Point2, Point3, Translation3, UnitQuaternion, Vector2, Vector3};
use proptest::prelude::*;
use voxtrack_camera::{Camera, Distortion, Intrinsics};

/// The four utrecht-4cam cameras' K and distortion (`camN/config.xml`), 644×486.
const UTRECHT: [([f64; 4], [f64; 5]); 4] = [
    (
        [486.520051765886, 487.74480353983347, 335.9807450675072, 228.6658528023526],
        [
            -0.36491489942628114,
            0.1812198965472627,
            -6.701829328307362e-5,
            4.936832499178645e-5,
            -0.04933601187120767,
        ],
    ),
    (
        [483.23720045198803, 485.142466152476, 327.8763433915335, 230.61857934616],
        [
            -0.3693953952376598,
            0.19489586883326132,
            0.0005376915430282829,
            0.0005518888238096709,
            -0.05692930055807215,
        ],
    ),
    (
        [491.06644131706406, 489.47929876261117, 321.1814377585266, 233.3176466670932],
        [
            -0.3597991744995604,
            0.16693669530691663,
            0.0010490030597962705,
            1.3585260668629347e-5,
            -0.04141355477205033,
        ],
    ),
    (
        [489.91576854394134, 492.14623895404424, 344.54150188979247, 242.33797541469846],
        [
            -0.38059487374237605,
            0.23148045445473472,
            -0.0006084722773217803,
            -0.0006465165404076358,
            -0.09309775777810511,
        ],
    ),
];

/// Round trips must close to this, pixels.
const ROUND_TRIP_TOLERANCE_PX: f64 = 1e-6;

fn utrecht_camera(index: usize) -> Camera {
    let ([fx_px, fy_px, cx_px, cy_px], d) = UTRECHT[index];
    Camera {
        name: format!("cam{}", index + 1),
        width: 644,
        height: 486,
        intrinsics: Intrinsics { fx_px, fy_px, cx_px, cy_px, skew_px: 0.0 },
        distortion: Distortion::from_array(d),
        camera_from_world: Isometry3::from_parts(
            Translation3::new(0.1, -0.2, 3.0),
            UnitQuaternion::from_euler_angles(0.3, -0.2, 0.1),
        ),
    }
}

/// pixel → ray → point 2.7 m along it → pixel; `None` where the pixel lies past the lens
/// model's fold (no undistorted point exists).
fn pixel_round_trip_px(camera: &Camera, pixel: &Point2<f64>) -> Option<f64> {
    let ray = camera.try_unproject(pixel)?;
    let point = camera.world_from_camera() * Point3::from(ray * 2.7);
    Some((camera.project(&point)? - pixel).norm())
}

#[test]
fn every_pixel_of_every_utrecht_camera_round_trips() {
    for index in 0..UTRECHT.len() {
        let camera = utrecht_camera(index);
        let (mut worst, mut past_fold, mut total) = (0.0_f64, 0usize, 0usize);
        for y in 0..camera.height {
            for x in 0..camera.width {
                total += 1;
                match pixel_round_trip_px(&camera, &Point2::new(f64::from(x), f64::from(y))) {
                    Some(e) => worst = worst.max(e),
                    None => past_fold += 1,
                }
            }
        }
        let fraction = past_fold as f64 / total as f64;
        println!(
            "{}: max round trip {worst:.2e} px over {} pixels; {past_fold} corner pixels ({:.3}%) past the lens fold",
            camera.name,
            total - past_fold,
            100.0 * fraction
        );
        assert!(worst < ROUND_TRIP_TOLERANCE_PX, "{}: {worst} px", camera.name);
        // Only the extreme corners of cam4 (under 1 %) lie past the fold.
        assert!(fraction < 0.01, "{}: {fraction}", camera.name);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    /// pixel → ray → pixel over the whole image.
    #[test]
    fn pixel_ray_pixel(index in 0usize..4, x in -0.5f64..643.5, y in -0.5f64..485.5) {
        let camera = utrecht_camera(index);
        if let Some(e) = pixel_round_trip_px(&camera, &Point2::new(x, y)) {
            prop_assert!(e < ROUND_TRIP_TOLERANCE_PX, "{e} px");
        }
    }

    /// ray → pixel → ray for rays that land in the image: the same ray comes back (so the
    /// undistortion finds the physical root, not the one past the fold).
    #[test]
    fn ray_pixel_ray(index in 0usize..4, nx in -1.2f64..1.2, ny in -0.9f64..0.9) {
        let camera = utrecht_camera(index);
        let ray = Vector3::new(nx, ny, 1.0).normalize();
        let point = camera.world_from_camera() * Point3::from(ray * 3.3);
        let past_fold = nx * nx + ny * ny > camera.distortion.fold_radius2();
        let projected = camera.project_checked(&point);
        prop_assert_eq!(projected.is_none(), past_fold, "project_checked must refuse exactly the rays past the fold");
        if let Some(pixel) = projected.filter(|p| camera.contains(p)) {
            let back = camera.try_unproject(&pixel).unwrap();
            let back_pixel = camera.project(&(camera.world_from_camera() * Point3::from(back * 3.3))).unwrap();
            prop_assert!((back - ray).norm() < 1e-9, "ray {ray} came back as {back}");
            prop_assert!((back_pixel - pixel).norm() < ROUND_TRIP_TOLERANCE_PX);
        }
    }

    /// `undistort` inverts `distort` for the utrecht lenses inside their fold.
    #[test]
    fn undistort_inverts_distort(index in 0usize..4, x in -1.0f64..1.0, y in -0.8f64..0.8) {
        let d = utrecht_camera(index).distortion;
        let p = Vector2::new(x, y);
        prop_assume!(p.norm() < 1.1);
        prop_assert!((d.undistort(d.distort(p)) - p).norm() < 1e-12);
        prop_assert!(d.try_undistort(d.distort(p)).is_some());
    }

    /// Distortion Jacobian against central differences.
    #[test]
    fn distortion_jacobian_matches_finite_differences(index in 0usize..4, x in -1.0f64..1.0, y in -0.8f64..0.8) {
        let d = utrecht_camera(index).distortion;
        let p = Vector2::new(x, y);
        let h = 1e-6;
        let j = d.jacobian(p);
        for c in 0..2 {
            let mut dp = Vector2::zeros();
            dp[c] = h;
            let numeric = (d.distort(p + dp) - d.distort(p - dp)) / (2.0 * h);
            for r in 0..2 {
                prop_assert!((j[(r, c)] - numeric[r]).abs() < 1e-6, "J[{r}][{c}] = {} vs {}", j[(r, c)], numeric[r]);
            }
        }
    }

    /// d pixel / d world point against central differences.
    #[test]
    fn projection_jacobian_matches_finite_differences(
        index in 0usize..4, x in -0.5f64..0.5, y in -0.5f64..0.5, z in -0.5f64..0.5
    ) {
        let camera = utrecht_camera(index);
        let point = camera.world_from_camera() * Point3::new(x, y, 3.0 + z);
        let (pixel, j) = camera.project_with_jacobian(&point).unwrap();
        prop_assert!((pixel - camera.project(&point).unwrap()).norm() < 1e-9);
        let h = 1e-6;
        for c in 0..3 {
            let mut dp = Vector3::zeros();
            dp[c] = h;
            let numeric = (camera.project(&(point + dp)).unwrap() - camera.project(&(point - dp)).unwrap()) / (2.0 * h);
            for r in 0..2 {
                let tolerance = 1e-5 * (1.0 + numeric[r].abs());
                prop_assert!((j[(r, c)] - numeric[r]).abs() < tolerance, "J[{r}][{c}] = {} vs {}", j[(r, c)], numeric[r]);
            }
        }
    }
}

#[test]
fn look_at_puts_the_target_at_the_principal_point_with_up_up() {
    let k = Intrinsics { fx_px: 500.0, fy_px: 500.0, cx_px: 319.5, cy_px: 239.5, skew_px: 0.0 };
    let eye = Point3::new(3.5, 0.4, 2.0);
    let target = Point3::new(0.0, 0.0, 1.0);
    let camera = Camera::look_at("c", 640, 480, k, &eye, &target, &Vector3::z()).unwrap();
    assert!((camera.centre() - eye).norm() < 1e-12);
    let centre_pixel = camera.project(&target).unwrap();
    assert!((centre_pixel - Point2::new(319.5, 239.5)).norm() < 1e-9);
    let above = camera.project(&Point3::new(0.0, 0.0, 1.5)).unwrap();
    assert!(above.y < centre_pixel.y, "up must appear up in the image");
    let rotation = camera.camera_from_world.rotation.to_rotation_matrix();
    assert!((rotation.matrix().determinant() - 1.0).abs() < 1e-12);
    assert!(Camera::look_at("c", 640, 480, k, &eye, &eye, &Vector3::z()).is_none());
    assert!(Camera::look_at("c", 640, 480, k, &eye, &Point3::new(3.5, 0.4, 0.0), &Vector3::z()).is_none());
}

#[test]
fn projection_matrix_agrees_with_project_without_distortion() {
    let mut camera = utrecht_camera(2);
    camera.distortion = Distortion::default();
    camera.intrinsics.skew_px = 0.7;
    let p = camera.projection_matrix();
    let point = camera.world_from_camera() * Point3::new(0.3, -0.2, 2.5);
    let h = p * point.to_homogeneous();
    let from_matrix = Point2::new(h.x / h.z, h.y / h.z);
    assert!((from_matrix - camera.project(&point).unwrap()).norm() < 1e-9);
}

#[test]
fn points_past_the_lens_fold_wrap_in_project_and_are_refused_by_project_checked() {
    let camera = utrecht_camera(3); // cam4: folds at r ≈ 1.15
    let fold_r = camera.distortion.fold_radius2().sqrt();
    println!("utrecht cam4 lens fold at undistorted r = {fold_r:.4} (normalized)");
    assert!((1.14..1.16).contains(&fold_r), "{fold_r}");
    assert!(Distortion::default().fold_radius2().is_infinite());
    let at = |r: f64| camera.world_from_camera() * Point3::new(r * 2.0, 0.0, 2.0);
    assert!(camera.project_checked(&at(0.99 * fold_r)).is_some());
    assert!(camera.project_checked(&at(1.01 * fold_r)).is_none());
    // 55° off axis (the image's half-width is 35°): `project` wraps it into the image,
    // `project_checked` refuses it.
    let far = at(-1.45);
    assert!(camera.contains(&camera.project(&far).unwrap()));
    assert!(camera.project_checked(&far).is_none());
}

#[test]
fn rig_find_and_display() {
    let rig = voxtrack_camera::CameraRig::new((0..4).map(utrecht_camera).collect());
    let (id, camera) = rig.find("cam3").unwrap();
    assert_eq!(id, voxtrack_core::CameraId(2));
    assert!(rig.find("cam9").is_none());
    let line = camera.to_string();
    println!("{line}");
    assert!(line.starts_with("cam3 644x486 f=(491.07, 489.48) px"), "{line}");
}
