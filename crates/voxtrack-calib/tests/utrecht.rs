//! The real utrecht-4cam intrinsics frames (skipped when ../shared/data is missing).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use voxtrack_calib::{
    Board, Detector, DetectorConfig, IntrinsicsConfig, calibrate_intrinsics, detect_all, read_inputs,
};

fn data() -> Option<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/multiview/utrecht-4cam");
    if dir.is_dir() {
        Some(dir)
    } else {
        println!("skipped: ../shared/data missing");
        None
    }
}

#[test]
fn cam3_intrinsics_match_the_student_calibration() {
    let Some(dir) = data() else { return };
    let board = Board::new(8, 6, 0.115).unwrap();
    let frames = read_inputs(&[dir.join("cam3/intrinsics_frames")], 1).unwrap();
    // Boards partly washed out by glare count (the CLI's default for intrinsics).
    let config = DetectorConfig { min_corner_fraction: 0.5, ..DetectorConfig::default() };
    let found = detect_all(&frames, &board, Detector::Ours, &config).unwrap();
    let calib = calibrate_intrinsics(
        &board,
        &found.views,
        found.width_px,
        found.height_px,
        &IntrinsicsConfig::default(),
    )
    .unwrap();
    let student = voxtrack_camera::load_any(dir.join("cam3/config.xml")).unwrap().cameras.remove(0);
    let k = calib.intrinsics;
    println!("found {}/{} rms {:.3} {k:?}", found.views.len(), found.total(), calib.rms_px);
    // Issue #10: a board in at least 90 % of the frames, every view kept at most 0.5 px.
    assert!(found.views.len() * 10 >= found.total() * 9, "{} of {}", found.views.len(), found.total());
    assert!(calib.rms_px <= 0.5);
    let worst = calib.views.iter().filter(|v| !v.rejected).map(|v| v.rms_px).fold(0.0, f64::max);
    assert!(worst <= 0.5, "worst view kept {worst} px");
    assert!((k.fx_px / student.intrinsics.fx_px - 1.0).abs() < 0.03);
    assert!((k.fy_px / student.intrinsics.fy_px - 1.0).abs() < 0.03);
}

#[test]
fn frames_without_a_board_are_refused() {
    let Some(dir) = data() else { return };
    let board = Board::new(8, 6, 0.115).unwrap();
    // An intrinsics frame searched for a board of the wrong size finds nothing.
    let frames = read_inputs(&[dir.join("cam3/intrinsics_frames/frame_3.jpg")], 1).unwrap();
    let wrong = Board::new(9, 6, 0.115).unwrap();
    let found = detect_all(&frames, &wrong, Detector::Ours, &DetectorConfig::default()).unwrap();
    assert!(found.views.is_empty());
    let _ = board;
}
