//! The detector on rendered boards: corners match the true projections; the whole path
//! (render → detect → calibrate) recovers the camera.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use voxtrack_calib::{
    BoardView, DetectorConfig, IntrinsicsConfig, calibrate_intrinsics, detect_board, detect_board_corners,
};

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
        views.push(BoardView::complete(format!("render{i}"), corners));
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

/// Adds a saturated glare blob (a Gaussian of `radius_px` on top of the image) at `centre`.
fn glare(image: &mut image::GrayImage, centre: nalgebra::Point2<f64>, radius_px: f64) {
    for (x, y, p) in image.enumerate_pixels_mut() {
        let d2 = (f64::from(x) - centre.x).powi(2) + (f64::from(y) - centre.y).powi(2);
        let v = f64::from(p.0[0]) + 400.0 * (-d2 / (2.0 * radius_px * radius_px)).exp();
        p.0[0] = v.min(255.0) as u8;
    }
}

#[test]
fn a_board_under_glare_is_found_with_its_corners_indexed() {
    let camera = common::camera();
    let board = common::board();
    let poses = common::board_poses(&camera, &board, 6, 31);
    let partial = DetectorConfig { min_corner_fraction: 0.5, ..DetectorConfig::default() };
    let mut found_partial = 0;
    for (i, pose) in poses.iter().enumerate() {
        let truth = common::true_corners(&camera, &board, pose);
        let mut image = common::render(&camera, &board, pose, 40 + i as u64);
        // Over an inner corner, so that its neighbours wash out too.
        let spacing = (truth[10] - truth[11]).norm();
        glare(&mut image, truth[board.cols + 2], 0.8 * spacing);
        let Some(corners) = detect_board_corners(&image, &board, &partial) else { continue };
        assert!(corners.corners_px.len() >= 24, "view {i}: {} corners", corners.corners_px.len());
        // Every corner at its true index (or all at the 180° turn's).
        let n = truth.len();
        let err = |turn: bool| -> f64 {
            corners
                .corner_ids
                .iter()
                .zip(&corners.corners_px)
                .map(|(&id, p)| (p - truth[if turn { n - 1 - id } else { id }]).norm())
                .fold(0.0, f64::max)
        };
        let worst = err(false).min(err(true));
        println!("view {i}: {} corners, worst error {worst:.3} px", corners.corners_px.len());
        assert!(worst < 0.5, "view {i}: worst corner error {worst} px");
        if !corners.is_complete(&board) {
            found_partial += 1;
            assert!(detect_board(&image, &board, &DetectorConfig::default()).is_none_or(|c| c.len() == n));
        }
    }
    assert!(found_partial >= 3, "{found_partial} partial boards");
}

/// Gaussian blur of `sigma_px` (separable, clamped borders), as a video's optics and
/// compression blur a small board.
fn blurred(image: &image::GrayImage, sigma_px: f32) -> image::GrayImage {
    image::imageops::blur(image, sigma_px)
}

/// A board on the floor 4 m away seen from 1.4 m up along its diagonal (the utrecht cam1 and
/// cam4 views of checkerboard.avi: squares 5–6 px across one way, 10–12 px the other), blurred:
/// every corner is found near its true projection, and the camera is posed from them within
/// the 5 cm.
#[test]
fn an_oblique_floor_board_seen_along_its_diagonal_is_found_and_poses_the_camera() {
    use nalgebra::{Point3, Vector3};
    let board = common::board();
    let base = common::camera();
    for (i, eye) in [Point3::new(3.6, -1.7, 1.4), Point3::new(3.6, 3.5, 1.4)].iter().enumerate() {
        let camera = voxtrack_camera::Camera::look_at(
            "floor",
            644,
            486,
            base.intrinsics,
            eye,
            &Point3::new(0.4, 0.3, 0.4),
            &Vector3::z(),
        )
        .unwrap();
        let camera = voxtrack_camera::Camera { distortion: base.distortion, ..camera };
        let pose = camera.camera_from_world;
        let image = blurred(&common::render(&camera, &board, &pose, 7 + i as u64), 1.0);
        if std::env::var_os("CALIB_SAVE").is_some() {
            image.save(format!("/tmp/oblique_render{i}.png")).unwrap();
        }
        let corners = detect_board(&image, &board, &DetectorConfig::default()).expect("board found");
        let truth = common::true_corners(&camera, &board, &pose);
        let turn = corners.iter().zip(truth.iter().rev()).map(|(a, b)| (a - b).norm()).sum::<f64>()
            < corners.iter().zip(&truth).map(|(a, b)| (a - b).norm()).sum::<f64>();
        let errors: Vec<f64> = corners
            .iter()
            .enumerate()
            .map(|(k, p)| (p - truth[if turn { truth.len() - 1 - k } else { k }]).norm())
            .collect();
        let mean = errors.iter().sum::<f64>() / errors.len() as f64;
        let worst = errors.iter().copied().fold(0.0, f64::max);
        let ordered: Vec<_> = if turn { corners.iter().rev().copied().collect() } else { corners.clone() };
        let found = voxtrack_calib::board_pose(&camera, &board, &ordered).unwrap();
        let centre_error = (found.inverse() * Point3::origin() - pose.inverse() * Point3::origin()).norm();
        println!(
            "view {i}: corner error mean {mean:.3} px, worst {worst:.3} px; centre off by {centre_error:.4} m"
        );
        assert!(mean < 0.2 && worst < 1.0, "view {i}: mean {mean} worst {worst}");
        assert!(centre_error < 0.05, "view {i}: centre off by {centre_error} m");
    }
}
