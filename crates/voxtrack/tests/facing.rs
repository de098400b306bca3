//! The front/back watch of [`TrackerConfig::face_check`]: a model turned round while tracking
//! (facing backwards fits the voxels as well as facing forwards) is turned back by the skin the
//! views see around its head. Needs the MakeHuman mesh under `../shared` (capsules have no
//! face): skipped with a message when it is missing.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use voxtrack::synth::{AvatarChoice, RigSpec, SceneRenderer, SynthConfig, clip_track_from_motion};
use voxtrack::{Tracker, TrackerConfig};

/// Frames tracked before the model is turned round, and after.
const BEFORE: usize = 4;
const AFTER: usize = 10;

/// Heading difference in radians, in [0, π].
fn angle_between(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(std::f64::consts::TAU);
    d.min(std::f64::consts::TAU - d)
}

/// Tracks the embedded choreography with a reference tracker and a second one whose model is
/// turned by half a turn after [`BEFORE`] frames; returns the second one's heading error
/// against the reference after [`AFTER`] more frames.
fn heading_error_after_turn(face_check: bool) -> Option<f64> {
    let mesh = voxtrack::synth::default_makehuman_dir();
    if !mesh.is_dir() {
        eprintln!("skipped: the MakeHuman mesh is missing ({})", mesh.display());
        return None;
    }
    let synth = SynthConfig {
        rig: RigSpec { width_px: 320, height_px: 240, ..RigSpec::default() },
        avatar: AvatarChoice::Mesh(mesh),
        frames: Some(BEFORE + AFTER),
        ..SynthConfig::default()
    };
    let motion = voxtrack::synth::demo_choreography();
    let mut renderer = SceneRenderer::new(synth, clip_track_from_motion(&motion).unwrap()).unwrap();
    let config = TrackerConfig { face_check, ..TrackerConfig::with_resolution(96).unwrap() };
    let mut reference = Tracker::new(renderer.rig(), config.clone()).unwrap();
    let mut turned = Tracker::new(renderer.rig(), config).unwrap();
    for tracker in [&mut reference, &mut turned] {
        tracker.learn_background(&renderer.background_plates()).unwrap();
    }
    let mut frame = renderer.blank_frame();
    for k in 0..renderer.frame_count() {
        renderer.render_into(k, &mut frame).unwrap();
        reference.step(&frame.frame_set).unwrap();
        turned.step(&frame.frame_set).unwrap();
        if k + 1 == BEFORE {
            let mut q = turned.pose().expect("tracked before the turn").to_vec();
            q[3] += std::f64::consts::PI;
            turned.set_subject(turned.skeleton().unwrap().clone(), q);
        }
    }
    let (a, b) = (reference.pose().expect("reference tracked"), turned.pose().expect("turned tracked"));
    Some(angle_between(a[3], b[3]))
}

#[test]
fn a_model_facing_backwards_is_turned_back() {
    let Some(with_watch) = heading_error_after_turn(true) else { return };
    assert!(with_watch < 0.5, "heading still {with_watch:.2} rad from the reference's");
    // Without the watch nothing turns it back: the test can fail.
    let without = heading_error_after_turn(false).unwrap();
    assert!(without > 2.0, "turned back without the face check ({without:.2} rad)");
}
