//! Every format written frame by frame and read back, by an independent reader, after every
//! frame: our BVH reader (voxtrack-mocap) with its forward kinematics, the track reader of
//! `voxtrack eval`, CSV and TRC parsed as text, C3D by `read_c3d`.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use nalgebra::Point3;
use proptest::prelude::*;
use std::cell::RefCell;
use std::io::{Cursor, Seek, SeekFrom, Write};
use std::rc::Rc;
use voxtrack_body::{BodyDimensions, DofKind, Skeleton, human_skeleton, standing_pose};
use voxtrack_core::{CANONICAL_JOINT_COUNT, JointPositions};
use voxtrack_export::{
    BVH_CANONICAL_RULES, BvhWriter, C3dWriter, CsvWriter, ExportError, ExportFrame, MotionOutputs,
    OutputConfig, TrackJsonWriter, TrcWriter, read_c3d,
};
use voxtrack_mocap::{CanonicalMap, Motion, MotionOptions, Track};

/// An in-memory file that the test can read while a writer holds it.
#[derive(Clone, Default, Debug)]
struct Shared(Rc<RefCell<Cursor<Vec<u8>>>>);

impl Shared {
    fn bytes(&self) -> Vec<u8> {
        self.0.borrow().get_ref().clone()
    }
    fn text(&self) -> String {
        String::from_utf8(self.bytes()).unwrap()
    }
}

impl Write for Shared {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0.borrow_mut().write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl Seek for Shared {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        self.0.borrow_mut().seek(pos)
    }
}

fn model(height_m: f64) -> (BodyDimensions, Skeleton) {
    let dims = BodyDimensions::from_height(height_m);
    let skeleton = human_skeleton(&dims).unwrap();
    (dims, skeleton)
}

/// A deterministic moving pose: every DOF swept inside its limits.
fn pose(skeleton: &Skeleton, dims: &BodyDimensions, t: f64) -> Vec<f64> {
    let mut q = standing_pose(skeleton, dims, 0.5 * t.sin(), -0.3 * t.cos(), 2.0 * t - 1.0);
    for (k, (v, dof)) in q.iter_mut().zip(skeleton.dofs()).enumerate().skip(3) {
        if dof.kind == DofKind::Revolute && k > 3 {
            let mid = 0.5 * (dof.min + dof.max);
            let half = 0.45 * (dof.max - dof.min).min(2.0);
            *v = mid + half * (1.3 * t + k as f64).sin();
        }
    }
    skeleton.clamp(&mut q);
    q
}

fn joints_of(skeleton: &Skeleton, q: &[f64]) -> JointPositions {
    skeleton.canonical_positions(&skeleton.forward(q))
}

fn max_distance(a: &JointPositions, b: &JointPositions) -> f64 {
    a.positions.iter().zip(&b.positions).map(|(p, q)| (p - q).norm()).fold(0.0, f64::max)
}

/// Reads BVH text back and gives the canonical joints of every frame, by both maps.
fn bvh_canonical(text: &str, exact: &CanonicalMap) -> (Vec<JointPositions>, Vec<JointPositions>) {
    let mut motion = Motion::from_bvh_str(text).unwrap();
    assert_eq!(motion.metres_per_unit(), 1.0, "an unknown skeleton reads as metres");
    let by_name = CanonicalMap::from_rules(&BVH_CANONICAL_RULES, motion.joints()).unwrap();
    motion.set_canonical_map(exact.clone()).unwrap();
    let a: Vec<_> = (0..motion.frame_count()).map(|k| motion.canonical_positions(k).unwrap()).collect();
    motion.set_canonical_map(by_name).unwrap();
    let b: Vec<_> = (0..motion.frame_count()).map(|k| motion.canonical_positions(k).unwrap()).collect();
    (a, b)
}

/// Rounding of 6 decimals (1 µm, 1e-6 degree) through a chain of ~1 m: a few µm.
const BVH_TOLERANCE_M: f64 = 1e-5;

#[test]
fn bvh_reads_back_after_every_frame_and_reproduces_the_tracked_joints() {
    let (dims, skeleton) = model(1.75);
    let file = Shared::default();
    let mut writer = BvhWriter::new(file.clone(), "mem.bvh", 30.0, &skeleton).unwrap();
    let exact = writer.canonical_map();
    let mut truth = Vec::new();
    let mut worst = 0.0f64;
    // Zero frames is a valid file too.
    assert_eq!(Motion::from_bvh_str(&file.text()).unwrap().frame_count(), 0);
    for k in 0..40 {
        let q = pose(&skeleton, &dims, k as f64 / 30.0);
        let joints = joints_of(&skeleton, &q);
        let report = writer.write_pose(k, &skeleton, &q, Some(&joints)).unwrap();
        assert!(!report.retargeted);
        assert!(report.max_error_m.unwrap() < BVH_TOLERANCE_M);
        truth.push(joints);
        let (a, b) = bvh_canonical(&file.text(), &exact);
        assert_eq!(a.len(), k + 1);
        for (f, t) in truth.iter().enumerate() {
            worst = worst.max(max_distance(&a[f], t)).max(max_distance(&b[f], t));
        }
    }
    println!("BVH → our reader's FK vs tracked canonical joints: max {:.4} mm over 40 frames", worst * 1e3);
    assert!(worst < BVH_TOLERANCE_M, "{worst}");
    // A lost frame repeats the last pose.
    assert!(writer.repeat_last(40).unwrap());
    let (a, _) = bvh_canonical(&file.text(), &exact);
    assert_eq!(a.len(), 41);
    assert!(max_distance(&a[40], &truth[39]) < BVH_TOLERANCE_M);
}

/// A second, third-party parser (bvh_anim 0.4.0, f32) loads the file at every frame count.
#[test]
fn bvh_loads_in_bvh_anim_after_every_frame() {
    let (dims, skeleton) = model(1.75);
    let file = Shared::default();
    let mut writer = BvhWriter::new(file.clone(), "mem.bvh", 30.0, &skeleton).unwrap();
    let ours = Motion::from_bvh_str(&file.text()).unwrap();
    let joint_count = ours.joints().iter().filter(|j| !j.end_site).count();
    for k in 0..5 {
        let q = pose(&skeleton, &dims, k as f64 / 30.0);
        writer.write_pose(k, &skeleton, &q, None).unwrap();
        let bvh = bvh_anim::from_bytes(file.bytes()).unwrap();
        assert_eq!(bvh.frames().count(), k + 1);
        assert_eq!(bvh.joints().count(), joint_count);
    }
}

#[test]
fn bvh_follows_blender_conventions() {
    let (dims, skeleton) = model(1.75);
    let file = Shared::default();
    let mut writer = BvhWriter::new(file.clone(), "mem.bvh", 25.0, &skeleton).unwrap();
    // Facing world −y (yaw −90°) is the BVH rest pose: every rotation channel zero.
    let q = standing_pose(&skeleton, &dims, 0.0, 0.0, -std::f64::consts::FRAC_PI_2);
    writer.write_pose(0, &skeleton, &q, None).unwrap();
    let text = file.text();
    let values: Vec<f64> =
        text.lines().last().unwrap().split_whitespace().map(|v| v.parse().unwrap()).collect();
    assert!((values[1] - dims.standing_pelvis_height_m()).abs() < 1e-6, "y up: Yposition is the height");
    assert!(values[3..].iter().all(|v| v.abs() < 1e-9), "rest pose channels {:?}", &values[3..]);
    assert!(text.contains("Frame Time: 0.040000000"));
    let motion = Motion::from_bvh_str(&text).unwrap();
    let offset = |name: &str| motion.joints()[motion.joint_index(name).unwrap()].offset;
    assert!(offset("neck").y > 0.0, "up is +y");
    assert!(offset("l_shoulder").x > 0.0, "left is +x");
    assert!(offset("l_ankle_end").z > 0.0, "toes point +z (forward)");
    // Every JOINT has three rotation channels, the ROOT six.
    for j in motion.joints() {
        let expected = if j.parent.is_none() {
            6
        } else if j.end_site {
            0
        } else {
            3
        };
        assert_eq!(j.channels.len(), expected, "{}", j.name);
    }
}

#[test]
fn bvh_retargets_when_the_model_changes_size() {
    let (_, skeleton) = model(1.75);
    let (small_dims, small) = model(1.60);
    let file = Shared::default();
    let mut writer = BvhWriter::new(file.clone(), "mem.bvh", 30.0, &skeleton).unwrap();
    let exact = writer.canonical_map();
    let q = pose(&small, &small_dims, 0.7);
    let joints = joints_of(&small, &q);
    let report = writer.write_pose(0, &small, &q, Some(&joints)).unwrap();
    assert!(report.retargeted);
    let without_ik = max_distance(&joints_of(&skeleton, &q), &joints);
    let with_ik = report.max_error_m.unwrap();
    println!(
        "retarget 1.60 m model onto the 1.75 m BVH: max joint error {:.1} mm (same angles: {:.1} mm)",
        with_ik * 1e3,
        without_ik * 1e3
    );
    assert!(with_ik < without_ik);
    let (a, _) = bvh_canonical(&file.text(), &exact);
    assert!((max_distance(&a[0], &joints) - with_ik).abs() < BVH_TOLERANCE_M);
}

fn frames_with_losses(count: usize) -> Vec<ExportFrame> {
    let (dims, skeleton) = model(1.75);
    (0..count)
        .map(|k| {
            let lost = k % 5 == 2;
            let joints = (!lost).then(|| joints_of(&skeleton, &pose(&skeleton, &dims, k as f64 / 30.0)));
            ExportFrame { index: 2 * k, time_s: 2.0 * k as f64 / 30.0, lost, joints }
        })
        .collect()
}

#[test]
fn json_reads_back_with_the_eval_reader_after_every_frame() {
    let frames = frames_with_losses(25);
    let file = Shared::default();
    let mut writer = TrackJsonWriter::new(file.clone(), "mem.json", 30.0, Some("test \"source\"")).unwrap();
    let empty = Track::from_json_str(&file.text(), "mem.json").unwrap();
    assert!(empty.frames.is_empty());
    for (k, frame) in frames.iter().enumerate() {
        writer.write_frame(frame).unwrap();
        if k % 3 == 0 {
            writer.set_tracker_fps(Some(12.5 + k as f64)).unwrap();
        }
        let track = Track::from_json_str(&file.text(), "mem.json").unwrap();
        assert_eq!(track.frames.len(), k + 1);
        assert_eq!(track.fps, 30.0);
        assert_eq!(track.source.as_deref(), Some("test \"source\""));
        assert_eq!(track.tracker_fps, Some(12.5 + (k - k % 3) as f64));
        for (got, want) in track.frames.iter().zip(&frames) {
            assert_eq!(got.index, want.index);
            assert_eq!(got.lost, want.lost);
            assert_eq!(got.time_s, want.time_s);
            match (&got.positions, want.tracked_joints()) {
                (None, None) => {}
                (Some(a), Some(b)) => assert!(max_distance(a, b) < 1e-12),
                other => panic!("{other:?}"),
            }
        }
    }
    writer.set_tracker_fps(None).unwrap();
    assert_eq!(Track::from_json_str(&file.text(), "mem.json").unwrap().tracker_fps, None);
}

fn csv_rows(text: &str) -> Vec<Vec<String>> {
    text.lines().map(|l| l.split(',').map(str::to_string).collect()).collect()
}

#[test]
fn csv_reads_back_after_every_frame() {
    let frames = frames_with_losses(12);
    let file = Shared::default();
    let mut writer = CsvWriter::new(file.clone(), "mem.csv").unwrap();
    for (k, frame) in frames.iter().enumerate() {
        writer.write_frame(frame).unwrap();
        let rows = csv_rows(&file.text());
        assert_eq!(rows.len(), k + 2);
        assert_eq!(rows[0][3], "pelvis_x");
        assert_eq!(rows[0].len(), 3 + 3 * CANONICAL_JOINT_COUNT);
        for (row, want) in rows[1..].iter().zip(&frames) {
            assert_eq!(row.len(), rows[0].len());
            assert_eq!(row[0].parse::<usize>().unwrap(), want.index);
            assert_eq!(row[2], if want.lost { "1" } else { "0" });
            match want.tracked_joints() {
                None => assert!(row[3..].iter().all(String::is_empty)),
                Some(p) => {
                    for (j, q) in p.positions.iter().enumerate() {
                        for a in 0..3 {
                            let v: f64 = row[3 + 3 * j + a].parse().unwrap();
                            assert!((v - q[a]).abs() <= 5e-7);
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn trc_parses_as_text_after_every_frame() {
    let frames = frames_with_losses(12);
    let file = Shared::default();
    let mut writer = TrcWriter::new(file.clone(), "mem.trc", "track.trc", 30.0).unwrap();
    for (k, frame) in frames.iter().enumerate() {
        writer.write_frame(frame).unwrap();
        let text = file.text();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "PathFileType\t4\t(X/Y/Z)\ttrack.trc");
        let header: Vec<&str> = lines[1].split('\t').collect();
        let values: Vec<&str> = lines[2].split('\t').collect();
        assert_eq!(header[2], "NumFrames");
        assert_eq!(values[2].parse::<usize>().unwrap(), k + 1);
        assert_eq!(values[7].parse::<usize>().unwrap(), k + 1);
        assert_eq!(values[3], "16");
        assert_eq!(values[4], "m");
        assert_eq!(lines[3].split('\t').nth(2), Some("pelvis"));
        assert_eq!(lines[4].split('\t').nth(2), Some("X1"));
        assert_eq!(lines[5], "");
        let data = &lines[6..];
        assert_eq!(data.len(), k + 1);
        for (row, want) in data.iter().zip(&frames) {
            let cells: Vec<&str> = row.split('\t').collect();
            assert_eq!(cells.len(), 2 + 3 * CANONICAL_JOINT_COUNT);
            assert_eq!(cells[0].parse::<usize>().unwrap(), want.index + 1);
            assert!((cells[1].parse::<f64>().unwrap() - want.time_s).abs() <= 5e-7);
            match want.tracked_joints() {
                None => assert!(cells[2..].iter().all(|c| c.is_empty())),
                Some(p) => {
                    for (j, q) in p.positions.iter().enumerate() {
                        // y up: (x, z, −y).
                        let want_xyz = [q.x, q.z, -q.y];
                        for a in 0..3 {
                            let v: f64 = cells[2 + 3 * j + a].parse().unwrap();
                            assert!((v - want_xyz[a]).abs() <= 5e-7);
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn c3d_reads_back_after_every_frame() {
    let frames = frames_with_losses(12);
    let file = Shared::default();
    let mut writer = C3dWriter::new(file.clone(), "mem.c3d", 30.0).unwrap();
    assert_eq!(read_c3d(&file.bytes(), "mem.c3d").unwrap().frames.len(), 0);
    for (k, frame) in frames.iter().enumerate() {
        writer.write_frame(frame).unwrap();
        let bytes = file.bytes();
        assert_eq!(bytes.len() % 512, 0, "whole blocks");
        let data = read_c3d(&bytes, "mem.c3d").unwrap();
        assert_eq!(data.frames.len(), k + 1);
        assert_eq!(data.units, "mm");
        assert_eq!(data.rate_hz, 30.0);
        assert_eq!(data.labels[0], "pelvis");
        assert_eq!(data.labels[15], "r_ankle");
        for (got, want) in data.frames.iter().zip(&frames) {
            match want.tracked_joints() {
                None => assert!(got.iter().all(Option::is_none)),
                Some(p) => {
                    for (g, q) in got.iter().zip(&p.positions) {
                        let g = g.unwrap();
                        for a in 0..3 {
                            assert!((f64::from(g[a]) - 1000.0 * q[a]).abs() < 1e-3, "{g:?} {q:?}");
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn bad_paths_give_errors_naming_the_file() {
    let (_, skeleton) = model(1.75);
    let dir = std::path::Path::new("/nonexistent-voxtrack-dir/out");
    let path = |name: &str| dir.join(name);
    let messages = [
        BvhWriter::create(&path("a.bvh"), 30.0, &skeleton).unwrap_err().to_string(),
        TrackJsonWriter::create(&path("a.json"), 30.0, None).unwrap_err().to_string(),
        CsvWriter::create(&path("a.csv")).unwrap_err().to_string(),
        TrcWriter::create(&path("a.trc"), 30.0).unwrap_err().to_string(),
        C3dWriter::create(&path("a.c3d"), 30.0).unwrap_err().to_string(),
        MotionOutputs::create(dir, &OutputConfig::all(30.0)).unwrap_err().to_string(),
    ];
    for (m, name) in messages.iter().zip(["a.bvh", "a.json", "a.csv", "a.trc", "a.c3d", "track.json"]) {
        assert!(m.contains(&format!("/nonexistent-voxtrack-dir/out/{name}")), "{m}");
    }
    assert!(read_c3d(&[0; 10], "short.c3d").unwrap_err().to_string().starts_with("short.c3d: "));
}

#[test]
fn bad_frames_are_refused_with_context() {
    let file = Shared::default();
    let mut writer = CsvWriter::new(file.clone(), "mem.csv").unwrap();
    let mut joints = JointPositions::zeros();
    joints.positions[6] = Point3::new(0.0, f64::NAN, 0.0);
    let frame = ExportFrame { index: 3, time_s: 0.1, lost: false, joints: Some(joints) };
    let err = writer.write_frame(&frame).unwrap_err();
    assert!(matches!(err, ExportError::NonFinite { frame: 3, .. }));
    assert!(err.to_string().contains("l_wrist.y"), "{err}");
    // A lost frame's joints are not written, so they are not checked.
    writer.write_frame(&ExportFrame { lost: true, ..frame }).unwrap();
    let err =
        writer.write_frame(&ExportFrame { index: 3, time_s: 0.2, lost: true, joints: None }).unwrap_err();
    assert!(matches!(err, ExportError::FrameOrder { index: 3, previous: 3, .. }), "{err}");
    assert!(
        TrcWriter::new(Shared::default(), "x.trc", "x.trc", 0.0).unwrap_err().to_string().contains("fps")
    );
    let (_, skeleton) = model(1.75);
    let mut bvh = BvhWriter::new(Shared::default(), "x.bvh", 30.0, &skeleton).unwrap();
    assert!(matches!(bvh.write_pose(0, &skeleton, &[0.0; 3], None), Err(ExportError::PoseLength { .. })));
    assert!(!bvh.repeat_last(0).unwrap(), "nothing to repeat before the first pose");
}

#[test]
fn motion_outputs_start_the_bvh_at_the_first_tracked_frame() {
    let (dims, skeleton) = model(1.75);
    let dir = tempfile::tempdir().unwrap();
    let mut outputs = MotionOutputs::create(dir.path(), &OutputConfig::all(30.0)).unwrap();
    for index in 0..10 {
        let lost = index < 3 || index == 6;
        let q = pose(&skeleton, &dims, index as f64 / 30.0);
        let joints = (!lost).then(|| joints_of(&skeleton, &q));
        let frame = ExportFrame { index, time_s: index as f64 / 30.0, lost, joints };
        outputs.write_frame(&frame, (!lost).then_some((&skeleton, q.as_slice()))).unwrap();
        let report = voxtrack_export::check_outputs(dir.path()).unwrap();
        // Before the first tracked frame there is no BVH; from then on it has every frame.
        assert_eq!(report.files.len(), if index < 3 { 4 } else { 5 });
        assert_eq!(report.frame_range(), Some((index + 1, index + 1)));
        for f in &report.files[1..] {
            assert!(f.max_error_m.is_none_or(|e| e < BVH_TOLERANCE_M), "{f:?}");
        }
    }
    let summary = outputs.summary();
    assert_eq!(summary.files.len(), 5);
    assert!(summary.files.iter().all(|(_, n)| *n == 10));
    assert!(summary.bvh_max_error_m.unwrap() < BVH_TOLERANCE_M);
    assert!(summary.warnings.is_empty());
    // The three leading lost frames hold the first tracked pose.
    let motion = Motion::from_bvh_file_with(dir.path().join("track.bvh"), &MotionOptions::default()).unwrap();
    assert_eq!(motion.frame(0), motion.frame(3));
    assert_eq!(motion.frame(6), motion.frame(5));
}

#[test]
fn a_killed_writer_leaves_valid_files() {
    let dir = tempfile::tempdir().unwrap();
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_export-check"))
        .args(["--write", dir.path().to_str().unwrap(), "100000", "2"])
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let stdout = child.stdout.take().unwrap();
    let mut lines = std::io::BufRead::lines(std::io::BufReader::new(stdout));
    // Wait until 30 frames are complete, then SIGKILL mid-run.
    for line in lines.by_ref() {
        if line.unwrap() == "frame 29" {
            break;
        }
    }
    child.kill().unwrap();
    child.wait().unwrap();
    match voxtrack_export::check_outputs(dir.path()) {
        Ok(report) => {
            let (min, max) = report.frame_range().unwrap();
            println!("killed writer: files hold {min}..={max} frames");
            assert_eq!(report.files.len(), 5);
            assert!(min >= 30 && max - min <= 1, "{min} {max}");
            for f in &report.files[1..] {
                assert!(f.max_error_m.is_none_or(|e| e < BVH_TOLERANCE_M), "{f:?}");
            }
        }
        // The documented microsecond window: one complete line past the declared count.
        Err(e) => {
            let m = e.to_string();
            assert!(m.contains("extra") || m.contains("rows"), "{m}");
            println!("killed inside the count-update window: {m}");
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Any pose inside the model's limits (and any body height) survives the BVH.
    #[test]
    fn bvh_round_trips_random_poses(height in 1.4f64..2.0, seeds in prop::collection::vec(0.0f64..1.0, 43), yaw in -20.0f64..20.0) {
        let (_, skeleton) = model(height);
        let mut q: Vec<f64> = skeleton.dofs().iter().zip(&seeds).map(|(d, s)| d.min + s * (d.max - d.min)).collect();
        q[0] = seeds[0] * 4.0 - 2.0;
        q[1] = seeds[1] * 4.0 - 2.0;
        q[2] = 0.5 + seeds[2];
        q[3] = yaw;
        let file = Shared::default();
        let mut writer = BvhWriter::new(file.clone(), "mem.bvh", 30.0, &skeleton).unwrap();
        let joints = joints_of(&skeleton, &q);
        writer.write_pose(0, &skeleton, &q, Some(&joints)).unwrap();
        let (a, b) = bvh_canonical(&file.text(), &writer.canonical_map());
        prop_assert!(max_distance(&a[0], &joints) < BVH_TOLERANCE_M);
        prop_assert!(max_distance(&b[0], &joints) < BVH_TOLERANCE_M);
    }

    /// Any finite positions (tiny and huge magnitudes) survive the JSON exactly enough.
    #[test]
    fn json_round_trips_any_finite_positions(
        rows in prop::collection::vec((any::<bool>(), prop::collection::vec(-1e6f64..1e6, 48), -300i32..300), 1..6)
    ) {
        let file = Shared::default();
        let mut writer = TrackJsonWriter::new(file.clone(), "mem.json", 29.97, None).unwrap();
        let mut frames = Vec::new();
        for (k, (lost, values, exponent)) in rows.iter().enumerate() {
            let scale = 10f64.powi(*exponent / 30);
            let mut joints = JointPositions::zeros();
            for (j, p) in joints.positions.iter_mut().enumerate() {
                *p = Point3::new(values[3 * j] * scale, values[3 * j + 1], values[3 * j + 2] / scale);
            }
            let frame = ExportFrame { index: k, time_s: k as f64 * 0.1, lost: *lost, joints: Some(joints) };
            writer.write_frame(&frame).unwrap();
            frames.push(frame);
        }
        let track = Track::from_json_str(&file.text(), "mem.json").unwrap();
        prop_assert_eq!(track.frames.len(), frames.len());
        for (got, want) in track.frames.iter().zip(&frames) {
            match (&got.positions, want.tracked_joints()) {
                (None, None) => {}
                (Some(a), Some(b)) => {
                    for (p, q) in a.positions.iter().zip(&b.positions) {
                        for i in 0..3 {
                            prop_assert!((p[i] - q[i]).abs() <= 1e-15 * q[i].abs());
                        }
                    }
                }
                _ => prop_assert!(false, "lost flag mismatch"),
            }
        }
    }
}

#[test]
fn every_kth_frame_plays_at_the_reduced_rate() {
    let (dims, skeleton) = model(1.75);
    let dir = tempfile::tempdir().unwrap();
    let config = OutputConfig { frame_step: 3, ..OutputConfig::all(30.0) };
    let mut outputs = MotionOutputs::create(dir.path(), &config).unwrap();
    for index in (0..9).step_by(3) {
        let q = pose(&skeleton, &dims, index as f64 / 30.0);
        let frame = ExportFrame {
            index,
            time_s: index as f64 / 30.0,
            lost: false,
            joints: Some(joints_of(&skeleton, &q)),
        };
        outputs.write_frame(&frame, Some((&skeleton, q.as_slice()))).unwrap();
    }
    let bvh = Motion::from_bvh_file_with(dir.path().join("track.bvh"), &MotionOptions::default()).unwrap();
    assert!((bvh.fps() - 10.0).abs() < 1e-6);
    let c3d = read_c3d(&std::fs::read(dir.path().join("track.c3d")).unwrap(), "c3d").unwrap();
    assert_eq!(c3d.rate_hz, 10.0);
    let trc = std::fs::read_to_string(dir.path().join("track.trc")).unwrap();
    assert!(trc.lines().nth(2).unwrap().starts_with("10.000000\t10.000000\t000000003"));
    // track.json keeps the sequence's rate and frame numbers (what eval matches on).
    let track = Track::read(dir.path().join("track.json")).unwrap();
    assert_eq!(track.fps, 30.0);
    assert_eq!(track.frames.iter().map(|f| f.index).collect::<Vec<_>>(), [0, 3, 6]);
    assert!(MotionOutputs::create(dir.path(), &OutputConfig { frame_step: 0, ..config }).is_err());
}

#[test]
fn movement_labels_go_into_track_json_and_a_csv_column() {
    let (dims, skeleton) = model(1.75);
    let dir = tempfile::tempdir().unwrap();
    let mut outputs = MotionOutputs::create_with_labels(dir.path(), &OutputConfig::all(30.0), true).unwrap();
    let labels = [None, Some("wave-left-hand"), Some("wave-left-hand"), Some("a,b")];
    for (index, label) in labels.iter().enumerate() {
        let lost = index == 2;
        let q = pose(&skeleton, &dims, index as f64 / 30.0);
        let joints = (!lost).then(|| joints_of(&skeleton, &q));
        let frame = ExportFrame { index, time_s: index as f64 / 30.0, lost, joints };
        outputs.write_labelled_frame(&frame, (!lost).then_some((&skeleton, q.as_slice())), *label).unwrap();
        // Valid after every frame, for eval's reader and for check_outputs.
        let report = voxtrack_export::check_outputs(dir.path()).unwrap();
        assert_eq!(report.frame_range(), Some((index + 1, index + 1)));
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("track.json")).unwrap()).unwrap();
    let got: Vec<Option<&str>> =
        json["frames"].as_array().unwrap().iter().map(|f| f["label"].as_str()).collect();
    assert_eq!(got, [None, Some("wave-left-hand"), Some("wave-left-hand"), Some("a,b")]);
    assert!(json["frames"][0].as_object().unwrap().contains_key("label"), "null before the first label");
    assert_eq!(Track::read(dir.path().join("track.json")).unwrap().frames.len(), 4);
    let csv = std::fs::read_to_string(dir.path().join("joints.csv")).unwrap();
    let last: Vec<&str> = csv.lines().map(|l| l.rsplit(',').next().unwrap()).collect();
    // A label that would break the row is left empty.
    assert_eq!(last, ["label", "", "wave-left-hand", "wave-left-hand", ""]);

    // Without `labels` the files are as before: no field, no column.
    let plain = tempfile::tempdir().unwrap();
    let mut outputs = MotionOutputs::create(plain.path(), &OutputConfig::all(30.0)).unwrap();
    let q = pose(&skeleton, &dims, 0.0);
    let frame = ExportFrame { index: 0, time_s: 0.0, lost: false, joints: Some(joints_of(&skeleton, &q)) };
    outputs.write_labelled_frame(&frame, Some((&skeleton, q.as_slice())), Some("walk")).unwrap();
    let text = std::fs::read_to_string(plain.path().join("track.json")).unwrap();
    assert!(!text.contains("label"));
    assert!(!std::fs::read_to_string(plain.path().join("joints.csv")).unwrap().contains("label"));
}
