//! Synthetic cameras and board views shared by the tests.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

use nalgebra::{Isometry3, Point2, Point3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};
use voxtrack_calib::{Board, BoardView};
use voxtrack_camera::{Camera, Distortion, Intrinsics};

/// The utrecht board.
pub fn board() -> Board {
    Board::new(8, 6, 0.115).unwrap()
}

/// A 644×486 camera with utrecht cam1's strong barrel distortion.
pub fn camera() -> Camera {
    Camera {
        name: "synthetic".into(),
        width: 644,
        height: 486,
        intrinsics: Intrinsics { fx_px: 490.0, fy_px: 488.0, cx_px: 330.0, cy_px: 236.0, skew_px: 0.0 },
        distortion: Distortion::from_array([-0.36, 0.18, -6.7e-5, 4.9e-5, -0.049]),
        camera_from_world: Isometry3::identity(),
    }
}

/// Random board poses in front of the camera (1.2–2.5 m, tilted up to ~45°), keeping only
/// those whose corners all land inside the image with a margin.
pub fn board_poses(camera: &Camera, board: &Board, count: usize, seed: u64) -> Vec<Isometry3<f64>> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let centre = Vector3::new(
        (board.cols - 1) as f64 * board.square_m / 2.0,
        (board.rows - 1) as f64 * board.square_m / 2.0,
        0.0,
    );
    let mut out = Vec::new();
    while out.len() < count {
        let axis = Vector3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), 0.0);
        let tilt = rng.random_range(0.1..0.8);
        let spin = rng.random_range(-0.4..0.4);
        let rotation = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), spin)
            * UnitQuaternion::new(axis.normalize() * tilt);
        // Board centre at (x, y, z) in the camera frame; board z towards the camera means the
        // board's normal points at -z_camera: rotate the board by 180° about x first.
        let flip = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
        let rotation = rotation * flip;
        let z = rng.random_range(1.2..2.5);
        let at = Vector3::new(rng.random_range(-0.4..0.4) * z, rng.random_range(-0.3..0.3) * z, z);
        let t = at - rotation * centre;
        let pose = Isometry3::from_parts(Translation3::from(t), rotation);
        let mut cam = camera.clone();
        cam.camera_from_world = pose;
        let inside = board
            .object_points()
            .iter()
            .all(|p| cam.project(p).is_some_and(|q| q.x > 15.0 && q.y > 15.0 && q.x < 629.0 && q.y < 471.0));
        if inside {
            out.push(pose);
        }
    }
    out
}

/// Exact projections of the board's corners, plus Gaussian noise of `sigma_px`.
pub fn views(
    camera: &Camera,
    board: &Board,
    poses: &[Isometry3<f64>],
    sigma_px: f64,
    seed: u64,
) -> Vec<BoardView> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let noise = Normal::new(0.0, sigma_px.max(1e-300)).unwrap();
    poses
        .iter()
        .enumerate()
        .map(|(i, pose)| {
            let mut cam = camera.clone();
            cam.camera_from_world = *pose;
            let corners_px = board
                .object_points()
                .iter()
                .map(|p: &Point3<f64>| {
                    let q = cam.project(p).unwrap();
                    if sigma_px > 0.0 {
                        Point2::new(q.x + noise.sample(&mut rng), q.y + noise.sample(&mut rng))
                    } else {
                        q
                    }
                })
                .collect();
            BoardView::complete(format!("view{i}"), corners_px)
        })
        .collect()
}

/// Renders the board (white margin of half a square, then grey floor) seen by `camera` with
/// `camera_from_board`, 2×2 supersampled, plus mild deterministic noise.
pub fn render(
    camera: &Camera,
    board: &Board,
    camera_from_board: &Isometry3<f64>,
    seed: u64,
) -> image::GrayImage {
    const SUPERSAMPLE: usize = 2;
    let board_from_camera = camera_from_board.inverse();
    let eye = board_from_camera * Point3::origin();
    let sq = board.square_m;
    let (x_min, x_max) = (-1.5 * sq, (board.cols as f64 + 0.5) * sq);
    let (y_min, y_max) = (-1.5 * sq, (board.rows as f64 + 0.5) * sq);
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let noise = Normal::new(0.0, 2.0).unwrap();
    image::GrayImage::from_fn(camera.width, camera.height, |x, y| {
        let mut acc = 0.0;
        for sy in 0..SUPERSAMPLE {
            for sx in 0..SUPERSAMPLE {
                let px = Point2::new(
                    f64::from(x) - 0.5 + (sx as f64 + 0.5) / SUPERSAMPLE as f64,
                    f64::from(y) - 0.5 + (sy as f64 + 0.5) / SUPERSAMPLE as f64,
                );
                let ray = board_from_camera.rotation * camera.unproject(&px);
                let value = if ray.z.abs() < 1e-12 {
                    90.0
                } else {
                    let t = -eye.z / ray.z;
                    let p = eye + ray * t;
                    if t <= 0.0 || p.x < x_min || p.x > x_max || p.y < y_min || p.y > y_max {
                        90.0
                    } else if p.x < -sq
                        || p.x > board.cols as f64 * sq
                        || p.y < -sq
                        || p.y > board.rows as f64 * sq
                    {
                        220.0
                    } else {
                        let (i, j) = ((p.x / sq).floor() as i64, (p.y / sq).floor() as i64);
                        if (i + j).rem_euclid(2) == 0 { 30.0 } else { 220.0 }
                    }
                };
                acc += value;
            }
        }
        let v = acc / (SUPERSAMPLE * SUPERSAMPLE) as f64 + noise.sample(&mut rng);
        image::Luma([v.round().clamp(0.0, 255.0) as u8])
    })
}

/// The camera's exact projections of the board corners.
pub fn true_corners(camera: &Camera, board: &Board, camera_from_board: &Isometry3<f64>) -> Vec<Point2<f64>> {
    let mut cam = camera.clone();
    cam.camera_from_world = *camera_from_board;
    board.object_points().iter().map(|p| cam.project(p).unwrap()).collect()
}
