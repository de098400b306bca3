//! The pinhole camera with OpenCV's distortion model.

use nalgebra::{Isometry3, Matrix3, Point2, Point3, Vector2, Vector3};
use serde::{Deserialize, Serialize};

/// Pinhole intrinsics in pixels (OpenCV's camera matrix without skew).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    /// Focal length along x, pixels.
    pub fx_px: f64,
    /// Focal length along y, pixels.
    pub fy_px: f64,
    /// Principal point x, pixels.
    pub cx_px: f64,
    /// Principal point y, pixels.
    pub cy_px: f64,
    /// Skew (K[0][1]), pixels; zero for almost every real camera.
    #[serde(default)]
    pub skew_px: f64,
}

impl Intrinsics {
    /// The 3×3 camera matrix K.
    pub fn matrix(&self) -> Matrix3<f64> {
        Matrix3::new(self.fx_px, self.skew_px, self.cx_px, 0.0, self.fy_px, self.cy_px, 0.0, 0.0, 1.0)
    }
}

/// OpenCV's five-coefficient distortion (k1 k2 p1 p2 k3), applied to normalized coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Distortion {
    /// Radial, r².
    pub k1: f64,
    /// Radial, r⁴.
    pub k2: f64,
    /// Tangential 1.
    pub p1: f64,
    /// Tangential 2.
    pub p2: f64,
    /// Radial, r⁶.
    pub k3: f64,
}

/// Iterations of the fixed-point undistortion; it converges to < 1e-12 in well under this.
const UNDISTORT_MAX_ITERATIONS: usize = 100;
/// Stop undistorting when the normalized point moves less than this.
const UNDISTORT_TOLERANCE: f64 = 1e-15;

impl Distortion {
    /// As `[k1, k2, p1, p2, k3]`.
    pub fn as_array(&self) -> [f64; 5] {
        [self.k1, self.k2, self.p1, self.p2, self.k3]
    }

    /// From `[k1, k2, p1, p2, k3]`.
    pub fn from_array(c: [f64; 5]) -> Self {
        Self { k1: c[0], k2: c[1], p1: c[2], p2: c[3], k3: c[4] }
    }

    /// Whether every coefficient is zero.
    pub fn is_zero(&self) -> bool {
        self.as_array().iter().all(|c| *c == 0.0)
    }

    /// Distorts an ideal normalized point (x/z, y/z).
    pub fn distort(&self, p: Vector2<f64>) -> Vector2<f64> {
        let (x, y) = (p.x, p.y);
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        let dx = 2.0 * self.p1 * x * y + self.p2 * (r2 + 2.0 * x * x);
        let dy = self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * x * y;
        Vector2::new(x * radial + dx, y * radial + dy)
    }

    /// Inverts [`Distortion::distort`]: Newton's method on the 2×2 Jacobian, with the
    /// fixed-point iteration OpenCV uses as a fallback where the Jacobian is singular.
    pub fn undistort(&self, distorted: Vector2<f64>) -> Vector2<f64> {
        if self.is_zero() {
            return distorted;
        }
        let mut p = distorted;
        for _ in 0..UNDISTORT_MAX_ITERATIONS {
            let residual = self.distort(p) - distorted;
            let step = match self.jacobian(p).try_inverse() {
                Some(inv) => inv * residual,
                None => residual,
            };
            p -= step;
            if step.norm() < UNDISTORT_TOLERANCE {
                break;
            }
        }
        p
    }

    /// d distort / d p at `p`.
    fn jacobian(&self, p: Vector2<f64>) -> nalgebra::Matrix2<f64> {
        let (x, y) = (p.x, p.y);
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        // d radial / d r2
        let dradial = self.k1 + r2 * (2.0 * self.k2 + 3.0 * r2 * self.k3);
        let dxdx = radial + x * dradial * 2.0 * x + 2.0 * self.p1 * y + self.p2 * 6.0 * x;
        let dxdy = x * dradial * 2.0 * y + 2.0 * self.p1 * x + self.p2 * 2.0 * y;
        let dydx = y * dradial * 2.0 * x + self.p1 * 2.0 * x + 2.0 * self.p2 * y;
        let dydy = radial + y * dradial * 2.0 * y + self.p1 * 6.0 * y + 2.0 * self.p2 * x;
        nalgebra::Matrix2::new(dxdx, dxdy, dydx, dydy)
    }
}

/// A calibrated camera: image size, intrinsics, distortion and pose.
///
/// `camera_from_world` maps world points (metres, z up) into the OpenCV camera frame
/// (x right, y down, z forward).
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    /// Human-readable name (`cam00`).
    pub name: String,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Pinhole intrinsics.
    pub intrinsics: Intrinsics,
    /// Lens distortion.
    pub distortion: Distortion,
    /// World → camera transform (rotation and translation in metres).
    pub camera_from_world: Isometry3<f64>,
}

impl Camera {
    /// Camera → world transform.
    pub fn world_from_camera(&self) -> Isometry3<f64> {
        self.camera_from_world.inverse()
    }

    /// The camera centre in world coordinates.
    pub fn centre(&self) -> Point3<f64> {
        self.world_from_camera() * Point3::origin()
    }

    /// Projects a world point to distorted pixel coordinates; `None` if it is behind the camera
    /// (z ≤ 0 in the camera frame). The result may lie outside the image.
    pub fn project(&self, point_in_world: &Point3<f64>) -> Option<Point2<f64>> {
        let p = self.camera_from_world * point_in_world;
        if p.z <= 0.0 {
            return None;
        }
        Some(self.pixel_from_normalized(self.distortion.distort(Vector2::new(p.x / p.z, p.y / p.z))))
    }

    /// Applies K to a (distorted) normalized point.
    pub fn pixel_from_normalized(&self, n: Vector2<f64>) -> Point2<f64> {
        let k = &self.intrinsics;
        Point2::new(k.fx_px * n.x + k.skew_px * n.y + k.cx_px, k.fy_px * n.y + k.cy_px)
    }

    /// Inverts K: pixel → distorted normalized point.
    pub fn normalized_from_pixel(&self, pixel: &Point2<f64>) -> Vector2<f64> {
        let k = &self.intrinsics;
        let y = (pixel.y - k.cy_px) / k.fy_px;
        let x = (pixel.x - k.cx_px - k.skew_px * y) / k.fx_px;
        Vector2::new(x, y)
    }

    /// The undistorted normalized coordinates (x/z, y/z) seen at `pixel`.
    pub fn undistorted_normalized(&self, pixel: &Point2<f64>) -> Vector2<f64> {
        self.distortion.undistort(self.normalized_from_pixel(pixel))
    }

    /// Unprojects a pixel to the unit-length viewing ray direction in the camera frame.
    pub fn unproject(&self, pixel: &Point2<f64>) -> Vector3<f64> {
        let n = self.undistorted_normalized(pixel);
        Vector3::new(n.x, n.y, 1.0).normalize()
    }

    /// Unprojects a pixel to a world ray: (origin = camera centre, unit direction).
    pub fn ray_in_world(&self, pixel: &Point2<f64>) -> (Point3<f64>, Vector3<f64>) {
        let world_from_camera = self.world_from_camera();
        (world_from_camera * Point3::origin(), world_from_camera * self.unproject(pixel))
    }

    /// Whether a pixel position lies inside the image (pixel centres at integers, so the
    /// image spans [-0.5, width - 0.5)).
    pub fn contains(&self, pixel: &Point2<f64>) -> bool {
        pixel.x >= -0.5
            && pixel.y >= -0.5
            && pixel.x < f64::from(self.width) - 0.5
            && pixel.y < f64::from(self.height) - 0.5
    }
}

/// The fixed cameras of one capture set-up, in a fixed order ([`voxtrack_core::CameraId`] indexes it).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CameraRig {
    /// The cameras, in rig order.
    pub cameras: Vec<Camera>,
}

impl CameraRig {
    /// A rig of the given cameras.
    pub fn new(cameras: Vec<Camera>) -> Self {
        Self { cameras }
    }

    /// Number of cameras.
    pub fn len(&self) -> usize {
        self.cameras.len()
    }

    /// Whether the rig has no camera.
    pub fn is_empty(&self) -> bool {
        self.cameras.is_empty()
    }

    /// The camera with this id.
    pub fn get(&self, id: voxtrack_core::CameraId) -> Option<&Camera> {
        self.cameras.get(id.0)
    }
}
