//! Track files: the 16 canonical joints per frame, as JSON.
//!
//! # Format (`voxtrack-track`, version 1)
//!
//! ```json
//! {
//!   "format": "voxtrack-track",
//!   "version": 1,
//!   "fps": 30.0,
//!   "tracker_fps": 41.5,
//!   "source": "dataset-1_walk_normal_001.bvh",
//!   "joints": ["pelvis", "spine", "neck", "head", "l_shoulder", "l_elbow", "l_wrist",
//!              "r_shoulder", "r_elbow", "r_wrist", "l_hip", "l_knee", "l_ankle",
//!              "r_hip", "r_knee", "r_ankle"],
//!   "frames": [
//!     {"index": 0, "time_s": 0.0, "lost": false, "positions": [[0.01, -0.02, 0.95], "…16 in all"]},
//!     {"index": 1, "time_s": 0.0333, "lost": true, "positions": null}
//!   ]
//! }
//! ```
//!
//! - `fps`: the sequence's frame rate (frames per second of the recording), > 0.
//! - `tracker_fps` (optional, may be `null` or absent): how many frames per second the
//!   tracker processed when it wrote the file; evaluation reports it as `fps`.
//! - `source` (optional): free text naming what the track came from.
//! - `joints`: the 16 canonical names, each exactly once, in any order; `positions` rows
//!   follow this order (readers reorder into canonical order).
//! - `frames[k].index`: frame number in the sequence (unique; evaluation matches on it);
//!   `time_s`: seconds from the first frame; `lost`: the tracker lost the person;
//!   `positions`: 16 `[x, y, z]` rows, world metres (z up, floor z = 0), or `null` when
//!   lost or not output. All numbers finite (JSON has no NaN; writers refuse non-finite).
//!
//! A dataset's `truth.json` uses the same format (`lost: false` everywhere).

use crate::MocapError;
use crate::motion::Motion;
use nalgebra::Point3;
use serde_json::{Map, Value, json};
use std::path::Path;
use voxtrack_core::{CANONICAL_JOINT_COUNT, CanonicalJoint, JointPositions};

/// The `format` field's value.
pub const TRACK_FORMAT: &str = "voxtrack-track";
/// The version this crate reads and writes.
pub const TRACK_VERSION: u64 = 1;

/// One frame of a track.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackFrame {
    /// Frame number in the sequence.
    pub index: usize,
    /// Seconds from the first frame.
    pub time_s: f64,
    /// Whether the tracker marked this frame lost.
    pub lost: bool,
    /// Canonical joint positions (world metres), `None` when lost or not output.
    pub positions: Option<JointPositions>,
}

/// A sequence of canonical poses (a tracker's output or ground truth).
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    /// The sequence's frame rate.
    pub fps: f64,
    /// Frames per second the tracker processed, when it recorded it.
    pub tracker_fps: Option<f64>,
    /// Free text naming the origin.
    pub source: Option<String>,
    /// Frames, in file order.
    pub frames: Vec<TrackFrame>,
}

fn field_err(
    file: &str,
    frame: Option<usize>,
    field: impl Into<String>,
    message: impl Into<String>,
    value: Option<&Value>,
) -> MocapError {
    let value = match value {
        None => "missing".to_string(),
        Some(v) => {
            let text = v.to_string();
            if text.len() > 80 { format!("{}…", text.chars().take(80).collect::<String>()) } else { text }
        }
    };
    MocapError::TrackField {
        file: file.to_string(),
        frame,
        field: field.into(),
        message: message.into(),
        value,
    }
}

fn finite(
    file: &str,
    frame: Option<usize>,
    field: impl Fn() -> String,
    v: Option<&Value>,
) -> Result<f64, MocapError> {
    match v.and_then(Value::as_f64) {
        Some(x) if x.is_finite() => Ok(x),
        _ => Err(field_err(file, frame, field(), "must be a finite number", v)),
    }
}

impl Track {
    /// Ground truth from a motion clip: every frame, canonical positions, `lost: false`,
    /// `fps` from the clip, `source` its name.
    pub fn from_motion(motion: &Motion) -> Result<Self, MocapError> {
        let dt = motion.frame_time_secs();
        let frames = motion
            .canonical_track()?
            .into_iter()
            .enumerate()
            .map(|(index, positions)| TrackFrame {
                index,
                time_s: index as f64 * dt,
                lost: false,
                positions: Some(positions),
            })
            .collect();
        Ok(Self {
            fps: motion.fps(),
            tracker_fps: None,
            source: Some(motion.source_name().to_string()),
            frames,
        })
    }

    /// Reads a track file.
    pub fn read(path: impl AsRef<Path>) -> Result<Self, MocapError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path)
            .map_err(|source| MocapError::Io { path: path.to_path_buf(), source })?;
        Self::from_json_str(&text, &path.display().to_string())
    }

    /// Parses track JSON; `file` names the source in errors.
    pub fn from_json_str(text: &str, file: &str) -> Result<Self, MocapError> {
        let root: Value = serde_json::from_str(text).map_err(|e| MocapError::TrackJson {
            file: file.to_string(),
            line: e.line(),
            column: e.column(),
            message: e.to_string(),
        })?;
        let obj = root
            .as_object()
            .ok_or_else(|| field_err(file, None, "(root)", "must be an object", Some(&root)))?;
        match obj.get("format") {
            Some(Value::String(s)) if s == TRACK_FORMAT => {}
            other => {
                return Err(field_err(file, None, "format", format!("must be {TRACK_FORMAT:?}"), other));
            }
        }
        match obj.get("version").and_then(Value::as_u64) {
            Some(TRACK_VERSION) => {}
            _ => {
                return Err(field_err(
                    file,
                    None,
                    "version",
                    format!("must be {TRACK_VERSION}"),
                    obj.get("version"),
                ));
            }
        }
        let fps = finite(file, None, || "fps".into(), obj.get("fps"))?;
        if fps <= 0.0 {
            return Err(field_err(file, None, "fps", "must be positive", obj.get("fps")));
        }
        let tracker_fps = match obj.get("tracker_fps") {
            None | Some(Value::Null) => None,
            v => {
                let x = finite(file, None, || "tracker_fps".into(), v)?;
                if x <= 0.0 {
                    return Err(field_err(file, None, "tracker_fps", "must be positive", v));
                }
                Some(x)
            }
        };
        let source = match obj.get("source") {
            None | Some(Value::Null) => None,
            Some(Value::String(s)) => Some(s.clone()),
            v => return Err(field_err(file, None, "source", "must be a string", v)),
        };
        let order = joint_order(file, obj)?;
        let frames_v = obj
            .get("frames")
            .and_then(Value::as_array)
            .ok_or_else(|| field_err(file, None, "frames", "must be an array", obj.get("frames")))?;
        let mut frames = Vec::with_capacity(frames_v.len());
        let mut seen = std::collections::HashSet::with_capacity(frames_v.len());
        for (k, fv) in frames_v.iter().enumerate() {
            let frame = parse_frame(file, k, fv, &order)?;
            if !seen.insert(frame.index) {
                return Err(field_err(
                    file,
                    Some(k),
                    format!("frames[{k}].index"),
                    "repeats an earlier frame's index",
                    fv.get("index"),
                ));
            }
            frames.push(frame);
        }
        Ok(Self { fps, tracker_fps, source, frames })
    }

    /// The track as pretty-printed JSON. Errors when a number is not finite.
    pub fn to_json_string(&self) -> Result<String, MocapError> {
        let bad = |frame: Option<usize>, field: String, v: f64| MocapError::TrackField {
            file: "<writing>".into(),
            frame,
            field,
            message: "must be a finite number".into(),
            value: v.to_string(),
        };
        if !(self.fps.is_finite() && self.fps > 0.0) {
            return Err(bad(None, "fps".into(), self.fps));
        }
        if let Some(t) = self.tracker_fps.filter(|t| !(t.is_finite() && *t > 0.0)) {
            return Err(bad(None, "tracker_fps".into(), t));
        }
        let mut frames = Vec::with_capacity(self.frames.len());
        for (k, f) in self.frames.iter().enumerate() {
            if !f.time_s.is_finite() {
                return Err(bad(Some(k), format!("frames[{k}].time_s"), f.time_s));
            }
            let positions = match &f.positions {
                None => Value::Null,
                Some(p) => {
                    let mut rows = Vec::with_capacity(CANONICAL_JOINT_COUNT);
                    for (j, q) in p.positions.iter().enumerate() {
                        if let Some(v) = q.iter().find(|v| !v.is_finite()) {
                            return Err(bad(Some(k), format!("frames[{k}].positions[{j}]"), *v));
                        }
                        rows.push(json!([q.x, q.y, q.z]));
                    }
                    Value::Array(rows)
                }
            };
            frames.push(json!({
                "index": f.index,
                "time_s": f.time_s,
                "lost": f.lost,
                "positions": positions,
            }));
        }
        let mut root = Map::new();
        root.insert("format".into(), json!(TRACK_FORMAT));
        root.insert("version".into(), json!(TRACK_VERSION));
        root.insert("fps".into(), json!(self.fps));
        root.insert("tracker_fps".into(), json!(self.tracker_fps));
        if let Some(s) = &self.source {
            root.insert("source".into(), json!(s));
        }
        root.insert("joints".into(), json!(CanonicalJoint::ALL.map(CanonicalJoint::name)));
        root.insert("frames".into(), Value::Array(frames));
        serde_json::to_string_pretty(&Value::Object(root)).map_err(|e| MocapError::TrackJson {
            file: "<writing>".into(),
            line: e.line(),
            column: e.column(),
            message: e.to_string(),
        })
    }

    /// Writes [`Self::to_json_string`] to a file.
    pub fn write(&self, path: impl AsRef<Path>) -> Result<(), MocapError> {
        let path = path.as_ref();
        let text = self.to_json_string()?;
        std::fs::write(path, text).map_err(|source| MocapError::Io { path: path.to_path_buf(), source })
    }
}

/// Ground truth for a clip (same as [`Track::from_motion`]).
pub fn track_from_motion(motion: &Motion) -> Result<Track, MocapError> {
    Track::from_motion(motion)
}

/// For each `joints` entry in the file, its canonical index.
fn joint_order(file: &str, obj: &Map<String, Value>) -> Result<[usize; CANONICAL_JOINT_COUNT], MocapError> {
    let v = obj.get("joints");
    let names =
        v.and_then(Value::as_array).filter(|a| a.len() == CANONICAL_JOINT_COUNT).ok_or_else(|| {
            field_err(
                file,
                None,
                "joints",
                format!("must be an array of the {CANONICAL_JOINT_COUNT} canonical joint names"),
                v,
            )
        })?;
    let mut order = [0; CANONICAL_JOINT_COUNT];
    let mut used = [false; CANONICAL_JOINT_COUNT];
    for (k, n) in names.iter().enumerate() {
        let joint = n.as_str().and_then(|s| CanonicalJoint::from_name(s).ok()).ok_or_else(|| {
            field_err(file, None, format!("joints[{k}]"), "is not a canonical joint name", Some(n))
        })?;
        if used[joint.index()] {
            return Err(field_err(file, None, format!("joints[{k}]"), "repeats", Some(n)));
        }
        used[joint.index()] = true;
        order[k] = joint.index();
    }
    Ok(order)
}

fn parse_frame(
    file: &str,
    k: usize,
    fv: &Value,
    order: &[usize; CANONICAL_JOINT_COUNT],
) -> Result<TrackFrame, MocapError> {
    let f = Some(k);
    let obj = fv
        .as_object()
        .ok_or_else(|| field_err(file, f, format!("frames[{k}]"), "must be an object", Some(fv)))?;
    let index =
        obj.get("index").and_then(Value::as_u64).and_then(|i| usize::try_from(i).ok()).ok_or_else(|| {
            field_err(
                file,
                f,
                format!("frames[{k}].index"),
                "must be a non-negative integer",
                obj.get("index"),
            )
        })?;
    let time_s = finite(file, f, || format!("frames[{k}].time_s"), obj.get("time_s"))?;
    let lost = obj.get("lost").and_then(Value::as_bool).ok_or_else(|| {
        field_err(file, f, format!("frames[{k}].lost"), "must be true or false", obj.get("lost"))
    })?;
    let positions = match obj.get("positions") {
        None | Some(Value::Null) => None,
        Some(Value::Array(rows)) if rows.len() == CANONICAL_JOINT_COUNT => {
            let mut p = JointPositions::zeros();
            for (j, row) in rows.iter().enumerate() {
                let xyz = row.as_array().filter(|r| r.len() == 3).ok_or_else(|| {
                    field_err(file, f, format!("frames[{k}].positions[{j}]"), "must be [x, y, z]", Some(row))
                })?;
                let mut q = [0.0; 3];
                for (a, v) in xyz.iter().enumerate() {
                    q[a] = finite(file, f, || format!("frames[{k}].positions[{j}][{a}]"), Some(v))?;
                }
                p.positions[order[j]] = Point3::new(q[0], q[1], q[2]);
            }
            Some(p)
        }
        other => {
            return Err(field_err(
                file,
                f,
                format!("frames[{k}].positions"),
                format!("must be null or {CANONICAL_JOINT_COUNT} rows of [x, y, z]"),
                other,
            ));
        }
    };
    Ok(TrackFrame { index, time_s, lost, positions })
}
