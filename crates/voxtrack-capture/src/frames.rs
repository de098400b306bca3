//! One camera's frames: a folder of images, one image, or a video file (feature `video`).

use std::path::{Path, PathBuf};

use voxtrack_core::{Mask, RgbImage};

use crate::{CaptureError, images_in, read_mask, read_rgb};

/// File extensions read as still images.
const IMAGE_EXTENSIONS: [&str; 7] = ["png", "jpg", "jpeg", "pgm", "ppm", "pbm", "bmp"];

/// Whether `path` has an image extension.
pub fn is_image_file(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| IMAGE_EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()))
}

/// Image files of a folder (sorted by name) or the one image a path names.
pub fn image_list(path: &Path) -> Result<Vec<PathBuf>, CaptureError> {
    if path.is_dir() { images_in(path) } else { Ok(vec![path.to_path_buf()]) }
}

/// A camera's frames, read by index.
#[derive(Debug)]
pub enum FrameStream {
    /// Image files, one per frame, in order.
    Images(Vec<PathBuf>),
    /// A video, decoded front to back.
    #[cfg(feature = "video")]
    Video {
        /// The decoder.
        reader: Box<crate::video::VideoReader>,
        /// Decodable frames.
        count: usize,
    },
}

impl FrameStream {
    /// Opens a folder of images, one image, or a video (needs the feature `video`). `field`
    /// names the manifest field in errors.
    pub fn open(path: &Path, manifest: &Path, field: &str) -> Result<Self, CaptureError> {
        if path.is_dir() || is_image_file(path) {
            let files = image_list(path)?;
            if files.is_empty() {
                return Err(CaptureError::Manifest {
                    path: manifest.to_path_buf(),
                    field: field.to_string(),
                    value: path.display().to_string(),
                    reason: "folder holds no images (png, jpg, pgm, ppm, pbm, bmp)".into(),
                });
            }
            return Ok(Self::Images(files));
        }
        Self::open_video(path)
    }

    #[cfg(feature = "video")]
    fn open_video(path: &Path) -> Result<Self, CaptureError> {
        let mut reader = crate::video::VideoReader::open(path)?;
        let count = reader.count_frames()?;
        if count == 0 {
            return Err(CaptureError::Video {
                path: path.to_path_buf(),
                message: "no decodable frames".into(),
            });
        }
        Ok(Self::Video { reader: Box::new(reader), count })
    }

    #[cfg(not(feature = "video"))]
    fn open_video(path: &Path) -> Result<Self, CaptureError> {
        Err(CaptureError::FeatureDisabled { path: path.to_path_buf(), feature: "video" })
    }

    /// Number of frames.
    pub fn len(&self) -> usize {
        match self {
            Self::Images(files) => files.len(),
            #[cfg(feature = "video")]
            Self::Video { count, .. } => *count,
        }
    }

    /// Whether there are no frames.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Size of the frames (of the first image for a folder).
    pub fn size(&self) -> Result<(usize, usize), CaptureError> {
        match self {
            Self::Images(files) => {
                let Some(first) = files.first() else {
                    return Err(CaptureError::FrameOutOfRange { index: 0, count: 0 });
                };
                let (w, h) = image::image_dimensions(first)
                    .map_err(|e| CaptureError::Decode { path: first.clone(), message: e.to_string() })?;
                Ok((w as usize, h as usize))
            }
            #[cfg(feature = "video")]
            Self::Video { reader, .. } => Ok((reader.width(), reader.height())),
        }
    }

    /// The stream's own frame rate, when it has one.
    pub fn fps(&self) -> Option<f64> {
        match self {
            Self::Images(_) => None,
            #[cfg(feature = "video")]
            Self::Video { reader, .. } => reader.fps(),
        }
    }

    /// The file holding frame `index` (the video for every frame of a video).
    pub fn file(&self, index: usize) -> Option<&Path> {
        match self {
            Self::Images(files) => files.get(index).map(PathBuf::as_path),
            #[cfg(feature = "video")]
            Self::Video { reader, count } => (index < *count).then(|| reader.path()),
        }
    }

    /// Reads frame `index` into `out`.
    pub fn read_into(&mut self, index: usize, out: &mut RgbImage) -> Result<(), CaptureError> {
        let count = self.len();
        match self {
            Self::Images(files) => {
                let path = files.get(index).ok_or(CaptureError::FrameOutOfRange { index, count })?;
                *out = read_rgb(path)?;
                Ok(())
            }
            #[cfg(feature = "video")]
            Self::Video { reader, count } => {
                if index >= *count {
                    return Err(CaptureError::FrameOutOfRange { index, count: *count });
                }
                reader.read_into(index, out)
            }
        }
    }
}

/// A camera's given silhouettes: image files, one per frame (non-zero = person).
#[derive(Debug, Clone)]
pub struct MaskFiles(pub Vec<PathBuf>);

impl MaskFiles {
    /// Reads mask `index`.
    pub fn read(&self, index: usize) -> Result<Mask, CaptureError> {
        let path = self.0.get(index).ok_or(CaptureError::FrameOutOfRange { index, count: self.0.len() })?;
        read_mask(path)
    }
}
