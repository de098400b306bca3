//! Automatic initialization from the hull, with no imposed pose (DESIGN §body, issue 6).
//!
//! 1. The top of the occupied voxels (the floor is z = 0) gives the stature for each
//!    [`Posture`]: standing, the top is the stature; seated (thighs level, shins upright, feet
//!    on the floor), the top is the stature less the thigh ([`seated_top_fraction`]). Body
//!    dimensions follow from the stature ([`BodyDimensions::from_height`]).
//! 2. The root's floor position is the median of a slab of voxels at chest height (a fraction
//!    of the top, which is the chest for both postures); its heading comes from the principal
//!    axis of that slab (the shoulders are wider than the chest is deep), which leaves a
//!    front/back ambiguity.
//! 3. Per posture, a small search over hypotheses, each fitted by Levenberg–Marquardt and
//!    scored by [`fit_score`]: first headings (the principal-axis pair and every 45°) × a few
//!    arm poses on a subsample of the voxels, then the best few × leg poses (and, seated,
//!    statures) on all of them.
//! 4. Capsule radii are then re-estimated from the voxels nearest each bone, and the pose is
//!    refined.
//!
//! The standing search runs first and alone decides when it explains the voxels well
//! ([`InitConfig::seated_below_inlier_fraction`], [`InitConfig::seated_above_mean_distance_m`]);
//! otherwise the seated search runs too and wins when its score is clearly lower. A seated person's chair is part of their hull: its voxels are
//! outliers to every hypothesis alike.

use crate::fit::{
    FitConfig, ShapeDistance, closest_on_segment, fit_levenberg_marquardt, fit_quality, fit_score,
};
use crate::human::{BodyDimensions, human_skeleton, standing_pose};
use crate::skeleton::Skeleton;
use nalgebra::{Matrix2, Point3};

/// Options of the initialization.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InitConfig {
    /// Fewer occupied voxels than this: nobody there.
    pub min_points: usize,
    /// Plausible statures (standing heights, metres).
    pub min_height_m: f64,
    /// Plausible statures (standing heights, metres).
    pub max_height_m: f64,
    /// Fit iterations per hypothesis.
    pub hypothesis_iterations: usize,
    /// Fraction of the highest voxels ignored when measuring height (noise).
    pub top_quantile: f64,
    /// Search seated hypotheses too.
    pub seated: bool,
    /// Plausible statures of a seated person (metres): what is left of a person learnt into
    /// the background (a leg, pose2sim-demo) is low and would fit a small seated model, so
    /// low hulls skip the seated search …
    pub min_seated_height_m: f64,
    /// … and a standing person's top divided by the seated fraction gives a giant, so tall
    /// hulls skip it too.
    pub max_seated_height_m: f64,
    /// The seated search runs only when the best standing hypothesis fits badly: fewer voxels
    /// than this fraction within [`FitConfig::outlier_distance_m`] of its surface, or …
    pub seated_below_inlier_fraction: f64,
    /// … their mean distance to it above this (metres).
    pub seated_above_mean_distance_m: f64,
}

impl Default for InitConfig {
    fn default() -> Self {
        Self {
            min_points: 200,
            min_height_m: 1.0,
            max_height_m: 2.3,
            hypothesis_iterations: 8,
            top_quantile: 0.002,
            seated: true,
            min_seated_height_m: 1.3,
            max_seated_height_m: 2.1,
            seated_below_inlier_fraction: 0.95,
            seated_above_mean_distance_m: 0.03,
        }
    }
}

/// The family of poses a hypothesis belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Posture {
    /// Upright on straight legs (walking, waving, …).
    Standing,
    /// On a chair: hips and knees bent about 90°, feet on the floor.
    Seated,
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
    /// The posture whose hypotheses the pose came from.
    pub posture: Posture,
}

/// Arm hypotheses: (shoulder flex, shoulder abduct, elbow flex) in degrees, both sides.
const ARM_HYPOTHESES_DEG: [(f64, f64, f64); 5] =
    [(0.0, 10.0, 10.0), (0.0, 45.0, 10.0), (0.0, 90.0, 0.0), (90.0, 10.0, 0.0), (0.0, 160.0, 0.0)];
/// Leg hypotheses: (left hip flex, right hip flex) in degrees (standing, striding both ways).
const LEG_HYPOTHESES_DEG: [(f64, f64); 3] = [(0.0, 0.0), (20.0, -15.0), (-15.0, 20.0)];
/// Seated arm hypotheses, as [`ARM_HYPOTHESES_DEG`]: hands on the thighs, arms hanging, hands
/// in the lap.
const SEATED_ARM_HYPOTHESES_DEG: [(f64, f64, f64); 3] =
    [(30.0, 10.0, 60.0), (0.0, 10.0, 10.0), (10.0, 10.0, 90.0)];
/// Seated leg hypotheses: (hip flex, knee flex) in degrees, both sides: shins upright, feet
/// forward, feet drawn back.
const SEATED_LEG_HYPOTHESES_DEG: [(f64, f64); 3] = [(90.0, 90.0), (85.0, 65.0), (95.0, 110.0)];
/// Seated statures tried in the second stage, as factors of the one the top gives (a hat, a
/// mask or hair make the top higher; a slouch makes it lower).
const SEATED_STATURE_FACTORS: [f64; 2] = [1.0, 0.93];
/// A seated result replaces the standing one only when its score is below this fraction of the
/// standing one's: near-ties stay standing (a person half out of the box at the end of a walk
/// is not seated; on the Bandai Namco suite a plain comparison changed one clip by 2 mm).
const SEATED_MARGIN: f64 = 0.8;
/// The chest slab of a seated person is a trunk with its arms: its spread along the shoulder
/// line (standard deviation) is at least this fraction of the stature (a 1.8 m person: 81 mm;
/// a thigh's surface ring, all that is left of a person learnt into the background, gives
/// about its radius / √2 ≈ 57 mm, and a small seated model fits into it).
const SEATED_MIN_LATERAL_SD: f64 = 0.045;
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

/// The seated model's top (sole to top of head, seated with thighs level and shins upright)
/// as a fraction of its stature: the stature less the thigh.
pub fn seated_top_fraction() -> f64 {
    let unit = BodyDimensions::from_height(1.0);
    1.0 - unit.thigh_m / unit.height_m()
}

/// A seated pose: pelvis above the seat at knee height, thighs level forward, shins upright,
/// soles on the floor, at (x, y) facing `heading_rad`.
pub fn seated_pose(skeleton: &Skeleton, d: &BodyDimensions, x: f64, y: f64, heading_rad: f64) -> Vec<f64> {
    let mut q = standing_pose(skeleton, d, x, y, heading_rad);
    q[2] = d.shin_m + d.ankle_height_m + d.pelvis_up_m;
    for side in ["l", "r"] {
        set_dof(skeleton, &mut q, &format!("{side}_hip_flex"), SEATED_LEG_HYPOTHESES_DEG[0].0);
        set_dof(skeleton, &mut q, &format!("{side}_knee_flex"), SEATED_LEG_HYPOTHESES_DEG[0].1);
    }
    q
}

/// Sets the DOF `name` to `deg` degrees (clamped to its limits); unknown names are ignored.
fn set_dof(skeleton: &Skeleton, q: &mut [f64], name: &str, deg: f64) {
    if let Some(i) = skeleton.dof_index(name) {
        q[i] = skeleton.dofs()[i].clamp(deg.to_radians());
    }
}

/// Where the person is: the chest slab's median floor position and principal-axis heading.
struct Placement {
    x: f64,
    y: f64,
    heading_rad: f64,
    /// Standard deviation of the slab along its principal axis (metres).
    lateral_sd_m: f64,
}

fn placement(points: &[Point3<f64>], top_m: f64) -> Option<Placement> {
    let slab: Vec<&Point3<f64>> =
        points.iter().filter(|p| p.z >= CHEST_SLAB.0 * top_m && p.z <= CHEST_SLAB.1 * top_m).collect();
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
    let heading_rad = lateral[1].atan2(lateral[0]) - std::f64::consts::FRAC_PI_2;
    let lateral_sd_m = (eigen.eigenvalues[major].max(0.0) / slab.len() as f64).sqrt();
    Some(Placement { x, y, heading_rad, lateral_sd_m })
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
    let top_m = heights[top_index];
    let place = placement(points, top_m)?;
    let standing = (config.min_height_m..=config.max_height_m)
        .contains(&top_m)
        .then(|| search_standing(points, shape, fit, config, top_m, &place))
        .flatten();
    let standing_fits = standing.as_ref().is_some_and(|s| {
        let quality = fit_quality(&s.skeleton, &s.q, points, fit.outlier_distance_m);
        quality.inlier_fraction >= config.seated_below_inlier_fraction
            && quality.mean_distance_m <= config.seated_above_mean_distance_m
    });
    let seated_m = top_m / seated_top_fraction();
    let seated = (config.seated
        && (config.min_seated_height_m..=config.max_seated_height_m).contains(&seated_m)
        && place.lateral_sd_m >= SEATED_MIN_LATERAL_SD * seated_m
        && !standing_fits)
        .then(|| search_seated(points, shape, fit, config, seated_m, &place))
        .flatten();
    match (standing, seated) {
        (Some(a), Some(b)) => Some(if b.score < SEATED_MARGIN * a.score { b } else { a }),
        (a, b) => a.or(b),
    }
}

/// The standing search (the person's stature is the top).
fn search_standing(
    points: &[Point3<f64>],
    shape: Option<&dyn ShapeDistance>,
    fit: &FitConfig,
    config: &InitConfig,
    height_m: f64,
    place: &Placement,
) -> Option<Initialization> {
    let dimensions = BodyDimensions::from_height(height_m);
    let skeleton = human_skeleton(&dimensions).ok()?;
    let (x, y) = (place.x, place.y);
    let quick = FitConfig { max_iterations: config.hypothesis_iterations, prior_weight: 0.0, ..*fit };
    // Stage 1: headings (the principal-axis pair plus every 45°) × arm poses, legs straight,
    // on a subsample of the points.
    let sample = subsample(points);
    let headings = headings(place.heading_rad);
    let pose = |heading: f64, arms: (f64, f64, f64), legs: (f64, f64)| {
        let mut q = standing_pose(&skeleton, &dimensions, x, y, heading);
        set_arms(&skeleton, &mut q, arms);
        set_dof(&skeleton, &mut q, "l_hip_flex", legs.0);
        set_dof(&skeleton, &mut q, "r_hip_flex", legs.1);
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
    let (_, q) = best?;
    Some(finish(dimensions, skeleton, q, points, shape, fit, Posture::Standing))
}

/// The seated search: stature from the top ([`seated_top_fraction`]), hips and knees bent.
fn search_seated(
    points: &[Point3<f64>],
    shape: Option<&dyn ShapeDistance>,
    fit: &FitConfig,
    config: &InitConfig,
    height_m: f64,
    place: &Placement,
) -> Option<Initialization> {
    let quick = FitConfig { max_iterations: config.hypothesis_iterations, prior_weight: 0.0, ..*fit };
    let models: Vec<(BodyDimensions, Skeleton)> = SEATED_STATURE_FACTORS
        .iter()
        .filter_map(|f| {
            let d = BodyDimensions::from_height(height_m * f);
            Some((d, human_skeleton(&d).ok()?))
        })
        .collect();
    let pose = |model: &(BodyDimensions, Skeleton), heading: f64, arms, legs: (f64, f64)| {
        let (d, skeleton) = model;
        let mut q = seated_pose(skeleton, d, place.x, place.y, heading);
        set_arms(skeleton, &mut q, arms);
        for side in ["l", "r"] {
            set_dof(skeleton, &mut q, &format!("{side}_hip_flex"), legs.0);
            set_dof(skeleton, &mut q, &format!("{side}_knee_flex"), legs.1);
        }
        q
    };
    // Stage 1: headings × arm poses, the nominal stature, shins upright, on a subsample.
    let nominal = models.first()?;
    let sample = subsample(points);
    let mut first: Vec<(f64, f64, (f64, f64, f64))> = Vec::new();
    for &h in &headings(place.heading_rad) {
        for arms in SEATED_ARM_HYPOTHESES_DEG {
            let mut q = pose(nominal, h, arms, SEATED_LEG_HYPOTHESES_DEG[0]);
            fit_levenberg_marquardt(&nominal.1, &mut q, &sample, shape, &quick);
            first.push((fit_score(&nominal.1, &q, &sample, shape, fit), q[3], arms));
        }
    }
    first.sort_by(|a, b| a.0.total_cmp(&b.0));
    // Stage 2: the best few × leg poses × statures, on all points.
    let mut best: Option<(f64, usize, Vec<f64>)> = None;
    for &(_, h, arms) in first.iter().take(STAGE_TWO_CANDIDATES) {
        for legs in SEATED_LEG_HYPOTHESES_DEG {
            for (m, model) in models.iter().enumerate() {
                let mut q = pose(model, h, arms, legs);
                fit_levenberg_marquardt(&model.1, &mut q, points, shape, &quick);
                let score = fit_score(&model.1, &q, points, shape, fit);
                if best.as_ref().is_none_or(|(s, _, _)| score < *s) {
                    best = Some((score, m, q));
                }
            }
        }
    }
    let (_, m, q) = best?;
    let (dimensions, skeleton) = models.into_iter().nth(m)?;
    Some(finish(dimensions, skeleton, q, points, shape, fit, Posture::Seated))
}

/// Every `len / HYPOTHESIS_POINTS`-th point.
fn subsample(points: &[Point3<f64>]) -> Vec<Point3<f64>> {
    let stride = points.len().div_ceil(HYPOTHESIS_POINTS).max(1);
    points.iter().step_by(stride).copied().collect()
}

/// The principal-axis pair, then every 45°.
fn headings(principal_rad: f64) -> Vec<f64> {
    let mut headings = vec![principal_rad, principal_rad + std::f64::consts::PI];
    headings.extend((0..8).map(|k| k as f64 * std::f64::consts::FRAC_PI_4));
    headings
}

/// Both arms to (shoulder flex, shoulder abduct, elbow flex) degrees.
fn set_arms(skeleton: &Skeleton, q: &mut [f64], arms: (f64, f64, f64)) {
    for side in ["l", "r"] {
        set_dof(skeleton, q, &format!("{side}_shoulder_flex"), arms.0);
        set_dof(skeleton, q, &format!("{side}_shoulder_abduct"), arms.1);
        set_dof(skeleton, q, &format!("{side}_elbow_flex"), arms.2);
    }
}

/// Re-estimates the radii, refines the pose with the full fit and scores it.
fn finish(
    dimensions: BodyDimensions,
    mut skeleton: Skeleton,
    mut q: Vec<f64>,
    points: &[Point3<f64>],
    shape: Option<&dyn ShapeDistance>,
    fit: &FitConfig,
    posture: Posture,
) -> Initialization {
    estimate_radii(&mut skeleton, &q, points);
    fit_levenberg_marquardt(&skeleton, &mut q, points, shape, fit);
    let score = fit_score(&skeleton, &q, points, shape, fit);
    Initialization { dimensions, skeleton, q, score, posture }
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
