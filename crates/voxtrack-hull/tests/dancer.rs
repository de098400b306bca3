//! Real data: `../shared/data/multiview/dancer-8view` (8 silhouettes, 3×4 projection matrices).
//!
//! `REGENERATE=1 cargo test -p voxtrack-hull --test dancer` rewrites `docs/images/dancer-hull.png`
//! (the hull of the default `voxtrack hull` settings: cleaned silhouettes, 128 voxels high).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use voxtrack_hull::consistency::{SilhouetteConsistency, distance_transform};
use voxtrack_hull::dataset::{
    HullConfig, bounds, carve_frame, clean_masks, fit_workspace, largest_mask_component, load_silhouette_set,
    reprojection_coverage, reprojection_mask, up_axis,
};
use voxtrack_hull::{Occupancy, OctreeCarver, ViewPolicy, largest_component, write_preview_png};

fn dataset() -> Option<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/multiview/dancer-8view");
    if dir.is_dir() {
        Some(dir)
    } else {
        println!("skipped: ../shared/data missing ({} not found)", dir.display());
        None
    }
}

/// The hull is one body 1.5–1.8 m tall (the P matrices are in metres, z up), and its
/// reprojection covers the silhouettes.
#[test]
fn dancer_hull_is_one_body_that_explains_the_silhouettes() {
    let Some(dir) = dataset() else { return };
    let set = load_silhouette_set(&dir).unwrap();
    assert_eq!(set.rig.len(), 8);
    assert_eq!(set.frames.len(), 1);
    // The cameras' image "up" is world +z.
    assert_eq!(up_axis(&set.rig), (2, 1.0));
    let masks = &set.frames[0].masks;

    // One body: nearly every carved voxel belongs to the largest component.
    let policy = ViewPolicy::default();
    let grid = fit_workspace(&set.rig, masks, 128, policy).unwrap();
    let mut carved = Occupancy::new(&grid);
    OctreeCarver::new(&grid, &set.rig, policy).unwrap().carve(masks, &mut carved).unwrap();
    let body = largest_component(&carved);
    let one_body = body.count_ones() as f64 / carved.count_ones() as f64;
    let (lo, hi) = bounds(&grid, &body).unwrap();
    let height_m = hi.z - lo.z;
    println!(
        "grid {:?}, voxel {:.4} m; {} voxels carved, {:.4} in the largest component; height {height_m:.3} m",
        grid.resolution(),
        grid.voxel_size_m().x,
        carved.count_ones(),
        one_body
    );
    assert!(one_body > 0.99, "hull splits into pieces: largest holds {one_body}");
    assert!((1.5..=1.8).contains(&height_m), "height {height_m} m");

    // Coverage of the hull carved from the silhouettes as given (no clean-up), over all
    // silhouette pixels and over the person alone (the largest 8-connected component: cams
    // 01–05 also hold specks that no other view confirms; cam 03's strand, the door frame's
    // edge, is joined to the head and stays in it).
    let coverage =
        |occ: &Occupancy, grid: &voxtrack_hull::VoxelGrid, of: &[voxtrack_core::Mask]| -> Vec<f64> {
            set.rig.cameras.iter().zip(of).map(|(c, m)| reprojection_coverage(grid, occ, c, m)).collect()
        };
    let person_masks: Vec<_> = masks.iter().map(largest_mask_component).collect();
    let report = |policy: ViewPolicy| {
        let config = HullConfig { resolution: 128, policy, cleanup: None };
        let (grid, occ) = carve_frame(&set.rig, masks, &config).unwrap();
        let (all, person) = (coverage(&occ, &grid, masks), coverage(&occ, &grid, &person_masks));
        println!("raw silhouettes, {policy:?}: coverage {all:.3?}, person {person:.3?}");
        (all, person)
    };
    let (all, person) = report(policy);
    assert!(all.iter().all(|c| *c >= 0.90), "default policy coverage {all:?}");
    assert!(person.iter().all(|c| *c >= 0.93), "default policy person coverage {person:?}");
    // Tolerating one disagreeing silhouette, the person is ≥ 95 % covered in every view.
    let (_, person) = report(ViewPolicy { max_misses: 1, ..policy });
    assert!(person.iter().all(|c| *c >= 0.95), "k = n − 1 person coverage {person:?}");

    // The default `voxtrack hull` settings clean the silhouettes first (thesis §4.1; the
    // opening cuts the strand off): the hull covers ≥ 95 % of every cleaned silhouette. Against
    // the silhouettes as given, cams 03 and 04 stay near 0.92 (5.7 % and 4.8 % of their pixels
    // are off the body, see the next test, and ~3 % are border pixels 1–3 px from consistency).
    let config = HullConfig::default();
    let cleaned = clean_masks(masks, &config.cleanup.unwrap());
    let (grid, occ) = carve_frame(&set.rig, masks, &config).unwrap();
    let (raw, clean) = (coverage(&occ, &grid, masks), coverage(&occ, &grid, &cleaned));
    let (lo, hi) = bounds(&grid, &occ).unwrap();
    println!(
        "cleaned: height {:.3} m, coverage of the given {raw:.3?}, of the cleaned {clean:.3?}",
        hi.z - lo.z
    );
    assert!((1.5..=1.8).contains(&(hi.z - lo.z)), "height {} m", hi.z - lo.z);
    assert!(clean.iter().all(|c| *c >= 0.95), "coverage of the cleaned silhouettes {clean:?}");
    assert!(raw.iter().all(|c| *c >= 0.90), "coverage of the given silhouettes {raw:?}");

    if std::env::var("REGENERATE").is_ok() {
        let png = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../docs/images/dancer-hull.png");
        std::fs::create_dir_all(png.parent().unwrap()).unwrap();
        write_preview_png(&occ, 2, &png).unwrap();
        println!("wrote {}", png.display());
    }
}

/// Why cams 03 and 04 stay near 0.92 of their given silhouettes (`cargo run --release -p
/// voxtrack-hull --example dancer_uncovered` draws and counts it): the given pixels farther than
/// 3 px from the cleaned silhouette (specks, the door-frame strand above the head in cam 03, a
/// doorway edge in cam 04) are refuted by the other views (no point of their ray within 0.3 m
/// of the carved box lies within 8 px of every other silhouette that sees it), and in cam 03
/// they are over 5 % of the silhouette, so no volume there that the other views accept could
/// cover 95 % of it; the body's pixels are ≥ 95 % covered in every view.
#[test]
fn uncovered_given_pixels_are_off_the_body() {
    let Some(dir) = dataset() else { return };
    let set = load_silhouette_set(&dir).unwrap();
    let masks = &set.frames[0].masks;
    let config = HullConfig::default();
    let cleaned = clean_masks(masks, &config.cleanup.unwrap());
    let (grid, occ) = carve_frame(&set.rig, masks, &config).unwrap();
    let grow = nalgebra::Vector3::repeat(0.3);
    let consistency =
        SilhouetteConsistency::new(&set.rig, masks, grid.min_m() - grow, grid.max_m() + grow, 0.003).unwrap();
    let mut bounds = Vec::new();
    for (c, cam) in set.rig.cameras.iter().enumerate() {
        let to_body = distance_transform(&cleaned[c], true);
        let reprojection = reprojection_mask(&grid, &occ, cam);
        let w = masks[c].width();
        let (mut total, mut off, mut off_refuted, mut body, mut body_covered) = (0, 0, 0, 0, 0);
        for y in 0..masks[c].height() {
            for x in 0..w {
                if !masks[c].get(x, y) {
                    continue;
                }
                total += 1;
                if to_body[y * w + x] > 3.0 {
                    off += 1;
                    let r = consistency.refutation(c, x, y);
                    off_refuted += usize::from(r.is_none_or(|r| r.distance_px >= 8.0));
                } else {
                    body += 1;
                    body_covered += usize::from(reprojection.get(x, y));
                }
            }
        }
        let body_coverage = body_covered as f64 / body as f64;
        let bound = body as f64 / total as f64;
        println!(
            "{}: {total} px, {off} off the body ({off_refuted} refuted by >= 8 px), body covered \
             {body_coverage:.3}, best possible coverage of the given silhouette {bound:.3}",
            cam.name
        );
        assert!(body_coverage >= 0.95, "{}: body coverage {body_coverage}", cam.name);
        assert!(off_refuted as f64 >= 0.95 * off as f64, "{}: {off_refuted} of {off} refuted", cam.name);
        bounds.push(bound);
    }
    assert!(bounds[3] < 0.95, "cam03 could be covered to {}", bounds[3]);
}
