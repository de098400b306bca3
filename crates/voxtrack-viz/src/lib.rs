//! Live 3D view and recordings of the tracker through [rerun](https://rerun.io) (feature `rerun`).
//!
//! A [`Recorder`] writes an `.rrd` file ([`Recorder::to_file`], no viewer needed) or streams to a
//! rerun viewer ([`Recorder::viewer`]: spawns one, or connects to one already listening on the
//! default port). Each frame is logged from plain data, a [`FrameLog`], or straight from the
//! tracker with [`Recorder::log_step`].
//!
//! Without the feature `rerun` the crate is small: the same API, but every constructor of
//! [`Recorder`] returns [`VizError::NotBuilt`] ("built without the rerun feature"), so the
//! default workspace build does not carry rerun.
//!
//! The viewer is a separate program of the **same version** as the SDK (0.36.3):
//! `cargo install rerun-cli --version 0.36.3 --locked` or `pip install rerun-sdk==0.36.3`
//! (both put `rerun` on `PATH`). Open a file with `rerun FILE.rrd`.
//!
//! # What is logged (entity paths)
//! - `world`: view coordinates right-handed, z up (our world: metres, floor at z = 0).
//! - `world/cameras/<name>`: the camera pose (`Transform3D`, world_from_camera, static);
//!   `…/image`: its `Pinhole` (static) and the frame (JPEG by default); `…/image/mask`: the
//!   silhouette as a segmentation image (class 1 = person); `…/image/blobs`: head and hands
//!   projected into that view.
//! - `world/voxels`: occupied voxel centres of the person's hull (surface only by default).
//! - `world/skeleton/fit/{joints,bones}`: the fitted canonical joints and bones;
//!   `world/skeleton/predicted/{joints,bones}`: the prediction (another colour).
//! - `world/blobs`: head and hands found by skin colour (3D).
//! - `movement`: the recognized movement (a text log entry whenever it changes);
//!   `tracker`: events (initialized, lost).
//! - `timings/<stage>_ms`: per-stage timings; `stats/voxels`: the hull's voxel count.
//!
//! Two timelines: `frame` (frame index) and `time` (seconds since the start of the recording).
//!
//! # Conventions
//! World metres, z up. Our pixel centres are at integer coordinates, rerun's at +0.5: pinholes
//! and 2D points are shifted by half a pixel so that they land on the images. The camera frame
//! is OpenCV's (x right, y down, z forward), rerun's default for pinholes.

mod convert;
mod error;
mod frame;

#[cfg(feature = "rerun")]
mod backend;
#[cfg(not(feature = "rerun"))]
#[path = "backend_stub.rs"]
mod backend;

pub use convert::{
    BONE_COUNT, bone_segments, image_from_camera_columns, mask_to_classes, mask_to_classes_reference,
    pixel_to_rerun, voxel_centres, world_from_camera_parts,
};
pub use error::VizError;
pub use frame::{
    Blob, DEFAULT_JPEG_QUALITY, DEFAULT_MAX_VOXELS, FrameLog, RecorderOptions, StepData, VoxelStyle,
    joints_from_pose,
};

use std::path::Path;
use voxtrack::camera::CameraRig;
use voxtrack::core::FrameSet;
use voxtrack::{TrackState, Tracker};

/// Whether this build carries rerun (the feature `rerun`).
pub const RERUN_ENABLED: bool = cfg!(feature = "rerun");

/// The rerun version the SDK was built against; the viewer must be the same version.
pub const RERUN_VERSION: &str = "0.36.3";

/// Name of the frame-index timeline.
pub const FRAME_TIMELINE: &str = "frame";

/// Name of the time timeline (seconds).
pub const TIME_TIMELINE: &str = "time";

/// How to install the viewer (printed in errors).
pub const VIEWER_INSTALL_HINT: &str = "install the rerun viewer 0.36.3: `cargo install rerun-cli --version 0.36.3 --locked` \
     or `pip install rerun-sdk==0.36.3`, so that `rerun` is on PATH";

/// Logs the tracker's view of each frame to a rerun recording (file or viewer).
///
/// Log the rig once ([`Recorder::log_rig`]), then one [`Recorder::log_step`] (or
/// [`Recorder::log_frame`]) per frame. Data is written as it is logged; dropping the recorder
/// (or [`Recorder::finish`]) flushes it.
pub struct Recorder {
    backend: backend::Backend,
}

impl std::fmt::Debug for Recorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recorder").finish_non_exhaustive()
    }
}

impl Recorder {
    /// Records to an `.rrd` file (created or truncated), with default options. Needs no viewer.
    pub fn to_file(path: impl AsRef<Path>) -> Result<Self, VizError> {
        Self::to_file_with(path, RecorderOptions::default())
    }

    /// Records to an `.rrd` file with these options.
    pub fn to_file_with(path: impl AsRef<Path>, options: RecorderOptions) -> Result<Self, VizError> {
        Ok(Self { backend: backend::Backend::to_file(path.as_ref(), options)? })
    }

    /// Streams to a rerun viewer: connects to one already listening on the default port
    /// (9876), else spawns `rerun` from `PATH`. Fails with [`VizError::ViewerNotFound`] (and
    /// the install hint) when there is none.
    pub fn viewer() -> Result<Self, VizError> {
        Self::viewer_with(RecorderOptions::default())
    }

    /// [`Recorder::viewer`] with these options.
    pub fn viewer_with(options: RecorderOptions) -> Result<Self, VizError> {
        Ok(Self { backend: backend::Backend::viewer(options)? })
    }

    /// Streams to a viewer at this gRPC proxy address (e.g.
    /// `rerun+http://127.0.0.1:9876/proxy`, which `rerun` prints when it starts). Data is
    /// buffered until the connection succeeds.
    pub fn connect(url: &str, options: RecorderOptions) -> Result<Self, VizError> {
        Ok(Self { backend: backend::Backend::connect(url, options)? })
    }

    /// Logs the cameras (poses and pinholes, static) and remembers them for the 2D overlays.
    pub fn log_rig(&mut self, rig: &CameraRig) -> Result<(), VizError> {
        self.backend.log_rig(rig)
    }

    /// Logs the workspace box (static), in world metres.
    pub fn log_workspace(&mut self, min_m: [f64; 3], max_m: [f64; 3]) -> Result<(), VizError> {
        self.backend.log_workspace(min_m, max_m)
    }

    /// Logs one frame from plain data.
    pub fn log_frame(&mut self, frame: &FrameLog<'_>) -> Result<(), VizError> {
        self.backend.log_frame(frame)
    }

    /// Logs one tracker step: the frames, the tracker's masks, hull, skeleton, blobs and
    /// timings (see [`StepData::from_tracker`]). For a prediction, a movement label or masks
    /// that were given to [`Tracker::step_masks`], build a [`StepData`], amend its
    /// [`FrameLog`] and call [`Recorder::log_frame`].
    pub fn log_step(
        &mut self,
        tracker: &Tracker,
        frames: &FrameSet,
        state: &TrackState,
    ) -> Result<(), VizError> {
        let data = StepData::from_tracker(tracker, frames, state, self.options());
        self.log_frame(&data.frame_log())
    }

    /// The options in use.
    pub fn options(&self) -> &RecorderOptions {
        self.backend.options()
    }

    /// Writes out everything logged so far (blocks until the sink has it).
    pub fn flush(&mut self) -> Result<(), VizError> {
        self.backend.flush()
    }

    /// Flushes and closes the recording.
    pub fn finish(mut self) -> Result<(), VizError> {
        self.backend.flush()
    }
}
