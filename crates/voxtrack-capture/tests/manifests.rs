//! `open` on the committed manifests (examples/*/dataset.toml) and on small datasets made here.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::{Path, PathBuf};

use voxtrack_capture::{CaptureError, PlatesOrigin, WorkspaceOrigin, open};
use voxtrack_core::FrameSet;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn shared_data() -> Option<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data");
    if dir.is_dir() {
        Some(dir)
    } else {
        eprintln!("skipped: ../shared/data missing");
        None
    }
}

fn empty_frames() -> FrameSet {
    FrameSet { index: 0, timestamp: Default::default(), images: Vec::new() }
}

#[test]
fn dancer_manifest_gives_eight_cameras_and_their_masks() {
    if shared_data().is_none() {
        return;
    }
    let mut d = open(repo().join("examples/dancer-8view"), None).unwrap();
    assert_eq!(d.rig().len(), 8);
    assert_eq!(d.frame_count(), 1);
    assert!(d.has_masks());
    assert_eq!(d.plates_origin(), PlatesOrigin::None);
    let masks = d.masks(0).unwrap().unwrap();
    for (mask, camera) in masks.iter().zip(&d.rig().cameras) {
        assert_eq!((mask.width(), mask.height()), (camera.width as usize, camera.height as usize));
        let fraction = mask.count_ones() as f64 / (mask.width() * mask.height()) as f64;
        // The dancer is white on black and covers a few per cent of each view.
        assert!(fraction > 0.01 && fraction < 0.3, "{}: {fraction}", camera.name);
    }
    let mut frames = empty_frames();
    d.read_into(0, &mut frames).unwrap();
    assert_eq!(frames.images.len(), 8);
    let w = d.workspace();
    assert_eq!(w.origin, WorkspaceOrigin::Cameras);
    assert!(d.masks(1).is_err());
}

#[test]
fn utrecht_manifest_reads_calibration_in_our_world() {
    if shared_data().is_none() {
        return;
    }
    match open(repo().join("examples/utrecht-4cam/dataset.toml"), None) {
        Ok(d) => {
            assert_eq!(d.rig().len(), 4);
            assert_eq!(d.frame_count(), 426);
            for camera in &d.rig().cameras {
                // Cameras about 1.3–1.5 m above the floor once −z up is turned to +z.
                assert!(camera.centre().z > 1.0 && camera.centre().z < 2.0, "{}", camera.name);
            }
            assert_eq!(d.plates_origin(), PlatesOrigin::Files);
        }
        Err(CaptureError::FeatureDisabled { feature, .. }) => assert_eq!(feature, "video"),
        Err(e) => panic!("{e}"),
    }
}

/// A two-camera image-folder dataset with a shared rig file, offsets and a median plate.
fn write_folder_dataset(dir: &Path) {
    for (camera, n) in [("a", 5usize), ("b", 6)] {
        std::fs::create_dir_all(dir.join(camera)).unwrap();
        for i in 0..n {
            // Pixel (0,0) holds the frame number; the rest is the empty scene (10).
            let mut data = vec![10u8; 4 * 2 * 3];
            data[0] = i as u8 * 20;
            image::save_buffer(
                dir.join(camera).join(format!("{i:06}.png")),
                &data,
                4,
                2,
                image::ColorType::Rgb8,
            )
            .unwrap();
        }
    }
}

#[test]
fn folders_offsets_and_plates_from_the_recording() {
    let dir = tempfile::tempdir().unwrap();
    write_folder_dataset(dir.path());
    // A native rig of two cameras looking at the origin (written with the camera crate).
    let make = |name: &str, x: f64| {
        voxtrack_camera::Camera::look_at(
            name,
            4,
            2,
            voxtrack_camera::Intrinsics { fx_px: 2.0, fy_px: 2.0, cx_px: 2.0, cy_px: 1.0, skew_px: 0.0 },
            &nalgebra::Point3::new(x, -3.0, 1.5),
            &nalgebra::Point3::new(0.0, 0.0, 1.0),
            &nalgebra::Vector3::z(),
        )
        .unwrap()
    };
    let rig = voxtrack_camera::CameraRig::new(vec![make("a", -1.0), make("b", 1.0)]);
    voxtrack_camera::write_rig(dir.path().join("rig.toml"), &rig).unwrap();
    std::fs::write(
        dir.path().join("dataset.toml"),
        "fps = 10.0\n[calibration]\nfile = \"rig.toml\"\n[[cameras]]\nname = \"a\"\nframes = \"a\"\n\
         [[cameras]]\nname = \"b\"\nframes = \"b\"\noffset_frames = 1\n",
    )
    .unwrap();
    let mut d = open(dir.path(), None).unwrap();
    assert_eq!(d.frame_count(), 5);
    assert_eq!(d.fps(), 10.0);
    let mut frames = empty_frames();
    d.read_into(2, &mut frames).unwrap();
    assert_eq!(frames.images[0].get(0, 0).unwrap()[0], 40);
    assert_eq!(frames.images[1].get(0, 0).unwrap()[0], 60, "camera b is one frame ahead");
    assert!((frames.timestamp.secs - 0.2).abs() < 1e-12);
    assert_eq!(d.plates_origin(), PlatesOrigin::Recording { samples: 25 });
    let plates = d.plates().unwrap().unwrap();
    // Median of 0, 20, 40, 60, 80 (camera a) is 40; of the rest, 10.
    assert_eq!(plates[0].get(0, 0), Some([40, 10, 10]));
    assert_eq!(plates[0].get(1, 1), Some([10, 10, 10]));
    assert!(d.read_into(5, &mut frames).is_err());
    assert_eq!(d.frame_name(0), "000000");
}

#[test]
fn bad_inputs_are_errors_that_name_them() {
    let dir = tempfile::tempdir().unwrap();
    write_folder_dataset(dir.path());
    let make = |name: &str, w: u32| {
        voxtrack_camera::Camera::look_at(
            name,
            w,
            2,
            voxtrack_camera::Intrinsics { fx_px: 2.0, fy_px: 2.0, cx_px: 2.0, cy_px: 1.0, skew_px: 0.0 },
            &nalgebra::Point3::new(0.0, -3.0, 1.5),
            &nalgebra::Point3::new(0.0, 0.0, 1.0),
            &nalgebra::Vector3::z(),
        )
        .unwrap()
    };
    let rig = voxtrack_camera::CameraRig::new(vec![make("a", 6), make("b", 4)]);
    voxtrack_camera::write_rig(dir.path().join("rig.toml"), &rig).unwrap();
    let write = |text: &str| std::fs::write(dir.path().join("dataset.toml"), text).unwrap();
    // Size mismatch between frames and calibration.
    write("[calibration]\nfile = \"rig.toml\"\n[[cameras]]\nname = \"a\"\nframes = \"a\"\n");
    let e = open(dir.path(), None).unwrap_err().to_string();
    assert!(e.contains("000000.png") && e.contains("4x2") && e.contains("6x2"), "{e}");
    // ... unless padded.
    write("[calibration]\nfile = \"rig.toml\"\n[[cameras]]\nname = \"a\"\nframes = \"a\"\npad = true\n");
    let mut d = open(dir.path(), None).unwrap();
    let mut frames = empty_frames();
    d.read_into(0, &mut frames).unwrap();
    assert_eq!((frames.images[0].width(), frames.images[0].get(5, 0)), (6, Some([0, 0, 0])));
    // A camera the rig file does not have.
    write("[calibration]\nfile = \"rig.toml\"\n[[cameras]]\nname = \"zz\"\nframes = \"b\"\n");
    let e = open(dir.path(), None).unwrap_err().to_string();
    assert!(e.contains("cameras[0].calibration") && e.contains("zz"), "{e}");
    // Offsets past the end.
    write(
        "[calibration]\nfile = \"rig.toml\"\n[[cameras]]\nname = \"b\"\nframes = \"b\"\noffset_frames = 9\n",
    );
    let e = open(dir.path(), None).unwrap_err().to_string();
    assert!(e.contains("cameras[0].offset_frames") && e.contains('9'), "{e}");
    // A video without the feature, or a file that is no video.
    std::fs::write(dir.path().join("clip.mp4"), b"not a video").unwrap();
    write("[calibration]\nfile = \"rig.toml\"\n[[cameras]]\nname = \"b\"\nframes = \"clip.mp4\"\n");
    let e = open(dir.path(), None).unwrap_err().to_string();
    assert!(e.contains("clip.mp4"), "{e}");
    // Missing paths.
    assert!(open(dir.path().join("nothing"), None).unwrap_err().to_string().contains("nothing"));
}

#[test]
fn a_dataset_directory_without_manifest_still_opens() {
    let dir = tempfile::tempdir().unwrap();
    write_folder_dataset(dir.path());
    std::fs::remove_file(dir.path().join("b").join("000005.png")).unwrap();
    let camera = |name: &str| {
        voxtrack_camera::Camera::look_at(
            name,
            4,
            2,
            voxtrack_camera::Intrinsics { fx_px: 2.0, fy_px: 2.0, cx_px: 2.0, cy_px: 1.0, skew_px: 0.0 },
            &nalgebra::Point3::new(0.0, -3.0, 1.5),
            &nalgebra::Point3::new(0.0, 0.0, 1.0),
            &nalgebra::Vector3::z(),
        )
        .unwrap()
    };
    let rig = voxtrack_camera::CameraRig::new(vec![camera("a"), camera("b")]);
    voxtrack_camera::write_rig(dir.path().join("calibration.toml"), &rig).unwrap();
    let mut d = open(dir.path(), Some(20.0)).unwrap();
    assert_eq!(d.frame_count(), 5);
    assert_eq!(d.workspace().origin, WorkspaceOrigin::Default);
    assert_eq!(d.plates_origin(), PlatesOrigin::None);
    assert!(!d.has_masks());
    assert_eq!(d.frame_name(3), "000003");
    let mut frames = empty_frames();
    d.read_into(4, &mut frames).unwrap();
    assert_eq!(frames.images[1].get(0, 0).unwrap()[0], 80);
    assert!((frames.timestamp.secs - 0.2).abs() < 1e-12);
}
