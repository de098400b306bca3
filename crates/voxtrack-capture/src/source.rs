//! [`Dataset`], [`ManifestSource`] and [`open`].

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use voxtrack_camera::calibration::detect_format;
use voxtrack_camera::{
    CalibrationFormat, Camera, CameraRig, ImageSize, ImportOptions, convert_world_up, load_any_with,
};
use voxtrack_core::{FrameSet, Mask, RgbImage, Timestamp};

use crate::frames::{FrameStream, MaskFiles, image_list};
use crate::manifest::{MANIFEST_FILE_NAME, Manifest};
use crate::plates::{median_plate, sample_indices};
use crate::workspace::{Workspace, WorkspaceOrigin, workspace_from_cameras};
use crate::{CaptureError, DEFAULT_FPS, DatasetSource, FrameSource};

/// Where a dataset's background plates come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlatesOrigin {
    /// No plates (the silhouette model has to learn from the first frames).
    None,
    /// Empty-scene files: `background/<camera>.png` or the manifest's `background` (a video or
    /// folder gives the temporal median of `samples` frames spread over it).
    Files,
    /// No empty-scene files: the per-pixel temporal median of `samples` frames spread over the
    /// recording itself (right where the person moves away from a pixel more than half the
    /// time; a person who keeps still is learnt into the plate).
    Recording {
        /// Frames sampled per camera.
        samples: usize,
    },
}

/// A recording opened by [`open`]: frames, rig, plates, masks, workspace.
pub trait Dataset: FrameSource + std::fmt::Debug {
    /// The dataset directory or manifest file.
    fn path(&self) -> &Path;
    /// The rig in our world (metres, z up).
    fn rig(&self) -> &CameraRig;
    /// Frame rate.
    fn fps(&self) -> f64;
    /// Number of frame sets.
    fn frame_count(&self) -> usize;
    /// The workspace box.
    fn workspace(&self) -> Workspace;
    /// Where [`Dataset::plates`] come from.
    fn plates_origin(&self) -> PlatesOrigin;
    /// One empty-scene plate per camera (rig order, calibrated size), when every camera has
    /// one. Computed on the first call (a temporal median decodes the sampled frames), then
    /// cached.
    fn plates(&mut self) -> Result<Option<Vec<RgbImage>>, CaptureError>;
    /// The empty-scene frames behind [`Dataset::plates`], per camera (`[camera][sample]`), to
    /// train a background model on more than one frame. Default: the plates, one per camera.
    fn background_frames(&mut self) -> Result<Option<Vec<Vec<RgbImage>>>, CaptureError> {
        Ok(self.plates()?.map(|plates| plates.into_iter().map(|p| vec![p]).collect()))
    }
    /// Whether given silhouettes exist for every camera.
    fn has_masks(&self) -> bool;
    /// Given silhouettes of frame set `index`, one per camera, when the dataset has them.
    fn masks(&mut self, index: usize) -> Result<Option<Vec<Mask>>, CaptureError>;
    /// A name for frame set `index` in output files (`000042`, or the first camera's image
    /// file stem).
    fn frame_name(&self, index: usize) -> String;
}

/// Opens a recording: a dataset directory (DESIGN.md's layout, see [`DatasetSource`]), a
/// `dataset.toml` manifest, or a directory holding a `dataset.toml`. `fps` overrides the
/// dataset's frame rate.
///
/// ```no_run
/// use voxtrack_capture::{Dataset, FrameSource, open};
/// use voxtrack_core::FrameSet;
/// let mut dataset = open("examples/utrecht-4cam/dataset.toml", None)?;
/// let plates = dataset.plates()?;
/// let mut frames = FrameSet { index: 0, timestamp: Default::default(), images: Vec::new() };
/// for index in 0..dataset.frame_count() {
///     dataset.read_into(index, &mut frames)?;
/// }
/// # Ok::<(), voxtrack_capture::CaptureError>(())
/// ```
pub fn open(path: impl AsRef<Path>, fps: Option<f64>) -> Result<Box<dyn Dataset>, CaptureError> {
    let path = path.as_ref();
    if let Some(fps) = fps
        && !(fps.is_finite() && fps > 0.0)
    {
        return Err(CaptureError::InvalidFps(fps));
    }
    if path.is_file() {
        return Ok(Box::new(ManifestSource::open(path, fps)?));
    }
    if !path.exists() {
        return Err(CaptureError::Io {
            path: path.to_path_buf(),
            source: std::io::Error::new(std::io::ErrorKind::NotFound, "no such file or directory"),
        });
    }
    let manifest = path.join(MANIFEST_FILE_NAME);
    if manifest.is_file() {
        return Ok(Box::new(ManifestSource::open(&manifest, fps)?));
    }
    Ok(Box::new(DatasetSource::open(path, fps)?))
}

/// A recording described by a `dataset.toml` (see [`crate::manifest`]).
#[derive(Debug)]
pub struct ManifestSource {
    manifest: Manifest,
    rig: CameraRig,
    streams: Vec<FrameStream>,
    /// Frames of each camera's stream.
    stream_counts: Vec<usize>,
    masks: Option<Vec<MaskFiles>>,
    frame_count: usize,
    fps: f64,
    workspace: Workspace,
    plates_origin: PlatesOrigin,
    plates: Option<Vec<RgbImage>>,
    /// Per camera: the decoded frame before padding (only used when `pad` is set).
    pad_scratch: Vec<RgbImage>,
}

fn camera_from_file(
    manifest: &Manifest,
    camera: usize,
    frame_size: (usize, usize),
    cache: &mut HashMap<PathBuf, CameraRig>,
) -> Result<Camera, CaptureError> {
    let entry = &manifest.cameras[camera];
    let file = &entry.calibration;
    let field = format!("cameras[{camera}].calibration");
    let rig = if let Some(rig) = cache.get(file) {
        rig.clone()
    } else {
        let text = std::fs::read_to_string(file)
            .map_err(|source| CaptureError::Io { path: file.clone(), source })?;
        let format = detect_format(&text, &file.display().to_string())?;
        let options = ImportOptions {
            image_size: Some(ImageSize { width_px: frame_size.0 as u32, height_px: frame_size.1 as u32 }),
            opencv_metres_per_unit: manifest.metres_per_unit,
            camera_name: Some(entry.name.clone()),
        };
        let mut rig = load_any_with(file, &options)?;
        // Projection matrices carry no unit either: scale their world like OpenCV's.
        if format == CalibrationFormat::ProjectionMatrix && manifest.metres_per_unit != 1.0 {
            for c in &mut rig.cameras {
                c.camera_from_world.translation.vector *= manifest.metres_per_unit;
            }
        }
        cache.insert(file.clone(), rig.clone());
        rig
    };
    let mut found = if rig.len() == 1 {
        rig.cameras.first().cloned()
    } else {
        rig.cameras.iter().find(|c| c.name == entry.name).cloned()
    };
    let Some(camera_found) = found.as_mut() else {
        let names: Vec<&str> = rig.cameras.iter().map(|c| c.name.as_str()).collect();
        return Err(CaptureError::Manifest {
            path: manifest.path.clone(),
            field,
            value: file.display().to_string(),
            reason: format!("has no camera named {:?} (it has {names:?})", entry.name),
        });
    };
    camera_found.name = entry.name.clone();
    Ok(camera_found.clone())
}

impl ManifestSource {
    /// Opens a manifest: checks every path, counts every camera's frames, reads the
    /// calibrations (turned to our world), checks sizes. `fps` overrides the manifest's.
    pub fn open(path: impl AsRef<Path>, fps: Option<f64>) -> Result<Self, CaptureError> {
        let manifest = Manifest::read(path.as_ref())?;
        let mut streams = Vec::with_capacity(manifest.cameras.len());
        let mut sizes = Vec::with_capacity(manifest.cameras.len());
        for (k, entry) in manifest.cameras.iter().enumerate() {
            let stream = FrameStream::open(&entry.frames, &manifest.path, &format!("cameras[{k}].frames"))?;
            sizes.push(stream.size()?);
            streams.push(stream);
        }
        let mut cache = HashMap::new();
        let mut cameras = Vec::with_capacity(manifest.cameras.len());
        for (k, size) in sizes.iter().enumerate() {
            cameras.push(camera_from_file(&manifest, k, *size, &mut cache)?);
        }
        let rig = convert_world_up(&CameraRig::new(cameras), manifest.up);
        for (k, (camera, size)) in rig.cameras.iter().zip(&sizes).enumerate() {
            check_size(
                camera,
                manifest.cameras[k].pad,
                streams[k].file(0).unwrap_or(&manifest.cameras[k].frames),
                *size,
            )?;
        }
        // Frame sets: as many as every camera has after its start and offset.
        let stream_counts: Vec<usize> = streams.iter().map(FrameStream::len).collect();
        let mut frame_count = usize::MAX;
        for (k, count) in stream_counts.iter().enumerate() {
            let first = manifest.first_frame(k);
            if first >= *count {
                return Err(CaptureError::Manifest {
                    path: manifest.path.clone(),
                    field: format!("cameras[{k}].offset_frames"),
                    value: manifest.cameras[k].offset_frames.to_string(),
                    reason: format!(
                        "start_frame {} + offset_frames reaches past the camera's {count} frames",
                        manifest.start_frame
                    ),
                });
            }
            frame_count = frame_count.min(count - first);
        }
        if let Some(limit) = manifest.frame_count {
            frame_count = frame_count.min(limit);
        }
        let masks = Self::mask_files(&manifest, &stream_counts)?;
        let fps =
            fps.or(manifest.fps).or_else(|| streams.iter().find_map(FrameStream::fps)).unwrap_or(DEFAULT_FPS);
        let workspace = match manifest.workspace {
            Some((min, max)) => {
                Workspace { min_m: min.into(), max_m: max.into(), origin: WorkspaceOrigin::Manifest }
            }
            None => workspace_from_cameras(&rig),
        };
        let plates_origin = if manifest.cameras.iter().all(|c| c.background.is_some()) {
            PlatesOrigin::Files
        } else if manifest.cameras.iter().all(|c| c.background.is_none() && c.masks.is_none()) {
            PlatesOrigin::Recording { samples: manifest.background_samples }
        } else {
            PlatesOrigin::None
        };
        let pad_scratch = (0..rig.len()).map(|_| RgbImage::new(0, 0)).collect();
        Ok(Self {
            manifest,
            rig,
            streams,
            stream_counts,
            masks,
            frame_count,
            fps,
            workspace,
            plates_origin,
            plates: None,
            pad_scratch,
        })
    }

    fn mask_files(manifest: &Manifest, counts: &[usize]) -> Result<Option<Vec<MaskFiles>>, CaptureError> {
        let given = manifest.cameras.iter().filter(|c| c.masks.is_some()).count();
        if given == 0 {
            return Ok(None);
        }
        let mut out = Vec::with_capacity(manifest.cameras.len());
        for (k, entry) in manifest.cameras.iter().enumerate() {
            let field = format!("cameras[{k}].masks");
            let Some(path) = &entry.masks else {
                return Err(CaptureError::Manifest {
                    path: manifest.path.clone(),
                    field,
                    value: String::new(),
                    reason: format!("missing while {given} other cameras have masks"),
                });
            };
            let files = image_list(path)?;
            if files.len() < counts[k] {
                return Err(CaptureError::Manifest {
                    path: manifest.path.clone(),
                    field,
                    value: path.display().to_string(),
                    reason: format!("{} masks for {} frames", files.len(), counts[k]),
                });
            }
            out.push(MaskFiles(files));
        }
        Ok(Some(out))
    }

    /// The parsed manifest.
    pub fn manifest(&self) -> &Manifest {
        &self.manifest
    }

    /// Frames in each camera's stream (before start and offsets).
    pub fn stream_counts(&self) -> &[usize] {
        &self.stream_counts
    }

    /// Reads camera `k`'s frame `file_index` into `out`, padded and size-checked.
    fn read_camera(&mut self, k: usize, file_index: usize, out: &mut RgbImage) -> Result<(), CaptureError> {
        let camera = &self.rig.cameras[k];
        let (w, h) = (camera.width as usize, camera.height as usize);
        if self.manifest.cameras[k].pad {
            let scratch = &mut self.pad_scratch[k];
            self.streams[k].read_into(file_index, scratch)?;
            if scratch.width() > w || scratch.height() > h {
                let path = self.streams[k].file(file_index).unwrap_or(&self.manifest.cameras[k].frames);
                return check_size(camera, false, path, (scratch.width(), scratch.height()));
            }
            if out.width() != w || out.height() != h {
                *out = RgbImage::new(w, h);
            }
            pad_into(scratch, out);
            return Ok(());
        }
        self.streams[k].read_into(file_index, out)?;
        let path = self.streams[k].file(file_index).unwrap_or(&self.manifest.cameras[k].frames);
        check_size(camera, false, path, (out.width(), out.height()))
    }

    fn compute_plates(&mut self) -> Result<Option<Vec<RgbImage>>, CaptureError> {
        let mut plates = Vec::with_capacity(self.rig.len());
        match self.plates_origin {
            PlatesOrigin::None => return Ok(None),
            PlatesOrigin::Files => {
                let Some(frames) = self.background_samples()? else { return Ok(None) };
                for (k, frames) in frames.iter().enumerate() {
                    let path = self.manifest.cameras[k].background.clone().unwrap_or_default();
                    plates.push(self.median(&path, frames)?);
                }
            }
            PlatesOrigin::Recording { samples } => {
                for k in 0..self.rig.len() {
                    let first = self.manifest.first_frame(k);
                    let mut frames = Vec::new();
                    for index in sample_indices(self.frame_count, samples) {
                        let mut image = RgbImage::new(0, 0);
                        self.read_camera(k, first + index, &mut image)?;
                        frames.push(image);
                    }
                    let path = self.manifest.cameras[k].frames.clone();
                    plates.push(self.median(&path, &frames)?);
                }
            }
        }
        Ok(Some(plates))
    }

    /// Decodes the sampled frames of every camera's `background` (`[camera][sample]`).
    fn background_samples(&mut self) -> Result<Option<Vec<Vec<RgbImage>>>, CaptureError> {
        let samples = self.manifest.background_samples;
        let mut out = Vec::with_capacity(self.rig.len());
        for k in 0..self.rig.len() {
            let Some(path) = self.manifest.cameras[k].background.clone() else { return Ok(None) };
            let field = format!("cameras[{k}].background");
            let mut stream = FrameStream::open(&path, &self.manifest.path, &field)?;
            let mut frames = Vec::new();
            for index in sample_indices(stream.len(), samples) {
                let mut image = RgbImage::new(0, 0);
                stream.read_into(index, &mut image)?;
                frames.push(self.fit_plate(k, &path, image)?);
            }
            out.push(frames);
        }
        Ok(Some(out))
    }

    fn median(&self, path: &Path, frames: &[RgbImage]) -> Result<RgbImage, CaptureError> {
        median_plate(frames).ok_or_else(|| CaptureError::Decode {
            path: path.to_path_buf(),
            message: "no background frames of one size".into(),
        })
    }

    /// A background frame at the camera's calibrated size (padded when the camera pads).
    fn fit_plate(&self, k: usize, path: &Path, image: RgbImage) -> Result<RgbImage, CaptureError> {
        let camera = &self.rig.cameras[k];
        let (w, h) = (camera.width as usize, camera.height as usize);
        if image.width() == w && image.height() == h {
            return Ok(image);
        }
        check_size(camera, self.manifest.cameras[k].pad, path, (image.width(), image.height()))?;
        let mut out = RgbImage::new(w, h);
        pad_into(&image, &mut out);
        Ok(out)
    }
}

/// Copies `src` into the top-left of `dst` (which is at least as large), black elsewhere.
fn pad_into(src: &RgbImage, dst: &mut RgbImage) {
    let (sw, dw) = (src.width() * 3, dst.width() * 3);
    let raw = dst.as_raw_mut();
    raw.fill(0);
    for (dst_row, src_row) in raw.chunks_exact_mut(dw).zip(src.as_raw().chunks_exact(sw)) {
        dst_row[..sw].copy_from_slice(src_row);
    }
}

/// Frames must have the calibrated size, or (with `pad`) fit inside it.
fn check_size(
    camera: &Camera,
    pad: bool,
    path: &Path,
    (width, height): (usize, usize),
) -> Result<(), CaptureError> {
    let (w, h) = (camera.width as usize, camera.height as usize);
    let ok = if pad { width <= w && height <= h } else { width == w && height == h };
    if ok {
        return Ok(());
    }
    Err(CaptureError::ImageSize {
        path: path.to_path_buf(),
        camera: camera.name.clone(),
        width,
        height,
        expected_width: camera.width,
        expected_height: camera.height,
    })
}

impl FrameSource for ManifestSource {
    fn len(&self) -> Option<usize> {
        Some(self.frame_count)
    }

    fn read_into(&mut self, index: usize, out: &mut FrameSet) -> Result<(), CaptureError> {
        if index >= self.frame_count {
            return Err(CaptureError::FrameOutOfRange { index, count: self.frame_count });
        }
        let n = self.rig.len();
        out.images.resize_with(n, || RgbImage::new(0, 0));
        out.images.truncate(n);
        let mut images = std::mem::take(&mut out.images);
        let result = (0..n).try_for_each(|k| {
            let file_index = self.manifest.first_frame(k) + index;
            self.read_camera(k, file_index, &mut images[k])
        });
        out.images = images;
        result?;
        out.index = index;
        out.timestamp = Timestamp::from_secs(index as f64 / self.fps);
        Ok(())
    }
}

impl Dataset for ManifestSource {
    fn path(&self) -> &Path {
        &self.manifest.path
    }

    fn rig(&self) -> &CameraRig {
        &self.rig
    }

    fn fps(&self) -> f64 {
        self.fps
    }

    fn frame_count(&self) -> usize {
        self.frame_count
    }

    fn workspace(&self) -> Workspace {
        self.workspace
    }

    fn plates_origin(&self) -> PlatesOrigin {
        self.plates_origin
    }

    fn plates(&mut self) -> Result<Option<Vec<RgbImage>>, CaptureError> {
        if self.plates.is_none() {
            self.plates = self.compute_plates()?;
        }
        Ok(self.plates.clone())
    }

    fn background_frames(&mut self) -> Result<Option<Vec<Vec<RgbImage>>>, CaptureError> {
        match self.plates_origin {
            PlatesOrigin::Files => self.background_samples(),
            PlatesOrigin::Recording { .. } => {
                Ok(self.plates()?.map(|plates| plates.into_iter().map(|p| vec![p]).collect()))
            }
            PlatesOrigin::None => Ok(None),
        }
    }

    fn has_masks(&self) -> bool {
        self.masks.is_some()
    }

    fn masks(&mut self, index: usize) -> Result<Option<Vec<Mask>>, CaptureError> {
        if index >= self.frame_count {
            return Err(CaptureError::FrameOutOfRange { index, count: self.frame_count });
        }
        let Some(files) = &self.masks else { return Ok(None) };
        let mut out = Vec::with_capacity(files.len());
        for (k, (camera, files)) in self.rig.cameras.iter().zip(files).enumerate() {
            let file_index = self.manifest.first_frame(k) + index;
            let mask = files.read(file_index)?;
            let path = files.0.get(file_index).map_or(Path::new(""), PathBuf::as_path);
            if self.manifest.cameras[k].pad
                && mask.width() <= camera.width as usize
                && mask.height() <= camera.height as usize
            {
                let mut padded = Mask::new(camera.width as usize, camera.height as usize);
                for y in 0..mask.height() {
                    for x in 0..mask.width() {
                        if mask.get(x, y) {
                            padded.set(x, y, true);
                        }
                    }
                }
                out.push(padded);
                continue;
            }
            check_size(camera, false, path, (mask.width(), mask.height()))?;
            out.push(mask);
        }
        Ok(Some(out))
    }

    fn frame_name(&self, index: usize) -> String {
        match self.streams.first() {
            Some(FrameStream::Images(files)) if files.len() > 1 => {
                let file_index = self.manifest.first_frame(0) + index;
                files
                    .get(file_index)
                    .and_then(|p| p.file_stem())
                    .map_or_else(|| format!("{index:06}"), |s| s.to_string_lossy().into_owned())
            }
            _ => format!("{index:06}"),
        }
    }
}

impl Dataset for DatasetSource {
    fn path(&self) -> &Path {
        self.dir()
    }

    fn rig(&self) -> &CameraRig {
        DatasetSource::rig(self)
    }

    fn fps(&self) -> f64 {
        DatasetSource::fps(self)
    }

    fn frame_count(&self) -> usize {
        DatasetSource::frame_count(self)
    }

    fn workspace(&self) -> Workspace {
        Workspace::default_box()
    }

    fn plates_origin(&self) -> PlatesOrigin {
        let all = self.rig().cameras.iter().all(|c| {
            ["png", "jpg", "jpeg"]
                .iter()
                .any(|e| self.dir().join("background").join(format!("{}.{e}", c.name)).is_file())
        });
        if all { PlatesOrigin::Files } else { PlatesOrigin::None }
    }

    fn plates(&mut self) -> Result<Option<Vec<RgbImage>>, CaptureError> {
        DatasetSource::plates(self)
    }

    fn has_masks(&self) -> bool {
        self.rig().cameras.iter().all(|c| self.dir().join("masks").join(&c.name).is_dir())
    }

    fn masks(&mut self, index: usize) -> Result<Option<Vec<Mask>>, CaptureError> {
        DatasetSource::masks(self, index)
    }

    fn frame_name(&self, index: usize) -> String {
        self.frame_paths(index)
            .and_then(|p| p.first().and_then(|f| f.file_stem()).map(|s| s.to_string_lossy().into_owned()))
            .unwrap_or_else(|| format!("{index:06}"))
    }
}
