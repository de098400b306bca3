//! `track.json`: the `voxtrack-track` format of [`voxtrack_mocap::track`], written frame by frame.
//!
//! The file is the same format `voxtrack eval` reads (world metres, z up; lost frames have
//! `"positions": null`). It is valid JSON after every frame: the closing brackets and the
//! `tracker_fps` field sit in a fixed-length tail after the last frame, and each frame is
//! written over the old tail together with a new one, in a single write. So a run stopped
//! at any point (even killed) leaves a file that parses, holding every completed frame.

use crate::ExportError;
use crate::target::{ExportFrame, Target, check_fps, check_frame, create_file};
use serde_json::{Value, json};
use std::fs::File;
use std::io::{Seek, Write};
use std::path::Path;
use voxtrack_core::CanonicalJoint;
use voxtrack_mocap::track::{TRACK_FORMAT, TRACK_VERSION};

/// Width the `tracker_fps` value is padded to, so the tail never shrinks.
const TRACKER_FPS_WIDTH: usize = 24;

/// Writes a `voxtrack-track` JSON file one frame at a time.
#[derive(Debug)]
pub struct TrackJsonWriter<W: Write + Seek> {
    target: Target<W>,
    /// Where the tail (`\n  ],\n  "tracker_fps": …\n}\n`) starts.
    tail_pos: u64,
    tracker_fps: Option<f64>,
    frames: usize,
    last_index: Option<usize>,
}

impl TrackJsonWriter<File> {
    /// Creates `path` and writes the header.
    pub fn create(path: &Path, fps: f64, source: Option<&str>) -> Result<Self, ExportError> {
        let file = create_file(path)?;
        Self::new(file, path.display().to_string(), fps, source)
    }
}

impl<W: Write + Seek> TrackJsonWriter<W> {
    /// Writes the header (with no frames) to `inner`, positioned at its start; `name`
    /// names it in errors.
    pub fn new(
        inner: W,
        name: impl Into<String>,
        fps: f64,
        source: Option<&str>,
    ) -> Result<Self, ExportError> {
        let mut target = Target::new(inner, name);
        check_fps(&target.name, fps)?;
        let mut head = String::new();
        head.push_str("{\n");
        head.push_str(&format!("  \"format\": {},\n", json!(TRACK_FORMAT)));
        head.push_str(&format!("  \"version\": {TRACK_VERSION},\n"));
        head.push_str(&format!("  \"fps\": {},\n", json!(fps)));
        if let Some(source) = source {
            head.push_str(&format!("  \"source\": {},\n", json!(source)));
        }
        head.push_str(&format!("  \"joints\": {},\n", json!(CanonicalJoint::ALL.map(CanonicalJoint::name))));
        head.push_str("  \"frames\": [");
        let tail_pos = head.len() as u64;
        head.push_str(&tail(None));
        target.write_at(0, head.as_bytes(), "writing the header")?;
        Ok(Self { target, tail_pos, tracker_fps: None, frames: 0, last_index: None })
    }

    /// Appends one frame (and rewrites the tail after it).
    pub fn write_frame(&mut self, frame: &ExportFrame) -> Result<(), ExportError> {
        self.write_labelled_frame(frame, None)
    }

    /// Appends one frame with the movement label the recognizer gave it (a `"label"` field
    /// after `"positions"`, `null` when it had none yet; no field when `label` is `None`).
    pub fn write_labelled_frame(
        &mut self,
        frame: &ExportFrame,
        label: Option<Option<&str>>,
    ) -> Result<(), ExportError> {
        check_frame(&self.target.name, self.last_index, frame)?;
        let positions = match frame.tracked_joints() {
            None => Value::Null,
            Some(p) => Value::Array(p.positions.iter().map(|q| json!([q.x, q.y, q.z])).collect()),
        };
        let mut row =
            json!({"index": frame.index, "time_s": frame.time_s, "lost": frame.lost, "positions": positions});
        if let (Some(label), Some(object)) = (label, row.as_object_mut()) {
            object.insert("label".into(), label.map_or(Value::Null, |l| Value::String(l.to_owned())));
        }
        let mut text = String::from(if self.frames == 0 { "\n    " } else { ",\n    " });
        text.push_str(&row.to_string());
        let next_tail = self.tail_pos + text.len() as u64;
        text.push_str(&tail(self.tracker_fps));
        self.target.write_at(self.tail_pos, text.as_bytes(), &format!("writing frame {}", frame.index))?;
        self.tail_pos = next_tail;
        self.frames += 1;
        self.last_index = Some(frame.index);
        Ok(())
    }

    /// Sets `tracker_fps` (frames per second the tracker processed; `None` writes `null`);
    /// a value that is not positive and finite is written as `null`.
    pub fn set_tracker_fps(&mut self, tracker_fps: Option<f64>) -> Result<(), ExportError> {
        self.tracker_fps = tracker_fps.filter(|v| v.is_finite() && *v > 0.0);
        let text = tail(self.tracker_fps);
        self.target.write_at(self.tail_pos, text.as_bytes(), "writing tracker_fps")
    }

    /// Frames written.
    pub fn frame_count(&self) -> usize {
        self.frames
    }

    /// The output back.
    pub fn into_inner(self) -> W {
        self.target.inner
    }
}

/// The fixed-length tail: closes `frames`, then `tracker_fps`, then the object.
fn tail(tracker_fps: Option<f64>) -> String {
    let mut value = match tracker_fps {
        Some(v) => json!(v).to_string(),
        None => "null".to_string(),
    };
    if value.len() > TRACKER_FPS_WIDTH {
        value = "null".to_string();
    }
    format!("\n  ],\n  \"tracker_fps\": {value:<TRACKER_FPS_WIDTH$}\n}}\n")
}
