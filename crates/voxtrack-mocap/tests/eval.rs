//! Track files and evaluation: known perturbations give known metrics; bad track files
//! give errors naming file, field, frame and value.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use nalgebra::{Point3, Vector3};
use std::path::Path;
use voxtrack_core::{CANONICAL_JOINT_COUNT, CanonicalJoint, JointPositions};
use voxtrack_mocap::track::{TRACK_FORMAT, TrackFrame};
use voxtrack_mocap::{EvalReport, MocapError, Motion, Track, evaluate, track_from_motion};

/// Deterministic xorshift generator (the test needs no statistical quality).
struct Rng(u64);
impl Rng {
    fn next_f64(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn unit_vector(&mut self) -> Vector3<f64> {
        loop {
            let v =
                Vector3::new(self.next_f64(), self.next_f64(), self.next_f64()) * 2.0 - Vector3::repeat(1.0);
            let n = v.norm();
            if n > 0.1 && n <= 1.0 {
                return v / n;
            }
        }
    }
}

fn truth_track(frames: usize, rng: &mut Rng) -> Track {
    Track {
        fps: 30.0,
        tracker_fps: None,
        source: Some("synthetic truth".into()),
        frames: (0..frames)
            .map(|i| {
                let mut p = JointPositions::zeros();
                for q in p.positions.iter_mut() {
                    *q = Point3::new(
                        rng.next_f64() * 2.0 - 1.0,
                        rng.next_f64() * 2.0 - 1.0,
                        rng.next_f64() * 1.8,
                    );
                }
                TrackFrame { index: i, time_s: i as f64 / 30.0, lost: false, positions: Some(p) }
            })
            .collect(),
    }
}

/// Every joint of every frame moved by exactly `shift_m(frame)` in a random direction.
fn perturbed(truth: &Track, rng: &mut Rng, shift_m: impl Fn(usize) -> f64) -> Track {
    let mut t = truth.clone();
    t.source = Some("perturbed".into());
    t.tracker_fps = Some(42.5);
    for f in &mut t.frames {
        let d = shift_m(f.index);
        if let Some(p) = &mut f.positions {
            for q in p.positions.iter_mut() {
                *q += rng.unit_vector() * d;
            }
        }
    }
    t
}

const N: usize = 70;

#[test]
fn constant_30_mm_error_is_reported_exactly() {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let truth = truth_track(N, &mut rng);
    let track = perturbed(&truth, &mut rng, |_| 0.030);
    let r = evaluate(&truth, &track).unwrap();
    assert_eq!(r.frames, N);
    assert_eq!(r.frames_with_output, N);
    assert!((r.mpjpe_mm.unwrap() - 30.0).abs() < 1e-9, "{:?}", r.mpjpe_mm);
    assert_eq!(format!("{:.3}", r.mpjpe_mm.unwrap()), "30.000");
    assert_eq!(r.pck50, Some(1.0));
    assert_eq!(r.pck100, Some(1.0));
    assert_eq!(r.lost_frames, 0);
    assert_eq!(r.fps, Some(42.5));
    assert_eq!(r.per_joint_mm.len(), CANONICAL_JOINT_COUNT);
    for j in CanonicalJoint::ALL {
        assert!((r.per_joint_mm[j.name()] - 30.0).abs() < 1e-9);
    }
    // Truth against itself.
    let r = evaluate(&truth, &truth).unwrap();
    assert_eq!(r.mpjpe_mm, Some(0.0));
    assert_eq!(r.fps, None);
}

#[test]
fn frames_shifted_200_mm_are_lost_and_counted_exactly() {
    let mut rng = Rng(12345);
    let truth = truth_track(N, &mut rng);
    let far = |i: usize| i % 7 == 3; // 10 of 70 frames
    let track = perturbed(&truth, &mut rng, |i| if far(i) { 0.200 } else { 0.030 });
    let r = evaluate(&truth, &track).unwrap();
    let m = (0..N).filter(|&i| far(i)).count();
    assert_eq!(m, 10);
    assert_eq!(r.lost_frames, m);
    assert_eq!(r.missing_frames, 0);
    let expect_mm = (30.0 * (N - m) as f64 + 200.0 * m as f64) / N as f64;
    assert!((r.mpjpe_mm.unwrap() - expect_mm).abs() < 1e-9);
    let ok = (N - m) as f64 / N as f64;
    assert!((r.pck50.unwrap() - ok).abs() < 1e-15);
    assert!((r.pck100.unwrap() - ok).abs() < 1e-15);

    // 120 mm: not lost (threshold is a mean error over 150 mm), outside PCK@100.
    let track = perturbed(&truth, &mut rng, |i| if far(i) { 0.120 } else { 0.030 });
    let r = evaluate(&truth, &track).unwrap();
    assert_eq!(r.lost_frames, 0);
    assert!((r.pck100.unwrap() - ok).abs() < 1e-15);
}

#[test]
fn lost_missing_and_unmatched_frames() {
    let mut rng = Rng(777);
    let truth = truth_track(N, &mut rng);
    let mut track = perturbed(&truth, &mut rng, |_| 0.030);
    track.frames[5].lost = true; // marked lost, positions ignored
    track.frames[6].positions = None; // no output
    track.frames.retain(|f| f.index != 7); // missing entirely
    track.frames.push(TrackFrame {
        index: 1000,
        time_s: 33.3,
        lost: false,
        positions: Some(JointPositions::zeros()),
    });
    let r = evaluate(&truth, &track).unwrap();
    assert_eq!(r.frames, N);
    assert_eq!(r.frames_with_output, N - 3);
    assert_eq!(r.missing_frames, 3);
    assert_eq!(r.lost_frames, 3);
    assert_eq!(r.unmatched_track_frames, 1);
    assert!((r.mpjpe_mm.unwrap() - 30.0).abs() < 1e-9);

    // Nothing output at all.
    let empty = Track { frames: vec![], ..track.clone() };
    let r = evaluate(&truth, &empty).unwrap();
    assert_eq!(r.lost_frames, N);
    assert_eq!(r.mpjpe_mm, None);
    assert!(r.to_string().contains("n/a"));

    // Truth without positions is an error, not a division by zero.
    let no_truth = Track { frames: vec![], ..truth.clone() };
    assert!(matches!(evaluate(&no_truth, &track), Err(MocapError::Eval { .. })));
}

#[test]
fn report_json_and_display() {
    let mut rng = Rng(99);
    let truth = truth_track(10, &mut rng);
    let track = perturbed(&truth, &mut rng, |_| 0.030);
    let r: EvalReport = evaluate(&truth, &track).unwrap();
    let v: serde_json::Value = serde_json::from_str(&r.to_json_string()).unwrap();
    for key in ["frames", "mpjpe_mm", "pck50", "pck100", "lost_frames", "per_joint_mm", "fps"] {
        assert!(v.get(key).is_some(), "missing {key} in {v}");
    }
    assert_eq!(v["frames"], 10);
    assert_eq!(v["per_joint_mm"].as_object().unwrap().len(), 16);
    assert!((v["per_joint_mm"]["l_wrist"].as_f64().unwrap() - 30.0).abs() < 1e-9);
    let text = r.to_string();
    assert!(text.contains("MPJPE   30.0 mm"), "{text}");
    assert!(text.contains("l_shoulder"), "{text}");
}

#[test]
fn track_json_round_trip_and_joint_order() {
    let mut rng = Rng(5);
    let mut t = truth_track(4, &mut rng);
    t.tracker_fps = Some(12.5);
    t.frames[2].lost = true;
    t.frames[2].positions = None;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("track.json");
    t.write(&path).unwrap();
    let back = Track::read(&path).unwrap();
    assert_eq!(back, t);

    // The same file with the joints listed in reverse order (rows reversed too).
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    v["joints"].as_array_mut().unwrap().reverse();
    for f in v["frames"].as_array_mut().unwrap() {
        if let Some(rows) = f["positions"].as_array_mut() {
            rows.reverse();
        }
    }
    let back = Track::from_json_str(&v.to_string(), "reversed.json").unwrap();
    assert_eq!(back, t);
}

fn err_of(text: &str, parts: &[&str]) -> MocapError {
    let e = Track::from_json_str(text, "bad.json").expect_err("must fail");
    let msg = e.to_string();
    assert!(msg.starts_with("bad.json"), "{msg}");
    for p in parts {
        assert!(msg.contains(p), "{msg:?} should contain {p:?}");
    }
    e
}

fn valid_json() -> serde_json::Value {
    let mut rng = Rng(8);
    serde_json::from_str(&truth_track(3, &mut rng).to_json_string().unwrap()).unwrap()
}

#[test]
fn bad_track_files() {
    // Not JSON / NaN token (JSON has no NaN): line and column.
    let e = err_of("{\"format\": \"voxtrack-track\",\n \"fps\": NaN}", &["bad.json:2:"]);
    assert!(matches!(e, MocapError::TrackJson { line: 2, .. }));

    let mut v = valid_json();
    v["format"] = "something-else".into();
    err_of(&v.to_string(), &["field \"format\"", TRACK_FORMAT, "something-else"]);

    let mut v = valid_json();
    v.as_object_mut().unwrap().remove("fps");
    err_of(&v.to_string(), &["field \"fps\"", "missing"]);

    let mut v = valid_json();
    v["fps"] = (-3.0).into();
    err_of(&v.to_string(), &["field \"fps\"", "positive", "-3"]);

    let mut v = valid_json();
    v["frames"][1]["positions"][4][2] = "NaN".into();
    let e = err_of(&v.to_string(), &["frame 1", "frames[1].positions[4][2]", "finite", "\"NaN\""]);
    assert!(matches!(e, MocapError::TrackField { frame: Some(1), .. }));

    let mut v = valid_json();
    v["frames"][2]["positions"][0] = serde_json::json!([1.0, 2.0]);
    err_of(&v.to_string(), &["frame 2", "frames[2].positions[0]", "[x, y, z]", "[1.0,2.0]"]);

    let mut v = valid_json();
    v["frames"][2]["index"] = 0.into();
    err_of(&v.to_string(), &["frame 2", "frames[2].index", "repeats"]);

    let mut v = valid_json();
    v["frames"][0]["lost"] = "no".into();
    err_of(&v.to_string(), &["frames[0].lost", "\"no\""]);

    let mut v = valid_json();
    v["joints"][3] = "nose".into();
    err_of(&v.to_string(), &["joints[3]", "\"nose\""]);

    let mut v = valid_json();
    v["joints"][3] = "pelvis".into();
    err_of(&v.to_string(), &["joints[3]", "repeats"]);

    let mut v = valid_json();
    v["version"] = 2.into();
    err_of(&v.to_string(), &["version", "2"]);

    // Writing refuses non-finite numbers (serde_json would write null).
    let mut rng = Rng(3);
    let mut t = truth_track(2, &mut rng);
    if let Some(p) = &mut t.frames[1].positions {
        p.positions[7].y = f64::NAN;
    }
    let e = t.to_json_string().unwrap_err();
    assert!(e.to_string().contains("frames[1].positions[7]"), "{e}");
}

#[test]
fn truth_from_a_real_clip() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/mocap");
    if !dir.is_dir() {
        eprintln!("skipped: ../shared/data missing");
        return;
    }
    let m = Motion::from_bvh_file(dir.join("bandai-namco/dataset-1/dataset-1_walk_normal_002.bvh")).unwrap();
    let t = track_from_motion(&m).unwrap();
    assert_eq!(t.frames.len(), m.frame_count());
    assert!((t.fps - 30.0).abs() < 1e-3);
    assert_eq!(t.frames[3].positions.unwrap(), m.canonical_positions(3).unwrap());
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("truth.json");
    t.write(&path).unwrap();
    let back = Track::read(&path).unwrap();
    assert_eq!(back, t);
    let r = evaluate(&back, &t).unwrap();
    assert_eq!(r.mpjpe_mm, Some(0.0));
    assert_eq!(r.lost_frames, 0);
}

#[test]
fn evaluate_paths_accepts_directories_and_files() {
    use voxtrack_mocap::eval::{TRACK_FILE_NAME, TRUTH_FILE_NAME};
    let mut rng = Rng(42);
    let truth = truth_track(5, &mut rng);
    let track = perturbed(&truth, &mut rng, |_| 0.030);
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    truth.write(a.path().join(TRUTH_FILE_NAME)).unwrap();
    track.write(b.path().join(TRACK_FILE_NAME)).unwrap();
    let r = voxtrack_mocap::evaluate_paths(a.path(), b.path()).unwrap();
    assert!((r.mpjpe_mm.unwrap() - 30.0).abs() < 1e-9);
    let r = voxtrack_mocap::evaluate_paths(&a.path().join(TRUTH_FILE_NAME), &b.path().join(TRACK_FILE_NAME))
        .unwrap();
    assert_eq!(r.frames, 5);
    // A missing track file names its path.
    let e = voxtrack_mocap::evaluate_paths(a.path(), a.path()).unwrap_err();
    assert!(e.to_string().contains(TRACK_FILE_NAME), "{e}");
}
