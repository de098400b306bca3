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
fn a_single_view_is_a_clear_error() {
    let camera = common::camera();
    let board = common::board();
    let poses = common::board_poses(&camera, &board, 1, 5);
    let views = common::views(&camera, &board, &poses, 0.0, 6);
    let err = calibrate_intrinsics(&board, &views, 644, 486, &IntrinsicsConfig::default()).unwrap_err();
    assert!(matches!(err, CalibError::TooFewViews { found: 1, .. }), "{err}");
    assert!(err.to_string().contains("one view"), "{err}");
}
