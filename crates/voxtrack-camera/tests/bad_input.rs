//! Bad calibration input: every refusal names the file, the camera, the field and the value,
//! and nothing panics.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use voxtrack_camera::calibration::{
    ImportOptions, camera_from_opencv_str, rig_from_any_str, rig_from_pose2sim_str, rig_from_qca_str,
};
use voxtrack_camera::{CameraError, CameraRig, load_any};

const NATIVE: &str = r#"
version = 1

[[cameras]]
name = "cam00"
width_px = 640
height_px = 480
fx_px = 500.0
fy_px = 500.0
cx_px = 319.5
cy_px = 239.5
skew_px = 0.0
distortion = [-0.1, 0.01, 0.0, 0.0, 0.0]
rotation = [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]
translation_m = [0.0, 1.0, 3.0]
"#;

/// The native example with one line replaced (`key = ...` → `replacement`, or removed).
fn native_with(key: &str, replacement: &str) -> String {
    let mut found = false;
    let lines: Vec<String> = NATIVE
        .lines()
        .map(|l| {
            if l.starts_with(&format!("{key} =")) {
                found = true;
                replacement.to_string()
            } else {
                l.to_string()
            }
        })
        .collect();
    assert!(found, "no line {key}");
    lines.join("\n")
}

fn native(text: &str) -> Result<CameraRig, CameraError> {
    rig_from_any_str(text, "calibration.toml", &ImportOptions::default())
}

/// The error, after checking that its message names every `needle`.
fn refused(result: Result<CameraRig, CameraError>, needles: &[&str]) -> CameraError {
    let error = result.expect_err("must be refused");
    let message = error.to_string();
    println!("{message}");
    for needle in needles {
        assert!(message.contains(needle), "`{message}` does not name `{needle}`");
    }
    error
}

#[test]
fn the_native_example_itself_is_fine() {
    assert_eq!(native(NATIVE).unwrap().len(), 1);
}

#[test]
fn native_missing_field() {
    let e = refused(native(&native_with("fx_px", "")), &["calibration.toml", "cam00", "fx_px"]);
    assert!(matches!(e, CameraError::MissingField { ref field, .. } if field == "fx_px"));
    let e = refused(native(&native_with("rotation", "")), &["calibration.toml:4", "cam00", "rotation"]);
    assert!(matches!(e, CameraError::MissingField { .. }));
    let e = refused(native(&native_with("name", "")), &["calibration.toml", "#0", "name"]);
    assert!(matches!(e, CameraError::MissingField { .. }));
    let e = refused(native("version = 1\n"), &["calibration.toml", "cameras"]);
    assert!(matches!(e, CameraError::UnknownFormat { .. } | CameraError::MissingField { .. }));
    let e = refused(voxtrack_camera::rig_from_toml_str("version = 1\n"), &["<string>", "cameras"]);
    assert!(matches!(e, CameraError::MissingField { .. }));
}

#[test]
fn native_non_positive_focal_length() {
    let e = refused(
        native(&native_with("fx_px", "fx_px = -500.0")),
        &["calibration.toml:8", "cam00", "fx_px", "-500"],
    );
    assert!(matches!(e, CameraError::InvalidValue { .. }));
    let e = refused(native(&native_with("fy_px", "fy_px = 0")), &["cam00", "fy_px", "0"]);
    assert!(matches!(e, CameraError::InvalidValue { .. }));
}

#[test]
fn native_nan_and_infinity() {
    let e = refused(native(&native_with("cx_px", "cx_px = nan")), &["cam00", "cx_px", "nan", "finite"]);
    assert!(matches!(e, CameraError::InvalidValue { .. }));
    refused(native(&native_with("fy_px", "fy_px = inf")), &["fy_px", "inf"]);
    refused(
        native(&native_with("translation_m", "translation_m = [0.0, -inf, 3.0]")),
        &["translation_m", "-inf"],
    );
    refused(
        native(&native_with("distortion", "distortion = [nan, 0.0, 0.0, 0.0, 0.0]")),
        &["distortion", "nan"],
    );
}

#[test]
fn native_not_a_rotation() {
    // Scaled: not orthonormal.
    let scaled = "rotation = [[1.1, 0.0, 0.0], [0.0, 0.0, -1.1], [0.0, 1.1, 0.0]]";
    let e = refused(native(&native_with("rotation", scaled)), &["cam00", "rotation", "not a rotation"]);
    assert!(matches!(e, CameraError::NotRotation { orthogonality_error, .. } if orthogonality_error > 0.2));
    // A reflection: orthonormal, det −1.
    let reflected = "rotation = [[-1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]";
    let e = refused(native(&native_with("rotation", reflected)), &["det R = -1"]);
    assert!(matches!(e, CameraError::NotRotation { determinant, .. } if determinant < -0.99));
    // Within tolerance (6 printed digits) is accepted and snapped.
    let rounded = "rotation = [[0.707107, -0.707107, 0.0], [0.0, 0.0, -1.0], [0.707107, 0.707107, 0.0]]";
    let rig = native(&native_with("rotation", rounded)).unwrap();
    let r = rig.cameras[0].camera_from_world.rotation.to_rotation_matrix();
    assert!((r.matrix().transpose() * r.matrix() - nalgebra::Matrix3::identity()).abs().max() < 1e-12);
}

#[test]
fn native_wrong_sizes_and_types() {
    let e = refused(
        native(&native_with("rotation", "rotation = [[1.0, 0.0], [0.0, 1.0]]")),
        &["cam00", "rotation", "expected 3x3"],
    );
    assert!(matches!(e, CameraError::WrongSize { actual: 2, .. }));
    let e = refused(
        native(&native_with("distortion", "distortion = [0.1, 0.0, 0.0, 0.0]")),
        &["distortion", "4 values", "expected 5"],
    );
    assert!(matches!(e, CameraError::WrongSize { actual: 4, .. }));
    refused(
        native(&native_with("translation_m", "translation_m = [0.0, 1.0]")),
        &["translation_m", "expected 3"],
    );
    refused(native(&native_with("fx_px", "fx_px = \"500\"")), &["fx_px", "\"500\"", "expected a number"]);
    refused(native(&native_with("width_px", "width_px = 0")), &["width_px", "0"]);
    refused(native(&native_with("height_px", "height_px = 480.5")), &["height_px", "480.5"]);
    refused(native(&native_with("skew_px", "skew = 0.0")), &["skew", "unknown field"]);
}

#[test]
fn native_duplicate_names_and_truncation() {
    let twice = format!("{NATIVE}\n{}", &NATIVE[NATIVE.find("[[cameras]]").unwrap()..]);
    refused(native(&twice), &["cam00", "unique"]);
    // Cut in the middle of the rotation array: a syntax error with its line.
    let cut = &NATIVE[..NATIVE.find("[0.0, 1.0, 0.0]").unwrap()];
    let e = refused(native(cut), &["calibration.toml:14", "syntax error"]);
    assert!(matches!(e, CameraError::Syntax { .. }), "{e}");
    let e = refused(voxtrack_camera::rig_from_toml_str(cut), &["<string>:14", "syntax error"]);
    assert!(matches!(e, CameraError::Syntax { .. }));
}

const OPENCV_XML: &str = r#"<?xml version="1.0"?>
<opencv_storage>
<camera_matrix type_id="opencv-matrix">
  <rows>3</rows>
  <cols>3</cols>
  <dt>d</dt>
  <data>
    486.5 0. 335.9 0. 487.7 228.6 0. 0. 1.</data></camera_matrix>
<distortion_coefficients type_id="opencv-matrix">
  <rows>1</rows>
  <cols>5</cols>
  <dt>d</dt>
  <data>-0.36 0.18 0.0 0.0 -0.05</data></distortion_coefficients>
<rotation_vectors type_id="opencv-matrix">
  <rows>3</rows>
  <cols>1</cols>
  <dt>f</dt>
  <data>-0.67 1.55 1.87</data></rotation_vectors>
<translation_vectors type_id="opencv-matrix">
  <rows>3</rows>
  <cols>1</cols>
  <dt>f</dt>
  <data>781.8 754.3 3875.9</data></translation_vectors>
</opencv_storage>
"#;

fn opencv(text: &str) -> Result<CameraRig, CameraError> {
    camera_from_opencv_str(text, "config.xml", "cam1", &ImportOptions::default())
        .map(|c| CameraRig::new(vec![c]))
}

#[test]
fn opencv_xml_refusals() {
    assert!(opencv(OPENCV_XML).is_ok());
    let without_k = OPENCV_XML.replace("camera_matrix", "camera_matrox");
    let e = refused(opencv(&without_k), &["config.xml", "cam1", "camera_matrix"]);
    assert!(matches!(e, CameraError::MissingField { .. }));
    let negative = OPENCV_XML.replace("486.5 0.", "-486.5 0.");
    refused(opencv(&negative), &["config.xml:3", "cam1", "camera_matrix", "-486.5", "> 0"]);
    let nan = OPENCV_XML.replace("0.18", "nan");
    let e = refused(opencv(&nan), &["config.xml", "distortion_coefficients", "nan", "finite"]);
    assert!(matches!(e, CameraError::InvalidValue { .. }));
    let short = OPENCV_XML.replace("486.5 0. 335.9", "486.5 335.9");
    let e = refused(opencv(&short), &["camera_matrix/data", "8 values", "3x3 = 9"]);
    assert!(matches!(e, CameraError::WrongSize { actual: 8, .. }));
    let wrong_shape = OPENCV_XML
        .replace("<rows>3</rows>\n  <cols>3</cols>", "<rows>2</rows>\n  <cols>3</cols>")
        .replace(" 0. 0. 1.</data>", "</data>");
    let e = refused(opencv(&wrong_shape), &["camera_matrix", "6 values", "found 2x3"]);
    assert!(matches!(e, CameraError::WrongSize { actual: 6, .. }));
    let not_k = OPENCV_XML.replace("0. 0. 1.</data>", "0. 0. 2.</data>");
    refused(opencv(&not_k), &["camera_matrix", "[2][2] = 2"]);
    let rational = OPENCV_XML
        .replace("<cols>5</cols>", "<cols>8</cols>")
        .replace("-0.05</data>", "-0.05 0.1 0.0 0.0</data>");
    let e = refused(opencv(&rational), &["distortion_coefficients", "unsupported"]);
    assert!(matches!(e, CameraError::Unsupported { .. }));
    let per_view = OPENCV_XML.replace(
        "<rows>3</rows>\n  <cols>1</cols>\n  <dt>f</dt>\n  <data>-0.67 1.55 1.87</data>",
        "<rows>2</rows>\n  <cols>3</cols>\n  <dt>f</dt>\n  <data>-0.67 1.55 1.87 0.1 0.2 0.3</data>",
    );
    refused(opencv(&per_view), &["rotation_vectors", "6 values"]);
    let truncated = &OPENCV_XML[..OPENCV_XML.find("<rotation_vectors").unwrap() + 30];
    let e = refused(opencv(truncated), &["config.xml:", "syntax error"]);
    assert!(matches!(e, CameraError::Syntax { ref at, .. } if at.line.is_some()));
}

const OPENCV_YAML: &str = "%YAML:1.0
---
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 486.5, 0., 335.9, 0.,
       487.7, 228.6, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -0.36, 0.18, 0., 0., -0.05 ]
rotation_vectors: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ -0.67, 1.55, 1.87 ]
translation_vectors: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ 781.8, 754.3, 3875.9 ]
image_width: 644
image_height: 486
";

#[test]
fn opencv_yaml_refusals() {
    assert!(opencv(OPENCV_YAML).is_ok());
    let truncated = &OPENCV_YAML[..OPENCV_YAML.find("228.6").unwrap()];
    let e = refused(opencv(truncated), &["config.xml:7", "camera_matrix", "truncated"]);
    assert!(matches!(e, CameraError::Syntax { .. }));
    let no_data = OPENCV_YAML.replace("   data: [ -0.67, 1.55, 1.87 ]\n", "");
    let e = refused(opencv(&no_data), &["config.xml:14", "rotation_vectors/data"]);
    assert!(matches!(e, CameraError::MissingField { .. }));
    let bad_width = OPENCV_YAML.replace("image_width: 644", "image_width: -644");
    refused(opencv(&bad_width), &["config.xml:24", "image_width", "-644"]);
    let inf = OPENCV_YAML.replace("781.8", "inf");
    refused(opencv(&inf), &["translation_vectors", "inf", "finite"]);
}

#[test]
fn projection_matrix_refusals() {
    let p = |text: &str| rig_from_any_str(text, "cam00.xml", &ImportOptions::default());
    let good = "<camera>776.6 -298.4 -32.0 993.1 132.8 120.8 -759.2 1982.1 0.74 0.66 -0.078 4.62</camera>";
    assert!(p(good).is_ok());
    let e = refused(
        p("<camera>776.6 -298.4 -32.0 993.1 132.8 120.8 -759.2 1982.1 0.74 0.66 -0.078</camera>"),
        &["cam00.xml", "11 values", "expected 12"],
    );
    assert!(matches!(e, CameraError::WrongSize { actual: 11, .. }));
    refused(p("<camera>0 0 0 1 0 0 0 1 0 0 0 1</camera>"), &["cam00.xml", "invertible"]);
    refused(
        p("<camera>776.6 -298.4 NaN 993.1 132.8 120.8 -759.2 1982.1 0.74 0.66 -0.078 4.62</camera>"),
        &["cam00.xml", "NaN"],
    );
    refused(p("<camera>776.6 -298.4"), &["cam00.xml:", "syntax error"]);
}

const QCA: &str = r#"<?xml version='1.0' encoding='ASCII'?>
<calibration type="regular">
  <cameras>
    <camera active="1" serial="cam01" viewrotation="0">
      <fov_video bottom="1919" left="0" right="1087" top="0"/>
      <transform r11="0.5536380477336265" r12="0.8046719867383512" r13="0.2144479094331626" r21="-0.4345300743838753" r22="0.05946489349975602" r23="0.8986921279821063" r31="0.7104002579937896" r32="-0.5907342212870501" r33="0.3825762057979294" x="1460.2323709212087" y="-1909.1590482454608" z="1896.5058524092062"/>
      <intrinsic centerPointU="34110.316406" centerPointV="60680.792969" focalLengthU="107599.671875" focalLengthV="107588.828125" radialDistortion1="-0.046183" radialDistortion2="0.139983" radialDistortion3="0.000000" skew="0.000000" tangentalDistortion1="0.000608" tangentalDistortion2="0.00069"/>
    </camera>
  </cameras>
</calibration>
"#;

#[test]
fn qualisys_refusals() {
    let q = |text: &str| rig_from_qca_str(text, "Calib.qca.txt");
    assert!(q(QCA).is_ok());
    let e = refused(
        q(&QCA.replace("focalLengthU=", "focalLengthX=")),
        &["Calib.qca.txt:7", "cam01", "intrinsic/focalLengthU"],
    );
    assert!(matches!(e, CameraError::MissingField { .. }));
    refused(
        q(&QCA.replace("focalLengthV=\"107588.828125\"", "focalLengthV=\"-107588.828125\"")),
        &["cam01", "intrinsic/focalLengthV", "> 0"],
    );
    refused(
        q(&QCA.replace("radialDistortion2=\"0.139983\"", "radialDistortion2=\"NaN\"")),
        &["cam01", "intrinsic/radialDistortion2", "NaN"],
    );
    let e = refused(
        q(&QCA.replace("r11=\"0.5536380477336265\"", "r11=\"0.6536380477336265\"")),
        &["cam01", "transform", "not a rotation"],
    );
    assert!(matches!(e, CameraError::NotRotation { .. }));
    let e = refused(
        q(&QCA.replace("viewrotation=\"0\"", "viewrotation=\"90\"")),
        &["cam01", "viewrotation = 90"],
    );
    assert!(matches!(e, CameraError::Unsupported { .. }));
    refused(
        q(&QCA.replace("<fov_video bottom=\"1919\" left=\"0\" right=\"1087\" top=\"0\"/>", "")),
        &["cam01", "fov_video"],
    );
    refused(q(&QCA[..QCA.find("<intrinsic").unwrap()]), &["Calib.qca.txt:", "syntax error"]);
}

const POSE2SIM: &str = r#"
[cam_01]
name = "cam01"
size = [ 1088.0, 1920.0]
matrix = [ [ 1671.5, 0.0, 564.6], [ 0.0, 1671.4, 933.0], [ 0.0, 0.0, 1.0]]
distortions = [ -0.053, 0.151, -0.0001, 0.00065]
rotation = [ 1.678784562972848, 1.031972654261743, -0.3910235872501538]
translation = [ 0.26, 0.96, 2.93]
fisheye = false

[metadata]
adjusted = false
error = 0.0
"#;

#[test]
fn pose2sim_refusals() {
    let p = |text: &str| rig_from_pose2sim_str(text, "Calib.toml");
    assert!(p(POSE2SIM).is_ok());
    let e = refused(
        p(&POSE2SIM.replace("translation =", "translatoin =")),
        &["Calib.toml", "cam01", "translation"],
    );
    assert!(matches!(e, CameraError::MissingField { .. }));
    let e = refused(p(&POSE2SIM.replace("fisheye = false", "fisheye = true")), &["cam01", "fisheye"]);
    assert!(matches!(e, CameraError::Unsupported { .. }));
    refused(
        p(&POSE2SIM.replace("[ -0.053, 0.151, -0.0001, 0.00065]", "[ -0.053, 0.151, -0.0001]")),
        &["distortions", "3 values", "expected 4 or 5"],
    );
    refused(p(&POSE2SIM.replace("1671.5", "-1671.5")), &["Calib.toml:5", "cam01", "matrix", "-1671.5"]);
    refused(p(&POSE2SIM.replace("1088.0", "nan")), &["cam01", "size", "nan"]);
    refused(p(&POSE2SIM.replace("[ 0.0, 0.0, 1.0]]", "[ 0.0, 0.0, 1.0, 0.0]]")), &["matrix", "expected 3x3"]);
    refused(p(&POSE2SIM[..POSE2SIM.find("distortions").unwrap() + 20]), &["Calib.toml:", "syntax error"]);
}

#[test]
fn unknown_formats_and_missing_files() {
    let any = |text: &str| rig_from_any_str(text, "mystery.txt", &ImportOptions::default());
    let e = refused(any("just some words"), &["mystery.txt", "not a calibration format"]);
    assert!(matches!(e, CameraError::UnknownFormat { .. }));
    refused(any("<svg></svg>"), &["mystery.txt", "<svg>"]);
    refused(any("[section]\nkey = 1\n"), &["mystery.txt", "TOML"]);
    let e = refused(load_any("/nonexistent/calibration.toml"), &["/nonexistent/calibration.toml"]);
    assert!(matches!(e, CameraError::Io { .. }));
}

/// Every truncation and many single-byte corruptions of every example file are refused or
/// read, never a panic.
#[test]
fn truncated_and_corrupted_files_never_panic() {
    let yaml_fixture = std::fs::read_to_string(
        std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/utrecht_cam1.yml"),
    )
    .unwrap();
    let texts = [NATIVE, OPENCV_XML, OPENCV_YAML, QCA, POSE2SIM, yaml_fixture.as_str()];
    let mut refused_count = 0usize;
    for text in texts {
        for cut in (0..text.len()).filter(|i| text.is_char_boundary(*i)) {
            if rig_from_any_str(&text[..cut], "cut", &ImportOptions::default()).is_err() {
                refused_count += 1;
            }
        }
        for (i, c) in text.char_indices().step_by(3) {
            for replacement in ["", "x", "-", "]", "\n", "0", "e9999"] {
                let corrupted = format!("{}{replacement}{}", &text[..i], &text[i + c.len_utf8()..]);
                let _ = rig_from_any_str(&corrupted, "corrupted", &ImportOptions::default());
            }
        }
    }
    assert!(refused_count > 1000);
}

#[test]
fn up_axes_are_proper_rotations_taking_up_to_z() {
    use nalgebra::Vector3;
    use voxtrack_camera::UpAxis;
    use voxtrack_camera::calibration::world_new_from_world_old;
    for (name, up) in [
        ("x", Vector3::x()),
        ("-x", -Vector3::x()),
        ("+y", Vector3::y()),
        ("-y", -Vector3::y()),
        ("z", Vector3::z()),
        ("-Z", -Vector3::z()),
    ] {
        let axis: UpAxis = name.parse().unwrap();
        let m = world_new_from_world_old(axis).rotation.to_rotation_matrix();
        assert!((m.matrix().determinant() - 1.0).abs() < 1e-12);
        assert!((m * up - Vector3::z()).norm() < 1e-12, "{name}");
    }
    assert!("up".parse::<UpAxis>().is_err());
}
