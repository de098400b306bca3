//! The `dataset.toml` manifest: where a recording's frames, calibrations, plates and masks are.
//!
//! ```toml
//! fps = 25.0            # optional: frame rate (default: the videos', else 30)
//! start_frame = 0       # optional: first frame used (of every camera, before offsets)
//! frame_count = 100     # optional: at most this many frame sets
//! [calibration]
//! units = "mm"          # units of unit-less calibration files (OpenCV, P-matrix): "m" (default), "mm", "cm"
//! up = "-z"             # the calibration world's up axis: "+z" (default), "-z", "+y", "-y", "+x", "-x"
//! file = "calib.toml"   # optional: one rig file for every camera without its own `calibration`
//! [workspace]           # optional box in our world (metres, z up); default: found from the cameras
//! min = [-1.5, -1.5, 0.0]
//! max = [1.5, 1.5, 2.2]
//! [background]          # optional: how plates are learnt from video or from the recording itself
//! samples = 25          # frames sampled evenly for the per-pixel temporal median
//! [[cameras]]
//! name = "cam1"
//! calibration = "cam1/config.xml"     # any supported format (detected from content); a rig file
//!                                     # with several cameras gives the camera of this name
//! frames = "cam1/video.avi"           # a video file (feature `video`), an image, or a folder of images
//! background = "cam1/background.avi"  # optional: video, image or folder of empty-scene frames
//! masks = "silhouettes/cam1"          # optional: given silhouettes (image or folder; non-zero = person)
//! offset_frames = 0                   # optional: this camera's frame k is the others' frame k - offset
//! pad = false                         # optional: pad frames smaller than the calibration (right/bottom)
//! ```
//!
//! Paths are relative to the manifest's folder. Every error names the manifest, the field
//! (`cameras[2].frames`) and the value.

use std::path::{Path, PathBuf};

use serde::Deserialize;
use voxtrack_camera::UpAxis;

use crate::CaptureError;

/// File name looked for when `open` is given a directory.
pub const MANIFEST_FILE_NAME: &str = "dataset.toml";

/// Default number of frames sampled for a temporal-median plate.
pub const DEFAULT_BACKGROUND_SAMPLES: usize = 25;

/// Most frames a temporal-median plate may sample (memory: samples × image size).
pub const MAX_BACKGROUND_SAMPLES: usize = 255;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawManifest {
    fps: Option<f64>,
    start_frame: Option<i64>,
    frame_count: Option<i64>,
    #[serde(default)]
    calibration: RawCalibration,
    workspace: Option<RawWorkspace>,
    #[serde(default)]
    background: RawBackground,
    #[serde(default)]
    cameras: Vec<RawCamera>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCalibration {
    units: Option<String>,
    up: Option<String>,
    file: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawWorkspace {
    min: [f64; 3],
    max: [f64; 3],
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBackground {
    samples: Option<i64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCamera {
    name: String,
    calibration: Option<String>,
    frames: String,
    background: Option<String>,
    masks: Option<String>,
    offset_frames: Option<i64>,
    pad: Option<bool>,
}

/// One camera of a manifest, paths resolved against the manifest's folder.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraEntry {
    /// Camera name (unique in the manifest).
    pub name: String,
    /// Calibration file (the camera's own, else the manifest's `calibration.file`).
    pub calibration: PathBuf,
    /// Video file, image or folder of images.
    pub frames: PathBuf,
    /// Empty-scene plates: video, image or folder.
    pub background: Option<PathBuf>,
    /// Given silhouettes: image or folder.
    pub masks: Option<PathBuf>,
    /// Frame set `i` reads this camera's frame `start_frame + i + offset_frames` (a camera
    /// that started recording earlier than the others has a positive offset).
    pub offset_frames: i64,
    /// Pad frames smaller than the calibrated size with black on the right and bottom.
    pub pad: bool,
}

/// A parsed, checked `dataset.toml`.
#[derive(Debug, Clone, PartialEq)]
pub struct Manifest {
    /// The manifest file.
    pub path: PathBuf,
    /// Frame rate, when the manifest sets one.
    pub fps: Option<f64>,
    /// First frame used.
    pub start_frame: usize,
    /// At most this many frame sets.
    pub frame_count: Option<usize>,
    /// Metres per unit of unit-less calibration files.
    pub metres_per_unit: f64,
    /// The calibration world's up axis.
    pub up: UpAxis,
    /// Workspace box in our world (metres, z up), when given.
    pub workspace: Option<([f64; 3], [f64; 3])>,
    /// Frames sampled for temporal-median plates.
    pub background_samples: usize,
    /// The cameras, in manifest order.
    pub cameras: Vec<CameraEntry>,
}

fn invalid(
    path: &Path,
    field: impl Into<String>,
    value: impl Into<String>,
    reason: impl Into<String>,
) -> CaptureError {
    CaptureError::Manifest {
        path: path.to_path_buf(),
        field: field.into(),
        value: value.into(),
        reason: reason.into(),
    }
}

/// Metres per unit for a `units` value.
pub fn metres_per_unit(units: &str) -> Option<f64> {
    match units.trim().to_ascii_lowercase().as_str() {
        "m" | "metre" | "metres" | "meter" | "meters" => Some(1.0),
        "cm" | "centimetre" | "centimetres" | "centimeter" | "centimeters" => Some(1e-2),
        "mm" | "millimetre" | "millimetres" | "millimeter" | "millimeters" => Some(1e-3),
        _ => None,
    }
}

impl Manifest {
    /// Reads and checks a manifest file.
    pub fn read(path: impl AsRef<Path>) -> Result<Self, CaptureError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path)
            .map_err(|source| CaptureError::Io { path: path.to_path_buf(), source })?;
        Self::from_str_at(&text, path)
    }

    /// Parses manifest text; `path` locates relative paths and names the file in errors.
    pub fn from_str_at(text: &str, path: &Path) -> Result<Self, CaptureError> {
        let raw: RawManifest = toml::from_str(text).map_err(|e| {
            let line = e.span().map(|s| text[..s.start.min(text.len())].lines().count().max(1));
            CaptureError::ManifestSyntax { path: path.to_path_buf(), line, message: e.message().to_string() }
        })?;
        let base = path.parent().unwrap_or(Path::new("."));
        let resolve = |p: &str| base.join(p);

        if let Some(fps) = raw.fps
            && !(fps.is_finite() && fps > 0.0)
        {
            return Err(invalid(path, "fps", fps.to_string(), "must be a positive number"));
        }
        let non_negative = |field: &str, v: Option<i64>| -> Result<Option<usize>, CaptureError> {
            match v {
                None => Ok(None),
                Some(v) => usize::try_from(v)
                    .map(Some)
                    .map_err(|_| invalid(path, field, v.to_string(), "must be zero or more")),
            }
        };
        let start_frame = non_negative("start_frame", raw.start_frame)?.unwrap_or(0);
        let frame_count = non_negative("frame_count", raw.frame_count)?;
        if frame_count == Some(0) {
            return Err(invalid(path, "frame_count", "0", "must be at least 1"));
        }
        let metres_per_unit = match &raw.calibration.units {
            None => 1.0,
            Some(u) => metres_per_unit(u).ok_or_else(|| {
                invalid(path, "calibration.units", u.clone(), "expected \"m\", \"cm\" or \"mm\"")
            })?,
        };
        let up = match &raw.calibration.up {
            None => UpAxis::PosZ,
            Some(u) => {
                u.parse().map_err(|reason: String| invalid(path, "calibration.up", u.clone(), reason))?
            }
        };
        let workspace = match raw.workspace {
            None => None,
            Some(w) => {
                if w.min.iter().chain(&w.max).any(|v| !v.is_finite()) {
                    return Err(invalid(
                        path,
                        "workspace",
                        format!("{:?} .. {:?}", w.min, w.max),
                        "not finite",
                    ));
                }
                if (0..3).any(|a| w.min[a] >= w.max[a]) {
                    return Err(invalid(
                        path,
                        "workspace.max",
                        format!("{:?}", w.max),
                        format!("must exceed workspace.min {:?} on every axis", w.min),
                    ));
                }
                Some((w.min, w.max))
            }
        };
        let background_samples = match raw.background.samples {
            None => DEFAULT_BACKGROUND_SAMPLES,
            Some(s) if (1..=MAX_BACKGROUND_SAMPLES as i64).contains(&s) => s as usize,
            Some(s) => {
                return Err(invalid(
                    path,
                    "background.samples",
                    s.to_string(),
                    format!("must be 1–{MAX_BACKGROUND_SAMPLES}"),
                ));
            }
        };
        if raw.cameras.is_empty() {
            return Err(invalid(path, "cameras", "[]", "no [[cameras]] entries"));
        }
        let mut cameras: Vec<CameraEntry> = Vec::with_capacity(raw.cameras.len());
        for (k, c) in raw.cameras.into_iter().enumerate() {
            let field = |f: &str| format!("cameras[{k}].{f}");
            if c.name.trim().is_empty() {
                return Err(invalid(path, field("name"), c.name, "must not be empty"));
            }
            if cameras.iter().any(|o| o.name == c.name) {
                return Err(invalid(path, field("name"), c.name, "another camera has this name"));
            }
            let calibration = match (&c.calibration, &raw.calibration.file) {
                (Some(own), _) => resolve(own),
                (None, Some(shared)) => resolve(shared),
                (None, None) => {
                    return Err(invalid(
                        path,
                        field("calibration"),
                        "",
                        "missing (and no calibration.file for every camera)",
                    ));
                }
            };
            let offset_frames = c.offset_frames.unwrap_or(0);
            if (start_frame as i64).checked_add(offset_frames).is_none_or(|s| s < 0) {
                return Err(invalid(
                    path,
                    field("offset_frames"),
                    offset_frames.to_string(),
                    format!("start_frame {start_frame} + offset_frames must not be negative"),
                ));
            }
            let entry = CameraEntry {
                name: c.name,
                calibration,
                frames: resolve(&c.frames),
                background: c.background.as_deref().map(resolve),
                masks: c.masks.as_deref().map(resolve),
                offset_frames,
                pad: c.pad.unwrap_or(false),
            };
            for (f, p) in [
                ("calibration", Some(&entry.calibration)),
                ("frames", Some(&entry.frames)),
                ("background", entry.background.as_ref()),
                ("masks", entry.masks.as_ref()),
            ] {
                if let Some(p) = p
                    && !p.exists()
                {
                    return Err(CaptureError::MissingFile {
                        manifest: path.to_path_buf(),
                        field: field(f),
                        path: p.clone(),
                    });
                }
            }
            cameras.push(entry);
        }
        Ok(Self {
            path: path.to_path_buf(),
            fps: raw.fps,
            start_frame,
            frame_count,
            metres_per_unit,
            up,
            workspace,
            background_samples,
            cameras,
        })
    }

    /// The first frame of camera `k` that frame set 0 reads.
    pub fn first_frame(&self, camera: usize) -> usize {
        let offset = self.cameras.get(camera).map_or(0, |c| c.offset_frames);
        (self.start_frame as i64 + offset).max(0) as usize
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    fn parse(text: &str, dir: &Path) -> Result<Manifest, CaptureError> {
        Manifest::from_str_at(text, &dir.join("dataset.toml"))
    }

    #[test]
    fn errors_name_field_and_value() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("c.toml"), "").unwrap();
        std::fs::create_dir(dir.path().join("f")).unwrap();
        let cam = "[[cameras]]\nname = \"a\"\ncalibration = \"c.toml\"\nframes = \"f\"\n";
        let e = parse(&format!("[calibration]\nunits = \"km\"\n{cam}"), dir.path()).unwrap_err().to_string();
        assert!(e.contains("calibration.units") && e.contains("km"), "{e}");
        let e =
            parse(&format!("[calibration]\nup = \"sideways\"\n{cam}"), dir.path()).unwrap_err().to_string();
        assert!(e.contains("calibration.up") && e.contains("sideways"), "{e}");
        let e = parse(&format!("fps = -3.0\n{cam}"), dir.path()).unwrap_err().to_string();
        assert!(e.contains("fps") && e.contains("-3"), "{e}");
        let e =
            parse(&format!("[workspace]\nmin = [0.0, 0.0, 1.0]\nmax = [1.0, 1.0, 0.5]\n{cam}"), dir.path())
                .unwrap_err()
                .to_string();
        assert!(e.contains("workspace.max"), "{e}");
        let e =
            parse("[[cameras]]\nname = \"a\"\ncalibration = \"c.toml\"\nframes = \"nothing\"\n", dir.path())
                .unwrap_err()
                .to_string();
        assert!(e.contains("cameras[0].frames") && e.contains("nothing"), "{e}");
        let e = parse(&format!("{cam}{cam}"), dir.path()).unwrap_err().to_string();
        assert!(e.contains("cameras[1].name"), "{e}");
        let e = parse(&format!("{cam}offset_frames = -2\n"), dir.path()).unwrap_err().to_string();
        assert!(e.contains("cameras[0].offset_frames") && e.contains("-2"), "{e}");
        let e = parse(&format!("{cam}colour = 3\n"), dir.path()).unwrap_err().to_string();
        assert!(e.contains("colour") && e.contains("line"), "{e}");
        let e = parse("", dir.path()).unwrap_err().to_string();
        assert!(e.contains("cameras"), "{e}");
    }

    #[test]
    fn defaults_and_relative_paths() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("rig.toml"), "").unwrap();
        std::fs::create_dir(dir.path().join("f")).unwrap();
        let m = parse(
            "start_frame = 3\n[calibration]\nfile = \"rig.toml\"\nunits = \"mm\"\nup = \"-z\"\n\
             [[cameras]]\nname = \"a\"\nframes = \"f\"\noffset_frames = 2\n",
            dir.path(),
        )
        .unwrap();
        assert_eq!(m.metres_per_unit, 1e-3);
        assert_eq!(m.up, UpAxis::NegZ);
        assert_eq!(m.cameras[0].calibration, dir.path().join("rig.toml"));
        assert_eq!(m.first_frame(0), 5);
        assert_eq!(m.background_samples, DEFAULT_BACKGROUND_SAMPLES);
        assert!(m.workspace.is_none());
    }
}
