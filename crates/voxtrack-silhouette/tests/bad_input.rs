//! Bad input gives clear errors (or the documented recovery), never a panic.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use voxtrack_core::{FrameSet, Mask, RgbImage, Timestamp};
use voxtrack_silhouette::{
    BackgroundModel, CleanupConfig, FrameFormat, Mixture, MixtureConfig, RunningAverage,
    RunningAverageConfig, SilhouetteError, SilhouetteExtractor, StreamGuard, rgb_from_raw,
};

fn flat(width: usize, height: usize, value: u8) -> RgbImage {
    RgbImage::from_raw(width, height, vec![value; width * height * 3]).unwrap()
}

fn models() -> Vec<Box<dyn BackgroundModel>> {
    vec![
        Box::new(Mixture::new(MixtureConfig::default()).unwrap()),
        Box::new(RunningAverage::new(RunningAverageConfig::default()).unwrap()),
    ]
}

#[test]
fn size_change_mid_stream_is_an_error_and_reset_recovers() {
    for mut model in models() {
        let mut mask = Mask::new(8, 4);
        model.apply(&flat(8, 4, 100), &mut mask).unwrap();
        model.apply(&flat(8, 4, 100), &mut mask).unwrap();
        let mut small = Mask::new(6, 4);
        let err = model.apply(&flat(6, 4, 100), &mut small).unwrap_err();
        assert_eq!(
            err,
            SilhouetteError::SizeChanged {
                expected_width: 8,
                expected_height: 4,
                actual_width: 6,
                actual_height: 4
            }
        );
        assert!(err.to_string().contains("reset()"), "{err}");
        // The model is unchanged and still works at the old size.
        model.apply(&flat(8, 4, 100), &mut mask).unwrap();
        model.reset();
        model.apply(&flat(6, 4, 100), &mut small).unwrap();
        assert_eq!(model.size(), Some((6, 4)));
    }
}

#[test]
fn mask_of_the_wrong_size_is_an_error() {
    for mut model in models() {
        let err = model.apply(&flat(8, 4, 100), &mut Mask::new(8, 3)).unwrap_err();
        assert!(matches!(err, SilhouetteError::MaskSize { .. }), "{err}");
    }
}

#[test]
fn empty_frames_and_plates_are_errors() {
    for mut model in models() {
        let empty = RgbImage::new(0, 5);
        assert!(matches!(model.learn(&empty), Err(SilhouetteError::EmptyImage { .. })));
        assert!(matches!(model.apply(&empty, &mut Mask::new(0, 5)), Err(SilhouetteError::EmptyImage { .. })));
        assert_eq!(model.size(), None);
    }
}

#[test]
fn white_or_black_plate_is_rejected_and_first_frames_are_learned_instead() {
    for mut model in models() {
        let err = model.learn(&flat(16, 4, 255)).unwrap_err();
        assert!(matches!(err, SilhouetteError::DegeneratePlate { reason: "saturated white", .. }), "{err}");
        assert!(model.learn(&flat(16, 4, 0)).is_err());
        assert_eq!(model.frames_learned(), 0, "a rejected plate leaves the model unchanged");
        // Recovery: the first frame is learned as background.
        let mut mask = Mask::new(16, 4);
        model.apply(&flat(16, 4, 90), &mut mask).unwrap();
        assert_eq!(mask.count_ones(), 0);
        let mut frame = flat(16, 4, 90);
        frame.put(3, 2, [250, 20, 20]);
        model.apply(&frame, &mut mask).unwrap();
        assert!(mask.get(3, 2));
    }
}

#[test]
fn a_fully_saturated_scene_does_not_panic() {
    // A white frame stream (no plate): every value is at the top of the range.
    for mut model in models() {
        let mut mask = Mask::new(70, 3);
        for _ in 0..5 {
            model.apply(&flat(70, 3, 255), &mut mask).unwrap();
        }
        assert_eq!(mask.count_ones(), 0);
        model.apply(&flat(70, 3, 0), &mut mask).unwrap();
    }
}

#[test]
fn channel_count_change_is_an_error() {
    let mut guard = StreamGuard::new();
    let mut rgb = RgbImage::new(0, 0);
    let rgb_format = FrameFormat { width: 4, height: 2, channels: 3 };
    guard.check(rgb_format).unwrap();
    rgb_from_raw(rgb_format, &[7; 24], &mut rgb).unwrap();
    let grey = FrameFormat { width: 4, height: 2, channels: 1 };
    assert_eq!(guard.check(grey), Err(SilhouetteError::ChannelsChanged { expected: 3, actual: 1 }));
    let bigger = FrameFormat { width: 5, height: 2, channels: 3 };
    assert!(matches!(guard.check(bigger), Err(SilhouetteError::SizeChanged { .. })));
    // Conversions: grey and RGBA are accepted, other counts and short buffers are errors.
    rgb_from_raw(grey, &[9; 8], &mut rgb).unwrap();
    assert_eq!(rgb.get(3, 1), Some([9, 9, 9]));
    rgb_from_raw(FrameFormat { channels: 4, ..rgb_format }, &[1, 2, 3, 4].repeat(8), &mut rgb).unwrap();
    assert_eq!(rgb.get(0, 0), Some([1, 2, 3]));
    assert_eq!(
        rgb_from_raw(FrameFormat { channels: 2, ..rgb_format }, &[0; 16], &mut rgb),
        Err(SilhouetteError::UnsupportedChannels { channels: 2 })
    );
    assert!(matches!(rgb_from_raw(rgb_format, &[0; 23], &mut rgb), Err(SilhouetteError::BufferSize { .. })));
}

#[test]
fn extractor_reports_the_camera_and_frame() {
    let models = vec![
        Mixture::new(MixtureConfig::default()).unwrap(),
        Mixture::new(MixtureConfig::default()).unwrap(),
    ];
    let mut extractor = SilhouetteExtractor::new(models, CleanupConfig::default()).unwrap();
    let frames = FrameSet {
        index: 0,
        timestamp: Timestamp::from_secs(0.0),
        images: vec![flat(8, 4, 50), flat(8, 4, 50)],
    };
    let mut masks = SilhouetteExtractor::<Mixture>::allocate_masks(&frames);
    extractor.process(&frames, &mut masks).unwrap();
    let changed = FrameSet {
        index: 7,
        timestamp: Timestamp::from_secs(0.1),
        images: vec![flat(8, 4, 50), flat(9, 4, 50)],
    };
    let err = extractor.process(&changed, &mut masks).unwrap_err();
    match &err {
        SilhouetteError::Camera { camera: 1, frame: 7, source } => {
            assert!(matches!(
                **source,
                SilhouetteError::SizeChanged { .. } | SilhouetteError::MaskSize { .. }
            ))
        }
        other => panic!("unexpected error {other:?}"),
    }
    assert!(err.to_string().starts_with("camera 1, frame 7:"), "{err}");
    let one = FrameSet { index: 8, timestamp: Timestamp::from_secs(0.2), images: vec![flat(8, 4, 50)] };
    assert!(matches!(extractor.process(&one, &mut masks), Err(SilhouetteError::CameraCount { .. })));
}

#[test]
fn invalid_configs_are_errors() {
    assert!(Mixture::new(MixtureConfig { learning_rate: 0.0, ..MixtureConfig::default() }).is_err());
    assert!(Mixture::new(MixtureConfig { var_threshold_gen: 30.0, ..MixtureConfig::default() }).is_err());
    assert!(
        RunningAverage::new(RunningAverageConfig { alpha: 2.0, ..RunningAverageConfig::default() }).is_err()
    );
    assert!(
        voxtrack_silhouette::Cleaner::new(CleanupConfig {
            keep_fraction_of_largest: 1.5,
            ..CleanupConfig::default()
        })
        .is_err()
    );
}
