//! `voxtrack hull` on a dataset in the voxtrack layout (`calibration.toml` + `masks/camNN/*.png`).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use voxtrack_hull::dataset::{DatasetLayout, HullConfig, detect_layout, hull_dataset, load_dataset};
use voxtrack_hull::synth::scene;
use voxtrack_hull::{Occupancy, OctreeCarver, ViewPolicy, largest_component};

#[test]
fn hull_dataset_writes_a_mesh_and_preview_per_frame() {
    let s = scene(4, 48, 5).unwrap();
    let dir = tempfile::tempdir().unwrap();
    voxtrack_camera::write_rig(dir.path().join("calibration.toml"), &s.rig).unwrap();
    for (cam, mask) in s.rig.cameras.iter().zip(&s.masks) {
        let folder = dir.path().join("masks").join(&cam.name);
        std::fs::create_dir_all(&folder).unwrap();
        let img = image::GrayImage::from_fn(mask.width() as u32, mask.height() as u32, |x, y| {
            image::Luma([if mask.get(x as usize, y as usize) { 255 } else { 0 }])
        });
        for frame in ["000000", "000001"] {
            img.save(folder.join(format!("{frame}.png"))).unwrap();
        }
    }
    assert_eq!(detect_layout(dir.path()), Some(DatasetLayout::Voxtrack));
    let (_, set) = load_dataset(dir.path()).unwrap();
    assert_eq!(set.frames.len(), 2);
    assert_eq!(set.frames[0].masks, s.masks);

    let out = dir.path().join("out");
    let report = hull_dataset(
        dir.path(),
        &out,
        &HullConfig { resolution: 48, policy: ViewPolicy::default(), cleanup: None },
    )
    .unwrap();
    assert_eq!(report.len(), 2);
    let mut expected = Occupancy::new(&s.grid);
    OctreeCarver::new(&s.grid, &s.rig, ViewPolicy::default())
        .unwrap()
        .carve(&s.masks, &mut expected)
        .unwrap();
    for frame in &report {
        assert_eq!(frame.voxels, largest_component(&expected).count_ones());
        assert!(frame.ply.is_file() && frame.png.is_file());
        assert!((1.5..1.9).contains(&frame.height_m), "height {}", frame.height_m);
        assert!(frame.coverage.iter().all(|c| *c > 0.9), "coverage {:?}", frame.coverage);
    }
    assert!(std::fs::read(&report[0].ply).unwrap().starts_with(b"ply\n"));
}
