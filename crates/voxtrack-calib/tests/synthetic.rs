//! Calibration recovers known synthetic cameras.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use voxtrack_calib::{CalibError, IntrinsicsConfig, calibrate_intrinsics};

#[test]
fn intrinsics_from_noisy_corners() {
    let camera = common::camera();
    let board = common::board();
    let poses = common::board_poses(&camera, &board, 20, 7);
    let views = common::views(&camera, &board, &poses, 0.1, 8);
    let calib = calibrate_intrinsics(&board, &views, 644, 486, &IntrinsicsConfig::default()).unwrap();
    let k = calib.intrinsics;
    let truth = camera.intrinsics;
    println!("{k:?} {:?} rms {}", calib.distortion, calib.rms_px);
    assert!((k.fx_px / truth.fx_px - 1.0).abs() < 0.005, "fx {}", k.fx_px);
    assert!((k.fy_px / truth.fy_px - 1.0).abs() < 0.005, "fy {}", k.fy_px);
    assert!((k.cx_px - truth.cx_px).abs() < 2.0, "cx {}", k.cx_px);
    assert!((k.cy_px - truth.cy_px).abs() < 2.0, "cy {}", k.cy_px);
    assert!(calib.rms_px < 0.15, "rms {}", calib.rms_px);
    assert_eq!(calib.views_rejected(), 0);
}

#[test]
fn a_bad_view_is_rejected() {
    let camera = common::camera();
    let board = common::board();
    let poses = common::board_poses(&camera, &board, 12, 3);
    let mut views = common::views(&camera, &board, &poses, 0.1, 4);
    // Swap two corners of one view: a mis-ordered detection.
    views[5].corners_px.swap(0, 9);
    let calib = calibrate_intrinsics(&board, &views, 644, 486, &IntrinsicsConfig::default()).unwrap();
    assert!(calib.views[5].rejected, "{:?}", calib.views.iter().map(|v| v.rms_px).collect::<Vec<_>>());
    assert_eq!(calib.views_rejected(), 1);
    assert!(calib.rms_px < 0.15);
}

#[test]
fn partial_views_calibrate_and_an_outlier_corner_is_dropped() {
    let camera = common::camera();
    let board = common::board();
    let poses = common::board_poses(&camera, &board, 12, 3);
    let mut views = common::views(&camera, &board, &poses, 0.1, 4);
    // Views 0–5 lose a block of corners (glare); view 7 has one corner 3 px off (a view far worse than
    // the others is rejected whole instead, see a_bad_view_is_rejected).
    for (i, v) in views.iter_mut().enumerate().take(6) {
        let keep: Vec<bool> = (0..v.corners_px.len())
            .map(|id| !(id % 8 >= i % 4 && id % 8 < i % 4 + 3 && id / 8 < 3))
            .collect();
        let mut k = keep.iter();
        v.corners_px.retain(|_| *k.next().unwrap());
        let mut k = keep.iter();
        v.corner_ids.retain(|_| *k.next().unwrap());
        assert_eq!(v.corners_px.len(), 48 - 9);
    }
    views[7].corners_px[20].x += 3.0;
    let calib = calibrate_intrinsics(&board, &views, 644, 486, &IntrinsicsConfig::default()).unwrap();
    let (k, t) = (calib.intrinsics, camera.intrinsics);
    assert!((k.fx_px / t.fx_px - 1.0).abs() < 0.005, "fx {}", k.fx_px);
    assert!((k.cx_px - t.cx_px).abs() < 2.0 && (k.cy_px - t.cy_px).abs() < 2.0, "{k:?}");
    assert_eq!(calib.views_rejected(), 0);
    assert_eq!(calib.views[7].corners_used, 47);
    assert_eq!(calib.views[0].corners_used, 39);
    assert!(calib.rms_px < 0.15, "rms {}", calib.rms_px);
}

#[test]
fn corner_indices_out_of_order_are_refused() {
    let camera = common::camera();
    let board = common::board();
    let poses = common::board_poses(&camera, &board, 4, 3);
    let mut views = common::views(&camera, &board, &poses, 0.1, 4);
    views[1].corner_ids.swap(3, 4);
    let err = calibrate_intrinsics(&board, &views, 644, 486, &IntrinsicsConfig::default()).unwrap_err();
    assert!(err.to_string().contains("corner_ids"), "{err}");
}

#[test]
fn a_single_view_is_a_clear_error() {
    let camera = common::camera();
    let board = common::board();
    let poses = common::board_poses(&camera, &board, 1, 5);
    let views = common::views(&camera, &board, &poses, 0.0, 6);
    let err = calibrate_intrinsics(&board, &views, 644, 486, &IntrinsicsConfig::default()).unwrap_err();
    assert!(matches!(err, CalibError::TooFewViews { found: 1, .. }), "{err}");
    assert!(err.to_string().contains("one view"), "{err}");
}

/// Four cameras around a floor board (world: board corner 0, z up), 3–4 m away and 2.5 m up.
fn rig() -> Vec<voxtrack_camera::Camera> {
    let board = common::board();
    let centre = nalgebra::Point3::new(0.4, 0.3, 0.0);
    let base = common::camera();
    [(3.0, 0.5), (-2.5, 2.0), (-2.0, -2.5), (2.5, -2.8)]
        .iter()
        .enumerate()
        .map(|(i, (x, y))| {
            let eye = nalgebra::Point3::new(*x, *y, 2.5);
            let mut c = voxtrack_camera::Camera::look_at(
                format!("cam{}", i + 1),
                644,
                486,
                base.intrinsics,
                &eye,
                &centre,
                &nalgebra::Vector3::z(),
            )
            .unwrap();
            c.distortion = base.distortion;
            let _ = board;
            c
        })
        .collect()
}

fn observe(
    camera: &voxtrack_camera::Camera,
    world_from_board: &nalgebra::Isometry3<f64>,
    seed: u64,
) -> voxtrack_calib::BoardView {
    let board = common::board();
    let pose = camera.camera_from_world * world_from_board;
    let mut v = common::views(camera, &board, &[pose], 0.1, seed).remove(0);
    v.name = format!("{}#{seed}", camera.name);
    v
}

#[test]
fn extrinsics_of_a_static_floor_board() {
    use voxtrack_calib::{CameraObservations, ExtrinsicsConfig, calibrate_extrinsics};
    let board = common::board();
    let cameras = rig();
    let inputs: Vec<CameraObservations> = cameras
        .iter()
        .enumerate()
        .map(|(c, cam)| CameraObservations {
            camera: voxtrack_camera::Camera {
                camera_from_world: nalgebra::Isometry3::identity(),
                ..cam.clone()
            },
            // Ten frames of the same static board, each with its own noise.
            views: (0..10)
                .map(|f| (0, observe(cam, &nalgebra::Isometry3::identity(), (100 * c + f) as u64)))
                .collect(),
            turn_board: false,
        })
        .collect();
    let result = calibrate_extrinsics(&board, &inputs, &ExtrinsicsConfig::default()).unwrap();
    for (fit, truth) in result.cameras.iter().zip(&cameras) {
        let c = nalgebra::Point3::from(nalgebra::Vector3::from(fit.centre_m));
        let err = (c - truth.centre()).norm();
        println!("{} centre error {:.4} m rms {:.3} px", fit.name, err, fit.rms_px);
        assert!(err < 0.01, "{}: {err} m", fit.name);
    }
    assert!(result.rms_px < 0.15);
}

#[test]
fn extrinsics_of_a_moving_board_with_a_turned_camera() {
    use nalgebra::{Isometry3, Vector3};
    use voxtrack_calib::{CameraObservations, ExtrinsicsConfig, calibrate_extrinsics};
    let board = common::board();
    let cameras = rig();
    let boards = [
        Isometry3::identity(),
        Isometry3::new(Vector3::new(0.3, -0.2, 0.0), Vector3::new(0.0, 0.0, 0.4)),
        Isometry3::new(Vector3::new(-0.3, 0.3, 0.1), Vector3::new(0.1, -0.1, -0.5)),
    ];
    let inputs: Vec<CameraObservations> = cameras
        .iter()
        .enumerate()
        .map(|(c, cam)| {
            let views = boards
                .iter()
                .enumerate()
                .map(|(b, wfb)| {
                    let mut v = observe(cam, wfb, (10 * c + b) as u64);
                    // Camera 3's detector picked the opposite corner as the origin.
                    if c == 2 {
                        v.corners_px.reverse();
                    }
                    (b, v)
                })
                .collect();
            CameraObservations {
                camera: voxtrack_camera::Camera { camera_from_world: Isometry3::identity(), ..cam.clone() },
                views,
                turn_board: c == 2,
            }
        })
        .collect();
    let result = calibrate_extrinsics(&board, &inputs, &ExtrinsicsConfig::default()).unwrap();
    for (fit, truth) in result.cameras.iter().zip(&cameras) {
        let c = nalgebra::Point3::from(Vector3::from(fit.centre_m));
        let err = (c - truth.centre()).norm();
        println!("{} centre error {:.4} m rms {:.3} px", fit.name, err, fit.rms_px);
        assert!(err < 0.01, "{}: {err} m", fit.name);
    }
}

/// One view per camera of the board on the floor (world = board frame), with the corners of
/// every other camera listed from the opposite end (the board's 180° symmetry), and no pose
/// given; `seed` offsets each camera's noise seed.
fn board_on_the_floor_half_reversed(
    cameras: &[voxtrack_camera::Camera],
    seed: u64,
) -> Vec<voxtrack_calib::CameraObservations> {
    cameras
        .iter()
        .enumerate()
        .map(|(c, cam)| {
            let mut v = observe(cam, &nalgebra::Isometry3::identity(), seed + c as u64);
            if c % 2 == 1 {
                v.corners_px.reverse();
            }
            voxtrack_calib::CameraObservations {
                camera: voxtrack_camera::Camera {
                    camera_from_world: nalgebra::Isometry3::identity(),
                    ..cam.clone()
                },
                views: vec![(0, v)],
                turn_board: false,
            }
        })
        .collect()
}

#[test]
fn a_reference_rig_resolves_the_board_symmetry() {
    use voxtrack_calib::{ExtrinsicsConfig, calibrate_extrinsics};
    let board = common::board();
    let cameras = rig();
    let inputs = board_on_the_floor_half_reversed(&cameras, 0);
    // A reference 20 cm off is enough to pick the right corner.
    let mut reference = voxtrack_camera::CameraRig::new(cameras.clone());
    for cam in &mut reference.cameras {
        cam.camera_from_world *= nalgebra::Isometry3::translation(0.2, 0.0, 0.0);
    }
    let config = ExtrinsicsConfig { reference: Some(reference) };
    let result = calibrate_extrinsics(&board, &inputs, &config).unwrap();
    for (fit, truth) in result.cameras.iter().zip(&cameras) {
        let c = nalgebra::Point3::from(nalgebra::Vector3::from(fit.centre_m));
        assert!((c - truth.centre()).norm() < 0.02, "{}", fit.name);
    }
    assert_eq!(result.cameras.iter().map(|f| f.turned).collect::<Vec<_>>(), [false, true, false, true]);
}

#[test]
fn a_reference_that_labels_the_board_differently_still_makes_the_cameras_agree() {
    use voxtrack_calib::{ExtrinsicsConfig, calibrate_extrinsics};
    let board = common::board();
    let cameras = rig();
    let inputs = board_on_the_floor_half_reversed(&cameras, 10);
    // The reference's world: origin at another corner of the board, x along its other side
    // (as utrecht's config.xml), so no camera's orientation is simply "nearer" to it.
    let world_from_reference = nalgebra::Isometry3::new(
        nalgebra::Vector3::new(0.8, 0.0, 0.0),
        nalgebra::Vector3::new(0.0, 0.0, std::f64::consts::FRAC_PI_2),
    );
    let mut reference = voxtrack_camera::CameraRig::new(cameras.clone());
    for cam in &mut reference.cameras {
        cam.camera_from_world *= world_from_reference;
    }
    let config = ExtrinsicsConfig { reference: Some(reference) };
    let result = calibrate_extrinsics(&board, &inputs, &config).unwrap();
    // Every pair of cameras as far apart as in truth (consistent orientations).
    let centres: Vec<nalgebra::Point3<f64>> =
        result.cameras.iter().map(|f| nalgebra::Point3::from(nalgebra::Vector3::from(f.centre_m))).collect();
    for i in 0..cameras.len() {
        for j in i + 1..cameras.len() {
            let ours = (centres[i] - centres[j]).norm();
            let truth = (cameras[i].centre() - cameras[j].centre()).norm();
            assert!((ours - truth).abs() < 0.02, "cameras {i}, {j}: {ours} vs {truth}");
        }
    }
    assert!(result.rms_px < 0.5, "rms {}", result.rms_px);
}
