//! The detector on rendered boards: corners match the true projections; the whole path
//! (render → detect → calibrate) recovers the camera.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use voxtrack_calib::{BoardView, DetectorConfig, IntrinsicsConfig, calibrate_intrinsics, detect_board};

#[test]
fn rendered_boards_are_detected_and_calibrate() {
    let camera = common::camera();
    let board = common::board();
    let poses = common::board_poses(&camera, &board, 10, 21);
    let mut views = Vec::new();
    let mut errors = Vec::new();
    for (i, pose) in poses.iter().enumerate() {
        let image = common::render(&camera, &board, pose, i as u64);
        let Some(corners) = detect_board(&image, &board, &DetectorConfig::default()) else {
            continue;
        };
        let truth = common::true_corners(&camera, &board, pose);
        // Either the truth's order or its 180° turn (the board is symmetric).
        let direct: f64 = corners.iter().zip(&truth).map(|(a, b)| (a - b).norm()).sum();
        let turned: f64 = corners.iter().zip(truth.iter().rev()).map(|(a, b)| (a - b).norm()).sum();
        let n = corners.len() as f64;
        errors.push(direct.min(turned) / n);
        views.push(BoardView { name: format!("render{i}"), corners_px: corners });
    }
    println!("found {}/{}, mean corner error per view {errors:.3?} px", views.len(), poses.len());
    assert!(views.len() >= 9, "found {}", views.len());
    assert!(errors.iter().all(|e| *e < 0.15), "{errors:?}");
    let calib =
        calibrate_intrinsics(&board, &views, camera.width, camera.height, &IntrinsicsConfig::default())
            .unwrap();
    let (k, t) = (calib.intrinsics, camera.intrinsics);
    println!("{k:?} rms {:.3}", calib.rms_px);
    assert!((k.fx_px / t.fx_px - 1.0).abs() < 0.005, "fx {}", k.fx_px);
    assert!((k.fy_px / t.fy_px - 1.0).abs() < 0.005, "fy {}", k.fy_px);
    assert!((k.cx_px - t.cx_px).abs() < 2.0 && (k.cy_px - t.cy_px).abs() < 2.0, "{k:?}");
}

#[test]
fn an_image_without_a_board_gives_none() {
    let camera = common::camera();
    let image = image::GrayImage::from_fn(camera.width, camera.height, |x, y| {
        image::Luma([((x * 7 + y * 3) % 256) as u8])
    });
    assert!(detect_board(&image, &common::board(), &DetectorConfig::default()).is_none());
}

#[test]
fn a_wrong_board_size_gives_none() {
    let camera = common::camera();
    let board = common::board();
    let poses = common::board_poses(&camera, &board, 1, 2);
    let image = common::render(&camera, &board, &poses[0], 0);
    let wrong = voxtrack_calib::Board::new(7, 6, 0.115).unwrap();
    assert!(detect_board(&image, &board, &DetectorConfig::default()).is_some());
    assert!(detect_board(&image, &wrong, &DetectorConfig::default()).is_none());
}

#[test]
fn a_small_floor_board_is_found_by_its_black_squares() {
    use nalgebra::{Point3, Vector3};
    // A board on the floor 4.5 m away seen from 1.4 m up, like the utrecht checkerboard.avi.
    let board = common::board();
    let base = common::camera();
    let centre = Point3::new(0.4, 0.3, 0.0);
    let camera = voxtrack_camera::Camera::look_at(
        "floor",
        644,
        486,
        base.intrinsics,
        &Point3::new(4.3, 1.2, 1.4),
        &Point3::new(0.4, 0.3, 0.6),
        &Vector3::z(),
    )
    .unwrap();
    let camera = voxtrack_camera::Camera { distortion: base.distortion, ..camera };
    let pose = camera.camera_from_world;
    let _ = centre;
    let image = common::render(&camera, &board, &pose, 3);
    if std::env::var_os("CALIB_SAVE").is_some() {
        image.save("/tmp/floor_render.png").unwrap();
    }
    let corners = voxtrack_calib::detect_board_blobs(&image, &board).expect("board found");
    let truth = common::true_corners(&camera, &board, &pose);
    let direct: f64 = corners.iter().zip(&truth).map(|(a, b)| (a - b).norm()).sum();
    let turned: f64 = corners.iter().zip(truth.iter().rev()).map(|(a, b)| (a - b).norm()).sum();
    let mean = direct.min(turned) / corners.len() as f64;
    println!("blob corners: mean error {mean:.3} px");
    assert!(mean < 0.3, "{mean}");
}
