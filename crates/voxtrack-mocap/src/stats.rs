//! Plausibility figures of a clip (height, floor contact, bone lengths, handedness).

use crate::MocapError;
use crate::motion::Motion;
use crate::skeletons::{CanonicalSource, SkeletonKind};
use nalgebra::Vector3;
use serde::Serialize;
use voxtrack_core::CanonicalJoint;

/// Figures that say whether a clip was read with the right units, axes and floor.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ClipStats {
    /// Frames in the clip.
    pub frames: usize,
    /// Standing height, metres: over the sampled frames (the most upright one), the largest head-top z minus that
    /// frame's lowest foot joint z (head top: [`SkeletonKind::head_top_rule`], or the
    /// highest joint for an unknown skeleton). Joint centres, so real stature is a few
    /// centimetres more.
    pub standing_height_m: f64,
    /// Largest head-top z over the sampled frames, metres above the floor.
    pub head_top_max_m: f64,
    /// Lowest foot joint over the whole clip, metres (world z): where the floor is.
    pub lowest_foot_min_m: f64,
    /// Median over frames of the per-frame lowest foot joint, metres.
    pub lowest_foot_median_m: f64,
    /// Largest per-frame lowest foot joint, metres: how high both feet leave the floor
    /// (flight phases of runs and hops).
    pub lowest_foot_max_m: f64,
    /// Largest |FK parent–child distance − |OFFSET| · scale| over sampled frames, for
    /// joints without position channels, metres.
    pub max_bone_error_m: f64,
    /// Largest change over sampled frames of a parent–child distance, for joints whose
    /// position channels set the translation (children of a root excluded: that is root
    /// motion), metres.
    pub max_translated_bone_change_m: f64,
    /// Largest |parent–child distance − |OFFSET| · scale| over sampled frames for the same
    /// joints as `max_translated_bone_change_m`: how far the position channels stray
    /// from the declared offsets, metres.
    pub max_translated_bone_vs_offset_m: f64,
    /// Median over sampled frames with a planted foot (toe joint within 2 cm of the lowest toe
    /// joint seen) of `(l_hip − r_hip) · left`, metres, where `left = up × forward`
    /// and forward is the planted foot's horizontal ankle → toe direction: positive when
    /// "left" is the performer's left. `None` without canonical map, toe joints or a
    /// planted foot.
    pub left_hip_margin_median_m: Option<f64>,
}

/// A toe joint within this height of the lowest toe joint seen counts as planted.
const PLANTED_FOOT_TOLERANCE_M: f64 = 0.02;

/// Frames examined by the FK-heavy checks: evenly spread, at most `max_samples` + 1.
fn sampled_frames(frames: usize, max_samples: usize) -> Vec<usize> {
    let stride = frames.div_ceil(max_samples.max(1)).max(1);
    let mut v: Vec<usize> = (0..frames).step_by(stride).collect();
    if frames > 0 && v.last() != Some(&(frames - 1)) {
        v.push(frames - 1);
    }
    v
}

fn toe_pairs(kind: SkeletonKind) -> &'static [(&'static str, &'static str)] {
    match kind {
        SkeletonKind::Cmu => &[
            ("LeftAnkle", "LeftToe"),
            ("RightAnkle", "RightToe"),
            ("LeftFoot", "LeftToeBase"),
            ("RightFoot", "RightToeBase"),
        ],
        SkeletonKind::BandaiNamco => &[("Foot_L", "Toes_L"), ("Foot_R", "Toes_R")],
        SkeletonKind::Unknown => &[],
    }
}

/// Margins of the frames whose planted toe is within tolerance of the lowest toe seen.
fn planted_margins(toe_z_and_margin: Vec<(f64, f64)>) -> Vec<f64> {
    let lowest = toe_z_and_margin.iter().map(|m| m.0).fold(f64::INFINITY, f64::min);
    toe_z_and_margin.into_iter().filter(|m| m.0 <= lowest + PLANTED_FOOT_TOLERANCE_M).map(|m| m.1).collect()
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    Some(v[v.len() / 2])
}

impl Motion {
    /// Computes [`ClipStats`]; FK-heavy checks use about `max_samples` frames spread over
    /// the clip, the floor figures use every frame. Errors on a clip without frames.
    pub fn clip_stats(&self, max_samples: usize) -> Result<ClipStats, MocapError> {
        let frames = self.frame_count();
        if frames == 0 {
            return Err(MocapError::FrameOutOfRange {
                source_name: self.source_name().to_string(),
                frame: 0,
                frame_count: 0,
            });
        }
        let joints = self.joints();
        let head_top =
            self.skeleton_kind().head_top_rule().and_then(|r| CanonicalSource::resolve(&r, joints).ok());
        let lowest = self.lowest_foot_z_per_frame_m();
        let lowest_foot_min_m = lowest.iter().copied().fold(f64::INFINITY, f64::min);
        let lowest_foot_max_m = lowest.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let feet = self.foot_joints();

        let s = self.metres_per_unit();
        let translated: Vec<bool> =
            joints.iter().map(|j| j.channels.iter().any(|c| !c.is_rotation())).collect();
        let mut max_bone_error_m: f64 = 0.0;
        let mut max_translated_bone_vs_offset_m: f64 = 0.0;
        let root_child = |j: &crate::BvhJoint| j.parent.is_some_and(|p| joints[p].parent.is_none());
        let mut len_range = vec![(f64::INFINITY, f64::NEG_INFINITY); joints.len()];
        let pairs: Vec<(usize, usize)> = toe_pairs(self.skeleton_kind())
            .iter()
            .filter_map(|(a, t)| Some((self.joint_index(a)?, self.joint_index(t)?)))
            .collect();
        let mut margins = Vec::new();
        let mut standing_height_m = f64::NEG_INFINITY;
        let mut head_top_max_m = f64::NEG_INFINITY;
        let mut transforms = Vec::new();
        for frame in sampled_frames(frames, max_samples) {
            self.world_transforms_into(frame, &mut transforms)?;
            let top_z = match &head_top {
                Some(src) => src.position(&transforms).z,
                None => transforms.iter().map(|t| t.translation.z).fold(f64::NEG_INFINITY, f64::max),
            };
            let foot_z = feet.iter().map(|&i| transforms[i].translation.z).fold(f64::INFINITY, f64::min);
            head_top_max_m = head_top_max_m.max(top_z);
            standing_height_m = standing_height_m.max(top_z - foot_z);
            for (i, joint) in joints.iter().enumerate() {
                let Some(p) = joint.parent else { continue };
                let d = (transforms[i].translation.vector - transforms[p].translation.vector).norm();
                if translated[i] {
                    let r = &mut len_range[i];
                    *r = (r.0.min(d), r.1.max(d));
                    if !root_child(joint) {
                        max_translated_bone_vs_offset_m =
                            max_translated_bone_vs_offset_m.max((d - joint.offset.norm() * s).abs());
                    }
                } else {
                    max_bone_error_m = max_bone_error_m.max((d - joint.offset.norm() * s).abs());
                }
            }
            if !pairs.is_empty()
                && let Some(map) = self.canonical_map()
            {
                // Forward from the planted foot only: a swinging foot can point anywhere.
                let planted = pairs
                    .iter()
                    .min_by(|a, b| transforms[a.1].translation.z.total_cmp(&transforms[b.1].translation.z))
                    .copied();
                if let Some((a, t)) = planted {
                    let mut forward = transforms[t].translation.vector - transforms[a].translation.vector;
                    forward.z = 0.0;
                    if let Some(f) = forward.try_normalize(f64::EPSILON) {
                        let left = Vector3::z().cross(&f);
                        let c = map.positions(&transforms);
                        let margin = (c.get(CanonicalJoint::LHip) - c.get(CanonicalJoint::RHip)).dot(&left);
                        margins.push((transforms[t].translation.z, margin));
                    }
                }
            }
        }
        let max_translated_bone_change_m = joints
            .iter()
            .enumerate()
            .filter(|(i, j)| translated[*i] && !root_child(j))
            .map(|(i, _)| len_range[i].1 - len_range[i].0)
            .fold(0.0, f64::max);
        Ok(ClipStats {
            frames,
            standing_height_m,
            head_top_max_m,
            lowest_foot_min_m,
            lowest_foot_median_m: median(lowest).unwrap_or(f64::NAN),
            lowest_foot_max_m,
            max_bone_error_m,
            max_translated_bone_change_m,
            max_translated_bone_vs_offset_m,
            left_hip_margin_median_m: median(planted_margins(margins)),
        })
    }
}
