//! Segment lengths and capsule radii measured from the hull over several tracked frames.
//!
//! The initialization sizes the body from one number, the stature
//! ([`BodyDimensions::from_height`]), and that alone costs a perfect pose about 20 mm of joint
//! error. [`estimate_shape`] refits the main lengths ([`LENGTH_GROUPS`], both sides alike) and
//! radii ([`RADIUS_GROUPS`]) to the surface voxels of several frames at once:
//!
//! 1. every frame's pose is fitted to its voxels on the start model (Levenberg–Marquardt,
//!    [`fit_levenberg_marquardt`]);
//! 2. Levenberg–Marquardt on the shape factors and all the frames' poses together minimises
//!    the fitter's own robust cost summed over the frames ([`fit_residuals`]: voxel → capsule
//!    surface, and bone axes inside the hull), with a weak prior of the factors towards the
//!    start body, the fitter's prior of each pose towards where it started, and hard bounds
//!    ([`ShapeConfig::length_range`], [`ShapeConfig::radius_range`]) and joint limits; its
//!    Jacobian is by finite differences of the residuals (a pose's columns over its own frame
//!    only), so shape and pose move together instead of taking turns;
//! 3. [`ShapeConfig::rounds`] times (the poses refitted on the new model in between).
//!
//! A length is seen in the frames where its ends are: a straight arm shows the sum of upper
//! arm, forearm and hand, a bent one where the elbow is. Fitting all frames at once weighs
//! each frame by what it shows, so folded limbs do not need to be thrown out; frames whose
//! pose is wrong do harm, so the caller chooses well-fitted frames
//! ([`ShapeConfig::min_inlier_fraction`]).
//!
//! [`dimensions_from_joints`] is the oracle: the lengths measured on known joint positions;
//! [`pose_floor`] the error of the best pose on a body (no tracker does better on it).
//!
//! # What it is worth (measured, `examples/shape_study.rs` and `examples/shape_floor.rs`)
//! The floor of the height-proportion body is 23.4 mm on the 155 Bandai Namco clips, 21.9 mm
//! on CMU 131_*, 15–19 mm on the demo; with the truth's lengths it is 0–3 mm. A tracker given
//! the truth's lengths right after its initialization gains about 17 mm on the Bandai Namco
//! wave and raise clips (≈ 55 → 38 mm) but only 2.4 mm on the 25 s demo (45.2 → 42.8 mm).
//! The hull does not show those lengths: the fitter's cost is lowest on a body that is not the
//! truth's. On every clip the fit lowers the hips (trunk long, thigh short: the uniform thigh
//! capsule is too fat at the knee) and fattens the capsules, and both cost joint error; freed,
//! only the arm and width groups move the right way, and then mostly on Bandai Namco (their
//! shoulder joints are 10 cm from the midline, against 18 cm in the proportions): with those
//! groups free (the default), Bandai Namco wave and raise improve and the demo and CMU clips
//! get worse, which is why the tracker leaves the estimate off by default.

use crate::BodyError;
use crate::fit::{FitConfig, ShapeDistance, fit_levenberg_marquardt, fit_residual_jacobian, fit_residuals};
use crate::human::{BodyDimensions, human_skeleton};
use crate::ik::{DampedLeastSquares, IkSolver, joint_goals};
use crate::skeleton::Skeleton;
use nalgebra::{DMatrix, DVector, Point3};
use rayon::prelude::*;
use voxtrack_core::{CANONICAL_JOINT_COUNT, CanonicalJoint as J, JointPositions};

/// The length groups [`estimate_shape`] scales, in the order of
/// [`ShapeEstimate::length_factors`].
pub const LENGTH_GROUPS: [&str; 10] = [
    "upper_arm",
    "forearm",
    "hand",
    "thigh",
    "shin",
    "shoulder_width",
    "shoulder_drop",
    "hip_width",
    "trunk",
    "neck_head",
];

/// The radius groups [`estimate_shape`] scales, in the order of
/// [`ShapeEstimate::radius_factors`]; a bone belongs to the group its name ends with (`torso`:
/// pelvis, abdomen and chest; `head`: head and neck). Feet keep their radii.
pub const RADIUS_GROUPS: [&str; 7] = ["torso", "upper_arm", "forearm", "hand", "thigh", "shin", "head"];

const NL: usize = LENGTH_GROUPS.len();
const NR: usize = RADIUS_GROUPS.len();
/// Global parameters: length factors, then radius factors.
const NG: usize = NL + NR;

/// Options of [`estimate_shape`] and of the tracker's frame collection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShapeConfig {
    /// Frames the tracker collects before it estimates.
    pub frames: usize,
    /// Tracked frames between two collected ones (poses vary more over time).
    pub spacing: usize,
    /// A frame is collected only when at least this fraction of its voxels lies within
    /// [`FitConfig::outlier_distance_m`] of the fitted model …
    pub min_inlier_fraction: f64,
    /// … and their mean distance to its surface is at most this (metres).
    pub max_mean_distance_m: f64,
    /// Voxels per frame at most (evenly subsampled).
    pub max_points: usize,
    /// Alternations of pose fits and shape fit.
    pub rounds: usize,
    /// Levenberg–Marquardt steps on the shape per round.
    pub iterations: usize,
    /// Bounds of each length, as factors of the start body's.
    pub length_range: (f64, f64),
    /// Bounds of each radius, as factors of the start body's.
    pub radius_range: (f64, f64),
    /// Weight of the prior pulling every factor towards 1, per residual row and per unit of
    /// factor² (a factor 1.1 costs as much as `0.01 × prior_weight` on every row).
    pub prior_weight: f64,
    /// Which [`LENGTH_GROUPS`] are estimated; the others keep the start body's lengths
    /// (default: the arms, hands, shoulder width and drop, and hip width).
    pub free_lengths: [bool; NL],
    /// Which [`RADIUS_GROUPS`] are estimated; the others keep the start body's radii
    /// (default: none).
    pub free_radii: [bool; NR],
}

impl Default for ShapeConfig {
    fn default() -> Self {
        Self {
            frames: 8,
            spacing: 4,
            min_inlier_fraction: 0.95,
            max_mean_distance_m: 0.025,
            max_points: 800,
            rounds: 1,
            iterations: 6,
            length_range: (0.8, 1.25),
            radius_range: (0.7, 1.4),
            prior_weight: 1e-4,
            // Measured with examples/shape_study: every group and radius free, the demo's
            // first 8 s went 41.4 → 46.0 mm and 59 Bandai Namco clips (3 s) 59.9 → 60.0 mm;
            // these groups only, 41.4 → 41.6 mm and 62.6 → 61.0 mm on 84 clips (module docs).
            free_lengths: [true, true, true, false, false, true, true, true, false, false],
            free_radii: [false; NR],
        }
    }
}

/// One frame for [`estimate_shape`]: surface voxel centres, the shape for the model→data term,
/// and the pose fitted there (updated by the estimate).
#[derive(Debug, Clone)]
pub struct ShapeFrame<S> {
    /// Surface voxel centres (world metres).
    pub points: Vec<Point3<f64>>,
    /// The observed shape (e.g. the hull's [`crate::DistanceField`]).
    pub shape: Option<S>,
    /// The pose on the start model; on return, on the estimated model.
    pub q: Vec<f64>,
}

/// What [`estimate_shape`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct ShapeEstimate {
    /// The estimated dimensions (radius fields as the start's; the bones carry the radii).
    pub dimensions: BodyDimensions,
    /// The model built from them, with the estimated radii.
    pub skeleton: Skeleton,
    /// Factor of each [`LENGTH_GROUPS`] length against the start body.
    pub length_factors: [f64; NL],
    /// Factor of each [`RADIUS_GROUPS`] radius against the start body.
    pub radius_factors: [f64; NR],
    /// Mean squared residual over the frames before (start body, fitted poses) …
    pub cost_before: f64,
    /// … and after.
    pub cost_after: f64,
}

/// The fields of `d` that [`LENGTH_GROUPS`] group `group` scales together (empty for an index
/// past the last group).
pub fn length_group_mut(d: &mut BodyDimensions, group: usize) -> Vec<&mut f64> {
    match group {
        0 => vec![&mut d.upper_arm_m],
        1 => vec![&mut d.forearm_m],
        2 => vec![&mut d.hand_m],
        3 => vec![&mut d.thigh_m],
        4 => vec![&mut d.shin_m],
        5 => vec![&mut d.shoulder_half_width_m],
        6 => vec![&mut d.clavicle_drop_m],
        7 => vec![&mut d.hip_half_width_m],
        8 => vec![&mut d.pelvis_up_m, &mut d.lumbar_m, &mut d.thoracic_m],
        9 => vec![&mut d.neck_m, &mut d.head_centre_m],
        _ => Vec::new(),
    }
}

/// `reference` with each length group scaled by its factor.
pub fn scaled_dimensions(reference: &BodyDimensions, f: &[f64; NL]) -> BodyDimensions {
    let mut d = *reference;
    for (g, factor) in f.iter().enumerate() {
        for field in length_group_mut(&mut d, g) {
            *field *= factor;
        }
    }
    d
}

/// The [`RADIUS_GROUPS`] index of a bone, by its name.
fn radius_group(bone: &str) -> Option<usize> {
    let stem = bone.trim_start_matches("l_").trim_start_matches("r_");
    match stem {
        "pelvis" | "abdomen" | "chest" => Some(0),
        "neck" => Some(6),
        other => RADIUS_GROUPS.iter().position(|g| *g == other),
    }
}

/// The model of `factors` (lengths then radii): `reference` scaled, radii `start_radii` scaled.
struct ModelBuilder<'a> {
    reference: &'a BodyDimensions,
    start_radii: Vec<f64>,
    groups: Vec<Option<usize>>,
}

impl ModelBuilder<'_> {
    fn dimensions(&self, factors: &[f64]) -> BodyDimensions {
        let mut lengths = [1.0; NL];
        lengths.copy_from_slice(&factors[..NL]);
        scaled_dimensions(self.reference, &lengths)
    }

    fn build(&self, factors: &[f64]) -> Result<Skeleton, BodyError> {
        let mut skeleton = human_skeleton(&self.dimensions(factors))?;
        for ((bone, r), group) in skeleton.bones_mut().iter_mut().zip(&self.start_radii).zip(&self.groups) {
            bone.radius_m = r * group.map_or(1.0, |g| factors[NL + g]);
        }
        Ok(skeleton)
    }
}

fn all_residuals<S: ShapeDistance + Send + Sync>(
    skeleton: &Skeleton,
    frames: &[ShapeFrame<S>],
    fit: &FitConfig,
) -> Vec<Vec<f64>> {
    frames.par_iter().map(|f| pose_residuals(skeleton, f, &f.q, fit)).collect()
}

fn squared(rows: &[Vec<f64>]) -> f64 {
    rows.iter().flatten().map(|r| r * r).sum()
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Finite-difference step of a factor.
const FACTOR_STEP: f64 = 1e-4;

/// Residuals of one frame at pose `q`.
fn pose_residuals<S: ShapeDistance>(
    skeleton: &Skeleton,
    frame: &ShapeFrame<S>,
    q: &[f64],
    fit: &FitConfig,
) -> Vec<f64> {
    let mut out = Vec::new();
    let shape = frame.shape.as_ref().map(|s| s as &dyn ShapeDistance);
    fit_residuals(skeleton, q, &frame.points, shape, fit, &mut out);
    out
}

/// Joint Levenberg–Marquardt on the global factors and every frame's pose (each frame's
/// angles weakly held to where they start, as [`FitConfig::prior_weight`]); the Jacobian is by
/// finite differences of the residuals, so the cross terms between shape and pose are exact
/// to first order and the two do not have to take turns (a pose's columns are analytic,
/// [`fit_residual_jacobian`]).
fn fit_jointly<S: ShapeDistance + Send + Sync>(
    builder: &ModelBuilder,
    factors: &mut [f64; NG],
    frames: &mut [ShapeFrame<S>],
    fit: &FitConfig,
    config: &ShapeConfig,
) -> Result<(), BodyError> {
    let k = frames.len();
    let rows: usize = frames.iter().map(|f| f.points.len()).sum::<usize>().max(1);
    let prior = config.prior_weight * rows as f64;
    let bounds = |i: usize| if i < NL { config.length_range } else { config.radius_range };
    let mut skeleton = builder.build(factors)?;
    let m = skeleton.dof_count();
    let revolute: Vec<bool> =
        skeleton.dofs().iter().map(|d| d.kind == crate::skeleton::DofKind::Revolute).collect();
    let starts: Vec<Vec<f64>> = frames.iter().map(|f| f.q.clone()).collect();
    let cost_of = |f: &[f64; NG], poses: &[Vec<f64>], residuals: &[Vec<f64>]| {
        let shape_prior = prior * f.iter().map(|v| (v - 1.0) * (v - 1.0)).sum::<f64>();
        let pose_prior: f64 = poses
            .iter()
            .zip(&starts)
            .flat_map(|(q, q0)| {
                q.iter().zip(q0).zip(&revolute).map(|((a, b), r)| if *r { (a - b) * (a - b) } else { 0.0 })
            })
            .sum();
        squared(residuals) + shape_prior + fit.prior_weight * pose_prior
    };
    let residuals_at = |skeleton: &Skeleton, poses: &[Vec<f64>]| -> Vec<Vec<f64>> {
        frames.par_iter().zip(poses).map(|(f, q)| pose_residuals(skeleton, f, q, fit)).collect()
    };
    let mut poses = starts.clone();
    let mut residuals = residuals_at(&skeleton, &poses);
    let mut cost = cost_of(factors, &poses, &residuals);
    let mut lambda = 1e-3;
    let n = NG + m * k;
    let free: Vec<bool> = config.free_lengths.iter().chain(&config.free_radii).copied().collect();
    for _ in 0..config.iterations {
        // Jacobian columns: the globals over every frame, a frame's pose over that frame.
        let mut global_columns: Vec<Vec<Vec<f64>>> = Vec::with_capacity(NG);
        for (i, free) in free.iter().enumerate() {
            if !free {
                // A fixed factor: a zero column (its row of the normal equations is the prior).
                global_columns.push(residuals.iter().map(|r| vec![0.0; r.len()]).collect());
                continue;
            }
            let mut f = *factors;
            f[i] += FACTOR_STEP;
            let r = residuals_at(&builder.build(&f)?, &poses);
            global_columns.push(
                r.iter()
                    .zip(&residuals)
                    .map(|(a, b)| a.iter().zip(b).map(|(x, y)| (x - y) / FACTOR_STEP).collect())
                    .collect(),
            );
        }
        let pose_columns: Vec<Vec<Vec<f64>>> = frames
            .par_iter()
            .zip(&poses)
            .map(|(frame, q)| {
                let shape = frame.shape.as_ref().map(|s| s as &dyn ShapeDistance);
                fit_residual_jacobian(&skeleton, q, &frame.points, shape, fit)
            })
            .collect();
        let mut normal = DMatrix::<f64>::zeros(n, n);
        let mut gradient = DVector::<f64>::zeros(n);
        for a in 0..NG {
            gradient[a] = (0..k).map(|j| dot(&global_columns[a][j], &residuals[j])).sum::<f64>()
                + prior * (factors[a] - 1.0);
            normal[(a, a)] += prior;
            for b in a..NG {
                let v: f64 = (0..k).map(|j| dot(&global_columns[a][j], &global_columns[b][j])).sum();
                normal[(a, b)] += v;
                if a != b {
                    normal[(b, a)] += v;
                }
            }
        }
        for j in 0..k {
            let base = NG + m * j;
            for (a, col_a) in pose_columns[j].iter().enumerate() {
                let ia = base + a;
                gradient[ia] = dot(col_a, &residuals[j]);
                if revolute[a] {
                    gradient[ia] += fit.prior_weight * (poses[j][a] - starts[j][a]);
                    normal[(ia, ia)] += fit.prior_weight;
                }
                for (b, col_b) in pose_columns[j].iter().enumerate().skip(a) {
                    let v = dot(col_a, col_b);
                    normal[(ia, base + b)] += v;
                    if a != b {
                        normal[(base + b, ia)] += v;
                    }
                }
                for g in 0..NG {
                    let v = dot(col_a, &global_columns[g][j]);
                    normal[(ia, g)] = v;
                    normal[(g, ia)] = v;
                }
            }
        }
        let mut accepted = false;
        for _ in 0..6 {
            let mut system = normal.clone();
            for i in 0..n {
                system[(i, i)] += lambda * (1e-9 + normal[(i, i)]);
            }
            let Some(step) = system.cholesky().map(|c| c.solve(&(-&gradient))) else {
                lambda *= 10.0;
                continue;
            };
            let mut trial = *factors;
            for (i, t) in trial.iter_mut().enumerate() {
                let (lo, hi) = bounds(i);
                if free[i] {
                    *t = (*t + step[i]).clamp(lo, hi);
                }
            }
            let trial_poses: Vec<Vec<f64>> = poses
                .iter()
                .enumerate()
                .map(|(j, q)| {
                    let mut q: Vec<f64> =
                        q.iter().enumerate().map(|(d, v)| v + step[NG + m * j + d]).collect();
                    skeleton.clamp(&mut q);
                    q
                })
                .collect();
            let trial_skeleton = builder.build(&trial)?;
            let trial_residuals = residuals_at(&trial_skeleton, &trial_poses);
            let trial_cost = cost_of(&trial, &trial_poses, &trial_residuals);
            if trial_cost < cost {
                *factors = trial;
                poses = trial_poses;
                skeleton = trial_skeleton;
                residuals = trial_residuals;
                cost = trial_cost;
                lambda = (lambda * 0.3).max(1e-9);
                accepted = true;
                break;
            }
            lambda *= 10.0;
        }
        if !accepted {
            break;
        }
    }
    for (frame, q) in frames.iter_mut().zip(poses) {
        frame.q = q;
    }
    Ok(())
}

/// Refits every frame's pose on `skeleton` (in parallel).
fn fit_poses<S: ShapeDistance + Send + Sync>(
    skeleton: &Skeleton,
    frames: &mut [ShapeFrame<S>],
    fit: &FitConfig,
) {
    frames.par_iter_mut().for_each(|f| {
        let shape = f.shape.as_ref().map(|s| s as &dyn ShapeDistance);
        fit_levenberg_marquardt(skeleton, &mut f.q, &f.points, shape, fit);
    });
}

/// Estimates the [`LENGTH_GROUPS`] lengths and [`RADIUS_GROUPS`] radii of the person in
/// `frames`, starting from `reference` (the dimensions `start` was built from) and `start`'s
/// radii; each frame's pose is updated to the estimated model. Errors when there are no
/// frames, a pose does not fit the model, or a model cannot be built.
pub fn estimate_shape<S: ShapeDistance + Send + Sync>(
    reference: &BodyDimensions,
    start: &Skeleton,
    frames: &mut [ShapeFrame<S>],
    fit: &FitConfig,
    config: &ShapeConfig,
) -> Result<ShapeEstimate, BodyError> {
    if frames.is_empty() {
        return Err(BodyError::InvalidSkeleton { reason: "shape estimate without frames".into() });
    }
    if let Some(f) = frames.iter().find(|f| f.q.len() != start.dof_count()) {
        return Err(BodyError::InvalidSkeleton {
            reason: format!("a frame's pose has {} values, the model {} DOFs", f.q.len(), start.dof_count()),
        });
    }
    let reference_model = human_skeleton(reference)?;
    if reference_model.bones().len() != start.bones().len() {
        return Err(BodyError::InvalidSkeleton {
            reason: format!(
                "start model has {} bones, the human model {}",
                start.bones().len(),
                reference_model.bones().len()
            ),
        });
    }
    let builder = ModelBuilder {
        reference,
        start_radii: start.bones().iter().map(|b| b.radius_m).collect(),
        groups: start.bones().iter().map(|b| radius_group(&b.name)).collect(),
    };
    let rows: usize = frames.iter().map(|f| f.points.len()).sum::<usize>().max(1);
    let mut factors = [1.0; NG];
    let mut skeleton = builder.build(&factors)?;
    fit_poses(&skeleton, frames, fit);
    let cost_before = squared(&all_residuals(&skeleton, frames, fit)) / rows as f64;
    for _ in 0..config.rounds.max(1) {
        fit_jointly(&builder, &mut factors, frames, fit, config)?;
        skeleton = builder.build(&factors)?;
        fit_poses(&skeleton, frames, fit);
    }
    let cost_after = squared(&all_residuals(&skeleton, frames, fit)) / rows as f64;
    let mut length_factors = [1.0; NL];
    length_factors.copy_from_slice(&factors[..NL]);
    let mut radius_factors = [1.0; NR];
    radius_factors.copy_from_slice(&factors[NL..]);
    Ok(ShapeEstimate {
        dimensions: builder.dimensions(&factors),
        skeleton,
        length_factors,
        radius_factors,
        cost_before,
        cost_after,
    })
}

/// The median of `values` (`None` when empty).
fn median(mut values: Vec<f64>) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    values.sort_by(f64::total_cmp);
    Some(values[values.len() / 2])
}

/// The oracle's lengths: `reference` with each [`LENGTH_GROUPS`] length set to its median over
/// known joint positions (both sides pooled; the trunk and neck-head groups keep `reference`'s
/// split between their parts; hand length is not in the joints and is kept). A group whose
/// joints never give a finite length keeps `reference`'s value. Exact for joints on the
/// kinematic centres; [`crate::human_skeleton`]'s canonical joints sit off them by up to
/// 46 mm ([`crate::JOINT_CENTRE_OFFSETS_M`]), which the distances then include.
pub fn dimensions_from_joints(reference: &BodyDimensions, joints: &[JointPositions]) -> BodyDimensions {
    let pair = |a: J, b: J| -> Vec<f64> {
        joints.iter().map(|j| (j.get(a) - j.get(b)).norm()).filter(|v| v.is_finite() && *v > 0.0).collect()
    };
    let both = |l: (J, J), r: (J, J)| {
        let mut v = pair(l.0, l.1);
        v.extend(pair(r.0, r.1));
        median(v)
    };
    let mut d = *reference;
    if let Some(v) = both((J::LShoulder, J::LElbow), (J::RShoulder, J::RElbow)) {
        d.upper_arm_m = v;
    }
    if let Some(v) = both((J::LElbow, J::LWrist), (J::RElbow, J::RWrist)) {
        d.forearm_m = v;
    }
    if let Some(v) = both((J::LHip, J::LKnee), (J::RHip, J::RKnee)) {
        d.thigh_m = v;
    }
    if let Some(v) = both((J::LKnee, J::LAnkle), (J::RKnee, J::RAnkle)) {
        d.shin_m = v;
    }
    if let Some(v) = median(pair(J::LShoulder, J::RShoulder)) {
        d.shoulder_half_width_m = 0.5 * v;
    }
    if let Some(v) = median(pair(J::LHip, J::RHip)) {
        d.hip_half_width_m = 0.5 * v;
    }
    // The shoulders' midpoint below the neck joint: the clavicle drop.
    let drops: Vec<f64> = joints
        .iter()
        .map(|j| (j.get(J::Neck) - nalgebra::center(&j.get(J::LShoulder), &j.get(J::RShoulder))).norm())
        .filter(|v| v.is_finite())
        .collect();
    if let Some(v) = median(drops).filter(|v| *v > 1e-3) {
        d.clavicle_drop_m = v;
    }
    // Hip line → spine joint is pelvis_up + lumbar in the model; spine → neck is thoracic.
    if let Some(v) = median(pair(J::Pelvis, J::Spine)) {
        let f = v / (reference.pelvis_up_m + reference.lumbar_m);
        d.pelvis_up_m = reference.pelvis_up_m * f;
        d.lumbar_m = reference.lumbar_m * f;
    }
    if let Some(v) = median(pair(J::Spine, J::Neck)) {
        d.thoracic_m = v;
    }
    if let Some(v) = median(pair(J::Neck, J::Head)) {
        let f = v / (reference.neck_m + reference.head_centre_m);
        d.neck_m = reference.neck_m * f;
        d.head_centre_m = reference.head_centre_m * f;
    }
    d
}

/// The floor of a body: the mean error (metres) of each canonical joint over `truth` when the
/// model of `d` takes the best pose it can (damped least squares of its markers onto the truth
/// joints, each frame starting from the last; the first from four headings). No tracker can do
/// better on this body. Zeros when `truth` is empty.
pub fn pose_floor(
    d: &BodyDimensions,
    truth: &[JointPositions],
) -> Result<[f64; CANONICAL_JOINT_COUNT], BodyError> {
    let skeleton = human_skeleton(d)?;
    let solver = DampedLeastSquares { max_iterations: 100, ..DampedLeastSquares::default() };
    let goals = |joints: &JointPositions| joint_goals(&skeleton, joints);
    let errors = |q: &[f64], joints: &JointPositions| -> [f64; CANONICAL_JOINT_COUNT] {
        let fitted = skeleton.canonical_positions(&skeleton.forward(q));
        std::array::from_fn(|k| (fitted.positions[k] - joints.positions[k]).norm())
    };
    let total = |q: &[f64], joints: &JointPositions| errors(q, joints).iter().sum::<f64>();
    let mut per_joint = [0.0; CANONICAL_JOINT_COUNT];
    let Some(first) = truth.first() else { return Ok(per_joint) };
    let pelvis = first.get(J::Pelvis);
    let mut q = (0..4)
        .map(|k| {
            let heading = k as f64 * std::f64::consts::FRAC_PI_2;
            let mut q = crate::human::standing_pose(&skeleton, d, pelvis.x, pelvis.y, heading);
            solver.solve(&skeleton, &mut q, &goals(first));
            q
        })
        .min_by(|a, b| total(a, first).total_cmp(&total(b, first)))
        .unwrap_or_else(|| vec![0.0; skeleton.dof_count()]);
    for joints in truth {
        solver.solve(&skeleton, &mut q, &goals(joints));
        for (s, e) in per_joint.iter_mut().zip(errors(&q, joints)) {
            *s += e;
        }
    }
    per_joint.iter_mut().for_each(|v| *v /= truth.len() as f64);
    Ok(per_joint)
}

/// Where a frame is worth collecting for the shape: its fit explains the voxels well.
pub fn worth_collecting(inlier_fraction: f64, mean_distance_m: f64, config: &ShapeConfig) -> bool {
    inlier_fraction >= config.min_inlier_fraction && mean_distance_m <= config.max_mean_distance_m
}

/// Every `len / max`-th point (at most about `max`).
pub fn subsample_points(points: &[Point3<f64>], max: usize) -> Vec<Point3<f64>> {
    let stride = points.len().div_ceil(max.max(1)).max(1);
    points.iter().step_by(stride).copied().collect()
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::fit::Capsules;
    use crate::human::standing_pose;
    use nalgebra::Vector3;

    /// The exact shape of a posed model: distance to the union of its capsules.
    struct UnionOfCapsules(Capsules);

    impl ShapeDistance for UnionOfCapsules {
        fn distance_outside(&self, p: &Point3<f64>) -> f64 {
            self.0.nearest(p).map_or(0.0, |(_, _, d)| d.max(0.0))
        }
        fn gradient(&self, p: &Point3<f64>) -> Vector3<f64> {
            let h = 1e-4;
            Vector3::from_fn(|a, _| {
                let (mut plus, mut minus) = (*p, *p);
                plus[a] += h;
                minus[a] -= h;
                (self.distance_outside(&plus) - self.distance_outside(&minus)) / (2.0 * h)
            })
        }
    }

    fn capsules_of(skeleton: &Skeleton, q: &[f64]) -> Capsules {
        let frames = skeleton.forward(q);
        let segments: Vec<_> = skeleton.bones().iter().map(|b| skeleton.bone_segment(&frames, b)).collect();
        Capsules::new(skeleton.bones(), &segments)
    }

    /// Points on the surface of the union of the model's capsules, about `step` apart.
    fn surface_points(skeleton: &Skeleton, q: &[f64], step: f64) -> Vec<Point3<f64>> {
        let frames = skeleton.forward(q);
        let capsules = capsules_of(skeleton, q);
        let mut out = Vec::new();
        for bone in skeleton.bones() {
            let (a, b) = skeleton.bone_segment(&frames, bone);
            let axis = b - a;
            let len = axis.norm();
            let u = axis / len.max(1e-9);
            let v = u
                .cross(&Vector3::x())
                .try_normalize(1e-6)
                .unwrap_or_else(|| u.cross(&Vector3::y()).normalize());
            let w = u.cross(&v);
            let r = bone.radius_m;
            let around = ((2.0 * std::f64::consts::PI * r / step).ceil() as usize).max(6);
            // Cylinder, then the two caps (rings of latitude).
            let along = ((len / step).ceil() as usize).max(1);
            let mut candidates = Vec::new();
            for i in 0..=along {
                let c = a + axis * (i as f64 / along as f64);
                for j in 0..around {
                    let t = 2.0 * std::f64::consts::PI * j as f64 / around as f64;
                    candidates.push(c + (v * t.cos() + w * t.sin()) * r);
                }
            }
            let rings = ((0.5 * std::f64::consts::PI * r / step).ceil() as usize).max(2);
            for (end, dir) in [(a, -u), (b, u)] {
                for i in 1..=rings {
                    let phi = 0.5 * std::f64::consts::PI * i as f64 / rings as f64;
                    let n = ((around as f64 * phi.cos()).ceil() as usize).max(1);
                    for j in 0..n {
                        let t = 2.0 * std::f64::consts::PI * j as f64 / n as f64;
                        let radial = (v * t.cos() + w * t.sin()) * phi.cos() + dir * phi.sin();
                        candidates.push(end + radial * r);
                    }
                }
            }
            out.extend(
                candidates.into_iter().filter(|p| capsules.nearest(p).is_some_and(|(_, _, d)| d > -1e-6)),
            );
        }
        out
    }

    fn set(skeleton: &Skeleton, q: &mut [f64], name: &str, deg: f64) {
        let i = skeleton.dof_index(name).unwrap();
        q[i] = deg.to_radians();
    }

    /// Poses that show every length: arms out and bent, a knee bent, a stride.
    fn poses(skeleton: &Skeleton, d: &BodyDimensions) -> Vec<Vec<f64>> {
        let specs: [&[(&str, f64)]; 4] = [
            &[("l_shoulder_abduct", 80.0), ("r_shoulder_abduct", 80.0), ("l_hip_flex", 30.0)],
            &[
                ("l_shoulder_abduct", 60.0),
                ("l_elbow_flex", 90.0),
                ("r_shoulder_flex", 70.0),
                ("r_elbow_flex", 60.0),
                ("r_hip_flex", 50.0),
                ("r_knee_flex", 70.0),
            ],
            &[
                ("l_shoulder_flex", 40.0),
                ("l_shoulder_abduct", 30.0),
                ("r_shoulder_abduct", 45.0),
                ("r_elbow_flex", 100.0),
                ("l_hip_flex", 20.0),
                ("r_hip_flex", -15.0),
                ("l_knee_flex", 40.0),
            ],
            &[
                ("l_shoulder_abduct", 120.0),
                ("r_shoulder_abduct", 30.0),
                ("r_elbow_flex", 30.0),
                ("l_hip_abduct", 25.0),
                ("r_knee_flex", 30.0),
            ],
        ];
        specs
            .iter()
            .enumerate()
            .map(|(k, spec)| {
                let mut q = standing_pose(skeleton, d, 0.1 * k as f64, -0.05, 0.4 * k as f64);
                for (name, deg) in spec.iter() {
                    set(skeleton, &mut q, name, *deg);
                }
                q
            })
            .collect()
    }

    #[test]
    fn recovers_lengths_of_a_known_body() {
        let reference = BodyDimensions::from_height(1.75);
        // A body unlike the proportions: long arms, short thighs, broad shoulders, narrow hips.
        let truth_factors = [1.12, 0.92, 1.0, 0.9, 1.08, 1.12, 1.0, 0.88, 1.05, 1.0];
        let truth = scaled_dimensions(&reference, &truth_factors);
        let truth_model = human_skeleton(&truth).unwrap();
        let start = human_skeleton(&reference).unwrap();
        let mut frames: Vec<ShapeFrame<UnionOfCapsules>> = poses(&truth_model, &truth)
            .into_iter()
            .map(|q| {
                let points = surface_points(&truth_model, &q, 0.03);
                let shape = UnionOfCapsules(capsules_of(&truth_model, &q));
                let mut start_q = q.clone();
                // The poses as a tracker would have them: a little off.
                for v in start_q.iter_mut().skip(6) {
                    *v += 0.03;
                }
                start.clamp(&mut start_q);
                ShapeFrame { points: subsample_points(&points, 1200), shape: Some(shape), q: start_q }
            })
            .collect();
        let fit = FitConfig::default();
        let config = ShapeConfig {
            prior_weight: 1e-6,
            free_lengths: [true; NL],
            free_radii: [true; NR],
            ..ShapeConfig::default()
        };
        let estimate = estimate_shape(&reference, &start, &mut frames, &fit, &config).unwrap();
        assert!(estimate.cost_after < estimate.cost_before, "{estimate:?}");
        let e = &estimate.dimensions;
        let r = &reference;
        let checks = [
            ("upper arm", e.upper_arm_m, truth.upper_arm_m, r.upper_arm_m),
            ("forearm", e.forearm_m, truth.forearm_m, r.forearm_m),
            ("thigh", e.thigh_m, truth.thigh_m, r.thigh_m),
            ("shin", e.shin_m, truth.shin_m, r.shin_m),
            (
                "shoulder half width",
                e.shoulder_half_width_m,
                truth.shoulder_half_width_m,
                r.shoulder_half_width_m,
            ),
            ("hip half width", e.hip_half_width_m, truth.hip_half_width_m, r.hip_half_width_m),
            ("thoracic", e.thoracic_m, truth.thoracic_m, r.thoracic_m),
        ];
        for (name, got, want, start) in checks {
            eprintln!("{name}: start {start:.4}, estimated {got:.4}, truth {want:.4}");
        }
        for (name, got, want, start) in checks {
            // Within 1 cm, and at most a third of the start's error when that was larger.
            let error = (got - want).abs();
            assert!(
                error < 0.01 && (error <= (start - want).abs() / 3.0 || (start - want).abs() < 0.01),
                "{name}: start {start:.3} m, estimated {got:.3} m, truth {want:.3} m; {:?}",
                estimate.length_factors
            );
        }
        for f in frames.iter() {
            assert!(estimate.skeleton.within_limits(&f.q, 1e-9));
        }
    }

    #[test]
    fn analytic_pose_jacobian_matches_finite_differences() {
        let d = BodyDimensions::from_height(1.75);
        let model = human_skeleton(&d).unwrap();
        let fit = FitConfig::default();
        for q in poses(&model, &d) {
            let points = surface_points(&model, &q, 0.04);
            let shape = UnionOfCapsules(capsules_of(&model, &q));
            // Residuals away from zero: the pose a little off the shape.
            let mut at = q.clone();
            for (k, v) in at.iter_mut().enumerate().skip(6) {
                *v += if k % 2 == 0 { 0.05 } else { -0.04 };
            }
            model.clamp(&mut at);
            let analytic = fit_residual_jacobian(&model, &at, &points, Some(&shape), &fit);
            let (mut base, mut moved) = (Vec::new(), Vec::new());
            fit_residuals(&model, &at, &points, Some(&shape), &fit, &mut base);
            let (mut diff, mut norm) = (0.0, 0.0);
            for (j, column) in analytic.iter().enumerate() {
                let h = if at[j] + 1e-6 <= model.dofs()[j].max { 1e-6 } else { -1e-6 };
                let mut q2 = at.clone();
                q2[j] += h;
                fit_residuals(&model, &q2, &points, Some(&shape), &fit, &mut moved);
                for ((a, m), b) in column.iter().zip(&moved).zip(&base) {
                    let f = (m - b) / h;
                    diff += (a - f) * (a - f);
                    norm += f * f;
                }
            }
            assert!(norm > 0.0);
            assert!((diff / norm).sqrt() < 0.05, "relative difference {}", (diff / norm).sqrt());
        }
    }

    #[test]
    fn oracle_lengths_from_joints_of_a_known_body() {
        let reference = BodyDimensions::from_height(1.7);
        let truth = scaled_dimensions(&reference, &[1.1, 0.95, 1.0, 1.05, 0.9, 1.1, 1.2, 0.9, 1.1, 0.95]);
        // Joints on the kinematic centres: the segment lengths are then their distances.
        let model = crate::human::human_skeleton_with_offsets(&truth, &[[0.0; 3]; 16]).unwrap();
        let joints: Vec<JointPositions> =
            poses(&model, &truth).iter().map(|q| model.canonical_positions(&model.forward(q))).collect();
        let d = dimensions_from_joints(&reference, &joints);
        for (got, want) in [
            (d.upper_arm_m, truth.upper_arm_m),
            (d.forearm_m, truth.forearm_m),
            (d.thigh_m, truth.thigh_m),
            (d.shin_m, truth.shin_m),
            (d.shoulder_half_width_m, truth.shoulder_half_width_m),
            (d.hip_half_width_m, truth.hip_half_width_m),
            (d.clavicle_drop_m, truth.clavicle_drop_m),
            (d.thoracic_m, truth.thoracic_m),
            (d.lumbar_m, truth.lumbar_m),
            (d.neck_m, truth.neck_m),
        ] {
            assert!((got - want).abs() < 1e-9, "{got} vs {want}");
        }
    }

    #[test]
    fn floor_is_zero_on_the_true_body_and_not_on_another() {
        let reference = BodyDimensions::from_height(1.7);
        let truth = scaled_dimensions(&reference, &[1.1, 0.95, 1.0, 1.05, 0.9, 1.1, 1.2, 0.9, 1.1, 0.95]);
        let model = human_skeleton(&truth).unwrap();
        let joints: Vec<JointPositions> =
            poses(&model, &truth).iter().map(|q| model.canonical_positions(&model.forward(q))).collect();
        let on_truth = pose_floor(&truth, &joints).unwrap();
        assert!(on_truth.iter().all(|e| *e < 1e-3), "{on_truth:?}");
        let on_reference = pose_floor(&reference, &joints).unwrap();
        assert!(on_reference.iter().sum::<f64>() / 16.0 > 0.005, "{on_reference:?}");
        assert_eq!(pose_floor(&truth, &[]).unwrap(), [0.0; 16]);
    }

    #[test]
    fn bad_input_is_an_error() {
        let reference = BodyDimensions::from_height(1.75);
        let start = human_skeleton(&reference).unwrap();
        let fit = FitConfig::default();
        let config = ShapeConfig::default();
        let mut none: Vec<ShapeFrame<UnionOfCapsules>> = Vec::new();
        assert!(estimate_shape(&reference, &start, &mut none, &fit, &config).is_err());
        let mut short =
            vec![ShapeFrame::<UnionOfCapsules> { points: Vec::new(), shape: None, q: vec![0.0; 3] }];
        assert!(estimate_shape(&reference, &start, &mut short, &fit, &config).is_err());
    }

    #[test]
    fn every_bone_but_the_feet_has_a_radius_group() {
        let model = human_skeleton(&BodyDimensions::from_height(1.75)).unwrap();
        for bone in model.bones() {
            assert_eq!(radius_group(&bone.name).is_none(), bone.name.ends_with("foot"), "{}", bone.name);
        }
    }
}
