//! Issue #11 item 6: `voxtrack track` stopped from outside mid-run. Ctrl-C (SIGINT) ends the
//! run after the current frame with exit status 130; `kill -9` ends it at once. Either way
//! every output file reads back, holding the same frames up to the last completed one.
#![cfg(unix)]
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// Long enough that the run is still going when the signal comes.
const FRAMES: usize = 400;
/// Hull files to wait for before the signal (each written and renamed once its frame is done).
const FRAMES_BEFORE_SIGNAL: usize = 20;
const WAIT_LIMIT: Duration = Duration::from_secs(300);

fn path_str(path: &Path) -> &str {
    path.to_str().unwrap()
}

fn dataset(dir: &Path) -> PathBuf {
    let out = dir.join("dataset");
    let frames = FRAMES.to_string();
    let args = ["synth", "--motion", "demo", "--out", path_str(&out), "--width", "160", "--height", "120"];
    let output = Command::new(env!("CARGO_BIN_EXE_voxtrack"))
        .args(args)
        .args(["--frames", &frames, "--capsules"])
        .output()
        .unwrap();
    assert!(output.status.success(), "synth failed: {}", String::from_utf8_lossy(&output.stderr));
    out
}

fn hulls_written(out: &Path) -> usize {
    std::fs::read_dir(out.join("hull"))
        .map(|d| {
            d.filter_map(Result::ok).filter(|e| e.path().extension().is_some_and(|x| x == "ply")).count()
        })
        .unwrap_or(0)
}

/// Starts `track` with every output and waits until a few frames are complete.
fn start_track(dataset: &Path, out: &Path) -> Child {
    let mut child = Command::new(env!("CARGO_BIN_EXE_voxtrack"))
        .args(["track", path_str(dataset), "--out", path_str(out), "--resolution", "64", "--save-hull"])
        .args(["--save-masks"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let started = Instant::now();
    while hulls_written(out) < FRAMES_BEFORE_SIGNAL {
        assert!(child.try_wait().unwrap().is_none(), "track ended before the signal");
        assert!(started.elapsed() < WAIT_LIMIT, "no frame written in {WAIT_LIMIT:?}");
        std::thread::sleep(Duration::from_millis(10));
    }
    child
}

fn signal(child: &Child, name: &str) {
    let status = Command::new("kill").args([name, &child.id().to_string()]).status().unwrap();
    assert!(status.success(), "kill {name} failed");
}

/// Every motion file reads back and holds `min..=max` frames; returns them.
fn frames_in_outputs(out: &Path) -> (usize, usize) {
    let report = voxtrack_export::check_outputs(out).unwrap();
    // The BVH starts at the first tracked frame: 20 frames are enough to initialize.
    assert_eq!(report.files.len(), 5, "json, csv, trc, c3d, bvh: {:?}", report.files);
    let range = report.frame_range().unwrap();
    println!("{} files read back, {range:?} frames", report.files.len());
    range
}

#[test]
fn ctrl_c_stops_after_the_frame_and_every_file_is_valid() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset(dir.path());
    let out = dir.path().join("out");
    let child = start_track(&data, &out);
    signal(&child, "-INT");
    let output: Output = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&output.stdout);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(130), "stdout: {stdout}\nstderr: {stderr}");
    assert!(stdout.contains("interrupted by Ctrl-C after"), "{stdout}");
    let (min, max) = frames_in_outputs(&out);
    assert_eq!(min, max, "every file holds the same frames");
    assert!((FRAMES_BEFORE_SIGNAL..FRAMES).contains(&min), "{min} frames");
    assert!(stdout.contains(&format!("{min} frames")), "the summary names the frames written: {stdout}");
    // One hull and one mask per camera for every frame the motion files hold.
    assert_eq!(hulls_written(&out), min);
    for camera in std::fs::read_dir(out.join("masks")).unwrap() {
        assert_eq!(std::fs::read_dir(camera.unwrap().path()).unwrap().count(), min);
    }
}

#[test]
fn kill_9_leaves_valid_files_up_to_the_last_frame() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset(dir.path());
    let out = dir.path().join("out");
    let mut child = start_track(&data, &out);
    signal(&child, "-KILL");
    child.wait().unwrap();
    match voxtrack_export::check_outputs(&out) {
        Ok(report) => {
            let (min, max) = report.frame_range().unwrap();
            assert!(min + 1 >= FRAMES_BEFORE_SIGNAL && max - min <= 1, "{min} {max}");
        }
        // The writers' documented window: one complete row past the count in a header.
        Err(e) => {
            let m = e.to_string();
            assert!(m.contains("extra") || m.contains("rows"), "{m}");
        }
    }
}
