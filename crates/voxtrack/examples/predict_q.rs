//! Process noise of the motion filter from motion statistics: poses the body model on the
//! truth joints of each clip by IK (every frame), then, per DOF, estimates the white-noise
//! acceleration density `q` that a constant-velocity model needs at a tracking step `h`
//! (`EVERY` clip frames): with `Δ²q_k = q_{k+1} − 2 q_k + q_{k−1}` over steps of `h`,
//! a constant-velocity process driven by white acceleration of density `q` gives
//! `Var(Δ²q) = (2/3) q h³`, so `q = 1.5 E[(Δ²q)²] / h³` (pooled over clips). Also prints the
//! median and 95th percentile of `|Δ²q| / h²` (rad/s² or m/s²).
//!
//! `cargo run --release -p voxtrack --example predict_q -- EVERY SECONDS CLIP.bvh...`

use voxtrack::body::{
    BodyDimensions, DampedLeastSquares, IkSolver, human_skeleton, joint_goals, standing_pose,
};
use voxtrack::core::CanonicalJoint;
use voxtrack::mocap::Motion;
use voxtrack::synth::{SceneRenderer, SynthConfig, clip_track_from_motion};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let usage = "usage: predict_q EVERY SECONDS CLIP.bvh...";
    let every: usize = args.next().ok_or(usage)?.parse::<usize>()?.max(1);
    let seconds: f64 = args.next().ok_or(usage)?.parse()?;
    let solver = DampedLeastSquares { max_iterations: 100, ..DampedLeastSquares::default() };
    let mut names: Vec<String> = Vec::new();
    // Per DOF: sum of squared second differences and count (all clips pooled), and the
    // absolute accelerations for quantiles.
    let mut sum_sq: Vec<f64> = Vec::new();
    let mut count: Vec<usize> = Vec::new();
    let mut accels: Vec<Vec<f64>> = Vec::new();
    for path in args {
        let motion = Motion::from_bvh_file(&path)?;
        let renderer = SceneRenderer::new(SynthConfig::default(), clip_track_from_motion(&motion)?)?;
        let fps = renderer.fps();
        let height = motion.clip_stats(50)?.standing_height_m + 0.1;
        let d = BodyDimensions::from_height(height);
        let skeleton = human_skeleton(&d)?;
        if names.is_empty() {
            names = skeleton.dofs().iter().map(|d| d.name.clone()).collect();
            sum_sq = vec![0.0; names.len()];
            count = vec![0; names.len()];
            accels = vec![Vec::new(); names.len()];
        }
        let frames = ((seconds * fps) as usize).min(renderer.frame_count());
        let mut q = Vec::new();
        let mut poses: Vec<Vec<f64>> = Vec::new();
        for k in (0..frames).step_by(every) {
            let truth = renderer.truth(k)?;
            if q.is_empty() {
                let p = truth.get(CanonicalJoint::Pelvis);
                q = standing_pose(&skeleton, &d, p.x, p.y, 0.0);
            }
            let goals = joint_goals(&skeleton, &truth);
            solver.solve(&skeleton, &mut q, &goals);
            poses.push(q.clone());
        }
        let h = every as f64 / fps;
        for w in poses.windows(3) {
            for j in 0..names.len() {
                let mut d2 = w[2][j] - 2.0 * w[1][j] + w[0][j];
                if names[j] == "root_yaw" {
                    d2 = voxtrack::filter::wrap_angle_rad(d2);
                }
                sum_sq[j] += 1.5 * d2 * d2 / (h * h * h);
                count[j] += 1;
                accels[j].push(d2.abs() / (h * h));
            }
        }
        println!("{}: {} poses at {:.3} s", path.rsplit('/').next().unwrap_or(&path), poses.len(), h);
    }
    println!("{:18} {:>10} {:>10} {:>10}", "dof", "q", "|a| p50", "|a| p95");
    for j in 0..names.len() {
        let var = sum_sq[j] / count[j].max(1) as f64;
        accels[j].sort_by(f64::total_cmp);
        let quantile = |p: f64| {
            let v = &accels[j];
            if v.is_empty() { f64::NAN } else { v[((v.len() - 1) as f64 * p) as usize] }
        };
        println!("{:18} {:10.3} {:10.2} {:10.2}", names[j], var, quantile(0.5), quantile(0.95));
    }
    Ok(())
}
