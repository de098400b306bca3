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

/// Issue #10's extrinsics on the real recording: the board lying on the floor is found in
/// every checkerboard.avi frame looked at (in cam1 and cam4 it is ~170×60 px and seen along
/// its diagonal), each camera is posed from it at most 0.3 px RMS with config.xml's
/// intrinsics, and the result is in config.xml's world (the grid symmetry found, centres and
/// orientations near config.xml's).
///
/// Not asserted: the "centres within 5 cm of config.xml's". Measured (every frame,
/// `utrecht_extrinsics` example): 16.4 / 7.4 / 3.4 / 10.4 cm for cam1–4, but config.xml's own
/// poses reproject our corners at 1.69 / 1.28 / 0.94 / 1.94 px RMS where ours fit them at
/// about 0.2 px, with the same intrinsics: the distances are mostly config.xml's error (a
/// student calibration, see SOURCE.txt). So this asserts only what separates a right pose from
/// a wrong one: centres within 25 cm, orientations within 2.5° (the right grid symmetry).
#[test]
fn extrinsics_from_the_floor_board_in_every_camera() {
    use voxtrack_calib::{CameraObservations, ExtrinsicsConfig, calibrate_extrinsics, compare_rigs};
    use voxtrack_camera::{CameraRig, UpAxis, convert_world_up};
    let Some(dir) = data() else { return };
    let board = Board::new(8, 6, 0.115).unwrap();
    let mut inputs = Vec::new();
    let mut references = Vec::new();
    for c in 1..=4 {
        let cam = dir.join(format!("cam{c}"));
        let reference = voxtrack_camera::load_any(cam.join("config.xml")).unwrap().cameras.remove(0);
        let frames = read_inputs(&[cam.join("checkerboard.avi")], 8).unwrap();
        let found = detect_all(&frames, &board, Detector::Ours, &DetectorConfig::default()).unwrap();
        println!("cam{c}: board in {} of {} frames", found.views.len(), found.total());
        assert_eq!(found.views.len(), found.total(), "cam{c}");
        let views = found.views.into_iter().map(|v| (0, v)).collect();
        inputs.push(CameraObservations { camera: reference.clone(), views, turn_board: false });
        references.push(reference);
    }
    let reference = convert_world_up(&CameraRig::new(references), UpAxis::NegZ);
    let config = ExtrinsicsConfig { reference: Some(reference.clone()) };
    let result = calibrate_extrinsics(&board, &inputs, &config).unwrap();
    let cmp = compare_rigs(&result.rig, &reference, &board).unwrap();
    for (fit, c) in result.cameras.iter().zip(&cmp.cameras) {
        println!(
            "{}: rms {:.3} px, centre {:.1} cm from config.xml's, rotation {:.2} deg",
            fit.name,
            fit.rms_px,
            100.0 * c.centre_distance_m,
            c.rotation_difference_deg
        );
        assert!(fit.rms_px < 0.3, "{}: rms {}", fit.name, fit.rms_px);
        assert!(c.centre_distance_m < 0.25 && c.rotation_difference_deg < 2.5, "{c:?}");
    }
    // The cameras sit 3.5–4.7 m from the board, 1.4 m up, in both calibrations.
    for c in &cmp.cameras {
        assert!((c.centre_m[2] - 1.4).abs() < 0.2, "{c:?}");
    }
}
