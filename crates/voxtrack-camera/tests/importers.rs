//! Importers on the real calibration files of `../shared/data/multiview`, and the YAML fixture
//! converted from one of them.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::{Matrix3, Point3};
use voxtrack_camera::calibration::{
    CalibrationFormat, ImportOptions, UpAxis, camera_from_opencv_str, decompose_projection_matrix,
    detect_format, pose2sim_toml_string, projection_matrix_from_str, read_pose2sim_toml, read_qca,
    rig_from_pose2sim_str, write_pose2sim_toml,
};
use voxtrack_camera::{Camera, CameraRig, convert_world_up, load_any, load_many, read_rig, write_rig};

/// Relative recomposition error demanded of the projection-matrix decomposition.
const RECOMPOSITION_TOLERANCE: f64 = 1e-9;
/// Round trips through our own writers must agree to this.
const ROUND_TRIP_TOLERANCE: f64 = 1e-12;

/// A number as the file writes it, parsed exactly as the importer does.
fn text_f64(text: &str) -> f64 {
    text.parse().unwrap()
}

fn rotation(c: &Camera) -> Matrix3<f64> {
    c.camera_from_world.rotation.to_rotation_matrix().into_inner()
}

/// Max difference between two rigs' parameters (K, distortion, R entries, t).
fn max_difference(a: &CameraRig, b: &CameraRig) -> f64 {
    assert_eq!(a.len(), b.len());
    let mut worst = 0.0_f64;
    for (x, y) in a.cameras.iter().zip(&b.cameras) {
        assert_eq!(x.name, y.name);
        assert_eq!((x.width, x.height), (y.width, y.height));
        let (kx, ky) = (&x.intrinsics, &y.intrinsics);
        for (u, v) in [
            (kx.fx_px, ky.fx_px),
            (kx.fy_px, ky.fy_px),
            (kx.cx_px, ky.cx_px),
            (kx.cy_px, ky.cy_px),
            (kx.skew_px, ky.skew_px),
        ] {
            worst = worst.max((u - v).abs() / u.abs().max(1.0));
        }
        for (u, v) in x.distortion.as_array().iter().zip(y.distortion.as_array()) {
            worst = worst.max((u - v).abs());
        }
        worst = worst.max((rotation(x) - rotation(y)).abs().max());
        worst = worst.max(
            (x.camera_from_world.translation.vector - y.camera_from_world.translation.vector).abs().max(),
        );
    }
    worst
}

fn utrecht_paths(data: &Path) -> Vec<std::path::PathBuf> {
    (1..=4).map(|i| data.join(format!("multiview/utrecht-4cam/cam{i}/config.xml"))).collect()
}

#[test]
fn utrecht_opencv_xml() {
    let Some(data) = common::shared_data() else { return };
    let paths = utrecht_paths(&data);
    for path in &paths {
        let text = std::fs::read_to_string(path).unwrap();
        assert_eq!(detect_format(&text, "x").unwrap(), CalibrationFormat::OpenCvXml);
    }
    let rig = load_many(&paths, &ImportOptions::default()).unwrap();
    let names: Vec<&str> = rig.cameras.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, ["cam1", "cam2", "cam3", "cam4"]);
    let cam1 = &rig.cameras[0];
    assert_eq!((cam1.width, cam1.height), (644, 486), "documented default size");
    assert_eq!(cam1.intrinsics.fx_px, text_f64("4.8652005176588602e+02"));
    assert_eq!(cam1.intrinsics.cy_px, text_f64("2.2866585280235259e+02"));
    assert_eq!(cam1.distortion.k1, -3.6491489942628114e-01);
    assert_eq!(cam1.distortion.k3, text_f64("-4.9336011871207668e-02"));
    // Millimetres → metres.
    let t = cam1.camera_from_world.translation.vector;
    assert!((t - nalgebra::Vector3::new(0.781845581, 0.754303650, 3.87587207)).norm() < 1e-9);
    // Rodrigues vector → rotation.
    let r = nalgebra::Vector3::new(-6.74880028e-01, 1.55415785e+00, 1.87197518e+00);
    assert!((cam1.camera_from_world.rotation.scaled_axis() - r).norm() < 1e-12);

    // The checkerboard world has z down: cameras are at negative z, 1.3–1.5 m "below" it.
    for c in &rig.cameras {
        let pixel = c.project(&Point3::origin()).unwrap();
        assert!(c.contains(&pixel), "{}: board origin at {pixel}", c.name);
        assert!(c.centre().z < -1.0, "{}: {}", c.name, c.centre());
    }
    let z_up = convert_world_up(&rig, UpAxis::NegZ);
    for (old, new) in rig.cameras.iter().zip(&z_up.cameras) {
        assert!((1.0..2.0).contains(&new.centre().z), "{}: {}", new.name, new.centre());
        assert!((new.centre().z + old.centre().z).abs() < 1e-12);
        // Same images: a point and its converted self project to the same pixel.
        let p_old = Point3::new(0.3, 0.2, -1.0);
        let p_new = Point3::new(p_old.x, -p_old.y, -p_old.z);
        assert!((old.project(&p_old).unwrap() - new.project(&p_new).unwrap()).norm() < 1e-9);
        println!("{}: centre in the z-up world {:.3}", new.name, new.centre());
    }
}

/// Hand-written converter from OpenCV FileStorage XML to the YAML OpenCV writes for the same
/// nodes: the fixture generator (numbers copied as text, so nothing is rounded).
fn yaml_from_opencv_xml(xml: &str, image_width: u32, image_height: u32) -> String {
    let doc = roxmltree::Document::parse(xml).unwrap();
    let mut out = String::from("%YAML:1.0\n---\n");
    for node in doc.root_element().children().filter(roxmltree::Node::is_element) {
        let child = |tag: &str| node.children().find(|n| n.has_tag_name(tag)).unwrap().text().unwrap().trim();
        let values: Vec<&str> = child("data").split_whitespace().collect();
        let _ = writeln!(out, "{}: !!opencv-matrix", node.tag_name().name());
        let _ =
            writeln!(out, "   rows: {}\n   cols: {}\n   dt: {}", child("rows"), child("cols"), child("dt"));
        let lines: Vec<String> = values.chunks(4).map(|c| c.join(", ")).collect();
        let _ = writeln!(out, "   data: [ {} ]", lines.join(",\n       "));
    }
    let _ = writeln!(out, "image_width: {image_width}\nimage_height: {image_height}");
    out
}

#[test]
fn utrecht_opencv_yaml_fixture() {
    let fixture = common::fixture("utrecht_cam1.yml");
    if let Some(data) = common::shared_data() {
        let xml = std::fs::read_to_string(&utrecht_paths(&data)[0]).unwrap();
        let yaml = yaml_from_opencv_xml(&xml, 644, 486);
        if std::env::var_os("REGENERATE").is_some() {
            std::fs::write(&fixture, &yaml).unwrap();
        }
        assert_eq!(
            std::fs::read_to_string(&fixture).unwrap(),
            yaml,
            "stale fixture: rerun with REGENERATE=1"
        );
        let from_xml = camera_from_opencv_str(&xml, "xml", "cam1", &ImportOptions::default()).unwrap();
        let from_yaml = camera_from_opencv_str(&yaml, "yaml", "cam1", &ImportOptions::default()).unwrap();
        assert_eq!(from_xml, from_yaml);
    }
    // The fixture stands on its own (no shared data needed).
    let text = std::fs::read_to_string(&fixture).unwrap();
    assert_eq!(detect_format(&text, "x").unwrap(), CalibrationFormat::OpenCvYaml);
    let rig = load_any(&fixture).unwrap();
    let c = &rig.cameras[0];
    assert_eq!(c.name, "utrecht_cam1");
    assert_eq!((c.width, c.height), (644, 486));
    assert_eq!(c.intrinsics.fx_px, text_f64("4.8652005176588602e+02"));
    assert_eq!(c.distortion.k3, text_f64("-4.9336011871207668e-02"));
    assert!((c.camera_from_world.translation.vector.z - 3.87587207).abs() < 1e-9);
}

#[test]
fn dancer_projection_matrices() {
    let Some(data) = common::shared_data() else { return };
    let dir = data.join("multiview/dancer-8view/calibration");
    let mut worst_decomposition = 0.0_f64;
    let mut worst_camera = 0.0_f64;
    let mut centres = Vec::new();
    for i in 0..8 {
        let path = dir.join(format!("cam{i:02}.xml"));
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(detect_format(&text, "x").unwrap(), CalibrationFormat::ProjectionMatrix);
        let p = projection_matrix_from_str(&text, "x").unwrap();
        let d = decompose_projection_matrix(&p).unwrap();
        let k = &d.intrinsics;
        assert!(k.fx_px > 0.0 && k.fy_px > 0.0, "K diagonal positive");
        let r = d.rotation.matrix();
        assert!((r.transpose() * r - Matrix3::identity()).abs().max() < 1e-12);
        assert!((r.determinant() - 1.0).abs() < 1e-12);
        worst_decomposition = worst_decomposition.max(d.relative_error(&p));

        // The same through the Camera (rotation stored as a quaternion).
        let rig = load_any(&path).unwrap();
        let camera = &rig.cameras[0];
        assert_eq!(camera.name, format!("cam{i:02}"));
        assert_eq!((camera.width, camera.height), (780, 582));
        let recomposed = camera.projection_matrix() * d.scale;
        worst_camera = worst_camera.max((recomposed - p).norm() / p.norm());
        let origin = camera.project(&Point3::origin()).unwrap();
        assert!(camera.contains(&origin), "{}: origin at {origin}", camera.name);
        centres.push(camera.centre());
    }
    println!(
        "dancer-8view: max relative recomposition error {worst_decomposition:.2e} (decomposition), \
         {worst_camera:.2e} (through Camera)"
    );
    assert!(worst_decomposition < RECOMPOSITION_TOLERANCE);
    assert!(worst_camera < RECOMPOSITION_TOLERANCE);

    // A plausible ring: one camera overhead, seven around at 2.5–5.5 m, 1–4 m high, with no
    // azimuth gap over 120°.
    let mut azimuths = Vec::new();
    for (i, c) in centres.iter().enumerate() {
        let radius = c.x.hypot(c.y);
        println!("cam{i:02}: centre {c:.3}, horizontal radius {radius:.2} m");
        assert!((1.0..4.0).contains(&c.z), "cam{i:02} height {}", c.z);
        if radius > 2.5 {
            assert!(radius < 5.5);
            azimuths.push(c.y.atan2(c.x).to_degrees());
        }
    }
    assert_eq!(azimuths.len(), 7);
    azimuths.sort_by(f64::total_cmp);
    let mut gaps: Vec<f64> = azimuths.windows(2).map(|w| w[1] - w[0]).collect();
    gaps.push(360.0 + azimuths[0] - azimuths[azimuths.len() - 1]);
    let widest = gaps.iter().copied().fold(0.0, f64::max);
    assert!(widest < 120.0, "azimuth gap {widest}°");
}

#[test]
fn pose2sim_qualisys_qca() {
    let Some(data) = common::shared_data() else { return };
    let path = data.join("multiview/pose2sim-demo/calibration/Calib.qca.txt");
    let text = std::fs::read_to_string(&path).unwrap();
    assert_eq!(detect_format(&text, "x").unwrap(), CalibrationFormat::Qualisys);
    let rig = read_qca(&path).unwrap();
    assert_eq!(rig, load_any(&path).unwrap());
    assert_eq!(rig.len(), 4);
    let mut distances = Vec::new();
    for c in &rig.cameras {
        assert_eq!((c.width, c.height), (1088, 1920));
        // 107599.671875 / 64
        assert!((1600.0..1750.0).contains(&c.intrinsics.fx_px));
        let origin = c.project(&Point3::origin()).unwrap();
        assert!(c.contains(&origin), "{}: world origin projects to {origin}", c.name);
        let distance = c.centre().coords.norm();
        assert!((2.0..5.0).contains(&distance), "{}: {distance} m", c.name);
        assert!(c.centre().z > 1.0, "{}: cameras stand above the floor", c.name);
        distances.push(distance);
        println!(
            "{}: centre {:.3}, {distance:.3} m from the origin, origin at pixel {origin:.1}",
            c.name,
            c.centre()
        );
    }
    let cam01 = &rig.cameras[0];
    assert_eq!(cam01.name, "cam01");
    assert_eq!(cam01.intrinsics.fx_px, 107599.671875 / 64.0);
    assert_eq!(cam01.intrinsics.cx_px, 34110.316406 / 64.0);
    assert_eq!(cam01.distortion.k1, -0.046183);
    assert_eq!(cam01.distortion.p2, 0.00069);
    assert!(
        (cam01.centre() - Point3::new(1.4602323709212087, -1.9091590482454608, 1.8965058524092062)).norm()
            < 1e-12
    );
}

#[test]
fn pose2sim_toml_round_trip_of_the_qca_rig() {
    let Some(data) = common::shared_data() else { return };
    let rig = read_qca(data.join("multiview/pose2sim-demo/calibration/Calib.qca.txt")).unwrap();
    let text = pose2sim_toml_string(&rig);
    assert_eq!(detect_format(&text, "x").unwrap(), CalibrationFormat::Pose2Sim);
    let back = rig_from_pose2sim_str(&text, "Calib.toml").unwrap();
    let difference = max_difference(&rig, &back);
    println!("QCA → Calib.toml → rig: max difference {difference:.2e}");
    assert!(difference < ROUND_TRIP_TOLERANCE);

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("Calib.toml");
    write_pose2sim_toml(&path, &rig).unwrap();
    assert!(max_difference(&rig, &read_pose2sim_toml(&path).unwrap()) < ROUND_TRIP_TOLERANCE);
    assert!(max_difference(&rig, &load_any(&path).unwrap()) < ROUND_TRIP_TOLERANCE);
}

#[test]
fn native_round_trip_of_every_real_rig() {
    let Some(data) = common::shared_data() else { return };
    let mut rigs = vec![
        read_qca(data.join("multiview/pose2sim-demo/calibration/Calib.qca.txt")).unwrap(),
        load_many(&utrecht_paths(&data), &ImportOptions::default()).unwrap(),
    ];
    let dancer: Vec<_> =
        (0..8).map(|i| data.join(format!("multiview/dancer-8view/calibration/cam{i:02}.xml"))).collect();
    rigs.push(load_many(&dancer, &ImportOptions::default()).unwrap());
    let dir = tempfile::tempdir().unwrap();
    for (i, rig) in rigs.iter().enumerate() {
        let path = dir.path().join(format!("calibration{i}.toml"));
        write_rig(&path, rig).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(detect_format(&text, "x").unwrap(), CalibrationFormat::Native);
        let back = read_rig(&path).unwrap();
        assert!(max_difference(rig, &back) < ROUND_TRIP_TOLERANCE);
        assert!(max_difference(rig, &load_any(&path).unwrap()) < ROUND_TRIP_TOLERANCE);
    }
}

/// An Anipose-style file: `[cam_0]` keys, five distortion coefficients, integer sizes.
#[test]
fn anipose_style_calib_toml() {
    let text = r#"
[cam_0]
name = "A"
size = [ 640, 480,]
matrix = [ [ 500.0, 0.0, 320.0,], [ 0.0, 505.0, 240.0,], [ 0.0, 0.0, 1.0,],]
distortions = [ -0.1, 0.01, 0.001, -0.002, 0.003,]
rotation = [ 0.1, -0.2, 0.3,]
translation = [ 0.5, -0.25, 3.0,]

[cam_1]
name = "B"
size = [ 640, 480,]
matrix = [ [ 510.0, 0.0, 321.0,], [ 0.0, 511.0, 239.0,], [ 0.0, 0.0, 1.0,],]
distortions = [ 0.0, 0.0, 0.0, 0.0, 0.0,]
rotation = [ 0.0, 1.5, 0.0,]
translation = [ 0.0, 0.0, 3.0,]

[metadata]
adjusted = true
error = 0.42
"#;
    let rig = rig_from_pose2sim_str(text, "calibration.toml").unwrap();
    assert_eq!(rig.len(), 2);
    assert_eq!(rig.cameras[0].name, "A");
    assert_eq!(rig.cameras[0].distortion.k3, 0.003);
    assert_eq!(rig.cameras[1].intrinsics.fy_px, 511.0);
    assert!(
        (rig.cameras[0].camera_from_world.rotation.scaled_axis() - nalgebra::Vector3::new(0.1, -0.2, 0.3))
            .norm()
            < 1e-15
    );
    let back = rig_from_pose2sim_str(&pose2sim_toml_string(&rig), "x").unwrap();
    assert!(max_difference(&rig, &back) < ROUND_TRIP_TOLERANCE);
}
