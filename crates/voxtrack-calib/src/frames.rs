//! Reading the images a calibration looks at: image files, folders of them, and videos
//! (through OpenCV's `VideoCapture` with feature `opencv`, otherwise through the `ffmpeg`
//! program on `PATH`, decoding to PGM frames on a pipe).

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use image::GrayImage;

use crate::error::CalibError;

/// File extensions read as videos.
pub const VIDEO_EXTENSIONS: &[&str] = &["avi", "mp4", "mkv", "mov", "webm", "m4v", "mpg", "mpeg"];
/// File extensions read as images (in a folder).
pub const IMAGE_EXTENSIONS: &[&str] = &["png", "jpg", "jpeg", "pgm", "ppm", "pnm"];

/// One grey frame and a name for messages (`file.jpg`, `video.avi#17`).
#[derive(Debug, Clone)]
pub struct NamedFrame {
    /// The file, with `#frame` for a video frame.
    pub name: String,
    /// The frame, grey.
    pub image: GrayImage,
}

fn extension_of(path: &Path) -> String {
    path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default()
}

/// Reads every input: an image file, a folder (its image files in name order, numbers in names
/// compared as numbers), or a video (every `every`-th frame, from frame 0).
pub fn read_inputs(inputs: &[PathBuf], every: usize) -> Result<Vec<NamedFrame>, CalibError> {
    let every = every.max(1);
    let mut frames = Vec::new();
    for input in inputs {
        if input.is_dir() {
            let entries = std::fs::read_dir(input)
                .map_err(|e| CalibError::Read { file: input.clone(), message: e.to_string() })?;
            let mut files: Vec<PathBuf> = entries
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| IMAGE_EXTENSIONS.contains(&extension_of(p).as_str()))
                .collect();
            files.sort_by_key(|p| natural_key(p));
            if files.is_empty() {
                return Err(CalibError::Read {
                    file: input.clone(),
                    message: "the folder holds no image".into(),
                });
            }
            for f in files {
                frames.push(read_image(&f)?);
            }
        } else if VIDEO_EXTENSIONS.contains(&extension_of(input).as_str()) {
            for (i, image) in read_video(input)?.into_iter().enumerate() {
                if i % every == 0 {
                    frames.push(NamedFrame { name: format!("{}#{i}", input.display()), image });
                }
            }
        } else {
            frames.push(read_image(input)?);
        }
    }
    Ok(frames)
}

/// Sort key: the name with runs of digits compared as numbers (`frame_2` before `frame_10`).
fn natural_key(path: &Path) -> Vec<(String, u64)> {
    let name = path.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
    let mut key = Vec::new();
    let mut text = String::new();
    let mut digits = String::new();
    for ch in name.chars() {
        if ch.is_ascii_digit() {
            digits.push(ch);
        } else {
            if !digits.is_empty() {
                key.push((std::mem::take(&mut text), digits.parse().unwrap_or(u64::MAX)));
                digits.clear();
            }
            text.push(ch);
        }
    }
    key.push((text, digits.parse().unwrap_or(0)));
    key
}

/// One image file, grey.
pub fn read_image(path: &Path) -> Result<NamedFrame, CalibError> {
    let image = image::open(path)
        .map_err(|e| CalibError::Read { file: path.to_path_buf(), message: e.to_string() })?
        .to_luma8();
    Ok(NamedFrame { name: path.display().to_string(), image })
}

/// Every frame of a video, grey: OpenCV with feature `opencv`, else the `ffmpeg` program.
pub fn read_video(path: &Path) -> Result<Vec<GrayImage>, CalibError> {
    if !path.is_file() {
        return Err(CalibError::Read { file: path.to_path_buf(), message: "no such file".into() });
    }
    #[cfg(feature = "opencv")]
    {
        crate::cv::read_video_opencv(path)
    }
    #[cfg(not(feature = "opencv"))]
    {
        read_video_ffmpeg(path)
    }
}

/// Every frame of a video through the `ffmpeg` program (`ffmpeg -i FILE -fps_mode passthrough -f
/// image2pipe -vcodec pgm -`: every coded frame, none dropped or repeated), grey.
pub fn read_video_ffmpeg(path: &Path) -> Result<Vec<GrayImage>, CalibError> {
    let err = |message: String| CalibError::Read { file: path.to_path_buf(), message };
    let mut child = Command::new("ffmpeg")
        .args(["-v", "error", "-nostdin", "-i"])
        .arg(path)
        .args(["-fps_mode", "passthrough", "-f", "image2pipe", "-vcodec", "pgm", "-pix_fmt", "gray", "-"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| {
            err(format!(
                "cannot run `ffmpeg` to decode the video ({e}); install it (Debian: apt-get install ffmpeg) \
                 or build with --features opencv"
            ))
        })?;
    let mut bytes = Vec::new();
    if let Some(mut out) = child.stdout.take() {
        out.read_to_end(&mut bytes).map_err(|e| err(e.to_string()))?;
    }
    let output = child.wait_with_output().map_err(|e| err(e.to_string()))?;
    if !output.status.success() {
        return Err(err(format!("ffmpeg failed: {}", String::from_utf8_lossy(&output.stderr).trim())));
    }
    let frames = parse_pgm_stream(&bytes).ok_or_else(|| err("ffmpeg's PGM stream is malformed".into()))?;
    if frames.is_empty() {
        return Err(err("the video has no frame".into()));
    }
    Ok(frames)
}

/// Splits concatenated binary PGMs (`P5 W H 255\n` + W·H bytes each).
fn parse_pgm_stream(bytes: &[u8]) -> Option<Vec<GrayImage>> {
    let mut frames = Vec::new();
    let mut at = 0;
    while at < bytes.len() {
        let mut fields = Vec::new();
        let mut pos = at;
        while fields.len() < 4 {
            while pos < bytes.len() && bytes[pos].is_ascii_whitespace() {
                pos += 1;
            }
            let start = pos;
            while pos < bytes.len() && !bytes[pos].is_ascii_whitespace() {
                pos += 1;
            }
            if start == pos {
                return None;
            }
            fields.push(std::str::from_utf8(&bytes[start..pos]).ok()?.to_string());
        }
        pos += 1; // the single whitespace after maxval
        if fields[0] != "P5" || fields[3] != "255" {
            return None;
        }
        let (w, h): (u32, u32) = (fields[1].parse().ok()?, fields[2].parse().ok()?);
        let len = w as usize * h as usize;
        let data = bytes.get(pos..pos + len)?.to_vec();
        frames.push(GrayImage::from_raw(w, h, data)?);
        at = pos + len;
    }
    Some(frames)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn pgm_stream_splits_into_frames() {
        let mut bytes = b"P5\n2 1\n255\n".to_vec();
        bytes.extend([1, 2]);
        bytes.extend(b"P5 1 2 255\n");
        bytes.extend([3, 4]);
        let frames = parse_pgm_stream(&bytes).unwrap();
        assert_eq!(frames.len(), 2);
        assert_eq!(frames[1].as_raw(), &vec![3, 4]);
        assert!(parse_pgm_stream(b"P6 1 1 255\n\x00").is_none());
    }

    #[test]
    fn natural_order() {
        let mut v =
            [PathBuf::from("frame_10.jpg"), PathBuf::from("frame_2.jpg"), PathBuf::from("frame_1.jpg")];
        v.sort_by_key(|p| natural_key(p));
        assert_eq!(v[0], PathBuf::from("frame_1.jpg"));
        assert_eq!(v[2], PathBuf::from("frame_10.jpg"));
    }
}

/// Which checkerboard detector to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Detector {
    /// The pure-Rust detector ([`crate::detect_board`]).
    #[default]
    Ours,
    /// OpenCV's `findChessboardCorners` + `cornerSubPix` (feature `opencv`).
    #[cfg(feature = "opencv")]
    OpenCv,
    /// Ours, then OpenCV's where ours finds nothing (feature `opencv`).
    #[cfg(feature = "opencv")]
    OursThenOpenCv,
}

/// The boards found in a set of frames.
#[derive(Debug, Clone)]
pub struct Detections {
    /// One view per frame with a board, in frame order.
    pub views: Vec<crate::BoardView>,
    /// Names of the frames without one.
    pub missed: Vec<String>,
    /// The frames' size, pixels.
    pub width_px: u32,
    /// See [`Detections::width_px`].
    pub height_px: u32,
}

impl Detections {
    /// Frames looked at.
    pub fn total(&self) -> usize {
        self.views.len() + self.missed.len()
    }
}

/// OpenCV's corners as a complete [`crate::BoardCorners`].
#[cfg(feature = "opencv")]
fn complete(corners_px: Vec<nalgebra::Point2<f64>>) -> crate::BoardCorners {
    crate::BoardCorners { corner_ids: (0..corners_px.len()).collect(), corners_px }
}

/// Runs `detector` on every frame (all of one size); with ours, boards with missing corners
/// count when [`crate::DetectorConfig::min_corner_fraction`] allows them.
pub fn detect_all(
    frames: &[NamedFrame],
    board: &crate::Board,
    detector: Detector,
    config: &crate::DetectorConfig,
) -> Result<Detections, CalibError> {
    let Some(first) = frames.first() else {
        return Err(CalibError::Read { file: PathBuf::new(), message: "no input frames".into() });
    };
    let (width_px, height_px) = (first.image.width(), first.image.height());
    let mut views = Vec::new();
    let mut missed = Vec::new();
    for f in frames {
        if (f.image.width(), f.image.height()) != (width_px, height_px) {
            return Err(CalibError::ViewMismatch {
                view: f.name.clone(),
                field: "image size",
                value: format!("{}x{}", f.image.width(), f.image.height()),
                expected: format!("{width_px}x{height_px} (the first frame's)"),
            });
        }
        let found = match detector {
            Detector::Ours => crate::detect_board_corners(&f.image, board, config),
            #[cfg(feature = "opencv")]
            Detector::OpenCv => crate::cv::detect_board_opencv(&f.image, board)?.map(complete),
            #[cfg(feature = "opencv")]
            Detector::OursThenOpenCv => match crate::detect_board_corners(&f.image, board, config) {
                Some(c) => Some(c),
                None => crate::cv::detect_board_opencv(&f.image, board)?.map(complete),
            },
        };
        match found {
            Some(corners) => views.push(crate::BoardView::partial(f.name.clone(), corners)),
            None => missed.push(f.name.clone()),
        }
    }
    Ok(Detections { views, missed, width_px, height_px })
}
