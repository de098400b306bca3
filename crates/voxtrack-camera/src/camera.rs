//! The pinhole camera with OpenCV's distortion model.

use nalgebra::{
    Isometry3, Matrix2, Matrix2x3, Matrix3, Matrix3x4, Point2, Point3, Rotation3, Translation3,
    UnitQuaternion, Vector2, Vector3,
};
use serde::{Deserialize, Serialize};

/// Pinhole intrinsics in pixels (OpenCV's camera matrix K, skew included).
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
    /// Skew (`K[0][1]`), pixels; zero for almost every real camera.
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
/// [`Distortion::try_undistort`] accepts a point whose distortion lands this close (normalized
/// units, about 1e-9 px at a 1000 px focal length) to the input.
pub const UNDISTORT_RESIDUAL_TOLERANCE: f64 = 1e-12;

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
            // Newton step; where the Jacobian is singular, OpenCV's fixed-point step.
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

    /// d r_d / d r of the radial model at r² = `r2` (tangential terms left out): positive while
    /// the lens model is one-to-one, ≤ 0 where it folds back.
    pub fn radial_slope(&self, r2: f64) -> f64 {
        1.0 + r2 * (3.0 * self.k1 + r2 * (5.0 * self.k2 + r2 * 7.0 * self.k3))
    }

    /// The undistorted r² (normalized units) at which the radial model first folds back (its
    /// distorted radius stops growing), or `f64::INFINITY` if it never does. Past it, points
    /// far outside the field of view would "project" back into the image. Costs a scan and a
    /// bisection: compute it once per camera, not per point.
    pub fn fold_radius2(&self) -> f64 {
        const MAX_R2: f64 = 1e6;
        const SCAN_STEPS: usize = 600;
        const BISECTIONS: usize = 80;
        let (mut low, mut high) = (0.0, f64::INFINITY);
        let mut s = 1e-6;
        for _ in 0..SCAN_STEPS {
            if self.radial_slope(s) <= 0.0 {
                high = s;
                break;
            }
            low = s;
            s *= (MAX_R2 / 1e-6_f64).powf(1.0 / SCAN_STEPS as f64);
        }
        if high.is_infinite() {
            return f64::INFINITY;
        }
        for _ in 0..BISECTIONS {
            let mid = 0.5 * (low + high);
            if self.radial_slope(mid) <= 0.0 { high = mid } else { low = mid }
        }
        low
    }

    /// Like [`Distortion::undistort`], but `None` where the iteration does not reach a point that
    /// distorts back to `distorted` (within [`UNDISTORT_RESIDUAL_TOLERANCE`]) on the side of the
    /// lens model where it is one-to-one (det of [`Distortion::jacobian`] > 0).
    ///
    /// Strong barrel models fold over: beyond some radius the distorted radius decreases again,
    /// and pixels past the fold have no valid undistorted point (the utrecht cameras' corners,
    /// for one).
    pub fn try_undistort(&self, distorted: Vector2<f64>) -> Option<Vector2<f64>> {
        let p = self.undistort(distorted);
        let residual = (self.distort(p) - distorted).norm();
        (p.iter().all(|c| c.is_finite())
            && residual <= UNDISTORT_RESIDUAL_TOLERANCE
            && self.jacobian(p).determinant() > 0.0)
            .then_some(p)
    }

    /// d distort / d p at `p` (row-major 2×2: row = output coordinate).
    pub fn jacobian(&self, p: Vector2<f64>) -> Matrix2<f64> {
        let (x, y) = (p.x, p.y);
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        // d radial / d r2
        let dradial = self.k1 + r2 * (2.0 * self.k2 + 3.0 * r2 * self.k3);
        let dxdx = radial + x * dradial * 2.0 * x + 2.0 * self.p1 * y + self.p2 * 6.0 * x;
        let dxdy = x * dradial * 2.0 * y + 2.0 * self.p1 * x + self.p2 * 2.0 * y;
        let dydx = y * dradial * 2.0 * x + self.p1 * 2.0 * x + 2.0 * self.p2 * y;
        let dydy = radial + y * dradial * 2.0 * y + self.p1 * 6.0 * y + 2.0 * self.p2 * x;
        Matrix2::new(dxdx, dxdy, dydx, dydy)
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

/// `look_at` refuses an `up` within this angle (radians) of the viewing direction.
const LOOK_AT_MIN_UP_ANGLE_RAD: f64 = 1e-6;

impl Camera {
    /// A camera at `eye` looking at `target`, with world direction `up` appearing up in the
    /// image (OpenCV frame: z towards the target, x = z × up to the right, y = z × x down).
    /// `None` if `eye == target` or `up` is parallel to the viewing direction.
    pub fn look_at(
        name: impl Into<String>,
        width: u32,
        height: u32,
        intrinsics: Intrinsics,
        eye: &Point3<f64>,
        target: &Point3<f64>,
        up: &Vector3<f64>,
    ) -> Option<Self> {
        let forward = (target - eye).try_normalize(f64::MIN_POSITIVE)?;
        let side = forward.cross(up);
        // |forward × up| = |up| sin(angle between them).
        if side.norm() <= LOOK_AT_MIN_UP_ANGLE_RAD * up.norm() {
            return None;
        }
        let right = side.normalize();
        let down = forward.cross(&right);
        let rotation = Rotation3::from_matrix_unchecked(Matrix3::from_rows(&[
            right.transpose(),
            down.transpose(),
            forward.transpose(),
        ]));
        let rotation = UnitQuaternion::from_rotation_matrix(&rotation);
        let translation = -(rotation * eye.coords);
        Some(Self {
            name: name.into(),
            width,
            height,
            intrinsics,
            distortion: Distortion::default(),
            camera_from_world: Isometry3::from_parts(Translation3::from(translation), rotation),
        })
    }

    /// The 3×4 projection matrix K · `[R | t]` of the undistorted pinhole.
    pub fn projection_matrix(&self) -> Matrix3x4<f64> {
        let mut rt = Matrix3x4::zeros();
        rt.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(self.camera_from_world.rotation.to_rotation_matrix().matrix());
        rt.set_column(3, &self.camera_from_world.translation.vector);
        self.intrinsics.matrix() * rt
    }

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
    ///
    /// Like OpenCV's `projectPoints`, this applies the lens polynomial everywhere: with strong
    /// barrel distortion (the utrecht cameras) points far outside the field of view, past the
    /// model's fold ([`Distortion::fold_radius2`]), land back inside the image.
    /// [`Camera::project_checked`] refuses those.
    pub fn project(&self, point_in_world: &Point3<f64>) -> Option<Point2<f64>> {
        let p = self.camera_from_world * point_in_world;
        if p.z <= 0.0 {
            return None;
        }
        Some(self.pixel_from_normalized(self.distortion.distort(Vector2::new(p.x / p.z, p.y / p.z))))
    }

    /// [`Camera::project`], but also `None` where the lens model folds back
    /// ([`Distortion::radial_slope`] ≤ 0 at the point). The test is local: a model whose slope
    /// turns positive again far out (a second fold) is not caught there; compare the point's
    /// r² with [`Distortion::fold_radius2`] (computed once) for the exact limit.
    pub fn project_checked(&self, point_in_world: &Point3<f64>) -> Option<Point2<f64>> {
        let p = self.camera_from_world * point_in_world;
        if p.z <= 0.0 {
            return None;
        }
        let n = Vector2::new(p.x / p.z, p.y / p.z);
        if self.distortion.radial_slope(n.norm_squared()) <= 0.0 {
            return None;
        }
        Some(self.pixel_from_normalized(self.distortion.distort(n)))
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

    /// Like [`Camera::unproject`], but `None` where undistortion fails (see
    /// [`Distortion::try_undistort`]).
    pub fn try_unproject(&self, pixel: &Point2<f64>) -> Option<Vector3<f64>> {
        let n = self.distortion.try_undistort(self.normalized_from_pixel(pixel))?;
        Some(Vector3::new(n.x, n.y, 1.0).normalize())
    }

    /// Projects a world point like [`Camera::project`] and returns d pixel / d point_in_world
    /// (2×3) with it, for Gauss–Newton refinement.
    pub fn project_with_jacobian(
        &self,
        point_in_world: &Point3<f64>,
    ) -> Option<(Point2<f64>, Matrix2x3<f64>)> {
        let p = self.camera_from_world * point_in_world;
        if p.z <= 0.0 {
            return None;
        }
        let inv_z = 1.0 / p.z;
        let n = Vector2::new(p.x * inv_z, p.y * inv_z);
        let pixel = self.pixel_from_normalized(self.distortion.distort(n));
        let k = &self.intrinsics;
        let d_pixel_d_distorted = Matrix2::new(k.fx_px, k.skew_px, 0.0, k.fy_px);
        let d_normalized_d_camera = Matrix2x3::new(inv_z, 0.0, -n.x * inv_z, 0.0, inv_z, -n.y * inv_z);
        let camera_rotation = self.camera_from_world.rotation.to_rotation_matrix();
        let jacobian = d_pixel_d_distorted
            * self.distortion.jacobian(n)
            * d_normalized_d_camera
            * camera_rotation.matrix();
        Some((pixel, jacobian))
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

    /// The first camera named `name`, with its id.
    pub fn find(&self, name: &str) -> Option<(voxtrack_core::CameraId, &Camera)> {
        self.cameras
            .iter()
            .enumerate()
            .find(|(_, c)| c.name == name)
            .map(|(i, c)| (voxtrack_core::CameraId(i), c))
    }
}

/// One line: name, size, focal length, principal point, distortion, centre in the world.
impl std::fmt::Display for Camera {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let k = &self.intrinsics;
        let d = &self.distortion;
        let c = self.centre();
        write!(
            f,
            "{} {}x{} f=({:.2}, {:.2}) px c=({:.2}, {:.2}) px k=({:.4}, {:.4}, {:.4}) p=({:.5}, {:.5}) centre=({:.3}, {:.3}, {:.3}) m",
            self.name,
            self.width,
            self.height,
            k.fx_px,
            k.fy_px,
            k.cx_px,
            k.cy_px,
            d.k1,
            d.k2,
            d.k3,
            d.p1,
            d.p2,
            c.x,
            c.y,
            c.z
        )
    }
}
