//! Bad BVH input: each gives a `MocapError` naming the file, the line and the value, and
//! nothing panics (regression tests for issue 2, "Bad input").
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use proptest::prelude::*;
use std::path::PathBuf;
use voxtrack_mocap::{MocapError, Motion};

/// A small valid clip: 2 joints + End Site, 9 channels, 3 frames. Frame lines are 19–21.
const GOOD: &str = "HIERARCHY
ROOT Hips
{
\tOFFSET 0 0 0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
\tJOINT Knee
\t{
\t\tOFFSET 0 -40 0
\t\tCHANNELS 3 Zrotation Yrotation Xrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 -40 0
\t\t}
\t}
}
MOTION
Frames: 3
Frame Time: 0.0333333
0 90 0 0 0 0 0 0 0
0 90 1 0 5 0 10 0 0
0 90 2 0 10 0 20 0 0
";

/// Writes `text` to a temporary file and reads it back.
fn load(text: &str) -> (PathBuf, Result<Motion, MocapError>, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("clip.bvh");
    std::fs::write(&path, text).unwrap();
    let r = Motion::from_bvh_file(&path);
    (path, r, dir)
}

/// The error, checked to mention the file, `file:line` and each of `values`.
fn error_of(text: &str, line: usize, values: &[&str]) -> MocapError {
    let (path, r, _dir) = load(text);
    let e = r.expect_err("bad input must be an error");
    let msg = e.to_string();
    let file = path.display().to_string();
    assert!(msg.contains(&format!("{file}:{line}:")), "{msg:?} should name {file}:{line}");
    for v in values {
        assert!(msg.contains(v), "{msg:?} should contain {v:?}");
    }
    e
}

fn replace_line(text: &str, line: usize, new: Option<&str>) -> String {
    text.lines()
        .enumerate()
        .filter_map(|(i, l)| if i + 1 == line { new } else { Some(l) })
        .map(|l| format!("{l}\n"))
        .collect()
}

#[test]
fn good_fixture_parses() {
    let (_, r, _dir) = load(GOOD);
    let m = r.unwrap();
    assert_eq!(m.frame_count(), 3);
    assert_eq!(m.channel_count(), 9);
    assert_eq!(m.joints().len(), 3);
    assert_eq!(m.joints()[2].name, "Knee_end");
    assert!(m.joints()[2].end_site);
}

#[test]
fn wrong_channel_count_in_a_motion_line() {
    let text = replace_line(GOOD, 20, Some("0 90 1 0 5 0 10 0"));
    let e = error_of(&text, 20, &["frame 1", "8 values", "9 channels"]);
    assert!(matches!(e, MocapError::BvhChannelCount { line: 20, frame: 1, expected: 9, found: 8, .. }));
    let text = replace_line(GOOD, 19, Some("0 90 0 0 0 0 0 0 0 7"));
    let e = error_of(&text, 19, &["frame 0", "10 values"]);
    assert!(matches!(e, MocapError::BvhChannelCount { found: 10, .. }));
}

#[test]
fn truncated_motion_block() {
    // Whole frame line missing.
    let text = replace_line(GOOD, 21, None);
    let e = error_of(&text, 20, &["truncated", "declares 3 frames", "found 2"]);
    assert!(matches!(e, MocapError::BvhTruncated { declared: 3, found: 2, .. }));
    // File cut in the middle of the last line.
    let cut = &GOOD[..GOOD.len() - 8];
    let e = error_of(cut, 21, &["frame 2"]);
    assert!(matches!(e, MocapError::BvhChannelCount { frame: 2, .. }));
    // Cut inside the hierarchy.
    let cut = &GOOD[..GOOD.find("End Site").unwrap()];
    let e = error_of(cut, 10, &["end of file"]);
    assert!(matches!(e, MocapError::BvhUnexpectedEof { .. }));
}

#[test]
fn missing_frames_or_frame_time() {
    let text = replace_line(GOOD, 17, None);
    let e = error_of(&text, 17, &["Frames", "Frame Time: 0.0333333"]);
    assert!(matches!(e, MocapError::BvhUnexpected { expected: "Frames", .. }));
    let text = replace_line(GOOD, 18, None);
    let e = error_of(&text, 18, &["Frame Time", "0 90 0 0"]);
    assert!(matches!(e, MocapError::BvhUnexpected { expected: "Frame Time", .. }));
    let text = replace_line(GOOD, 17, Some("Frames: three"));
    let e = error_of(&text, 17, &["Frames", "\"three\""]);
    assert!(matches!(e, MocapError::BvhBadNumber { .. }));
    let text = replace_line(GOOD, 18, Some("Frame Time: 0"));
    let e = error_of(&text, 18, &["Frame Time", "positive", "\"0\""]);
    assert!(matches!(e, MocapError::BvhOutOfRange { .. }));
    // No MOTION at all.
    let text: String = GOOD.lines().take(15).map(|l| format!("{l}\n")).collect();
    let e = error_of(&text, 15, &["MOTION"]);
    assert!(matches!(e, MocapError::BvhUnexpectedEof { expected: "MOTION", .. }));
}

#[test]
fn nan_and_bad_numbers() {
    let text = replace_line(GOOD, 20, Some("0 90 1 0 NaN 0 10 0 0"));
    let e = error_of(&text, 20, &["frame 1", "Hips Yrotation", "\"NaN\"", "not finite"]);
    assert!(matches!(e, MocapError::BvhNonFinite { line: 20, .. }));
    let text = replace_line(GOOD, 21, Some("0 90 2 0 10 0 20 inf 0"));
    error_of(&text, 21, &["frame 2", "Knee Yrotation", "\"inf\""]);
    let text = replace_line(GOOD, 19, Some("0 90 0 0 0 0 1.2.3 0 0"));
    let e = error_of(&text, 19, &["frame 0", "Knee Zrotation", "\"1.2.3\"", "not a number"]);
    assert!(matches!(e, MocapError::BvhBadNumber { .. }));
    let text = replace_line(GOOD, 8, Some("\t\tOFFSET 0 nan 0"));
    error_of(&text, 8, &["OFFSET y of Knee", "\"nan\""]);
}

#[test]
fn unknown_channel_name() {
    let text = replace_line(GOOD, 9, Some("\t\tCHANNELS 3 Zrotation Wrotation Xrotation"));
    let e = error_of(&text, 9, &["unknown channel", "\"Wrotation\"", "Knee"]);
    assert!(matches!(e, MocapError::BvhUnknownChannel { line: 9, .. }));
    // A count larger than the names given swallows the next keyword.
    let text = replace_line(GOOD, 9, Some("\t\tCHANNELS 4 Zrotation Yrotation Xrotation"));
    error_of(&text, 10, &["\"End\""]);
    // A count smaller than the names given.
    let text = replace_line(GOOD, 9, Some("\t\tCHANNELS 2 Zrotation Yrotation Xrotation"));
    error_of(&text, 9, &["\"Xrotation\"", "CHANNELS count"]);
}

#[test]
fn extra_motion_lines_and_structure_errors() {
    let text = format!("{GOOD}1 2 3 4 5 6 7 8 9\n");
    let e = error_of(&text, 22, &["extra motion data", "3 frames"]);
    assert!(matches!(e, MocapError::BvhExtraData { line: 22, .. }));
    let text = replace_line(GOOD, 1, Some("HIERARCH"));
    error_of(&text, 1, &["HIERARCHY", "\"HIERARCH\""]);
    let text = replace_line(GOOD, 6, Some("\tJOINT Hips"));
    error_of(&text, 6, &["not used before", "\"Hips\""]);
    let text = replace_line(GOOD, 4, Some("\tOFSET 0 0 0"));
    error_of(&text, 4, &["OFFSET", "\"OFSET\""]);
}

#[test]
fn missing_file_names_the_path() {
    let e = Motion::from_bvh_file("/nonexistent/dir/clip.bvh").unwrap_err();
    assert!(e.to_string().contains("/nonexistent/dir/clip.bvh"));
    assert!(matches!(e, MocapError::Io { .. }));
}

#[test]
fn deep_nesting_is_an_error_not_a_stack_overflow() {
    let depth = 10_000;
    let mut text = String::from("HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\n");
    for i in 0..depth {
        text.push_str(&format!("JOINT j{i}\n{{\nOFFSET 0 1 0\n"));
    }
    let r = Motion::from_bvh_str(&text);
    assert!(r.is_err());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Cutting the file anywhere or overwriting a byte never panics.
    #[test]
    fn arbitrary_damage_never_panics(cut in 0usize..GOOD.len(), at in 0usize..GOOD.len(), byte in 32u8..127) {
        let _ = Motion::from_bvh_str(&GOOD[..cut]);
        let mut damaged = GOOD.as_bytes().to_vec();
        damaged[at] = byte;
        if let Ok(text) = String::from_utf8(damaged) {
            let _ = Motion::from_bvh_str(&text);
        }
    }
}
