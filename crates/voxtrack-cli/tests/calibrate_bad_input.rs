//! Bad input to `voxtrack calibrate` through the binary (issue #10): images without a board,
//! a wrong board size, a single view and malformed arguments each exit non-zero with a clear
//! message, and nothing panics.
//!
//! The boards are drawn here (a 9×7-square board, 8×6 inner corners, seen through a mild
//! homography) into small PNGs, so the test needs no data and stays fast.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const WIDTH_PX: u32 = 320;
const HEIGHT_PX: u32 = 240;
/// Square side in the drawing, pixels (before the homography).
const SQUARE_PX: f64 = 20.0;

fn voxtrack(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_voxtrack")).args(args).output().unwrap()
}

fn path_str(path: &Path) -> &str {
    path.to_str().unwrap()
}

fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

/// Asserts a clean failure: non-zero exit, no panic, and every `needle` in stderr.
fn assert_fails_with(output: &Output, needles: &[&str]) {
    let err = stderr(output);
    assert!(!output.status.success(), "expected failure, got success; stderr: {err}");
    assert!(!err.contains("panicked"), "panicked: {err}");
    for n in needles {
        assert!(err.contains(n), "stderr lacks {n:?}: {err}");
    }
}

/// Draws the board (white margin of one square, grey background) through the homography
/// `h` that maps board pixels (origin at the board's outer top-left) to image pixels.
fn board_image(h: [[f64; 3]; 3]) -> image::GrayImage {
    // Image pixel → board pixel (h is well conditioned here).
    let m = nalgebra::Matrix3::from_fn(|r, c| h[r][c]);
    let inv = m.try_inverse().unwrap();
    image::GrayImage::from_fn(WIDTH_PX, HEIGHT_PX, |x, y| {
        let mut acc = 0.0;
        for (sx, sy) in [(0.25, 0.25), (0.75, 0.25), (0.25, 0.75), (0.75, 0.75)] {
            let p = inv * nalgebra::Vector3::new(f64::from(x) + sx - 0.5, f64::from(y) + sy - 0.5, 1.0);
            let (u, v) = (p.x / p.z / SQUARE_PX, p.y / p.z / SQUARE_PX);
            // 9×7 squares from (1, 1) to (10, 8); margin of one square around them.
            acc += if !(0.0..11.0).contains(&u) || !(0.0..9.0).contains(&v) {
                100.0
            } else if !(1.0..10.0).contains(&u) || !(1.0..8.0).contains(&v) {
                230.0
            } else if (u.floor() as i64 + v.floor() as i64) % 2 == 0 {
                25.0
            } else {
                230.0
            };
        }
        image::Luma([(acc / 4.0) as u8])
    })
}

/// A few views of the board, each through a different homography.
fn board_views(dir: &Path, count: usize) -> PathBuf {
    let out = dir.join("boards");
    std::fs::create_dir_all(&out).unwrap();
    let views = [
        [[1.0, 0.05, 40.0], [0.02, 1.0, 30.0], [0.0002, 0.0001, 1.0]],
        [[0.9, -0.1, 70.0], [0.1, 0.95, 40.0], [-0.0004, 0.0003, 1.0]],
        [[1.1, 0.0, 30.0], [0.0, 1.0, 35.0], [0.0008, -0.0002, 1.0]],
        [[0.95, 0.15, 50.0], [-0.1, 0.9, 50.0], [0.0, 0.0007, 1.0]],
    ];
    for (i, h) in views.iter().take(count).enumerate() {
        board_image(*h).save(out.join(format!("view_{i}.png"))).unwrap();
    }
    out
}

#[test]
fn images_without_a_board_are_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let images = dir.path().join("empty");
    std::fs::create_dir_all(&images).unwrap();
    for i in 0..3u32 {
        image::GrayImage::from_fn(WIDTH_PX, HEIGHT_PX, |x, y| {
            image::Luma([((x * (7 + i) + y * 3) % 200) as u8])
        })
        .save(images.join(format!("noise_{i}.png")))
        .unwrap();
    }
    let out = dir.path().join("cam.toml");
    let output = voxtrack(&[
        "calibrate",
        "intrinsics",
        "--board",
        "8x6",
        "--square",
        "0.115",
        path_str(&images),
        "--out",
        path_str(&out),
    ]);
    assert_fails_with(&output, &["0 of 3", "8x6", "--board"]);
    assert!(!out.exists(), "no calibration is written");
}

#[test]
fn a_wrong_board_size_finds_no_board_and_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let boards = board_views(dir.path(), 3);
    let out = dir.path().join("cam.toml");
    let output = voxtrack(&[
        "calibrate",
        "intrinsics",
        "--board",
        "9x6",
        "--square",
        "0.115",
        path_str(&boards),
        "--out",
        path_str(&out),
    ]);
    // The hint explains that the count is of inner corners.
    assert_fails_with(&output, &["9x6", "inner corners", "0 of 3"]);
}

#[test]
fn a_single_view_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let boards = board_views(dir.path(), 1);
    let out = dir.path().join("cam.toml");
    let output = voxtrack(&[
        "calibrate",
        "intrinsics",
        "--board",
        "8x6",
        "--square",
        "0.115",
        path_str(&boards),
        "--out",
        path_str(&out),
    ]);
    // The board is found, but one view cannot give a focal length.
    assert!(stderr(&output).contains("found in 1 of 1"), "{}", stderr(&output));
    assert_fails_with(&output, &["one view"]);
}

#[test]
fn malformed_arguments_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cam.toml");
    let missing = dir.path().join("no_such_folder");
    let base = ["calibrate", "intrinsics", "--out", path_str(&out)];
    let run = |extra: &[&str]| {
        let mut args: Vec<&str> = base.to_vec();
        args.extend_from_slice(extra);
        voxtrack(&args)
    };
    assert_fails_with(&run(&["--board", "8", "--square", "0.1", path_str(&missing)]), &["COLSxROWS"]);
    assert_fails_with(&run(&["--board", "2x6", "--square", "0.1", path_str(&missing)]), &["at least 3"]);
    assert_fails_with(&run(&["--board", "8x6", "--square", "-0.1", path_str(&missing)]), &["square"]);
    assert_fails_with(&run(&["--board", "8x6", "--square", "0.1", path_str(&missing)]), &["no_such_folder"]);
    assert_fails_with(
        &run(&["--board", "8x6", "--square", "0.1", "--min-corners", "0", path_str(&missing)]),
        &["--min-corners"],
    );
    let output = voxtrack(&[
        "calibrate",
        "extrinsics",
        "--board",
        "8x6",
        "--square",
        "0.1",
        "--intrinsics",
        path_str(&out),
        "--view",
        "cam1",
        "--out",
        path_str(&dir.path().join("rig.toml")),
    ]);
    assert!(!output.status.success());
    assert!(!stderr(&output).contains("panicked"), "{}", stderr(&output));
}
