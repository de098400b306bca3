//! The workspace box: the manifest's, or found from where the cameras look.

use nalgebra::{Matrix3, Point3, Vector3};
use voxtrack_camera::CameraRig;

/// Horizontal side of a workspace found from the cameras (DESIGN.md's default), metres.
pub const DEFAULT_WORKSPACE_XY_M: f64 = 2.5;
/// Height of a default workspace above the floor (z = 0), metres.
pub const DEFAULT_WORKSPACE_HEIGHT_M: f64 = 2.2;
/// Below this smallest eigenvalue of Σ(I − d dᵀ) the optical axes are (near) parallel and
/// their closest point is meaningless.
const MIN_AXES_CONDITION: f64 = 1e-6;

/// Where a [`Workspace`] came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WorkspaceOrigin {
    /// The manifest's `[workspace]`.
    Manifest,
    /// Centred under the point nearest to every camera's optical axis.
    Cameras,
    /// DESIGN.md's default box around the world origin (synthetic datasets).
    Default,
}

/// An axis-aligned box in our world (metres, z up, floor at z = 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Workspace {
    /// Lower corner, metres.
    pub min_m: Point3<f64>,
    /// Upper corner, metres.
    pub max_m: Point3<f64>,
    /// Where it came from.
    pub origin: WorkspaceOrigin,
}

impl Workspace {
    /// DESIGN.md's default: 2.5 × 2.5 m around the origin, 2.2 m high from the floor.
    pub fn default_box() -> Self {
        Self::around(Point3::origin(), WorkspaceOrigin::Default)
    }

    fn around(centre: Point3<f64>, origin: WorkspaceOrigin) -> Self {
        let h = DEFAULT_WORKSPACE_XY_M / 2.0;
        Self {
            min_m: Point3::new(centre.x - h, centre.y - h, 0.0),
            max_m: Point3::new(centre.x + h, centre.y + h, DEFAULT_WORKSPACE_HEIGHT_M),
            origin,
        }
    }

    /// Whether a point lies in the box.
    pub fn contains(&self, p: &Point3<f64>) -> bool {
        (0..3).all(|a| p[a] >= self.min_m[a] && p[a] <= self.max_m[a])
    }
}

/// The point nearest (least squares) to every camera's optical axis, when the axes are not
/// all parallel.
pub fn optical_axes_meet(rig: &CameraRig) -> Option<Point3<f64>> {
    let mut a = Matrix3::zeros();
    let mut b = Vector3::zeros();
    for camera in &rig.cameras {
        let d = (camera.world_from_camera().rotation * Vector3::z()).normalize();
        let m = Matrix3::identity() - d * d.transpose();
        a += m;
        b += m * camera.centre().coords;
    }
    let smallest = a.symmetric_eigenvalues().min();
    if rig.len() < 2 || smallest < MIN_AXES_CONDITION {
        return None;
    }
    a.try_inverse().map(|inv| Point3::from(inv * b))
}

/// A default-sized box on the floor under the point where the optical axes meet (else under
/// the cameras' centroid).
pub fn workspace_from_cameras(rig: &CameraRig) -> Workspace {
    let centre = optical_axes_meet(rig).unwrap_or_else(|| {
        let n = rig.len().max(1) as f64;
        Point3::from(rig.cameras.iter().map(|c| c.centre().coords).sum::<Vector3<f64>>() / n)
    });
    Workspace::around(centre, WorkspaceOrigin::Cameras)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use voxtrack_camera::{Camera, Intrinsics};

    #[test]
    fn cameras_looking_at_a_point_centre_the_box_under_it() {
        let target = Point3::new(0.7, -0.4, 1.0);
        let cameras = (0..4)
            .map(|k| {
                let a = k as f64 * std::f64::consts::FRAC_PI_2;
                let eye = Point3::new(0.7 + 3.0 * a.cos(), -0.4 + 3.0 * a.sin(), 2.5);
                Camera::look_at(
                    format!("c{k}"),
                    640,
                    480,
                    Intrinsics { fx_px: 500.0, fy_px: 500.0, cx_px: 320.0, cy_px: 240.0, skew_px: 0.0 },
                    &eye,
                    &target,
                    &Vector3::z(),
                )
            })
            .collect::<Option<Vec<_>>>()
            .unwrap();
        let rig = CameraRig::new(cameras);
        let p = optical_axes_meet(&rig).unwrap();
        assert!((p - target).norm() < 1e-9, "{p}");
        let w = workspace_from_cameras(&rig);
        assert_eq!(w.origin, WorkspaceOrigin::Cameras);
        assert!((w.min_m.x + w.max_m.x - 1.4).abs() < 1e-9 && w.min_m.z == 0.0);
        assert!(w.contains(&Point3::new(0.7, -0.4, 1.0)));
    }
}
