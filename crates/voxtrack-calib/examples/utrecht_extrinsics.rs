//! Extrinsics of the four utrecht-4cam cameras from `camN/checkerboard.avi` (the board lying on
//! the floor), compared with the student calibration in `camN/config.xml`: per camera the
//! frames with the board found, the reprojection RMS, the distance between our camera centre
//! and config.xml's, the angle between the two orientations, and — to tell which side is off —
//! the RMS of config.xml's own calibration reprojecting our corners.
//!
//! `cargo run --release -p voxtrack-calib --example utrecht_extrinsics [--every K]
//! [--own-intrinsics] [--explain] [--write-rig FILE] [CAM...]`
//!
//! - `--every K`: every K-th frame of each video (default 1: all 126);
//! - `--own-intrinsics`: intrinsics calibrated here from `camN/intrinsics_frames` (the CLI's
//!   defaults) instead of config.xml's;
//! - `--write-rig FILE`: writes our cameras, in config.xml's world turned z up, to FILE
//!   (`calibration.toml`), e.g. for `voxtrack hull` beside the manifest's config.xml;
//! - `--explain`: per camera, config.xml's reprojection error at the board's four outer
//!   corners and at the inner ones, how much larger its board is in the image than ours and
//!   how far its middle is shifted, and where the camera lands when its pose is fitted to
//!   inner corners interpolated linearly between our four outer ones (a manual calibration
//!   that clicks the four corners and interpolates, as the course's assignment suggests).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use voxtrack_calib::{
    Board, CameraObservations, Detector, DetectorConfig, ExtrinsicsConfig, IntrinsicsConfig,
    calibrate_extrinsics, calibrate_intrinsics, compare_rigs, detect_all, read_inputs,
};
use voxtrack_camera::{CameraRig, UpAxis, convert_world_up, load_any};

fn main() {
    let data = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/multiview/utrecht-4cam");
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let mut every = 1;
    if let Some(i) = args.iter().position(|a| a == "--every") {
        every = args[i + 1].parse().unwrap();
        args.drain(i..i + 2);
    }
    let own = args.iter().any(|a| a == "--own-intrinsics");
    let explain = args.iter().any(|a| a == "--explain");
    let mut write_to = None;
    if let Some(i) = args.iter().position(|a| a == "--write-rig") {
        write_to = Some(PathBuf::from(&args[i + 1]));
        args.drain(i..i + 2);
    }
    args.retain(|a| a != "--own-intrinsics" && a != "--explain");
    let cams = if args.is_empty() { (1..=4).map(|c| format!("cam{c}")).collect() } else { args };
    let board = Board::new(8, 6, 0.115).unwrap();

    let mut inputs = Vec::new();
    let mut references = Vec::new();
    let mut frames_of = Vec::new();
    for cam in &cams {
        let dir = data.join(cam);
        let reference = load_any(dir.join("config.xml")).unwrap().cameras.remove(0);
        let mut camera = reference.clone();
        if own {
            let frames = read_inputs(&[dir.join("intrinsics_frames")], 1).unwrap();
            let config = DetectorConfig { min_corner_fraction: 0.5, ..DetectorConfig::default() };
            let found = detect_all(&frames, &board, Detector::Ours, &config).unwrap();
            let (w, h) = (found.width_px, found.height_px);
            let c = calibrate_intrinsics(&board, &found.views, w, h, &IntrinsicsConfig::default()).unwrap();
            camera.intrinsics = c.intrinsics;
            camera.distortion = c.distortion;
        }
        let frames = read_inputs(&[dir.join("checkerboard.avi")], every).unwrap();
        let found = detect_all(&frames, &board, Detector::Ours, &DetectorConfig::default()).unwrap();
        println!("{cam}: board found in {} of {} frames", found.views.len(), found.total());
        frames_of.push((cam.clone(), found.views.len(), found.total()));
        references.push(reference);
        if !found.views.is_empty() {
            let views = found.views.into_iter().map(|v| (0, v)).collect();
            inputs.push(CameraObservations { camera, views, turn_board: false });
        }
    }
    let reference = convert_world_up(&CameraRig::new(references), UpAxis::NegZ);
    let config = ExtrinsicsConfig { reference: Some(reference.clone()) };
    let result = calibrate_extrinsics(&board, &inputs, &config).unwrap();
    let cmp = compare_rigs(&result.rig, &reference, &board).unwrap();
    println!(
        "intrinsics: {}; config.xml's world is ours turned by {} quarter turns{}, origin at our corner {}",
        if own { "ours (intrinsics_frames)" } else { "config.xml's" },
        cmp.quarter_turns,
        if cmp.z_flipped { ", z flipped" } else { "" },
        cmp.origin_corner
    );
    if let Some(path) = &write_to {
        // Our cameras in config.xml's world (turned z up), for a like-for-like comparison.
        let mut rig = result.rig.clone();
        for camera in &mut rig.cameras {
            camera.camera_from_world *= cmp.reference_from_ours.inverse();
        }
        voxtrack_camera::write_rig(path, &rig).unwrap();
        println!("wrote {}", path.display());
    }
    for ((fit, c), input) in result.cameras.iter().zip(&cmp.cameras).zip(&inputs) {
        let (_, found, total) = frames_of.iter().find(|(n, ..)| *n == fit.name).unwrap();
        // config.xml's camera (its intrinsics and pose) on our corners, the board placed in its
        // world by the symmetry the comparison chose.
        let theirs = reference.find(&fit.name).unwrap().1;
        let (mut sq, mut n) = (0.0, 0usize);
        let object = board.object_points();
        // The static board's corners averaged over the views, in the world's order (a camera
        // whose board was turned sees corner i as n − 1 − i; views are complete).
        let mut mean = vec![nalgebra::Vector2::zeros(); object.len()];
        for (_, view) in &input.views {
            let corners: Vec<_> = if fit.turned {
                view.corners_px.iter().rev().copied().collect()
            } else {
                view.corners_px.clone()
            };
            for ((o, p), m) in object.iter().zip(&corners).zip(&mut mean) {
                *m += p.coords / input.views.len() as f64;
                if let Some(q) = theirs.project(&(cmp.reference_from_ours * o)) {
                    sq += (q - p).norm_squared();
                    n += 1;
                }
            }
        }
        if explain {
            explain_camera(&board, &input.camera, theirs, &cmp, &mean);
        }
        println!(
            "{}: board in {found}/{total} frames, rms {:.3} px, centre {:.1} cm from config.xml's, \
             rotation {:.2} deg; config.xml on our corners: rms {:.2} px{}",
            fit.name,
            fit.rms_px,
            100.0 * c.centre_distance_m,
            c.rotation_difference_deg,
            (sq / n.max(1) as f64).sqrt(),
            if fit.turned { " (board turned)" } else { "" }
        );
    }
}

/// See `--explain` in the module docs; `mean_px`: our corners averaged over the views, in the
/// world's corner order.
fn explain_camera(
    board: &Board,
    camera: &voxtrack_camera::Camera,
    theirs: &voxtrack_camera::Camera,
    cmp: &voxtrack_calib::RigComparison,
    mean_px: &[nalgebra::Vector2<f64>],
) {
    let object = board.object_points();
    let (c, r) = (board.cols, board.rows);
    let outer = [0, c - 1, (r - 1) * c, r * c - 1];
    let (mut outer_err, mut inner_err) = (0.0, 0.0);
    for (i, (o, m)) in object.iter().zip(mean_px).enumerate() {
        let e = theirs.project(&(cmp.reference_from_ours * o)).map_or(f64::NAN, |q| (q.coords - m).norm());
        if outer.contains(&i) {
            outer_err += e / 4.0;
        } else {
            inner_err += e / (object.len() - 4) as f64;
        }
    }
    // config.xml's board against ours: its size (RMS distance of the corners from their mean)
    // and where its middle lies.
    let projected: Vec<nalgebra::Vector2<f64>> = object
        .iter()
        .filter_map(|o| theirs.project(&(cmp.reference_from_ours * o)).map(|q| q.coords))
        .collect();
    let spread = |v: &[nalgebra::Vector2<f64>]| {
        let mean = v.iter().sum::<nalgebra::Vector2<f64>>() / v.len() as f64;
        (mean, (v.iter().map(|p| (p - mean).norm_squared()).sum::<f64>() / v.len() as f64).sqrt())
    };
    let ((ours_mid, ours_size), (their_mid, their_size)) = (spread(mean_px), spread(&projected));
    // Inner corners interpolated bilinearly between the four outer ones.
    let [p00, p10, p01, p11] = outer.map(|i| mean_px[i]);
    let interpolated: Vec<nalgebra::Point2<f64>> = (0..r)
        .flat_map(|row| (0..c).map(move |col| (row, col)))
        .map(|(row, col)| {
            let (u, v) = (col as f64 / (c - 1) as f64, row as f64 / (r - 1) as f64);
            nalgebra::Point2::from(
                p00 * (1.0 - u) * (1.0 - v) + p10 * u * (1.0 - v) + p01 * (1.0 - u) * v + p11 * u * v,
            )
        })
        .collect();
    let interpolation_px =
        interpolated.iter().zip(mean_px).map(|(a, m)| (a.coords - m).norm()).fold(0.0, f64::max);
    let pose = voxtrack_calib::board_pose(camera, board, &interpolated).unwrap();
    let centre = cmp.reference_from_ours * (pose.inverse() * nalgebra::Point3::origin());
    println!(
        "  {}: config.xml's error at the 4 outer corners {:.2} px, at the inner {:.2} px; its board \
         {:+.2} % larger than ours, middle shifted ({:+.2}, {:+.2}) px; linear interpolation between \
         our 4 outer corners moves inner ones by up to {:.2} px and puts the camera {:.1} cm from \
         config.xml's centre",
        camera.name,
        outer_err,
        inner_err,
        100.0 * (their_size / ours_size - 1.0),
        their_mid.x - ours_mid.x,
        their_mid.y - ours_mid.y,
        interpolation_px,
        100.0 * (centre - theirs.centre()).norm()
    );
}
