//! Initialization of a seated person (issue 7, utrecht-4cam): our own capsules voxelized in a
//! seated pose, on a chair whose seat, back and legs are part of the volume (as in a real
//! hull), and a standing person who must stay standing.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::{Point3, Vector3};
use voxtrack_body::{
    BodyDimensions, DistanceField, FitConfig, InitConfig, Posture, Skeleton, closest_on_segment,
    human_skeleton, initialize, seated_pose, seated_top_fraction, standing_pose,
};

const CELL_M: f64 = 0.02;

fn key(p: &Point3<f64>) -> [i64; 3] {
    [(p.x / CELL_M).floor() as i64, (p.y / CELL_M).floor() as i64, (p.z / CELL_M).floor() as i64]
}

/// The voxels of a voxelized volume that have an empty 6-neighbour (the hull's surface voxels).
fn surface(points: &[Point3<f64>]) -> Vec<Point3<f64>> {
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

/// An axis-aligned box in the body's floor frame (forward, left, up; metres).
struct Block {
    min: [f64; 3],
    max: [f64; 3],
}

/// A chair under a person seated at `(x, y)` facing `heading`: seat under the thighs, a back
/// behind the pelvis, four legs.
fn chair(seat_top_m: f64) -> Vec<Block> {
    let (front, back, half_width) = (0.32, -0.16, 0.22);
    let mut blocks = vec![
        Block { min: [back, -half_width, seat_top_m - 0.04], max: [front, half_width, seat_top_m] },
        Block { min: [back - 0.04, -half_width, seat_top_m], max: [back, half_width, seat_top_m + 0.42] },
    ];
    for x in [back, front - 0.03] {
        for y in [-half_width, half_width - 0.03] {
            blocks.push(Block { min: [x, y, 0.0], max: [x + 0.03, y + 0.03, seat_top_m - 0.04] });
        }
    }
    blocks
}

fn voxelize(skeleton: &Skeleton, q: &[f64], blocks: &[Block]) -> Vec<Point3<f64>> {
    let frames = skeleton.forward(q);
    let segments: Vec<_> =
        skeleton.bones().iter().map(|b| (skeleton.bone_segment(&frames, b), b.radius_m)).collect();
    let (c, s) = (q[3].cos(), q[3].sin());
    let origin = Vector3::new(q[0], q[1], 0.0);
    let mut points = Vec::new();
    for iz in 0..110 {
        for iy in -60..60 {
            for ix in -60..60 {
                let p = Point3::new(
                    (ix as f64 + 0.5) * CELL_M,
                    (iy as f64 + 0.5) * CELL_M,
                    (iz as f64 + 0.5) * CELL_M,
                );
                // The point in the body's floor frame.
                let d = p - Point3::from(origin);
                let local = [c * d.x + s * d.y, -s * d.x + c * d.y, d.z];
                let in_block =
                    blocks.iter().any(|b| (0..3).all(|a| local[a] >= b.min[a] && local[a] <= b.max[a]));
                if in_block
                    || segments.iter().any(|((a, b), r)| (p - closest_on_segment(&p, a, b).0).norm() <= *r)
                {
                    points.push(p);
                }
            }
        }
    }
    points
}

fn mpjpe_mm(a: &Skeleton, qa: &[f64], b: &Skeleton, qb: &[f64]) -> f64 {
    let a = a.canonical_positions(&a.forward(qa));
    let b = b.canonical_positions(&b.forward(qb));
    a.positions.iter().zip(&b.positions).map(|(x, y)| (x - y).norm()).sum::<f64>() / 16.0 * 1000.0
}

fn field_of(volume: &[Point3<f64>]) -> DistanceField {
    let mut field = DistanceField::new(Point3::new(-1.2, -1.2, 0.0), 0.04, [60, 60, 56]);
    field.rebuild(volume.iter().copied());
    field
}

#[test]
fn seated_top_is_the_stature_less_the_thigh() {
    let d = BodyDimensions::from_height(1.8);
    let skeleton = human_skeleton(&d).unwrap();
    let q = seated_pose(&skeleton, &d, 0.0, 0.0, 0.0);
    let frames = skeleton.forward(&q);
    let head = voxtrack_body::head_centre_marker(&skeleton).unwrap();
    let head_top_m = skeleton.marker_position(&frames, &head).z + d.head_radius_m;
    assert!((head_top_m - 1.8 * seated_top_fraction()).abs() < 1e-9, "top {head_top_m}");
    let sole_m = skeleton
        .bones()
        .iter()
        .filter(|b| b.name.ends_with("_foot"))
        .map(|b| {
            let (a, e) = skeleton.bone_segment(&frames, b);
            a.z.min(e.z) - b.radius_m
        })
        .fold(f64::INFINITY, f64::min);
    assert!(sole_m.abs() < 0.01, "sole at {sole_m} m");
}

#[test]
fn finds_a_seated_person_on_a_chair() {
    let d = BodyDimensions::from_height(1.78);
    let skeleton = human_skeleton(&d).unwrap();
    let mut truth = seated_pose(&skeleton, &d, 0.1, -0.3, 2.2);
    for (name, deg) in [
        ("l_shoulder_flex", 35.0_f64),
        ("r_shoulder_flex", 25.0),
        ("l_elbow_flex", 55.0),
        ("r_elbow_flex", 65.0),
        ("l_hip_abduct", 8.0),
        ("r_hip_abduct", 8.0),
        ("lumbar_flex", -8.0),
    ] {
        truth[skeleton.dof_index(name).unwrap()] = deg.to_radians();
    }
    let thigh_radius_m = skeleton.bones().iter().find(|b| b.name == "l_thigh").unwrap().radius_m;
    let seat_top_m = truth[2] - d.pelvis_up_m - thigh_radius_m;
    let volume = voxelize(&skeleton, &truth, &chair(seat_top_m));
    let field = field_of(&volume);
    let points = surface(&volume);
    let init =
        initialize(&points, Some(&field), &FitConfig::default(), &InitConfig::default()).expect("a person");
    let error_mm = mpjpe_mm(&init.skeleton, &init.q, &skeleton, &truth);
    eprintln!(
        "seated: {:?}, stature {:.3} m, MPJPE {error_mm:.1} mm, score {:.5}",
        init.posture,
        init.dimensions.height_m(),
        init.score
    );
    assert_eq!(init.posture, Posture::Seated, "MPJPE {error_mm:.1} mm");
    assert!((init.dimensions.height_m() - 1.78).abs() < 0.15, "stature {}", init.dimensions.height_m());
    for name in ["l_hip_flex", "r_hip_flex", "l_knee_flex", "r_knee_flex"] {
        let deg = init.q[init.skeleton.dof_index(name).unwrap()].to_degrees();
        assert!((55.0..=125.0).contains(&deg), "{name} {deg:.0}°");
    }
    assert!(error_mm < 60.0, "MPJPE {error_mm:.1} mm, score {}", init.score);
}

#[test]
fn a_standing_person_stays_standing() {
    let d = BodyDimensions::from_height(1.6);
    let skeleton = human_skeleton(&d).unwrap();
    let mut truth = standing_pose(&skeleton, &d, -0.2, 0.1, -1.0);
    truth[skeleton.dof_index("l_shoulder_abduct").unwrap()] = 0.5;
    truth[skeleton.dof_index("r_elbow_flex").unwrap()] = 0.8;
    let volume = voxelize(&skeleton, &truth, &[]);
    let field = field_of(&volume);
    let points = surface(&volume);
    let init =
        initialize(&points, Some(&field), &FitConfig::default(), &InitConfig::default()).expect("a person");
    let error_mm = mpjpe_mm(&init.skeleton, &init.q, &skeleton, &truth);
    eprintln!("standing: {:?}, MPJPE {error_mm:.1} mm, score {:.5}", init.posture, init.score);
    assert_eq!(init.posture, Posture::Standing, "MPJPE {error_mm:.1} mm");
    assert!(error_mm < 40.0, "MPJPE {error_mm:.1} mm");
}
