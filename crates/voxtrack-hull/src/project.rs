//! A camera prepared for the carving hot path: rotation as a matrix, distortion bounds.

use nalgebra::{Point2, Vector2};
use voxtrack_camera::Camera;

use crate::reference::{floor_i64, pixel_of};

/// Points closer than this to the camera plane (metres, camera z) are not classified
/// wholesale: the cube straddles or touches the plane and is subdivided.
const MIN_DEPTH_M: f64 = 1e-6;
/// The distortion-valid disk is searched out to this multiple of the image's own radius
/// (normalized coordinates).
const VALID_RADIUS_SEARCH_FACTOR: f64 = 3.0;
/// Jacobian determinant of the distortion below which it is no longer treated as a local
/// diffeomorphism.
const MIN_DISTORTION_JACOBIAN_DET: f64 = 0.05;
/// Radial and angular samples for the distortion bounds.
const VALID_RADIUS_STEPS: usize = 256;
const VALID_ANGLE_STEPS: usize = 64;
/// Safety factor on the sampled second-derivative bound.
const CURVATURE_SAFETY: f64 = 2.0;
/// Step for finite-difference Hessians of the distortion (normalized units).
const HESSIAN_STEP: f64 = 1e-4;
/// Points sampled per edge of the undistorted footprint rectangle (ends included).
pub(crate) const EDGE_SAMPLES: usize = 3;

/// One camera in the form the carvers use. Its pixel for a point agrees with
/// [`Camera::project`] to rounding (≈1e-12 px); see the crate docs for how that is tested.
#[derive(Debug, Clone)]
pub(crate) struct Projector {
    r: [[f64; 3]; 3],
    t: [f64; 3],
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    skew: f64,
    dist: [f64; 5],
    distorted: bool,
    pub(crate) width: u32,
    pub(crate) height: u32,
    /// `width` and `height` as floats, for [`pixel_of`].
    pub(crate) width_f: f64,
    pub(crate) height_f: f64,
    /// Squared radius (normalized coordinates) of the disk on which the distortion is a local
    /// diffeomorphism; infinite without distortion.
    valid_r2: f64,
    /// Bound on the second derivative of pixel coordinates along any unit direction of the
    /// normalized plane, pixels per normalized unit², inside the valid disk.
    curvature_px: f64,
}

/// A footprint: inclusive pixel index rectangle (may reach outside the image).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct PixelRect {
    pub x0: i64,
    pub x1: i64,
    pub y0: i64,
    pub y1: i64,
}

/// Slack added to footprint bounding boxes, pixels, so that floating-point rounding in the
/// corner projections can never make a footprint miss a pixel that a voxel centre hits.
pub(crate) const FOOTPRINT_SLACK_PX: f64 = 1e-6;

impl Projector {
    pub(crate) fn new(camera: &Camera) -> Self {
        let rot = camera.camera_from_world.rotation.to_rotation_matrix();
        let m = rot.matrix();
        let tr = camera.camera_from_world.translation.vector;
        let k = &camera.intrinsics;
        let mut p = Self {
            r: [
                [m[(0, 0)], m[(0, 1)], m[(0, 2)]],
                [m[(1, 0)], m[(1, 1)], m[(1, 2)]],
                [m[(2, 0)], m[(2, 1)], m[(2, 2)]],
            ],
            t: [tr.x, tr.y, tr.z],
            fx: k.fx_px,
            fy: k.fy_px,
            cx: k.cx_px,
            cy: k.cy_px,
            skew: k.skew_px,
            dist: camera.distortion.as_array(),
            distorted: !camera.distortion.is_zero(),
            width: camera.width,
            height: camera.height,
            width_f: f64::from(camera.width),
            height_f: f64::from(camera.height),
            valid_r2: f64::INFINITY,
            curvature_px: 0.0,
        };
        if p.distorted {
            p.compute_distortion_bounds(camera);
        }
        p
    }

    /// Whether the camera has lens distortion (then work space is the camera frame).
    #[inline(always)]
    pub(crate) fn is_distorted(&self) -> bool {
        self.distorted
    }

    /// World point → camera frame.
    #[inline(always)]
    pub(crate) fn to_camera(&self, p: [f64; 3]) -> [f64; 3] {
        let r = &self.r;
        [
            r[0][0] * p[0] + r[0][1] * p[1] + r[0][2] * p[2] + self.t[0],
            r[1][0] * p[0] + r[1][1] * p[1] + r[1][2] * p[2] + self.t[1],
            r[2][0] * p[0] + r[2][1] * p[1] + r[2][2] * p[2] + self.t[2],
        ]
    }

    #[inline(always)]
    fn distort(&self, x: f64, y: f64) -> (f64, f64) {
        let [k1, k2, p1, p2, k3] = self.dist;
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
        (
            x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
            y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y,
        )
    }

    #[inline(always)]
    fn pixel_from_normalized(&self, x: f64, y: f64) -> (f64, f64) {
        (self.fx * x + self.skew * y + self.cx, self.fy * y + self.cy)
    }

    /// World direction → camera frame (rotation only).
    #[inline(always)]
    pub(crate) fn rotate(&self, d: [f64; 3]) -> [f64; 3] {
        let r = &self.r;
        std::array::from_fn(|c| r[c][0] * d[0] + r[c][1] * d[1] + r[c][2] * d[2])
    }

    /// Camera-frame point → the space the carvers work in: `K · p` (homogeneous pixels) for a
    /// camera without distortion, so a pixel is two divisions away; the camera frame itself
    /// otherwise. Linear, so it maps steps as well as points.
    #[inline(always)]
    pub(crate) fn work_from_camera(&self, p: [f64; 3]) -> [f64; 3] {
        if self.distorted {
            p
        } else {
            [self.fx * p[0] + self.skew * p[1] + self.cx * p[2], self.fy * p[1] + self.cy * p[2], p[2]]
        }
    }

    /// Distorted pixel of a point in work space (see [`Projector::work_from_camera`]).
    #[inline(always)]
    pub(crate) fn pixel_from_work(&self, q: [f64; 3]) -> Option<(f64, f64)> {
        if self.distorted {
            return self.pixel_from_camera(q);
        }
        if q[2] <= 0.0 {
            return None;
        }
        let inv = 1.0 / q[2];
        Some((q[0] * inv, q[1] * inv))
    }

    /// Distorted pixel of a camera-frame point, `None` behind the camera (same rule as
    /// [`Camera::project`]).
    #[inline(always)]
    pub(crate) fn pixel_from_camera(&self, pc: [f64; 3]) -> Option<(f64, f64)> {
        if pc[2] <= 0.0 {
            return None;
        }
        let (x, y) = (pc[0] / pc[2], pc[1] / pc[2]);
        let (x, y) = if self.distorted { self.distort(x, y) } else { (x, y) };
        Some(self.pixel_from_normalized(x, y))
    }

    /// The image pixel (column, row) that a world point falls in, or `None` when unseen.
    #[inline(always)]
    pub(crate) fn observe(&self, p: [f64; 3]) -> Option<(u32, u32)> {
        let (px, py) = self.pixel_from_camera(self.to_camera(p))?;
        Some((pixel_of(px, self.width_f)?, pixel_of(py, self.height_f)?))
    }

    /// Footprint of the convex hull of 8 points in work space (the centres of a cube's corner
    /// voxels):
    /// a pixel rectangle that contains the pixel of every point of the hull, or
    /// `Err(all_behind)` when it cannot be bounded (`true`: every point is behind the camera,
    /// so none is seen).
    ///
    /// Rule: the perspective image of a convex body in front of the camera is the convex hull of
    /// its projected corners, so the bounding rectangle `R` of the 8 undistorted normalized
    /// corners contains it. Without distortion the pixel footprint is K applied to the 8
    /// corners. With distortion, `R` must lie inside the disk where the distortion is a local
    /// diffeomorphism; the extremes of its image then lie on the image of `R`'s boundary, which
    /// is sampled at [`EDGE_SAMPLES`] points per edge and padded by `M h² / 8` (`M`: the
    /// sampled second-derivative bound times [`CURVATURE_SAFETY`], `h`: sample spacing).
    #[inline]
    pub(crate) fn footprint(&self, corners_work: &[[f64; 3]; 8]) -> Result<PixelRect, bool> {
        let corners_cam = corners_work;
        let mut behind = 0;
        for c in corners_cam {
            if c[2] <= MIN_DEPTH_M {
                behind += 1;
            }
        }
        if behind > 0 {
            // A cube wholly behind the plane z = 0 has no seen centre; otherwise undecided.
            let all_behind = corners_cam.iter().all(|c| c[2] <= 0.0);
            return Err(all_behind);
        }
        let (mut x0, mut x1, mut y0, mut y1);
        if !self.distorted {
            x0 = f64::INFINITY;
            x1 = f64::NEG_INFINITY;
            y0 = f64::INFINITY;
            y1 = f64::NEG_INFINITY;
            // Work space is K · p here: pixels are two divisions away.
            for c in corners_work {
                let inv = 1.0 / c[2];
                let (px, py) = (c[0] * inv, c[1] * inv);
                if px < x0 {
                    x0 = px;
                }
                if px > x1 {
                    x1 = px;
                }
                if py < y0 {
                    y0 = py;
                }
                if py > y1 {
                    y1 = py;
                }
            }
        } else {
            let (mut u0, mut u1, mut v0, mut v1) =
                (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
            for c in corners_cam {
                let (u, v) = (c[0] / c[2], c[1] / c[2]);
                u0 = u0.min(u);
                u1 = u1.max(u);
                v0 = v0.min(v);
                v1 = v1.max(v);
            }
            let far_u = u0.abs().max(u1.abs());
            let far_v = v0.abs().max(v1.abs());
            if far_u * far_u + far_v * far_v > self.valid_r2 {
                return Err(false);
            }
            x0 = f64::INFINITY;
            x1 = f64::NEG_INFINITY;
            y0 = f64::INFINITY;
            y1 = f64::NEG_INFINITY;
            let steps = (EDGE_SAMPLES - 1) as f64;
            let mut visit = |u: f64, v: f64| {
                let (dx, dy) = self.distort(u, v);
                let (px, py) = self.pixel_from_normalized(dx, dy);
                x0 = x0.min(px);
                x1 = x1.max(px);
                y0 = y0.min(py);
                y1 = y1.max(py);
            };
            for s in 0..EDGE_SAMPLES {
                let f = s as f64 / steps;
                let u = u0 + (u1 - u0) * f;
                let v = v0 + (v1 - v0) * f;
                visit(u, v0);
                visit(u, v1);
                visit(u0, v);
                visit(u1, v);
            }
            let h = (u1 - u0).max(v1 - v0) / steps;
            let pad = self.curvature_px * h * h / 8.0;
            x0 -= pad;
            x1 += pad;
            y0 -= pad;
            y1 += pad;
        }
        if !(x0.is_finite() && x1.is_finite() && y0.is_finite() && y1.is_finite()) {
            return Err(false);
        }
        Ok(PixelRect {
            x0: floor_i64(x0 + 0.5 - FOOTPRINT_SLACK_PX),
            x1: floor_i64(x1 + 0.5 + FOOTPRINT_SLACK_PX),
            y0: floor_i64(y0 + 0.5 - FOOTPRINT_SLACK_PX),
            y1: floor_i64(y1 + 0.5 + FOOTPRINT_SLACK_PX),
        })
    }

    /// Samples the distortion over a disk a few times the image's radius: the radius up to
    /// which its Jacobian stays well conditioned, and the largest second derivative there.
    fn compute_distortion_bounds(&mut self, camera: &Camera) {
        let (w, h) = (f64::from(camera.width), f64::from(camera.height));
        let mut image_r: f64 = 0.0;
        for (px, py) in [
            (-0.5, -0.5),
            (w - 0.5, -0.5),
            (-0.5, h - 0.5),
            (w - 0.5, h - 0.5),
            (w / 2.0, -0.5),
            (-0.5, h / 2.0),
        ] {
            let n = camera.undistorted_normalized(&Point2::new(px, py));
            if n.x.is_finite() && n.y.is_finite() {
                image_r = image_r.max(n.norm());
            }
        }
        let search_r = (image_r * VALID_RADIUS_SEARCH_FACTOR).max(f64::EPSILON);
        let mut valid_r = search_r;
        let mut curvature: f64 = 0.0;
        'radius: for ri in 1..=VALID_RADIUS_STEPS {
            let r = search_r * ri as f64 / VALID_RADIUS_STEPS as f64;
            let mut ring_curvature: f64 = 0.0;
            for ai in 0..VALID_ANGLE_STEPS {
                let a = std::f64::consts::TAU * ai as f64 / VALID_ANGLE_STEPS as f64;
                let (x, y) = (r * a.cos(), r * a.sin());
                let e = HESSIAN_STEP;
                let f = |x: f64, y: f64| {
                    let (dx, dy) = self.distort(x, y);
                    Vector2::new(dx, dy)
                };
                let fx = (f(x + e, y) - f(x - e, y)) / (2.0 * e);
                let fy = (f(x, y + e) - f(x, y - e)) / (2.0 * e);
                let det = fx.x * fy.y - fx.y * fy.x;
                if det.is_nan() || det < MIN_DISTORTION_JACOBIAN_DET {
                    valid_r = search_r * (ri - 1) as f64 / VALID_RADIUS_STEPS as f64;
                    break 'radius;
                }
                let hxx = (f(x + e, y) - 2.0 * f(x, y) + f(x - e, y)) / (e * e);
                let hyy = (f(x, y + e) - 2.0 * f(x, y) + f(x, y - e)) / (e * e);
                let hxy =
                    (f(x + e, y + e) - f(x + e, y - e) - f(x - e, y + e) + f(x - e, y - e)) / (4.0 * e * e);
                for c in 0..2 {
                    let frob = (hxx[c] * hxx[c] + hyy[c] * hyy[c] + 2.0 * hxy[c] * hxy[c]).sqrt();
                    ring_curvature = ring_curvature.max(frob);
                }
            }
            curvature = curvature.max(ring_curvature);
        }
        // Sampling misses the exact maximum between rings; the valid disk stops one ring short.
        let scale = self.fx.abs().max(self.fy.abs()) + self.skew.abs();
        self.valid_r2 = valid_r * valid_r;
        self.curvature_px = curvature * scale * CURVATURE_SAFETY;
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use crate::synth::ring_rig;
    use nalgebra::Point3;
    use proptest::prelude::*;
    use voxtrack_camera::Distortion;

    proptest! {
        #[test]
        fn projector_matches_camera_project(x in -2.0f64..2.0, y in -2.0f64..2.0, z in 0.0f64..2.2,
                                            k1 in -0.3f64..0.3, p1 in -0.01f64..0.01) {
            let mut rig = ring_rig(3, 3.5, 640, 480, 500.0);
            for cam in &mut rig.cameras {
                cam.distortion = Distortion { k1, k2: 0.05, p1, p2: -p1, k3: 0.0 };
            }
            for cam in &rig.cameras {
                let prj = Projector::new(cam);
                let a = cam.project(&Point3::new(x, y, z));
                let b = prj.pixel_from_camera(prj.to_camera([x, y, z]));
                match (a, b) {
                    (Some(a), Some(b)) => {
                        prop_assert!((a.x - b.0).abs() < 1e-7 && (a.y - b.1).abs() < 1e-7);
                    }
                    (None, None) => {}
                    _ => prop_assert!(false, "one projection behind the camera, the other not"),
                }
            }
        }
    }
}
