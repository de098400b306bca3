//! The floor of the body's lengths over motion-capture clips, without rendering: per clip, the
//! mean joint error of the best pose ([`voxtrack::body::pose_floor`]) on (a) the
//! height-proportion body ([`BodyDimensions::from_height`] of the clip's standing height plus
//! `HEAD_TOP_M`, as `examples/oracle.rs`) and (b) the oracle body, lengths measured on the
//! truth joints ([`voxtrack::body::dimensions_from_joints`]); and the oracle's lengths as
//! fractions of the stature, averaged per dataset (what `from_height`'s proportions would be
//! if they were fitted to these clips).
//!
//! `cargo run --release -p voxtrack --example shape_floor -- [SECONDS] [DIR_OR_CLIP...]`
//! (default: 10 s of every clip under `../shared/data/mocap`; every 10th frame is posed).

use std::path::PathBuf;
use voxtrack::body::{BodyDimensions, dimensions_from_joints, pose_floor};
use voxtrack::core::CanonicalJoint;
use voxtrack::mocap::Motion;

/// The top of the head above the head joint (metres), as `examples/oracle.rs`.
const HEAD_TOP_M: f64 = 0.1;
/// Every this many frames is posed.
const STEP: usize = 10;

/// The lengths reported: name and value.
fn lengths(d: &BodyDimensions) -> [(&'static str, f64); 11] {
    [
        ("upper_arm", d.upper_arm_m),
        ("forearm", d.forearm_m),
        ("thigh", d.thigh_m),
        ("shin", d.shin_m),
        ("shoulder_half", d.shoulder_half_width_m),
        ("clavicle_drop", d.clavicle_drop_m),
        ("hip_half", d.hip_half_width_m),
        ("pelvis_up+lumbar", d.pelvis_up_m + d.lumbar_m),
        ("thoracic", d.thoracic_m),
        ("neck+head_centre", d.neck_m + d.head_centre_m),
        ("standing_pelvis", d.standing_pelvis_height_m()),
    ]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let seconds: f64 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(10.0);
    let mut roots: Vec<PathBuf> = args.map(PathBuf::from).collect();
    if roots.is_empty() {
        roots.push(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/mocap"));
    }
    let mut files = Vec::new();
    for root in &roots {
        if root.is_dir() {
            files.extend(voxtrack::suite::bvh_files(root)?);
        } else if root.exists() {
            files.push(root.clone());
        }
    }
    if files.is_empty() {
        eprintln!("skipped: no clips (../shared/data missing?)");
        return Ok(());
    }
    // Per dataset: clips, floor sums (a, b), per-joint sums (a, b), length fraction sums.
    type Sums = (usize, [f64; 2], [[f64; 16]; 2], [f64; 11]);
    let mut datasets: Vec<(String, Sums)> = Vec::new();
    for file in &files {
        let motion = match Motion::from_bvh_file(file) {
            Ok(m) => m,
            Err(e) => {
                eprintln!("{}: {e}", file.display());
                continue;
            }
        };
        let frames = ((seconds * motion.fps()).round() as usize).clamp(1, motion.frame_count().max(1));
        let track = motion.canonical_track()?;
        let truth: Vec<_> = track.into_iter().take(frames).step_by(STEP).collect();
        let height = motion.clip_stats(50)?.standing_height_m + HEAD_TOP_M;
        let proportional = BodyDimensions::from_height(height);
        let oracle = dimensions_from_joints(&proportional, &truth);
        let floors = [pose_floor(&proportional, &truth)?, pose_floor(&oracle, &truth)?];
        let means = floors.map(|f| 1e3 * f.iter().sum::<f64>() / 16.0);
        let name = file.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        println!("{name:60} stature {height:.3} m  floor {:5.1} → {:5.1} mm", means[0], means[1]);
        let dataset = if file.to_string_lossy().contains("cmu") { "cmu" } else { "bandai-namco" }.to_string();
        let entry = match datasets.iter_mut().position(|(d, _)| *d == dataset) {
            Some(i) => &mut datasets[i].1,
            None => {
                datasets.push((dataset, (0, [0.0; 2], [[0.0; 16]; 2], [0.0; 11])));
                &mut datasets.last_mut().ok_or("no entry")?.1
            }
        };
        entry.0 += 1;
        for k in 0..2 {
            entry.1[k] += means[k];
            for (sum, e) in entry.2[k].iter_mut().zip(&floors[k]) {
                *sum += 1e3 * e;
            }
        }
        for (s, (_, v)) in entry.3.iter_mut().zip(lengths(&oracle)) {
            *s += v / height;
        }
    }
    let unit = BodyDimensions::from_height(1.0);
    for (dataset, (n, floors, per_joint, fractions)) in &datasets {
        let n = *n as f64;
        println!(
            "== {dataset}: {n} clips, floor height proportions {:.1} mm, oracle lengths {:.1} mm",
            floors[0] / n,
            floors[1] / n
        );
        let joints: Vec<String> = CanonicalJoint::ALL
            .iter()
            .enumerate()
            .map(|(j, joint)| {
                format!("{} {:.0}/{:.0}", joint.name(), per_joint[0][j] / n, per_joint[1][j] / n)
            })
            .collect();
        println!("   per joint (proportions/oracle, mm): {}", joints.join(", "));
        for ((name, now), sum) in lengths(&unit).iter().zip(fractions) {
            println!("   {name:18} fraction of stature: oracle {:.4}, from_height {now:.4}", sum / n);
        }
    }
    Ok(())
}
