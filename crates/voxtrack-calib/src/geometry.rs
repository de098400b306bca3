//! Closed-form steps: normalized DLT homographies, Zhang's intrinsics, poses from homographies.

use nalgebra::{
    DMatrix, Isometry3, Matrix3, Point2, Rotation3, Translation3, UnitQuaternion, Vector3, Vector6,
};

use crate::error::CalibError;

/// Homographies need at least this many point pairs.
pub const MIN_HOMOGRAPHY_POINTS: usize = 4;

/// The similarity that moves points to their centroid and scales them to a mean distance of √2
/// from it (Hartley's normalization), as a 3×3 matrix; `None` when all points coincide.
fn hartley_normalization(points: &[Point2<f64>]) -> Option<Matrix3<f64>> {
    let n = points.len() as f64;
    let centroid = points.iter().fold(Vector3::zeros(), |acc, p| acc + Vector3::new(p.x, p.y, 0.0)) / n;
    let mean_dist =
        points.iter().map(|p| ((p.x - centroid.x).powi(2) + (p.y - centroid.y).powi(2)).sqrt()).sum::<f64>()
            / n;
    if !(mean_dist.is_finite() && mean_dist > 0.0) {
        return None;
    }
    let s = std::f64::consts::SQRT_2 / mean_dist;
    Some(Matrix3::new(s, 0.0, -s * centroid.x, 0.0, s, -s * centroid.y, 0.0, 0.0, 1.0))
}

/// The homography `H` with `to ~ H · from` (homogeneous), by the normalized direct linear
/// transform (Hartley & Zisserman, algorithm 4.2), scaled so that `H[(2,2)] = 1` where it can be.
pub fn homography_dlt(from: &[Point2<f64>], to: &[Point2<f64>]) -> Result<Matrix3<f64>, CalibError> {
    if from.len() != to.len() || from.len() < MIN_HOMOGRAPHY_POINTS {
        return Err(CalibError::Degenerate {
            stage: "homography",
            reason: format!("needs at least 4 point pairs, got {} and {}", from.len(), to.len()),
        });
    }
    let degenerate = || CalibError::Degenerate { stage: "homography", reason: "all points coincide".into() };
    let t_from = hartley_normalization(from).ok_or_else(degenerate)?;
    let t_to = hartley_normalization(to).ok_or_else(degenerate)?;
    let mut a = DMatrix::<f64>::zeros(2 * from.len(), 9);
    for (i, (p, q)) in from.iter().zip(to).enumerate() {
        let p = t_from * Vector3::new(p.x, p.y, 1.0);
        let q = t_to * Vector3::new(q.x, q.y, 1.0);
        let (x, y) = (p.x, p.y);
        let (u, v) = (q.x, q.y);
        let r0 = [-x, -y, -1.0, 0.0, 0.0, 0.0, u * x, u * y, u];
        let r1 = [0.0, 0.0, 0.0, -x, -y, -1.0, v * x, v * y, v];
        for j in 0..9 {
            a[(2 * i, j)] = r0[j];
            a[(2 * i + 1, j)] = r1[j];
        }
    }
    let h = smallest_right_singular_vector(a).ok_or_else(|| CalibError::Degenerate {
        stage: "homography",
        reason: "the SVD did not converge".into(),
    })?;
    let hn = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]);
    let t_to_inv = t_to.try_inverse().ok_or_else(degenerate)?;
    let mut hm = t_to_inv * hn * t_from;
    let scale = hm[(2, 2)];
    if scale.abs() > f64::EPSILON * hm.norm() {
        hm /= scale;
    } else {
        hm /= hm.norm();
    }
    if hm.iter().all(|v| v.is_finite()) {
        Ok(hm)
    } else {
        Err(CalibError::Degenerate { stage: "homography", reason: "non-finite result".into() })
    }
}

/// The unit vector minimizing `|A x|` (the right singular vector of the smallest singular value).
/// Works on `AᵀA` (small: as many columns as unknowns) to avoid nalgebra's thin SVD of a tall
/// matrix dropping the null direction.
pub fn smallest_right_singular_vector(a: DMatrix<f64>) -> Option<nalgebra::DVector<f64>> {
    let ata = a.transpose() * a;
    let eigen = nalgebra::SymmetricEigen::try_new(ata, f64::EPSILON, 1000)?;
    let (index, _) = eigen.eigenvalues.iter().enumerate().min_by(|a, b| a.1.total_cmp(b.1))?;
    Some(eigen.eigenvectors.column(index).into_owned())
}

/// Applies a homography to a point.
pub fn apply_homography(h: &Matrix3<f64>, p: &Point2<f64>) -> Point2<f64> {
    let q = h * Vector3::new(p.x, p.y, 1.0);
    Point2::new(q.x / q.z, q.y / q.z)
}

/// Zhang's closed-form camera matrix from ≥ 3 board homographies (board metres → pixels)
/// (Z. Zhang, "A flexible new technique for camera calibration", PAMI 2000, §3.1 and appendix
/// B). The homographies are first expressed in pixel coordinates scaled by `1 / scale_px`
/// about `centre_px` for conditioning. Skew is dropped (set to zero) in the result.
pub fn zhang_intrinsics(
    homographies: &[Matrix3<f64>],
    centre_px: Point2<f64>,
    scale_px: f64,
) -> Result<Matrix3<f64>, CalibError> {
    if homographies.len() < 3 {
        return Err(CalibError::Degenerate {
            stage: "zhang",
            reason: format!("needs at least 3 views, got {}", homographies.len()),
        });
    }
    let n = Matrix3::new(
        1.0 / scale_px,
        0.0,
        -centre_px.x / scale_px,
        0.0,
        1.0 / scale_px,
        -centre_px.y / scale_px,
        0.0,
        0.0,
        1.0,
    );
    let v_row = |h: &Matrix3<f64>, i: usize, j: usize| -> [f64; 6] {
        let hi = h.column(i);
        let hj = h.column(j);
        [
            hi[0] * hj[0],
            hi[0] * hj[1] + hi[1] * hj[0],
            hi[1] * hj[1],
            hi[2] * hj[0] + hi[0] * hj[2],
            hi[2] * hj[1] + hi[1] * hj[2],
            hi[2] * hj[2],
        ]
    };
    let mut v = DMatrix::<f64>::zeros(2 * homographies.len(), 6);
    for (k, h) in homographies.iter().enumerate() {
        let mut hn = n * h;
        hn /= hn.norm();
        let v12 = v_row(&hn, 0, 1);
        let v11 = v_row(&hn, 0, 0);
        let v22 = v_row(&hn, 1, 1);
        for c in 0..6 {
            v[(2 * k, c)] = v12[c];
            v[(2 * k + 1, c)] = v11[c] - v22[c];
        }
    }
    let b = smallest_right_singular_vector(v).ok_or_else(|| CalibError::Degenerate {
        stage: "zhang",
        reason: "eigen decomposition failed".into(),
    })?;
    // B = K⁻ᵀK⁻¹ up to scale; its sign is free: make B11 positive.
    let b = if b[0] < 0.0 { -b } else { b };
    let (b11, b12, b22, b13, b23, b33) = (b[0], b[1], b[2], b[3], b[4], b[5]);
    let den = b11 * b22 - b12 * b12;
    let not_pd = || CalibError::Degenerate {
        stage: "zhang",
        reason: "the views do not constrain the focal length (boards nearly parallel, or too few views)"
            .into(),
    };
    if den <= 0.0 || b11 <= 0.0 {
        return Err(not_pd());
    }
    let v0 = (b12 * b13 - b11 * b23) / den;
    let lambda = b33 - (b13 * b13 + v0 * (b12 * b13 - b11 * b23)) / b11;
    if lambda / b11 <= 0.0 {
        return Err(not_pd());
    }
    let alpha = (lambda / b11).sqrt();
    let beta = (lambda * b11 / den).sqrt();
    let gamma = -b12 * alpha * alpha * beta / lambda;
    let u0 = gamma * v0 / beta - b13 * alpha * alpha / lambda;
    let k_n = Matrix3::new(alpha, 0.0, u0, 0.0, beta, v0, 0.0, 0.0, 1.0);
    let n_inv = n.try_inverse().ok_or_else(not_pd)?;
    let k = n_inv * k_n;
    if k.iter().all(|x| x.is_finite()) && k[(0, 0)] > 0.0 && k[(1, 1)] > 0.0 { Ok(k) } else { Err(not_pd()) }
}

/// OpenCV's fallback initialization (`initIntrinsicParams2D`): principal point at `centre_px`,
/// focal lengths from the homographies' orthogonality constraints by least squares.
pub fn focal_from_homographies(
    homographies: &[Matrix3<f64>],
    centre_px: Point2<f64>,
) -> Result<Matrix3<f64>, CalibError> {
    let t_inv = Matrix3::new(1.0, 0.0, -centre_px.x, 0.0, 1.0, -centre_px.y, 0.0, 0.0, 1.0);
    let mut a = DMatrix::<f64>::zeros(2 * homographies.len(), 2);
    let mut rhs = nalgebra::DVector::<f64>::zeros(2 * homographies.len());
    for (k, h) in homographies.iter().enumerate() {
        let h = t_inv * h;
        let h = h / h.norm();
        let (h1, h2) = (h.column(0), h.column(1));
        // h1ᵀ B h2 = 0 and h1ᵀ B h1 = h2ᵀ B h2 with B = diag(1/fx², 1/fy², 1).
        a[(2 * k, 0)] = h1[0] * h2[0];
        a[(2 * k, 1)] = h1[1] * h2[1];
        rhs[2 * k] = -h1[2] * h2[2];
        a[(2 * k + 1, 0)] = h1[0] * h1[0] - h2[0] * h2[0];
        a[(2 * k + 1, 1)] = h1[1] * h1[1] - h2[1] * h2[1];
        rhs[2 * k + 1] = -(h1[2] * h1[2] - h2[2] * h2[2]);
    }
    let fail = || CalibError::Degenerate {
        stage: "zhang",
        reason: "the views do not constrain the focal length (boards nearly parallel)".into(),
    };
    let ata = a.transpose() * &a;
    let x = ata.try_inverse().ok_or_else(fail)? * (a.transpose() * rhs);
    if !(x[0] > 0.0 && x[1] > 0.0) {
        return Err(fail());
    }
    Ok(Matrix3::new(1.0 / x[0].sqrt(), 0.0, centre_px.x, 0.0, 1.0 / x[1].sqrt(), centre_px.y, 0.0, 0.0, 1.0))
}

/// `camera_from_board` from a board→image homography and the camera matrix (Zhang §3.1),
/// with the rotation projected onto SO(3) and the board in front of the camera.
pub fn pose_from_homography(h: &Matrix3<f64>, k: &Matrix3<f64>) -> Result<Isometry3<f64>, CalibError> {
    let fail = |why: &str| CalibError::Degenerate { stage: "pose", reason: why.to_string() };
    let k_inv = k.try_inverse().ok_or_else(|| fail("singular camera matrix"))?;
    let m = k_inv * h;
    let (c1, c2, c3) = (m.column(0).into_owned(), m.column(1).into_owned(), m.column(2).into_owned());
    let norm = 0.5 * (c1.norm() + c2.norm());
    if !(norm.is_finite() && norm > 0.0) {
        return Err(fail("degenerate homography"));
    }
    let mut lambda = 1.0 / norm;
    if c3.z * lambda < 0.0 {
        lambda = -lambda;
    }
    let r1 = c1 * lambda;
    let r2 = c2 * lambda;
    let r3 = r1.cross(&r2);
    let t = c3 * lambda;
    let r = Matrix3::from_columns(&[r1, r2, r3]);
    let svd = r.svd(true, true);
    let (u, vt) = match (svd.u, svd.v_t) {
        (Some(u), Some(vt)) => (u, vt),
        _ => return Err(fail("SVD failed")),
    };
    let mut rot = u * vt;
    if rot.determinant() < 0.0 {
        let mut u = u;
        u.column_mut(2).neg_mut();
        rot = u * vt;
    }
    let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(rot));
    Ok(Isometry3::from_parts(Translation3::from(t), rotation))
}

/// Pose as 6 numbers: rotation vector (axis × angle, radians) then translation.
pub fn pose_to_vector(pose: &Isometry3<f64>) -> Vector6<f64> {
    let r = pose.rotation.scaled_axis();
    let t = pose.translation.vector;
    Vector6::new(r.x, r.y, r.z, t.x, t.y, t.z)
}

/// Inverse of [`pose_to_vector`].
pub fn pose_from_slice(v: &[f64]) -> Isometry3<f64> {
    Isometry3::new(Vector3::new(v[3], v[4], v[5]), Vector3::new(v[0], v[1], v[2]))
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The normalized DLT recovers a random homography from exact correspondences
        /// (reference: applying the homography itself).
        #[test]
        fn dlt_recovers_a_homography(
            h in prop::collection::vec(-1.0f64..1.0, 8),
            shift in prop::collection::vec(-50.0f64..50.0, 2),
        ) {
            let truth = Matrix3::new(
                500.0 + 100.0 * h[0], 50.0 * h[1], 320.0 + shift[0],
                50.0 * h[2], 500.0 + 100.0 * h[3], 240.0 + shift[1],
                0.3 * h[4], 0.3 * h[5], 1.0,
            );
            let from: Vec<Point2<f64>> = (0..6).flat_map(|r| (0..8).map(move |c| Point2::new(c as f64 * 0.1, r as f64 * 0.1))).collect();
            let to: Vec<Point2<f64>> = from.iter().map(|p| apply_homography(&truth, p)).collect();
            let found = homography_dlt(&from, &to).unwrap();
            for (p, q) in from.iter().zip(&to) {
                prop_assert!((apply_homography(&found, p) - q).norm() < 1e-6);
            }
        }
    }

    #[test]
    fn pose_from_a_homography_round_trips() {
        let k = Matrix3::new(500.0, 0.0, 320.0, 0.0, 480.0, 240.0, 0.0, 0.0, 1.0);
        let pose = Isometry3::new(Vector3::new(0.1, -0.2, 2.0), Vector3::new(0.3, -0.2, 0.1));
        let r = pose.rotation.to_rotation_matrix();
        let h = k * Matrix3::from_columns(&[
            r.matrix().column(0).into_owned(),
            r.matrix().column(1).into_owned(),
            pose.translation.vector,
        ]);
        let found = pose_from_homography(&h, &k).unwrap();
        assert!((found.translation.vector - pose.translation.vector).norm() < 1e-9);
        assert!(found.rotation.angle_to(&pose.rotation) < 1e-9);
    }
}
