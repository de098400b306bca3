//! Fast carvers against the reference, on random rigs, grids and masks; synthetic accuracy.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::Point3;
use proptest::prelude::*;
use voxtrack_camera::{Camera, CameraRig, Distortion};
use voxtrack_core::Mask;
use voxtrack_hull::synth::{SplitMix64, look_at_camera, scene, scene_on_arc};
use voxtrack_hull::{
    LutCarver, Occupancy, OctreeCarver, ViewPolicy, VoxelGrid, carve_reference, carve_reference_active,
};

/// A voxel centre projecting within this of a pixel boundary may legitimately differ between
/// the quaternion (reference) and matrix (fast) projections.
const BOUNDARY_TOLERANCE_PX: f64 = 1e-6;

fn near_pixel_boundary(rig: &CameraRig, p: &Point3<f64>) -> bool {
    rig.cameras.iter().any(|c| match c.project(p) {
        Some(q) => [q.x, q.y].iter().any(|v| ((v + 0.5) - (v + 0.5).round()).abs() < BOUNDARY_TOLERANCE_PX),
        None => false,
    })
}

/// Voxels where `a` and `b` differ and the difference is not explained by a boundary tie.
fn unexplained(grid: &VoxelGrid, rig: &CameraRig, a: &Occupancy, b: &Occupancy) -> (usize, usize) {
    let [nx, ny, nz] = grid.resolution();
    let (mut ties, mut bad) = (0, 0);
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                if a.get(i, j, k) != b.get(i, j, k) {
                    if near_pixel_boundary(rig, &grid.centre(i, j, k)) {
                        ties += 1;
                    } else {
                        bad += 1;
                    }
                }
            }
        }
    }
    (ties, bad)
}

/// Random blobs (ellipses) plus a sprinkle of noise.
fn random_mask(w: usize, h: usize, rng: &mut SplitMix64) -> Mask {
    let blobs: Vec<[f64; 4]> = (0..1 + rng.next_u64() % 4)
        .map(|_| {
            [
                rng.unit() * w as f64,
                rng.unit() * h as f64,
                2.0 + rng.unit() * w as f64 * 0.4,
                2.0 + rng.unit() * h as f64 * 0.4,
            ]
        })
        .collect();
    let noise = rng.next_u64() % 3;
    let seed = rng.next_u64();
    Mask::from_fn(w, h, |x, y| {
        let inside = blobs.iter().any(|b| {
            let (dx, dy) = ((x as f64 - b[0]) / b[2], (y as f64 - b[1]) / b[3]);
            dx * dx + dy * dy < 1.0
        });
        let flip = noise > 0 && {
            let v = (x as u64 * 7919 + y as u64 * 104_729 + seed).wrapping_mul(0x9E37_79B9_7F4A_7C15);
            v >> 58 == 0
        };
        inside ^ flip
    })
}

fn random_rig(rng: &mut SplitMix64, n: usize, distorted: bool, grid: &VoxelGrid) -> CameraRig {
    let centre = nalgebra::center(&grid.min_m(), &grid.max_m());
    CameraRig::new(
        (0..n)
            .map(|c| {
                let a = rng.unit() * std::f64::consts::TAU;
                let el = rng.signed() * 1.2;
                // Sometimes inside or at the edge of the grid: cameras that straddle voxels.
                let r =
                    if rng.next_u64().is_multiple_of(5) { 0.3 + rng.unit() } else { 1.5 + rng.unit() * 3.0 };
                let pos = centre
                    + nalgebra::Vector3::new(r * el.cos() * a.cos(), r * el.cos() * a.sin(), r * el.sin());
                let target = centre + nalgebra::Vector3::new(rng.signed(), rng.signed(), rng.signed()) * 0.3;
                let (w, h) = (24 + (rng.next_u64() % 100) as u32, 20 + (rng.next_u64() % 80) as u32);
                let mut cam: Camera =
                    look_at_camera(&format!("c{c}"), pos, target, w, h, 20.0 + rng.unit() * 100.0);
                cam.intrinsics.cx_px += rng.signed() * 5.0;
                cam.intrinsics.skew_px = if rng.next_u64().is_multiple_of(3) { rng.signed() } else { 0.0 };
                if distorted {
                    cam.distortion = Distortion {
                        k1: rng.signed() * 0.3,
                        k2: rng.signed() * 0.1,
                        p1: rng.signed() * 0.01,
                        p2: rng.signed() * 0.01,
                        k3: rng.signed() * 0.02,
                    };
                }
                cam
            })
            .collect(),
    )
}

proptest! {
    // PROPTEST_CASES overrides the 96 cases.
    #![proptest_config(ProptestConfig {
        cases: std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(96),
        ..ProptestConfig::default()
    })]
    #[test]
    fn fast_matches_reference(seed in any::<u64>(), n in 1usize..6, nx in 1usize..150, ny in 1usize..36, nz in 1usize..36,
                              distorted in any::<bool>(), min_views in 0usize..4, max_misses in 0usize..3) {
        let mut rng = SplitMix64(seed);
        let lo = Point3::new(rng.signed(), rng.signed(), rng.signed());
        let hi = lo + nalgebra::Vector3::new(0.2 + rng.unit() * 2.0, 0.2 + rng.unit() * 2.0, 0.2 + rng.unit() * 2.0);
        let grid = VoxelGrid::new(lo, hi, [nx, ny, nz]).unwrap();
        let rig = random_rig(&mut rng, n, distorted, &grid);
        let masks: Vec<Mask> = rig.cameras.iter().map(|c| random_mask(c.width as usize, c.height as usize, &mut rng)).collect();
        let policy = ViewPolicy { min_views, max_misses };
        let mut reference = Occupancy::new(&grid);
        carve_reference(&grid, &rig, &masks, policy, &mut reference).unwrap();
        let mut fast = Occupancy::new(&grid);
        OctreeCarver::new(&grid, &rig, policy).unwrap().carve(&masks, &mut fast).unwrap();
        let (ties, bad) = unexplained(&grid, &rig, &reference, &fast);
        prop_assert_eq!(bad, 0, "octree differs from reference at {} voxels ({} boundary ties)", bad, ties);
        let mut lut = Occupancy::new(&grid);
        LutCarver::new(&grid, &rig, policy).unwrap().carve(&masks, &mut lut).unwrap();
        let (ties, bad) = unexplained(&grid, &rig, &reference, &lut);
        prop_assert_eq!(bad, 0, "lut differs from reference at {} voxels ({} boundary ties)", bad, ties);
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(48),
        ..ProptestConfig::default()
    })]
    /// Issue 11: excluding cameras (a failed camera) in the octree agrees with the reference,
    /// and the reference with some cameras excluded is the reference on the rig without them.
    #[test]
    fn excluded_cameras_match_reference(seed in any::<u64>(), n in 1usize..6, nx in 1usize..80, ny in 1usize..30, nz in 1usize..30,
                                        distorted in any::<bool>(), min_views in 0usize..4, max_misses in 0usize..3, flags in any::<u8>()) {
        let mut rng = SplitMix64(seed);
        let lo = Point3::new(rng.signed(), rng.signed(), rng.signed());
        let hi = lo + nalgebra::Vector3::new(0.2 + rng.unit() * 2.0, 0.2 + rng.unit() * 2.0, 0.2 + rng.unit() * 2.0);
        let grid = VoxelGrid::new(lo, hi, [nx, ny, nz]).unwrap();
        let rig = random_rig(&mut rng, n, distorted, &grid);
        let masks: Vec<Mask> = rig.cameras.iter().map(|c| random_mask(c.width as usize, c.height as usize, &mut rng)).collect();
        let active: Vec<bool> = (0..n).map(|c| flags >> c & 1 == 1).collect();
        let policy = ViewPolicy { min_views, max_misses };
        let mut reference = Occupancy::new(&grid);
        carve_reference_active(&grid, &rig, &masks, &active, policy, &mut reference).unwrap();
        let sub_rig = CameraRig::new(rig.cameras.iter().zip(&active).filter(|(_, a)| **a).map(|(c, _)| c.clone()).collect());
        let sub_masks: Vec<Mask> = masks.iter().zip(&active).filter(|(_, a)| **a).map(|(m, _)| m.clone()).collect();
        let mut sub = Occupancy::new(&grid);
        carve_reference(&grid, &sub_rig, &sub_masks, policy, &mut sub).unwrap();
        prop_assert!(reference == sub, "excluding cameras differs from a rig without them");
        let mut fast = Occupancy::new(&grid);
        let mut carver = OctreeCarver::new(&grid, &rig, policy).unwrap();
        carver.carve_active(&masks, &active, &mut fast).unwrap();
        let (ties, bad) = unexplained(&grid, &rig, &reference, &fast);
        prop_assert_eq!(bad, 0, "octree with exclusions differs from reference at {} voxels ({} boundary ties)", bad, ties);
        // The carver is reused: all cameras again afterwards gives the plain result.
        carver.carve(&masks, &mut fast).unwrap();
        carve_reference(&grid, &rig, &masks, policy, &mut reference).unwrap();
        prop_assert_eq!(unexplained(&grid, &rig, &reference, &fast).1, 0);
    }
}

#[test]
fn wrong_number_of_active_flags_is_an_error() {
    let s = scene(4, 16, 3).unwrap();
    let mut carver = OctreeCarver::new(&s.grid, &s.rig, ViewPolicy::default()).unwrap();
    let mut out = Occupancy::new(&s.grid);
    let err = carver.carve_active(&s.masks, &[true; 3], &mut out).unwrap_err();
    assert!(err.to_string().contains("3 active-camera flags for 4 cameras"), "{err}");
}

/// The octree is exact on the benchmark scene too (a real body, large uniform regions), and
/// reuses its buffers across frames.
#[test]
fn octree_matches_reference_on_synthetic_scene() {
    let s = scene(4, 64, 3).unwrap();
    let mut reference = Occupancy::new(&s.grid);
    carve_reference(&s.grid, &s.rig, &s.masks, ViewPolicy::default(), &mut reference).unwrap();
    let mut carver = OctreeCarver::new(&s.grid, &s.rig, ViewPolicy::default()).unwrap();
    let mut fast = Occupancy::new(&s.grid);
    for _ in 0..2 {
        carver.carve(&s.masks, &mut fast).unwrap();
        assert_eq!(unexplained(&s.grid, &s.rig, &reference, &fast).1, 0);
    }
    assert!(reference.count_ones() > 1000);
}

/// Issue 5: IoU against the voxelized body at 128³ (≥ 0.7 with 4 cameras, ≥ 0.8 with 8), and
/// the hull contains the body where masks are exact. The 4 cameras sit on half a ring (45°
/// apart): 4 evenly spaced on a full ring face each other in pairs and see only 2 distinct
/// silhouettes (IoU 0.53–0.69 over seeds 0–5, printed here, not asserted).
#[test]
fn synthetic_iou_and_superset_issue_5() {
    use std::f64::consts::{PI, TAU};
    for (cams, arc, min_iou) in [(4, PI, Some(0.7)), (8, TAU, Some(0.8)), (4, TAU, None)] {
        let s = scene_on_arc(cams, 128, 11, arc).unwrap();
        let mut hull = Occupancy::new(&s.grid);
        OctreeCarver::new(&s.grid, &s.rig, ViewPolicy::default())
            .unwrap()
            .carve(&s.masks, &mut hull)
            .unwrap();
        let iou = hull.iou(&s.truth);
        println!(
            "128^3, {cams} cameras on {arc:.2} rad: IoU {iou:.3}, hull {} voxels, truth {}",
            hull.count_ones(),
            s.truth.count_ones()
        );
        if let Some(min_iou) = min_iou {
            assert!(iou >= min_iou, "IoU {iou} < {min_iou} with {cams} cameras");
        }
        assert!(s.truth.is_subset_of(&hull), "hull lost body voxels with exact masks");
    }
}
