//! Robust multi-view triangulation of blob centroids: every subset of at least two views is
//! triangulated (DLT, then Gauss–Newton on the pixel reprojection error, Hartley & Zisserman
//! §12.2), and the largest subset whose every reprojection error is within the threshold wins
//! (ties: lowest RMS). Fixed-size maths only: nothing is allocated.

use nalgebra::{Matrix3, Matrix4, Point3, Vector3, Vector4};
use voxtrack_camera::{CameraRig, Observation};

/// Gauss–Newton iterations after the DLT (it converges in two or three from the DLT point).
const GAUSS_NEWTON_ITERATIONS: usize = 5;
/// Observations beyond this many are not tried exhaustively: the heaviest are kept.
pub const MAX_EXHAUSTIVE_VIEWS: usize = 10;
/// The DLT point's homogeneous w, relative to its norm, below which the rays are parallel.
const DLT_MIN_RELATIVE_W: f64 = 1e-9;

/// A triangulated feature.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Feature3d {
    /// World position, metres.
    pub position: Point3<f64>,
    /// Position covariance, m²: σ² (Σ wᵢ JᵢᵀJᵢ)⁻¹ over the views used, with σ the larger of the
    /// weighted RMS reprojection error and the configured pixel-noise floor (px).
    pub covariance: Matrix3<f64>,
    /// Views used.
    pub views: usize,
    /// Bit i set when camera i was used.
    pub view_bits: u64,
    /// Weighted RMS reprojection error over the views used, pixels.
    pub rms_px: f64,
}

/// Thresholds of [`triangulate_robust`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TriangulationConfig {
    /// A view is consistent when its reprojection error is at most this, pixels.
    pub max_reprojection_px: f64,
    /// Floor of the pixel noise used for the covariance, pixels.
    pub min_pixel_sigma_px: f64,
}

impl Default for TriangulationConfig {
    fn default() -> Self {
        Self { max_reprojection_px: 10.0, min_pixel_sigma_px: 1.5 }
    }
}

/// Triangulates the observations of `subset` (bit i = `observations[i]`): DLT on undistorted
/// normalized coordinates, then Gauss–Newton. Returns (point, max error px, RMS px, normal
/// matrix Σ wJᵀJ), or `None` when degenerate or behind a camera.
fn triangulate_subset(
    rig: &CameraRig,
    observations: &[Observation],
    subset: u64,
) -> Option<(Point3<f64>, f64, f64, Matrix3<f64>)> {
    let used = || observations.iter().enumerate().filter(move |(i, _)| subset >> i & 1 == 1).map(|(_, o)| o);
    let mut ata = Matrix4::<f64>::zeros();
    for o in used() {
        let camera = rig.cameras.get(o.camera.0)?;
        let n = camera.undistorted_normalized(&o.pixel);
        let r = camera.camera_from_world.rotation.to_rotation_matrix().into_inner();
        let t = camera.camera_from_world.translation.vector;
        let row = |k: usize| Vector4::new(r[(k, 0)], r[(k, 1)], r[(k, 2)], t[k]);
        let (p1, p2, p3) = (row(0), row(1), row(2));
        for a in [p3 * n.x - p1, p3 * n.y - p2] {
            ata += a * a.transpose() * o.weight;
        }
    }
    let eigen = ata.symmetric_eigen();
    let smallest = eigen.eigenvalues.iter().enumerate().min_by(|a, b| a.1.total_cmp(b.1)).map(|(i, _)| i)?;
    let h = eigen.eigenvectors.column(smallest);
    if !h[3].is_finite() || h[3].abs() <= DLT_MIN_RELATIVE_W * h.norm() {
        return None;
    }
    let mut x = Point3::new(h[0] / h[3], h[1] / h[3], h[2] / h[3]);
    for _ in 0..GAUSS_NEWTON_ITERATIONS {
        let mut normal = Matrix3::zeros();
        let mut gradient = Vector3::zeros();
        for o in used() {
            let (pixel, j) = rig.cameras.get(o.camera.0)?.project_with_jacobian(&x)?;
            let r = pixel - o.pixel;
            normal += j.transpose() * j * o.weight;
            gradient += j.transpose() * r * o.weight;
        }
        let step = normal.cholesky()?.solve(&gradient);
        x -= step;
        if step.norm() < 1e-9 {
            break;
        }
    }
    let (mut max_err, mut sum_w, mut sum_we2) = (0.0f64, 0.0, 0.0);
    let mut normal = Matrix3::zeros();
    for o in used() {
        let (pixel, j) = rig.cameras.get(o.camera.0)?.project_with_jacobian(&x)?;
        let e = (pixel - o.pixel).norm();
        max_err = max_err.max(e);
        sum_w += o.weight;
        sum_we2 += o.weight * e * e;
        normal += j.transpose() * j * o.weight;
    }
    Some((x, max_err, (sum_we2 / sum_w).sqrt(), normal))
}

/// Triangulates one feature robustly (see the module docs); `None` when no two views agree
/// within [`TriangulationConfig::max_reprojection_px`]. Observations must name distinct
/// cameras of `rig`; at most [`MAX_EXHAUSTIVE_VIEWS`] (the first ones) are used.
pub fn triangulate_robust(
    rig: &CameraRig,
    observations: &[Observation],
    config: &TriangulationConfig,
) -> Option<Feature3d> {
    let m = observations.len().min(MAX_EXHAUSTIVE_VIEWS);
    if m < 2 {
        return None;
    }
    let observations = &observations[..m];
    // (views, RMS px, subset bits, point, normal matrix) of the best subset so far.
    type Best = (u32, f64, u64, Point3<f64>, Matrix3<f64>);
    let mut best: Option<Best> = None;
    for subset in 1u64..(1u64 << m) {
        let size = subset.count_ones();
        if size < 2 {
            continue;
        }
        if let Some((b_size, _, _, _, _)) = best
            && size < b_size
        {
            continue;
        }
        let Some((x, max_err, rms, normal)) = triangulate_subset(rig, observations, subset) else { continue };
        if max_err > config.max_reprojection_px {
            continue;
        }
        let better = match best {
            None => true,
            Some((b_size, b_rms, _, _, _)) => size > b_size || (size == b_size && rms < b_rms),
        };
        if better {
            best = Some((size, rms, subset, x, normal));
        }
    }
    let (size, rms, subset, position, normal) = best?;
    let sigma = rms.max(config.min_pixel_sigma_px);
    let covariance = normal.try_inverse()? * (sigma * sigma);
    let view_bits = observations
        .iter()
        .enumerate()
        .filter(|(i, _)| subset >> i & 1 == 1)
        .fold(0u64, |bits, (_, o)| if o.camera.0 < 64 { bits | 1 << o.camera.0 } else { bits });
    Some(Feature3d { position, covariance, views: size as usize, view_bits, rms_px: rms })
}
