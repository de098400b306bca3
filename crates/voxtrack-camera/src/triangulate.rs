//! Multi-view triangulation: linear DLT on undistorted normalized coordinates, then
//! Levenberg–Marquardt on the reprojection error in pixels (Hartley & Zisserman §12.2, §A6.2).

use nalgebra::{DMatrix, Matrix3, Point2, Point3, Vector3};
use voxtrack_core::CameraId;

use crate::camera::{Camera, CameraRig};
use crate::error::CameraError;

/// Iteration cap of the nonlinear refinement (it converges in a handful from the DLT point).
pub const REFINE_MAX_ITERATIONS: usize = 50;
/// Refinement stops when a step moves the point less than this, metres.
pub const REFINE_STEP_TOLERANCE_M: f64 = 1e-12;
/// Initial Levenberg–Marquardt damping, relative to the normal matrix's diagonal.
const LM_INITIAL_DAMPING: f64 = 1e-6;
/// Damping change on a rejected / accepted step.
const LM_DAMPING_FACTOR: f64 = 10.0;
/// Damping beyond which no step lowers the cost: stop.
const LM_MAX_DAMPING: f64 = 1e12;
/// The DLT solution's homogeneous w, relative to its norm, below which the point is at
/// infinity (parallel rays).
const DLT_MIN_RELATIVE_W: f64 = 1e-12;

/// One camera's sighting of the point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// Which camera of the rig.
    pub camera: CameraId,
    /// The (distorted) pixel where it was seen.
    pub pixel: Point2<f64>,
    /// Weight (> 0) of its squared reprojection error: 1 / σ² for a pixel noise of σ px, or
    /// a robust weight.
    pub weight: f64,
}

impl Observation {
    /// An observation of weight 1.
    pub fn new(camera: CameraId, pixel: Point2<f64>) -> Self {
        Self { camera, pixel, weight: 1.0 }
    }
}

/// A triangulated point.
#[derive(Debug, Clone, PartialEq)]
pub struct Triangulated {
    /// The point, world coordinates, metres.
    pub point: Point3<f64>,
    /// Weighted RMS reprojection error, pixels: sqrt(Σ wᵢ eᵢ² / Σ wᵢ).
    pub rms_px: f64,
    /// Each observation's reprojection error, pixels, in input order (unweighted).
    pub residuals_px: Vec<f64>,
    /// Refinement iterations run.
    pub iterations: usize,
    /// Whether the refinement met [`REFINE_STEP_TOLERANCE_M`] (or could not lower the cost
    /// further) within [`REFINE_MAX_ITERATIONS`].
    pub converged: bool,
}

/// Triangulates one point seen by at least two distinct cameras (weights 1): DLT, then
/// refinement of the pixel reprojection error.
pub fn triangulate(
    rig: &CameraRig,
    observations: &[(CameraId, Point2<f64>)],
) -> Result<Triangulated, CameraError> {
    let observations: Vec<Observation> = observations.iter().map(|(c, p)| Observation::new(*c, *p)).collect();
    triangulate_weighted(rig, &observations)
}

/// [`triangulate`] with per-observation weights.
pub fn triangulate_weighted(
    rig: &CameraRig,
    observations: &[Observation],
) -> Result<Triangulated, CameraError> {
    let initial = triangulate_dlt(rig, observations)?;
    refine_point(rig, observations, initial)
}

/// Checks observations and returns each one's camera.
fn cameras_of<'r>(rig: &'r CameraRig, observations: &[Observation]) -> Result<Vec<&'r Camera>, CameraError> {
    let mut cameras = Vec::with_capacity(observations.len());
    for (index, o) in observations.iter().enumerate() {
        let camera = rig.get(o.camera).ok_or(CameraError::UnknownCamera {
            index,
            camera: o.camera.0,
            rig_len: rig.len(),
        })?;
        if !(o.pixel.x.is_finite() && o.pixel.y.is_finite() && o.weight.is_finite() && o.weight > 0.0) {
            return Err(CameraError::InvalidObservation {
                index,
                camera: o.camera.0,
                x: o.pixel.x,
                y: o.pixel.y,
                weight: o.weight,
            });
        }
        cameras.push(camera);
    }
    let mut distinct: Vec<usize> = observations.iter().map(|o| o.camera.0).collect();
    distinct.sort_unstable();
    distinct.dedup();
    if distinct.len() < 2 {
        return Err(CameraError::TooFewViews { views: distinct.len() });
    }
    Ok(cameras)
}

/// The linear (DLT) estimate: the null vector, by SVD, of the stacked constraints
/// `x·P₃ − P₁ = 0`, `y·P₃ − P₂ = 0` on each observation's undistorted normalized (x, y), with
/// P = `[R | t]` the camera_from_world matrix; rows scaled by √weight.
pub fn triangulate_dlt(rig: &CameraRig, observations: &[Observation]) -> Result<Point3<f64>, CameraError> {
    let cameras = cameras_of(rig, observations)?;
    let mut a = DMatrix::<f64>::zeros(2 * observations.len(), 4);
    for (i, (o, camera)) in observations.iter().zip(&cameras).enumerate() {
        let n = camera.undistorted_normalized(&o.pixel);
        let r = camera.camera_from_world.rotation.to_rotation_matrix().into_inner();
        let t = camera.camera_from_world.translation.vector;
        let row = |k: usize| [r[(k, 0)], r[(k, 1)], r[(k, 2)], t[k]];
        let (p1, p2, p3) = (row(0), row(1), row(2));
        let s = o.weight.sqrt();
        for c in 0..4 {
            a[(2 * i, c)] = s * (n.x * p3[c] - p1[c]);
            a[(2 * i + 1, c)] = s * (n.y * p3[c] - p2[c]);
        }
    }
    let svd = a.svd(false, true);
    let v_t = svd.v_t.ok_or_else(|| CameraError::Degenerate { reason: "SVD failed".into() })?;
    let smallest = svd
        .singular_values
        .iter()
        .enumerate()
        .min_by(|x, y| x.1.total_cmp(y.1))
        .map(|(i, _)| i)
        .ok_or_else(|| CameraError::Degenerate { reason: "SVD failed".into() })?;
    let h = v_t.row(smallest);
    let w = h[3];
    if !w.is_finite() || w.abs() <= DLT_MIN_RELATIVE_W * h.norm() {
        return Err(CameraError::Degenerate { reason: "the rays meet at infinity (parallel rays)".into() });
    }
    Ok(Point3::new(h[0] / w, h[1] / w, h[2] / w))
}

/// Σ wᵢ ‖π(X) − uᵢ‖²; `None` if X is behind a camera.
fn cost(cameras: &[&Camera], observations: &[Observation], x: &Point3<f64>) -> Option<f64> {
    let mut sum = 0.0;
    for (o, camera) in observations.iter().zip(cameras) {
        sum += o.weight * (camera.project(x)? - o.pixel).norm_squared();
    }
    Some(sum)
}

/// Refines `initial` by Levenberg–Marquardt on the weighted pixel reprojection error, with
/// the analytic Jacobian of [`Camera::project_with_jacobian`].
pub fn refine_point(
    rig: &CameraRig,
    observations: &[Observation],
    initial: Point3<f64>,
) -> Result<Triangulated, CameraError> {
    let cameras = cameras_of(rig, observations)?;
    let behind = |x: &Point3<f64>| {
        cameras.iter().position(|c| (c.camera_from_world * x).z <= 0.0).map(|i| CameraError::Degenerate {
            reason: format!(
                "the point {x} is behind camera {} ({})",
                observations[i].camera.0, cameras[i].name
            ),
        })
    };
    if let Some(e) = behind(&initial) {
        return Err(e);
    }
    let mut x = initial;
    let mut current = cost(&cameras, observations, &x).unwrap_or(f64::INFINITY);
    let mut damping = LM_INITIAL_DAMPING;
    let mut converged = false;
    let mut iterations = 0;
    while iterations < REFINE_MAX_ITERATIONS && !converged {
        iterations += 1;
        let mut normal = Matrix3::<f64>::zeros();
        let mut gradient = Vector3::<f64>::zeros();
        for (o, camera) in observations.iter().zip(&cameras) {
            let Some((pixel, j)) = camera.project_with_jacobian(&x) else { continue };
            let r = pixel - o.pixel;
            normal += j.transpose() * j * o.weight;
            gradient += j.transpose() * r * o.weight;
        }
        // Try steps with growing damping until one lowers the cost.
        loop {
            let mut damped = normal;
            for k in 0..3 {
                damped[(k, k)] += damping * normal[(k, k)].max(f64::MIN_POSITIVE);
            }
            let Some(step) = damped.cholesky().map(|c| -c.solve(&gradient)) else {
                damping *= LM_DAMPING_FACTOR;
                if damping > LM_MAX_DAMPING {
                    converged = true;
                    break;
                }
                continue;
            };
            let candidate = x + step;
            match cost(&cameras, observations, &candidate) {
                Some(c) if c <= current => {
                    x = candidate;
                    current = c;
                    damping = (damping / LM_DAMPING_FACTOR).max(f64::MIN_POSITIVE);
                    if step.norm() < REFINE_STEP_TOLERANCE_M * (1.0 + x.coords.norm()) {
                        converged = true;
                    }
                    break;
                }
                _ => {
                    if step.norm() < REFINE_STEP_TOLERANCE_M * (1.0 + x.coords.norm()) {
                        converged = true;
                        break;
                    }
                    damping *= LM_DAMPING_FACTOR;
                    if damping > LM_MAX_DAMPING {
                        converged = true;
                        break;
                    }
                }
            }
        }
    }
    if let Some(e) = behind(&x) {
        return Err(e);
    }
    let residuals_px: Vec<f64> = observations
        .iter()
        .zip(&cameras)
        .map(|(o, camera)| camera.project(&x).map_or(f64::INFINITY, |p| (p - o.pixel).norm()))
        .collect();
    let weight_sum: f64 = observations.iter().map(|o| o.weight).sum();
    let rms_px = (current / weight_sum).sqrt();
    Ok(Triangulated { point: x, rms_px, residuals_px, iterations, converged })
}
