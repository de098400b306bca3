//! The recommended four-camera layout carves the MakeHuman avatar with IoU ≥ 0.7 at 128³, and
//! better than four cameras in the room's corners (a short version of `examples/rig_study.rs`:
//! 2 clips × 2 frames instead of 8 × 8).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use voxtrack_hull::rigs::RigPreset;
use voxtrack_hull::{Occupancy, OctreeCarver, ViewPolicy, VoxelGrid, voxelize_mesh};
use voxtrack_mocap::Motion;
use voxtrack_synth::{CameraPlacement, RigSpec, SceneRenderer, SynthConfig, clip_track_from_motion};

const CLIPS: [&str; 2] =
    ["cmu/131_02.bvh", "bandai-namco/dataset-2/dataset-2_wave-both-hands_normal_001.bvh"];
const FRAMES_PER_CLIP: usize = 2;

fn mean_iou(preset: RigPreset, motions: &[Motion], grid: &VoxelGrid) -> f64 {
    let placements: Vec<CameraPlacement> = preset
        .placements()
        .iter()
        .map(|p| CameraPlacement { centre_m: p.centre_m, target_m: p.target_m })
        .collect();
    let mut ious = Vec::new();
    for motion in motions {
        let config = SynthConfig {
            rig: RigSpec { placements: Some(placements.clone()), ..RigSpec::default() },
            ..SynthConfig::default()
        };
        let mut renderer = SceneRenderer::new(config, clip_track_from_motion(motion).unwrap()).unwrap();
        assert!(renderer.warnings().is_empty(), "{:?}", renderer.warnings());
        let mut carver = OctreeCarver::new(grid, renderer.rig(), ViewPolicy::default()).unwrap();
        let mut hull = Occupancy::new(grid);
        let n = renderer.frame_count();
        for f in 0..FRAMES_PER_CLIP {
            let frame = renderer.render((2 * f + 1) * n / (2 * FRAMES_PER_CLIP)).unwrap();
            let mesh = renderer.posed_mesh();
            let truth = voxelize_mesh(grid, &mesh.positions, &mesh.triangles);
            carver.carve(&frame.masks, &mut hull).unwrap();
            ious.push(hull.iou(&truth));
        }
    }
    println!("{}: IoU {ious:.3?}", preset.name());
    ious.iter().sum::<f64>() / ious.len() as f64
}

#[test]
fn recommended_four_camera_layout_meets_the_iou_target() {
    let mocap = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/mocap");
    if !mocap.is_dir() {
        println!("skipped: ../shared/data missing ({} not found)", mocap.display());
        return;
    }
    let motions: Vec<Motion> = CLIPS.iter().map(|c| Motion::from_bvh_file(mocap.join(c)).unwrap()).collect();
    let grid = VoxelGrid::default_workspace(128).unwrap();
    let recommended = mean_iou(RigPreset::RECOMMENDED_4, &motions, &grid);
    let corners = mean_iou(RigPreset::Corners, &motions, &grid);
    assert!(recommended >= 0.7, "recommended layout IoU {recommended}");
    assert!(recommended > corners + 0.05, "recommended {recommended} vs corners {corners}");
}
