//! Automatic initialization from the hull, with no imposed pose (DESIGN §body, issue 6).
//!
//! 1. The person's height is the top of the occupied voxels (the floor is z = 0); body
//!    dimensions follow from it ([`BodyDimensions::from_height`]).
//! 2. The root's floor position is the median of a slab of voxels at chest height; its heading
//!    comes from the principal axis of that slab (the shoulders are wider than the chest is
//!    deep), which leaves a front/back ambiguity.
//! 3. A small search over hypotheses, each fitted by Levenberg–Marquardt and scored by
//!    [`fit_score`]: first headings (the principal-axis pair and every 45°) × a few arm poses
//!    on a subsample of the voxels, then the best few × leg poses on all of them.
//! 4. Capsule radii are then re-estimated from the voxels nearest each bone.

use crate::fit::{FitConfig, ShapeDistance, closest_on_segment, fit_levenberg_marquardt, fit_score};
use crate::human::{BodyDimensions, human_skeleton, standing_pose};
use crate::skeleton::Skeleton;
use nalgebra::{Matrix2, Point3};

/// Options of the initialization.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InitConfig {
    /// Fewer occupied voxels than this: nobody there.
    pub min_points: usize,
    /// Plausible standing heights (metres).
    pub min_height_m: f64,
    /// Plausible standing heights (metres).
    pub max_height_m: f64,
    /// Fit iterations per hypothesis.
    pub hypothesis_iterations: usize,
    /// Fraction of the highest voxels ignored when measuring height (noise).
    pub top_quantile: f64,
}

impl Default for InitConfig {
    fn default() -> Self {
        Self {
            min_points: 200,
            min_height_m: 1.0,
            max_height_m: 2.3,
            hypothesis_iterations: 8,
            top_quantile: 0.002,
        }
    }
}

/// A found person: model, pose and how well it fits.
#[derive(Debug, Clone, PartialEq)]
pub struct Initialization {
    /// The estimated body dimensions.
    pub dimensions: BodyDimensions,
    /// The model built from them (radii re-estimated).
    pub skeleton: Skeleton,
    /// The fitted pose.
    pub q: Vec<f64>,
    /// [`fit_score`] of the pose.
    pub score: f64,
}

/// Arm hypotheses: (shoulder flex, shoulder abduct, elbow flex) in degrees, both sides.
const ARM_HYPOTHESES_DEG: [(f64, f64, f64); 5] =
    [(0.0, 10.0, 10.0), (0.0, 45.0, 10.0), (0.0, 90.0, 0.0), (90.0, 10.0, 0.0), (0.0, 160.0, 0.0)];
/// Leg hypotheses: (left hip flex, right hip flex) in degrees (standing, striding both ways).
const LEG_HYPOTHESES_DEG: [(f64, f64); 3] = [(0.0, 0.0), (20.0, -15.0), (-15.0, 20.0)];
/// Points used to score the first stage of hypotheses.
const HYPOTHESIS_POINTS: usize = 400;
/// Hypotheses carried from the first stage to the second.
const STAGE_TWO_CANDIDATES: usize = 3;
/// Chest slab used for position and heading, as fractions of the height.
const CHEST_SLAB: (f64, f64) = (0.62, 0.74);

fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    values[values.len() / 2]
}

/// Finds the person in `points` (the hull's *surface* voxel centres, world metres, floor
/// z = 0) and fits the model. `None` when nobody plausible is there.
pub fn initialize(
    points: &[Point3<f64>],
    shape: Option<&dyn ShapeDistance>,
    fit: &FitConfig,
    config: &InitConfig,
) -> Option<Initialization> {
    if points.len() < config.min_points {
        return None;
    }
    let mut heights: Vec<f64> = points.iter().map(|p| p.z).collect();
    heights.sort_by(f64::total_cmp);
    let top_index = ((1.0 - config.top_quantile) * (heights.len() - 1) as f64) as usize;
    let height_m = heights[top_index];
    if !(config.min_height_m..=config.max_height_m).contains(&height_m) {
        return None;
    }
    let dimensions = BodyDimensions::from_height(height_m);
    let skeleton = human_skeleton(&dimensions).ok()?;

    let slab: Vec<&Point3<f64>> =
        points.iter().filter(|p| p.z >= CHEST_SLAB.0 * height_m && p.z <= CHEST_SLAB.1 * height_m).collect();
    if slab.len() < 10 {
        return None;
    }
    let x = median(&mut slab.iter().map(|p| p.x).collect::<Vec<_>>());
    let y = median(&mut slab.iter().map(|p| p.y).collect::<Vec<_>>());
    let mut covariance = Matrix2::zeros();
    for p in &slab {
        let d = nalgebra::Vector2::new(p.x - x, p.y - y);
        covariance += d * d.transpose();
    }
    let eigen = covariance.symmetric_eigen();
    let major = if eigen.eigenvalues[0] >= eigen.eigenvalues[1] { 0 } else { 1 };
    let lateral = eigen.eigenvectors.column(major);
    // Facing is perpendicular to the shoulder line.
    let heading = lateral[1].atan2(lateral[0]) - std::f64::consts::FRAC_PI_2;

    let set = |q: &mut [f64], name: &str, deg: f64| {
        if let Some(i) = skeleton.dof_index(name) {
            q[i] = skeleton.dofs()[i].clamp(deg.to_radians());
        }
    };
    let quick = FitConfig { max_iterations: config.hypothesis_iterations, prior_weight: 0.0, ..*fit };
    // Stage 1: headings (the principal-axis pair plus every 45°) × arm poses, legs straight,
    // on a subsample of the points.
    let stride = points.len().div_ceil(HYPOTHESIS_POINTS).max(1);
    let sample: Vec<Point3<f64>> = points.iter().step_by(stride).copied().collect();
    let mut headings = vec![heading, heading + std::f64::consts::PI];
    headings.extend((0..8).map(|k| k as f64 * std::f64::consts::FRAC_PI_4));
    let pose = |heading: f64, arms: (f64, f64, f64), legs: (f64, f64)| {
        let mut q = standing_pose(&skeleton, &dimensions, x, y, heading);
        for side in ["l", "r"] {
            set(&mut q, &format!("{side}_shoulder_flex"), arms.0);
            set(&mut q, &format!("{side}_shoulder_abduct"), arms.1);
            set(&mut q, &format!("{side}_elbow_flex"), arms.2);
        }
        set(&mut q, "l_hip_flex", legs.0);
        set(&mut q, "r_hip_flex", legs.1);
        q
    };
    let mut first: Vec<(f64, f64, (f64, f64, f64))> = Vec::new();
    for &h in &headings {
        for arms in ARM_HYPOTHESES_DEG {
            let mut q = pose(h, arms, (0.0, 0.0));
            fit_levenberg_marquardt(&skeleton, &mut q, &sample, shape, &quick);
            first.push((fit_score(&skeleton, &q, &sample, shape, fit), q[3], arms));
        }
    }
    first.sort_by(|a, b| a.0.total_cmp(&b.0));
    // Stage 2: the best few × leg poses, on all points.
    let mut best: Option<(f64, Vec<f64>)> = None;
    for &(_, h, arms) in first.iter().take(STAGE_TWO_CANDIDATES) {
        for legs in LEG_HYPOTHESES_DEG {
            let mut q = pose(h, arms, legs);
            fit_levenberg_marquardt(&skeleton, &mut q, points, shape, &quick);
            let score = fit_score(&skeleton, &q, points, shape, fit);
            if best.as_ref().is_none_or(|(s, _)| score < *s) {
                best = Some((score, q));
            }
        }
    }
    let (_, mut q) = best?;
    let mut skeleton = skeleton;
    estimate_radii(&mut skeleton, &q, points);
    fit_levenberg_marquardt(&skeleton, &mut q, points, shape, fit);
    let score = fit_score(&skeleton, &q, points, shape, fit);
    Some(Initialization { dimensions, skeleton, q, score })
}

/// Bounds of a re-estimated radius, as factors of the proportional one.
const RADIUS_FACTOR_RANGE: (f64, f64) = (0.6, 1.6);
/// Fewest voxels that re-estimate a bone's radius.
const MIN_POINTS_PER_BONE: usize = 20;

/// Sets each bone's radius to the median distance of its nearest voxels from its axis, within
/// `RADIUS_FACTOR_RANGE` of the proportional radius.
pub fn estimate_radii(skeleton: &mut Skeleton, q: &[f64], points: &[Point3<f64>]) {
    let frames = skeleton.forward(q);
    let segments: Vec<_> = skeleton.bones().iter().map(|b| skeleton.bone_segment(&frames, b)).collect();
    let mut per_bone: Vec<Vec<f64>> = vec![Vec::new(); segments.len()];
    for p in points {
        let mut best = (usize::MAX, f64::INFINITY, f64::INFINITY);
        for (i, ((a, b), bone)) in segments.iter().zip(skeleton.bones()).enumerate() {
            let (c, _) = closest_on_segment(p, a, b);
            let axis_distance = (p - c).norm();
            let surface = axis_distance - bone.radius_m;
            if surface < best.1 {
                best = (i, surface, axis_distance);
            }
        }
        if best.0 != usize::MAX {
            per_bone[best.0].push(best.2);
        }
    }
    for (bone, mut distances) in skeleton.bones_mut().iter_mut().zip(per_bone) {
        if distances.len() >= MIN_POINTS_PER_BONE {
            let r = median(&mut distances);
            bone.radius_m =
                r.clamp(bone.radius_m * RADIUS_FACTOR_RANGE.0, bone.radius_m * RADIUS_FACTOR_RANGE.1);
        }
    }
}
