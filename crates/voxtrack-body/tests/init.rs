//! Initialization on a voxelized body (our own capsules at a known pose: a unit test; the
//! honest figure comes from rendered meshes through the tracker).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::Point3;
use voxtrack_body::{
    BodyDimensions, DistanceField, FitConfig, InitConfig, Skeleton, closest_on_segment, human_skeleton,
    initialize, standing_pose,
};

const CELL_M: f64 = 0.02;

/// The voxels of a voxelized volume that have an empty 6-neighbour (the hull's surface voxels).
fn surface(points: &[Point3<f64>]) -> Vec<Point3<f64>> {
    let key = |p: &Point3<f64>| {
        [(p.x / CELL_M).floor() as i64, (p.y / CELL_M).floor() as i64, (p.z / CELL_M).floor() as i64]
    };
    let full: std::collections::HashSet<[i64; 3]> = points.iter().map(key).collect();
    points
        .iter()
        .filter(|p| {
            let [x, y, z] = key(p);
            [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]]
                .iter()
                .any(|[dx, dy, dz]| !full.contains(&[x + dx, y + dy, z + dz]))
        })
        .copied()
        .collect()
}

fn voxelize(skeleton: &Skeleton, q: &[f64]) -> Vec<Point3<f64>> {
    let frames = skeleton.forward(q);
    let segments: Vec<_> =
        skeleton.bones().iter().map(|b| (skeleton.bone_segment(&frames, b), b.radius_m)).collect();
    let mut points = Vec::new();
    for iz in 0..110 {
        for iy in -60..60 {
            for ix in -60..60 {
                let p = Point3::new(
                    (ix as f64 + 0.5) * CELL_M,
                    (iy as f64 + 0.5) * CELL_M,
                    (iz as f64 + 0.5) * CELL_M,
                );
                if segments.iter().any(|((a, b), r)| (p - closest_on_segment(&p, a, b).0).norm() <= *r) {
                    points.push(p);
                }
            }
        }
    }
    points
}

#[test]
fn finds_a_person_and_their_pose() {
    let d = BodyDimensions::from_height(1.7);
    let skeleton = human_skeleton(&d).unwrap();
    let mut truth = standing_pose(&skeleton, &d, 0.1, -0.1, 0.7);
    truth[skeleton.dof_index("l_shoulder_abduct").unwrap()] = 0.9;
    truth[skeleton.dof_index("r_shoulder_abduct").unwrap()] = 0.3;
    truth[skeleton.dof_index("r_elbow_flex").unwrap()] = 0.5;
    let volume = voxelize(&skeleton, &truth);
    let mut field = DistanceField::new(Point3::new(-1.2, -1.2, 0.0), 0.04, [60, 60, 56]);
    field.rebuild(volume.iter().copied());
    let points = surface(&volume);
    let init =
        initialize(&points, Some(&field), &FitConfig::default(), &InitConfig::default()).expect("a person");
    assert!((init.dimensions.height_m() - 1.7).abs() < 0.05, "height {}", init.dimensions.height_m());
    let a = init.skeleton.canonical_positions(&init.skeleton.forward(&init.q));
    let b = skeleton.canonical_positions(&skeleton.forward(&truth));
    let mpjpe_mm =
        a.positions.iter().zip(&b.positions).map(|(x, y)| (x - y).norm()).sum::<f64>() / 16.0 * 1000.0;
    assert!(mpjpe_mm < 40.0, "MPJPE {mpjpe_mm:.1} mm, score {}", init.score);
}

#[test]
fn nobody_gives_none() {
    let points: Vec<Point3<f64>> = (0..50).map(|i| Point3::new(0.0, 0.0, i as f64 * 0.01)).collect();
    assert!(initialize(&points, None, &FitConfig::default(), &InitConfig::default()).is_none());
}
