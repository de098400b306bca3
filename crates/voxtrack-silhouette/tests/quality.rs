//! Scores, their JSON form, and an end-to-end run of the extractor on a synthetic scene.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use voxtrack_core::{FrameSet, Mask, RgbImage, Timestamp};
use voxtrack_silhouette::synthetic::{SceneConfig, SyntheticScene};
use voxtrack_silhouette::{
    BackgroundModel, CleanupConfig, Mixture, MixtureConfig, QualityAccumulator, SilhouetteExtractor, quality,
};

#[test]
fn quality_counts_and_edge_cases() {
    let truth = Mask::from_fn(10, 2, |x, _| x < 5);
    let mask = Mask::from_fn(10, 2, |x, _| (3..8).contains(&x));
    let q = quality(&mask, &truth).unwrap();
    assert!((q.precision - 0.4).abs() < 1e-12 && (q.recall - 0.4).abs() < 1e-12 && (q.f - 0.4).abs() < 1e-12);
    let empty = Mask::new(10, 2);
    let q = quality(&empty, &empty).unwrap();
    assert_eq!((q.precision, q.recall, q.f), (1.0, 1.0, 1.0));
    let q = quality(&empty, &truth).unwrap();
    assert_eq!((q.precision, q.recall, q.f), (1.0, 0.0, 0.0));
    assert!(quality(&Mask::new(9, 2), &truth).is_err());
}

#[test]
fn report_json_has_the_documented_shape() {
    let mut acc = QualityAccumulator::new(2);
    let truth = vec![Mask::from_fn(8, 1, |x, _| x < 4), Mask::from_fn(8, 1, |x, _| x < 2)];
    let masks = vec![Mask::from_fn(8, 1, |x, _| x < 4), Mask::from_fn(8, 1, |x, _| x < 4)];
    acc.add(&masks, &truth).unwrap();
    let json: serde_json::Value = serde_json::from_str(&acc.report().unwrap().to_json()).unwrap();
    let cameras = json["cameras"].as_array().unwrap();
    assert_eq!(cameras.len(), 2);
    assert_eq!(cameras[0]["name"], "cam00");
    for key in ["precision", "recall", "f"] {
        assert!(cameras[1][key].is_f64(), "{key}");
    }
    assert_eq!(cameras[0]["f"], 1.0);
    assert_eq!(cameras[1]["precision"], 0.5);
    // Pooled: TP 6, FP 2, FN 0.
    let f = json["f"].as_f64().unwrap();
    assert!((f - 2.0 * 0.75 / 1.75).abs() < 1e-12, "{f}");
    assert_eq!(json.as_object().unwrap().len(), 2);
}

/// Issue 4: ±20 % drift, σ = 6 noise and a moving cast shadow, one plate per camera.
#[test]
fn issue_4_mixture_survives_drift_noise_and_shadow() {
    let cameras = 2;
    let config = SceneConfig { distractor_frame: None, ..SceneConfig::hard(160, 120, 3) };
    let scenes: Vec<SyntheticScene> = (0..cameras).map(|c| SyntheticScene::new(config, c)).collect();
    let models = (0..cameras).map(|_| Mixture::new(MixtureConfig::default()).unwrap()).collect();
    let mut extractor = SilhouetteExtractor::new(models, CleanupConfig::default()).unwrap();
    let plates: Vec<RgbImage> = scenes.iter().map(|s| s.background_plate(99)).collect();
    extractor.learn_plates(&plates).unwrap();
    let mut frames = FrameSet { index: 0, timestamp: Timestamp::default(), images: plates.clone() };
    let mut truths = vec![Mask::new(0, 0); cameras];
    let mut masks = SilhouetteExtractor::<Mixture>::allocate_masks(&frames);
    let mut acc = QualityAccumulator::new(cameras);
    for f in 0..80 {
        frames.index = f;
        for (c, scene) in scenes.iter().enumerate() {
            scene.render(f, &mut frames.images[c], &mut truths[c]);
        }
        extractor.process(&frames, &mut masks).unwrap();
        acc.add(&masks, &truths).unwrap();
    }
    let report = acc.report().unwrap();
    assert!(report.f > 0.95, "{}", report.to_json());
    assert_eq!(extractor.model(0).unwrap().frames_learned(), 81);
}

/// Issue 4: an object put down stays foreground until `absorb_frames`, then joins the
/// background; a pixel whose colour keeps changing is never absorbed.
#[test]
fn issue_4_static_object_is_absorbed_after_the_configured_time() {
    let (w, h) = (96, 8);
    let absorb_frames = 20;
    let mut model = Mixture::new(MixtureConfig { absorb_frames, ..MixtureConfig::default() }).unwrap();
    let plate =
        RgbImage::from_raw(w, h, (0..w * h * 3).map(|i| (60 + (i * 7) % 50) as u8).collect()).unwrap();
    model.learn(&plate).unwrap();
    let mut mask = Mask::new(w, h);
    for f in 0..60u32 {
        let mut frame = plate.clone();
        for y in 0..h {
            for x in 10..30 {
                frame.put(x, y, [200, 30, 40]); // the object, from frame 0 on
            }
            // A flickering region: a new colour every frame.
            let c = if f % 2 == 0 { [250, 250, 20] } else { [20, 20, 250] };
            frame.put(70, y, c);
        }
        model.apply(&frame, &mut mask).unwrap();
        let object_fg = mask.get(20, 4);
        if f + 1 < absorb_frames {
            assert!(object_fg, "frame {f}: object should still be foreground");
        } else if f > absorb_frames {
            assert!(!object_fg, "frame {f}: object should be absorbed");
        }
        assert!(mask.get(70, 4), "frame {f}: flicker must stay foreground");
        assert!(!mask.get(50, 4), "frame {f}: background");
    }
}

/// A frame of the absorption tests: `plate`, a "person" (a bar whose stripes move every
/// frame while `walking`) and, from `box_from` on, a static box apart from it.
fn absorption_frame(plate: &RgbImage, f: u32, person_x: usize, walking: bool, box_on: bool) -> RgbImage {
    let mut frame = plate.clone();
    for y in 8..56 {
        for x in person_x..person_x + 16 {
            let phase = if walking { f as usize } else { 0 };
            let c = if (x + y + phase).is_multiple_of(2) { [220, 40, 40] } else { [30, 30, 220] };
            frame.put(x, y, c);
        }
        if box_on && y >= 30 {
            for x in 100..124 {
                frame.put(x, y, [40, 200, 60]);
            }
        }
    }
    frame
}

/// Issue 4: a box that appears and stays apart from the moving person is absorbed after
/// `absorb_static_frames`; the person, once seen moving, is not absorbed when they keep
/// still (the tracker relies on this).
#[test]
fn issue_4_static_component_is_absorbed_but_a_still_person_is_not() {
    let (w, h) = (160, 64);
    let config = MixtureConfig { absorb_static_frames: 15, ..MixtureConfig::default() };
    let mut model = Mixture::new(config).unwrap();
    let plate =
        RgbImage::from_raw(w, h, (0..w * h * 3).map(|i| (60 + (i * 7) % 50) as u8).collect()).unwrap();
    model.learn(&plate).unwrap();
    let mut mask = Mask::new(w, h);
    for f in 0..120u32 {
        // Walks for 40 frames, then keeps perfectly still; the box appears at frame 20.
        let walking = f < 40;
        let person_x = 20 + if walking { f as usize } else { 40 };
        let box_on = f >= 20;
        model.apply(&absorption_frame(&plate, f, person_x, walking, box_on), &mut mask).unwrap();
        let box_fg = mask.get(110, 40);
        if (20..20 + config.absorb_static_frames - 1).contains(&f) {
            assert!(box_fg, "frame {f}: the box should still be foreground");
        } else if f > 20 + config.absorb_static_frames {
            assert!(!box_fg, "frame {f}: the box should be absorbed");
        }
        assert!(mask.get(person_x + 8, 30), "frame {f}: the person must stay foreground");
    }
}

/// A frame of the split test: `plate`, a "person" (a bar at x 40..56 whose stripes move
/// every frame while `walking`) and, from frame 20 on, a static box 4 pixels beside it (the
/// two share a component at the absorber's 8-pixel cell scale).
fn beside_frame(plate: &RgbImage, f: u32, walking: bool) -> RgbImage {
    let mut frame = plate.clone();
    for y in 8..56 {
        let phase = if walking { f as usize } else { 0 };
        for x in 40..56 {
            let c = if (x + y + phase).is_multiple_of(2) { [220, 40, 40] } else { [30, 30, 220] };
            frame.put(x, y, c);
        }
        if f >= 20 && y >= 24 {
            for x in 60..76 {
                frame.put(x, y, [40, 200, 60]);
            }
        }
    }
    frame
}

/// Issue 4 (cam03 of the quality scenes): a box that appears beside the moving person,
/// joined to them at the cell scale, is split off at the pixel scale and absorbed; a
/// person who keeps still beside it is not split (nothing of them is absorbed).
#[test]
fn issue_4_static_box_beside_the_moving_person_is_split_off() {
    let (w, h) = (128, 64);
    let config = MixtureConfig { absorb_static_frames: 15, ..MixtureConfig::default() };
    let plate =
        RgbImage::from_raw(w, h, (0..w * h * 3).map(|i| (60 + (i * 7) % 50) as u8).collect()).unwrap();
    for walking_after_box in [true, false] {
        let mut model = Mixture::new(config).unwrap();
        model.learn(&plate).unwrap();
        let mut mask = Mask::new(w, h);
        for f in 0..80u32 {
            let walking = f < 20 || walking_after_box;
            model.apply(&beside_frame(&plate, f, walking), &mut mask).unwrap();
            let box_fg = mask.get(68, 40);
            if (20..20 + config.absorb_static_frames - 1).contains(&f) {
                assert!(box_fg, "frame {f}: the box should still be foreground");
            } else if walking_after_box && f > 20 + config.absorb_static_frames {
                assert!(!box_fg, "frame {f}: the box beside the moving person should be absorbed");
            }
            for (x, y) in [(41, 9), (48, 30), (55, 54)] {
                assert!(mask.get(x, y), "frame {f} walking {walking_after_box}: the person at ({x}, {y})");
            }
        }
    }
}
