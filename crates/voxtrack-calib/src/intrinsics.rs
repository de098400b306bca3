//! Intrinsic calibration: Zhang's closed form, then Levenberg–Marquardt over the camera
//! matrix, OpenCV's five distortion coefficients and every view's pose; bad views rejected.

use nalgebra::{Isometry3, Matrix3, Point2, Point3, Vector2};
use serde::Serialize;
use voxtrack_camera::{Camera, Distortion, Intrinsics};

use crate::board::Board;
use crate::error::CalibError;
use crate::geometry::{
    focal_from_homographies, homography_dlt, pose_from_homography, pose_from_slice, pose_to_vector,
    zhang_intrinsics,
};
use crate::lm::{LmSettings, Problem, minimize};

/// The board's inner corners as seen in one image, in the board's corner-index order
/// (see [`Board`]).
#[derive(Debug, Clone, PartialEq)]
pub struct BoardView {
    /// A name for messages and reports (the image file, or `video.avi#17`).
    pub name: String,
    /// One pixel position per inner corner, `row * cols + col` order.
    pub corners_px: Vec<Point2<f64>>,
}

/// Settings of [`calibrate_intrinsics`], with documented defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IntrinsicsConfig {
    /// Fewest views with a board (default [`DEFAULT_MIN_VIEWS`]).
    pub min_views: usize,
    /// A view is rejected when its RMS exceeds this multiple of the median view RMS
    /// (default [`DEFAULT_REJECT_FACTOR`]) …
    pub reject_factor: f64,
    /// … and this absolute RMS (default [`DEFAULT_REJECT_MIN_RMS_PX`]).
    pub reject_min_rms_px: f64,
    /// Rounds of rejection and refit (default [`DEFAULT_REJECT_ROUNDS`]).
    pub reject_rounds: usize,
    /// Keep k3 at zero (OpenCV's `CALIB_FIX_K3`); default false.
    pub fix_k3: bool,
    /// Levenberg–Marquardt iteration cap (default [`DEFAULT_MAX_ITERATIONS`]).
    pub max_iterations: usize,
}

/// Default [`IntrinsicsConfig::min_views`]: Zhang's method needs three non-parallel views.
pub const DEFAULT_MIN_VIEWS: usize = 3;
/// Default [`IntrinsicsConfig::reject_factor`].
pub const DEFAULT_REJECT_FACTOR: f64 = 3.0;
/// Default [`IntrinsicsConfig::reject_min_rms_px`].
pub const DEFAULT_REJECT_MIN_RMS_PX: f64 = 0.5;
/// Default [`IntrinsicsConfig::reject_rounds`].
pub const DEFAULT_REJECT_ROUNDS: usize = 3;
/// Default [`IntrinsicsConfig::max_iterations`].
pub const DEFAULT_MAX_ITERATIONS: usize = 200;

impl Default for IntrinsicsConfig {
    fn default() -> Self {
        Self {
            min_views: DEFAULT_MIN_VIEWS,
            reject_factor: DEFAULT_REJECT_FACTOR,
            reject_min_rms_px: DEFAULT_REJECT_MIN_RMS_PX,
            reject_rounds: DEFAULT_REJECT_ROUNDS,
            fix_k3: false,
            max_iterations: DEFAULT_MAX_ITERATIONS,
        }
    }
}

/// One view's fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ViewFit {
    /// The view's name.
    pub name: String,
    /// Its reprojection RMS, pixels (with the final camera; for a rejected view, with its pose
    /// refit to the final camera).
    pub rms_px: f64,
    /// Whether it was left out of the final fit.
    pub rejected: bool,
    /// The board's pose in the camera frame.
    #[serde(skip)]
    pub camera_from_board: Isometry3<f64>,
}

/// The result of [`calibrate_intrinsics`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IntrinsicCalibration {
    /// Image width, pixels.
    pub width_px: u32,
    /// Image height, pixels.
    pub height_px: u32,
    /// Camera matrix (skew zero).
    pub intrinsics: Intrinsics,
    /// OpenCV distortion.
    pub distortion: Distortion,
    /// Reprojection RMS over every corner of the views used, pixels (OpenCV's definition:
    /// √(Σ |error|² / corners)).
    pub rms_px: f64,
    /// Every view given, in input order.
    pub views: Vec<ViewFit>,
}

impl IntrinsicCalibration {
    /// Views in the final fit.
    pub fn views_used(&self) -> usize {
        self.views.iter().filter(|v| !v.rejected).count()
    }

    /// Views rejected.
    pub fn views_rejected(&self) -> usize {
        self.views.iter().filter(|v| v.rejected).count()
    }

    /// A camera with these intrinsics, named `name`, at the world origin (identity pose).
    pub fn camera(&self, name: &str) -> Camera {
        Camera {
            name: name.to_string(),
            width: self.width_px,
            height: self.height_px,
            intrinsics: self.intrinsics,
            distortion: self.distortion,
            camera_from_world: Isometry3::identity(),
        }
    }
}

/// Parameters: fx fy cx cy k1 k2 p1 p2 k3.
pub(crate) const INTRINSIC_PARAMS: usize = 9;
const K3_INDEX: usize = 8;

/// Projects a board point with intrinsic parameters `k` (`[fx, fy, cx, cy, k1, k2, p1, p2,
/// k3]`) and a pose (`[rx, ry, rz, tx, ty, tz]`); `None` behind the camera.
pub(crate) fn project(k: &[f64], pose: &[f64], point: &Point3<f64>) -> Option<Point2<f64>> {
    let p = pose_from_slice(pose) * point;
    if p.z <= 0.0 {
        return None;
    }
    let d = Distortion::from_array([k[4], k[5], k[6], k[7], k[8]]);
    let n = d.distort(Vector2::new(p.x / p.z, p.y / p.z));
    Some(Point2::new(k[0] * n.x + k[2], k[1] * n.y + k[3]))
}

/// Behind-the-camera points get this residual, so the cost rises steeply there.
pub(crate) const BEHIND_CAMERA_RESIDUAL_PX: f64 = 1e6;

/// Pushes the residuals (x then y per corner) of one view.
pub(crate) fn push_residuals(
    k: &[f64],
    pose: &[f64],
    object: &[Point3<f64>],
    observed: &[Point2<f64>],
    out: &mut Vec<f64>,
) {
    for (p, q) in object.iter().zip(observed) {
        match project(k, pose, p) {
            Some(px) => {
                out.push(px.x - q.x);
                out.push(px.y - q.y);
            }
            None => {
                out.push(BEHIND_CAMERA_RESIDUAL_PX);
                out.push(BEHIND_CAMERA_RESIDUAL_PX);
            }
        }
    }
}

/// RMS of a residual vector laid out as (x, y) pairs: √(Σ r² / pairs).
pub(crate) fn rms_of(residuals: &[f64]) -> f64 {
    let pairs = (residuals.len() / 2).max(1) as f64;
    (residuals.iter().map(|v| v * v).sum::<f64>() / pairs).sqrt()
}

struct IntrinsicsProblem<'a> {
    object: &'a [Point3<f64>],
    views: Vec<&'a [Point2<f64>]>,
    fix_k3: bool,
}

impl Problem for IntrinsicsProblem<'_> {
    fn parameter_count(&self) -> usize {
        INTRINSIC_PARAMS + 6 * self.views.len()
    }
    fn group_count(&self) -> usize {
        self.views.len()
    }
    fn group_parameters(&self, group: usize) -> Vec<usize> {
        let mut idx: Vec<usize> =
            (0..INTRINSIC_PARAMS).filter(|&i| !(self.fix_k3 && i == K3_INDEX)).collect();
        let base = INTRINSIC_PARAMS + 6 * group;
        idx.extend(base..base + 6);
        idx
    }
    fn group_residuals(&self, group: usize, params: &[f64], out: &mut Vec<f64>) {
        out.clear();
        let base = INTRINSIC_PARAMS + 6 * group;
        push_residuals(
            &params[..INTRINSIC_PARAMS],
            &params[base..base + 6],
            self.object,
            self.views[group],
            out,
        );
    }
}

/// Fits one board pose with the intrinsics fixed (rejected views' RMS here; a camera's pose in
/// the extrinsics).
pub(crate) struct PoseProblem<'a> {
    /// fx fy cx cy k1 k2 p1 p2 k3.
    pub(crate) k: &'a [f64],
    /// Board corners in the board's frame.
    pub(crate) object: &'a [Point3<f64>],
    /// Their detected pixels.
    pub(crate) observed: &'a [Point2<f64>],
}

impl Problem for PoseProblem<'_> {
    fn parameter_count(&self) -> usize {
        6
    }
    fn group_count(&self) -> usize {
        1
    }
    fn group_parameters(&self, _group: usize) -> Vec<usize> {
        (0..6).collect()
    }
    fn group_residuals(&self, _group: usize, params: &[f64], out: &mut Vec<f64>) {
        out.clear();
        push_residuals(self.k, params, self.object, self.observed, out);
    }
}

/// Checks that every view has one corner per board corner.
pub(crate) fn check_views(board: &Board, views: &[BoardView]) -> Result<(), CalibError> {
    for v in views {
        if v.corners_px.len() != board.corner_count() {
            return Err(CalibError::ViewMismatch {
                view: v.name.clone(),
                field: "corners",
                value: v.corners_px.len().to_string(),
                expected: format!("{} ({}x{})", board.corner_count(), board.cols, board.rows),
            });
        }
    }
    Ok(())
}

/// Pose of the board in one view by the planar homography with camera `k` (distortion ignored),
/// as 6 parameters.
fn initial_pose(
    board_xy: &[Point2<f64>],
    corners: &[Point2<f64>],
    k: &Matrix3<f64>,
) -> Result<[f64; 6], CalibError> {
    let h = homography_dlt(board_xy, corners)?;
    let pose = pose_from_homography(&h, k)?;
    let v = pose_to_vector(&pose);
    Ok([v[0], v[1], v[2], v[3], v[4], v[5]])
}

/// Calibrates one camera from views of a board: Zhang's closed form (falling back to OpenCV's
/// centred-principal-point initialization when Zhang's is not positive definite or puts the
/// principal point outside the middle half of the image), then Levenberg–Marquardt over
/// fx fy cx cy k1 k2 p1 p2 k3 and every view's pose, rejecting views whose RMS is far above
/// the median and refitting.
pub fn calibrate_intrinsics(
    board: &Board,
    views: &[BoardView],
    width_px: u32,
    height_px: u32,
    config: &IntrinsicsConfig,
) -> Result<IntrinsicCalibration, CalibError> {
    check_views(board, views)?;
    let needed = config.min_views.max(DEFAULT_MIN_VIEWS);
    if views.len() < needed {
        return Err(CalibError::TooFewViews {
            context: "intrinsics".into(),
            cols: board.cols,
            rows: board.rows,
            found: views.len(),
            total: views.len(),
            needed,
            hint: if views.len() == 1 {
                ": one view cannot separate the focal length from the board's distance; give views at several tilts"
                    .into()
            } else {
                String::new()
            },
        });
    }
    let object = board.object_points();
    let board_xy: Vec<Point2<f64>> = object.iter().map(|p| Point2::new(p.x, p.y)).collect();
    let homographies: Vec<Matrix3<f64>> =
        views.iter().map(|v| homography_dlt(&board_xy, &v.corners_px)).collect::<Result<_, _>>()?;
    let centre = Point2::new((f64::from(width_px) - 1.0) / 2.0, (f64::from(height_px) - 1.0) / 2.0);
    let scale = f64::from(width_px.max(height_px));
    let in_middle = |k: &Matrix3<f64>| {
        (k[(0, 2)] - centre.x).abs() < f64::from(width_px) / 4.0
            && (k[(1, 2)] - centre.y).abs() < f64::from(height_px) / 4.0
    };
    let k0 = match zhang_intrinsics(&homographies, centre, scale) {
        Ok(k) if in_middle(&k) => k,
        _ => focal_from_homographies(&homographies, centre)?,
    };

    let mut used: Vec<bool> = vec![true; views.len()];
    let mut poses: Vec<[f64; 6]> =
        views.iter().map(|v| initial_pose(&board_xy, &v.corners_px, &k0)).collect::<Result<_, _>>()?;
    let mut k = [k0[(0, 0)], k0[(1, 1)], k0[(0, 2)], k0[(1, 2)], 0.0, 0.0, 0.0, 0.0, 0.0];
    let settings = LmSettings { max_iterations: config.max_iterations, ..LmSettings::default() };

    for round in 0..=config.reject_rounds {
        let active: Vec<usize> = (0..views.len()).filter(|&i| used[i]).collect();
        let problem = IntrinsicsProblem {
            object: &object,
            views: active.iter().map(|&i| views[i].corners_px.as_slice()).collect(),
            fix_k3: config.fix_k3,
        };
        let mut params: Vec<f64> = k.to_vec();
        for &i in &active {
            params.extend_from_slice(&poses[i]);
        }
        minimize(&problem, &mut params, settings);
        k.copy_from_slice(&params[..INTRINSIC_PARAMS]);
        for (j, &i) in active.iter().enumerate() {
            let base = INTRINSIC_PARAMS + 6 * j;
            poses[i].copy_from_slice(&params[base..base + 6]);
        }
        if round == config.reject_rounds {
            break;
        }
        let rms: Vec<f64> =
            active.iter().map(|&i| view_rms(&k, &poses[i], &object, &views[i].corners_px)).collect();
        let median = median_of(&rms);
        let limit = (config.reject_factor * median).max(config.reject_min_rms_px);
        let mut changed = false;
        for (j, &i) in active.iter().enumerate() {
            if rms[j] > limit && used.iter().filter(|u| **u).count() > needed {
                used[i] = false;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }

    // Rejected views: refit their pose to the final camera, for their RMS.
    for i in (0..views.len()).filter(|&i| !used[i]) {
        let problem = PoseProblem { k: &k, object: &object, observed: &views[i].corners_px };
        minimize(&problem, &mut poses[i], settings);
    }
    let mut total_sq = 0.0;
    let mut total_corners = 0usize;
    let mut fits = Vec::with_capacity(views.len());
    let mut r = Vec::new();
    for (i, v) in views.iter().enumerate() {
        r.clear();
        push_residuals(&k, &poses[i], &object, &v.corners_px, &mut r);
        if used[i] {
            total_sq += r.iter().map(|x| x * x).sum::<f64>();
            total_corners += v.corners_px.len();
        }
        fits.push(ViewFit {
            name: v.name.clone(),
            rms_px: rms_of(&r),
            rejected: !used[i],
            camera_from_board: pose_from_slice(&poses[i]),
        });
    }
    let rms_px = (total_sq / total_corners.max(1) as f64).sqrt();
    let intrinsics = Intrinsics { fx_px: k[0], fy_px: k[1], cx_px: k[2], cy_px: k[3], skew_px: 0.0 };
    if !(k.iter().all(|x| x.is_finite()) && k[0] > 0.0 && k[1] > 0.0 && rms_px.is_finite()) {
        return Err(CalibError::Degenerate { stage: "refinement", reason: format!("diverged: {k:?}") });
    }
    Ok(IntrinsicCalibration {
        width_px,
        height_px,
        intrinsics,
        distortion: Distortion::from_array([k[4], k[5], k[6], k[7], k[8]]),
        rms_px,
        views: fits,
    })
}

fn view_rms(k: &[f64], pose: &[f64], object: &[Point3<f64>], observed: &[Point2<f64>]) -> f64 {
    let mut r = Vec::new();
    push_residuals(k, pose, object, observed, &mut r);
    rms_of(&r)
}

pub(crate) fn median_of(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => 0.0,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}
