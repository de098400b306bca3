//! Bad input through the binary: every case exits non-zero with an error that names the file
//! (and the field, frame or value where there is one), and nothing panics.
//!
//! One small synthetic dataset (4 cameras, 64×48 px, 6 frames) is rendered once per test and
//! then broken in one way.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const WIDTH_PX: u32 = 64;
const HEIGHT_PX: u32 = 48;
const FRAMES: usize = 6;

fn voxtrack(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_voxtrack")).args(args).output().unwrap()
}

fn path_str(path: &Path) -> &str {
    path.to_str().unwrap()
}

/// Renders the small dataset into `dir/dataset` and returns its path.
fn dataset(dir: &Path) -> PathBuf {
    let out = dir.join("dataset");
    let output = voxtrack(&[
        "synth",
        "--motion",
        "demo",
        "--out",
        path_str(&out),
        "--width",
        &WIDTH_PX.to_string(),
        "--height",
        &HEIGHT_PX.to_string(),
        "--frames",
        &FRAMES.to_string(),
        "--capsules",
    ]);
    assert!(output.status.success(), "synth failed: {}", String::from_utf8_lossy(&output.stderr));
    out
}

/// Asserts a clean failure whose message contains every `needle`.
fn assert_fails_naming(output: &Output, needles: &[&str]) {
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success(), "expected failure, got success; stderr: {stderr}");
    assert_ne!(output.status.code(), Some(101), "exit code 101 is a panic: {stderr}");
    assert!(!stderr.contains("panicked"), "panicked: {stderr}");
    for needle in needles {
        assert!(stderr.contains(needle), "stderr does not name {needle:?}: {stderr}");
    }
}

fn track(dataset: &Path, out: &Path) -> Output {
    voxtrack(&["track", path_str(dataset), "--out", path_str(out), "--resolution", "32"])
}

fn first_frame(dataset: &Path, camera: &str) -> PathBuf {
    let mut frames: Vec<PathBuf> =
        std::fs::read_dir(dataset.join(camera)).unwrap().map(|e| e.unwrap().path()).collect();
    frames.sort();
    frames.remove(0)
}

#[test]
fn the_untouched_dataset_tracks() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset(dir.path());
    let output = track(&data, &dir.path().join("out"));
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
}

#[test]
fn truncated_calibration_names_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset(dir.path());
    let calibration = data.join("calibration.toml");
    let text = std::fs::read_to_string(&calibration).unwrap();
    std::fs::write(&calibration, &text[..text.len() / 3]).unwrap();
    assert_fails_naming(&track(&data, &dir.path().join("out")), &["calibration.toml"]);
}

#[test]
fn nan_focal_length_names_file_field_and_value() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset(dir.path());
    let calibration = data.join("calibration.toml");
    let text = std::fs::read_to_string(&calibration).unwrap();
    let line = text.lines().find(|l| l.trim_start().starts_with("fx_px")).expect("an fx_px line").to_string();
    std::fs::write(&calibration, text.replacen(&line, "fx_px = nan", 1)).unwrap();
    assert_fails_naming(
        &track(&data, &dir.path().join("out")),
        &["calibration.toml", "fx_px", "nan", "finite"],
    );
}

#[test]
fn an_image_of_the_wrong_size_names_the_file_and_sizes() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset(dir.path());
    let frame = first_frame(&data, "cam01");
    image::RgbImage::new(WIDTH_PX / 2, HEIGHT_PX).save(&frame).unwrap();
    let name = frame.file_name().unwrap().to_str().unwrap().to_string();
    assert_fails_naming(
        &track(&data, &dir.path().join("out")),
        &[&name, &format!("{}x{HEIGHT_PX}", WIDTH_PX / 2)],
    );
}

#[test]
fn a_corrupt_image_names_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset(dir.path());
    let frame = first_frame(&data, "cam02");
    std::fs::write(&frame, b"\x89PNG\r\n\x1a\nthis is not a png").unwrap();
    let name = frame.file_name().unwrap().to_str().unwrap().to_string();
    assert_fails_naming(&track(&data, &dir.path().join("out")), &[&name]);
}

#[test]
fn a_missing_frame_names_the_camera_and_counts() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset(dir.path());
    std::fs::remove_file(first_frame(&data, "cam03")).unwrap();
    assert_fails_naming(
        &track(&data, &dir.path().join("out")),
        &["cam03", &(FRAMES - 1).to_string(), &FRAMES.to_string()],
    );
}

#[test]
fn a_missing_dataset_names_the_path() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("no-such-dataset");
    assert_fails_naming(&track(&missing, &dir.path().join("out")), &["no-such-dataset"]);
}

#[test]
fn malformed_bvh_names_the_file_and_line_number() {
    let dir = tempfile::tempdir().unwrap();
    let clip = dir.path().join("broken.bvh");
    std::fs::write(&clip, "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0\n").unwrap();
    let output =
        voxtrack(&["synth", "--motion", path_str(&clip), "--out", path_str(&dir.path().join("out"))]);
    assert_fails_naming(&output, &["broken.bvh:4"]);
}

#[test]
fn bvh_with_a_nan_channel_names_the_file_and_value() {
    let dir = tempfile::tempdir().unwrap();
    let clip = dir.path().join("nan.bvh");
    std::fs::write(
        &clip,
        "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n  End Site\n  {\n    OFFSET 0 10 0\n  }\n}\nMOTION\nFrames: 2\nFrame Time: 0.033333\n0 90 0 0 0 0\n0 NaN 0 0 0 0\n",
    )
    .unwrap();
    let output =
        voxtrack(&["synth", "--motion", path_str(&clip), "--out", path_str(&dir.path().join("out"))]);
    assert_fails_naming(&output, &["nan.bvh", "NaN"]);
}

#[test]
fn malformed_truth_names_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let truth = dir.path().join("truth");
    std::fs::create_dir_all(&truth).unwrap();
    std::fs::write(truth.join("truth.json"), "{\"fps\": 30, \"frames\": [").unwrap();
    let output = voxtrack(&["eval", "--truth", path_str(&truth), "--track", path_str(&truth)]);
    assert_fails_naming(&output, &["truth.json"]);
}

#[test]
fn a_resolution_out_of_range_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset(dir.path());
    let output = voxtrack(&[
        "track",
        path_str(&data),
        "--out",
        path_str(&dir.path().join("out")),
        "--resolution",
        "4",
    ]);
    assert_fails_naming(&output, &["--resolution", "4"]);
}
