//! Cameras: pinhole model with OpenCV distortion, rigs, triangulation, calibration files.
//!
//! # Conventions
//! - World frame: right-handed, metres, z up. Camera frame: OpenCV (x right, y down, z forward).
//! - `camera_from_world` maps world points into the camera frame; `world_from_camera` is its inverse.
//! - Pixels: origin top-left, pixel centres at integer coordinates.
//! - Distortion: OpenCV's k1 k2 p1 p2 k3 applied to normalized coordinates (x/z, y/z).
//! - All geometry in `f64`.

mod camera;

pub use camera::{Camera, CameraRig, Distortion, Intrinsics};
