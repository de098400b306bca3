//! Diagnostic: every frame, pose the model on the truth joints by IK (the oracle), then let
//! the fitter run from there on the hull of the exact masks, and compare both with the truth.
//! The gap between the two figures is the fitter's bias.
//!
//! `[VT_RIG=corners|ring8] cargo run --release -p voxtrack --example fit_from_truth -- CLIP.bvh [SECONDS] [HEIGHT_M]`

use voxtrack::body::{
    BodyDimensions, DampedLeastSquares, IkSolver, human_skeleton, joint_goals, standing_pose,
};
use voxtrack::core::{CanonicalJoint, JointPositions};
use voxtrack::mocap::Motion;
use voxtrack::synth::{SceneRenderer, SynthConfig, clip_track_from_motion};
use voxtrack::{Tracker, TrackerConfig};

fn mean_mm(a: &JointPositions, b: &JointPositions) -> f64 {
    a.positions.iter().zip(&b.positions).map(|(x, y)| (x - y).norm()).sum::<f64>() / 16.0 * 1000.0
}

/// `VT_RIG=corners|ring8` (default: the synthetic default, all round): the rig to render with.
fn rig_from_env() -> voxtrack::synth::RigSpec {
    use voxtrack::synth::{RigSpec, RingLayout};
    let base = RigSpec::default();
    match std::env::var("VT_RIG").as_deref() {
        Ok("ring8") => RigSpec { camera_count: 8, ..base },
        Ok("corners") => RigSpec {
            layout: RingLayout::Even,
            first_azimuth_rad: -3.0 * std::f64::consts::FRAC_PI_4,
            ..base
        },
        _ => base,
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = args.next().ok_or("usage: fit_from_truth CLIP.bvh [SECONDS] [HEIGHT_M]")?;
    let seconds: f64 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(2.0);
    let motion = Motion::from_bvh_file(&path)?;
    let height: f64 = match args.next() {
        Some(h) => h.parse()?,
        None => motion.clip_stats(50)?.standing_height_m + 0.1,
    };
    let frames = (seconds * motion.fps()) as usize;
    let mut renderer = SceneRenderer::new(
        SynthConfig { frames: Some(frames), rig: rig_from_env(), ..SynthConfig::default() },
        clip_track_from_motion(&motion)?,
    )?;
    let mut config = TrackerConfig::with_resolution(128)?;
    let env = |name: &str| std::env::var(name).ok().and_then(|v| v.parse::<f64>().ok());
    if let Some(v) = env("VT_PEN") {
        config.fit.penetration_weight = v;
    }
    if let Some(v) = env("VT_OUTH") {
        config.fit.outside_huber_m = v;
    }
    if let Some(v) = env("VT_INH") {
        config.fit.huber_m = v;
    }
    if let Some(v) = env("VT_INSIDE") {
        config.fit.inside_weight = v;
    }
    if let Some(v) = env("VT_PRIOR") {
        config.fit.prior_weight = v;
    }
    if let Some(v) = env("VT_ITERS") {
        config.fit.max_iterations = v as usize;
    }
    if let Some(v) = env("VT_CELL") {
        config.distance_cell_m = v;
    }
    if let Some(v) = env("VT_POINTS") {
        config.max_fit_points = v as usize;
    }
    if let Some(v) = env("VT_SAMPLES") {
        config.fit.samples_per_bone = v as usize;
    }
    let mut tracker = Tracker::new(renderer.rig(), config)?;
    let d = BodyDimensions::from_height(height);
    let skeleton = human_skeleton(&d)?;
    let solver = DampedLeastSquares { max_iterations: 100, ..DampedLeastSquares::default() };
    let mut q = standing_pose(&skeleton, &d, 0.0, 0.0, 0.0);
    let mut rendered = renderer.blank_frame();
    let (mut oracle_sum, mut fit_sum, mut n) = (0.0, 0.0, 0.0);
    let mut per_joint = [0.0; 16];
    for index in (0..renderer.frame_count()).step_by(5) {
        renderer.render_into(index, &mut rendered)?;
        let truth = rendered.truth;
        if index == 0 {
            let p = truth.get(CanonicalJoint::Pelvis);
            q = standing_pose(&skeleton, &d, p.x, p.y, 0.0);
        }
        let goals = joint_goals(&skeleton, &truth);
        solver.solve(&skeleton, &mut q, &goals);
        let oracle = skeleton.canonical_positions(&skeleton.forward(&q));
        tracker.set_subject(skeleton.clone(), q.clone());
        let state = tracker.step_masks(index, rendered.frame_set.timestamp, &rendered.masks)?;
        let Some(fitted) = state.joints else {
            println!("frame {index}: lost");
            continue;
        };
        oracle_sum += mean_mm(&oracle, &truth);
        fit_sum += mean_mm(&fitted, &truth);
        for (k, (a, b)) in fitted.positions.iter().zip(&truth.positions).enumerate() {
            per_joint[k] += (a - b).norm() * 1000.0;
        }
        n += 1.0;
    }
    println!(
        "oracle (IK to truth) {:.1} mm; fit started from the oracle {:.1} mm ({n} frames)",
        oracle_sum / n,
        fit_sum / n
    );
    for (k, joint) in CanonicalJoint::ALL.iter().enumerate() {
        println!("  {:12} {:6.1}", joint.name(), per_joint[k] / n);
    }
    Ok(())
}
