//! `joints.csv`: one row per frame, the 16 canonical joints in world metres (z up).
//!
//! ```text
//! index,time_s,lost,pelvis_x,pelvis_y,pelvis_z,spine_x,…,r_ankle_z
//! 0,0.000000,0,0.012345,-0.020000,0.950000,…
//! 1,0.033333,1,,,,…
//! ```
//! Coordinates have 6 decimals (micrometres); a lost frame has empty coordinate fields.
//! With a movement model ([`CsvWriter::with_label_column`]) a last column `label` holds the
//! recognizer's online label of the frame (empty before it has one; labels are class names
//! such as `wave-left-hand`, which hold no comma or quote).
//! Each row is written with one write, so the file is valid after every frame.

use crate::ExportError;
use crate::target::{ExportFrame, Target, check_frame, create_file};
use std::fmt::Write as _;
use std::fs::File;
use std::io::{Seek, Write};
use std::path::Path;
use voxtrack_core::CanonicalJoint;

/// Name of the optional last column holding the movement label.
pub const LABEL_COLUMN: &str = "label";

/// Decimals of every number in the file.
pub const CSV_DECIMALS: usize = 6;

/// Writes the joints CSV one row per frame.
#[derive(Debug)]
pub struct CsvWriter<W: Write + Seek> {
    target: Target<W>,
    label_column: bool,
    end: u64,
    frames: usize,
    last_index: Option<usize>,
}

impl CsvWriter<File> {
    /// Creates `path` and writes the header row.
    pub fn create(path: &Path) -> Result<Self, ExportError> {
        Self::create_with_label_column(path, false)
    }

    /// Creates `path` and writes the header row, with a `label` column when `label_column`.
    pub fn create_with_label_column(path: &Path, label_column: bool) -> Result<Self, ExportError> {
        let file = create_file(path)?;
        Self::with_label_column(file, path.display().to_string(), label_column)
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
        Self::with_label_column(inner, name, false)
    }

    /// As [`CsvWriter::new`], with a last column `label` when `label_column`.
    pub fn with_label_column(
        inner: W,
        name: impl Into<String>,
        label_column: bool,
    ) -> Result<Self, ExportError> {
        let mut target = Target::new(inner, name);
        let mut columns = csv_columns();
        if label_column {
            columns.push(LABEL_COLUMN.to_string());
        }
        let header = format!("{}\n", columns.join(","));
        target.write_at(0, header.as_bytes(), "writing the header")?;
        Ok(Self { target, label_column, end: header.len() as u64, frames: 0, last_index: None })
    }

    /// Appends one row (an empty label when the file has a label column).
    pub fn write_frame(&mut self, frame: &ExportFrame) -> Result<(), ExportError> {
        self.write_labelled_frame(frame, None)
    }

    /// Appends one row with its movement label (ignored without a label column; a label
    /// with a comma, quote or line break is written empty rather than break the row).
    pub fn write_labelled_frame(
        &mut self,
        frame: &ExportFrame,
        label: Option<&str>,
    ) -> Result<(), ExportError> {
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
        if self.label_column {
            row.push(',');
            if let Some(label) = label.filter(|l| !l.contains([',', '"', '\n', '\r'])) {
                row.push_str(label);
            }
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
