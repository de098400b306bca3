//! [`check_outputs`]: re-reads a run directory's files with independent readers.
//!
//! `track.json` with [`voxtrack_mocap::Track::read`] (the reader of `voxtrack eval`), the
//! BVH with [`voxtrack_mocap::Motion`] (its own parser and forward kinematics, canonical
//! joints by [`crate::BVH_CANONICAL_RULES`]), the CSV and TRC as text, the C3D with
//! [`crate::read_c3d`]. Each file's positions are compared with `track.json`'s.

use crate::ExportError;
use crate::bvh::BVH_CANONICAL_RULES;
use crate::c3d::{C3D_MM_PER_M, read_c3d};
use crate::outputs::{JOINTS_CSV, TRACK_BVH, TRACK_C3D, TRACK_JSON, TRACK_TRC};
use std::path::{Path, PathBuf};
use voxtrack_core::{CANONICAL_JOINT_COUNT, JointPositions};
use voxtrack_mocap::{CanonicalMap, Motion, MotionOptions, Track};

/// One file that read back.
#[derive(Debug, Clone, PartialEq)]
pub struct FileCheck {
    /// The file.
    pub path: PathBuf,
    /// Frames it holds.
    pub frames: usize,
    /// Largest distance (metres) between its joints and `track.json`'s over the tracked
    /// frames both hold (`None` for `track.json` itself, or when no frame was tracked).
    pub max_error_m: Option<f64>,
}

/// What [`check_outputs`] found.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CheckReport {
    /// The files present, in the order json, csv, trc, c3d, bvh.
    pub files: Vec<FileCheck>,
}

impl CheckReport {
    /// The fewest and most frames over the files.
    pub fn frame_range(&self) -> Option<(usize, usize)> {
        let min = self.files.iter().map(|f| f.frames).min()?;
        let max = self.files.iter().map(|f| f.frames).max()?;
        Some((min, max))
    }
}

fn reread(path: &Path, message: impl ToString) -> ExportError {
    ExportError::Reread { file: path.display().to_string(), message: message.to_string() }
}

fn read_text(path: &Path) -> Result<String, ExportError> {
    std::fs::read_to_string(path).map_err(|e| ExportError::io(&path.display().to_string(), "reading", e))
}

/// Parses one text number field; empty gives `None`.
fn field(path: &Path, line: usize, text: &str) -> Result<Option<f64>, ExportError> {
    if text.trim().is_empty() {
        return Ok(None);
    }
    text.trim()
        .parse::<f64>()
        .map(Some)
        .map_err(|_| reread(path, format!("line {line}: {text:?} is not a number")))
}

/// Max distance over the tracked frames both sequences hold.
fn max_error(
    reference: &[Option<JointPositions>],
    got: &[Option<[[f64; 3]; CANONICAL_JOINT_COUNT]>],
) -> Option<f64> {
    let mut worst: Option<f64> = None;
    for (r, g) in reference.iter().zip(got) {
        if let (Some(r), Some(g)) = (r, g) {
            for (p, q) in r.positions.iter().zip(g) {
                let d = ((p.x - q[0]).powi(2) + (p.y - q[1]).powi(2) + (p.z - q[2]).powi(2)).sqrt();
                worst = Some(worst.map_or(d, |w| w.max(d)));
            }
        }
    }
    worst
}

/// Re-reads every motion file present in `dir` (`track.json` must be there) and compares
/// each with `track.json`.
pub fn check_outputs(dir: &Path) -> Result<CheckReport, ExportError> {
    let json_path = dir.join(TRACK_JSON);
    let track = Track::read(&json_path).map_err(|e| reread(&json_path, e))?;
    let reference: Vec<Option<JointPositions>> =
        track.frames.iter().map(|f| if f.lost { None } else { f.positions }).collect();
    let mut report = CheckReport::default();
    report.files.push(FileCheck { path: json_path, frames: track.frames.len(), max_error_m: None });

    let csv_path = dir.join(JOINTS_CSV);
    if csv_path.exists() {
        let text = read_text(&csv_path)?;
        let labelled =
            text.lines().next().is_some_and(|h| h.rsplit(',').next() == Some(crate::csv::LABEL_COLUMN));
        let fields = 3 + 3 * CANONICAL_JOINT_COUNT + usize::from(labelled);
        let mut rows = Vec::new();
        for (no, line) in text.lines().enumerate().skip(1) {
            let cells: Vec<&str> = line.split(',').collect();
            if cells.len() != fields {
                return Err(reread(&csv_path, format!("line {}: {} fields", no + 1, cells.len())));
            }
            rows.push(xyz_rows(&csv_path, no + 1, &cells[3..3 + 3 * CANONICAL_JOINT_COUNT], |p| p)?);
        }
        let max_error_m = max_error(&reference, &rows);
        report.files.push(FileCheck { path: csv_path, frames: rows.len(), max_error_m });
    }

    let trc_path = dir.join(TRACK_TRC);
    if trc_path.exists() {
        let text = read_text(&trc_path)?;
        let lines: Vec<&str> = text.lines().collect();
        let header: Vec<&str> = lines.get(2).map(|l| l.split('\t').collect()).unwrap_or_default();
        let declared = header
            .get(2)
            .and_then(|t| t.parse::<usize>().ok())
            .ok_or_else(|| reread(&trc_path, "line 3: no NumFrames"))?;
        let data: Vec<(usize, &str)> = lines
            .iter()
            .enumerate()
            .skip(5)
            .filter(|(_, l)| !l.trim().is_empty())
            .map(|(i, l)| (i + 1, *l))
            .collect();
        if data.len() != declared {
            return Err(reread(&trc_path, format!("NumFrames {declared}, {} rows", data.len())));
        }
        let mut rows = Vec::new();
        for (no, line) in data {
            let cells: Vec<&str> = line.split('\t').collect();
            if cells.len() != 2 + 3 * CANONICAL_JOINT_COUNT {
                return Err(reread(&trc_path, format!("line {no}: {} fields", cells.len())));
            }
            // TRC is (x, z, −y) of the world: back to world.
            rows.push(xyz_rows(&trc_path, no, &cells[2..], |p| [p[0], -p[2], p[1]])?);
        }
        let max_error_m = max_error(&reference, &rows);
        report.files.push(FileCheck { path: trc_path, frames: declared, max_error_m });
    }

    let c3d_path = dir.join(TRACK_C3D);
    if c3d_path.exists() {
        let bytes = std::fs::read(&c3d_path)
            .map_err(|e| ExportError::io(&c3d_path.display().to_string(), "reading", e))?;
        let data = read_c3d(&bytes, &c3d_path.display().to_string())?;
        let rows: Vec<Option<[[f64; 3]; CANONICAL_JOINT_COUNT]>> = data
            .frames
            .iter()
            .map(|f| {
                let mut out = [[0.0; 3]; CANONICAL_JOINT_COUNT];
                for (slot, p) in out.iter_mut().zip(f) {
                    let p = (*p)?;
                    *slot = p.map(|v| f64::from(v) / C3D_MM_PER_M);
                }
                (f.len() == CANONICAL_JOINT_COUNT).then_some(out)
            })
            .collect();
        let max_error_m = max_error(&reference, &rows);
        report.files.push(FileCheck { path: c3d_path, frames: data.frames.len(), max_error_m });
    }

    let bvh_path = dir.join(TRACK_BVH);
    if bvh_path.exists() {
        let mut motion = Motion::from_bvh_file_with(&bvh_path, &MotionOptions::default())
            .map_err(|e| reread(&bvh_path, e))?;
        let map = CanonicalMap::from_rules(&BVH_CANONICAL_RULES, motion.joints())
            .map_err(|e| reread(&bvh_path, e))?;
        motion.set_canonical_map(map).map_err(|e| reread(&bvh_path, e))?;
        let mut rows = Vec::with_capacity(motion.frame_count());
        for k in 0..motion.frame_count() {
            let p = motion.canonical_positions(k).map_err(|e| reread(&bvh_path, e))?;
            rows.push(Some(p.positions.map(|q| [q.x, q.y, q.z])));
        }
        let max_error_m = max_error(&reference, &rows);
        report.files.push(FileCheck { path: bvh_path, frames: motion.frame_count(), max_error_m });
    }
    Ok(report)
}

/// 16 × (x, y, z) from text cells, mapped to world by `to_world`; all empty gives `None`.
fn xyz_rows(
    path: &Path,
    line: usize,
    cells: &[&str],
    to_world: impl Fn([f64; 3]) -> [f64; 3],
) -> Result<Option<[[f64; 3]; CANONICAL_JOINT_COUNT]>, ExportError> {
    let values = cells.iter().map(|c| field(path, line, c)).collect::<Result<Vec<_>, _>>()?;
    if values.iter().all(Option::is_none) {
        return Ok(None);
    }
    let mut out = [[0.0; 3]; CANONICAL_JOINT_COUNT];
    for (k, slot) in out.iter_mut().enumerate() {
        let mut p = [0.0; 3];
        for (a, v) in p.iter_mut().enumerate() {
            *v = values[3 * k + a]
                .ok_or_else(|| reread(path, format!("line {line}: joint {k} is part empty")))?;
        }
        *slot = to_world(p);
    }
    Ok(Some(out))
}
