//! Segment lengths of the canonical joints over every clip in `../shared/data/mocap`, as
//! fractions of standing height: the source of `BodyDimensions::from_height`'s proportions.
//!
//! `cargo run --release -p voxtrack --example proportions`

use std::path::Path;
use voxtrack::core::CanonicalJoint as J;
use voxtrack::mocap::Motion;

fn bvh_files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    let mut entries: Vec<_> = entries.flatten().map(|e| e.path()).collect();
    entries.sort();
    for path in entries {
        if path.is_dir() {
            bvh_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "bvh") {
            out.push(path);
        }
    }
}

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/mocap");
    let mut files = Vec::new();
    bvh_files(&root, &mut files);
    if files.is_empty() {
        eprintln!("skipped: ../shared/data missing");
        return;
    }
    let pairs: [(&str, J, J); 10] = [
        ("pelvis→spine", J::Pelvis, J::Spine),
        ("spine→neck", J::Spine, J::Neck),
        ("neck→head", J::Neck, J::Head),
        ("hip width", J::LHip, J::RHip),
        ("shoulder width", J::LShoulder, J::RShoulder),
        ("upper arm", J::LShoulder, J::LElbow),
        ("forearm", J::LElbow, J::LWrist),
        ("thigh", J::LHip, J::LKnee),
        ("shin", J::LKnee, J::LAnkle),
        ("pelvis→hip mid", J::Pelvis, J::Pelvis),
    ];
    for dataset in ["cmu", "bandai-namco"] {
        let mut sums = vec![0.0; pairs.len() + 4];
        let mut count = 0.0;
        for file in files.iter().filter(|f| f.to_string_lossy().contains(dataset)) {
            let Ok(motion) = Motion::from_bvh_file(file) else { continue };
            let Ok(stats) = motion.clip_stats(50) else { continue };
            let Ok(p) = motion.canonical_positions(0) else { continue };
            let h = stats.standing_height_m;
            for (i, (_, a, b)) in pairs.iter().enumerate() {
                let d = if i == pairs.len() - 1 {
                    // Pelvis above the midpoint of the hips (in the body's own up direction ~ z).
                    p.get(J::Pelvis).z - 0.5 * (p.get(J::LHip).z + p.get(J::RHip).z)
                } else {
                    (p.get(*a) - p.get(*b)).norm()
                };
                sums[i] += d / h;
            }
            sums[pairs.len()] += h;
            sums[pairs.len() + 1] += p.get(J::LAnkle).z / h;
            sums[pairs.len() + 2] += (stats.head_top_max_m - p.get(J::Head).z) / h;
            sums[pairs.len() + 3] += p.get(J::Pelvis).z / h;
            count += 1.0;
        }
        println!("{dataset}: {count} clips, mean standing height {:.3} m", sums[pairs.len()] / count);
        for (i, (name, _, _)) in pairs.iter().enumerate() {
            println!("  {name:16} {:.4} of height", sums[i] / count);
        }
        println!("  ankle height     {:.4}", sums[pairs.len() + 1] / count);
        println!("  head top − head  {:.4}", sums[pairs.len() + 2] / count);
        println!("  pelvis height    {:.4} (frame 0)", sums[pairs.len() + 3] / count);
    }
}
