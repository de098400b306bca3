//! Segment lengths from the data in the tracking loop ([`TrackerConfig::shape`]): on the
//! embedded choreography drawn with capsules (no files needed), the tracker collects its
//! frames, re-sizes the body once and keeps tracking on it; without the option the body stays
//! as the initialization sized it.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use voxtrack::body::ShapeConfig;
use voxtrack::synth::{AvatarChoice, RigSpec, SceneRenderer, SynthConfig, clip_track_from_motion};
use voxtrack::{Tracker, TrackerConfig};

/// Tracks the first `frames` frames; returns the tracker and the frames with output.
fn track(shape: Option<ShapeConfig>, frames: usize) -> (Tracker, usize) {
    let motion = voxtrack::synth::demo_choreography();
    let synth = SynthConfig {
        rig: RigSpec { width_px: 320, height_px: 240, ..RigSpec::default() },
        avatar: AvatarChoice::Capsules,
        frames: Some(frames),
        ..SynthConfig::default()
    };
    let mut renderer = SceneRenderer::new(synth, clip_track_from_motion(&motion).unwrap()).unwrap();
    let config = TrackerConfig { shape, ..TrackerConfig::with_resolution(64).unwrap() };
    let mut tracker = Tracker::new(renderer.rig(), config).unwrap();
    tracker.learn_background(&renderer.background_plates()).unwrap();
    let mut frame = renderer.blank_frame();
    let mut with_output = 0;
    for k in 0..renderer.frame_count() {
        renderer.render_into(k, &mut frame).unwrap();
        let state = tracker.step(&frame.frame_set).unwrap();
        if let (Some(q), Some(skeleton)) = (&state.pose, tracker.skeleton()) {
            assert!(skeleton.within_limits(q, 1e-9), "frame {k}: pose outside the limits");
            with_output += 1;
        }
    }
    (tracker, with_output)
}

#[test]
fn the_body_is_resized_once_enough_frames_are_seen() {
    // Coarse voxels (64³): accept every tracked frame.
    let shape = ShapeConfig {
        frames: 4,
        spacing: 2,
        min_inlier_fraction: 0.0,
        max_mean_distance_m: 1.0,
        ..ShapeConfig::default()
    };
    let (tracker, with_output) = track(Some(shape), 24);
    assert!(tracker.shape_estimated(), "no estimate after 24 frames");
    assert_eq!(with_output, 24);
    let d = tracker.dimensions().copied().unwrap();
    let stature = voxtrack::body::BodyDimensions::from_height(d.height_m());
    // Re-sized, and within the bounds relative to a proportional body of about that height.
    assert_ne!(d, stature);
    for (got, proportional) in [(d.upper_arm_m, stature.upper_arm_m), (d.thigh_m, stature.thigh_m)] {
        assert!((0.7..1.4).contains(&(got / proportional)), "{got} vs {proportional}");
    }

    let (plain, _) = track(None, 12);
    assert!(!plain.shape_estimated());
}
