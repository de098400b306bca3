//! [`MotionOutputs`]: every motion file of a run in one directory, written frame by frame.

use crate::ExportError;
use crate::bvh::BvhWriter;
use crate::c3d::C3dWriter;
use crate::csv::CsvWriter;
use crate::json::TrackJsonWriter;
use crate::target::ExportFrame;
use crate::trc::TrcWriter;
use std::fs::File;
use std::path::{Path, PathBuf};
use voxtrack_body::Skeleton;

/// The track JSON's file name (what `voxtrack eval --track DIR` reads).
pub const TRACK_JSON: &str = "track.json";
/// The joints CSV's file name.
pub const JOINTS_CSV: &str = "joints.csv";
/// The TRC file's name.
pub const TRACK_TRC: &str = "track.trc";
/// The C3D file's name.
pub const TRACK_C3D: &str = "track.c3d";
/// The BVH file's name.
pub const TRACK_BVH: &str = "track.bvh";

/// Which files to write, and the sequence's details.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputConfig {
    /// The sequence's frame rate (frames per second; `track.json`'s `fps`).
    pub fps: f64,
    /// Every how many sequence frames one is written (`voxtrack track --every K`): the
    /// BVH, TRC and C3D, which have no frame numbers, play at `fps / frame_step`.
    pub frame_step: usize,
    /// Free text naming the input (goes into `track.json`).
    pub source: Option<String>,
    /// Write `track.json`.
    pub json: bool,
    /// Write `joints.csv`.
    pub csv: bool,
    /// Write `track.trc`.
    pub trc: bool,
    /// Write `track.c3d`.
    pub c3d: bool,
    /// Write `track.bvh` (created at the first tracked frame: its hierarchy needs the model).
    pub bvh: bool,
}

impl OutputConfig {
    /// Every format, at `fps`.
    pub fn all(fps: f64) -> Self {
        Self { fps, frame_step: 1, source: None, json: true, csv: true, trc: true, c3d: true, bvh: true }
    }
}

/// The BVH file's state: it cannot be started before the model is known.
#[derive(Debug)]
enum BvhState {
    Off,
    /// Frames seen before the first tracked one.
    Pending {
        leading: usize,
    },
    Writing(Box<BvhWriter<File>>),
}

/// Figures about what was written.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct OutputSummary {
    /// Each file written and its frame count.
    pub files: Vec<(PathBuf, usize)>,
    /// Frames whose pose was retargeted onto the BVH skeleton (the model changed).
    pub bvh_retargeted_frames: usize,
    /// Largest canonical-joint error (metres) of the BVH's pose against the tracked joints.
    pub bvh_max_error_m: Option<f64>,
    /// Formats that stopped, with why (the run went on).
    pub warnings: Vec<String>,
}

/// All motion files of a run; each is valid after every [`MotionOutputs::write_frame`].
#[derive(Debug)]
pub struct MotionOutputs {
    dir: PathBuf,
    /// Frame rate of the BVH (the sequence's over `frame_step`).
    fps: f64,
    json: Option<TrackJsonWriter<File>>,
    csv: Option<CsvWriter<File>>,
    trc: Option<TrcWriter<File>>,
    c3d: Option<C3dWriter<File>>,
    bvh: BvhState,
    labels: bool,
    summary: OutputSummary,
}

impl MotionOutputs {
    /// Creates the selected files in `dir` (which must exist) and writes their headers.
    pub fn create(dir: &Path, config: &OutputConfig) -> Result<Self, ExportError> {
        Self::create_with_labels(dir, config, false)
    }

    /// As [`MotionOutputs::create`]; with `labels`, frames carry a movement label
    /// ([`MotionOutputs::write_labelled_frame`]): a `"label"` field in every `track.json`
    /// frame and a last `label` column in `joints.csv`.
    pub fn create_with_labels(dir: &Path, config: &OutputConfig, labels: bool) -> Result<Self, ExportError> {
        let path = |name: &str| dir.join(name);
        if config.frame_step == 0 {
            return Err(ExportError::InvalidSetting {
                file: dir.display().to_string(),
                field: "frame_step",
                value: "0".into(),
                requirement: "must be at least 1",
            });
        }
        // The rate of the files without frame numbers.
        let rate = config.fps / config.frame_step as f64;
        Ok(Self {
            dir: dir.to_path_buf(),
            fps: rate,
            json: match config.json {
                true => {
                    Some(TrackJsonWriter::create(&path(TRACK_JSON), config.fps, config.source.as_deref())?)
                }
                false => None,
            },
            csv: match config.csv {
                true => Some(CsvWriter::create_with_label_column(&path(JOINTS_CSV), labels)?),
                false => None,
            },
            trc: match config.trc {
                true => Some(TrcWriter::create(&path(TRACK_TRC), rate)?),
                false => None,
            },
            c3d: match config.c3d {
                true => Some(C3dWriter::create(&path(TRACK_C3D), rate)?),
                false => None,
            },
            bvh: if config.bvh { BvhState::Pending { leading: 0 } } else { BvhState::Off },
            labels,
            summary: OutputSummary::default(),
        })
    }

    /// Writes one frame to every file. `pose` is the tracker's model and pose vector when
    /// it tracked this frame (for the BVH). A format that cannot go on (C3D past 65535
    /// frames, a BVH whose model changed shape) stops with a warning in the summary; I/O
    /// errors are returned.
    pub fn write_frame(
        &mut self,
        frame: &ExportFrame,
        pose: Option<(&Skeleton, &[f64])>,
    ) -> Result<(), ExportError> {
        self.write_labelled_frame(frame, pose, None)
    }

    /// As [`MotionOutputs::write_frame`], with the movement label of the frame (`None`: the
    /// recognizer has none yet); written only when the outputs were created with labels
    /// ([`MotionOutputs::create_with_labels`]).
    pub fn write_labelled_frame(
        &mut self,
        frame: &ExportFrame,
        pose: Option<(&Skeleton, &[f64])>,
        label: Option<&str>,
    ) -> Result<(), ExportError> {
        let label = self.labels.then_some(label);
        if let Some(w) = &mut self.json {
            w.write_labelled_frame(frame, label)?;
        }
        if let Some(w) = &mut self.csv {
            w.write_labelled_frame(frame, label.flatten())?;
        }
        if let Some(w) = &mut self.trc {
            w.write_frame(frame)?;
        }
        if let Some(w) = &mut self.c3d {
            match w.write_frame(frame) {
                Ok(()) => {}
                Err(e @ ExportError::TooManyFrames { .. }) => {
                    self.summary.warnings.push(format!("{e}: C3D stopped"));
                    self.c3d = None;
                }
                Err(e) => return Err(e),
            }
        }
        self.write_bvh(frame, pose)
    }

    fn write_bvh(
        &mut self,
        frame: &ExportFrame,
        pose: Option<(&Skeleton, &[f64])>,
    ) -> Result<(), ExportError> {
        let pose = pose.filter(|_| !frame.lost);
        let joints = frame.tracked_joints();
        let result = match (&mut self.bvh, pose) {
            (BvhState::Off, _) => return Ok(()),
            (BvhState::Pending { leading }, None) => {
                *leading += 1;
                return Ok(());
            }
            (BvhState::Pending { leading }, Some((skeleton, q))) => {
                let leading = *leading;
                let started =
                    BvhWriter::create(&self.dir.join(TRACK_BVH), self.fps, skeleton).and_then(|mut w| {
                        for _ in 0..leading {
                            w.write_pose(frame.index, skeleton, q, None)?;
                        }
                        let report = w.write_pose(frame.index, skeleton, q, joints)?;
                        Ok((w, report))
                    });
                match started {
                    Ok((w, report)) => {
                        self.bvh = BvhState::Writing(Box::new(w));
                        Ok(Some(report))
                    }
                    Err(e) => Err(e),
                }
            }
            (BvhState::Writing(w), None) => w.repeat_last(frame.index).map(|_| None),
            (BvhState::Writing(w), Some((skeleton, q))) => {
                w.write_pose(frame.index, skeleton, q, joints).map(Some)
            }
        };
        match result {
            Ok(Some(report)) => {
                self.summary.bvh_retargeted_frames += usize::from(report.retargeted);
                if let Some(e) = report.max_error_m {
                    self.summary.bvh_max_error_m =
                        Some(self.summary.bvh_max_error_m.map_or(e, |m: f64| m.max(e)));
                }
                Ok(())
            }
            Ok(None) => Ok(()),
            Err(e @ (ExportError::SkeletonChanged { .. } | ExportError::UnsupportedSkeleton { .. })) => {
                self.summary.warnings.push(format!("{e}: BVH stopped"));
                self.bvh = BvhState::Off;
                Ok(())
            }
            Err(e) => Err(e),
        }
    }

    /// Records the tracker's processing rate in `track.json`.
    pub fn set_tracker_fps(&mut self, tracker_fps: Option<f64>) -> Result<(), ExportError> {
        match &mut self.json {
            Some(w) => w.set_tracker_fps(tracker_fps),
            None => Ok(()),
        }
    }

    /// What has been written so far.
    pub fn summary(&self) -> OutputSummary {
        let mut summary = self.summary.clone();
        let mut add = |name: &str, frames: Option<usize>| {
            if let Some(frames) = frames {
                summary.files.push((self.dir.join(name), frames));
            }
        };
        add(TRACK_JSON, self.json.as_ref().map(TrackJsonWriter::frame_count));
        add(JOINTS_CSV, self.csv.as_ref().map(CsvWriter::frame_count));
        add(TRACK_TRC, self.trc.as_ref().map(TrcWriter::frame_count));
        add(TRACK_C3D, self.c3d.as_ref().map(C3dWriter::frame_count));
        if let BvhState::Writing(w) = &self.bvh {
            add(TRACK_BVH, Some(w.frame_count()));
        }
        summary
    }
}
