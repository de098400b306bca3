//! What is logged per frame, as plain data, and how to gather it from the tracker.

use crate::convert::voxel_centres;
use nalgebra::Point3;
use voxtrack::core::{FrameSet, JointPositions, Mask, RgbImage};
use voxtrack::hull::{Occupancy, surface_voxels};
use voxtrack::{TrackState, Tracker};

/// Default cap on voxels logged per frame (evenly subsampled beyond it).
pub const DEFAULT_MAX_VOXELS: usize = 40_000;

/// Default JPEG quality of the logged images.
pub const DEFAULT_JPEG_QUALITY: u8 = 80;

/// How voxels are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum VoxelStyle {
    /// Points at the voxel centres, 0.6 voxel across (light; the skeleton shows through).
    #[default]
    Points,
    /// Boxes of the voxel size (heavier in the viewer).
    Boxes,
    /// Not logged.
    Off,
}

/// Options of a [`crate::Recorder`], with documented defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct RecorderOptions {
    /// rerun application id (default `voxtrack`).
    pub application_id: String,
    /// Log the camera images every this many frames (default 1; 0: never). Images dominate
    /// the size of a recording.
    pub image_every: usize,
    /// JPEG quality for the images (default 80); `None`: raw RGB (about 10× larger).
    pub jpeg_quality: Option<u8>,
    /// Log the silhouettes (default true).
    pub masks: bool,
    /// How voxels are drawn (default points).
    pub voxels: VoxelStyle,
    /// Log only the hull's surface voxels (default true: the inside is hidden anyway).
    pub surface_only: bool,
    /// At most this many voxels per frame (default [`DEFAULT_MAX_VOXELS`]).
    pub max_voxels: usize,
}

impl Default for RecorderOptions {
    fn default() -> Self {
        Self {
            application_id: "voxtrack".to_owned(),
            image_every: 1,
            jpeg_quality: Some(DEFAULT_JPEG_QUALITY),
            masks: true,
            voxels: VoxelStyle::Points,
            surface_only: true,
            max_voxels: DEFAULT_MAX_VOXELS,
        }
    }
}

/// A 3D feature (head, hand) found in a frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Blob {
    /// Its name (`head`, `left_hand`, `right_hand`).
    pub name: String,
    /// Where it is (world metres).
    pub position_m: Point3<f64>,
}

/// Everything logged for one frame, as plain data. Empty slices and `None` log nothing
/// (a `None` skeleton clears the previous one, so a lost frame shows no stale skeleton).
#[derive(Debug, Clone, Copy)]
pub struct FrameLog<'a> {
    /// Frame index (the `frame` timeline).
    pub index: usize,
    /// Time in seconds (the `time` timeline).
    pub time_s: f64,
    /// Camera images, rig order.
    pub images: &'a [RgbImage],
    /// Silhouettes, rig order.
    pub masks: &'a [Mask],
    /// Occupied voxel centres (world metres).
    pub voxels: &'a [Point3<f64>],
    /// Edge of a voxel (metres): sets the point radius or box size.
    pub voxel_size_m: f64,
    /// The fitted canonical joints.
    pub joints: Option<&'a JointPositions>,
    /// The predicted canonical joints (e.g. the filter's prediction before the fit).
    pub predicted_joints: Option<&'a JointPositions>,
    /// Head and hands found by skin colour.
    pub blobs: &'a [Blob],
    /// The recognized movement.
    pub label: Option<&'a str>,
    /// Tracker events of this frame (e.g. `initialized`, `lost`).
    pub events: &'a [&'a str],
    /// Per-stage timings in milliseconds: (`stage`, ms), plotted at `timings/<stage>_ms`.
    pub timings_ms: &'a [(&'a str, f64)],
    /// Voxels in the hull (plotted at `stats/voxels`).
    pub voxel_count: Option<usize>,
}

impl<'a> FrameLog<'a> {
    /// A frame with nothing in it yet: fill the fields you have.
    pub fn new(index: usize, time_s: f64) -> Self {
        Self {
            index,
            time_s,
            images: &[],
            masks: &[],
            voxels: &[],
            voxel_size_m: 0.0,
            joints: None,
            predicted_joints: None,
            blobs: &[],
            label: None,
            events: &[],
            timings_ms: &[],
            voxel_count: None,
        }
    }
}

/// The canonical joints of a pose `q` of the tracker's current model (e.g. a filter's
/// predicted pose, for [`FrameLog::predicted_joints`]); `None` before the model exists or when
/// `q` does not have one value per degree of freedom.
pub fn joints_from_pose(tracker: &Tracker, q: &[f64]) -> Option<JointPositions> {
    let skeleton = tracker.skeleton()?;
    (q.len() == skeleton.dof_count()).then(|| skeleton.canonical_positions(&skeleton.forward(q)))
}

/// Names of the tracker's events.
const EVENT_INITIALIZED: &str = "initialized";
const EVENT_LOST: &str = "lost";

/// The data of one tracker step, gathered (and owned where it had to be computed) so that a
/// [`FrameLog`] can borrow it.
#[derive(Debug, Clone)]
pub struct StepData<'a> {
    /// The frame set.
    pub frames: &'a FrameSet,
    /// The tracker's silhouettes.
    pub masks: &'a [Mask],
    /// The state the step returned.
    pub state: &'a TrackState,
    /// Voxel centres (surface or all, capped, as the options say).
    pub voxels: Vec<Point3<f64>>,
    /// Edge of a voxel (metres; the smallest of the grid's three).
    pub voxel_size_m: f64,
    /// Head and hands of the step (when the tracker measured them).
    pub blobs: Vec<Blob>,
    /// Events of the step.
    pub events: Vec<&'static str>,
    /// Per-stage timings.
    pub timings_ms: [(&'static str, f64); 4],
}

impl<'a> StepData<'a> {
    /// Gathers what [`Tracker`] exposes after a [`Tracker::step`]: its masks, hull,
    /// skin-colour features and the state's joints and timings. After
    /// [`Tracker::step_masks`], set [`FrameLog::masks`] to the masks given (the tracker's own
    /// are then empty).
    pub fn from_tracker(
        tracker: &'a Tracker,
        frames: &'a FrameSet,
        state: &'a TrackState,
        options: &crate::RecorderOptions,
    ) -> Self {
        let grid = &tracker.config().grid;
        let hull = tracker.hull();
        let voxels = match options.voxels {
            VoxelStyle::Off => Vec::new(),
            _ if options.surface_only => {
                let mut surface = Occupancy::new(grid);
                match surface_voxels(hull, &mut surface) {
                    Ok(()) => voxel_centres(grid, &surface, options.max_voxels),
                    // Same grid, so this does not happen; fall back to all voxels.
                    Err(_) => voxel_centres(grid, hull, options.max_voxels),
                }
            }
            _ => voxel_centres(grid, hull, options.max_voxels),
        };
        let size = grid.voxel_size_m();
        let blobs = tracker
            .features()
            .map(|f| {
                [("head", f.head), ("left_hand", f.left_hand), ("right_hand", f.right_hand)]
                    .into_iter()
                    .filter_map(|(name, found)| {
                        found.map(|b| Blob { name: name.to_owned(), position_m: b.position })
                    })
                    .collect()
            })
            .unwrap_or_default();
        let mut events = Vec::new();
        if state.initialized {
            events.push(EVENT_INITIALIZED);
        }
        if state.lost {
            events.push(EVENT_LOST);
        }
        let t = state.timings;
        Self {
            frames,
            masks: tracker.masks(),
            state,
            voxels,
            voxel_size_m: size.x.min(size.y).min(size.z),
            blobs,
            events,
            timings_ms: [
                ("silhouette", t.silhouette_ms),
                ("hull", t.hull_ms),
                ("fit", t.fit_ms),
                ("total", t.total_ms()),
            ],
        }
    }

    /// The frame log of this step (amend it before logging: prediction, label, masks).
    pub fn frame_log(&self) -> FrameLog<'_> {
        FrameLog {
            index: self.state.index,
            time_s: self.state.timestamp.secs,
            images: &self.frames.images,
            masks: self.masks,
            voxels: &self.voxels,
            voxel_size_m: self.voxel_size_m,
            joints: self.state.joints.as_ref(),
            predicted_joints: None,
            blobs: &self.blobs,
            label: None,
            events: &self.events,
            timings_ms: &self.timings_ms,
            voxel_count: Some(self.state.voxels),
        }
    }
}
