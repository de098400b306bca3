//! Comparing a rig from [`crate::calibrate_extrinsics`] with another calibration of the same
//! cameras in the same board's world (an earlier calibration, a vendor's file).
//!
//! Both worlds are defined by the board, but each may put its origin at another corner of the
//! inner-corner grid and its x along either side, and a file's z may point down. The worlds
//! are therefore matched by the discrete symmetry of the grid ([`board_symmetry`]: z kept or
//! flipped, a quarter turn `k` about z, one of the grid's four outer corners at the origin)
//! that brings the camera centres closest; nothing is fitted, so the distances reported are
//! the calibrations' disagreement, not what is left after an alignment.

use nalgebra::{Isometry3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use serde::Serialize;
use voxtrack_camera::CameraRig;

use crate::board::Board;
use crate::error::CalibError;

/// One camera of both rigs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CameraComparison {
    /// The camera's name (the same in both rigs).
    pub name: String,
    /// Distance between the two camera centres, metres.
    pub centre_distance_m: f64,
    /// Angle of the rotation between the two camera orientations, degrees.
    pub rotation_difference_deg: f64,
    /// The camera's centre in the other rig's world: ours (mapped by the symmetry) and theirs.
    pub centre_m: [f64; 3],
    /// See [`CameraComparison::centre_m`].
    pub reference_centre_m: [f64; 3],
}

/// The result of [`compare_rigs`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RigComparison {
    /// Per camera found in both rigs, in the order of the first rig.
    pub cameras: Vec<CameraComparison>,
    /// The grid symmetry chosen: quarter turns about z (0–3) …
    pub quarter_turns: u8,
    /// … after turning the world upside down (a half turn about x) when true …
    pub z_flipped: bool,
    /// … with our grid corner this (0–3, see [`board_symmetry`]) at the reference's origin.
    pub origin_corner: u8,
    /// That symmetry: the reference's world from ours.
    #[serde(skip)]
    pub reference_from_ours: Isometry3<f64>,
}

/// The reference world from ours for one symmetry of the `cols × rows` grid of `square_m`
/// squares: z flipped by a half turn about x (when `z_flipped`), a quarter turn about z
/// `quarter_turns` times, then the shift that takes our grid corner `origin_corner` (0–3:
/// corner index 0, cols − 1, the last row's first, the last) to the origin.
pub fn board_symmetry(
    board: &Board,
    quarter_turns: u8,
    z_flipped: bool,
    origin_corner: u8,
) -> Isometry3<f64> {
    let flip = if z_flipped {
        Rotation3::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
    } else {
        Rotation3::identity()
    };
    let turn = Rotation3::from_axis_angle(
        &Vector3::z_axis(),
        f64::from(quarter_turns) * std::f64::consts::FRAC_PI_2,
    );
    let rotation = turn * flip;
    let (w, h) = ((board.cols - 1) as f64 * board.square_m, (board.rows - 1) as f64 * board.square_m);
    let corner = match origin_corner % 4 {
        0 => Point3::new(0.0, 0.0, 0.0),
        1 => Point3::new(w, 0.0, 0.0),
        2 => Point3::new(0.0, h, 0.0),
        _ => Point3::new(w, h, 0.0),
    };
    Isometry3::from_parts(
        Translation3::from(-(rotation * corner.coords)),
        UnitQuaternion::from_rotation_matrix(&rotation),
    )
}

/// Compares the cameras `ours` and `reference` share (by name), both in worlds defined by
/// `board` (origin at an inner corner, axes along the grid): see the module docs. An error when
/// they share no camera.
pub fn compare_rigs(
    ours: &CameraRig,
    reference: &CameraRig,
    board: &Board,
) -> Result<RigComparison, CalibError> {
    let pairs: Vec<_> =
        ours.cameras.iter().filter_map(|c| reference.find(&c.name).map(|(_, r)| (c, r))).collect();
    if pairs.is_empty() {
        return Err(CalibError::Camera {
            camera: ours.cameras.first().map_or_else(String::new, |c| c.name.clone()),
            reason: "no camera of this rig is in the reference (cameras are matched by name)".into(),
        });
    }
    let mut best: Option<(f64, u8, bool, u8)> = None;
    for z_flipped in [false, true] {
        for k in 0..4u8 {
            for corner in 0..4u8 {
                let t = board_symmetry(board, k, z_flipped, corner);
                let cost: f64 = pairs.iter().map(|(o, r)| (t * o.centre() - r.centre()).norm_squared()).sum();
                if best.is_none_or(|(b, ..)| cost < b) {
                    best = Some((cost, k, z_flipped, corner));
                }
            }
        }
    }
    let Some((_, quarter_turns, z_flipped, origin_corner)) = best else {
        return Err(CalibError::Degenerate { stage: "comparison", reason: "no symmetry".into() });
    };
    let reference_from_ours = board_symmetry(board, quarter_turns, z_flipped, origin_corner);
    let cameras = pairs
        .iter()
        .map(|(o, r)| {
            let centre = reference_from_ours * o.centre();
            let reference_centre = r.centre();
            // Our camera_from_world in the reference world against theirs.
            let ours_in_reference = o.camera_from_world.rotation * reference_from_ours.rotation.inverse();
            let difference = ours_in_reference * r.camera_from_world.rotation.inverse();
            CameraComparison {
                name: o.name.clone(),
                centre_distance_m: (centre - reference_centre).norm(),
                rotation_difference_deg: difference.angle().to_degrees(),
                centre_m: [centre.x, centre.y, centre.z],
                reference_centre_m: [reference_centre.x, reference_centre.y, reference_centre.z],
            }
        })
        .collect();
    Ok(RigComparison { cameras, quarter_turns, z_flipped, origin_corner, reference_from_ours })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use voxtrack_camera::Camera;

    fn camera(name: &str, eye: Point3<f64>) -> Camera {
        let k = voxtrack_camera::Intrinsics {
            fx_px: 500.0,
            fy_px: 500.0,
            cx_px: 320.0,
            cy_px: 240.0,
            skew_px: 0.0,
        };
        Camera::look_at(name, 640, 480, k, &eye, &Point3::new(0.4, 0.3, 0.0), &Vector3::z()).unwrap()
    }

    #[test]
    fn every_symmetry_maps_the_grid_onto_a_grid_with_a_corner_at_the_origin() {
        let board = Board::new(8, 6, 0.1).unwrap();
        for z in [false, true] {
            for k in 0..4 {
                for corner in 0..4 {
                    let t = board_symmetry(&board, k, z, corner);
                    let (w, h) = if k % 2 == 0 { (7.0, 5.0) } else { (5.0, 7.0) };
                    let mapped: Vec<Point3<f64>> = board.object_points().iter().map(|p| t * p).collect();
                    assert!(mapped.iter().any(|q| q.coords.norm() < 1e-9));
                    let span = |f: fn(&Point3<f64>) -> f64| {
                        let v: Vec<f64> = mapped.iter().map(f).collect();
                        v.iter().copied().fold(f64::MIN, f64::max)
                            - v.iter().copied().fold(f64::MAX, f64::min)
                    };
                    assert!((span(|q| q.x) - 0.1 * w).abs() < 1e-9 && (span(|q| q.y) - 0.1 * h).abs() < 1e-9);
                    for q in &mapped {
                        let (i, j) = (q.x / 0.1, q.y / 0.1);
                        assert!((i - i.round()).abs() < 1e-9 && (j - j.round()).abs() < 1e-9, "{q}");
                        assert!(q.z.abs() < 1e-12);
                    }
                }
            }
        }
    }

    #[test]
    fn a_rig_in_a_relabelled_world_compares_equal() {
        let board = Board::new(8, 6, 0.1).unwrap();
        let ours = CameraRig::new(vec![
            camera("a", Point3::new(3.0, -2.0, 2.5)),
            camera("b", Point3::new(-2.0, 2.5, 2.0)),
            camera("c", Point3::new(4.0, 3.0, 2.2)),
        ]);
        // The same cameras in a world turned by three quarters, upside down, origin elsewhere.
        let t = board_symmetry(&board, 3, true, 2);
        let mut theirs = ours.clone();
        for c in &mut theirs.cameras {
            c.camera_from_world *= t.inverse();
        }
        let cmp = compare_rigs(&ours, &theirs, &board).unwrap();
        assert_eq!((cmp.quarter_turns, cmp.z_flipped, cmp.origin_corner), (3, true, 2));
        for c in &cmp.cameras {
            assert!(c.centre_distance_m < 1e-9 && c.rotation_difference_deg < 1e-6, "{c:?}");
        }
        // A camera moved by 3 cm and turned by 1 degree shows it.
        let mut moved = theirs.clone();
        let shift = Isometry3::from_parts(
            Translation3::new(0.03, 0.0, 0.0),
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 1f64.to_radians()),
        );
        moved.cameras[1].camera_from_world = shift * moved.cameras[1].camera_from_world;
        let cmp = compare_rigs(&ours, &moved, &board).unwrap();
        let b = &cmp.cameras[1];
        assert!((b.rotation_difference_deg - 1.0).abs() < 1e-6, "{b:?}");
        assert!(b.centre_distance_m > 0.02 && cmp.cameras[0].centre_distance_m < 1e-9);
        // No shared camera: an error.
        let other = CameraRig::new(vec![camera("z", Point3::new(1.0, 1.0, 2.0))]);
        assert!(compare_rigs(&ours, &other, &board).is_err());
    }
}
