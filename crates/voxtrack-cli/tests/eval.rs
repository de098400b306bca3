//! `voxtrack eval` end to end: truth vs a copy perturbed by a known error.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::{Point3, Vector3};
use std::process::Command;
use voxtrack_core::JointPositions;
use voxtrack_mocap::{Track, TrackFrame};

fn truth_track(frames: usize) -> Track {
    let frames = (0..frames)
        .map(|index| {
            let mut joints = JointPositions::zeros();
            for (j, p) in joints.positions.iter_mut().enumerate() {
                *p = Point3::new(0.01 * index as f64, 0.1 * j as f64, 0.05 * j as f64 + 0.2);
            }
            TrackFrame { index, time_s: index as f64 / 30.0, lost: false, positions: Some(joints) }
        })
        .collect();
    Track { fps: 30.0, tracker_fps: None, source: Some("test".into()), frames }
}

#[test]
fn eval_reports_a_known_error() {
    let dir = tempfile::tempdir().unwrap();
    let truth_dir = dir.path().join("dataset");
    let track_dir = dir.path().join("out");
    std::fs::create_dir_all(&truth_dir).unwrap();
    std::fs::create_dir_all(&track_dir).unwrap();
    let truth = truth_track(20);
    truth.write(truth_dir.join("truth.json")).unwrap();
    let mut track = truth.clone();
    track.tracker_fps = Some(75.0);
    for frame in &mut track.frames {
        let positions = frame.positions.as_mut().unwrap();
        for (j, p) in positions.positions.iter_mut().enumerate() {
            // 30 mm in a direction that varies per joint.
            let angle = j as f64;
            *p += Vector3::new(angle.cos(), angle.sin(), 0.0) * 0.030;
        }
    }
    // Frame 19 is 200 mm off everywhere: lost. Frame 18 is missing: lost.
    for p in track.frames[19].positions.as_mut().unwrap().positions.iter_mut() {
        *p += Vector3::new(0.0, 0.0, 0.2);
    }
    track.frames[18].positions = None;
    track.frames[18].lost = true;
    track.write(track_dir.join("track.json")).unwrap();

    let output = Command::new(env!("CARGO_BIN_EXE_voxtrack"))
        .args(["eval", "--truth"])
        .arg(&truth_dir)
        .arg("--track")
        .arg(&track_dir)
        .arg("--json")
        .output()
        .unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let report: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(report["frames"], 20);
    assert_eq!(report["lost_frames"], 2);
    assert_eq!(report["fps"], 75.0);
    let per_joint = report["per_joint_mm"].as_object().unwrap();
    assert_eq!(per_joint.len(), 16);
    // 18 frames at exactly 30 mm, one at |(30 mm horizontal, 200 mm up)|; frame 18 has no output.
    let far_mm = (30.0f64 * 30.0 + 200.0 * 200.0).sqrt();
    let expected_mm = (18.0 * 30.0 + far_mm) / 19.0;
    assert!((report["mpjpe_mm"].as_f64().unwrap() - expected_mm).abs() < 1e-6, "{report}");
    assert!((report["pck50"].as_f64().unwrap() - 18.0 / 19.0).abs() < 1e-9);
    assert!((report["pck100"].as_f64().unwrap() - 18.0 / 19.0).abs() < 1e-9);
    for (name, value) in per_joint {
        assert!((value.as_f64().unwrap() - expected_mm).abs() < 1e-6, "{name}: {value}");
    }
}

#[test]
fn eval_of_a_missing_file_fails_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let output = Command::new(env!("CARGO_BIN_EXE_voxtrack"))
        .args(["eval", "--truth"])
        .arg(dir.path())
        .arg("--track")
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("truth.json"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}
