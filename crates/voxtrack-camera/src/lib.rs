//! Cameras: pinhole model with OpenCV distortion, rigs, triangulation, calibration files.
//!
//! Entry points:
//! - [`Camera`] ([`Camera::project`], [`Camera::unproject`], [`Camera::world_from_camera`]) and
//!   [`CameraRig`];
//! - calibration files ([`calibration`]): [`load_any`] reads any supported format (native
//!   `calibration.toml`, Pose2Sim / Anipose `Calib.toml`, OpenCV FileStorage XML / YAML,
//!   3×4 projection-matrix XML, Qualisys `.qca.txt`); [`read_rig`] / [`write_rig`] the native
//!   format; [`convert_world_up`] turns a rig's world to z-up;
//! - [`triangulate`] / [`triangulate_weighted`]: multi-view DLT + Levenberg–Marquardt.
//!
//! # Conventions
//! - World frame: right-handed, metres, z up. Camera frame: OpenCV (x right, y down, z forward).
//! - `camera_from_world` maps world points into the camera frame; `world_from_camera` is its inverse.
//! - Pixels: origin top-left, pixel centres at integer coordinates.
//! - Distortion: OpenCV's k1 k2 p1 p2 k3 applied to normalized coordinates (x/z, y/z).
//!   [`Camera::project`] returns `None` behind the camera; [`Camera::project_checked`] also
//!   where a strong barrel model folds back ([`Distortion::fold_radius2`]), past which points
//!   far outside the field of view would wrap into the image; [`Camera::unproject`] inverts it by Newton's
//!   method (round trip < 1e-10 px over the utrecht images), [`Camera::try_unproject`] says
//!   when a pixel has no undistorted point (the extreme corners of utrecht cam4).
//! - All geometry in `f64`.
//! - Errors: one enum, [`CameraError`], whose file variants carry a [`Location`] (file, line,
//!   camera) plus the field and the value.

pub mod calibration;
mod camera;
mod error;
mod triangulate;

pub use calibration::{
    CalibrationFormat, ImageSize, ImportOptions, UpAxis, convert_world_up, load_any, load_any_with,
    load_many, read_rig, rig_from_toml_str, rig_to_toml_string, write_rig,
};
pub use camera::{Camera, CameraRig, Distortion, Intrinsics, UNDISTORT_RESIDUAL_TOLERANCE};
pub use error::{CameraError, Location};
pub use triangulate::{
    Observation, REFINE_MAX_ITERATIONS, REFINE_STEP_TOLERANCE_M, Triangulated, refine_point, triangulate,
    triangulate_dlt, triangulate_weighted,
};
