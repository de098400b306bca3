//! Issue #11 items 3 and 4 on tiny scenes (the figures come from `examples/robustness.rs`):
//! a failing camera is detected, excluded and taken back; a subject who leaves the workspace
//! is reported lost with no joints, and found again after coming back; what the export writes
//! for lost frames.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::io::Cursor;
use voxtrack::health::DEFAULT_RECOVER_FRAMES;
use voxtrack::robustness::{
    FailureConfig, FailureKind, LeaveConfig, SceneOptions, leave_and_reenter_clip, run_camera_failures,
    run_leave_reenter,
};
use voxtrack::synth::{clip_track_from_motion, demo_choreography};
use voxtrack::{Tracker, TrackerConfig};
use voxtrack_core::{Mask, Timestamp};
use voxtrack_export::{CsvWriter, ExportFrame, TrackJsonWriter};

/// Small views and a coarse grid keep the test fast in the dev profile.
fn tiny_scene() -> SceneOptions {
    SceneOptions { cameras: 4, width_px: 320, height_px: 240, resolution: 64, seed: 3 }
}

#[test]
fn each_camera_failure_is_detected_excluded_and_taken_back() {
    let clip = clip_track_from_motion(&demo_choreography()).unwrap();
    let config = FailureConfig {
        scene: tiny_scene(),
        seconds: 2.5,
        fps: Some(30.0),
        camera: 2,
        start_s: 1.0,
        duration_s: 0.5,
        kinds: FailureKind::ALL.to_vec(),
    };
    let report = run_camera_failures(clip, &config).unwrap();
    assert_eq!(report.healthy_false_alarm_frames, 0, "no camera fails in the healthy run");
    for r in &report.results {
        let window = r.window.1 - r.window.0;
        assert_eq!(window, 15);
        assert_eq!(r.detected_frames, window, "{:?}: every failing frame detected", r.kind);
        // Good again at the window's end; carving after the hysteresis.
        assert_eq!(r.recovery_frames, Some(DEFAULT_RECOVER_FRAMES - 1), "{:?}", r.kind);
        assert_eq!(r.false_alarm_frames, 0, "{:?}", r.kind);
        println!(
            "{:?}: window MPJPE {:?} mm (healthy {:?}), lost {} (healthy {})",
            r.kind,
            r.window_failing.mpjpe_mm,
            r.window_healthy.mpjpe_mm,
            r.window_failing.lost_frames,
            r.window_healthy.lost_frames
        );
    }
}

#[test]
fn failure_after_the_clip_is_an_error_naming_the_field() {
    // A clip shorter than the failure's start (CMU 131_01 is 8.3 s, the default start 10 s)
    // once panicked on a slice index.
    let clip = clip_track_from_motion(&demo_choreography()).unwrap();
    let late = FailureConfig { scene: tiny_scene(), seconds: 1.0, start_s: 10.0, ..FailureConfig::default() };
    let err = run_camera_failures(clip.clone(), &late).unwrap_err().to_string();
    assert!(err.contains("start_s") && err.contains("10"), "{err}");
    let empty = FailureConfig { scene: tiny_scene(), seconds: 1.0, start_s: 0.5, duration_s: 0.0, ..late };
    let err = run_camera_failures(clip, &empty).unwrap_err().to_string();
    assert!(err.contains("duration_s"), "{err}");
}

#[test]
fn leaving_subject_is_lost_with_no_joints_and_found_again() {
    let source = clip_track_from_motion(&demo_choreography()).unwrap();
    let leave = LeaveConfig {
        inside_before_s: 1.5,
        speed_m_s: 2.0,
        distance_m: 3.0,
        direction_rad: 0.0,
        outside_s: 0.5,
        inside_after_s: 2.0,
    };
    let clip = leave_and_reenter_clip(&source, &leave);
    let report = run_leave_reenter(clip, &tiny_scene()).unwrap();
    println!("{report:?}");
    assert!(report.outside_frames >= 10, "the subject is outside for a while: {}", report.outside_frames);
    assert_eq!(report.outside_false_output, 0, "no joints while outside");
    assert_eq!(report.outside_lost, report.outside_frames, "reported lost while outside");
    let latency = report.reinit_latency_frames.expect("found again after re-entry");
    assert!(latency as f64 <= report.fps, "re-initialized within 1 s of re-entry: {latency} frames");
}

/// A lost frame (nobody in the workspace) has no joints, and the export writes it as such.
#[test]
fn lost_frames_export_as_empty() {
    let rig = voxtrack::synth::RigSpec { width_px: 80, height_px: 60, ..Default::default() }.build().unwrap();
    let mut tracker = Tracker::new(&rig, TrackerConfig::with_resolution(32).unwrap()).unwrap();
    let masks: Vec<Mask> =
        rig.cameras.iter().map(|c| Mask::new(c.width as usize, c.height as usize)).collect();
    let state = tracker.step_masks(0, Timestamp::from_secs(0.0), &masks).unwrap();
    assert!(state.lost && state.joints.is_none() && state.pose.is_none());
    let frame = ExportFrame { index: 0, time_s: 0.0, lost: state.lost, joints: state.joints };
    let mut json = TrackJsonWriter::new(Cursor::new(Vec::new()), "track.json", 30.0, None).unwrap();
    json.write_frame(&frame).unwrap();
    let text = String::from_utf8(json.into_inner().into_inner()).unwrap();
    let parsed: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(parsed["frames"][0]["positions"], serde_json::Value::Null, "{text}");
    let mut csv = CsvWriter::new(Cursor::new(Vec::new()), "joints.csv").unwrap();
    csv.write_frame(&frame).unwrap();
    let text = String::from_utf8(csv.into_inner().into_inner()).unwrap();
    let row = text.lines().nth(1).unwrap();
    let fields: Vec<&str> = row.split(',').collect();
    assert!(fields.len() > 10);
    assert!(fields.iter().skip(3).all(|f| f.is_empty()), "joint fields empty: {row}");
}
