//! Inverse kinematics: cyclic coordinate descent with several goals (thesis §4.3.2,
//! eqs. 4.1–4.5) and damped least squares on the analytic Jacobian.

use crate::skeleton::{DofKind, Marker, Skeleton};
use nalgebra::{DMatrix, DVector, Isometry3, Point3};

/// A point fixed on the body that should reach a world position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Goal {
    /// The body point (DOF frame and local position).
    pub marker: Marker,
    /// Where it should be (world, metres).
    pub target: Point3<f64>,
    /// Relative importance (> 0).
    pub weight: f64,
}

/// One goal of weight 1 per canonical joint: each of `skeleton`'s markers onto its joint in
/// `joints` (the best pose of a body for given joints, by inverse kinematics).
pub fn joint_goals(skeleton: &Skeleton, joints: &voxtrack_core::JointPositions) -> Vec<Goal> {
    skeleton
        .markers()
        .iter()
        .zip(&joints.positions)
        .map(|(m, t)| Goal { marker: *m, target: *t, weight: 1.0 })
        .collect()
}

/// What a solver did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkReport {
    /// Passes (CCD) or Gauss–Newton steps (DLS) taken.
    pub iterations: usize,
    /// Weighted RMS distance of the goals from their targets at the end (metres).
    pub rms_error_m: f64,
    /// Largest goal distance at the end (metres).
    pub max_error_m: f64,
    /// Whether the stop tolerance was met.
    pub converged: bool,
}

/// Moves a pose so that body points approach their goals, never leaving the joint limits.
pub trait IkSolver {
    /// Updates `q` in place (it must satisfy the limits on entry; it does on exit).
    fn solve(&self, skeleton: &Skeleton, q: &mut [f64], goals: &[Goal]) -> IkReport;
}

/// Distances of the goals from their targets for the given frames: (weighted RMS, max).
pub fn goal_errors(skeleton: &Skeleton, frames: &[Isometry3<f64>], goals: &[Goal]) -> (f64, f64) {
    let mut weighted = 0.0;
    let mut weights = 0.0;
    let mut max: f64 = 0.0;
    for goal in goals {
        let d = (skeleton.marker_position(frames, &goal.marker) - goal.target).norm();
        weighted += goal.weight * d * d;
        weights += goal.weight;
        max = max.max(d);
    }
    let rms = if weights > 0.0 { (weighted / weights).sqrt() } else { 0.0 };
    (rms, max)
}

/// How CCD combines the goals below a DOF into one step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GoalCombination {
    /// The thesis's rule (§4.3.2): each goal's optimal angle (eq. 4.4), averaged with weights
    /// proportional to goal weight × lever arm. Converges to a compromise, slowly.
    MeanAngle,
    /// The angle that minimises the weighted sum of squared goal distances exactly:
    /// `atan2(Σ w k3, Σ w (k2 − k1))`. Every DOF visit can only lower the error, so passes
    /// converge monotonically.
    LeastSquares,
}

/// Cyclic coordinate descent with several goals at once (thesis §4.3.2).
///
/// Each pass visits the DOFs from the effectors to the root. At each DOF, the goals below it
/// propose the rotation that best aligns (joint → effector) with (joint → goal) about the axis
/// (eqs. 4.1–4.4), combined by [`GoalCombination`]; the angle moves a fraction `alpha` of the
/// way (eq. 4.5), clamped to the limits. Prismatic DOFs move along their axis by the weighted
/// mean of the goal offsets projected on it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ccd {
    /// How goals are combined at a DOF.
    pub combination: GoalCombination,
    /// Fraction of the optimal step taken at each DOF (eq. 4.5; the thesis uses 0.1).
    pub alpha: f64,
    /// Maximum passes over the tree.
    pub max_passes: usize,
    /// Stop when the largest goal error is below this (metres).
    pub tolerance_m: f64,
    /// Stop when a pass improves the RMS error by less than this (metres).
    pub min_improvement_m: f64,
}

impl Default for Ccd {
    fn default() -> Self {
        Self {
            combination: GoalCombination::LeastSquares,
            alpha: 1.0,
            max_passes: 2000,
            tolerance_m: 1e-4,
            min_improvement_m: 1e-10,
        }
    }
}

impl Ccd {
    /// The thesis's configuration: angle averaging and α = 0.1 (eq. 4.5).
    pub fn thesis() -> Self {
        Self { combination: GoalCombination::MeanAngle, alpha: 0.1, ..Self::default() }
    }
}

/// Below this squared lever arm (m²) a goal gives no information about a rotation.
const CCD_MIN_LEVER_SQ_M2: f64 = 1e-12;

impl IkSolver for Ccd {
    fn solve(&self, skeleton: &Skeleton, q: &mut [f64], goals: &[Goal]) -> IkReport {
        let mut frames = skeleton.forward(q);
        let (mut rms, mut max) = goal_errors(skeleton, &frames, goals);
        let mut iterations = 0;
        while iterations < self.max_passes && max > self.tolerance_m {
            iterations += 1;
            for j in (0..skeleton.dof_count()).rev() {
                let dof = &skeleton.dofs()[j];
                let frame = &frames[j];
                let axis = frame.rotation * dof.axis.into_inner();
                let centre = Point3::from(frame.translation.vector);
                let mut step_sum = 0.0;
                let mut weight_sum = 0.0;
                // Least-squares accumulators: Σ w k3 and Σ w (k2 − k1).
                let mut sin_sum = 0.0;
                let mut cos_sum = 0.0;
                for goal in goals.iter().filter(|g| skeleton.is_ancestor(j, g.marker.dof)) {
                    let effector = skeleton.marker_position(&frames, &goal.marker);
                    match dof.kind {
                        DofKind::Revolute => {
                            let to_effector = effector - centre;
                            let to_goal = goal.target - centre;
                            // Components perpendicular to the axis decide the rotation.
                            let e = to_effector - axis * axis.dot(&to_effector);
                            let g = to_goal - axis * axis.dot(&to_goal);
                            if e.norm_squared() < CCD_MIN_LEVER_SQ_M2
                                || g.norm_squared() < CCD_MIN_LEVER_SQ_M2
                            {
                                continue;
                            }
                            // Eqs. 4.1–4.4: the angle turning e onto g about the axis.
                            let k3 = axis.dot(&e.cross(&g));
                            let k2_minus_k1 = e.dot(&g);
                            sin_sum += goal.weight * k3;
                            cos_sum += goal.weight * k2_minus_k1;
                            // Weight by lever arm so distant effectors, which this joint moves
                            // most, dominate (a point on the axis cannot be moved at all).
                            let w = goal.weight * e.norm();
                            step_sum += w * k3.atan2(k2_minus_k1);
                            weight_sum += w;
                        }
                        DofKind::Prismatic => {
                            step_sum += goal.weight * axis.dot(&(goal.target - effector));
                            weight_sum += goal.weight;
                        }
                    }
                }
                if weight_sum > 0.0 {
                    let step = match (dof.kind, self.combination) {
                        (DofKind::Revolute, GoalCombination::LeastSquares) => sin_sum.atan2(cos_sum),
                        _ => step_sum / weight_sum,
                    };
                    q[j] = dof.clamp(q[j] + self.alpha * step);
                    skeleton.forward_into(q, &mut frames);
                }
            }
            let (new_rms, new_max) = goal_errors(skeleton, &frames, goals);
            let improvement = rms - new_rms;
            rms = new_rms;
            max = new_max;
            if improvement.abs() < self.min_improvement_m {
                break;
            }
        }
        IkReport { iterations, rms_error_m: rms, max_error_m: max, converged: max <= self.tolerance_m }
    }
}

/// Damped least squares (Levenberg–Marquardt) on the analytic Jacobian of the goal points.
///
/// Each step solves `(JᵀWJ + λ²I) Δq = JᵀW e` and clamps the result to the limits; λ adapts
/// (halved after a step that lowers the error, multiplied by ten after one that does not, which
/// is undone). DOFs pinned at a limit and pushed outwards get no step, so they do not absorb the
/// update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DampedLeastSquares {
    /// Initial damping λ (metres).
    pub damping: f64,
    /// Maximum steps.
    pub max_iterations: usize,
    /// Stop when the largest goal error is below this (metres).
    pub tolerance_m: f64,
    /// Stop when a step changes the pose by less than this (radians or metres).
    pub min_step: f64,
}

impl Default for DampedLeastSquares {
    fn default() -> Self {
        Self { damping: 0.01, max_iterations: 200, tolerance_m: 1e-4, min_step: 1e-10 }
    }
}

/// Limits on the adaptive damping.
const DLS_MIN_DAMPING: f64 = 1e-6;
const DLS_MAX_DAMPING: f64 = 1e3;

/// The stacked 3×goals Jacobian of goal points w.r.t. every DOF (analytic, eq. 2.6).
pub fn goal_jacobian(skeleton: &Skeleton, frames: &[Isometry3<f64>], goals: &[Goal]) -> DMatrix<f64> {
    let n = skeleton.dof_count();
    let mut jacobian = DMatrix::zeros(3 * goals.len(), n);
    for (g, goal) in goals.iter().enumerate() {
        let point = skeleton.marker_position(frames, &goal.marker);
        for &j in skeleton.ancestry(goal.marker.dof) {
            let column = skeleton.point_derivative(frames, goal.marker.dof, &point, j);
            jacobian.fixed_view_mut::<3, 1>(3 * g, j).copy_from(&column);
        }
    }
    jacobian
}

impl IkSolver for DampedLeastSquares {
    fn solve(&self, skeleton: &Skeleton, q: &mut [f64], goals: &[Goal]) -> IkReport {
        let n = skeleton.dof_count();
        let mut frames = skeleton.forward(q);
        let (mut rms, mut max) = goal_errors(skeleton, &frames, goals);
        let mut lambda = self.damping;
        let mut iterations = 0;
        let mut trial = q.to_vec();
        while iterations < self.max_iterations && max > self.tolerance_m {
            iterations += 1;
            let jacobian = goal_jacobian(skeleton, &frames, goals);
            let mut residual = DVector::zeros(3 * goals.len());
            for (g, goal) in goals.iter().enumerate() {
                let e = goal.target - skeleton.marker_position(&frames, &goal.marker);
                let w = goal.weight.sqrt();
                residual.fixed_rows_mut::<3>(3 * g).copy_from(&(e * w));
            }
            let mut weighted_jacobian = jacobian;
            for (g, goal) in goals.iter().enumerate() {
                weighted_jacobian.rows_mut(3 * g, 3).scale_mut(goal.weight.sqrt());
            }
            let gradient = weighted_jacobian.transpose() * &residual;
            // Freeze DOFs at a limit whose gradient pushes them outwards.
            let free: Vec<bool> = (0..n)
                .map(|j| {
                    let d = &skeleton.dofs()[j];
                    !((q[j] >= d.max && gradient[j] > 0.0) || (q[j] <= d.min && gradient[j] < 0.0))
                })
                .collect();
            let normal = weighted_jacobian.transpose() * &weighted_jacobian;
            let mut accepted = false;
            while lambda <= DLS_MAX_DAMPING {
                let mut system = normal.clone();
                let mut rhs = gradient.clone();
                for j in 0..n {
                    system[(j, j)] += lambda * lambda;
                    if !free[j] {
                        system.row_mut(j).fill(0.0);
                        system.column_mut(j).fill(0.0);
                        system[(j, j)] = 1.0;
                        rhs[j] = 0.0;
                    }
                }
                let Some(step) = system.cholesky().map(|c| c.solve(&rhs)) else {
                    lambda *= 10.0;
                    continue;
                };
                for j in 0..n {
                    trial[j] = skeleton.dofs()[j].clamp(q[j] + step[j]);
                }
                skeleton.forward_into(&trial, &mut frames);
                let (new_rms, new_max) = goal_errors(skeleton, &frames, goals);
                if new_rms < rms {
                    let moved = trial.iter().zip(q.iter()).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
                    q.copy_from_slice(&trial);
                    rms = new_rms;
                    max = new_max;
                    lambda = (lambda * 0.5).max(DLS_MIN_DAMPING);
                    accepted = moved >= self.min_step;
                    break;
                }
                lambda *= 10.0;
            }
            skeleton.forward_into(q, &mut frames);
            if !accepted {
                break;
            }
        }
        IkReport { iterations, rms_error_m: rms, max_error_m: max, converged: max <= self.tolerance_m }
    }
}
