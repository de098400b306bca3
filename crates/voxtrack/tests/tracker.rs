//! The whole tracker on the embedded choreography, drawn with capsules so that it needs no
//! files: every frame gets an output, and the error stays within a loose bound (a smoke test;
//! the figures come from `voxtrack suite` and `voxtrack demo`).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use voxtrack::suite::{MaskSource, SuiteConfig, run_motion};

#[test]
fn tracks_the_embedded_choreography_from_frames() {
    let motion = voxtrack::synth::demo_choreography();
    let config = SuiteConfig {
        seconds: 1.0,
        width_px: 320,
        height_px: 240,
        resolution: 64,
        masks: MaskSource::Silhouettes,
        ..SuiteConfig::default()
    };
    let result = run_motion(&motion, &config).unwrap();
    assert_eq!(result.frames, 30);
    assert_eq!(result.report.frames_with_output, 30, "{}", result.report);
    let mpjpe = result.mpjpe_mm.unwrap();
    assert!(mpjpe.is_finite() && mpjpe < 250.0, "{}", result.report);
}
