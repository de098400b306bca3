//! Skin model, blobs, triangulation and the whole pipeline on a rendered frame.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use nalgebra::{Point2, Point3, Vector3};
use proptest::prelude::*;
use voxtrack_camera::{Camera, CameraRig, Intrinsics, Observation};
use voxtrack_core::{CameraId, CanonicalJoint, JointPositions, Mask, RgbImage};
use voxtrack_features::{
    BlobScratch, FeatureConfig, FeatureTracker, HAND_SKIN_OFFSET_ALONG_FOREARM_M, HEAD_SKIN_OFFSET_M,
    Predicted3d, SkinGrid, SkinModel, TriangulationConfig, extract_blobs, extract_blobs_reference,
    sample_pixels_in_disc, triangulate_robust,
};

fn scale(rgb: [f64; 3], gain: f64) -> [u8; 3] {
    rgb.map(|c| (c * gain).round().clamp(0.0, 255.0) as u8)
}

const SKIN: [f64; 3] = [226.0, 170.0, 136.0];
const SHIRT: [f64; 3] = [46.0, 92.0, 168.0];
const TROUSERS: [f64; 3] = [58.0, 58.0, 66.0];
const HAIR: [f64; 3] = [62.0, 42.0, 30.0];

#[test]
fn skin_model_learns_and_classifies_synthetic_colours() {
    // Skin under shading 0.45–1.25 with ±3 levels of deterministic jitter, plus shirt pixels
    // in the sample window (the learner must drop them).
    let mut samples = Vec::new();
    for i in 0..400 {
        let gain = 0.45 + 0.8 * (i as f64 / 400.0);
        let j = ((i * 7919) % 7) as f64 - 3.0;
        samples.push(scale([SKIN[0] + j, SKIN[1] - j, SKIN[2] + 0.5 * j], gain));
    }
    samples.extend((0..100).map(|i| scale(SHIRT, 0.6 + 0.005 * i as f64)));
    let model = SkinModel::learn(&samples).unwrap();
    let mean = model.mean_rg();
    assert!((mean.x - 226.0 / 532.0).abs() < 0.005, "{mean}");
    assert!((mean.y - 170.0 / 532.0).abs() < 0.005, "{mean}");
    for gain in [0.5, 0.8, 1.0, 1.2] {
        assert!(model.is_skin(scale(SKIN, gain)), "skin at gain {gain}");
        assert!(!model.is_skin(scale(SHIRT, gain)), "shirt at gain {gain}");
        assert!(!model.is_skin(scale(TROUSERS, gain)), "trousers at gain {gain}");
        assert!(!model.is_skin(scale(HAIR, gain)), "hair at gain {gain}");
    }
    assert!(SkinModel::generic().is_skin(scale(SKIN, 0.8)));
    assert!(!SkinModel::generic().is_skin(scale(SHIRT, 0.8)));
    assert!(SkinModel::learn(&samples[400..]).is_err(), "shirt alone is not skin");
}

fn disc_image(width: usize, height: usize, discs: &[(f64, f64, f64)]) -> RgbImage {
    let mut image = RgbImage::new(width, height);
    for y in 0..height {
        for x in 0..width {
            let inside =
                discs.iter().any(|&(cx, cy, r)| (x as f64 - cx).powi(2) + (y as f64 - cy).powi(2) <= r * r);
            image.put(x, y, if inside { scale(SKIN, 0.9) } else { scale(SHIRT, 0.9) });
        }
    }
    image
}

#[test]
fn blobs_of_a_drawn_image() {
    let discs = [(60.0, 50.0, 20.0), (150.0, 100.0, 10.0), (20.0, 110.0, 1.5)];
    let image = disc_image(200, 140, &discs);
    let mask = Mask::from_fn(200, 140, |_, _| true);
    let mut grid = SkinGrid::default();
    grid.classify(&image, &mask, &SkinModel::generic(), 2);
    let (mut scratch, mut blobs) = (BlobScratch::default(), Vec::new());
    extract_blobs(&grid, 6, &mut scratch, &mut blobs);
    assert_eq!(blobs.len(), 2, "the tiny disc is dropped: {blobs:?}");
    for (blob, &(cx, cy, r)) in blobs.iter().zip(&discs) {
        assert!((blob.centroid_px - Point2::new(cx, cy)).norm() < 1.0, "{blob:?}");
        let area = std::f64::consts::PI * r * r;
        assert!((blob.area_px as f64 - area).abs() < 0.15 * area, "{blob:?} vs {area}");
        // A disc's position variance is r²/4 on each axis.
        assert!((blob.covariance_px2[(0, 0)] - r * r / 4.0).abs() < 0.2 * r * r / 4.0, "{blob:?}");
    }
    // Outside the mask nothing is skin.
    let empty = Mask::new(200, 140);
    grid.classify(&image, &empty, &SkinModel::generic(), 2);
    extract_blobs(&grid, 1, &mut scratch, &mut blobs);
    assert!(blobs.is_empty());
}

proptest! {
    #[test]
    fn union_find_blobs_match_flood_fill(
        w in 1usize..40, h in 1usize..30, density in 0.1f64..0.7, seed in any::<u64>(), min_cells in 1usize..5
    ) {
        let mut state = seed | 1;
        let cells = (0..w * h).map(|_| {
            state ^= state << 13; state ^= state >> 7; state ^= state << 17;
            (state % 1000) as f64 / 1000.0 < density
        }).collect();
        let grid = SkinGrid { width_cells: w, height_cells: h, step_px: 2, cells };
        let (mut scratch, mut fast) = (BlobScratch::default(), Vec::new());
        extract_blobs(&grid, min_cells, &mut scratch, &mut fast);
        prop_assert_eq!(fast, extract_blobs_reference(&grid, min_cells));
    }
}

fn ring_rig() -> CameraRig {
    let k = Intrinsics { fx_px: 500.0, fy_px: 500.0, cx_px: 320.0, cy_px: 240.0, skew_px: 0.0 };
    let target = Point3::new(0.0, 0.0, 1.0);
    let cameras = (0..4)
        .map(|i| {
            let a = i as f64 * std::f64::consts::FRAC_PI_2 + 0.3;
            let eye = Point3::new(4.0 * a.cos(), 4.0 * a.sin(), 2.0);
            Camera::look_at(format!("cam{i}"), 640, 480, k, &eye, &target, &Vector3::z()).unwrap()
        })
        .collect();
    CameraRig::new(cameras)
}

#[test]
fn triangulation_recovers_a_point_and_rejects_a_bad_view() {
    let rig = ring_rig();
    let point = Point3::new(0.2, -0.1, 1.4);
    let mut observations: Vec<Observation> = rig
        .cameras
        .iter()
        .enumerate()
        .map(|(c, camera)| Observation::new(CameraId(c), camera.project(&point).unwrap()))
        .collect();
    let config = TriangulationConfig::default();
    let all = triangulate_robust(&rig, &observations, &config).unwrap();
    assert!((all.position - point).norm() < 1e-6);
    assert_eq!((all.views, all.view_bits), (4, 0b1111));
    assert!(all.covariance.determinant() > 0.0);
    // A wrong blob in camera 2: 40 px off.
    observations[2].pixel += nalgebra::Vector2::new(40.0, -25.0);
    let robust = triangulate_robust(&rig, &observations, &config).unwrap();
    assert!((robust.position - point).norm() < 1e-6, "{robust:?}");
    assert_eq!((robust.views, robust.view_bits), (3, 0b1011));
    assert!(triangulate_robust(&rig, &observations[..1], &config).is_none());
}

fn shared_data() -> Option<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data");
    dir.is_dir().then_some(dir)
}

fn skin_points(truth: &JointPositions) -> [Point3<f64>; 3] {
    let up = (truth.get(CanonicalJoint::Head) - truth.get(CanonicalJoint::Neck)).normalize();
    let across = truth.get(CanonicalJoint::LShoulder) - truth.get(CanonicalJoint::RShoulder);
    let left = (across - up * across.dot(&up)).normalize();
    let forward = left.cross(&up);
    let o = HEAD_SKIN_OFFSET_M;
    let hand = |e: CanonicalJoint, w: CanonicalJoint| {
        let (e, w) = (truth.get(e), truth.get(w));
        w + (w - e).normalize() * HAND_SKIN_OFFSET_ALONG_FOREARM_M
    };
    [
        truth.get(CanonicalJoint::Head) + forward * o[0] + left * o[1] + up * o[2],
        hand(CanonicalJoint::LElbow, CanonicalJoint::LWrist),
        hand(CanonicalJoint::RElbow, CanonicalJoint::RWrist),
    ]
}

/// Whole pipeline on rendered demo frames: skin learned around the projected truth head of
/// frame 0, predictions from the previous frame's features; head and hands (their skin points,
/// see `HEAD_SKIN_OFFSET_M`) within 60 mm in most frames.
#[test]
fn finds_head_and_hands_on_rendered_frames() {
    if shared_data().is_none() {
        eprintln!("skipped: ../shared/data missing");
        return;
    }
    use voxtrack_synth::{SceneRenderer, SynthConfig, clip_track_from_motion, demo_choreography};
    const FRAMES: usize = 20;
    const EVERY: usize = 3;
    let config = SynthConfig { frames: Some(FRAMES * EVERY), ..SynthConfig::default() };
    let mut renderer =
        SceneRenderer::new(config, clip_track_from_motion(&demo_choreography()).unwrap()).unwrap();
    let rig = renderer.rig().clone();
    let mut tracker = FeatureTracker::new(rig.clone(), FeatureConfig::default());
    let mut frame = renderer.blank_frame();
    let mut predicted = Predicted3d::default();
    let mut good = [0usize; 3];
    for k in (0..FRAMES * EVERY).step_by(EVERY) {
        renderer.render_into(k, &mut frame).unwrap();
        let truth = skin_points(&frame.truth);
        if k == 0 {
            let head = frame.truth.get(CanonicalJoint::Head);
            let mut samples = Vec::new();
            for (c, camera) in rig.cameras.iter().enumerate() {
                let depth = (camera.camera_from_world * head).z;
                let centre = camera.project_checked(&head).unwrap();
                let radius_px = camera.intrinsics.fx_px * 0.1 / depth;
                sample_pixels_in_disc(
                    &frame.frame_set.images[c],
                    &frame.masks[c],
                    centre,
                    radius_px,
                    1,
                    &mut samples,
                );
            }
            tracker.set_skin_model(SkinModel::learn(&samples).unwrap());
            predicted =
                Predicted3d { head: Some(truth[0]), left_hand: Some(truth[1]), right_hand: Some(truth[2]) };
        }
        let features = tracker.process(&frame.frame_set, &frame.masks, Some(&predicted)).unwrap();
        for (f, feature) in features.as_array().iter().enumerate() {
            if feature.is_some_and(|feature| (feature.position - truth[f]).norm() < 0.06) {
                good[f] += 1;
            }
        }
        let next = features.as_predicted();
        predicted = Predicted3d {
            head: next.head.or(predicted.head),
            left_hand: next.left_hand.or(predicted.left_hand),
            right_hand: next.right_hand.or(predicted.right_hand),
        };
    }
    for (f, &g) in good.iter().enumerate() {
        assert!(g * 10 >= FRAMES * 8, "feature {f}: {g} of {FRAMES} frames within 60 mm");
    }
}

proptest! {
    /// The allocation-free DLT + Gauss–Newton of `triangulate_robust` agrees with
    /// `voxtrack_camera::triangulate_weighted` (DLT + Levenberg–Marquardt) on noisy views.
    #[test]
    fn robust_triangulation_matches_camera_crate(
        x in -0.8f64..0.8, y in -0.8f64..0.8, z in 0.2f64..2.0,
        noise in proptest::collection::vec(-2.0f64..2.0, 8), views in 2usize..5
    ) {
        let rig = ring_rig();
        let point = Point3::new(x, y, z);
        let observations: Vec<Observation> = (0..views)
            .map(|c| {
                let p = rig.cameras[c].project(&point).unwrap();
                Observation::new(CameraId(c), p + nalgebra::Vector2::new(noise[2 * c], noise[2 * c + 1]))
            })
            .collect();
        let loose = TriangulationConfig { max_reprojection_px: 1e3, ..TriangulationConfig::default() };
        let ours = triangulate_robust(&rig, &observations, &loose).unwrap();
        let reference = voxtrack_camera::triangulate_weighted(&rig, &observations).unwrap();
        prop_assert_eq!(ours.views, views);
        prop_assert!((ours.position - reference.point).norm() < 1e-6, "{} vs {}", ours.position, reference.point);
        prop_assert!((ours.rms_px - reference.rms_px).abs() < 1e-6);
    }
}

fn blob_at(x: f64, y: f64, cells: usize) -> voxtrack_features::Blob {
    voxtrack_features::Blob {
        centroid_px: Point2::new(x, y),
        cells,
        area_px: cells * 4,
        covariance_px2: nalgebra::Matrix2::identity(),
    }
}

#[test]
fn assignment_gates_and_bootstraps_the_head() {
    use voxtrack_features::assign_blobs;
    let config = FeatureConfig::default();
    let mut scratch = Vec::new();
    // Sorted by size like `extract_blobs`: head, two hands, one far-off blob.
    let blobs = [
        blob_at(300.0, 100.0, 200),
        blob_at(250.0, 250.0, 60),
        blob_at(350.0, 240.0, 50),
        blob_at(600.0, 400.0, 40),
    ];
    // Predictions near each: identities follow them, even when swapped in size order.
    let predicted =
        [Some(Point2::new(305.0, 95.0)), Some(Point2::new(345.0, 245.0)), Some(Point2::new(255.0, 255.0))];
    assert_eq!(assign_blobs(&blobs, &predicted, &config, &mut scratch), [Some(0), Some(2), Some(1)]);
    // A prediction beyond the gate gets nothing; two predictions never share a blob.
    let predicted =
        [Some(Point2::new(305.0, 95.0)), Some(Point2::new(100.0, 400.0)), Some(Point2::new(300.0, 110.0))];
    assert_eq!(assign_blobs(&blobs, &predicted, &config, &mut scratch), [Some(0), None, None]);
    // No predictions: the topmost large blob is the head, hands stay unknown.
    let mut raised = blobs;
    raised[3] = blob_at(500.0, 50.0, 10); // small blob above the head: too small to be it
    assert_eq!(assign_blobs(&raised, &[None; 3], &config, &mut scratch), [Some(0), None, None]);
}
