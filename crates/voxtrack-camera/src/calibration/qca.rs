//! Qualisys `.qca.txt` calibration (XML).
//!
//! Per `<camera serial=… viewrotation=…>`:
//! - `<fov_video left top right bottom>`: the video image spans these pixel columns / rows
//!   (inclusive), so width = right − left + 1, height = bottom − top + 1;
//! - `<intrinsic>`: `focalLengthU/V`, `centerPointU/V` (and `skew`) in sensor sub-pixel units,
//!   64 per pixel; the centre is shifted by the video window's `left` / `top`;
//!   `radialDistortion1..3` = OpenCV k1 k2 k3 and `tangentalDistortion1..2` = p1 p2, used as
//!   they are. (Pose2Sim's converter divides the distortion by 64 too; we do not: Pose2Sim's
//!   own checkerboard calibration of these same demo cameras, `Calib_scene.toml`, found
//!   k1 ≈ −0.05, k2 ≈ 0.15, which matches the file's values, not a 64th of them);
//! - `<transform x y z r11 … r33>`: the camera centre in the world, millimetres, and a rotation
//!   whose rows (r11 r12 r13 first) are the camera's axes in the world. Qualisys' camera frame
//!   looks down its −z with y up, so camera_from_world = diag(1, −1, −1) · R (OpenCV's frame is
//!   Qualisys' turned by π about x), and t = −camera_from_world · centre. This is the reading of
//!   Pose2Sim's `calib_qca_fun` (transpose, invert, rotate by π about x); on the demo file it puts
//!   the world origin inside all four images with the cameras 3.06–4.44 m from it.
//!
//! `viewrotation` other than 0 (a view rotated in QTM) is rejected as unsupported.

use std::path::Path;

use nalgebra::{Matrix3, Vector3};

use super::{FieldNames, RawCamera, build_camera, read_text, xml_syntax};
use crate::camera::{CameraRig, Distortion, Intrinsics};
use crate::error::{CameraError, Location};

/// Qualisys sensor coordinates have 64 sub-pixel units per pixel.
pub const QUALISYS_SUBPIXELS_PER_PIXEL: f64 = 64.0;

/// Qualisys positions are millimetres.
const METRES_PER_MILLIMETRE: f64 = 1e-3;

const NAMES: FieldNames<'static> = FieldNames {
    width: "fov_video",
    height: "fov_video",
    fx: "intrinsic/focalLengthU",
    fy: "intrinsic/focalLengthV",
    cx: "intrinsic/centerPointU",
    cy: "intrinsic/centerPointV",
    skew: "intrinsic/skew",
    distortion: "intrinsic",
    rotation: "transform",
    translation: "transform",
};

/// Reads a Qualisys `.qca.txt` file.
pub fn read_qca(path: impl AsRef<Path>) -> Result<CameraRig, CameraError> {
    let path = path.as_ref();
    rig_from_qca_str(&read_text(path)?, &path.display().to_string())
}

/// Parses Qualisys `.qca.txt` text; `file` names it in errors.
pub fn rig_from_qca_str(text: &str, file: &str) -> Result<CameraRig, CameraError> {
    let doc = roxmltree::Document::parse(text).map_err(|e| xml_syntax(file, &e))?;
    let root = doc.root_element();
    let line_of = |node: roxmltree::Node<'_, '_>| doc.text_pos_at(node.range().start).row as usize;
    if root.tag_name().name() != "calibration" {
        return Err(CameraError::UnknownFormat {
            file: file.into(),
            reason: format!("XML root <{}>, expected <calibration>", root.tag_name().name()),
        });
    }
    let Some(cameras) = root.children().find(|n| n.has_tag_name("cameras")) else {
        return Err(CameraError::MissingField {
            at: Box::new(Location::file(file)),
            field: "cameras".into(),
        });
    };
    let mut rig = Vec::new();
    for (index, camera) in cameras.children().filter(|n| n.has_tag_name("camera")).enumerate() {
        let name = camera.attribute("serial").map_or_else(|| format!("cam{:02}", index + 1), str::to_string);
        let at = Location::file(file).with_camera(name.clone()).with_line(line_of(camera));
        let child = |tag: &str| {
            camera
                .children()
                .find(|n| n.has_tag_name(tag))
                .ok_or_else(|| CameraError::MissingField { at: Box::new(at.clone()), field: tag.into() })
        };
        // A numeric attribute of `node`, reported as `tag/attribute`.
        let number = |node: roxmltree::Node<'_, '_>, attribute: &str, default: Option<f64>| {
            let field = format!("{}/{attribute}", node.tag_name().name());
            let node_at = at.with_line(line_of(node));
            match node.attribute(attribute) {
                None => default.ok_or(CameraError::MissingField { at: Box::new(node_at), field }),
                Some(text) => text.trim().parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| {
                    CameraError::InvalidValue {
                        at: Box::new(node_at),
                        field,
                        value: text.to_string(),
                        reason: "expected a finite number".into(),
                    }
                }),
            }
        };
        let view_rotation = number(camera, "viewrotation", Some(0.0))?;
        if view_rotation != 0.0 {
            return Err(CameraError::Unsupported {
                at: Box::new(at.clone()),
                what: format!("viewrotation = {view_rotation} (only unrotated views are supported)"),
            });
        }

        let fov = child("fov_video")?;
        let [left, top, right, bottom] = [
            number(fov, "left", None)?,
            number(fov, "top", None)?,
            number(fov, "right", None)?,
            number(fov, "bottom", None)?,
        ];
        let extent = |low: f64, high: f64, what: &str| {
            let size = high - low + 1.0;
            if size >= 1.0 && size.fract() == 0.0 && size <= f64::from(u32::MAX) {
                Ok(size as u32)
            } else {
                Err(CameraError::InvalidValue {
                    at: Box::new(at.with_line(line_of(fov))),
                    field: format!("fov_video/{what}"),
                    value: format!("{low}..={high}"),
                    reason: "the video window must span a positive whole number of pixels".into(),
                })
            }
        };
        let width_px = extent(left, right, "left,right")?;
        let height_px = extent(top, bottom, "top,bottom")?;

        let intrinsic = child("intrinsic")?;
        let sub = QUALISYS_SUBPIXELS_PER_PIXEL;
        let intrinsics = Intrinsics {
            fx_px: number(intrinsic, "focalLengthU", None)? / sub,
            fy_px: number(intrinsic, "focalLengthV", None)? / sub,
            cx_px: number(intrinsic, "centerPointU", None)? / sub - left,
            cy_px: number(intrinsic, "centerPointV", None)? / sub - top,
            skew_px: number(intrinsic, "skew", Some(0.0))? / sub,
        };
        let distortion = Distortion {
            k1: number(intrinsic, "radialDistortion1", None)?,
            k2: number(intrinsic, "radialDistortion2", None)?,
            k3: number(intrinsic, "radialDistortion3", Some(0.0))?,
            p1: number(intrinsic, "tangentalDistortion1", None)?,
            p2: number(intrinsic, "tangentalDistortion2", None)?,
        };

        let transform = child("transform")?;
        let mut qualisys_from_world = Matrix3::zeros();
        for i in 0..3 {
            for j in 0..3 {
                qualisys_from_world[(i, j)] = number(transform, &format!("r{}{}", i + 1, j + 1), None)?;
            }
        }
        let centre_in_world_m = Vector3::new(
            number(transform, "x", None)?,
            number(transform, "y", None)?,
            number(transform, "z", None)?,
        ) * METRES_PER_MILLIMETRE;
        let opencv_from_qualisys = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0));
        let rotation = opencv_from_qualisys * qualisys_from_world;
        let raw = RawCamera {
            name,
            width_px,
            height_px,
            intrinsics,
            distortion,
            rotation,
            translation_m: -(rotation * centre_in_world_m),
        };
        rig.push(build_camera(raw, &|_| at.clone(), &NAMES)?);
    }
    if rig.is_empty() {
        return Err(CameraError::MissingField {
            at: Box::new(Location::file(file)),
            field: "cameras/camera".into(),
        });
    }
    Ok(CameraRig::new(rig))
}
