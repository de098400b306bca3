//! Fitting the body model to voxels (thesis §4.3.3).
//!
//! Two fitters share one interface, both starting from the previous (or predicted) pose:
//! - [`fit_attraction`]: the thesis's attraction scheme — every voxel pulls every bone with
//!   weight 1 within `d_min`, `(d_min/d)³` up to `d_max`, 0 beyond; the pulls on each bone are
//!   shared between its two ends by where they act, and the ends are moved by CCD.
//! - [`fit_levenberg_marquardt`]: robust Levenberg–Marquardt on the distance of each voxel to
//!   the surface of its nearest capsule, with a model→data term that keeps every bone inside
//!   the hull and a weak prior towards the start pose; limits are hard.

use crate::Goal;
use crate::ik::{Ccd, GoalCombination, IkSolver};
use crate::skeleton::{Bone, Marker, Skeleton};
use nalgebra::{DMatrix, DVector, Isometry3, Point3, Vector3};

/// Where a point is relative to the observed shape, for the model→data term.
pub trait ShapeDistance {
    /// Distance (metres) from `point` to the nearest occupied voxel; 0 inside the shape.
    fn distance_outside(&self, point: &Point3<f64>) -> f64;
    /// The gradient of [`ShapeDistance::distance_outside`] at `point` (zero inside).
    fn gradient(&self, point: &Point3<f64>) -> Vector3<f64>;
}

/// Options of the Levenberg–Marquardt fitter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitConfig {
    /// Gauss–Newton steps at most.
    pub max_iterations: usize,
    /// Voxels further than this from every capsule surface are ignored (metres).
    pub outlier_distance_m: f64,
    /// Huber threshold of the voxel→capsule residual for voxels inside a capsule (metres).
    pub huber_m: f64,
    /// Huber threshold for voxels outside every capsule (metres). The hull is a superset of
    /// the body, so voxels outside the model are often phantom volume: they pull weakly.
    pub outside_huber_m: f64,
    /// Weight of voxels inside a capsule relative to those outside: the model should not
    /// poke out of the hull's surface.
    pub penetration_weight: f64,
    /// How far inside the shape's surface a surface voxel's centre lies on average (half a
    /// voxel); residuals are measured from there (metres).
    pub surface_offset_m: f64,
    /// Weight of the model→data term (per sample, relative to a voxel residual).
    pub inside_weight: f64,
    /// Samples along each bone axis for the model→data term.
    pub samples_per_bone: usize,
    /// Weight of the prior pulling angles towards the start pose (per radian²).
    pub prior_weight: f64,
    /// Huber threshold of point goals (metres): a wrong measurement pulls linearly, not
    /// quadratically.
    pub goal_huber_m: f64,
    /// Initial damping.
    pub damping: f64,
    /// Stop when a step moves no DOF more than this (radians or metres).
    pub min_step: f64,
}

impl Default for FitConfig {
    fn default() -> Self {
        Self {
            max_iterations: 12,
            outlier_distance_m: 0.15,
            huber_m: 0.02,
            outside_huber_m: 0.02,
            penetration_weight: 1.0,
            surface_offset_m: 0.01,
            inside_weight: 4.0,
            samples_per_bone: 5,
            prior_weight: 0.05,
            goal_huber_m: 0.05,
            damping: 1.0,
            min_step: 1e-5,
        }
    }
}

/// What a fit did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitReport {
    /// Steps taken.
    pub iterations: usize,
    /// Mean |voxel → nearest capsule surface| over inlier voxels at the end (metres).
    pub mean_distance_m: f64,
    /// Fraction of voxels within `outlier_distance_m` of the model at the end.
    pub inlier_fraction: f64,
}

/// Closest point to `p` on segment [a, b] and its parameter in [0, 1].
pub fn closest_on_segment(p: &Point3<f64>, a: &Point3<f64>, b: &Point3<f64>) -> (Point3<f64>, f64) {
    let ab = b - a;
    let len2 = ab.norm_squared();
    let t = if len2 > 0.0 { ((p - a).dot(&ab) / len2).clamp(0.0, 1.0) } else { 0.0 };
    (a + ab * t, t)
}

/// World capsule axes of every bone for the given frames.
fn bone_segments(skeleton: &Skeleton, frames: &[Isometry3<f64>]) -> Vec<(Point3<f64>, Point3<f64>)> {
    skeleton.bones().iter().map(|b| skeleton.bone_segment(frames, b)).collect()
}

/// The `n` points of the model→data term along a bone axis [a, b] (centres of `n` equal parts).
fn bone_samples(a: &Point3<f64>, b: &Point3<f64>, n: usize) -> impl Iterator<Item = Point3<f64>> + use<> {
    let (a, b) = (*a, *b);
    (0..n).map(move |s| a + (b - a) * ((s as f64 + 0.5) / n as f64))
}

/// The capsules of one pose, laid out for [`Capsules::nearest`].
#[derive(Debug, Clone, PartialEq)]
pub struct Capsules {
    start: Vec<[f64; 3]>,
    axis: Vec<[f64; 3]>,
    inv_len2: Vec<f64>,
    radius: Vec<f64>,
}

impl Capsules {
    /// The capsules of `bones` with world axes `segments`.
    pub fn new(bones: &[Bone], segments: &[(Point3<f64>, Point3<f64>)]) -> Self {
        let start = segments.iter().map(|(a, _)| [a.x, a.y, a.z]).collect();
        let axis: Vec<[f64; 3]> = segments.iter().map(|(a, b)| [b.x - a.x, b.y - a.y, b.z - a.z]).collect();
        let inv_len2 = axis
            .iter()
            .map(|v| {
                let l2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
                if l2 > 0.0 { 1.0 / l2 } else { 0.0 }
            })
            .collect();
        let radius = bones.iter().map(|b| b.radius_m).collect();
        Self { start, axis, inv_len2, radius }
    }

    /// [`nearest_capsule`], fast: compares squared distances (`|p − c| − r < best` ⇔
    /// `|p − c|² < (best + r)²` when `best + r > 0`) so only improving capsules take a square
    /// root. Same result as the reference up to rounding.
    pub fn nearest(&self, p: &Point3<f64>) -> Option<(usize, Point3<f64>, f64)> {
        let mut best_i = usize::MAX;
        let mut best_d = f64::INFINITY;
        let mut best_t = 0.0;
        for i in 0..self.radius.len() {
            let a = self.start[i];
            let v = self.axis[i];
            let w = [p.x - a[0], p.y - a[1], p.z - a[2]];
            let t = ((w[0] * v[0] + w[1] * v[1] + w[2] * v[2]) * self.inv_len2[i]).clamp(0.0, 1.0);
            let e = [w[0] - v[0] * t, w[1] - v[1] * t, w[2] - v[2] * t];
            let dist2 = e[0] * e[0] + e[1] * e[1] + e[2] * e[2];
            let bound = best_d + self.radius[i];
            if best_i == usize::MAX || (bound > 0.0 && dist2 < bound * bound) {
                let d = dist2.sqrt() - self.radius[i];
                if d < best_d {
                    best_i = i;
                    best_d = d;
                    best_t = t;
                }
            }
        }
        (best_i != usize::MAX).then(|| {
            let a = self.start[best_i];
            let v = self.axis[best_i];
            (best_i, Point3::new(a[0] + v[0] * best_t, a[1] + v[1] * best_t, a[2] + v[2] * best_t), best_d)
        })
    }
}

/// The nearest capsule: (bone index, closest axis point, signed distance to its surface). The
/// plain reference of [`Capsules::nearest`].
pub fn nearest_capsule(
    bones: &[Bone],
    segments: &[(Point3<f64>, Point3<f64>)],
    p: &Point3<f64>,
) -> Option<(usize, Point3<f64>, f64)> {
    let mut best: Option<(usize, Point3<f64>, f64)> = None;
    for (i, (bone, (a, b))) in bones.iter().zip(segments).enumerate() {
        let (c, _) = closest_on_segment(p, a, b);
        let d = (p - c).norm() - bone.radius_m;
        if best.is_none_or(|(_, _, best_d)| d < best_d) {
            best = Some((i, c, d));
        }
    }
    best
}

/// Mean distance of inlier voxels to the model and the inlier fraction.
pub fn fit_quality(
    skeleton: &Skeleton,
    q: &[f64],
    points: &[Point3<f64>],
    outlier_distance_m: f64,
) -> FitReport {
    let frames = skeleton.forward(q);
    let segments = bone_segments(skeleton, &frames);
    let capsules = Capsules::new(skeleton.bones(), &segments);
    quality_of(points.iter().map(|p| capsules.nearest(p)), points.len(), outlier_distance_m)
}

/// [`fit_quality`] from each point's nearest capsule.
fn quality_of(nearest: impl Iterator<Item = Nearest>, count: usize, outlier_distance_m: f64) -> FitReport {
    let mut sum = 0.0;
    let mut inliers = 0usize;
    for (_, _, d) in nearest.flatten() {
        if d.abs() <= outlier_distance_m {
            sum += d.abs();
            inliers += 1;
        }
    }
    FitReport {
        iterations: 0,
        mean_distance_m: if inliers > 0 { sum / inliers as f64 } else { f64::INFINITY },
        inlier_fraction: if count == 0 { 0.0 } else { inliers as f64 / count as f64 },
    }
}

/// A point's nearest capsule (bone index, closest axis point, signed distance to its surface),
/// as [`Capsules::nearest`] gives it.
type Nearest = Option<(usize, Point3<f64>, f64)>;

/// Accumulates one scalar residual `r` with gradient row `row` (over `dofs`) into JᵀJ and Jᵀr.
fn accumulate(
    normal: &mut DMatrix<f64>,
    gradient: &mut DVector<f64>,
    dofs: &[usize],
    row: &[f64],
    r: f64,
    w: f64,
) {
    for (a, &i) in dofs.iter().enumerate() {
        gradient[i] += w * row[a] * r;
        for (b, &j) in dofs.iter().enumerate() {
            normal[(i, j)] += w * row[a] * row[b];
        }
    }
}

/// Huber loss of `a = |r|` and its IRLS weight.
fn huber(a: f64, threshold: f64) -> (f64, f64) {
    if a <= threshold { (a * a, 1.0) } else { (threshold * (2.0 * a - threshold), threshold / a) }
}

/// The asymmetric robust loss of a signed voxel→capsule-surface distance `d` (positive: the
/// voxel is outside the model) and its IRLS weight.
fn data_loss(d: f64, config: &FitConfig) -> (f64, f64) {
    let d = d + config.surface_offset_m;
    let a = d.abs().min(config.outlier_distance_m);
    if d >= 0.0 {
        huber(a, config.outside_huber_m)
    } else {
        let (cost, weight) = huber(a, config.huber_m);
        (config.penetration_weight * cost, config.penetration_weight * weight)
    }
}

/// The cost the LM fitter minimises (for accepting or rejecting steps), also writing each
/// point's nearest capsule at `q` into `nearest` when given (for the normal equations at the
/// same pose: [`normal_equations_from`]).
#[allow(clippy::too_many_arguments)]
fn fit_cost(
    skeleton: &Skeleton,
    q: &[f64],
    start: &[f64],
    points: &[Point3<f64>],
    shape: Option<&dyn ShapeDistance>,
    goals: &[Goal],
    config: &FitConfig,
    nearest: Option<&mut Vec<Nearest>>,
) -> f64 {
    let frames = skeleton.forward(q);
    let goal_cost: f64 = goals
        .iter()
        .map(|g| {
            let a = (skeleton.marker_position(&frames, &g.marker) - g.target).norm();
            g.weight * huber(a, config.goal_huber_m).0
        })
        .sum();
    let segments = bone_segments(skeleton, &frames);
    let capsules = Capsules::new(skeleton.bones(), &segments);
    use rayon::prelude::*;
    let chunk_cost = |chunk: &[Point3<f64>], mut kept: Option<&mut [Nearest]>| {
        let mut sum = 0.0;
        for (i, p) in chunk.iter().enumerate() {
            let found = capsules.nearest(p);
            if let Some(kept) = kept.as_deref_mut() {
                kept[i] = found;
            }
            if let Some((_, _, d)) = found {
                sum += data_loss(d, config).0;
            }
        }
        sum
    };
    let parallel = points.len() > PARALLEL_MIN_POINTS;
    let chunk_costs: Vec<f64> = match nearest {
        Some(kept) => {
            kept.clear();
            kept.resize(points.len(), None);
            if parallel {
                points
                    .par_chunks(POINTS_PER_CHUNK)
                    .zip(kept.par_chunks_mut(POINTS_PER_CHUNK))
                    .map(|(chunk, kept)| chunk_cost(chunk, Some(kept)))
                    .collect()
            } else {
                points
                    .chunks(POINTS_PER_CHUNK)
                    .zip(kept.chunks_mut(POINTS_PER_CHUNK))
                    .map(|(chunk, kept)| chunk_cost(chunk, Some(kept)))
                    .collect()
            }
        }
        None if parallel => {
            points.par_chunks(POINTS_PER_CHUNK).map(|chunk| chunk_cost(chunk, None)).collect()
        }
        None => points.chunks(POINTS_PER_CHUNK).map(|chunk| chunk_cost(chunk, None)).collect(),
    };
    // Summed in chunk order, so the result does not depend on thread scheduling.
    let mut cost: f64 = chunk_costs.into_iter().sum();
    if let Some(shape) = shape {
        for (a, b) in &segments {
            for x in bone_samples(a, b, config.samples_per_bone) {
                let d = shape.distance_outside(&x);
                cost += config.inside_weight * d * d;
            }
        }
    }
    for (j, dof) in skeleton.dofs().iter().enumerate() {
        if dof.kind == crate::DofKind::Revolute {
            let e = q[j] - start[j];
            cost += config.prior_weight * e * e;
        }
    }
    cost + goal_cost
}

/// The data cost of a pose per voxel, without the prior: robust voxel→capsule distances plus the
/// model→data term (lower is better; compares hypotheses at initialization).
pub fn fit_score(
    skeleton: &Skeleton,
    q: &[f64],
    points: &[Point3<f64>],
    shape: Option<&dyn ShapeDistance>,
    config: &FitConfig,
) -> f64 {
    let config = FitConfig { prior_weight: 0.0, ..*config };
    fit_cost(skeleton, q, q, points, shape, &[], &config, None) / points.len().max(1) as f64
}

/// The data residuals of a pose, one per voxel then `samples_per_bone` per bone, written into
/// `out` (cleared first): each voxel's signed root of its robust loss (the sign of its distance
/// to the capsule surface), and each bone sample's `√inside_weight ×` distance outside the
/// shape (0 without a shape). Their squares sum to [`fit_score`] × the number of voxels, and
/// the layout depends only on the numbers of voxels and bones, so residuals of two models can
/// be differenced (the shape fit's finite-difference Jacobian).
pub fn fit_residuals(
    skeleton: &Skeleton,
    q: &[f64],
    points: &[Point3<f64>],
    shape: Option<&dyn ShapeDistance>,
    config: &FitConfig,
    out: &mut Vec<f64>,
) {
    out.clear();
    let frames = skeleton.forward(q);
    let segments = bone_segments(skeleton, &frames);
    let capsules = Capsules::new(skeleton.bones(), &segments);
    out.extend(points.iter().map(|p| match capsules.nearest(p) {
        Some((_, _, d)) => (d + config.surface_offset_m).signum() * data_loss(d, config).0.sqrt(),
        None => 0.0,
    }));
    let root_weight = config.inside_weight.max(0.0).sqrt();
    for (a, b) in &segments {
        out.extend(
            bone_samples(a, b, config.samples_per_bone)
                .map(|x| shape.map_or(0.0, |s| root_weight * s.distance_outside(&x))),
        );
    }
}

/// d[`fit_residuals`]/dq: one column per DOF (rows as [`fit_residuals`]), analytic: a voxel's
/// residual moves with the closest point of its nearest capsule (`−n · dc/dq`, times the
/// derivative of the signed root of its loss; 0 beyond [`FitConfig::outlier_distance_m`]), a
/// bone sample's with the shape's gradient. The plain reference is a finite difference of
/// [`fit_residuals`] (the shape module's tests compare them).
pub fn fit_residual_jacobian(
    skeleton: &Skeleton,
    q: &[f64],
    points: &[Point3<f64>],
    shape: Option<&dyn ShapeDistance>,
    config: &FitConfig,
) -> Vec<Vec<f64>> {
    let frames = skeleton.forward(q);
    let segments = bone_segments(skeleton, &frames);
    let capsules = Capsules::new(skeleton.bones(), &segments);
    let rows = points.len() + segments.len() * config.samples_per_bone;
    let mut columns = vec![vec![0.0; rows]; skeleton.dof_count()];
    for (i, p) in points.iter().enumerate() {
        let Some((bone_index, c, d)) = capsules.nearest(p) else { continue };
        let signed = d + config.surface_offset_m;
        let Some(n) = residual_direction(p, &c, signed.abs(), config) else { continue };
        // ρ = sign · √loss: the quadratic part is √w · d, the linear part's derivative √w·t/√loss'.
        let (threshold, w) = if signed >= 0.0 {
            (config.outside_huber_m, 1.0)
        } else {
            (config.huber_m, config.penetration_weight)
        };
        let a = signed.abs();
        let slope = if a <= threshold {
            w.sqrt()
        } else {
            let loss = w * threshold * (2.0 * a - threshold);
            if loss > 0.0 { w * threshold / loss.sqrt() } else { 0.0 }
        };
        let bone = &skeleton.bones()[bone_index];
        for &j in skeleton.ancestry(bone.dof) {
            columns[j][i] = -slope * n.dot(&skeleton.point_derivative(&frames, bone.dof, &c, j));
        }
    }
    if let Some(shape) = shape {
        let root_weight = config.inside_weight.max(0.0).sqrt();
        for (k, (bone, (a, b))) in skeleton.bones().iter().zip(&segments).enumerate() {
            for (s, x) in bone_samples(a, b, config.samples_per_bone).enumerate() {
                if shape.distance_outside(&x) <= 0.0 {
                    continue;
                }
                let g = shape.gradient(&x);
                let row = points.len() + k * config.samples_per_bone + s;
                for &j in skeleton.ancestry(bone.dof) {
                    columns[j][row] =
                        root_weight * g.dot(&skeleton.point_derivative(&frames, bone.dof, &x, j));
                }
            }
        }
    }
    columns
}

/// The Gauss–Newton normal equations (JᵀWJ, JᵀWr) of `fit_cost` at `q`, the plain way:
/// one Jacobian row per residual over the DOFs above its bone. The reference for
/// [`normal_equations`].
pub fn normal_equations_reference(
    skeleton: &Skeleton,
    frames: &[Isometry3<f64>],
    q: &[f64],
    start: &[f64],
    points: &[Point3<f64>],
    shape: Option<&dyn ShapeDistance>,
    config: &FitConfig,
) -> (DMatrix<f64>, DVector<f64>) {
    let n = skeleton.dof_count();
    let segments = bone_segments(skeleton, frames);
    let mut normal = DMatrix::<f64>::zeros(n, n);
    let mut gradient = DVector::<f64>::zeros(n);
    let mut row = Vec::with_capacity(n);
    // Data → model: each voxel to the surface of its nearest capsule.
    for p in points {
        let Some((bone_index, c, d)) = nearest_capsule(skeleton.bones(), &segments, p) else { continue };
        let Some(normal_dir) = residual_direction(p, &c, d, config) else { continue };
        let bone = &skeleton.bones()[bone_index];
        let dofs = skeleton.ancestry(bone.dof);
        row.clear();
        // r = |p − c(q)| − radius, so dr/dq = −n · dc/dq.
        row.extend(
            dofs.iter().map(|&j| -normal_dir.dot(&skeleton.point_derivative(frames, bone.dof, &c, j))),
        );
        accumulate(&mut normal, &mut gradient, dofs, &row, d, data_loss(d, config).1);
    }
    // Model → data: points along each bone axis should lie inside the hull.
    if let Some(shape) = shape {
        for (bone, (a, b)) in skeleton.bones().iter().zip(&segments) {
            let dofs = skeleton.ancestry(bone.dof);
            for x in bone_samples(a, b, config.samples_per_bone) {
                let d = shape.distance_outside(&x);
                if d <= 0.0 {
                    continue;
                }
                let g = shape.gradient(&x);
                row.clear();
                row.extend(dofs.iter().map(|&j| g.dot(&skeleton.point_derivative(frames, bone.dof, &x, j))));
                accumulate(&mut normal, &mut gradient, dofs, &row, d, config.inside_weight);
            }
        }
    }
    add_prior(skeleton, q, start, config, &mut normal, &mut gradient);
    (normal, gradient)
}

/// The unit direction from the nearest axis point `c` to voxel `p`, or `None` when the
/// residual is ignored (an outlier, or a voxel on the axis).
fn residual_direction(p: &Point3<f64>, c: &Point3<f64>, d: f64, config: &FitConfig) -> Option<Vector3<f64>> {
    if d.abs() > config.outlier_distance_m {
        return None;
    }
    let offset = p - c;
    let norm = offset.norm();
    (norm >= 1e-12).then(|| offset / norm)
}

fn add_prior(
    skeleton: &Skeleton,
    q: &[f64],
    start: &[f64],
    config: &FitConfig,
    normal: &mut DMatrix<f64>,
    gradient: &mut DVector<f64>,
) {
    for (j, dof) in skeleton.dofs().iter().enumerate() {
        if dof.kind == crate::DofKind::Revolute {
            normal[(j, j)] += config.prior_weight;
            gradient[j] += config.prior_weight * (q[j] - start[j]);
        }
    }
}

/// One bone's 6×6 Gauss–Newton block in twist coordinates and its right-hand side.
type TwistBlock = ([f64; 36], [f64; 6]);

/// Adds `w g gᵀ` and `w g r` to a twist block.
fn add_twist(block: &mut TwistBlock, g: &[f64; 6], r: f64, w: f64) {
    for (i, gi) in g.iter().enumerate() {
        let wg = w * gi;
        block.1[i] += wg * r;
        for (slot, gj) in block.0[i * 6..i * 6 + 6].iter_mut().zip(g) {
            *slot += wg * gj;
        }
    }
}

/// `g = [p × n; n]`: a residual `nᵀ δp` of a point `p` moving rigidly with a bone, written in
/// the bone's twist (δp = ω × p + v gives nᵀδp = ωᵀ(p × n) + vᵀn).
fn twist_row(p: &Point3<f64>, n: &Vector3<f64>) -> [f64; 6] {
    let m = p.coords.cross(n);
    [m.x, m.y, m.z, n.x, n.y, n.z]
}

/// Voxels per parallel chunk of [`normal_equations`].
const POINTS_PER_CHUNK: usize = 256;

/// Up to this many voxels the fitter's passes run on the calling thread: handing a pass of a
/// few chunks to the rayon pool and waiting for it costs more than it saves. The chunks and
/// their order are the same either way, so the sums are too.
const PARALLEL_MIN_POINTS: usize = 512;

/// [`normal_equations_reference`], fast: every residual is accumulated into its bone's 6×6
/// twist block (21 products instead of one per pair of DOFs above the bone), in parallel over
/// voxels; the blocks are then mapped to joint space once per bone with each DOF's spatial
/// twist `s_j` (revolute: ω = a, v = −a × o; prismatic: ω = 0, v = a), since
/// `dr/dq_j = s_jᵀ g`. Equal to the reference up to rounding.
pub fn normal_equations(
    skeleton: &Skeleton,
    frames: &[Isometry3<f64>],
    q: &[f64],
    start: &[f64],
    points: &[Point3<f64>],
    shape: Option<&dyn ShapeDistance>,
    config: &FitConfig,
) -> (DMatrix<f64>, DVector<f64>) {
    use rayon::prelude::*;
    let segments = bone_segments(skeleton, frames);
    let capsules = Capsules::new(skeleton.bones(), &segments);
    let mut nearest = vec![None; points.len()];
    nearest.par_chunks_mut(POINTS_PER_CHUNK).zip(points.par_chunks(POINTS_PER_CHUNK)).for_each(
        |(found, chunk)| found.iter_mut().zip(chunk).for_each(|(slot, p)| *slot = capsules.nearest(p)),
    );
    normal_equations_from(skeleton, frames, q, start, points, &nearest, shape, config)
}

/// [`normal_equations`] with each point's nearest capsule at `frames` given (the fitter has
/// them from the cost of the step it accepted: the same pose, so the same values).
#[allow(clippy::too_many_arguments)]
fn normal_equations_from(
    skeleton: &Skeleton,
    frames: &[Isometry3<f64>],
    q: &[f64],
    start: &[f64],
    points: &[Point3<f64>],
    nearest: &[Nearest],
    shape: Option<&dyn ShapeDistance>,
    config: &FitConfig,
) -> (DMatrix<f64>, DVector<f64>) {
    use rayon::prelude::*;
    let n = skeleton.dof_count();
    let bones = skeleton.bones();
    let segments = bone_segments(skeleton, frames);
    let empty = || vec![([0.0; 36], [0.0; 6]); bones.len()];
    let data = |mut blocks: Vec<TwistBlock>, (chunk, found): (&[Point3<f64>], &[Nearest])| {
        for (p, found) in chunk.iter().zip(found) {
            let Some((bone_index, c, d)) = *found else { continue };
            let Some(normal_dir) = residual_direction(p, &c, d, config) else { continue };
            // dr/dq = −n · dc/dq: the residual direction is −n at the point c.
            add_twist(&mut blocks[bone_index], &twist_row(&c, &(-normal_dir)), d, data_loss(d, config).1);
        }
        blocks
    };
    let sum = |mut a: Vec<TwistBlock>, b: Vec<TwistBlock>| {
        for (x, y) in a.iter_mut().zip(&b) {
            x.0.iter_mut().zip(&y.0).for_each(|(u, v)| *u += v);
            x.1.iter_mut().zip(&y.1).for_each(|(u, v)| *u += v);
        }
        a
    };
    // One partial sum per fixed chunk, combined in chunk order: the same floating-point result
    // whatever the thread scheduling (a fold/reduce tree would not be, and the tracker is
    // sensitive enough for that to change its figures from run to run).
    let chunks = points.chunks(POINTS_PER_CHUNK).zip(nearest.chunks(POINTS_PER_CHUNK));
    let partial: Vec<_> = if points.len() > PARALLEL_MIN_POINTS {
        points
            .par_chunks(POINTS_PER_CHUNK)
            .zip(nearest.par_chunks(POINTS_PER_CHUNK))
            .map(|c| data(empty(), c))
            .collect()
    } else {
        chunks.map(|c| data(empty(), c)).collect()
    };
    let mut blocks = partial.into_iter().fold(empty(), sum);
    if let Some(shape) = shape {
        for (k, (a, b)) in segments.iter().enumerate() {
            for x in bone_samples(a, b, config.samples_per_bone) {
                let d = shape.distance_outside(&x);
                if d <= 0.0 {
                    continue;
                }
                add_twist(&mut blocks[k], &twist_row(&x, &shape.gradient(&x)), d, config.inside_weight);
            }
        }
    }
    // Spatial twist of every DOF.
    let twists: Vec<[f64; 6]> = skeleton
        .dofs()
        .iter()
        .zip(frames)
        .map(|(dof, frame)| {
            let a = frame.rotation * dof.axis.into_inner();
            match dof.kind {
                crate::DofKind::Revolute => {
                    let v = -a.cross(&frame.translation.vector);
                    [a.x, a.y, a.z, v.x, v.y, v.z]
                }
                crate::DofKind::Prismatic => [0.0, 0.0, 0.0, a.x, a.y, a.z],
            }
        })
        .collect();
    let mut normal = DMatrix::<f64>::zeros(n, n);
    let mut gradient = DVector::<f64>::zeros(n);
    for (bone, (h, e)) in bones.iter().zip(&blocks) {
        let dofs = skeleton.ancestry(bone.dof);
        for &i in dofs {
            let si = &twists[i];
            let mut hs = [0.0; 6];
            for (r, slot) in hs.iter_mut().enumerate() {
                *slot = (0..6).map(|c| h[r * 6 + c] * si[c]).sum();
            }
            gradient[i] += (0..6).map(|c| si[c] * e[c]).sum::<f64>();
            for &j in dofs {
                normal[(j, i)] += (0..6).map(|c| twists[j][c] * hs[c]).sum::<f64>();
            }
        }
    }
    add_prior(skeleton, q, start, config, &mut normal, &mut gradient);
    (normal, gradient)
}

/// Adds point goals (a body point should be at a measured position, weight per goal, Huber
/// loss on the distance) to the normal equations.
fn add_goals(
    skeleton: &Skeleton,
    frames: &[Isometry3<f64>],
    goals: &[Goal],
    config: &FitConfig,
    normal: &mut DMatrix<f64>,
    gradient: &mut DVector<f64>,
) {
    let mut row = Vec::new();
    for goal in goals {
        let p = skeleton.marker_position(frames, &goal.marker);
        let e = p - goal.target;
        let w = goal.weight * huber(e.norm(), config.goal_huber_m).1;
        let dofs = skeleton.ancestry(goal.marker.dof);
        for axis in 0..3 {
            row.clear();
            row.extend(dofs.iter().map(|&j| skeleton.point_derivative(frames, goal.marker.dof, &p, j)[axis]));
            accumulate(normal, gradient, dofs, &row, e[axis], w);
        }
    }
}

/// Fits the model to voxel centres by robust Levenberg–Marquardt; `q` is the start pose and
/// receives the result (always within limits).
pub fn fit_levenberg_marquardt(
    skeleton: &Skeleton,
    q: &mut [f64],
    points: &[Point3<f64>],
    shape: Option<&dyn ShapeDistance>,
    config: &FitConfig,
) -> FitReport {
    fit_levenberg_marquardt_with_goals(skeleton, q, points, shape, &[], config)
}

/// [`fit_levenberg_marquardt`] with point goals besides the voxels: independent measurements
/// of body points (hands and head found by skin colour, thesis §4.3.2), each a [`Goal`] whose
/// weight is relative to one voxel's residual.
pub fn fit_levenberg_marquardt_with_goals(
    skeleton: &Skeleton,
    q: &mut [f64],
    points: &[Point3<f64>],
    shape: Option<&dyn ShapeDistance>,
    goals: &[Goal],
    config: &FitConfig,
) -> FitReport {
    let n = skeleton.dof_count();
    let start = q.to_vec();
    let mut lambda = config.damping;
    // Each point's nearest capsule at `q`, kept from the cost of `q` for the normal equations
    // and the final quality at the same pose (`trial_nearest`: at the trial pose).
    let (mut nearest, mut trial_nearest) = (Vec::new(), Vec::new());
    let mut cost = fit_cost(skeleton, q, &start, points, shape, goals, config, Some(&mut nearest));
    let mut iterations = 0;
    let mut trial = q.to_vec();
    while iterations < config.max_iterations {
        iterations += 1;
        let frames = skeleton.forward(q);
        let (mut normal, mut gradient) =
            normal_equations_from(skeleton, &frames, q, &start, points, &nearest, shape, config);
        add_goals(skeleton, &frames, goals, config, &mut normal, &mut gradient);
        // Freeze DOFs at a limit that the step would push further out.
        let mut accepted = false;
        for _ in 0..8 {
            let mut system = normal.clone();
            for j in 0..n {
                system[(j, j)] += lambda * (1e-6 + normal[(j, j)]);
            }
            let Some(step) = system.cholesky().map(|c| c.solve(&(-&gradient))) else {
                lambda *= 10.0;
                continue;
            };
            for j in 0..n {
                trial[j] = skeleton.dofs()[j].clamp(q[j] + step[j]);
            }
            let trial_cost =
                fit_cost(skeleton, &trial, &start, points, shape, goals, config, Some(&mut trial_nearest));
            if trial_cost < cost {
                let moved = trial.iter().zip(q.iter()).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
                q.copy_from_slice(&trial);
                std::mem::swap(&mut nearest, &mut trial_nearest);
                cost = trial_cost;
                lambda = (lambda * 0.3).max(1e-7);
                accepted = moved > config.min_step;
                break;
            }
            lambda *= 10.0;
        }
        if !accepted {
            break;
        }
    }
    FitReport { iterations, ..quality_of(nearest.iter().copied(), points.len(), config.outlier_distance_m) }
}

/// Options of the thesis's attraction scheme.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttractionConfig {
    /// Within this distance a voxel belongs to one bone only (metres).
    pub d_min_m: f64,
    /// Beyond this distance a voxel does not pull (metres; max bone speed / frame rate).
    pub d_max_m: f64,
    /// Outer iterations (pull, then move by CCD).
    pub iterations: usize,
    /// CCD passes per iteration.
    pub ccd_passes: usize,
}

impl Default for AttractionConfig {
    fn default() -> Self {
        Self { d_min_m: 0.02, d_max_m: 0.15, iterations: 10, ccd_passes: 10 }
    }
}

/// The thesis's weight of a voxel's pull on a bone at distance `d` (§4.3.3).
pub fn attraction_weight(d: f64, d_nearest: f64, config: &AttractionConfig) -> f64 {
    if d >= config.d_max_m {
        0.0
    } else if d <= config.d_min_m {
        1.0
    } else {
        (d_nearest.max(config.d_min_m) / d).powi(3)
    }
}

/// The thesis's attraction fitter (§4.3.3), moved by CCD (§4.3.2); `q` is updated in place.
pub fn fit_attraction(
    skeleton: &Skeleton,
    q: &mut [f64],
    points: &[Point3<f64>],
    config: &AttractionConfig,
) -> FitReport {
    let bones = skeleton.bones();
    let ccd = Ccd {
        combination: GoalCombination::MeanAngle,
        alpha: 0.5,
        max_passes: config.ccd_passes,
        ..Ccd::default()
    };
    for _ in 0..config.iterations {
        let frames = skeleton.forward(q);
        let segments = bone_segments(skeleton, &frames);
        // Per bone: summed pull at its start and end, and the weights.
        let mut pulls = vec![(Vector3::zeros(), 0.0, Vector3::zeros(), 0.0); bones.len()];
        let mut distances = vec![0.0; bones.len()];
        let mut closest = vec![(Point3::origin(), 0.0); bones.len()];
        for p in points {
            let mut nearest = f64::INFINITY;
            let mut within_min = None;
            for (i, (bone, (a, b))) in bones.iter().zip(&segments).enumerate() {
                let (c, t) = closest_on_segment(p, a, b);
                let d = ((p - c).norm() - bone.radius_m).max(0.0);
                distances[i] = d;
                closest[i] = (c, t);
                if d < nearest {
                    nearest = d;
                }
                if d <= config.d_min_m && within_min.is_none() {
                    within_min = Some(i);
                }
            }
            for i in 0..bones.len() {
                let w = match within_min {
                    Some(only) if only != i => 0.0,
                    _ => attraction_weight(distances[i], nearest, config),
                };
                if w == 0.0 {
                    continue;
                }
                let (c, t) = closest[i];
                let offset = p - c;
                let norm = offset.norm();
                if norm < 1e-12 {
                    continue;
                }
                // The pull moves the capsule surface onto the voxel.
                let force = offset * ((norm - bones[i].radius_m) / norm) * w;
                let entry = &mut pulls[i];
                entry.0 += force * (1.0 - t);
                entry.1 += w * (1.0 - t);
                entry.2 += force * t;
                entry.3 += w * t;
            }
        }
        let mut goals = Vec::with_capacity(2 * bones.len());
        for (bone, ((a, b), (fs, ws, fe, we))) in bones.iter().zip(segments.iter().zip(&pulls)) {
            if *ws > 0.0 {
                goals.push(Goal {
                    marker: Marker { dof: bone.dof, local: bone.start },
                    target: a + fs / *ws,
                    weight: *ws,
                });
            }
            if *we > 0.0 {
                goals.push(Goal {
                    marker: Marker { dof: bone.dof, local: bone.end },
                    target: b + fe / *we,
                    weight: *we,
                });
            }
        }
        if goals.is_empty() {
            break;
        }
        ccd.solve(skeleton, q, &goals);
    }
    fit_quality(skeleton, q, points, config.d_max_m)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::{BodyDimensions, DistanceField, human_skeleton, standing_pose};
    use proptest::prelude::*;

    proptest! {
        /// The nearest capsules the cost keeps are the ones the normal equations would find at
        /// the same pose: the kept path gives the plain path's cost and equations bit for bit.
        #[test]
        fn kept_nearest_capsules_change_nothing(
            seed in proptest::collection::vec(-0.5..0.5f64, 43),
            points in proptest::collection::vec((-0.8..0.8f64, -0.8..0.8f64, 0.0..1.9f64), 1..700),
        ) {
            let d = BodyDimensions::from_height(1.7);
            let skeleton = human_skeleton(&d).unwrap();
            let start = standing_pose(&skeleton, &d, 0.0, 0.0, 0.3);
            let mut q = start.clone();
            for (v, s) in q.iter_mut().zip(&seed).skip(3) {
                *v += s;
            }
            skeleton.clamp(&mut q);
            let points: Vec<Point3<f64>> = points.iter().map(|&(x, y, z)| Point3::new(x, y, z)).collect();
            let mut field = DistanceField::new(Point3::new(-1.0, -1.0, -0.1), 0.05, [40, 40, 42]);
            field.rebuild(points.iter().copied());
            let config = FitConfig::default();
            let shape: Option<&dyn ShapeDistance> = Some(&field);
            let mut kept = Vec::new();
            let plain = fit_cost(&skeleton, &q, &start, &points, shape, &[], &config, None);
            let keeping = fit_cost(&skeleton, &q, &start, &points, shape, &[], &config, Some(&mut kept));
            prop_assert_eq!(plain.to_bits(), keeping.to_bits());
            let frames = skeleton.forward(&q);
            let (a, ga) = normal_equations(&skeleton, &frames, &q, &start, &points, shape, &config);
            let (b, gb) = normal_equations_from(&skeleton, &frames, &q, &start, &points, &kept, shape, &config);
            prop_assert!(a == b && ga == gb);
            let quality = fit_quality(&skeleton, &q, &points, config.outlier_distance_m);
            prop_assert_eq!(quality, quality_of(kept.iter().copied(), points.len(), config.outlier_distance_m));
        }
    }
}
