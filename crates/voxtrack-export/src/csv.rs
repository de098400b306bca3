//! `joints.csv`: one row per frame, the 16 canonical joints in world metres (z up).
//!
//! ```text
//! index,time_s,lost,pelvis_x,pelvis_y,pelvis_z,spine_x,…,r_ankle_z
//! 0,0.000000,0,0.012345,-0.020000,0.950000,…
//! 1,0.033333,1,,,,…
//! ```
//! Coordinates have 6 decimals (micrometres); a lost frame has empty coordinate fields.
//! Each row is written with one write, so the file is valid after every frame.

use crate::ExportError;
use crate::target::{ExportFrame, Target, check_frame, create_file};
use std::fmt::Write as _;
use std::fs::File;
use std::io::{Seek, Write};
use std::path::Path;
use voxtrack_core::CanonicalJoint;

/// Decimals of every number in the file.
pub const CSV_DECIMALS: usize = 6;

/// Writes the joints CSV one row per frame.
#[derive(Debug)]
pub struct CsvWriter<W: Write + Seek> {
    target: Target<W>,
    end: u64,
    frames: usize,
    last_index: Option<usize>,
}

impl CsvWriter<File> {
    /// Creates `path` and writes the header row.
    pub fn create(path: &Path) -> Result<Self, ExportError> {
        let file = create_file(path)?;
        Self::new(file, path.display().to_string())
    }
}

/// The header row's column names.
pub fn csv_columns() -> Vec<String> {
    let mut columns = vec!["index".to_string(), "time_s".to_string(), "lost".to_string()];
    for joint in CanonicalJoint::ALL {
        for axis in ["x", "y", "z"] {
            columns.push(format!("{}_{axis}", joint.name()));
        }
    }
    columns
}

impl<W: Write + Seek> CsvWriter<W> {
    /// Writes the header row to `inner` (positioned at its start); `name` names it in errors.
    pub fn new(inner: W, name: impl Into<String>) -> Result<Self, ExportError> {
        let mut target = Target::new(inner, name);
        let header = format!("{}\n", csv_columns().join(","));
        target.write_at(0, header.as_bytes(), "writing the header")?;
        Ok(Self { target, end: header.len() as u64, frames: 0, last_index: None })
    }

    /// Appends one row.
    pub fn write_frame(&mut self, frame: &ExportFrame) -> Result<(), ExportError> {
        check_frame(&self.target.name, self.last_index, frame)?;
        let mut row = format!("{},{:.*},{}", frame.index, CSV_DECIMALS, frame.time_s, u8::from(frame.lost));
        match frame.tracked_joints() {
            Some(p) => {
                for q in &p.positions {
                    for v in q.iter() {
                        // Writing to a String cannot fail.
                        let _ = write!(row, ",{v:.CSV_DECIMALS$}");
                    }
                }
            }
            None => row.push_str(&",".repeat(3 * p_count())),
        }
        row.push('\n');
        self.target.write_at(self.end, row.as_bytes(), &format!("writing frame {}", frame.index))?;
        self.end += row.len() as u64;
        self.frames += 1;
        self.last_index = Some(frame.index);
        Ok(())
    }

    /// Rows written (frames).
    pub fn frame_count(&self) -> usize {
        self.frames
    }

    /// The output back.
    pub fn into_inner(self) -> W {
        self.target.inner
    }
}

fn p_count() -> usize {
    voxtrack_core::CANONICAL_JOINT_COUNT
}
