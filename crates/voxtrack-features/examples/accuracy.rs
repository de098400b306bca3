//! 3D accuracy of the skin-colour features on a rendered clip.
//!
//! `cargo run --release -p voxtrack-features --example accuracy -- CLIP.bvh SECONDS`
//! (`CLIP` = `demo` for the built-in choreography).
//!
//! Truth is used in two places only, both standing in for the tracker's initialized body
//! model: (1) the skin model is learned from frame 0's mask pixels around the projected
//! truth head; (2) frame 0's predictions are the truth head and hand centres. From frame 1
//! on, predictions are the previous frames' 3D features (constant velocity; the last known
//! position while a feature is lost). Errors are against the truth head joint and the
//! truth hand centre = wrist + 0.08 m along elbow → wrist.

use std::error::Error;
use std::time::Instant;

use nalgebra::{Matrix3, Point3, Vector3};
use voxtrack_core::{CanonicalJoint, JointPositions};
use voxtrack_features::{
    FeatureConfig, FeatureTracker, HAND_SKIN_OFFSET_ALONG_FOREARM_M, HEAD_SKIN_OFFSET_M, Predicted3d,
    SkinModel, sample_pixels_in_disc,
};
use voxtrack_mocap::Motion;
use voxtrack_synth::{SceneRenderer, SynthConfig, clip_track_from_motion, demo_choreography};

/// Hand centre beyond the wrist along the forearm, metres.
const HAND_OFFSET_M: f64 = 0.08;
/// Radius of the skin sample disc around the projected head, metres.
const SAMPLE_RADIUS_M: f64 = 0.10;

fn hand_centre(truth: &JointPositions, elbow: CanonicalJoint, wrist: CanonicalJoint) -> Point3<f64> {
    let (e, w) = (truth.get(elbow), truth.get(wrist));
    let d = w - e;
    if d.norm() > 1e-9 { w + d.normalize() * HAND_OFFSET_M } else { w }
}

fn truth_features(truth: &JointPositions) -> [Point3<f64>; 3] {
    [
        truth.get(CanonicalJoint::Head),
        hand_centre(truth, CanonicalJoint::LElbow, CanonicalJoint::LWrist),
        hand_centre(truth, CanonicalJoint::RElbow, CanonicalJoint::RWrist),
    ]
}

/// The body frame (columns forward, left, up) of feature `f`: the head frame (up = neck →
/// head, left = right → left shoulder made orthogonal) or a hand's (up = elbow → wrist, left
/// as for the head).
fn body_frame(truth: &JointPositions, f: usize) -> Matrix3<f64> {
    let (from, to) = match f {
        0 => (CanonicalJoint::Neck, CanonicalJoint::Head),
        1 => (CanonicalJoint::LElbow, CanonicalJoint::LWrist),
        _ => (CanonicalJoint::RElbow, CanonicalJoint::RWrist),
    };
    let up = (truth.get(to) - truth.get(from)).try_normalize(1e-9).unwrap_or_else(Vector3::z);
    let across = truth.get(CanonicalJoint::LShoulder) - truth.get(CanonicalJoint::RShoulder);
    let left = (across - up * across.dot(&up)).try_normalize(1e-9).unwrap_or_else(Vector3::x);
    Matrix3::from_columns(&[left.cross(&up), left, up])
}

/// Where the features sit on this avatar: [`HEAD_SKIN_OFFSET_M`] in the head frame from the
/// head joint, and the wrist + [`HAND_SKIN_OFFSET_ALONG_FOREARM_M`] along elbow → wrist.
fn skin_points(truth: &JointPositions) -> [Point3<f64>; 3] {
    let o = HEAD_SKIN_OFFSET_M;
    let hand = |elbow, wrist| {
        let (e, w): (Point3<f64>, Point3<f64>) = (truth.get(elbow), truth.get(wrist));
        w + (w - e).try_normalize(1e-9).unwrap_or_else(Vector3::zeros) * HAND_SKIN_OFFSET_ALONG_FOREARM_M
    };
    [
        {
            let offset: Vector3<f64> = body_frame(truth, 0) * Vector3::new(o[0], o[1], o[2]);
            truth.get(CanonicalJoint::Head) + offset
        },
        hand(CanonicalJoint::LElbow, CanonicalJoint::LWrist),
        hand(CanonicalJoint::RElbow, CanonicalJoint::RWrist),
    ]
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() - 1) as f64 * q).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

fn main() -> Result<(), Box<dyn Error>> {
    let args: Vec<String> = std::env::args().collect();
    let clip = args.get(1).map_or("demo", String::as_str);
    let seconds: f64 = args.get(2).map_or(Ok(10.0), |s| s.parse())?;
    let motion = if clip == "demo" { demo_choreography() } else { Motion::from_bvh_file(clip)? };
    let mut renderer = SceneRenderer::new(SynthConfig::default(), clip_track_from_motion(&motion)?)?;
    for w in renderer.warnings() {
        eprintln!("warning: {w}");
    }
    let frames = renderer.frame_count().min((seconds * renderer.fps()).round() as usize);
    let rig = renderer.rig().clone();
    let mut tracker = FeatureTracker::new(rig.clone(), FeatureConfig::default());

    let mut frame = renderer.blank_frame();
    let mut errors: [Vec<f64>; 3] = Default::default();
    let mut views_used = [0usize; 3];
    // Mean signed error in the body frames of `body_frame` (forward, left, up), mm, and the
    // error against the skin-centred points of `skin_points`.
    let mut bias = [Vector3::<f64>::zeros(); 3];
    let mut skin_errors: [Vec<f64>; 3] = Default::default();
    let mut last: [Option<Point3<f64>>; 3] = [None; 3];
    let mut velocity: [Option<nalgebra::Vector3<f64>>; 3] = [None; 3];
    let mut total_secs = 0.0;
    for k in 0..frames {
        renderer.render_into(k, &mut frame)?;
        let truth = truth_features(&frame.truth);
        if k == 0 {
            let mut samples = Vec::new();
            for (c, camera) in rig.cameras.iter().enumerate() {
                let depth = (camera.camera_from_world * truth[0]).z;
                let Some(centre) = camera.project_checked(&truth[0]) else { continue };
                let radius_px = camera.intrinsics.fx_px * SAMPLE_RADIUS_M / depth.max(0.1);
                sample_pixels_in_disc(
                    &frame.frame_set.images[c],
                    &frame.masks[c],
                    centre,
                    radius_px,
                    1,
                    &mut samples,
                );
            }
            let model = SkinModel::learn(&samples)?;
            println!(
                "skin model from {} samples: mean rg ({:.4}, {:.4}), sigma ({:.4}, {:.4})",
                samples.len(),
                model.mean_rg().x,
                model.mean_rg().y,
                model.covariance_rg()[(0, 0)].sqrt(),
                model.covariance_rg()[(1, 1)].sqrt()
            );
            tracker.set_skin_model(model);
            last = [Some(truth[0]), Some(truth[1]), Some(truth[2])];
        }
        let p: Vec<Option<Point3<f64>>> = (0..3)
            .map(|f| last[f].map(|l| l + velocity[f].unwrap_or_else(nalgebra::Vector3::zeros)))
            .collect();
        let predicted = Predicted3d { head: p[0], left_hand: p[1], right_hand: p[2] };
        let start = Instant::now();
        let features = tracker.process(&frame.frame_set, &frame.masks, Some(&predicted))?;
        total_secs += start.elapsed().as_secs_f64();
        for (f, feature) in features.as_array().iter().enumerate() {
            match feature {
                Some(feature) => {
                    let d = feature.position - truth[f];
                    errors[f].push(d.norm() * 1000.0);
                    bias[f] += body_frame(&frame.truth, f).transpose() * d * 1000.0;
                    skin_errors[f].push((feature.position - skin_points(&frame.truth)[f]).norm() * 1000.0);
                    views_used[f] += feature.views;
                    velocity[f] = if k > 0 { last[f].map(|l| feature.position - l) } else { None };
                    last[f] = Some(feature.position);
                }
                None => velocity[f] = None,
            }
        }
    }
    println!(
        "clip {clip}: {frames} frame sets ({seconds} s at {} fps), {} cameras",
        renderer.fps(),
        rig.len()
    );
    for (f, name) in ["head", "left hand", "right hand"].iter().enumerate() {
        let mut e = errors[f].clone();
        e.sort_by(f64::total_cmp);
        let mut se = skin_errors[f].clone();
        se.sort_by(f64::total_cmp);
        println!(
            "{name:>10}: found {:5.1} %, median {:6.1} mm, p90 {:6.1} mm, mean views {:.2} | mean offset (fwd, left, up) ({:+.1}, {:+.1}, {:+.1}) mm | vs skin point: median {:6.1} mm, p90 {:6.1} mm",
            100.0 * e.len() as f64 / frames.max(1) as f64,
            percentile(&e, 0.5),
            percentile(&e, 0.9),
            views_used[f] as f64 / e.len().max(1) as f64,
            bias[f].x / e.len().max(1) as f64,
            bias[f].y / e.len().max(1) as f64,
            bias[f].z / e.len().max(1) as f64,
            percentile(&se, 0.5),
            percentile(&se, 0.9),
        );
    }
    println!("process: {:.3} ms per frame set", 1000.0 * total_secs / frames.max(1) as f64);
    Ok(())
}
