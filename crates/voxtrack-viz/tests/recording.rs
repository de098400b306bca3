//! Writes `.rrd` recordings of a few synthetic frames (feature `rerun`), and checks that the
//! lean build refuses to record.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use voxtrack::synth::{
    AvatarChoice, RigSpec, SceneRenderer, SynthConfig, clip_track_from_motion, demo_choreography,
};
use voxtrack::{Tracker, TrackerConfig};
#[cfg(feature = "rerun")]
use voxtrack_viz::{FrameLog, VoxelStyle};
use voxtrack_viz::{Recorder, RecorderOptions, StepData, VizError};

/// A small capsule scene (320×240, 4 cameras) and a 64³ tracker that learnt its background.
fn scene(frames: usize) -> (SceneRenderer, Tracker) {
    let config = SynthConfig {
        rig: RigSpec::default().with_image_size(320, 240),
        avatar: AvatarChoice::Capsules,
        frames: Some(frames),
        ..SynthConfig::default()
    };
    let mut renderer =
        SceneRenderer::new(config, clip_track_from_motion(&demo_choreography()).unwrap()).unwrap();
    let mut tracker = Tracker::new(renderer.rig(), TrackerConfig::with_resolution(64).unwrap()).unwrap();
    tracker.learn_background(&renderer.background_plates()).unwrap();
    (renderer, tracker)
}

/// The joints of the tracker's own pose are the state's joints.
#[test]
fn joints_from_pose_reproduces_the_fit() {
    let (mut renderer, mut tracker) = scene(3);
    assert!(voxtrack_viz::joints_from_pose(&tracker, &[0.0; 3]).is_none(), "no model yet");
    for index in 0..3 {
        let frame = renderer.render(index).unwrap();
        let state = tracker.step(&frame.frame_set).unwrap();
        let (Some(joints), Some(q)) = (&state.joints, tracker.pose()) else { continue };
        let again = voxtrack_viz::joints_from_pose(&tracker, q).unwrap();
        assert_eq!(&again, joints);
        assert!(voxtrack_viz::joints_from_pose(&tracker, &q[1..]).is_none(), "short pose");
        return;
    }
    panic!("never tracked in 3 frames");
}

#[cfg(not(feature = "rerun"))]
#[test]
fn without_the_feature_constructors_say_so() {
    let dir = tempfile::tempdir().unwrap();
    let err = Recorder::to_file(dir.path().join("x.rrd")).unwrap_err();
    assert!(matches!(err, VizError::NotBuilt { .. }));
    assert!(err.to_string().contains("built without the rerun feature"), "{err}");
    assert!(matches!(Recorder::viewer(), Err(VizError::NotBuilt { .. })));
    assert!(!dir.path().join("x.rrd").exists());
    // The plain data is gathered all the same.
    let (mut renderer, mut tracker) = scene(1);
    let frame = renderer.render(0).unwrap();
    let state = tracker.step(&frame.frame_set).unwrap();
    let data = StepData::from_tracker(&tracker, &frame.frame_set, &state, &RecorderOptions::default());
    assert_eq!(data.frame_log().masks.len(), renderer.rig().len());
    assert!(!data.voxels.is_empty());
}

#[cfg(feature = "rerun")]
#[test]
fn records_synthetic_frames_to_an_rrd_file() {
    const FRAMES: usize = 4;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("synthetic.rrd");
    let (mut renderer, mut tracker) = scene(FRAMES);
    let rig = renderer.rig().clone();
    let mut recorder = Recorder::to_file(&path).unwrap();
    recorder.log_rig(&rig).unwrap();
    let grid = tracker.config().grid;
    let (min, max) = (grid.min_m(), grid.max_m());
    recorder.log_workspace([min.x, min.y, min.z], [max.x, max.y, max.z]).unwrap();
    let mut voxels_logged = 0;
    for index in 0..FRAMES {
        let frame = renderer.render(index).unwrap();
        let state = tracker.step(&frame.frame_set).unwrap();
        let data = StepData::from_tracker(&tracker, &frame.frame_set, &state, recorder.options());
        voxels_logged += data.voxels.len();
        let log = FrameLog {
            predicted_joints: Some(&frame.truth), // a second skeleton, as the filter's prediction
            label: Some(if index < 2 { "walk" } else { "wave" }),
            ..data.frame_log()
        };
        recorder.log_frame(&log).unwrap();
    }
    recorder.finish().unwrap();
    assert!(voxels_logged > 0, "the hull was empty in every frame");
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(&bytes[..4], b"RRF2", "not an rrd file");
    // 4 cameras × 4 frames of 320×240 JPEGs alone are well over this.
    assert!(bytes.len() > 50_000, "{} bytes", bytes.len());
}

#[cfg(feature = "rerun")]
#[test]
fn log_step_with_raw_images_and_boxes() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("raw.rrd");
    let (mut renderer, mut tracker) = scene(2);
    let options =
        RecorderOptions { jpeg_quality: None, voxels: VoxelStyle::Boxes, ..RecorderOptions::default() };
    let mut recorder = Recorder::to_file_with(&path, options).unwrap();
    // No rig logged: cameras are named cam0…, and no 2D blobs are drawn.
    for index in 0..2 {
        let frame = renderer.render(index).unwrap();
        let state = tracker.step(&frame.frame_set).unwrap();
        recorder.log_step(&tracker, &frame.frame_set, &state).unwrap();
    }
    recorder.flush().unwrap();
    drop(recorder);
    let raw_bytes = 2 * 4 * 320 * 240 * 3;
    let size = std::fs::metadata(&path).unwrap().len() as usize;
    assert!(size > raw_bytes / 4, "{size} bytes for {raw_bytes} bytes of raw images");
}

#[cfg(feature = "rerun")]
#[test]
fn an_unwritable_path_is_an_error() {
    let err = Recorder::to_file("/nonexistent-dir/x/y.rrd").unwrap_err();
    assert!(matches!(err, VizError::File { .. }), "{err}");
}
