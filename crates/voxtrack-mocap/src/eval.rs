//! Evaluation of a track against ground truth: MPJPE, PCK, lost frames, per-joint error.
//!
//! Frames are matched by `index`. Every truth frame with positions is evaluated:
//! - it has **output** when the track has a frame with that index, not marked `lost`,
//!   with positions;
//! - MPJPE, PCK and the per-joint errors are taken over the frames with output (all
//!   16 joints each), *including* frames whose error is large;
//! - `lost_frames` = truth frames without output + frames with output whose mean joint
//!   error is over [`LOST_FRAME_MEAN_ERROR_MM`].
//!
//! Track frames whose index is not in the truth are counted in `unmatched_track_frames`
//! and otherwise ignored.

use crate::MocapError;
use crate::track::Track;
use serde::Serialize;
use std::collections::{BTreeMap, HashMap};
use std::fmt;
use std::path::{Path, PathBuf};
use voxtrack_core::{CANONICAL_JOINT_COUNT, CanonicalJoint};

/// A frame whose mean joint error exceeds this (millimetres) counts as lost.
pub const LOST_FRAME_MEAN_ERROR_MM: f64 = 150.0;
/// PCK threshold of `pck50` (millimetres).
pub const PCK50_THRESHOLD_MM: f64 = 50.0;
/// PCK threshold of `pck100` (millimetres).
pub const PCK100_THRESHOLD_MM: f64 = 100.0;

const MM_PER_M: f64 = 1000.0;

/// The result of [`evaluate`]. Serializes to the JSON object `voxtrack eval --json` prints.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EvalReport {
    /// Truth frames evaluated (truth frames with positions).
    pub frames: usize,
    /// Of those, frames for which the track has output.
    pub frames_with_output: usize,
    /// Mean per-joint position error over frames with output, millimetres
    /// (`None` when no frame has output).
    pub mpjpe_mm: Option<f64>,
    /// Fraction of joints (over frames with output) within 50 mm of the truth.
    pub pck50: Option<f64>,
    /// Fraction of joints (over frames with output) within 100 mm of the truth.
    pub pck100: Option<f64>,
    /// Truth frames without output plus frames whose mean error is over 150 mm.
    pub lost_frames: usize,
    /// Truth frames the track misses or marks lost (part of `lost_frames`).
    pub missing_frames: usize,
    /// Track frames with an index the truth does not have.
    pub unmatched_track_frames: usize,
    /// Mean error per canonical joint, millimetres, keyed by joint name (canonical
    /// order is kept in `Display`; the JSON object is sorted by name).
    pub per_joint_mm: BTreeMap<String, f64>,
    /// The tracker's processing rate, from the track file's `tracker_fps`.
    pub fps: Option<f64>,
}

/// Per-frame error summary (for plots and debugging).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FrameError {
    /// Frame index.
    pub index: usize,
    /// Mean joint error, millimetres; `None` when the track has no output for it.
    pub mean_mm: Option<f64>,
}

/// Evaluates `track` against `truth` (see the module docs for the definitions).
///
/// Errors when the truth has no frame with positions.
pub fn evaluate(truth: &Track, track: &Track) -> Result<EvalReport, MocapError> {
    Ok(evaluate_frames(truth, track)?.0)
}

/// [`evaluate`], also returning each truth frame's mean error, in truth order.
pub fn evaluate_frames(truth: &Track, track: &Track) -> Result<(EvalReport, Vec<FrameError>), MocapError> {
    let by_index: HashMap<usize, usize> =
        track.frames.iter().enumerate().map(|(k, f)| (f.index, k)).collect();
    let mut frames = 0;
    let mut with_output = 0;
    let mut lost = 0;
    let mut missing = 0;
    let mut sum_mm = 0.0;
    let mut within50 = 0usize;
    let mut within100 = 0usize;
    let mut joint_sum_mm = [0.0; CANONICAL_JOINT_COUNT];
    let mut per_frame = Vec::with_capacity(truth.frames.len());
    let mut truth_indices = std::collections::HashSet::with_capacity(truth.frames.len());
    for tf in &truth.frames {
        truth_indices.insert(tf.index);
        let Some(tp) = &tf.positions else { continue };
        frames += 1;
        let output = by_index
            .get(&tf.index)
            .and_then(|&k| track.frames.get(k))
            .filter(|f| !f.lost)
            .and_then(|f| f.positions.as_ref());
        let Some(p) = output else {
            missing += 1;
            lost += 1;
            per_frame.push(FrameError { index: tf.index, mean_mm: None });
            continue;
        };
        with_output += 1;
        let mut frame_sum_mm = 0.0;
        for (j, joint_sum) in joint_sum_mm.iter_mut().enumerate() {
            let e_mm = (p.positions[j] - tp.positions[j]).norm() * MM_PER_M;
            frame_sum_mm += e_mm;
            *joint_sum += e_mm;
            within50 += usize::from(e_mm <= PCK50_THRESHOLD_MM);
            within100 += usize::from(e_mm <= PCK100_THRESHOLD_MM);
        }
        sum_mm += frame_sum_mm;
        let mean_mm = frame_sum_mm / CANONICAL_JOINT_COUNT as f64;
        if mean_mm > LOST_FRAME_MEAN_ERROR_MM {
            lost += 1;
        }
        per_frame.push(FrameError { index: tf.index, mean_mm: Some(mean_mm) });
    }
    if frames == 0 {
        return Err(MocapError::Eval {
            truth: truth.source.clone().unwrap_or_else(|| "truth".into()),
            track: track.source.clone().unwrap_or_else(|| "track".into()),
            what: "the truth has no frame with positions".into(),
        });
    }
    let joints_evaluated = (with_output * CANONICAL_JOINT_COUNT) as f64;
    let ratio = |n: usize| (with_output > 0).then(|| n as f64 / joints_evaluated);
    let per_joint_mm = if with_output > 0 {
        CanonicalJoint::ALL
            .iter()
            .map(|j| (j.name().to_string(), joint_sum_mm[j.index()] / with_output as f64))
            .collect()
    } else {
        BTreeMap::new()
    };
    let unmatched = track.frames.iter().filter(|f| !truth_indices.contains(&f.index)).count();
    let report = EvalReport {
        frames,
        frames_with_output: with_output,
        mpjpe_mm: (with_output > 0).then(|| sum_mm / joints_evaluated),
        pck50: ratio(within50),
        pck100: ratio(within100),
        lost_frames: lost,
        missing_frames: missing,
        unmatched_track_frames: unmatched,
        per_joint_mm,
        fps: track.tracker_fps,
    };
    Ok((report, per_frame))
}

/// File name of the ground truth inside a dataset directory.
pub const TRUTH_FILE_NAME: &str = "truth.json";
/// File name of a tracker's output inside its output directory.
pub const TRACK_FILE_NAME: &str = "track.json";

/// `path` itself if it is a file, else `path/default_name`.
fn file_in(path: &Path, default_name: &str) -> PathBuf {
    if path.is_dir() { path.join(default_name) } else { path.to_path_buf() }
}

/// Reads both track files and evaluates: each argument is a track file or a directory
/// holding [`TRUTH_FILE_NAME`] / [`TRACK_FILE_NAME`] (what `voxtrack eval --truth DIR
/// --track DIR` needs).
pub fn evaluate_paths(truth: &Path, track: &Path) -> Result<EvalReport, MocapError> {
    let truth = Track::read(file_in(truth, TRUTH_FILE_NAME))?;
    let track = Track::read(file_in(track, TRACK_FILE_NAME))?;
    evaluate(&truth, &track)
}

impl EvalReport {
    /// The report as one JSON object.
    pub fn to_json_string(&self) -> String {
        // Only f64, usize, String and Option fields: serialization cannot fail, but the
        // Result is still handled rather than unwrapped.
        serde_json::to_string_pretty(self).unwrap_or_else(|e| format!("{{\"error\":{:?}}}", e.to_string()))
    }
}

fn opt(v: Option<f64>, digits: usize, unit: &str) -> String {
    match v {
        Some(x) => format!("{x:.digits$}{unit}"),
        None => "n/a".into(),
    }
}

impl fmt::Display for EvalReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "frames {} (with output {}, missing {}, unmatched track frames {})",
            self.frames, self.frames_with_output, self.missing_frames, self.unmatched_track_frames
        )?;
        writeln!(f, "MPJPE   {}", opt(self.mpjpe_mm, 1, " mm"))?;
        writeln!(f, "PCK@50  {}", opt(self.pck50.map(|x| 100.0 * x), 1, " %"))?;
        writeln!(f, "PCK@100 {}", opt(self.pck100.map(|x| 100.0 * x), 1, " %"))?;
        writeln!(
            f,
            "lost    {} frames (mean error > {LOST_FRAME_MEAN_ERROR_MM} mm or no output)",
            self.lost_frames
        )?;
        writeln!(f, "tracker {}", opt(self.fps, 1, " fps"))?;
        writeln!(f, "per joint (mm):")?;
        for j in CanonicalJoint::ALL {
            if let Some(e) = self.per_joint_mm.get(j.name()) {
                writeln!(f, "  {:<11} {e:7.1}", j.name())?;
            }
        }
        Ok(())
    }
}
