//! How well can the body model represent the truth? For each frame of a clip, the model's
//! canonical markers are fitted to the truth joints by damped least squares (sized from the
//! clip's height only, as the tracker would be), and the remaining joint error is printed.
//!
//! `cargo run --release -p voxtrack --example oracle -- CLIP.bvh`

use voxtrack::body::{
    BodyDimensions, DampedLeastSquares, IkSolver, human_skeleton, joint_goals, standing_pose,
};
use voxtrack::core::CanonicalJoint;
use voxtrack::mocap::Motion;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args().nth(1).ok_or("usage: oracle CLIP.bvh [HEIGHT_M]")?;
    let motion = Motion::from_bvh_file(&path)?;
    let track = motion.canonical_track()?;
    let height: f64 = match std::env::args().nth(2) {
        Some(h) => h.parse()?,
        None => motion.clip_stats(50)?.standing_height_m + 0.1,
    };
    let d = BodyDimensions::from_height(height);
    let skeleton = human_skeleton(&d)?;
    let first = &track[0];
    let p = first.get(CanonicalJoint::Pelvis);
    let mut q = standing_pose(&skeleton, &d, p.x, p.y, 0.0);
    let solver = DampedLeastSquares { max_iterations: 100, ..DampedLeastSquares::default() };
    let mut per_joint = [0.0; 16];
    let mut n = 0.0;
    for joints in track.iter().step_by(10) {
        let goals = joint_goals(&skeleton, joints);
        solver.solve(&skeleton, &mut q, &goals);
        let fitted = skeleton.canonical_positions(&skeleton.forward(&q));
        for (k, (a, b)) in fitted.positions.iter().zip(&joints.positions).enumerate() {
            per_joint[k] += (a - b).norm() * 1000.0;
        }
        n += 1.0;
    }
    println!("height used {height:.3} m; model height {:.3} m", d.height_m());
    let mean: f64 = per_joint.iter().sum::<f64>() / 16.0 / n;
    println!("oracle MPJPE {mean:.1} mm over {n} frames");
    for (k, joint) in CanonicalJoint::ALL.iter().enumerate() {
        println!("  {:12} {:6.1}", joint.name(), per_joint[k] / n);
    }
    Ok(())
}
