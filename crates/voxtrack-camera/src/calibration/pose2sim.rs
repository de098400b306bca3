//! Pose2Sim / Anipose `Calib.toml`.
//!
//! One table per camera (any name but `metadata`; Pose2Sim writes `[cam_01]`, Anipose
//! `[cam_0]`), in file order:
//!
//! ```toml
//! [cam_01]
//! name = "cam01"
//! size = [1088.0, 1920.0]          # width, height in pixels
//! matrix = [[1681.2, 0.0, 532.97], [0.0, 1681.1, 948.1], [0.0, 0.0, 1.0]]
//! distortions = [-0.046, 0.14, 0.0006, 0.0007]  # k1 k2 p1 p2 (Anipose: 5, with k3)
//! rotation = [1.67, 1.03, -0.39]   # Rodrigues vector of camera_from_world
//! translation = [0.26, 0.96, 2.93] # camera_from_world translation, metres
//! fisheye = false
//!
//! [metadata]
//! adjusted = false
//! error = 0.0
//! ```

use std::fmt::Write as _;
use std::path::Path;

use super::fields::{
    Fields, TextBlock, header_name, parse_toml, text_blocks, toml_float, toml_floats, toml_string,
};
use super::{FieldNames, RawCamera, build_camera, read_text, rodrigues_from_rotation, write_text};
use crate::camera::{Camera, CameraRig, Distortion, Intrinsics};
use crate::error::{CameraError, Location};

/// How far K's fixed entries (`K[1][0]`, `K[2][0]`, `K[2][1]`, `K[2][2] − 1`) may be from 0.
const CAMERA_MATRIX_TOLERANCE: f64 = 1e-9;

const NAMES: FieldNames<'static> = FieldNames {
    width: "size",
    height: "size",
    fx: "matrix",
    fy: "matrix",
    cx: "matrix",
    cy: "matrix",
    skew: "matrix",
    distortion: "distortions",
    rotation: "rotation",
    translation: "translation",
};

/// Reads a Pose2Sim / Anipose `Calib.toml`.
pub fn read_pose2sim_toml(path: impl AsRef<Path>) -> Result<CameraRig, CameraError> {
    let path = path.as_ref();
    rig_from_pose2sim_str(&read_text(path)?, &path.display().to_string())
}

/// Parses Pose2Sim / Anipose `Calib.toml` text; `file` names it in errors.
pub fn rig_from_pose2sim_str(text: &str, file: &str) -> Result<CameraRig, CameraError> {
    let table = parse_toml(text, file)?;
    let blocks = text_blocks(text);
    let mut cameras = Vec::new();
    for (key, value) in &table {
        if key == "metadata" {
            continue;
        }
        let block = blocks.iter().find(|b| header_name(b.header) == Some(key.as_str())).cloned();
        let mut at = Location::file(file).with_camera(key.clone());
        if let Some(b) = &block {
            at = at.with_line(b.header_line);
        }
        let Some(section) = value.as_table() else {
            return Err(CameraError::InvalidValue {
                at: Box::new(at),
                field: key.clone(),
                value: value.to_string(),
                reason: "expected a camera table".into(),
            });
        };
        cameras.push(camera_from_section(key, section, at, block)?);
    }
    if cameras.is_empty() {
        return Err(CameraError::MissingField {
            at: Box::new(Location::file(file)),
            field: "[cam_01]".into(),
        });
    }
    Ok(CameraRig::new(cameras))
}

fn camera_from_section(
    key: &str,
    section: &toml::Table,
    at: Location,
    block: Option<TextBlock<'_>>,
) -> Result<Camera, CameraError> {
    let mut fields = Fields::new(section, at).with_block(block);
    let name = match section.get("name") {
        Some(_) => fields.string("name")?,
        None => key.to_string(),
    };
    fields.at = fields.at.with_camera(name.clone());
    if fields.bool_or("fisheye", false)? {
        return Err(CameraError::Unsupported {
            at: Box::new(fields.locate("fisheye")),
            what: "fisheye = true (only the pinhole + OpenCV k1 k2 p1 p2 k3 model is supported)".into(),
        });
    }
    // Type and length errors first, then each value as a pixel count.
    fields.numbers("size", &[2])?;
    let (width_px, height_px) = match fields.get("size")?.as_array().map(Vec::as_slice) {
        Some([w, h]) => (fields.dimension("size", w)?, fields.dimension("size", h)?),
        _ => {
            return Err(CameraError::MissingField {
                at: Box::new(fields.locate("size")),
                field: "size".into(),
            });
        }
    };

    let k = fields.matrix3("matrix")?;
    for (i, j, expected) in [(1, 0, 0.0), (2, 0, 0.0), (2, 1, 0.0), (2, 2, 1.0)] {
        let value: f64 = k[(i, j)];
        if (value - expected).abs() > CAMERA_MATRIX_TOLERANCE {
            return Err(CameraError::InvalidValue {
                at: Box::new(fields.locate("matrix")),
                field: "matrix".into(),
                value: format!("[{i}][{j}] = {value}"),
                reason: format!("a camera matrix has {expected} there"),
            });
        }
    }
    let intrinsics = Intrinsics {
        fx_px: k[(0, 0)],
        fy_px: k[(1, 1)],
        cx_px: k[(0, 2)],
        cy_px: k[(1, 2)],
        skew_px: k[(0, 1)],
    };
    let d = fields.numbers("distortions", &[4, 5])?;
    let distortion = Distortion::from_array([d[0], d[1], d[2], d[3], d.get(4).copied().unwrap_or(0.0)]);
    let rodrigues = fields.vector3("rotation")?;
    let rotation = super::rotation_from_rodrigues(&rodrigues).to_rotation_matrix().into_inner();
    let raw = RawCamera {
        name,
        width_px,
        height_px,
        intrinsics,
        distortion,
        rotation,
        translation_m: fields.vector3("translation")?,
    };
    build_camera(raw, &|field| fields.locate(field), &NAMES)
}

/// Writes a Pose2Sim `Calib.toml` (overwriting `path`).
pub fn write_pose2sim_toml(path: impl AsRef<Path>, rig: &CameraRig) -> Result<(), CameraError> {
    write_text(path.as_ref(), &pose2sim_toml_string(rig))
}

/// The Pose2Sim `Calib.toml` text of a rig: sections `[cam_01]`, `[cam_02]`, ... holding each
/// camera's name; `distortions` has 4 values, or 5 when k3 ≠ 0 (as Anipose writes).
pub fn pose2sim_toml_string(rig: &CameraRig) -> String {
    let mut out = String::new();
    for (index, camera) in rig.cameras.iter().enumerate() {
        let k = &camera.intrinsics;
        let d = camera.distortion.as_array();
        let distortions = if camera.distortion.k3 == 0.0 { &d[..4] } else { &d[..] };
        let rodrigues = rodrigues_from_rotation(&camera.camera_from_world.rotation);
        let translation = camera.camera_from_world.translation.vector;
        let _ = writeln!(out, "[cam_{:02}]", index + 1);
        let _ = writeln!(out, "name = {}", toml_string(&camera.name));
        let _ = writeln!(out, "size = {}", toml_floats(&[f64::from(camera.width), f64::from(camera.height)]));
        let _ = writeln!(
            out,
            "matrix = [{}, {}, {}]",
            toml_floats(&[k.fx_px, k.skew_px, k.cx_px]),
            toml_floats(&[0.0, k.fy_px, k.cy_px]),
            toml_floats(&[0.0, 0.0, 1.0])
        );
        let _ = writeln!(out, "distortions = {}", toml_floats(distortions));
        let _ = writeln!(out, "rotation = {}", toml_floats(rodrigues.as_slice()));
        let _ = writeln!(out, "translation = {}", toml_floats(translation.as_slice()));
        let _ = writeln!(out, "fisheye = false\n");
    }
    let _ = writeln!(out, "[metadata]\nadjusted = false\nerror = {}", toml_float(0.0));
    out
}
