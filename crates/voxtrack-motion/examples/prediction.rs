//! How well the HMM prediction anticipates the hands and head, from truth poses, against
//! constant-position and constant-velocity prediction (the filter's physics-only guess).
//!
//! `cargo run --release -p voxtrack-motion --example prediction [-- DIR] [--horizon H] [--folds K] [--filter TEXT]`
//!
//! For every clip, models are learned on the other folds (stratified, whole clips held
//! out); the clip is pushed frame by frame into an `OnlineRecognizer` and, at each frame t
//! after the first second, wrists and head are predicted H frames ahead and compared with
//! the truth at t + H. Errors are mean Euclidean distances (mm) over the three joints.
//! Methods: hold (last position), const-velocity (last position + last frame's velocity),
//! hmm-position (`PredictedJoint::position_world_m`), hmm-velocity (last position + H·dt ·
//! `velocity_world_mps`), their mean with const-velocity, hmm-anchored
//! (`PredictedJoint::anchored_position_world_m`, the position `OnlineRecognizer::predict_pose`
//! gives these joints) and its mean with const-velocity. `--filter wave` scores only the clips
//! whose label contains `wave` (models still learn from every class). Last line: the whole
//! pose (16 joints) from `OnlineRecognizer::predict_pose` against constant velocity per joint.

use std::collections::BTreeMap;
use std::path::PathBuf;
use voxtrack_core::CanonicalJoint as J;
use voxtrack_motion::eval::stratified_folds;
use voxtrack_motion::{LearnConfig, OnlineRecognizer, learn_supervised, load_labelled_dir, predict_ahead};

const JOINTS: [J; 3] = [J::LWrist, J::RWrist, J::Head];
const METHODS: [&str; 7] = [
    "hold",
    "const-velocity",
    "hmm-position",
    "hmm-velocity",
    "mean(cv,hmm-v)",
    "hmm-anchored",
    "mean(cv,hmm-a)",
];

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let mut dir = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/data/mocap/bandai-namco/dataset-2"
    ));
    let mut horizon = 1usize;
    let mut folds = 7usize;
    let mut filter = String::new();
    while let Some(a) = args.next() {
        match a.as_str() {
            "--filter" => filter = args.next().ok_or("--filter TEXT")?,
            "--horizon" => horizon = args.next().ok_or("--horizon H")?.parse()?,
            "--folds" => folds = args.next().ok_or("--folds K")?.parse()?,
            other => dir = PathBuf::from(other),
        }
    }
    if !dir.is_dir() {
        println!("skipped: {} missing", dir.display());
        return Ok(());
    }
    let clips = load_labelled_dir(&dir)?;
    let labels: Vec<&str> = clips.iter().map(|c| c.label.as_str()).collect();
    let config = LearnConfig::default();
    // Per class and method: (sum of errors in m, count).
    let mut errors: BTreeMap<String, [(f64, usize); 7]> = BTreeMap::new();
    // Whole pose (all 16 joints): (predict_pose error sum, const-velocity error sum, count).
    let mut whole = (0.0, 0.0, 0usize);
    for fold in stratified_folds(&labels, folds, 0) {
        let train: Vec<_> =
            (0..clips.len()).filter(|i| !fold.contains(i)).map(|i| clips[i].clone()).collect();
        let model = learn_supervised(&train, &config)?;
        for &i in fold.iter().filter(|i| clips[**i].label.contains(filter.as_str())) {
            let clip = &clips[i];
            let dt = 1.0 / clip.fps;
            let warmup = clip.fps.round() as usize;
            let mut rec = OnlineRecognizer::new(&model, clip.fps)?;
            let entry = errors.entry(clip.label.clone()).or_insert([(0.0, 0); 7]);
            for t in 0..clip.poses.len() {
                rec.push_pose(Some(&clip.poses[t]));
                if t < warmup || t + horizon >= clip.poses.len() || t == 0 {
                    continue;
                }
                let Some(pred) = predict_ahead(&rec, horizon) else { continue };
                let now = &clip.poses[t];
                let prev = &clip.poses[t - 1];
                let truth = &clip.poses[t + horizon];
                if let Some(pose) = rec.predict_pose(horizon) {
                    for joint in J::ALL {
                        let cv = now.get(joint) + (now.get(joint) - prev.get(joint)) * horizon as f64;
                        whole.0 += (pose.joints.get(joint) - truth.get(joint)).norm();
                        whole.1 += (cv - truth.get(joint)).norm();
                        whole.2 += 1;
                    }
                }
                for joint in JOINTS {
                    let p = now.get(joint);
                    let v = (p - prev.get(joint)) / dt;
                    let hmm = pred.joints.iter().find(|j| j.joint == joint).ok_or("joint")?;
                    let ahead = horizon as f64 * dt;
                    let cv = p + v * ahead;
                    let hv = p + hmm.velocity_world_mps * ahead;
                    let guesses = [
                        p,
                        cv,
                        hmm.position_world_m,
                        hv,
                        nalgebra::center(&cv, &hv),
                        hmm.anchored_position_world_m,
                        nalgebra::center(&cv, &hmm.anchored_position_world_m),
                    ];
                    for (m, g) in guesses.iter().enumerate() {
                        entry[m].0 += (g - truth.get(joint)).norm();
                        entry[m].1 += 1;
                    }
                }
            }
        }
    }
    println!(
        "horizon {horizon} frame(s) at 30 fps; mean error of wrists and head (mm), clips held out {folds}-fold"
    );
    print!("{:<22}", "class");
    for m in METHODS {
        print!("{m:>16}");
    }
    println!();
    let mut total = [(0.0, 0usize); 7];
    for (label, e) in &errors {
        print!("{label:<22}");
        for (m, (s, n)) in e.iter().enumerate() {
            print!("{:>16.1}", 1000.0 * s / (*n).max(1) as f64);
            total[m].0 += s;
            total[m].1 += n;
        }
        println!();
    }
    print!("{:<22}", "all");
    for (s, n) in total {
        print!("{:>16.1}", 1000.0 * s / n.max(1) as f64);
    }
    println!();
    let n = whole.2.max(1) as f64;
    println!(
        "whole pose (16 joints): predict_pose {:.1} mm, const-velocity {:.1} mm",
        1000.0 * whole.0 / n,
        1000.0 * whole.1 / n
    );
    Ok(())
}
