//! What every writer shares: the output with its name, positioned writes, frame checks.

use crate::ExportError;
use std::fs::File;
use std::io::{Seek, SeekFrom, Write};
use std::path::Path;
use voxtrack_core::{CanonicalJoint, JointPositions};

/// One frame handed to the writers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExportFrame {
    /// Frame number in the sequence (increasing from one written frame to the next).
    pub index: usize,
    /// Seconds from the sequence's first frame.
    pub time_s: f64,
    /// The tracker lost the person in this frame.
    pub lost: bool,
    /// Canonical joints (world metres, z up), `None` when lost.
    pub joints: Option<JointPositions>,
}

impl ExportFrame {
    /// The joints to write: `None` when lost or absent.
    pub fn tracked_joints(&self) -> Option<&JointPositions> {
        if self.lost { None } else { self.joints.as_ref() }
    }
}

/// A seekable output with the name that errors carry.
#[derive(Debug)]
pub(crate) struct Target<W> {
    pub(crate) inner: W,
    pub(crate) name: String,
}

impl<W: Write + Seek> Target<W> {
    pub(crate) fn new(inner: W, name: impl Into<String>) -> Self {
        Self { inner, name: name.into() }
    }

    /// Writes `bytes` at byte `pos` in one `write_all` and flushes.
    pub(crate) fn write_at(&mut self, pos: u64, bytes: &[u8], action: &str) -> Result<(), ExportError> {
        let name = &self.name;
        self.inner.seek(SeekFrom::Start(pos)).map_err(|e| ExportError::io(name, action, e))?;
        self.inner.write_all(bytes).map_err(|e| ExportError::io(name, action, e))?;
        self.inner.flush().map_err(|e| ExportError::io(name, action, e))
    }
}

/// Creates (truncating) a file for a writer; the error names the path.
pub(crate) fn create_file(path: &Path) -> Result<File, ExportError> {
    File::create(path).map_err(|e| ExportError::io(&path.display().to_string(), "creating", e))
}

/// Checks the frame order and that every number to be written is finite.
pub(crate) fn check_frame(
    file: &str,
    previous: Option<usize>,
    frame: &ExportFrame,
) -> Result<(), ExportError> {
    if let Some(previous) = previous.filter(|&p| frame.index <= p) {
        return Err(ExportError::FrameOrder { file: file.to_string(), index: frame.index, previous });
    }
    if !frame.time_s.is_finite() {
        return Err(ExportError::NonFinite {
            file: file.to_string(),
            frame: frame.index,
            field: "time_s".into(),
            value: frame.time_s,
        });
    }
    if let Some(joints) = frame.tracked_joints() {
        for (joint, p) in CanonicalJoint::ALL.iter().zip(&joints.positions) {
            for (axis, v) in ["x", "y", "z"].iter().zip(p.iter()) {
                if !v.is_finite() {
                    return Err(ExportError::NonFinite {
                        file: file.to_string(),
                        frame: frame.index,
                        field: format!("{}.{axis}", joint.name()),
                        value: *v,
                    });
                }
            }
        }
    }
    Ok(())
}

/// Checks a frame rate.
pub(crate) fn check_fps(file: &str, fps: f64) -> Result<(), ExportError> {
    if fps.is_finite() && fps > 0.0 {
        Ok(())
    } else {
        Err(ExportError::InvalidSetting {
            file: file.to_string(),
            field: "fps",
            value: fps.to_string(),
            requirement: "must be positive and finite",
        })
    }
}
