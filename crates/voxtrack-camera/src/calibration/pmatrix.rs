//! A camera given as a 3×4 projection matrix P (dancer-8view's `<camera>12 numbers</camera>`,
//! row-major), decomposed into K, R, t by RQ decomposition (Hartley & Zisserman §6.2.4).

use std::path::Path;

use nalgebra::{Matrix3, Matrix3x4, Rotation3, Vector3};

use super::{FieldNames, ImageSize, RawCamera, build_camera, camera_name_from_path, read_text, xml_syntax};
use crate::camera::{Camera, Distortion, Intrinsics};
use crate::error::{CameraError, Location};

/// |det M| below this (relative to the norm of M cubed) means P's left 3×3 is singular: a
/// camera at infinity, not a pinhole.
const SINGULAR_RELATIVE_DETERMINANT: f64 = 1e-12;

/// P = `scale` · K · `[R | t]`, with K upper triangular, positive diagonal, `K[2][2]` = 1, and R a
/// proper rotation (det +1).
#[derive(Debug, Clone, PartialEq)]
pub struct ProjectionDecomposition {
    /// K (no distortion: a projection matrix has none).
    pub intrinsics: Intrinsics,
    /// camera_from_world rotation R.
    pub rotation: Rotation3<f64>,
    /// camera_from_world translation t, in P's world units.
    pub translation: Vector3<f64>,
    /// The (possibly negative) factor P carries: P = scale · K · `[R | t]`.
    pub scale: f64,
}

impl ProjectionDecomposition {
    /// scale · K · `[R | t]`.
    pub fn recompose(&self) -> Matrix3x4<f64> {
        let mut rt = Matrix3x4::zeros();
        rt.fixed_view_mut::<3, 3>(0, 0).copy_from(self.rotation.matrix());
        rt.set_column(3, &self.translation);
        self.intrinsics.matrix() * rt * self.scale
    }

    /// ‖recompose() − P‖_F / ‖P‖_F.
    pub fn relative_error(&self, p: &Matrix3x4<f64>) -> f64 {
        (self.recompose() - p).norm() / p.norm()
    }
}

/// RQ-decomposes P. `None` when P is not finite or its left 3×3 is singular.
pub fn decompose_projection_matrix(p: &Matrix3x4<f64>) -> Option<ProjectionDecomposition> {
    if p.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let m: Matrix3<f64> = p.fixed_view::<3, 3>(0, 0).into_owned();
    let m_norm = m.norm();
    if m_norm == 0.0 || m.determinant().abs() < SINGULAR_RELATIVE_DETERMINANT * m_norm.powi(3) {
        return None;
    }
    // RQ from QR: with J the row-reversal, QR of (J M)ᵀ = Q̃ R̃ gives M = (J R̃ᵀ J)(J Q̃ᵀ).
    let j = Matrix3::new(0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0);
    let qr = (j * m).transpose().qr();
    let mut k = j * qr.r().transpose() * j;
    let mut r = j * qr.q().transpose();
    // Make K's diagonal positive: K D, D R with D = diag(sign K_ii) (D² = I).
    let d = Matrix3::from_diagonal(&Vector3::new(k[(0, 0)].signum(), k[(1, 1)].signum(), k[(2, 2)].signum()));
    k *= d;
    r = d * r;
    // P is defined up to scale, sign included: a reflection in R is the sign of P.
    let mut sign = 1.0;
    if r.determinant() < 0.0 {
        r = -r;
        sign = -1.0;
    }
    let scale = k[(2, 2)];
    let k_unit = k / scale;
    let p4: Vector3<f64> = p.column(3).into_owned() * sign;
    let translation = k_unit.try_inverse()? * p4 / scale;
    Some(ProjectionDecomposition {
        intrinsics: Intrinsics {
            fx_px: k_unit[(0, 0)],
            fy_px: k_unit[(1, 1)],
            cx_px: k_unit[(0, 2)],
            cy_px: k_unit[(1, 2)],
            skew_px: k_unit[(0, 1)],
        },
        rotation: Rotation3::from_matrix_unchecked(r),
        translation,
        scale: scale * sign,
    })
}

/// A camera from its projection matrix (no distortion), named `name`, of image size `size`.
/// Its world unit is P's (metres for dancer-8view).
pub fn camera_from_projection_matrix(
    p: &Matrix3x4<f64>,
    name: &str,
    size: ImageSize,
) -> Result<Camera, CameraError> {
    camera_from_projection_matrix_at(p, name, size, &Location::file("<matrix>").with_camera(name))
}

fn camera_from_projection_matrix_at(
    p: &Matrix3x4<f64>,
    name: &str,
    size: ImageSize,
    at: &Location,
) -> Result<Camera, CameraError> {
    let decomposition = decompose_projection_matrix(p).ok_or_else(|| CameraError::InvalidValue {
        at: Box::new(at.clone()),
        field: "camera".into(),
        value: format!("{:?}", p.transpose().as_slice()),
        reason: "not a finite projection matrix with an invertible left 3×3".into(),
    })?;
    let raw = RawCamera {
        name: name.to_string(),
        width_px: size.width_px,
        height_px: size.height_px,
        intrinsics: decomposition.intrinsics,
        distortion: Distortion::default(),
        rotation: decomposition.rotation.into_inner(),
        translation_m: decomposition.translation,
    };
    let names = FieldNames {
        width: "width",
        height: "height",
        fx: "camera",
        fy: "camera",
        cx: "camera",
        cy: "camera",
        skew: "camera",
        distortion: "camera",
        rotation: "camera",
        translation: "camera",
    };
    build_camera(raw, &|_| at.clone(), &names)
}

/// Reads a projection-matrix XML file (`<camera>` holding 12 numbers, row-major). The name
/// defaults to the file stem and the size to [`super::DEFAULT_PROJECTION_IMAGE_SIZE`].
pub fn read_projection_matrix(
    path: impl AsRef<Path>,
    name: Option<&str>,
    size: Option<ImageSize>,
) -> Result<Camera, CameraError> {
    let path = path.as_ref();
    let name = name.map_or_else(|| camera_name_from_path(path), str::to_string);
    camera_from_projection_str(
        &read_text(path)?,
        &path.display().to_string(),
        &name,
        size.unwrap_or(super::DEFAULT_PROJECTION_IMAGE_SIZE),
    )
}

/// The 3×4 matrix of a `<camera>` XML text (12 numbers, row-major); `file` names it in errors.
pub fn projection_matrix_from_str(text: &str, file: &str) -> Result<Matrix3x4<f64>, CameraError> {
    let doc = roxmltree::Document::parse(text).map_err(|e| xml_syntax(file, &e))?;
    let root = doc.root_element();
    let at = Location::file(file).with_line(doc.text_pos_at(root.range().start).row as usize);
    if root.tag_name().name() != "camera" {
        return Err(CameraError::UnknownFormat {
            file: file.into(),
            reason: format!("XML root <{}>, expected <camera>", root.tag_name().name()),
        });
    }
    let text = root.text().unwrap_or("");
    let values = text
        .split_whitespace()
        .map(|s| {
            s.parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| CameraError::InvalidValue {
                at: Box::new(at.clone()),
                field: "camera".into(),
                value: s.into(),
                reason: "expected a finite number".into(),
            })
        })
        .collect::<Result<Vec<f64>, _>>()?;
    if values.len() != 12 {
        return Err(CameraError::WrongSize {
            at: Box::new(at),
            field: "camera".into(),
            expected: "12 (3x4 row-major)".into(),
            actual: values.len(),
        });
    }
    Ok(Matrix3x4::from_row_slice(&values))
}

pub(crate) fn camera_from_projection_str(
    text: &str,
    file: &str,
    name: &str,
    size: ImageSize,
) -> Result<Camera, CameraError> {
    let p = projection_matrix_from_str(text, file)?;
    camera_from_projection_matrix_at(&p, name, size, &Location::file(file).with_camera(name))
}
