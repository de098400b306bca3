//! Issue 3 acceptance: ≥ 99 % of the projected truth joints fall inside the person masks of
//! every camera that sees them, for a CMU clip, Bandai Namco clips and the demo.
//!
//! A joint counts as inside when the mask pixel nearest to its projection is set (radius 0:
//! no tolerance is needed, because the avatar's limb joints are pinned to the truth joints
//! and the trunk points lie inside the trunk).
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{Coverage, joint_coverage, shared_data};
use voxtrack_synth::{
    AvatarChoice, SceneRenderer, SynthConfig, clip_track_from_motion, default_makehuman_dir,
};

/// Pixels around a projected joint searched for a mask pixel.
const TOLERANCE_RADIUS_PX: i64 = 0;
/// Required fraction.
const REQUIRED_FRACTION: f64 = 0.99;

fn check(motion: &voxtrack_mocap::Motion, frames: Option<usize>, step: usize, what: &str) {
    let config =
        SynthConfig { avatar: AvatarChoice::Mesh(default_makehuman_dir()), frames, ..SynthConfig::default() };
    let mut renderer = SceneRenderer::new(config, clip_track_from_motion(motion).unwrap()).unwrap();
    let mut frame = renderer.blank_frame();
    let mut total = Coverage::default();
    let mut misses = Vec::new();
    for k in (0..renderer.frame_count()).step_by(step) {
        renderer.render_into(k, &mut frame).unwrap();
        let c = joint_coverage(&renderer, &frame, TOLERANCE_RADIUS_PX, &mut misses);
        total.visible += c.visible;
        total.inside += c.inside;
    }
    eprintln!(
        "{what}: {} of {} visible projected joints inside the masks ({:.2} %); misses: {misses:?}",
        total.inside,
        total.visible,
        100.0 * total.fraction()
    );
    assert!(total.visible > 100, "{what}: too few visible joints ({})", total.visible);
    assert!(total.fraction() >= REQUIRED_FRACTION, "{what}: {:.4} < {REQUIRED_FRACTION}", total.fraction());
}

#[test]
fn cmu_131_01_first_120_frames() {
    let Some(data) = shared_data() else { return };
    let motion = voxtrack_mocap::Motion::from_bvh_file(data.join("mocap/cmu/131_01.bvh")).unwrap();
    check(&motion, Some(120), 4, "131_01 frames 0..120");
}

#[test]
fn cmu_131_clips_whole() {
    let Some(data) = shared_data() else { return };
    for clip in ["131_01", "131_02", "131_03"] {
        let motion =
            voxtrack_mocap::Motion::from_bvh_file(data.join(format!("mocap/cmu/{clip}.bvh"))).unwrap();
        check(&motion, None, 60, clip);
    }
}

#[test]
fn bandai_namco_clips() {
    let Some(data) = shared_data() else { return };
    for clip in [
        "dataset-2/dataset-2_walk_normal_001",
        "dataset-2/dataset-2_wave-both-hands_normal_001",
        "dataset-2/dataset-2_raise-up-both-hands_feminine_001",
        "dataset-2/dataset-2_run_masculine_001",
        "dataset-1/dataset-1_bow_normal_001",
    ] {
        let path = data.join(format!("mocap/bandai-namco/{clip}.bvh"));
        if !path.exists() {
            eprintln!("skipped {clip}: not in ../shared/data");
            continue;
        }
        let motion = voxtrack_mocap::Motion::from_bvh_file(&path).unwrap();
        check(&motion, None, 12, clip);
    }
}

#[test]
fn demo_choreography() {
    if shared_data().is_none() {
        return;
    }
    check(&voxtrack_synth::demo_choreography(), None, 25, "demo");
}
