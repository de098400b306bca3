//! Which four-camera layout carves a good hull? For every [`RigPreset`], renders the MakeHuman
//! avatar (`voxtrack-synth`, exact masks, the synth's default lens distortion) over evenly
//! spread frames of several mocap clips, carves at RES³ in the default 2.5 × 2.5 × 2.2 m
//! workspace with the default policy, and compares with the avatar mesh voxelized on the same
//! grid ([`voxelize_mesh`]).
//!
//! `cargo run --release -p voxtrack-hull --example rig_study -- [FRAMES_PER_CLIP [RES [PRESET…]]]`
//! (default 8 frames of each of 8 clips, 128³, every preset). Prints per preset the IoU mean,
//! min and max over the frames, and the recall (fraction of the body's voxels in the hull;
//! below 1 only where a pixel centre of a silhouette edge misses a voxel centre's pixel).
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use std::path::PathBuf;

use voxtrack_hull::rigs::RigPreset;
use voxtrack_hull::{Occupancy, OctreeCarver, ViewPolicy, VoxelGrid, voxelize_mesh};
use voxtrack_mocap::Motion;
use voxtrack_synth::{CameraPlacement, RigSpec, SceneRenderer, SynthConfig, clip_track_from_motion};

const CLIPS: [&str; 8] = [
    "cmu/131_02.bvh",
    "bandai-namco/dataset-1/dataset-1_bow_normal_001.bvh",
    "bandai-namco/dataset-1/dataset-1_call_normal_001.bvh",
    "bandai-namco/dataset-1/dataset-1_punch_normal_001.bvh",
    "bandai-namco/dataset-1/dataset-1_slash_normal_001.bvh",
    "bandai-namco/dataset-2/dataset-2_raise-up-both-hands_normal_001.bvh",
    "bandai-namco/dataset-2/dataset-2_wave-both-hands_normal_001.bvh",
    "bandai-namco/dataset-2/dataset-2_wave-left-hand_normal_001.bvh",
];

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let per_clip: usize = args.first().map_or(8, |a| a.parse().unwrap());
    let res: usize = args.get(1).map_or(128, |a| a.parse().unwrap());
    let presets: Vec<RigPreset> = if args.len() > 2 {
        args[2..]
            .iter()
            .map(|n| *RigPreset::ALL.iter().find(|p| p.name() == n).expect("preset name"))
            .collect()
    } else {
        RigPreset::ALL.to_vec()
    };
    let mocap = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/mocap");
    if !mocap.is_dir() {
        println!("skipped: ../shared/data missing");
        return;
    }
    let grid = VoxelGrid::default_workspace(res).unwrap();
    let motions: Vec<(String, Motion)> =
        CLIPS.iter().map(|c| (c.to_string(), Motion::from_bvh_file(mocap.join(c)).unwrap())).collect();
    println!("{} clips x {per_clip} frames, {res}^3, default policy", motions.len());
    println!("{:20} {:>6} {:>6} {:>6} {:>7} {:>6}", "preset", "mean", "min", "max", "recall", "frames");
    for preset in presets {
        let placements: Vec<CameraPlacement> = preset
            .placements()
            .iter()
            .map(|p| CameraPlacement { centre_m: p.centre_m, target_m: p.target_m })
            .collect();
        let (mut ious, mut recall) = (Vec::new(), Vec::new());
        let mut per_clip_mean = Vec::new();
        for (name, motion) in &motions {
            let config = SynthConfig {
                rig: RigSpec { placements: Some(placements.clone()), ..RigSpec::default() },
                ..SynthConfig::default()
            };
            let mut renderer = SceneRenderer::new(config, clip_track_from_motion(motion).unwrap()).unwrap();
            for w in renderer.warnings() {
                println!("warning: {w}");
            }
            let mut carver = OctreeCarver::new(&grid, renderer.rig(), ViewPolicy::default()).unwrap();
            let mut hull = Occupancy::new(&grid);
            let mut frame = renderer.blank_frame();
            let n = renderer.frame_count();
            let mut clip_ious = Vec::new();
            for f in 0..per_clip {
                let index = (f * (n - 1)) / per_clip.saturating_sub(1).max(1);
                renderer.render_into(index, &mut frame).unwrap();
                let mesh = renderer.posed_mesh();
                let truth = voxelize_mesh(&grid, &mesh.positions, &mesh.triangles);
                carver.carve(&frame.masks, &mut hull).unwrap();
                let iou = hull.iou(&truth);
                clip_ious.push(iou);
                ious.push(iou);
                recall.push(hull.count_and(&truth) as f64 / truth.count_ones().max(1) as f64);
            }
            let m = clip_ious.iter().sum::<f64>() / clip_ious.len() as f64;
            per_clip_mean.push(format!("{}={m:.3}", short(name)));
        }
        let mean = ious.iter().sum::<f64>() / ious.len() as f64;
        let min = ious.iter().copied().fold(f64::INFINITY, f64::min);
        let max = ious.iter().copied().fold(0.0, f64::max);
        let rec = recall.iter().sum::<f64>() / recall.len() as f64;
        println!("{:20} {mean:6.3} {min:6.3} {max:6.3} {rec:7.4} {:6}", preset.name(), ious.len());
        println!("    per clip: {}", per_clip_mean.join(" "));
    }
}

fn short(path: &str) -> String {
    let stem = path.rsplit('/').next().unwrap_or(path).trim_end_matches(".bvh");
    stem.trim_start_matches("dataset-1_").trim_start_matches("dataset-2_").replace("_normal_001", "")
}
