//! The virtual camera rig: a ring of cameras aimed at the workspace centre.
//!
//! With four cameras the default ring is not even: cameras at azimuths 0°, 90°, 225° and
//! 315° ([`RingLayout::AllRound`], the middles of two adjacent walls and the two corners
//! opposite them). Every direction is then seen from within 45°, no two cameras look along
//! one line, and the visual hull is tighter than with four cameras 90° apart: in
//! `voxtrack-hull`'s rig study (exact masks, 128³) the hull's IoU against the body is 0.772 on
//! average against 0.655 for the four room corners, and the fitter started from the truth
//! errs 39.0 mm instead of 50.5 mm (`fit_from_truth` on CMU 131_01). Other camera counts are
//! spread evenly.

use crate::SynthError;
use nalgebra::{Isometry3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use voxtrack_camera::{Camera, CameraRig, Distortion, Intrinsics};

/// Default number of cameras.
pub const DEFAULT_CAMERA_COUNT: usize = 4;
/// Default image width, pixels (VGA).
pub const DEFAULT_WIDTH_PX: u32 = 640;
/// Default image height, pixels (VGA).
pub const DEFAULT_HEIGHT_PX: u32 = 480;
/// Default focal length, pixels (≈ 65° horizontal field of view at VGA).
pub const DEFAULT_FOCAL_PX: f64 = 500.0;
/// Default ring radius, metres.
pub const DEFAULT_RING_RADIUS_M: f64 = 3.5;
/// Default camera height above the floor, metres.
pub const DEFAULT_CAMERA_HEIGHT_M: f64 = 2.3;
/// Default height of the point the cameras aim at, metres (workspace centre).
pub const DEFAULT_TARGET_HEIGHT_M: f64 = 1.0;
/// Default first radial distortion coefficient (mild barrel: ≈ 3 % at the image corners).
pub const DEFAULT_K1: f64 = -0.05;
/// Default second radial distortion coefficient.
pub const DEFAULT_K2: f64 = 0.01;

/// Default azimuths (degrees, from `first_azimuth_rad`) of the four cameras of
/// [`RingLayout::AllRound`].
pub const ALL_ROUND_4_AZIMUTHS_DEG: [f64; 4] = [0.0, 90.0, 225.0, 315.0];

/// How the ring's cameras are spread in azimuth.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RingLayout {
    /// `camera_count` cameras evenly spaced from `first_azimuth_rad`.
    Even,
    /// Four cameras at [`ALL_ROUND_4_AZIMUTHS_DEG`] from `first_azimuth_rad` (the
    /// recommended four-camera layout); any other count falls back to [`RingLayout::Even`].
    #[default]
    AllRound,
}

/// Where one camera stands and what it looks at (world metres, z up).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraPlacement {
    /// Optical centre.
    pub centre_m: Point3<f64>,
    /// A point on the optical axis.
    pub target_m: Point3<f64>,
}

/// How to lay out the virtual rig. [`RigSpec::default`] is the ring described in the crate docs.
#[derive(Debug, Clone, PartialEq)]
pub struct RigSpec {
    /// Number of cameras on the ring (ignored when `placements` is set).
    pub camera_count: usize,
    /// Image width, pixels.
    pub width_px: u32,
    /// Image height, pixels.
    pub height_px: u32,
    /// Focal length (fx = fy), pixels; the principal point is the image centre.
    pub focal_px: f64,
    /// Ring radius, metres.
    pub ring_radius_m: f64,
    /// Camera height above the floor, metres.
    pub camera_height_m: f64,
    /// The point every ring camera aims at.
    pub target_m: Point3<f64>,
    /// Azimuth of the first camera (radians from +x towards +y).
    pub first_azimuth_rad: f64,
    /// How the others follow (default [`RingLayout::AllRound`], even for counts other than 4).
    pub layout: RingLayout,
    /// Lens distortion, the same for every camera.
    pub distortion: Distortion,
    /// Explicit placements; when `Some`, they replace the ring (one camera each).
    pub placements: Option<Vec<CameraPlacement>>,
}

impl Default for RigSpec {
    fn default() -> Self {
        Self {
            camera_count: DEFAULT_CAMERA_COUNT,
            width_px: DEFAULT_WIDTH_PX,
            height_px: DEFAULT_HEIGHT_PX,
            focal_px: DEFAULT_FOCAL_PX,
            ring_radius_m: DEFAULT_RING_RADIUS_M,
            camera_height_m: DEFAULT_CAMERA_HEIGHT_M,
            target_m: Point3::new(0.0, 0.0, DEFAULT_TARGET_HEIGHT_M),
            first_azimuth_rad: 0.0,
            layout: RingLayout::AllRound,
            distortion: Distortion { k1: DEFAULT_K1, k2: DEFAULT_K2, p1: 0.0, p2: 0.0, k3: 0.0 },
            placements: None,
        }
    }
}

impl RigSpec {
    /// This spec with another image size, the focal length scaled with the width so that the
    /// field of view stays the same (what `--width/--height` should do).
    pub fn with_image_size(self, width_px: u32, height_px: u32) -> Self {
        let focal_px = self.focal_px * f64::from(width_px) / f64::from(self.width_px.max(1));
        Self { width_px, height_px, focal_px, ..self }
    }

    /// The camera placements this spec describes (the ring unless `placements` is set).
    pub fn placements(&self) -> Vec<CameraPlacement> {
        if let Some(p) = &self.placements {
            return p.clone();
        }
        let n = self.camera_count;
        let all_round = self.layout == RingLayout::AllRound && n == ALL_ROUND_4_AZIMUTHS_DEG.len();
        (0..n)
            .map(|i| {
                let step = if all_round {
                    ALL_ROUND_4_AZIMUTHS_DEG[i].to_radians()
                } else {
                    std::f64::consts::TAU * i as f64 / n as f64
                };
                let azimuth = self.first_azimuth_rad + step;
                CameraPlacement {
                    centre_m: Point3::new(
                        self.target_m.x + self.ring_radius_m * azimuth.cos(),
                        self.target_m.y + self.ring_radius_m * azimuth.sin(),
                        self.camera_height_m,
                    ),
                    target_m: self.target_m,
                }
            })
            .collect()
    }

    /// Builds the rig; cameras are named `cam00`, `cam01`, …
    pub fn build(&self) -> Result<CameraRig, SynthError> {
        if self.width_px == 0 || self.height_px == 0 {
            return Err(SynthError::Config {
                field: "width_px/height_px",
                value: format!("{}x{}", self.width_px, self.height_px),
                reason: "image size must be positive",
            });
        }
        if !(self.focal_px.is_finite() && self.focal_px > 0.0) {
            return Err(SynthError::Config {
                field: "focal_px",
                value: self.focal_px.to_string(),
                reason: "must be positive",
            });
        }
        let placements = self.placements();
        if placements.is_empty() {
            return Err(SynthError::Config {
                field: "camera_count",
                value: "0".into(),
                reason: "need at least one camera",
            });
        }
        let mut cameras = Vec::with_capacity(placements.len());
        for (i, p) in placements.iter().enumerate() {
            let camera_from_world =
                camera_from_world_looking_at(&p.centre_m, &p.target_m).ok_or_else(|| SynthError::Config {
                    field: "placements",
                    value: format!("camera {i} at {:?} looking at {:?}", p.centre_m, p.target_m),
                    reason: "a camera must not look straight up or down, nor at its own centre",
                })?;
            cameras.push(Camera {
                name: format!("cam{i:02}"),
                width: self.width_px,
                height: self.height_px,
                intrinsics: Intrinsics {
                    fx_px: self.focal_px,
                    fy_px: self.focal_px,
                    cx_px: (f64::from(self.width_px) - 1.0) / 2.0,
                    cy_px: (f64::from(self.height_px) - 1.0) / 2.0,
                    skew_px: 0.0,
                },
                distortion: self.distortion,
                camera_from_world,
            });
        }
        Ok(CameraRig::new(cameras))
    }
}

/// The OpenCV-convention `camera_from_world` of a camera at `centre` looking at `target`
/// with world z up on the image's top (x right, y down, z forward).
/// `None` if the view direction is (nearly) vertical or zero.
pub fn camera_from_world_looking_at(centre: &Point3<f64>, target: &Point3<f64>) -> Option<Isometry3<f64>> {
    const MIN_HORIZONTAL: f64 = 1e-6;
    let forward = (target - centre).try_normalize(MIN_HORIZONTAL)?;
    let right = forward.cross(&Vector3::z()).try_normalize(MIN_HORIZONTAL)?;
    let down = forward.cross(&right);
    // Rows of camera_from_world's rotation are the camera axes in world coordinates.
    let rotation = Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_rows(&[
        right.transpose(),
        down.transpose(),
        forward.transpose(),
    ]));
    let rotation = UnitQuaternion::from_rotation_matrix(&rotation);
    let translation = Translation3::from(-(rotation * centre.coords));
    Some(Isometry3::from_parts(translation, rotation))
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    #[test]
    fn default_rig_sees_the_target_at_the_image_centre() {
        let rig = RigSpec::default().build().unwrap();
        assert_eq!(rig.len(), 4);
        for camera in &rig.cameras {
            let c = camera.centre();
            let radius = (c.x * c.x + c.y * c.y).sqrt();
            assert!((3.0..=4.0).contains(&radius));
            assert!((2.0..=2.5).contains(&c.z));
            let p = camera.project(&Point3::new(0.0, 0.0, 1.0)).unwrap();
            assert!((p.x - 319.5).abs() < 1e-6 && (p.y - 239.5).abs() < 1e-6, "{p:?}");
            // World up is image up.
            let above = camera.project(&Point3::new(0.0, 0.0, 1.5)).unwrap();
            assert!(above.y < p.y);
            // Feet and head of a person at the workspace centre are in view.
            assert!(camera.contains(&camera.project(&Point3::new(0.0, 0.0, 0.0)).unwrap()));
            assert!(camera.contains(&camera.project(&Point3::new(0.0, 0.0, 1.9)).unwrap()));
        }
    }

    #[test]
    fn resizing_keeps_the_field_of_view() {
        let small = RigSpec::default().with_image_size(320, 240);
        assert_eq!((small.width_px, small.height_px, small.focal_px), (320, 240, 250.0));
    }

    #[test]
    fn vertical_view_is_refused() {
        assert!(camera_from_world_looking_at(&Point3::new(0.0, 0.0, 3.0), &Point3::origin()).is_none());
    }
}
