//! `Tracker::step_masks` on arbitrary masks: a few frames of random rectangles per camera on a
//! small rig (4 cameras, 80×60 px, 32³ voxels) must give a state or an error, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::sync::OnceLock;
use voxtrack::{Tracker, TrackerConfig};
use voxtrack_camera::CameraRig;
use voxtrack_core::{Mask, Timestamp};
use voxtrack_synth::RigSpec;

const WIDTH_PX: u32 = 80;
const HEIGHT_PX: u32 = 60;
const RESOLUTION: usize = 32;
const MAX_FRAMES: usize = 6;

fn rig() -> &'static CameraRig {
    static RIG: OnceLock<CameraRig> = OnceLock::new();
    RIG.get_or_init(|| match RigSpec::default().with_image_size(WIDTH_PX, HEIGHT_PX).build() {
        Ok(rig) => rig,
        Err(error) => unreachable!("the default rig builds: {error}"),
    })
}

/// Masks of one frame from 4 bytes per rectangle (x0, y0, x1, y1), one rectangle per camera.
fn masks(bytes: &[u8], cameras: usize) -> Vec<Mask> {
    (0..cameras)
        .map(|c| {
            let r = bytes.get(4 * c..4 * c + 4).unwrap_or(&[0, 0, 0, 0]);
            let (w, h) = (WIDTH_PX as usize, HEIGHT_PX as usize);
            let x = |b: u8| usize::from(b) * w / 256;
            let y = |b: u8| usize::from(b) * h / 256;
            let (x0, x1) = (x(r[0]).min(x(r[2])), x(r[0]).max(x(r[2])));
            let (y0, y1) = (y(r[1]).min(y(r[3])), y(r[1]).max(y(r[3])));
            Mask::from_fn(w, h, |px, py| (x0..=x1).contains(&px) && (y0..=y1).contains(&py))
        })
        .collect()
}

fuzz_target!(|data: &[u8]| {
    let rig = rig();
    let Ok(config) = TrackerConfig::with_resolution(RESOLUTION) else { return };
    let Ok(mut tracker) = Tracker::new(rig, config) else { return };
    let per_frame = 4 * rig.len();
    for (index, chunk) in data.chunks(per_frame).take(MAX_FRAMES).enumerate() {
        let masks = masks(chunk, rig.len());
        let _ = tracker.step_masks(index, Timestamp::from_secs(index as f64 / 30.0), &masks);
    }
});
