//! voxtrack's own `calibration.toml` (format in the module docs of [`crate::calibration`]).

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::Vector3;

use super::fields::{
    Fields, TextBlock, parse_toml, text_blocks, toml_float, toml_floats, toml_matrix3, toml_string,
};
use super::{FieldNames, RawCamera, build_camera, read_text, write_text};
use crate::camera::{Camera, CameraRig, Distortion, Intrinsics};
use crate::error::{CameraError, Location};

/// The only version of the format so far.
const FORMAT_VERSION: i64 = 1;

const CAMERA_KEYS: [&str; 12] = [
    "name",
    "width_px",
    "height_px",
    "fx_px",
    "fy_px",
    "cx_px",
    "cy_px",
    "skew_px",
    "distortion",
    "rotation",
    "translation_m",
    "comment",
];

const NAMES: FieldNames<'static> = FieldNames {
    width: "width_px",
    height: "height_px",
    fx: "fx_px",
    fy: "fy_px",
    cx: "cx_px",
    cy: "cy_px",
    skew: "skew_px",
    distortion: "distortion",
    rotation: "rotation",
    translation: "translation_m",
};

/// Reads a native `calibration.toml`.
pub fn read_rig(path: impl AsRef<Path>) -> Result<CameraRig, CameraError> {
    let path = path.as_ref();
    rig_from_toml_str_in(&read_text(path)?, &path.display().to_string())
}

/// Writes a native `calibration.toml` (overwriting `path`).
pub fn write_rig(path: impl AsRef<Path>, rig: &CameraRig) -> Result<(), CameraError> {
    write_text(path.as_ref(), &rig_to_toml_string(rig))
}

/// Parses native `calibration.toml` text (errors name the file `<string>`).
pub fn rig_from_toml_str(text: &str) -> Result<CameraRig, CameraError> {
    rig_from_toml_str_in(text, "<string>")
}

pub(crate) fn rig_from_toml_str_in(text: &str, file: &str) -> Result<CameraRig, CameraError> {
    let table = parse_toml(text, file)?;
    let mut blocks = text_blocks(text);
    let camera_blocks: Vec<TextBlock<'_>> =
        blocks.iter().filter(|b| b.header == "[[cameras]]").cloned().collect();
    let top = Fields::new(&table, Location::file(file)).with_block(Some(blocks.swap_remove(0)));
    top.deny_unknown(&["version", "cameras", "comment"])?;
    if let Some(version) = table.get("version")
        && version.as_integer() != Some(FORMAT_VERSION)
    {
        return Err(CameraError::Unsupported {
            at: Box::new(top.locate("version")),
            what: format!("calibration.toml version {version} (this build reads version {FORMAT_VERSION})"),
        });
    }
    let cameras = top.get("cameras")?;
    let entries = cameras.as_array().ok_or_else(|| CameraError::InvalidValue {
        at: Box::new(top.locate("cameras")),
        field: "cameras".into(),
        value: cameras.to_string(),
        reason: "expected an array of tables ([[cameras]])".into(),
    })?;
    if entries.is_empty() {
        return Err(CameraError::MissingField { at: Box::new(top.at.clone()), field: "cameras".into() });
    }
    let mut rig = Vec::with_capacity(entries.len());
    for (index, entry) in entries.iter().enumerate() {
        let block = camera_blocks.get(index).cloned();
        let mut camera_at = Location::file(file).with_camera(format!("#{index}"));
        if let Some(b) = &block {
            camera_at = camera_at.with_line(b.header_line);
        }
        let Some(table) = entry.as_table() else {
            return Err(CameraError::InvalidValue {
                at: Box::new(camera_at),
                field: "cameras".into(),
                value: entry.to_string(),
                reason: "each camera must be a table".into(),
            });
        };
        let camera = camera_from_table(table, camera_at.clone(), block)?;
        if rig.iter().any(|c: &Camera| c.name == camera.name) {
            return Err(CameraError::InvalidValue {
                at: Box::new(camera_at.with_camera(camera.name.clone())),
                field: "name".into(),
                value: toml_string(&camera.name),
                reason: "camera names must be unique".into(),
            });
        }
        rig.push(camera);
    }
    Ok(CameraRig::new(rig))
}

fn camera_from_table(
    table: &toml::Table,
    at: Location,
    block: Option<TextBlock<'_>>,
) -> Result<Camera, CameraError> {
    let mut fields = Fields::new(table, at).with_block(block);
    let name = fields.string("name")?;
    fields.at = fields.at.with_camera(name.clone());
    fields.deny_unknown(&CAMERA_KEYS)?;
    let width_px = fields.dimension("width_px", fields.get("width_px")?)?;
    let height_px = fields.dimension("height_px", fields.get("height_px")?)?;
    let intrinsics = Intrinsics {
        fx_px: fields.f64("fx_px")?,
        fy_px: fields.f64("fy_px")?,
        cx_px: fields.f64("cx_px")?,
        cy_px: fields.f64("cy_px")?,
        skew_px: fields.opt_f64("skew_px")?.unwrap_or(0.0),
    };
    let distortion = match table.get("distortion") {
        None => Distortion::default(),
        Some(_) => {
            let c = fields.numbers("distortion", &[5])?;
            Distortion::from_array([c[0], c[1], c[2], c[3], c[4]])
        }
    };
    let raw = RawCamera {
        name,
        width_px,
        height_px,
        intrinsics,
        distortion,
        rotation: fields.matrix3("rotation")?,
        translation_m: fields.vector3("translation_m")?,
    };
    build_camera(raw, &|field| fields.locate(field), &NAMES)
}

/// The native `calibration.toml` text of a rig.
pub fn rig_to_toml_string(rig: &CameraRig) -> String {
    let mut out = String::new();
    out.push_str(
        "# voxtrack calibration: world metres (z up), camera_from_world into the OpenCV camera\n\
         # frame (x right, y down, z forward); pixel centres at integer coordinates.\n\
         # point_in_camera = rotation * point_in_world + translation_m; distortion = OpenCV\n\
         # [k1, k2, p1, p2, k3].\n",
    );
    let _ = writeln!(out, "version = {FORMAT_VERSION}");
    for camera in &rig.cameras {
        let k = &camera.intrinsics;
        let rotation = camera.camera_from_world.rotation.to_rotation_matrix().into_inner();
        let translation: Vector3<f64> = camera.camera_from_world.translation.vector;
        let _ = writeln!(out, "\n[[cameras]]");
        let _ = writeln!(out, "name = {}", toml_string(&camera.name));
        let _ = writeln!(out, "width_px = {}", camera.width);
        let _ = writeln!(out, "height_px = {}", camera.height);
        let _ = writeln!(out, "fx_px = {}", toml_float(k.fx_px));
        let _ = writeln!(out, "fy_px = {}", toml_float(k.fy_px));
        let _ = writeln!(out, "cx_px = {}", toml_float(k.cx_px));
        let _ = writeln!(out, "cy_px = {}", toml_float(k.cy_px));
        let _ = writeln!(out, "skew_px = {}", toml_float(k.skew_px));
        let _ = writeln!(out, "distortion = {}", toml_floats(&camera.distortion.as_array()));
        let _ = writeln!(out, "rotation = {}", toml_matrix3(&rotation));
        let _ = writeln!(out, "translation_m = {}", toml_floats(translation.as_slice()));
    }
    out
}
