//! Frame sources: where frame sets come from.
//!
//! Entry point: [`open`] takes a dataset directory, a `dataset.toml` manifest ([`manifest`]),
//! or a directory holding one, and returns a [`Dataset`]: the rig in our world, frame sets
//! ([`FrameSource::read_into`]), background plates, given masks, frame count, frame rate and
//! the workspace box.
//!
//! [`DatasetSource`] reads a dataset directory as in DESIGN.md:
//!
//! ```text
//! DIR/calibration.toml          the rig (any format voxtrack-camera reads)
//! DIR/camNN/NNNNNN.png          frames per camera (PNG or JPEG), sorted by name
//! DIR/background/camNN.png      optional empty-scene plates
//! DIR/masks/camNN/NNNNNN.png    optional given silhouettes (non-zero = person)
//! DIR/truth.json                optional ground truth (read by voxtrack-mocap)
//! ```
//!
//! Camera folders are the rig's camera names. Every camera must have the same number of
//! frames and every image the size its calibration says; a mismatch is an error naming the
//! file. Frames are decoded on demand.
//!
//! [`ManifestSource`] reads a `dataset.toml` (fields in [`manifest`]): per camera a video
//! (feature `video`, FFmpeg through `ffmpeg-next`), an image folder or one image; a
//! calibration in any format `voxtrack-camera` reads, converted to our world with the
//! manifest's `units` and `up`; plates from a background video, image or folder (per-pixel
//! temporal median of sampled frames, [`plates`]), or, with neither plates nor masks, the
//! temporal median of the recording itself ([`PlatesOrigin::Recording`]); given masks; the
//! workspace (the manifest's, else [`workspace::workspace_from_cameras`]). Cameras may start
//! at different frames (`offset_frames`); the frame count is the smallest any camera has
//! left. Videos are decoded front to back (`video::VideoReader`): reading frames in order
//! decodes each once and allocates no image per frame.
//!
//! Live V4L2 cameras (feature `v4l`): `live::V4lSource`.
//!
//! # Conventions
//! Images are 8-bit RGB, row-major, origin top-left; the frame rate (the caller's, else the
//! manifest's, else the first video's, else `truth.json`'s, else [`DEFAULT_FPS`]) sets the
//! timestamps. Errors ([`CaptureError`]) name the file, the manifest field and the value.

pub mod frames;
#[cfg(feature = "v4l")]
pub mod live;
pub mod manifest;
pub mod plates;
mod source;
#[cfg(feature = "video")]
pub mod video;
pub mod workspace;

pub use manifest::{MANIFEST_FILE_NAME, Manifest};
pub use source::{Dataset, ManifestSource, PlatesOrigin, open};
pub use workspace::{Workspace, WorkspaceOrigin};

use std::path::{Path, PathBuf};
use voxtrack_camera::{CameraError, CameraRig, load_any};
use voxtrack_core::{FrameSet, Mask, RgbImage, Timestamp};

/// Frame rate assumed for image folders when the caller gives none.
pub const DEFAULT_FPS: f64 = 30.0;

/// Errors of the capture crate.
#[derive(Debug, thiserror::Error)]
pub enum CaptureError {
    /// A file or directory could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The path.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The calibration could not be read.
    #[error("calibration: {0}")]
    Calibration(#[from] CameraError),
    /// An image could not be decoded.
    #[error("{path}: cannot decode image: {message}")]
    Decode {
        /// The file.
        path: PathBuf,
        /// The decoder's message.
        message: String,
    },
    /// An image has another size than its camera's calibration.
    #[error(
        "{path}: image is {width}x{height}, camera {camera} is calibrated for {expected_width}x{expected_height}"
    )]
    ImageSize {
        /// The file.
        path: PathBuf,
        /// Its camera.
        camera: String,
        /// Its width.
        width: usize,
        /// Its height.
        height: usize,
        /// Calibrated width.
        expected_width: u32,
        /// Calibrated height.
        expected_height: u32,
    },
    /// Cameras have different numbers of frames.
    #[error("{dir}: camera {camera} has {frames} frames, camera {first} has {first_frames}")]
    FrameCount {
        /// The dataset.
        dir: PathBuf,
        /// The camera that differs.
        camera: String,
        /// Its frame count.
        frames: usize,
        /// The first camera.
        first: String,
        /// Its frame count.
        first_frames: usize,
    },
    /// A camera's frame folder is missing or empty.
    #[error("{dir}: no frames for camera {camera} (expected images in {dir}/{camera}/)")]
    NoFrames {
        /// The dataset.
        dir: PathBuf,
        /// The camera.
        camera: String,
    },
    /// A frame index past the end.
    #[error("frame {index} requested, the source has {count}")]
    FrameOutOfRange {
        /// Requested.
        index: usize,
        /// Available.
        count: usize,
    },
    /// The frame rate is not a positive number.
    #[error("frame rate must be positive and finite, got {0}")]
    InvalidFps(f64),
    /// A manifest field has a bad value.
    #[error("{path}: field `{field}` = {value:?}: {reason}")]
    Manifest {
        /// The manifest.
        path: PathBuf,
        /// The field (`cameras[2].frames`).
        field: String,
        /// Its value.
        value: String,
        /// What is wrong.
        reason: String,
    },
    /// A manifest is not valid TOML or has an unknown or mistyped field.
    #[error("{path}{}: {message}", line.map(|l| format!(" line {l}")).unwrap_or_default())]
    ManifestSyntax {
        /// The manifest.
        path: PathBuf,
        /// 1-based line, when known.
        line: Option<usize>,
        /// The parser's message.
        message: String,
    },
    /// A path in a manifest does not exist.
    #[error("{manifest}: field `{field}`: {path} does not exist")]
    MissingFile {
        /// The manifest.
        manifest: PathBuf,
        /// The field.
        field: String,
        /// The missing path.
        path: PathBuf,
    },
    /// A video could not be opened or decoded.
    #[error("{path}: {message}")]
    Video {
        /// The file.
        path: PathBuf,
        /// What failed.
        message: String,
    },
    /// Reading this needs a cargo feature that this build lacks.
    #[error("{path}: reading this needs voxtrack built with the cargo feature `{feature}`")]
    FeatureDisabled {
        /// The file or device.
        path: PathBuf,
        /// The feature.
        feature: &'static str,
    },
}

/// Something that yields synchronised frame sets.
pub trait FrameSource {
    /// Number of frame sets, when known.
    fn len(&self) -> Option<usize>;
    /// Whether the source is known to be empty.
    fn is_empty(&self) -> bool {
        self.len() == Some(0)
    }
    /// Reads frame set `index` into `out` (reusing its buffers where it can).
    fn read_into(&mut self, index: usize, out: &mut FrameSet) -> Result<(), CaptureError>;
}

/// A dataset directory (see the crate docs).
#[derive(Debug, Clone)]
pub struct DatasetSource {
    dir: PathBuf,
    rig: CameraRig,
    frames: Vec<Vec<PathBuf>>,
    fps: f64,
}

fn is_image(path: &Path) -> bool {
    path.extension().and_then(|e| e.to_str()).is_some_and(|e| {
        matches!(e.to_ascii_lowercase().as_str(), "png" | "jpg" | "jpeg" | "pgm" | "ppm" | "bmp")
    })
}

/// Image files in `dir`, sorted by name (empty when the directory is missing).
pub fn images_in(dir: &Path) -> Result<Vec<PathBuf>, CaptureError> {
    if !dir.is_dir() {
        return Ok(Vec::new());
    }
    let mut out: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|source| CaptureError::Io { path: dir.to_path_buf(), source })?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file() && is_image(p))
        .collect();
    out.sort();
    Ok(out)
}

/// The `fps` field of a track file, when it has a valid one.
fn fps_from_truth(path: &Path) -> Option<f64> {
    let text = std::fs::read_to_string(path).ok()?;
    let value: serde_json::Value = serde_json::from_str(&text).ok()?;
    value.get("fps")?.as_f64().filter(|f| f.is_finite() && *f > 0.0)
}

/// Decodes an image file to RGB.
pub fn read_rgb(path: &Path) -> Result<RgbImage, CaptureError> {
    let decoded = image::open(path)
        .map_err(|e| CaptureError::Decode { path: path.to_path_buf(), message: e.to_string() })?;
    let rgb = decoded.to_rgb8();
    let (w, h) = (rgb.width() as usize, rgb.height() as usize);
    RgbImage::from_raw(w, h, rgb.into_raw())
        .map_err(|e| CaptureError::Decode { path: path.to_path_buf(), message: e.to_string() })
}

/// Decodes a mask image: any non-zero pixel is foreground.
pub fn read_mask(path: &Path) -> Result<Mask, CaptureError> {
    let decoded = image::open(path)
        .map_err(|e| CaptureError::Decode { path: path.to_path_buf(), message: e.to_string() })?;
    let grey = decoded.to_luma8();
    let (w, h) = (grey.width() as usize, grey.height() as usize);
    Ok(Mask::from_fn(w, h, |x, y| grey.get_pixel(x as u32, y as u32).0[0] > 0))
}

impl DatasetSource {
    /// Opens a dataset directory. Without a frame rate, it is read from `truth.json` (`fps`)
    /// when the dataset has one, else [`DEFAULT_FPS`].
    pub fn open(dir: impl AsRef<Path>, fps: Option<f64>) -> Result<Self, CaptureError> {
        let fps = match fps {
            Some(fps) => fps,
            None => fps_from_truth(&dir.as_ref().join("truth.json")).unwrap_or(DEFAULT_FPS),
        };
        if !(fps.is_finite() && fps > 0.0) {
            return Err(CaptureError::InvalidFps(fps));
        }
        let dir = dir.as_ref().to_path_buf();
        let rig = load_any(dir.join("calibration.toml"))?;
        let mut frames = Vec::with_capacity(rig.len());
        for camera in &rig.cameras {
            let list = images_in(&dir.join(&camera.name))?;
            if list.is_empty() {
                return Err(CaptureError::NoFrames { dir, camera: camera.name.clone() });
            }
            frames.push(list);
        }
        if let Some(first) = frames.first() {
            for (camera, list) in rig.cameras.iter().zip(&frames).skip(1) {
                if list.len() != first.len() {
                    return Err(CaptureError::FrameCount {
                        dir,
                        camera: camera.name.clone(),
                        frames: list.len(),
                        first: rig.cameras[0].name.clone(),
                        first_frames: first.len(),
                    });
                }
            }
        }
        Ok(Self { dir, rig, frames, fps })
    }

    /// The dataset directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The rig.
    pub fn rig(&self) -> &CameraRig {
        &self.rig
    }

    /// Frame rate.
    pub fn fps(&self) -> f64 {
        self.fps
    }

    /// Number of frame sets.
    pub fn frame_count(&self) -> usize {
        self.frames.first().map_or(0, Vec::len)
    }

    /// The image files of frame set `index`, one per camera.
    pub fn frame_paths(&self, index: usize) -> Option<Vec<&Path>> {
        self.frames.iter().map(|list| list.get(index).map(PathBuf::as_path)).collect()
    }

    fn check_size(
        &self,
        camera: usize,
        path: &Path,
        width: usize,
        height: usize,
    ) -> Result<(), CaptureError> {
        let c = &self.rig.cameras[camera];
        if width != c.width as usize || height != c.height as usize {
            return Err(CaptureError::ImageSize {
                path: path.to_path_buf(),
                camera: c.name.clone(),
                width,
                height,
                expected_width: c.width,
                expected_height: c.height,
            });
        }
        Ok(())
    }

    /// Background plates `background/<camera>.png`, when every camera has one.
    pub fn plates(&self) -> Result<Option<Vec<RgbImage>>, CaptureError> {
        let mut plates = Vec::with_capacity(self.rig.len());
        for (k, camera) in self.rig.cameras.iter().enumerate() {
            let Some(path) = ["png", "jpg", "jpeg"]
                .iter()
                .map(|e| self.dir.join("background").join(format!("{}.{e}", camera.name)))
                .find(|p| p.is_file())
            else {
                return Ok(None);
            };
            let plate = read_rgb(&path)?;
            self.check_size(k, &path, plate.width(), plate.height())?;
            plates.push(plate);
        }
        Ok(Some(plates))
    }

    /// Given masks of frame set `index` (`masks/<camera>/`, same file names as the frames),
    /// when every camera has one.
    pub fn masks(&self, index: usize) -> Result<Option<Vec<Mask>>, CaptureError> {
        let Some(paths) = self.frame_paths(index) else {
            return Err(CaptureError::FrameOutOfRange { index, count: self.frame_count() });
        };
        let mut masks = Vec::with_capacity(paths.len());
        for (k, (camera, frame)) in self.rig.cameras.iter().zip(paths).enumerate() {
            let Some(name) = frame.file_name() else { return Ok(None) };
            let path = self.dir.join("masks").join(&camera.name).join(name);
            if !path.is_file() {
                return Ok(None);
            }
            let mask = read_mask(&path)?;
            self.check_size(k, &path, mask.width(), mask.height())?;
            masks.push(mask);
        }
        Ok(Some(masks))
    }
}

impl FrameSource for DatasetSource {
    fn len(&self) -> Option<usize> {
        Some(self.frame_count())
    }

    fn read_into(&mut self, index: usize, out: &mut FrameSet) -> Result<(), CaptureError> {
        let Some(paths) = self.frame_paths(index) else {
            return Err(CaptureError::FrameOutOfRange { index, count: self.frame_count() });
        };
        let mut images = Vec::with_capacity(paths.len());
        for (k, path) in paths.into_iter().enumerate() {
            let image = read_rgb(path)?;
            self.check_size(k, path, image.width(), image.height())?;
            images.push(image);
        }
        out.index = index;
        out.timestamp = Timestamp::from_secs(index as f64 / self.fps);
        out.images = images;
        Ok(())
    }
}
