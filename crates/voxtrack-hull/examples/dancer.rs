//! Runs `voxtrack hull` on dancer-8view: `cargo run --release -p voxtrack-hull --example dancer -- OUT_DIR [RES]`.
#![allow(clippy::unwrap_used, clippy::expect_used)]
use std::path::Path;
use voxtrack_hull::dataset::{HullConfig, hull_dataset, load_silhouette_set, up_axis};
fn main() -> Result<(), voxtrack_hull::HullError> {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/multiview/dancer-8view");
    let out = std::env::args().nth(1).unwrap_or_else(|| "/tmp/dancer-hull".into());
    let resolution = std::env::args().nth(2).map_or(128, |r| r.parse().unwrap());
    let set = load_silhouette_set(&data)?;
    for c in &set.rig.cameras {
        println!(
            "{} centre {:.3?} f {:.1} {:.1} c {:.1} {:.1} skew {:.3}",
            c.name,
            c.centre().coords.as_slice(),
            c.intrinsics.fx_px,
            c.intrinsics.fy_px,
            c.intrinsics.cx_px,
            c.intrinsics.cy_px,
            c.intrinsics.skew_px
        );
    }
    println!("up axis {:?}", up_axis(&set.rig));
    let max_misses = std::env::var("MAX_MISSES").ok().and_then(|m| m.parse().ok()).unwrap_or(0);
    // NOCLEAN=1 carves the silhouettes as given; OPEN=r sets the clean-up's opening radius.
    let cleanup = if std::env::var("NOCLEAN").is_ok() {
        None
    } else {
        let mut c = voxtrack_hull::dataset::GIVEN_SILHOUETTE_CLEANUP;
        if let Some(r) = std::env::var("OPEN").ok().and_then(|r| r.parse().ok()) {
            c.opening_radius_px = r;
        }
        Some(c)
    };
    let config = HullConfig {
        resolution,
        policy: voxtrack_hull::ViewPolicy { max_misses, ..Default::default() },
        cleanup,
    };
    for f in hull_dataset(&data, Path::new(&out), &config)? {
        println!(
            "{}: grid {:?} {:.3?}..{:.3?} voxels {} height {:.3}\n  coverage of the given silhouettes {:.3?}\n  of their largest components      {:.3?}\n  of the silhouettes carved        {:.3?}",
            f.name,
            f.grid.resolution(),
            f.grid.min_m().coords.as_slice(),
            f.grid.max_m().coords.as_slice(),
            f.voxels,
            f.height_m,
            f.coverage,
            f.body_coverage,
            f.cleaned_coverage
        );
    }
    {
        let (grid, occ) = voxtrack_hull::dataset::carve_frame(&set.rig, &set.frames[0].masks, &config)?;
        if let Some((lo, hi)) = voxtrack_hull::dataset::bounds(&grid, &occ) {
            println!("body bounds {:.3?} .. {:.3?} m", lo.coords.as_slice(), hi.coords.as_slice());
        }
    }
    if std::env::var("OVERLAY").is_ok() {
        use voxtrack_hull::dataset::carve_frame;
        let f = &set.frames[0];
        let (grid, occ) = carve_frame(&set.rig, &f.masks, &config)?;
        let cleaned = match &config.cleanup {
            Some(c) => voxtrack_hull::dataset::clean_masks(&f.masks, c),
            None => f.masks.clone(),
        };
        for (c, m) in set.rig.cameras.iter().zip(&f.masks) {
            let img = voxtrack_hull::dataset::coverage_image(&grid, &occ, c, m);
            img.save(Path::new(&out).join(format!("overlay_{}.png", c.name))).unwrap();
        }
        for (c, m) in set.rig.cameras.iter().zip(&cleaned) {
            let img = voxtrack_hull::dataset::coverage_image(&grid, &occ, c, m);
            img.save(Path::new(&out).join(format!("overlay_cleaned_{}.png", c.name))).unwrap();
        }
    }
    Ok(())
}

/// Writes OUT/overlay_camNN.png: silhouette pixels covered by the hull's reprojection in green,
/// uncovered in red, hull-only pixels (centre ray hits the hull outside the silhouette) in blue.
#[allow(dead_code)]
fn overlay() {}
