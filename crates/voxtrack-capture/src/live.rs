//! Live V4L2 cameras (feature `v4l`, crate `v4l`).
//!
//! [`V4lSource`] opens one device per rig camera (`/dev/videoN`), asks for the calibrated size
//! in YUYV (else MJPEG), and on every [`FrameSource::read_into`] takes the next frame of each
//! device in turn: the frames of one set are as close in time as sequential dequeuing makes
//! them (no hardware sync). Untested on hardware: no camera was attached where it was built.

use std::path::{Path, PathBuf};
use std::time::Instant;

use v4l::FourCC;
use v4l::buffer::Type;
use v4l::io::mmap::Stream;
use v4l::io::traits::CaptureStream;
use v4l::prelude::Device;
use v4l::video::Capture;
use voxtrack_camera::CameraRig;
use voxtrack_core::{FrameSet, RgbImage, Timestamp};

use crate::{CaptureError, FrameSource};

/// Kernel buffers per device.
const BUFFERS_PER_DEVICE: u32 = 4;

fn device_error(path: &Path, what: &str, e: impl std::fmt::Display) -> CaptureError {
    CaptureError::Video { path: path.to_path_buf(), message: format!("{what}: {e}") }
}

struct LiveCamera {
    path: PathBuf,
    stream: Stream<'static>,
    width: usize,
    height: usize,
    fourcc: FourCC,
    // The device must outlive its stream's buffers: kept beside it.
    _device: Device,
}

/// Live cameras, one V4L2 device per rig camera.
pub struct V4lSource {
    rig: CameraRig,
    cameras: Vec<LiveCamera>,
    started: Instant,
}

impl std::fmt::Debug for V4lSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let paths: Vec<&Path> = self.cameras.iter().map(|c| c.path.as_path()).collect();
        f.debug_struct("V4lSource").field("devices", &paths).finish()
    }
}

impl V4lSource {
    /// Opens `devices[k]` for camera `k` of `rig` at its calibrated size.
    pub fn open(rig: CameraRig, devices: &[PathBuf]) -> Result<Self, CaptureError> {
        if devices.len() != rig.len() {
            return Err(CaptureError::FrameCount {
                dir: devices.first().cloned().unwrap_or_default(),
                camera: "devices".into(),
                frames: devices.len(),
                first: "rig cameras".into(),
                first_frames: rig.len(),
            });
        }
        let mut cameras = Vec::with_capacity(devices.len());
        for (camera, path) in rig.cameras.iter().zip(devices) {
            let device = Device::with_path(path).map_err(|e| device_error(path, "opening", e))?;
            let mut format = device.format().map_err(|e| device_error(path, "reading the format", e))?;
            format.width = camera.width;
            format.height = camera.height;
            format.fourcc = FourCC::new(b"YUYV");
            let mut got = device.set_format(&format).map_err(|e| device_error(path, "setting YUYV", e))?;
            if got.fourcc != FourCC::new(b"YUYV") {
                format.fourcc = FourCC::new(b"MJPG");
                got = device.set_format(&format).map_err(|e| device_error(path, "setting MJPG", e))?;
            }
            if got.width != camera.width || got.height != camera.height {
                return Err(CaptureError::ImageSize {
                    path: path.clone(),
                    camera: camera.name.clone(),
                    width: got.width as usize,
                    height: got.height as usize,
                    expected_width: camera.width,
                    expected_height: camera.height,
                });
            }
            let stream = Stream::with_buffers(&device, Type::VideoCapture, BUFFERS_PER_DEVICE)
                .map_err(|e| device_error(path, "mapping buffers", e))?;
            cameras.push(LiveCamera {
                path: path.clone(),
                stream,
                width: got.width as usize,
                height: got.height as usize,
                fourcc: got.fourcc,
                _device: device,
            });
        }
        Ok(Self { rig, cameras, started: Instant::now() })
    }

    /// The rig.
    pub fn rig(&self) -> &CameraRig {
        &self.rig
    }
}

/// YUYV (4:2:2) → RGB, BT.601 studio range.
pub fn rgb_from_yuyv(yuyv: &[u8], width: usize, height: usize, out: &mut RgbImage) -> bool {
    if yuyv.len() < width * height * 2 || !width.is_multiple_of(2) {
        return false;
    }
    if out.width() != width || out.height() != height {
        *out = RgbImage::new(width, height);
    }
    let clamp = |v: f32| v.clamp(0.0, 255.0) as u8;
    for (src, dst) in yuyv.chunks_exact(4).zip(out.as_raw_mut().chunks_exact_mut(6)) {
        let (u, v) = (f32::from(src[1]) - 128.0, f32::from(src[3]) - 128.0);
        for (i, y) in [src[0], src[2]].into_iter().enumerate() {
            let y = 1.164 * (f32::from(y) - 16.0);
            dst[i * 3] = clamp(y + 1.596 * v);
            dst[i * 3 + 1] = clamp(y - 0.392 * u - 0.813 * v);
            dst[i * 3 + 2] = clamp(y + 2.017 * u);
        }
    }
    true
}

impl FrameSource for V4lSource {
    fn len(&self) -> Option<usize> {
        None
    }

    /// Takes the next frame of every device (`index` only numbers the set).
    fn read_into(&mut self, index: usize, out: &mut FrameSet) -> Result<(), CaptureError> {
        out.images.resize_with(self.cameras.len(), || RgbImage::new(0, 0));
        for (camera, image) in self.cameras.iter_mut().zip(out.images.iter_mut()) {
            let (buffer, _meta) =
                camera.stream.next().map_err(|e| device_error(&camera.path, "dequeuing a frame", e))?;
            if camera.fourcc == FourCC::new(b"MJPG") {
                let decoded = image::load_from_memory_with_format(buffer, image::ImageFormat::Jpeg)
                    .map_err(|e| device_error(&camera.path, "decoding MJPEG", e))?
                    .to_rgb8();
                *image = RgbImage::from_raw(camera.width, camera.height, decoded.into_raw())
                    .map_err(|e| device_error(&camera.path, "MJPEG frame", e))?;
            } else if !rgb_from_yuyv(buffer, camera.width, camera.height, image) {
                return Err(device_error(&camera.path, "YUYV frame", format!("{} bytes", buffer.len())));
            }
        }
        out.index = index;
        out.timestamp = Timestamp::from_secs(self.started.elapsed().as_secs_f64());
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    #[test]
    fn a_missing_device_is_an_error_naming_it() {
        let intrinsics =
            voxtrack_camera::Intrinsics { fx_px: 1.0, fy_px: 1.0, cx_px: 1.0, cy_px: 1.0, skew_px: 0.0 };
        let camera = voxtrack_camera::Camera::look_at(
            "c",
            4,
            2,
            intrinsics,
            &nalgebra::Point3::new(0.0, -3.0, 1.0),
            &nalgebra::Point3::new(0.0, 0.0, 1.0),
            &nalgebra::Vector3::z(),
        )
        .unwrap();
        let rig = CameraRig::new(vec![camera]);
        let e = V4lSource::open(rig, &[PathBuf::from("/dev/video-none-here")]).unwrap_err().to_string();
        assert!(e.contains("/dev/video-none-here"), "{e}");
    }

    #[test]
    fn grey_yuyv_is_grey_rgb() {
        let mut out = RgbImage::new(0, 0);
        assert!(rgb_from_yuyv(&[126, 128, 126, 128], 2, 1, &mut out));
        assert_eq!(out.get(0, 0), Some([128, 128, 128]));
        assert!(!rgb_from_yuyv(&[0; 3], 2, 1, &mut out));
    }
}
