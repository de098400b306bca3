//! Video decoding (feature `video`) on the shared recordings.
#![cfg(feature = "video")]
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::{Path, PathBuf};

use voxtrack_capture::video::VideoReader;
use voxtrack_capture::{PlatesOrigin, open};
use voxtrack_core::{FrameSet, RgbImage};

fn multiview() -> Option<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/multiview");
    if dir.is_dir() {
        Some(dir)
    } else {
        eprintln!("skipped: ../shared/data missing");
        None
    }
}

#[test]
fn utrecht_avi_counts_decodes_and_rereads_the_same_frames() {
    let Some(dir) = multiview() else { return };
    let path = dir.join("utrecht-4cam/cam1/video.avi");
    let mut reader = VideoReader::open(&path).unwrap();
    assert_eq!((reader.width(), reader.height()), (644, 486));
    // The container says 428 frames; 426 decode.
    assert_eq!(reader.count_frames().unwrap(), 426);
    let mut sequential = Vec::new();
    let mut image = RgbImage::new(0, 0);
    for index in 0..12 {
        reader.read_into(index, &mut image).unwrap();
        sequential.push(image.clone());
    }
    // Backwards (reopens) and a skip forward give the same pixels as reading in order.
    reader.read_into(3, &mut image).unwrap();
    assert_eq!(image, sequential[3]);
    reader.read_into(11, &mut image).unwrap();
    assert_eq!(image, sequential[11]);
    let mut fresh = VideoReader::open(&path).unwrap();
    fresh.read_into(7, &mut image).unwrap();
    assert_eq!(image, sequential[7]);
    assert!(reader.read_into(426, &mut image).is_err());
}

#[test]
fn utrecht_manifest_gives_frames_and_median_plates() {
    let Some(_) = multiview() else { return };
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/utrecht-4cam/dataset.toml");
    let mut d = open(&manifest, None).unwrap();
    assert_eq!(d.frame_count(), 426);
    // The AVI headers say 25 (r_frame_rate), the streams average 50: FFmpeg's avg_frame_rate.
    assert!((d.fps() - 50.0).abs() < 1e-9);
    assert_eq!(d.plates_origin(), PlatesOrigin::Files);
    let plates = d.plates().unwrap().unwrap();
    assert_eq!(plates.len(), 4);
    let mut frames = FrameSet { index: 0, timestamp: Default::default(), images: Vec::new() };
    d.read_into(100, &mut frames).unwrap();
    // The person makes the frame differ from the empty plate somewhere, not everywhere.
    for (image, plate) in frames.images.iter().zip(&plates) {
        let differing = image
            .as_raw()
            .chunks_exact(3)
            .zip(plate.as_raw().chunks_exact(3))
            .filter(|(a, b)| a.iter().zip(b.iter()).any(|(x, y)| x.abs_diff(*y) > 40))
            .count();
        let fraction = differing as f64 / (image.width() * image.height()) as f64;
        assert!(fraction > 0.005 && fraction < 0.5, "{fraction}");
    }
}

#[test]
fn pose2sim_mp4_pads_to_the_calibrated_width() {
    let Some(_) = multiview() else { return };
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/pose2sim-demo/dataset.toml");
    let mut d = open(&manifest, None).unwrap();
    assert_eq!(d.frame_count(), 100);
    assert!((d.fps() - 60.0).abs() < 0.01);
    let mut frames = FrameSet { index: 0, timestamp: Default::default(), images: Vec::new() };
    d.read_into(0, &mut frames).unwrap();
    for image in &frames.images {
        assert_eq!((image.width(), image.height()), (1088, 1920));
    }
    // cam01 is 1080 wide: its last 8 columns are padding.
    assert_eq!(frames.images[0].get(1085, 960), Some([0, 0, 0]));
}
