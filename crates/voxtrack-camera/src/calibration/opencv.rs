//! OpenCV FileStorage files (XML and YAML) holding one camera.
//!
//! Nodes read (as OpenCV's calibration samples write them):
//! - `camera_matrix`: 3×3 K (skew in `K[0][1]` kept);
//! - `distortion_coefficients`: 4 or 5 values (k1 k2 p1 p2 [k3]); 8, 12 or 14 are accepted only
//!   when the coefficients past the fifth are all zero;
//! - `rotation_vectors`: the Rodrigues vector of camera_from_world (3 values), or instead
//!   `rotation_matrix`: camera_from_world as 3×3;
//! - `translation_vectors`: camera_from_world translation (3 values), in the unit of
//!   [`ImportOptions::opencv_metres_per_unit`] (default millimetres);
//! - `image_width`, `image_height` if present, else [`ImportOptions::image_size`], else
//!   [`DEFAULT_OPENCV_IMAGE_SIZE`].
//!
//! Both syntaxes are parsed here, without OpenCV: XML `<opencv_storage>` with
//! `type_id="opencv-matrix"` nodes, and YAML `%YAML:1.0` with `!!opencv-matrix` nodes
//! (`rows`, `cols`, `dt`, `data: [ ... ]`, the data list possibly spanning lines).

use std::path::Path;

use nalgebra::{Matrix3, Vector3};

use super::{
    DEFAULT_OPENCV_IMAGE_SIZE, FieldNames, ImportOptions, RawCamera, build_camera, camera_name_from_path,
    read_text, rotation_from_rodrigues, xml_syntax,
};
use crate::camera::{Camera, Distortion, Intrinsics};
use crate::error::{CameraError, Location};

/// How far K's fixed entries (`K[1][0]`, `K[2][0]`, `K[2][1]`, `K[2][2] − 1`) may be from 0.
const CAMERA_MATRIX_TOLERANCE: f64 = 1e-9;

const NAMES: FieldNames<'static> = FieldNames {
    width: "image_width",
    height: "image_height",
    fx: "camera_matrix",
    fy: "camera_matrix",
    cx: "camera_matrix",
    cy: "camera_matrix",
    skew: "camera_matrix",
    distortion: "distortion_coefficients",
    rotation: "rotation_vectors",
    translation: "translation_vectors",
};

/// One top-level FileStorage node.
#[derive(Debug, Clone)]
enum Node {
    Matrix { rows: usize, cols: usize, data: Vec<f64> },
    Scalar(String),
    Other,
}

#[derive(Debug, Clone)]
struct Entry {
    name: String,
    node: Node,
    line: usize,
}

/// Reads an OpenCV FileStorage file (XML or YAML, told apart by content) as one camera.
pub fn read_opencv(path: impl AsRef<Path>, options: &ImportOptions) -> Result<Camera, CameraError> {
    let path = path.as_ref();
    let text = read_text(path)?;
    let name = options.camera_name.clone().unwrap_or_else(|| camera_name_from_path(path));
    camera_from_opencv_str(&text, &path.display().to_string(), &name, options)
}

/// Parses OpenCV FileStorage text (XML or YAML) as one camera named `name`; `file` names it in
/// errors.
pub fn camera_from_opencv_str(
    text: &str,
    file: &str,
    name: &str,
    options: &ImportOptions,
) -> Result<Camera, CameraError> {
    let trimmed = text.trim_start_matches('\u{feff}').trim_start();
    let entries = if trimmed.starts_with('<') { parse_xml(text, file)? } else { parse_yaml(text, file)? };
    camera_from_entries(&entries, file, name, options)
}

fn parse_xml(text: &str, file: &str) -> Result<Vec<Entry>, CameraError> {
    let doc = roxmltree::Document::parse(text).map_err(|e| xml_syntax(file, &e))?;
    let root = doc.root_element();
    if root.tag_name().name() != "opencv_storage" {
        return Err(CameraError::UnknownFormat {
            file: file.into(),
            reason: format!("XML root <{}>, expected <opencv_storage>", root.tag_name().name()),
        });
    }
    let mut entries = Vec::new();
    for element in root.children().filter(roxmltree::Node::is_element) {
        let line = doc.text_pos_at(element.range().start).row as usize;
        let name = element.tag_name().name().to_string();
        let at = Location::file(file).with_line(line);
        let node = if element.attribute("type_id") == Some("opencv-matrix") {
            let child = |key: &str| {
                element.children().find(|n| n.has_tag_name(key)).map(|n| n.text().unwrap_or("").to_string())
            };
            let rows = child("rows");
            let cols = child("cols");
            let data = child("data");
            matrix_node(&at, &name, rows.as_deref(), cols.as_deref(), data.as_deref())?
        } else if element.children().any(|n| n.is_element()) {
            Node::Other
        } else {
            Node::Scalar(element.text().unwrap_or("").trim().to_string())
        };
        entries.push(Entry { name, node, line });
    }
    Ok(entries)
}

/// Builds a matrix node from its `rows`, `cols` and `data` texts (`data` whitespace or comma
/// separated, brackets allowed).
fn matrix_node(
    at: &Location,
    name: &str,
    rows: Option<&str>,
    cols: Option<&str>,
    data: Option<&str>,
) -> Result<Node, CameraError> {
    let missing =
        |part: &str| CameraError::MissingField { at: Box::new(at.clone()), field: format!("{name}/{part}") };
    let count = |part: &str, text: &str| {
        text.trim().parse::<usize>().map_err(|_| CameraError::InvalidValue {
            at: Box::new(at.clone()),
            field: format!("{name}/{part}"),
            value: text.trim().to_string(),
            reason: "expected a whole number".into(),
        })
    };
    let rows = count("rows", rows.ok_or_else(|| missing("rows"))?)?;
    let cols = count("cols", cols.ok_or_else(|| missing("cols"))?)?;
    let data = data.ok_or_else(|| missing("data"))?;
    let values = data
        .split(|c: char| c.is_whitespace() || c == ',' || c == '[' || c == ']')
        .filter(|s| !s.is_empty())
        .map(|s| parse_number(at, name, s))
        .collect::<Result<Vec<f64>, _>>()?;
    if values.len() != rows * cols {
        return Err(CameraError::WrongSize {
            at: Box::new(at.clone()),
            field: format!("{name}/data"),
            expected: format!("{rows}x{cols} = {}", rows * cols),
            actual: values.len(),
        });
    }
    Ok(Node::Matrix { rows, cols, data: values })
}

fn parse_number(at: &Location, field: &str, text: &str) -> Result<f64, CameraError> {
    let invalid = |reason: &str| CameraError::InvalidValue {
        at: Box::new(at.clone()),
        field: field.into(),
        value: text.into(),
        reason: reason.into(),
    };
    let x: f64 = text.parse().map_err(|_| invalid("expected a number"))?;
    if x.is_finite() { Ok(x) } else { Err(invalid("must be finite")) }
}

/// The subset of YAML that OpenCV's FileStorage writes for calibration files.
fn parse_yaml(text: &str, file: &str) -> Result<Vec<Entry>, CameraError> {
    let lines: Vec<&str> = text.lines().collect();
    let syntax = |line: usize, message: String| CameraError::Syntax {
        at: Box::new(Location::file(file).with_line(line + 1)),
        message,
    };
    match lines.iter().find(|l| !l.trim().is_empty()) {
        Some(first) if first.trim_start_matches('\u{feff}').starts_with("%YAML") => {}
        _ => return Err(syntax(0, "an OpenCV YAML file starts with `%YAML:1.0`".into())),
    }
    let is_skipped = |l: &str| {
        let t = l.trim();
        t.is_empty() || t.starts_with('#') || t.starts_with('%') || t == "---" || t == "..."
    };
    let mut entries = Vec::new();
    let mut i = 0;
    while i < lines.len() {
        let line = lines[i];
        if is_skipped(line) {
            i += 1;
            continue;
        }
        if line.starts_with([' ', '\t']) {
            return Err(syntax(i, format!("unexpected indented line `{}`", line.trim())));
        }
        let Some((key, rest)) = line.split_once(':') else {
            return Err(syntax(i, format!("expected `key: value`, found `{}`", line.trim())));
        };
        let (name, rest, start) = (key.trim().to_string(), strip_comment(rest).trim(), i);
        i += 1;
        let node = if rest.starts_with("!!opencv-matrix") || rest.is_empty() {
            // An indented block mapping follows.
            let (mut rows, mut cols, mut data) = (None, None, None);
            while i < lines.len() && (lines[i].starts_with([' ', '\t']) || is_skipped(lines[i])) {
                if is_skipped(lines[i]) {
                    i += 1;
                    continue;
                }
                let sub = lines[i].trim();
                let Some((sub_key, sub_rest)) = sub.split_once(':') else {
                    return Err(syntax(i, format!("expected `key: value`, found `{sub}`")));
                };
                let mut value = strip_comment(sub_rest).trim().to_string();
                let value_line = i;
                i += 1;
                if value.starts_with('[') {
                    while !value.contains(']') {
                        if i >= lines.len() {
                            return Err(syntax(
                                value_line,
                                format!("`{name}/{}` has no closing `]` (truncated file?)", sub_key.trim()),
                            ));
                        }
                        value.push(' ');
                        value.push_str(strip_comment(lines[i]).trim());
                        i += 1;
                    }
                }
                match sub_key.trim() {
                    "rows" => rows = Some(value),
                    "cols" => cols = Some(value),
                    "data" => data = Some(value),
                    _ => {}
                }
            }
            if rest.starts_with("!!opencv-matrix") {
                let at = Location::file(file).with_line(start + 1);
                matrix_node(&at, &name, rows.as_deref(), cols.as_deref(), data.as_deref())?
            } else {
                Node::Other
            }
        } else if rest.starts_with('[') {
            let mut value = rest.to_string();
            while !value.contains(']') {
                if i >= lines.len() {
                    return Err(syntax(start, format!("`{name}` has no closing `]` (truncated file?)")));
                }
                value.push_str(strip_comment(lines[i]).trim());
                i += 1;
            }
            Node::Other
        } else {
            Node::Scalar(rest.trim_matches('"').to_string())
        };
        entries.push(Entry { name, node, line: start + 1 });
    }
    Ok(entries)
}

fn strip_comment(s: &str) -> &str {
    s.split_once('#').map_or(s, |(before, _)| before)
}

fn camera_from_entries(
    entries: &[Entry],
    file: &str,
    name: &str,
    options: &ImportOptions,
) -> Result<Camera, CameraError> {
    let at = Location::file(file).with_camera(name);
    let find = |key: &str| entries.iter().find(|e| e.name == key);
    let entry_at = |e: &Entry| at.with_line(e.line);
    // A matrix node with `expected` elements (any shape with that many).
    let matrix = |key: &str, expected: &[usize]| -> Result<Option<(Vec<f64>, Location)>, CameraError> {
        let Some(entry) = find(key) else { return Ok(None) };
        let loc = entry_at(entry);
        match &entry.node {
            Node::Matrix { data, rows, cols } => {
                if expected.contains(&data.len()) {
                    Ok(Some((data.clone(), loc)))
                } else {
                    Err(CameraError::WrongSize {
                        at: Box::new(loc),
                        field: key.into(),
                        expected: format!(
                            "{} (found {rows}x{cols})",
                            expected.iter().map(usize::to_string).collect::<Vec<_>>().join(" or ")
                        ),
                        actual: data.len(),
                    })
                }
            }
            _ => Err(CameraError::InvalidValue {
                at: Box::new(loc),
                field: key.into(),
                value: "(not a matrix)".into(),
                reason: "expected an opencv-matrix node".into(),
            }),
        }
    };
    let missing = |field: &str| CameraError::MissingField { at: Box::new(at.clone()), field: field.into() };

    let (k, k_at) = matrix("camera_matrix", &[9])?.ok_or_else(|| missing("camera_matrix"))?;
    for (index, expected) in [(3, 0.0), (6, 0.0), (7, 0.0), (8, 1.0)] {
        let value: f64 = k[index];
        if (value - expected).abs() > CAMERA_MATRIX_TOLERANCE {
            return Err(CameraError::InvalidValue {
                at: Box::new(k_at),
                field: "camera_matrix".into(),
                value: format!("[{}][{}] = {value}", index / 3, index % 3),
                reason: format!("a camera matrix has {expected} there"),
            });
        }
    }
    let intrinsics = Intrinsics { fx_px: k[0], fy_px: k[4], cx_px: k[2], cy_px: k[5], skew_px: k[1] };
    // Checked here too (not only in `build_camera`) so that the error has K's line.
    if let Some(f) = [k[0], k[4]].into_iter().find(|f| *f <= 0.0) {
        return Err(CameraError::InvalidValue {
            at: Box::new(k_at),
            field: "camera_matrix".into(),
            value: f.to_string(),
            reason: "focal length must be finite and > 0".into(),
        });
    }

    let (d, d_at) = matrix("distortion_coefficients", &[4, 5, 8, 12, 14])?
        .ok_or_else(|| missing("distortion_coefficients"))?;
    if let Some(extra) = d.iter().skip(5).find(|c| **c != 0.0) {
        return Err(CameraError::Unsupported {
            at: Box::new(d_at),
            what: format!(
                "distortion_coefficients beyond k3 (rational / thin-prism / tilt model, e.g. {extra}); only k1 k2 p1 p2 k3"
            ),
        });
    }
    let distortion = Distortion::from_array([d[0], d[1], d[2], d[3], d.get(4).copied().unwrap_or(0.0)]);

    let rotation = if let Some((r, _)) = matrix("rotation_vectors", &[3])? {
        rotation_from_rodrigues(&Vector3::new(r[0], r[1], r[2])).to_rotation_matrix().into_inner()
    } else if let Some((r, _)) = matrix("rotation_matrix", &[9])? {
        Matrix3::from_row_slice(&r)
    } else {
        return Err(missing("rotation_vectors"));
    };
    let (t, _) = matrix("translation_vectors", &[3])?.ok_or_else(|| missing("translation_vectors"))?;
    let translation_m = Vector3::new(t[0], t[1], t[2]) * options.opencv_metres_per_unit;

    let dimension = |key: &str| -> Result<Option<u32>, CameraError> {
        let Some(entry) = find(key) else { return Ok(None) };
        let text = match &entry.node {
            Node::Scalar(text) => text.clone(),
            _ => "(not a number)".to_string(),
        };
        match text.parse::<u32>() {
            Ok(v) if v > 0 => Ok(Some(v)),
            _ => Err(CameraError::InvalidValue {
                at: Box::new(entry_at(entry)),
                field: key.into(),
                value: text,
                reason: "image size must be a positive whole number of pixels".into(),
            }),
        }
    };
    let default = options.image_size.unwrap_or(DEFAULT_OPENCV_IMAGE_SIZE);
    let width_px = dimension("image_width")?.unwrap_or(default.width_px);
    let height_px = dimension("image_height")?.unwrap_or(default.height_px);

    let raw = RawCamera {
        name: name.to_string(),
        width_px,
        height_px,
        intrinsics,
        distortion,
        rotation,
        translation_m,
    };
    let names = if find("rotation_vectors").is_some() {
        NAMES
    } else {
        FieldNames { rotation: "rotation_matrix", ..NAMES }
    };
    build_camera(raw, &|_| at.clone(), &names)
}
