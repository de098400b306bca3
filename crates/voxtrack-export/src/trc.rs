//! `track.trc`: OpenSim's marker file (tab-separated text), one marker per canonical joint.
//!
//! Conventions: metres (`Units` = `m`), **y up** as OpenSim expects. A world point
//! `(x, y, z)` (z up) is written as `(x, z, −y)` (a rotation of −90° about x, the same
//! axes as the BVH file). `Frame#` is the sequence frame number plus one (TRC counts from
//! 1), `Time` is seconds from the first frame. A lost frame has empty marker fields, which
//! OpenSim reads as missing (NaN). Numbers have 6 decimals.
//!
//! Fields are tab-separated (→ below):
//! ```text
//! PathFileType→4→(X/Y/Z)→track.trc
//! DataRate→CameraRate→NumFrames→NumMarkers→Units→OrigDataRate→OrigDataStartFrame→OrigNumFrames
//! 30.000000→30.000000→000000042→16→m→30.000000→1→000000042
//! Frame#→Time→pelvis→→→spine→→→…
//! →→X1→Y1→Z1→X2→Y2→Z2→…
//!
//! 1→0.000000→0.012345→0.950000→0.020000→…
//! ```
//! `NumFrames` and `OrigNumFrames` are zero-padded to [`TRC_COUNT_DIGITS`] digits and
//! rewritten in place after each frame (after the frame's row), so the file is valid after
//! every frame.

use crate::ExportError;
use crate::target::{ExportFrame, Target, check_fps, check_frame, create_file};
use std::fmt::Write as _;
use std::fs::File;
use std::io::{Seek, Write};
use std::path::Path;
use voxtrack_core::{CANONICAL_JOINT_COUNT, CanonicalJoint};

/// Digits of the zero-padded frame counts in the header.
pub const TRC_COUNT_DIGITS: usize = 9;
/// Decimals of every number in the file.
pub const TRC_DECIMALS: usize = 6;
/// The most frames the header's counts can hold.
pub const TRC_MAX_FRAMES: usize = 999_999_999;

/// A world point (metres, z up) in TRC axes (y up): `(x, z, −y)`.
pub fn trc_from_world(p: &nalgebra::Point3<f64>) -> [f64; 3] {
    [p.x, p.z, -p.y]
}

/// Writes a TRC file one frame at a time.
#[derive(Debug)]
pub struct TrcWriter<W: Write + Seek> {
    target: Target<W>,
    fps: f64,
    /// Byte offsets of the NumFrames and OrigNumFrames fields.
    count_pos: [u64; 2],
    end: u64,
    frames: usize,
    last_index: Option<usize>,
}

impl TrcWriter<File> {
    /// Creates `path` and writes the header (`PathFileType` names the file).
    pub fn create(path: &Path, fps: f64) -> Result<Self, ExportError> {
        let file = create_file(path)?;
        let file_name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        Self::new(file, path.display().to_string(), &file_name, fps)
    }
}

impl<W: Write + Seek> TrcWriter<W> {
    /// Writes the header to `inner` (positioned at its start); `name` names it in errors,
    /// `file_name` goes into the `PathFileType` line.
    pub fn new(inner: W, name: impl Into<String>, file_name: &str, fps: f64) -> Result<Self, ExportError> {
        let mut target = Target::new(inner, name);
        check_fps(&target.name, fps)?;
        let mut head = format!("PathFileType\t4\t(X/Y/Z)\t{file_name}\n");
        head.push_str(
            "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n",
        );
        let rate = format!("{fps:.TRC_DECIMALS$}");
        head.push_str(&format!("{rate}\t{rate}\t"));
        let first = head.len() as u64;
        head.push_str(&format!("{}\t{CANONICAL_JOINT_COUNT}\tm\t{rate}\t1\t", count_text(0)));
        let second = head.len() as u64;
        head.push_str(&count_text(0));
        head.push_str("\nFrame#\tTime");
        for joint in CanonicalJoint::ALL {
            head.push_str(&format!("\t{}\t\t", joint.name()));
        }
        head.push_str("\n\t");
        for k in 1..=CANONICAL_JOINT_COUNT {
            head.push_str(&format!("\tX{k}\tY{k}\tZ{k}"));
        }
        head.push_str("\n\n");
        target.write_at(0, head.as_bytes(), "writing the header")?;
        Ok(Self {
            target,
            fps,
            count_pos: [first, second],
            end: head.len() as u64,
            frames: 0,
            last_index: None,
        })
    }

    /// Appends one row, then rewrites the frame counts.
    pub fn write_frame(&mut self, frame: &ExportFrame) -> Result<(), ExportError> {
        check_frame(&self.target.name, self.last_index, frame)?;
        if self.frames >= TRC_MAX_FRAMES {
            return Err(ExportError::TooManyFrames {
                file: self.target.name.clone(),
                format: "TRC",
                max: TRC_MAX_FRAMES,
                index: frame.index,
            });
        }
        let mut row = format!("{}\t{:.*}", frame.index + 1, TRC_DECIMALS, frame.time_s);
        for k in 0..CANONICAL_JOINT_COUNT {
            match frame.tracked_joints() {
                Some(p) => {
                    for v in trc_from_world(&p.positions[k]) {
                        let _ = write!(row, "\t{v:.TRC_DECIMALS$}");
                    }
                }
                None => row.push_str("\t\t\t"),
            }
        }
        row.push('\n');
        let action = format!("writing frame {}", frame.index);
        self.target.write_at(self.end, row.as_bytes(), &action)?;
        self.end += row.len() as u64;
        self.frames += 1;
        self.last_index = Some(frame.index);
        let count = count_text(self.frames);
        for pos in self.count_pos {
            self.target.write_at(pos, count.as_bytes(), &action)?;
        }
        Ok(())
    }

    /// The frame rate in the header.
    pub fn fps(&self) -> f64 {
        self.fps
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

fn count_text(n: usize) -> String {
    format!("{n:0TRC_COUNT_DIGITS$}")
}
