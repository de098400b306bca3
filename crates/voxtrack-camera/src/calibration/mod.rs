//! Calibration files: voxtrack's native `calibration.toml`, and importers for the formats
//! other tools write.
//!
//! | format | read | write | detected by [`load_any`] from |
//! |---|---|---|---|
//! | native `calibration.toml` (below) | [`read_rig`], [`rig_from_toml_str`] | [`write_rig`], [`rig_to_toml_string`] | a TOML top-level `[[cameras]]` array |
//! | Pose2Sim / Anipose `Calib.toml` | [`read_pose2sim_toml`], [`rig_from_pose2sim_str`] | [`write_pose2sim_toml`], [`pose2sim_toml_string`] | a TOML table with a `matrix` key |
//! | OpenCV FileStorage XML / YAML (one camera) | [`read_opencv`], [`camera_from_opencv_str`] | — | `<opencv_storage>` root / `%YAML` first line |
//! | 3×4 projection matrix XML (one camera) | [`read_projection_matrix`], [`camera_from_projection_matrix`] | — | `<camera>` root holding 12 numbers |
//! | Qualisys `.qca.txt` | [`read_qca`], [`rig_from_qca_str`] | — | `<calibration>` root with `<cameras>` |
//!
//! Every importer returns cameras in voxtrack's conventions (see the crate docs): metres,
//! `camera_from_world` into the OpenCV camera frame, pixel centres at integers. The *world*
//! frame is whatever the file's world is: use [`convert_world_up`] where it is not z-up (the
//! utrecht rig's checkerboard world has z pointing down, `UpAxis::NegZ`).
//!
//! Every camera read is validated: focal lengths finite and > 0, every number finite, image
//! size > 0, rotations orthonormal with determinant +1 within [`ROTATION_TOLERANCE`] (then
//! snapped to the nearest rotation). A problem is a [`CameraError`] naming the file, the
//! line where the format has one, the camera, the field and the value.
//!
//! # The native `calibration.toml`
//!
//! ```toml
//! # voxtrack calibration: world metres (z up), camera_from_world into the OpenCV camera frame
//! version = 1                     # optional; 1 is the only version
//!
//! [[cameras]]                     # one table per camera, in rig order (CameraId 0, 1, ...)
//! name = "cam00"                  # unique within the file
//! width_px = 640                  # image size, pixels (integers > 0)
//! height_px = 480
//! fx_px = 500.0                   # focal lengths, pixels (> 0)
//! fy_px = 500.0
//! cx_px = 319.5                   # principal point, pixels (pixel centres at integers)
//! cy_px = 239.5
//! skew_px = 0.0                   # optional, K[0][1]; default 0
//! distortion = [0.0, 0.0, 0.0, 0.0, 0.0]   # optional, OpenCV [k1, k2, p1, p2, k3]; default 0
//! # camera_from_world rotation, 3x3 row-major: point_in_camera = R * point_in_world + t.
//! # Its rows are the camera's x (right), y (down) and z (forward) axes in world coordinates.
//! rotation = [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]
//! translation_m = [0.0, 1.0, 3.0] # camera_from_world translation t, metres
//! ```
//!
//! Unknown keys are errors (they are most likely typos). The camera centre in the world is
//! `-Rᵀ t`; in the example the camera stands at (0, −3, 1) looking along +y. Numbers are
//! written with the shortest representation that reads back to the same `f64`, so
//! [`write_rig`] then [`read_rig`] gives back the rig exactly (up to the ~1e-16 of the
//! rotation's quaternion storage).
//!
//! ```
//! let text = r#"
//! [[cameras]]
//! name = "cam00"
//! width_px = 640
//! height_px = 480
//! fx_px = 500.0
//! fy_px = 500.0
//! cx_px = 319.5
//! cy_px = 239.5
//! rotation = [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]
//! translation_m = [0.0, 1.0, 3.0]
//! "#;
//! let rig = voxtrack_camera::rig_from_toml_str(text)?;
//! let centre = rig.cameras[0].centre();
//! assert!((centre - nalgebra::Point3::new(0.0, -3.0, 1.0)).norm() < 1e-12);
//! # Ok::<(), voxtrack_camera::CameraError>(())
//! ```

mod fields;
mod native;
mod opencv;
mod pmatrix;
mod pose2sim;
mod qca;
mod world;

use std::path::Path;

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

use crate::camera::{Camera, CameraRig, Distortion, Intrinsics};
use crate::error::{CameraError, Location};

pub use native::{read_rig, rig_from_toml_str, rig_to_toml_string, write_rig};
pub use opencv::{camera_from_opencv_str, read_opencv};
pub use pmatrix::{
    ProjectionDecomposition, camera_from_projection_matrix, decompose_projection_matrix,
    projection_matrix_from_str, read_projection_matrix,
};
pub use pose2sim::{pose2sim_toml_string, read_pose2sim_toml, rig_from_pose2sim_str, write_pose2sim_toml};
pub use qca::{read_qca, rig_from_qca_str};
pub use world::{UpAxis, convert_world_up, world_new_from_world_old};

/// A rotation matrix is accepted when every entry of RᵀR − I and det R − 1 are within this
/// (then it is snapped to the nearest rotation). Loose enough for matrices printed with 6
/// significant digits, tight enough to catch a transposed, scaled or reflected matrix.
pub const ROTATION_TOLERANCE: f64 = 1e-5;

/// Image size assumed for an OpenCV FileStorage file with no `image_width` / `image_height`:
/// the utrecht-4cam recordings' 644×486.
pub const DEFAULT_OPENCV_IMAGE_SIZE: ImageSize = ImageSize { width_px: 644, height_px: 486 };

/// Image size assumed for a projection-matrix file (which holds none): the dancer-8view
/// images' 780×582.
pub const DEFAULT_PROJECTION_IMAGE_SIZE: ImageSize = ImageSize { width_px: 780, height_px: 582 };

/// OpenCV files' translations are read as millimetres unless told otherwise (the utrecht
/// files are; OpenCV itself has no unit).
pub const DEFAULT_OPENCV_METRES_PER_UNIT: f64 = 1e-3;

/// An image size in pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ImageSize {
    /// Width, pixels.
    pub width_px: u32,
    /// Height, pixels.
    pub height_px: u32,
}

/// Choices an importer cannot read from the file itself.
#[derive(Debug, Clone, PartialEq)]
pub struct ImportOptions {
    /// Image size for formats that have none (OpenCV files without `image_width` /
    /// `image_height`, projection matrices). `None`: [`DEFAULT_OPENCV_IMAGE_SIZE`] and
    /// [`DEFAULT_PROJECTION_IMAGE_SIZE`].
    pub image_size: Option<ImageSize>,
    /// Metres per unit of an OpenCV file's `translation_vectors` (default
    /// [`DEFAULT_OPENCV_METRES_PER_UNIT`], millimetres).
    pub opencv_metres_per_unit: f64,
    /// Camera name for single-camera formats. `None`: the file's stem, or its folder's name
    /// when the stem is a generic `config` / `calibration` (utrecht's `cam1/config.xml` gives
    /// `cam1`).
    pub camera_name: Option<String>,
}

impl Default for ImportOptions {
    fn default() -> Self {
        Self { image_size: None, opencv_metres_per_unit: DEFAULT_OPENCV_METRES_PER_UNIT, camera_name: None }
    }
}

/// The calibration formats [`load_any`] recognises.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CalibrationFormat {
    /// voxtrack's `calibration.toml`.
    Native,
    /// Pose2Sim / Anipose `Calib.toml`.
    Pose2Sim,
    /// OpenCV FileStorage XML.
    OpenCvXml,
    /// OpenCV FileStorage YAML.
    OpenCvYaml,
    /// XML `<camera>` holding a 3×4 projection matrix.
    ProjectionMatrix,
    /// Qualisys `.qca.txt`.
    Qualisys,
}

/// Reads a calibration file in any format of the table above, with default
/// [`ImportOptions`]. Single-camera formats give a rig of one camera.
pub fn load_any(path: impl AsRef<Path>) -> Result<CameraRig, CameraError> {
    load_any_with(path, &ImportOptions::default())
}

/// [`load_any`] with explicit options.
pub fn load_any_with(path: impl AsRef<Path>, options: &ImportOptions) -> Result<CameraRig, CameraError> {
    let path = path.as_ref();
    let text = read_text(path)?;
    let file = path.display().to_string();
    let mut options = options.clone();
    if options.camera_name.is_none() {
        options.camera_name = Some(camera_name_from_path(path));
    }
    rig_from_any_str(&text, &file, &options)
}

/// Reads several calibration files (for example one OpenCV file per camera) into one rig, in
/// the order given. Names must stay unique.
pub fn load_many(paths: &[impl AsRef<Path>], options: &ImportOptions) -> Result<CameraRig, CameraError> {
    let mut cameras: Vec<Camera> = Vec::new();
    for path in paths {
        let rig = load_any_with(path, options)?;
        for camera in rig.cameras {
            if cameras.iter().any(|c| c.name == camera.name) {
                return Err(CameraError::InvalidValue {
                    at: Box::new(Location::file(path.as_ref().display().to_string())),
                    field: "name".into(),
                    value: camera.name,
                    reason: "a camera of this name was already loaded".into(),
                });
            }
            cameras.push(camera);
        }
    }
    Ok(CameraRig::new(cameras))
}

/// Which format `text` is in; `file` names it in the error.
pub fn detect_format(text: &str, file: &str) -> Result<CalibrationFormat, CameraError> {
    let trimmed = text.trim_start_matches('\u{feff}').trim_start();
    if trimmed.starts_with("%YAML") {
        return Ok(CalibrationFormat::OpenCvYaml);
    }
    if trimmed.starts_with('<') {
        let doc = roxmltree::Document::parse(text).map_err(|e| xml_syntax(file, &e))?;
        let root = doc.root_element();
        return match root.tag_name().name() {
            "opencv_storage" => Ok(CalibrationFormat::OpenCvXml),
            "camera" => Ok(CalibrationFormat::ProjectionMatrix),
            "calibration" if root.children().any(|n| n.has_tag_name("cameras")) => {
                Ok(CalibrationFormat::Qualisys)
            }
            other => Err(CameraError::UnknownFormat {
                file: file.into(),
                reason: format!("XML root element <{other}>"),
            }),
        };
    }
    // Text whose first meaningful line looks like TOML (`[table]` or `key = value`) is TOML,
    // and a parse error in it (a truncated file) is reported as such, with its line.
    let looks_like_toml = trimmed
        .lines()
        .map(str::trim)
        .find(|l| !l.is_empty() && !l.starts_with('#'))
        .is_some_and(|l| l.starts_with('[') || l.contains('='));
    let table = fields::parse_toml(text, file).map_err(|e| match e {
        CameraError::Syntax { message, .. } if !looks_like_toml => CameraError::UnknownFormat {
            file: file.into(),
            reason: format!("neither XML, OpenCV YAML nor TOML ({message})"),
        },
        other => other,
    })?;
    if table.contains_key("cameras") {
        return Ok(CalibrationFormat::Native);
    }
    if table.values().any(|v| v.as_table().is_some_and(|t| t.contains_key("matrix"))) {
        return Ok(CalibrationFormat::Pose2Sim);
    }
    Err(CameraError::UnknownFormat {
        file: file.into(),
        reason: "TOML with neither a [[cameras]] array (native) nor a table with `matrix` (Pose2Sim)".into(),
    })
}

/// [`load_any_with`] on text already read; `file` names it in errors.
pub fn rig_from_any_str(text: &str, file: &str, options: &ImportOptions) -> Result<CameraRig, CameraError> {
    let name = || options.camera_name.clone().unwrap_or_else(|| "cam00".to_string());
    match detect_format(text, file)? {
        CalibrationFormat::Native => native::rig_from_toml_str_in(text, file),
        CalibrationFormat::Pose2Sim => rig_from_pose2sim_str(text, file),
        CalibrationFormat::OpenCvXml | CalibrationFormat::OpenCvYaml => {
            Ok(CameraRig::new(vec![camera_from_opencv_str(text, file, &name(), options)?]))
        }
        CalibrationFormat::ProjectionMatrix => {
            let size = options.image_size.unwrap_or(DEFAULT_PROJECTION_IMAGE_SIZE);
            Ok(CameraRig::new(vec![pmatrix::camera_from_projection_str(text, file, &name(), size)?]))
        }
        CalibrationFormat::Qualisys => rig_from_qca_str(text, file),
    }
}

/// The default camera name for a single-camera file: its stem, or its folder's name when the
/// stem is generic.
fn camera_name_from_path(path: &Path) -> String {
    const GENERIC_STEMS: [&str; 4] = ["config", "calibration", "camera", "intrinsics"];
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("cam00");
    let stem = stem.split('.').next().unwrap_or(stem);
    if GENERIC_STEMS.contains(&stem.to_ascii_lowercase().as_str())
        && let Some(parent) = path.parent().and_then(|p| p.file_name()).and_then(|s| s.to_str())
    {
        return parent.to_string();
    }
    stem.to_string()
}

fn read_text(path: &Path) -> Result<String, CameraError> {
    std::fs::read_to_string(path)
        .map_err(|source| CameraError::Io { file: path.display().to_string(), source })
}

fn write_text(path: &Path, text: &str) -> Result<(), CameraError> {
    std::fs::write(path, text).map_err(|source| CameraError::Io { file: path.display().to_string(), source })
}

fn xml_syntax(file: &str, e: &roxmltree::Error) -> CameraError {
    let pos = e.pos();
    CameraError::Syntax {
        at: Box::new(Location::file(file).with_line(pos.row as usize)),
        message: e.to_string(),
    }
}

/// A camera as read from a file, before validation.
#[derive(Debug, Clone)]
pub(crate) struct RawCamera {
    pub name: String,
    pub width_px: u32,
    pub height_px: u32,
    pub intrinsics: Intrinsics,
    pub distortion: Distortion,
    /// camera_from_world rotation, not yet checked.
    pub rotation: Matrix3<f64>,
    /// camera_from_world translation, metres.
    pub translation_m: Vector3<f64>,
}

/// Field names used in errors for a [`RawCamera`]'s parts (each format its own).
pub(crate) struct FieldNames<'a> {
    pub width: &'a str,
    pub height: &'a str,
    pub fx: &'a str,
    pub fy: &'a str,
    pub cx: &'a str,
    pub cy: &'a str,
    pub skew: &'a str,
    pub distortion: &'a str,
    pub rotation: &'a str,
    pub translation: &'a str,
}

/// Validates and assembles a camera (the one place every importer goes through).
/// `locate` gives the location of a field (file, line where known, camera).
pub(crate) fn build_camera(
    raw: RawCamera,
    locate: &dyn Fn(&str) -> Location,
    names: &FieldNames<'_>,
) -> Result<Camera, CameraError> {
    let invalid = |field: &str, value: String, reason: &str| CameraError::InvalidValue {
        at: Box::new(locate(field)),
        field: field.into(),
        value,
        reason: reason.into(),
    };
    if raw.width_px == 0 {
        return Err(invalid(names.width, raw.width_px.to_string(), "image width must be > 0"));
    }
    if raw.height_px == 0 {
        return Err(invalid(names.height, raw.height_px.to_string(), "image height must be > 0"));
    }
    let k = &raw.intrinsics;
    for (field, value) in [(names.fx, k.fx_px), (names.fy, k.fy_px)] {
        if !(value.is_finite() && value > 0.0) {
            return Err(invalid(field, value.to_string(), "focal length must be finite and > 0"));
        }
    }
    for (field, value) in [(names.cx, k.cx_px), (names.cy, k.cy_px), (names.skew, k.skew_px)] {
        if !value.is_finite() {
            return Err(invalid(field, value.to_string(), "must be finite"));
        }
    }
    if let Some(c) = raw.distortion.as_array().iter().find(|c| !c.is_finite()) {
        return Err(invalid(names.distortion, c.to_string(), "distortion coefficients must be finite"));
    }
    if let Some(c) = raw.translation_m.iter().find(|c| !c.is_finite()) {
        return Err(invalid(names.translation, c.to_string(), "translation must be finite"));
    }
    let rotation = rotation_from_matrix(&raw.rotation, &locate(names.rotation), names.rotation)?;
    Ok(Camera {
        name: raw.name,
        width: raw.width_px,
        height: raw.height_px,
        intrinsics: raw.intrinsics,
        distortion: raw.distortion,
        camera_from_world: Isometry3::from_parts(Translation3::from(raw.translation_m), rotation),
    })
}

/// Checks that `m` is a rotation within [`ROTATION_TOLERANCE`] and returns the nearest one.
pub(crate) fn rotation_from_matrix(
    m: &Matrix3<f64>,
    at: &Location,
    field: &str,
) -> Result<UnitQuaternion<f64>, CameraError> {
    if let Some(v) = m.iter().find(|v| !v.is_finite()) {
        return Err(CameraError::InvalidValue {
            at: Box::new(at.clone()),
            field: field.into(),
            value: v.to_string(),
            reason: "rotation entries must be finite".into(),
        });
    }
    let orthogonality_error = (m.transpose() * m - Matrix3::identity()).abs().max();
    let determinant = m.determinant();
    if orthogonality_error > ROTATION_TOLERANCE || (determinant - 1.0).abs() > ROTATION_TOLERANCE {
        return Err(CameraError::NotRotation {
            at: Box::new(at.clone()),
            field: field.into(),
            orthogonality_error,
            determinant,
            tolerance: ROTATION_TOLERANCE,
        });
    }
    Ok(UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(nearest_rotation(m))))
}

/// The rotation nearest `m` in the Frobenius norm (U Vᵀ of its SVD, reflection removed).
fn nearest_rotation(m: &Matrix3<f64>) -> Matrix3<f64> {
    let svd = m.svd(true, true);
    match (svd.u, svd.v_t) {
        (Some(u), Some(v_t)) => {
            let d = (u * v_t).determinant().signum();
            u * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * v_t
        }
        // Unreachable (both were requested); `m` already passed the tolerance check.
        _ => *m,
    }
}

/// A rotation matrix from a Rodrigues vector (axis × angle in radians), as OpenCV's
/// `cv::Rodrigues`.
pub fn rotation_from_rodrigues(rodrigues: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_scaled_axis(*rodrigues)
}

/// The Rodrigues vector (axis × angle, angle in [0, π]) of a rotation.
pub fn rodrigues_from_rotation(rotation: &UnitQuaternion<f64>) -> Vector3<f64> {
    rotation.scaled_axis()
}
