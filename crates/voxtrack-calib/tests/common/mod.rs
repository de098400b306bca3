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
        let inside = board.object_points().iter().all(|p| {
            cam.project(p).is_some_and(|q| q.x > 15.0 && q.y > 15.0 && q.x < 629.0 && q.y < 471.0)
        });
        if inside {
            out.push(pose);
        }
    }
    out
}

/// Exact projections of the board's corners, plus Gaussian noise of `sigma_px`.
pub fn views(camera: &Camera, board: &Board, poses: &[Isometry3<f64>], sigma_px: f64, seed: u64) -> Vec<BoardView> {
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
            BoardView { name: format!("view{i}"), corners_px }
        })
        .collect()
}
