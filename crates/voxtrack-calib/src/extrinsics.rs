//! Extrinsic calibration: each camera's pose from the boards it sees (planar PnP), then a
//! bundle adjustment of every camera pose and every board pose but the first, which defines
//! the world.

use nalgebra::{Isometry3, Point2, Point3};
use serde::Serialize;
use voxtrack_camera::{Camera, CameraRig};

use crate::board::Board;
use crate::error::CalibError;
use crate::geometry::{homography_dlt, pose_from_homography, pose_from_slice, pose_to_vector};
use crate::intrinsics::{BoardView, PoseProblem, push_residuals, rms_of};
use crate::lm::{LmSettings, Problem, minimize};

/// One camera's input: its intrinsics (the pose is ignored) and the boards it sees.
#[derive(Debug, Clone)]
pub struct CameraObservations {
    /// The camera: name, image size, intrinsics and distortion.
    pub camera: Camera,
    /// `(board pose index, corners)`: views sharing an index see the board in the same place
    /// (one static board: every index 0; a moving board seen by synchronized cameras: the
    /// frame number). Board pose 0 defines the world.
    pub views: Vec<(usize, BoardView)>,
    /// Turn this camera's detections by 180° (the board's origin at the opposite corner):
    /// an 8×6 board looks the same both ways, so cameras on opposite sides of it pick
    /// opposite corners unless told (or unless [`ExtrinsicsConfig::reference`] decides).
    pub turn_board: bool,
}

/// Settings of [`calibrate_extrinsics`].
#[derive(Debug, Clone, Default)]
pub struct ExtrinsicsConfig {
    /// A rough earlier calibration (z up) that settles the 180° ambiguity of
    /// [`CameraObservations::turn_board`]: with two or more of the cameras in it, their
    /// orientations are chosen together so that the distances between camera centres match
    /// it (its world may label the board differently); with one, the orientation whose
    /// centre lies nearer its reference centre.
    pub reference: Option<CameraRig>,
}

/// One camera's fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CameraFit {
    /// The camera's name.
    pub name: String,
    /// Views used.
    pub views: usize,
    /// Reprojection RMS over its views, pixels.
    pub rms_px: f64,
    /// Camera centre in the world, metres.
    pub centre_m: [f64; 3],
    /// Whether its detections were turned by 180° (asked for, or chosen by the reference).
    pub turned: bool,
}

/// The result of [`calibrate_extrinsics`].
#[derive(Debug, Clone)]
pub struct ExtrinsicCalibration {
    /// The cameras with their poses; world: board pose 0, origin at its first corner, z up
    /// (out of the board's face), metres.
    pub rig: CameraRig,
    /// Per camera, in input order.
    pub cameras: Vec<CameraFit>,
    /// Reprojection RMS over every view, pixels.
    pub rms_px: f64,
    /// `world_from_board` of every board pose index seen.
    pub world_from_board: Vec<Option<Isometry3<f64>>>,
}

/// Camera parameters as the `[fx, fy, cx, cy, k1, k2, p1, p2, k3]` array the projection uses.
fn intrinsic_array(camera: &Camera) -> [f64; 9] {
    let k = &camera.intrinsics;
    let d = camera.distortion.as_array();
    [k.fx_px, k.fy_px, k.cx_px, k.cy_px, d[0], d[1], d[2], d[3], d[4]]
}

/// `camera_from_board` of one view by planar PnP: a homography between the board and the
/// undistorted normalized corners, decomposed (Zhang §3.1), then refined by
/// Levenberg–Marquardt on the pixel reprojection error with the full lens model.
pub fn board_pose(
    camera: &Camera,
    board: &Board,
    corners_px: &[Point2<f64>],
) -> Result<Isometry3<f64>, CalibError> {
    let object = board.object_points();
    let board_xy: Vec<Point2<f64>> = object.iter().map(|p| Point2::new(p.x, p.y)).collect();
    let normalized: Vec<Point2<f64>> =
        corners_px.iter().map(|p| Point2::from(camera.undistorted_normalized(p))).collect();
    let h = homography_dlt(&board_xy, &normalized)?;
    let pose = pose_from_homography(&h, &nalgebra::Matrix3::identity())?;
    let mut params: Vec<f64> = pose_to_vector(&pose).iter().copied().collect();
    let k = intrinsic_array(camera);
    let problem = PoseProblem { k: &k, object: &object, observed: corners_px };
    minimize(&problem, &mut params, LmSettings::default());
    Ok(pose_from_slice(&params))
}

/// Corner order turned by 180° (index i ↔ n − 1 − i).
fn turned(corners: &[Point2<f64>]) -> Vec<Point2<f64>> {
    corners.iter().rev().copied().collect()
}

struct Observation {
    camera: usize,
    board: usize,
    corners: Vec<Point2<f64>>,
}

/// Bundle adjustment: parameters are 6 per camera (camera_from_world), then 6 per board pose
/// index ≥ 1 (world_from_board); board 0 is the world.
struct BundleProblem<'a> {
    ks: Vec<[f64; 9]>,
    object: &'a [Point3<f64>],
    observations: &'a [Observation],
    board_slot: Vec<Option<usize>>,
    cameras: usize,
}

impl BundleProblem<'_> {
    fn board_base(&self, board: usize) -> Option<usize> {
        self.board_slot[board].map(|s| 6 * self.cameras + 6 * s)
    }
}

impl Problem for BundleProblem<'_> {
    fn parameter_count(&self) -> usize {
        6 * self.cameras + 6 * self.board_slot.iter().flatten().count()
    }
    fn group_count(&self) -> usize {
        self.observations.len()
    }
    fn group_parameters(&self, group: usize) -> Vec<usize> {
        let o = &self.observations[group];
        let mut idx: Vec<usize> = (6 * o.camera..6 * o.camera + 6).collect();
        if let Some(b) = self.board_base(o.board) {
            idx.extend(b..b + 6);
        }
        idx
    }
    fn group_residuals(&self, group: usize, params: &[f64], out: &mut Vec<f64>) {
        out.clear();
        let o = &self.observations[group];
        let camera_from_world = pose_from_slice(&params[6 * o.camera..6 * o.camera + 6]);
        let world_from_board =
            self.board_base(o.board).map_or_else(Isometry3::identity, |b| pose_from_slice(&params[b..b + 6]));
        let camera_from_board = pose_to_vector(&(camera_from_world * world_from_board));
        push_residuals(&self.ks[o.camera], camera_from_board.as_slice(), self.object, &o.corners, out);
    }
}

/// Sum of squared reprojection errors of `corners` with a camera pose and a board pose.
fn reprojection_cost(
    camera: &Camera,
    object: &[Point3<f64>],
    camera_from_board: &Isometry3<f64>,
    corners: &[Point2<f64>],
) -> f64 {
    let mut r = Vec::new();
    push_residuals(
        &intrinsic_array(camera),
        pose_to_vector(camera_from_board).as_slice(),
        object,
        corners,
        &mut r,
    );
    r.iter().map(|v| v * v).sum()
}

/// Fewest cameras in the reference for [`joint_reference_turns`]; with more than
/// [`MAX_JOINT_CAMERAS`] the per-camera rule is used.
const MIN_JOINT_CAMERAS: usize = 2;
/// See [`MIN_JOINT_CAMERAS`].
const MAX_JOINT_CAMERAS: usize = 12;

/// The board orientations (turned or not, see [`CameraObservations::turn_board`]) of the
/// cameras that see board pose 0 and are in the reference, chosen together so that the
/// distances between their centres best match the reference's (a test that does not depend
/// on how the reference labels the board: its origin may sit at another corner, its x along
/// the other side). The first such camera keeps the per-camera rule (the orientation whose
/// centre is nearer its reference centre), which only picks the world's origin corner. `None`
/// per camera where the per-camera rule applies.
fn joint_reference_turns(
    board: &Board,
    inputs: &[CameraObservations],
    config: &ExtrinsicsConfig,
) -> Result<Vec<Option<bool>>, CalibError> {
    let mut out = vec![None; inputs.len()];
    let Some(reference) = &config.reference else { return Ok(out) };
    // (camera index, plain centre, turned centre, reference centre)
    let mut cams = Vec::new();
    for (c, input) in inputs.iter().enumerate() {
        let Some((_, view)) = input.views.iter().find(|(b, _)| *b == 0) else { continue };
        let Some((_, reference_camera)) = reference.find(&input.camera.name) else { continue };
        let centre = |corners: &[Point2<f64>]| -> Result<Point3<f64>, CalibError> {
            Ok(board_pose(&input.camera, board, corners)?.inverse() * Point3::origin())
        };
        cams.push((
            c,
            centre(&view.corners_px)?,
            centre(&turned(&view.corners_px))?,
            reference_camera.centre(),
        ));
    }
    if cams.len() < MIN_JOINT_CAMERAS || cams.len() > MAX_JOINT_CAMERAS {
        return Ok(out);
    }
    let first_turned = {
        let (_, plain, other, r) = &cams[0];
        (other - r).norm() < (plain - r).norm()
    };
    let mut best: Option<(f64, usize)> = None;
    for mask in 0..(1usize << (cams.len() - 1)) {
        let turn_of = |i: usize| if i == 0 { first_turned } else { mask >> (i - 1) & 1 == 1 };
        let centre_of = |i: usize| if turn_of(i) { cams[i].2 } else { cams[i].1 };
        let mut cost = 0.0;
        for i in 0..cams.len() {
            for j in i + 1..cams.len() {
                let ours = (centre_of(i) - centre_of(j)).norm();
                let theirs = (cams[i].3 - cams[j].3).norm();
                cost += (ours - theirs).powi(2);
            }
        }
        if best.is_none_or(|(b, _)| cost < b) {
            best = Some((cost, mask));
        }
    }
    if let Some((_, mask)) = best {
        for (i, (c, ..)) in cams.iter().enumerate() {
            out[*c] = Some(if i == 0 { first_turned } else { mask >> (i - 1) & 1 == 1 });
        }
    }
    Ok(out)
}

/// Solves every camera's pose in the world of board pose 0 (origin at its first corner, x
/// along its rows, z up out of its face, metres), then refines all camera poses and the other
/// board poses jointly (bundle adjustment; intrinsics fixed).
///
/// Cameras are posed in turn from a board pose already placed in the world; a camera that
/// shares no board pose with the others is an error.
pub fn calibrate_extrinsics(
    board: &Board,
    inputs: &[CameraObservations],
    config: &ExtrinsicsConfig,
) -> Result<ExtrinsicCalibration, CalibError> {
    let object = board.object_points();
    let mut names: Vec<&str> = Vec::new();
    for input in inputs {
        let name = input.camera.name.as_str();
        if names.contains(&name) {
            return Err(CalibError::Camera { camera: name.into(), reason: "given twice".into() });
        }
        names.push(name);
        if input.views.is_empty() {
            return Err(CalibError::TooFewViews {
                context: format!("extrinsics, camera {name}"),
                cols: board.cols,
                rows: board.rows,
                found: 0,
                total: 0,
                needed: 1,
                hint: ": no view of the board".into(),
            });
        }
        crate::intrinsics::check_views(
            board,
            &input.views.iter().map(|(_, v)| v.clone()).collect::<Vec<_>>(),
            true,
        )?;
    }
    let boards = inputs.iter().flat_map(|i| i.views.iter().map(|(b, _)| *b + 1)).max().unwrap_or(0);
    if inputs.iter().all(|i| i.views.iter().all(|(b, _)| *b != 0)) {
        return Err(CalibError::Camera {
            camera: names.first().map_or_else(String::new, |n| n.to_string()),
            reason: "no camera sees board pose 0, which defines the world".into(),
        });
    }

    let joint_turns = joint_reference_turns(board, inputs, config)?;

    // Initialization: place cameras and boards in turn.
    let mut camera_from_world: Vec<Option<Isometry3<f64>>> = vec![None; inputs.len()];
    let mut world_from_board: Vec<Option<Isometry3<f64>>> = vec![None; boards];
    world_from_board[0] = Some(Isometry3::identity());
    let mut turned_flags: Vec<bool> = inputs.iter().map(|i| i.turn_board).collect();
    loop {
        let mut progress = false;
        for (c, input) in inputs.iter().enumerate() {
            if camera_from_world[c].is_some() {
                continue;
            }
            let Some((b, view)) = input.views.iter().find(|(b, _)| world_from_board[*b].is_some()) else {
                continue;
            };
            let Some(wfb) = world_from_board[*b] else { continue };
            let pose_of = |turn: bool| -> Result<Isometry3<f64>, CalibError> {
                let corners = if turn { turned(&view.corners_px) } else { view.corners_px.clone() };
                Ok(board_pose(&input.camera, board, &corners)? * wfb.inverse())
            };
            let mut turn = input.turn_board;
            let reference = config
                .reference
                .as_ref()
                .and_then(|r| r.find(&input.camera.name))
                .map(|(_, cam)| cam.centre());
            if let Some(t) = joint_turns[c] {
                turn = t;
            } else if let Some(reference_centre) = reference {
                let plain = pose_of(false)?;
                let other = pose_of(true)?;
                let d = |p: &Isometry3<f64>| (p.inverse() * Point3::origin() - reference_centre).norm();
                turn = d(&other) < d(&plain);
            }
            turned_flags[c] = turn;
            camera_from_world[c] = Some(pose_of(turn)?);
            progress = true;
        }
        // Place the boards the posed cameras see (nuisance poses: either orientation fits).
        for (c, input) in inputs.iter().enumerate() {
            let Some(cfw) = camera_from_world[c] else { continue };
            for (b, view) in &input.views {
                if world_from_board[*b].is_none() {
                    world_from_board[*b] =
                        Some(cfw.inverse() * board_pose(&input.camera, board, &view.corners_px)?);
                    progress = true;
                }
            }
        }
        if !progress {
            break;
        }
    }
    if let Some(c) = camera_from_world.iter().position(Option::is_none) {
        return Err(CalibError::Camera {
            camera: inputs[c].camera.name.clone(),
            reason: "shares no board pose with the cameras already placed".into(),
        });
    }

    // Observations with their orientation: for board 0 the camera's choice; for other boards
    // the orientation that fits the initial board pose better.
    let mut observations = Vec::new();
    for (c, input) in inputs.iter().enumerate() {
        let cfw = camera_from_world[c].unwrap_or_else(Isometry3::identity);
        for (b, view) in &input.views {
            let corners = if *b == 0 {
                if turned_flags[c] { turned(&view.corners_px) } else { view.corners_px.clone() }
            } else {
                let wfb = world_from_board[*b].unwrap_or_else(Isometry3::identity);
                let plain = reprojection_cost(&input.camera, &object, &(cfw * wfb), &view.corners_px);
                let other = turned(&view.corners_px);
                let turned_cost = reprojection_cost(&input.camera, &object, &(cfw * wfb), &other);
                if turned_cost < plain { other } else { view.corners_px.clone() }
            };
            observations.push(Observation { camera: c, board: *b, corners });
        }
    }
    let mut board_slot = vec![None; boards];
    let mut slots = 0;
    for (b, slot) in board_slot.iter_mut().enumerate().skip(1) {
        if world_from_board[b].is_some() {
            *slot = Some(slots);
            slots += 1;
        }
    }
    let problem = BundleProblem {
        ks: inputs.iter().map(|i| intrinsic_array(&i.camera)).collect(),
        object: &object,
        observations: &observations,
        board_slot: board_slot.clone(),
        cameras: inputs.len(),
    };
    let mut params = Vec::with_capacity(problem.parameter_count());
    for p in camera_from_world.iter().flatten() {
        params.extend(pose_to_vector(p).iter());
    }
    for (b, slot) in board_slot.iter().enumerate() {
        if slot.is_some()
            && let Some(p) = world_from_board[b]
        {
            params.extend(pose_to_vector(&p).iter());
        }
    }
    minimize(&problem, &mut params, LmSettings::default());

    let mut cameras = Vec::with_capacity(inputs.len());
    let mut fits = Vec::with_capacity(inputs.len());
    let (mut total_sq, mut total_corners) = (0.0, 0usize);
    let mut r = Vec::new();
    for (c, input) in inputs.iter().enumerate() {
        let mut camera = input.camera.clone();
        camera.camera_from_world = pose_from_slice(&params[6 * c..6 * c + 6]);
        let mut all = Vec::new();
        for g in (0..observations.len()).filter(|&g| observations[g].camera == c) {
            problem.group_residuals(g, &params, &mut r);
            all.extend_from_slice(&r);
        }
        total_sq += all.iter().map(|v| v * v).sum::<f64>();
        total_corners += all.len() / 2;
        let centre = camera.centre();
        fits.push(CameraFit {
            name: camera.name.clone(),
            views: input.views.len(),
            rms_px: rms_of(&all),
            centre_m: [centre.x, centre.y, centre.z],
            turned: turned_flags[c],
        });
        cameras.push(camera);
    }
    let mut world_from_board_out = vec![None; boards];
    world_from_board_out[0] = Some(Isometry3::identity());
    for (b, slot) in board_slot.iter().enumerate() {
        if let Some(s) = slot {
            let base = 6 * inputs.len() + 6 * s;
            world_from_board_out[b] = Some(pose_from_slice(&params[base..base + 6]));
        }
    }
    Ok(ExtrinsicCalibration {
        rig: CameraRig::new(cameras),
        cameras: fits,
        rms_px: (total_sq / total_corners.max(1) as f64).sqrt(),
        world_from_board: world_from_board_out,
    })
}
