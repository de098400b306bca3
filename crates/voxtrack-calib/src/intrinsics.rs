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

/// The board's inner corners as seen in one image: all of them ([`BoardView::complete`]) or
/// those a glare left visible ([`BoardView::partial`]), each with its board index (see
/// [`Board`]).
#[derive(Debug, Clone, PartialEq)]
pub struct BoardView {
    /// A name for messages and reports (the image file, or `video.avi#17`).
    pub name: String,
    /// Board index (`row * cols + col`) of each corner, ascending; `0..n` for a complete view.
    pub corner_ids: Vec<usize>,
    /// One pixel position per entry of `corner_ids`.
    pub corners_px: Vec<Point2<f64>>,
}

impl BoardView {
    /// A view of every corner, `corners_px` in `row * cols + col` order.
    pub fn complete(name: impl Into<String>, corners_px: Vec<Point2<f64>>) -> Self {
        Self { name: name.into(), corner_ids: (0..corners_px.len()).collect(), corners_px }
    }

    /// A view of the corners a detector found ([`crate::detect_board_corners`]).
    pub fn partial(name: impl Into<String>, corners: crate::BoardCorners) -> Self {
        Self { name: name.into(), corner_ids: corners.corner_ids, corners_px: corners.corners_px }
    }

    /// Whether every corner of `board` is seen.
    pub fn is_complete(&self, board: &Board) -> bool {
        self.corners_px.len() == board.corner_count()
    }

    /// The seen corners in the board frame, in the order of `corners_px`.
    pub fn object_points(&self, board: &Board) -> Vec<Point3<f64>> {
        let all = board.object_points();
        self.corner_ids.iter().filter_map(|&i| all.get(i).copied()).collect()
    }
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
    /// A view is also rejected whenever its RMS exceeds this (default
    /// [`DEFAULT_MAX_VIEW_RMS_PX`]; infinity keeps only the rule above).
    pub max_view_rms_px: f64,
    /// Before the views are judged, a corner whose reprojection error exceeds this is dropped
    /// from its view (a corner the detector put on glare or blur; default
    /// [`DEFAULT_CORNER_OUTLIER_PX`]).
    pub corner_outlier_px: f64,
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
/// Default [`IntrinsicsConfig::max_view_rms_px`]: the per-view target.
pub const DEFAULT_MAX_VIEW_RMS_PX: f64 = 0.5;
/// Default [`IntrinsicsConfig::corner_outlier_px`].
pub const DEFAULT_CORNER_OUTLIER_PX: f64 = 2.0;
/// Default [`IntrinsicsConfig::reject_rounds`].
pub const DEFAULT_REJECT_ROUNDS: usize = 8;
/// Default [`IntrinsicsConfig::max_iterations`].
pub const DEFAULT_MAX_ITERATIONS: usize = 200;

impl Default for IntrinsicsConfig {
    fn default() -> Self {
        Self {
            min_views: DEFAULT_MIN_VIEWS,
            reject_factor: DEFAULT_REJECT_FACTOR,
            reject_min_rms_px: DEFAULT_REJECT_MIN_RMS_PX,
            max_view_rms_px: DEFAULT_MAX_VIEW_RMS_PX,
            corner_outlier_px: DEFAULT_CORNER_OUTLIER_PX,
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
    /// Its corners in the fit (those detected, less the outliers dropped, see
    /// [`IntrinsicsConfig::corner_outlier_px`]).
    pub corners_used: usize,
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

/// One view's corners in the board frame and their pixels.
type ViewPoints<'a> = (&'a [Point3<f64>], &'a [Point2<f64>]);

struct IntrinsicsProblem<'a> {
    /// Per view: its corners in the board frame and their pixels.
    views: Vec<ViewPoints<'a>>,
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
            self.views[group].0,
            self.views[group].1,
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

/// Checks that every view's corner indices are ascending board indices, one per pixel, and
/// at least [`crate::MIN_PARTIAL_CORNERS`] (all of them when `complete`).
pub(crate) fn check_views(board: &Board, views: &[BoardView], complete: bool) -> Result<(), CalibError> {
    for v in views {
        let mismatch = |field: &'static str, value: String, expected: String| CalibError::ViewMismatch {
            view: v.name.clone(),
            field,
            value,
            expected,
        };
        if v.corner_ids.len() != v.corners_px.len() {
            return Err(mismatch(
                "corner_ids",
                v.corner_ids.len().to_string(),
                format!("one per pixel ({})", v.corners_px.len()),
            ));
        }
        if complete && !v.is_complete(board) {
            return Err(mismatch(
                "corners",
                v.corners_px.len().to_string(),
                format!("{} ({}x{}): every corner", board.corner_count(), board.cols, board.rows),
            ));
        }
        if v.corners_px.len() < crate::MIN_PARTIAL_CORNERS.min(board.corner_count()) {
            return Err(mismatch(
                "corners",
                v.corners_px.len().to_string(),
                format!("at least {}", crate::MIN_PARTIAL_CORNERS.min(board.corner_count())),
            ));
        }
        let ascending = v.corner_ids.windows(2).all(|w| w[0] < w[1]);
        if !ascending || v.corner_ids.last().is_some_and(|&i| i >= board.corner_count()) {
            return Err(mismatch(
                "corner_ids",
                format!("{:?}", v.corner_ids),
                format!("ascending indices below {}", board.corner_count()),
            ));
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
    check_views(board, views, false)?;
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
    let mut objects: Vec<Vec<Point3<f64>>> = views.iter().map(|v| v.object_points(board)).collect();
    // The corners kept per view (outliers dropped as the fit goes), and how many were dropped.
    let mut pixels: Vec<Vec<Point2<f64>>> = views.iter().map(|v| v.corners_px.clone()).collect();
    let board_xys: Vec<Vec<Point2<f64>>> =
        objects.iter().map(|o| o.iter().map(|p| Point2::new(p.x, p.y)).collect()).collect();
    let homographies: Vec<Matrix3<f64>> = views
        .iter()
        .zip(&board_xys)
        .map(|(v, xy)| homography_dlt(xy, &v.corners_px))
        .collect::<Result<_, _>>()?;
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
    let mut poses: Vec<[f64; 6]> = views
        .iter()
        .zip(&board_xys)
        .map(|(v, xy)| initial_pose(xy, &v.corners_px, &k0))
        .collect::<Result<_, _>>()?;
    let mut k = [k0[(0, 0)], k0[(1, 1)], k0[(0, 2)], k0[(1, 2)], 0.0, 0.0, 0.0, 0.0, 0.0];
    let settings = LmSettings { max_iterations: config.max_iterations, ..LmSettings::default() };

    for round in 0..=config.reject_rounds {
        let active: Vec<usize> = (0..views.len()).filter(|&i| used[i]).collect();
        let problem = IntrinsicsProblem {
            views: active.iter().map(|&i| (objects[i].as_slice(), pixels[i].as_slice())).collect(),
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
        // One kind of change per round, grossest first, so that a bad view spoiling the fit
        // does not get good views or corners rejected with it: views far above the median,
        // then outlier corners, then views above the absolute cap.
        let rms: Vec<f64> =
            active.iter().map(|&i| view_rms(&k, &poses[i], &objects[i], &pixels[i])).collect();
        let median = median_of(&rms);
        let relative = (config.reject_factor * median).max(config.reject_min_rms_px);
        let mut changed = reject_views(&active, &rms, relative, &mut used, needed);
        if !changed {
            for &i in &active {
                changed |= drop_outlier_corners(
                    &k,
                    &poses[i],
                    &mut objects[i],
                    &mut pixels[i],
                    config.corner_outlier_px,
                );
            }
        }
        if !changed {
            changed = reject_views(&active, &rms, config.max_view_rms_px, &mut used, needed);
        }
        if !changed {
            break;
        }
    }

    // Rejected views: refit their pose to the final camera, for their RMS.
    for i in (0..views.len()).filter(|&i| !used[i]) {
        let problem = PoseProblem { k: &k, object: &objects[i], observed: &pixels[i] };
        minimize(&problem, &mut poses[i], settings);
    }
    let mut total_sq = 0.0;
    let mut total_corners = 0usize;
    let mut fits = Vec::with_capacity(views.len());
    let mut r = Vec::new();
    for (i, v) in views.iter().enumerate() {
        r.clear();
        push_residuals(&k, &poses[i], &objects[i], &pixels[i], &mut r);
        if used[i] {
            total_sq += r.iter().map(|x| x * x).sum::<f64>();
            total_corners += pixels[i].len();
        }
        fits.push(ViewFit {
            name: v.name.clone(),
            rms_px: rms_of(&r),
            corners_used: pixels[i].len(),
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

/// Marks the active views whose RMS exceeds `limit_px` as unused, keeping at least `needed`
/// views; whether any was.
fn reject_views(active: &[usize], rms: &[f64], limit_px: f64, used: &mut [bool], needed: usize) -> bool {
    let mut changed = false;
    for (j, &i) in active.iter().enumerate() {
        if rms[j] > limit_px && used.iter().filter(|u| **u).count() > needed {
            used[i] = false;
            changed = true;
        }
    }
    changed
}

/// Drops the corners of one view whose reprojection error exceeds `limit_px`, keeping at least
/// [`crate::MIN_PARTIAL_CORNERS`]; whether any was dropped.
fn drop_outlier_corners(
    k: &[f64],
    pose: &[f64],
    object: &mut Vec<Point3<f64>>,
    pixels: &mut Vec<Point2<f64>>,
    limit_px: f64,
) -> bool {
    let keep: Vec<bool> = object
        .iter()
        .zip(pixels.iter())
        .map(|(o, p)| project(k, pose, o).is_some_and(|q| (q - p).norm() <= limit_px))
        .collect();
    let kept = keep.iter().filter(|k| **k).count();
    if kept == keep.len() || kept < crate::MIN_PARTIAL_CORNERS {
        return false;
    }
    let mut flags = keep.iter();
    object.retain(|_| flags.next().copied().unwrap_or(true));
    let mut flags = keep.iter();
    pixels.retain(|_| flags.next().copied().unwrap_or(true));
    true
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
