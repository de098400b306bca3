//! Skeleton motion out: BVH, JSON, CSV, TRC (OpenSim) and C3D writers that stay valid after
//! every frame.
//!
//! # Entry points
//! - [`MotionOutputs::create`] opens every selected file in a directory
//!   (`track.json`, `joints.csv`, `track.trc`, `track.c3d`, `track.bvh`);
//!   [`MotionOutputs::write_frame`] writes one frame to all of them.
//! - One writer per format, each generic over `std::io::Write + Seek` (a `File`, or a
//!   `Cursor<Vec<u8>>` in tests) with a `create(path, …)` shortcut for files:
//!   [`TrackJsonWriter`], [`CsvWriter`], [`TrcWriter`], [`C3dWriter`], [`BvhWriter`].
//! - [`check_outputs`] re-reads a run directory with independent readers and compares
//!   every file with `track.json` (`cargo run -p voxtrack-export --bin export-check -- DIR`).
//! - [`read_c3d`]: a small reader for the C3D files we write (the tests re-read with it;
//!   `scripts/check_c3d.py` re-reads with the Python `c3d` and `ezc3d` packages).
//!
//! # Conventions
//! | file | axes | units | lost frames |
//! |---|---|---|---|
//! | `track.json` (`voxtrack-track`, what `voxtrack eval` reads) | world, z up | metres | `"positions": null` |
//! | `joints.csv` | world, z up | metres, 6 decimals | empty fields |
//! | `track.trc` (OpenSim) | y up: `(x, z, −y)` | metres (`Units = m`), 6 decimals | empty fields |
//! | `track.c3d` | world, z up | millimetres, f32 | residual −1 |
//! | `track.bvh` (Blender) | y up: `(x, z, −y)`, rest pose facing +z | metres, degrees | last pose held |
//!
//! World is the tracker's: right-handed, metres, z up, floor at z = 0. Frame numbers in
//! the JSON and CSV are the sequence's (from 0); TRC's `Frame#` is that plus one.
//! See each module for its layout and [`bvh`] for how the hierarchy and channels are made.
//!
//! # Valid after every frame
//! Every writer writes a frame before it updates any count that covers it, each piece in
//! one `write` call at a known offset, and flushes: a run that stops anywhere (Ctrl-C,
//! a crash, `kill -9`) leaves files that read back with every completed frame. Frame
//! counts sit in fixed-width fields rewritten in place (BVH `Frames:`, TRC `NumFrames`,
//! C3D header and `POINT:FRAMES`); the JSON file's closing brackets are rewritten after
//! each frame with the frame, in one write. The one window: between a BVH or TRC motion
//! line and its count update (two writes, microseconds apart) the file holds one line
//! more than it declares (see [`bvh`]). Not covered: Linux may cut a `write` short when a
//! SIGKILL arrives while it copies across a page boundary (one frame's write is about
//! 1 KB), and nothing here survives a power cut (no `fsync`).

//! # Example
//! ```
//! use voxtrack_core::JointPositions;
//! use voxtrack_export::{ExportFrame, MotionOutputs, OutputConfig, check_outputs};
//! let dir = std::env::temp_dir().join(format!("voxtrack-export-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir)?;
//! let mut outputs = MotionOutputs::create(&dir, &OutputConfig::all(30.0))?;
//! for index in 0..3 {
//!     let joints = Some(JointPositions::zeros());
//!     let frame = ExportFrame { index, time_s: index as f64 / 30.0, lost: index == 1, joints };
//!     // With the tracker's model and pose as the second argument the BVH is written too.
//!     outputs.write_frame(&frame, None)?;
//! }
//! let report = check_outputs(&dir)?; // every file re-read and compared with track.json
//! assert_eq!(report.frame_range(), Some((3, 3)));
//! # std::fs::remove_dir_all(&dir).ok();
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod check;
mod error;
mod outputs;
mod target;

pub mod bvh;
pub mod c3d;
pub mod csv;
pub mod json;
pub mod trc;

pub use bvh::{BVH_CANONICAL_RULES, BvhFrameReport, BvhWriter};
pub use c3d::{C3dData, C3dWriter, read_c3d};
pub use check::{CheckReport, FileCheck, check_outputs};
pub use csv::CsvWriter;
pub use error::ExportError;
pub use json::TrackJsonWriter;
pub use outputs::{
    JOINTS_CSV, MotionOutputs, OutputConfig, OutputSummary, TRACK_BVH, TRACK_C3D, TRACK_JSON, TRACK_TRC,
};
pub use target::ExportFrame;
pub use trc::TrcWriter;
