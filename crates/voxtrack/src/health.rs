//! Camera health: which cameras may carve this frame (issue #11 item 3).
//!
//! A camera that goes black, freezes (repeats the same image), drops its frames or floods its
//! silhouette must not carve: with the default view policy one camera whose silhouette misses
//! the person removes the person from the hull. [`HealthMonitor`] decides per frame from
//! cheap statistics of a sparse sample of each image (every [`HealthConfig::sample_step_px`]-th
//! pixel in x and y) and of each silhouette:
//!
//! - **missing**: the frame set holds an empty image for the camera, or one of the wrong size
//!   (the convention for "this camera delivered no frame": `RgbImage::new(0, 0)`);
//! - **black**: the sampled mean level is below [`HealthConfig::black_max_mean_level`] or
//!   below [`HealthConfig::dark_fraction`] of the camera's running healthy mean;
//! - **frozen**: the mean absolute difference to the previous frame's sample is below
//!   [`HealthConfig::frozen_max_mean_diff_levels`] (a live sensor's noise alone gives about
//!   2.3 levels at σ = 2, compressed video of a still person 0.2; an identical repeated
//!   image gives 0). When every camera that is neither missing nor black reads as frozen in
//!   the same frame, none is: that is a still
//!   scene (or a noise-free or heavily compressed feed, or a duplicated frame set), not a
//!   frozen camera;
//! - **flooded**: more than [`HealthConfig::flooded_min_fraction`] of the silhouette is
//!   foreground (lighting change, a bumped camera, the background model broken).
//!
//! A camera fails on its first bad frame (a frozen or missing view carved once is enough to
//! lose the person) and is taken back after [`HealthConfig::recover_frames`] good frames in a
//! row (hysteresis: a flickering camera stays out).
//!
//! # What the tracker does with a failed camera
//! - Its background model is neither updated nor used while its image is bad
//!   ([`GuardedModel`]): a static scene's model is still right when the camera comes back, so
//!   it is kept. A recovered image that floods the silhouette (the light changed during the
//!   outage) keeps the camera out while the model adapts at its own learning rate; optionally
//!   ([`HealthConfig::relearn_flooded_frames`], off by default) the model is reset after that
//!   many flooded frames and learns the scene again from the stream.
//! - It is excluded from carving ([`voxtrack_hull::OctreeCarver::carve_active`]: treated as
//!   not seeing any voxel, so the k-of-n view policy counts only the healthy cameras; fewer
//!   than `min_views` healthy cameras carve nothing and the frame is lost).
//! - Its silhouette is cleared for the skin-colour features, so no stale or black view feeds
//!   the head and hands.

use std::sync::Arc;
use std::sync::atomic::{AtomicU8, Ordering};
use voxtrack_core::{FrameSet, Mask, RgbImage};
use voxtrack_silhouette::{BackgroundModel, SilhouetteError};

/// Default [`HealthConfig::sample_step_px`].
pub const DEFAULT_SAMPLE_STEP_PX: usize = 8;
/// Default [`HealthConfig::black_max_mean_level`] (8-bit levels).
pub const DEFAULT_BLACK_MAX_MEAN_LEVEL: f64 = 16.0;
/// Default [`HealthConfig::dark_fraction`].
pub const DEFAULT_DARK_FRACTION: f64 = 0.25;
/// Default [`HealthConfig::frozen_max_mean_diff_levels`] (8-bit levels).
///
/// A frozen feed repeats its last image exactly (difference 0); compressed video of a person
/// sitting still differs by far less than sensor noise (utrecht-4cam's MPEG-4 views: 0.18–0.24
/// levels from frame to frame, which 0.25 took for frozen and lost 424 of 426 frames), so
/// only a (nearly) identical image counts.
pub const DEFAULT_FROZEN_MAX_MEAN_DIFF_LEVELS: f64 = 0.02;
/// Default [`HealthConfig::flooded_min_fraction`].
pub const DEFAULT_FLOODED_MIN_FRACTION: f64 = 0.6;
/// Default [`HealthConfig::recover_frames`].
pub const DEFAULT_RECOVER_FRAMES: usize = 3;
/// Default [`HealthConfig::relearn_flooded_frames`]: never. A reset model learns the scene
/// from the stream, the person included, and then misses the person where it stood: measured
/// on the demo (camera 1 black for 2 s from 10 s, the image 19 % brighter when it came back
/// because of the synthetic illumination drift), a reset after 30 flooded frames left 43 % of
/// the clip lost, against the mixture's own adaptation (learning rate 0.02), which takes the
/// camera back after about 35 frames.
pub const DEFAULT_RELEARN_FLOODED_FRAMES: usize = 0;
/// Weight of a healthy frame in the running mean level of a camera.
const MEAN_LEVEL_RATE: f64 = 0.05;

/// Thresholds of the camera health monitor, with documented defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HealthConfig {
    /// Off: every camera always carves (the tracker before issue #11).
    pub enabled: bool,
    /// Sample every this many pixels in x and y.
    pub sample_step_px: usize,
    /// A sampled mean level (0–255, over the three channels) below this is black.
    pub black_max_mean_level: f64,
    /// A sampled mean level below this fraction of the camera's running healthy mean is black
    /// (a light switched off).
    pub dark_fraction: f64,
    /// A mean absolute difference to the previous sample below this (levels) is frozen.
    pub frozen_max_mean_diff_levels: f64,
    /// A silhouette with more than this fraction of foreground pixels is flooded.
    pub flooded_min_fraction: f64,
    /// Good frames in a row before a failed camera carves again.
    pub recover_frames: usize,
    /// Flooded frames in a row, on images that are otherwise fine, before the camera's
    /// background model is reset to learn the scene again (0: never).
    pub relearn_flooded_frames: usize,
}

impl Default for HealthConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            sample_step_px: DEFAULT_SAMPLE_STEP_PX,
            black_max_mean_level: DEFAULT_BLACK_MAX_MEAN_LEVEL,
            dark_fraction: DEFAULT_DARK_FRACTION,
            frozen_max_mean_diff_levels: DEFAULT_FROZEN_MAX_MEAN_DIFF_LEVELS,
            flooded_min_fraction: DEFAULT_FLOODED_MIN_FRACTION,
            recover_frames: DEFAULT_RECOVER_FRAMES,
            relearn_flooded_frames: DEFAULT_RELEARN_FLOODED_FRAMES,
        }
    }
}

/// What is wrong with a camera's frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CameraFault {
    /// No frame (empty image or wrong size).
    Missing,
    /// (Almost) black image.
    Black,
    /// The same image as the previous frame.
    Frozen,
    /// Most of the silhouette is foreground.
    Flooded,
}

/// A camera's state after a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CameraCondition {
    /// Carving.
    Healthy,
    /// Not carving: this frame is bad.
    Failed(CameraFault),
    /// Not carving: good frames again, this many in a row (taken back at
    /// [`HealthConfig::recover_frames`]).
    Recovering(usize),
}

impl CameraCondition {
    /// Whether the camera carves.
    pub fn is_active(self) -> bool {
        self == Self::Healthy
    }
}

/// What a [`GuardedModel`] does with the next frame.
const MODEL_RUN: u8 = 0;
const MODEL_SKIP: u8 = 1;
const MODEL_RESET: u8 = 2;

/// A background model that the health monitor can pause (a bad frame neither updates nor is
/// classified by it: the mask comes out empty) or reset. The switch is shared with the monitor
/// because the silhouette extractor owns its models.
#[derive(Debug)]
pub struct GuardedModel<M> {
    inner: M,
    command: Arc<AtomicU8>,
}

impl<M: BackgroundModel> GuardedModel<M> {
    /// The wrapped model.
    pub fn inner(&self) -> &M {
        &self.inner
    }
}

impl<M: BackgroundModel> BackgroundModel for GuardedModel<M> {
    fn learn(&mut self, plate: &RgbImage) -> Result<(), SilhouetteError> {
        self.inner.learn(plate)
    }

    fn apply(&mut self, image: &RgbImage, mask: &mut Mask) -> Result<(), SilhouetteError> {
        match self.command.load(Ordering::Relaxed) {
            MODEL_SKIP => {
                mask.clear();
                Ok(())
            }
            MODEL_RESET => {
                self.inner.reset();
                self.command.store(MODEL_RUN, Ordering::Relaxed);
                self.inner.apply(image, mask)
            }
            _ => self.inner.apply(image, mask),
        }
    }

    fn reset(&mut self) {
        self.inner.reset();
    }

    fn frames_learned(&self) -> u64 {
        self.inner.frames_learned()
    }

    fn size(&self) -> Option<(usize, usize)> {
        self.inner.size()
    }
}

/// One camera's running statistics.
#[derive(Debug, Clone)]
struct CameraState {
    width: usize,
    height: usize,
    /// The previous frame's sampled pixels (empty before the first frame or after a missing
    /// one).
    previous: Vec<u8>,
    sample: Vec<u8>,
    mean_level: Option<f64>,
    condition: CameraCondition,
    /// This frame's fault found from the image (before the silhouette).
    image_fault: Option<CameraFault>,
    good_streak: usize,
    flooded_streak: usize,
    command: Arc<AtomicU8>,
}

/// Decides per frame which cameras carve (see the module docs).
#[derive(Debug, Clone)]
pub struct HealthMonitor {
    config: HealthConfig,
    cameras: Vec<CameraState>,
    active: Vec<bool>,
    /// Black images of each camera's size, standing in for missing frames.
    placeholders: Vec<RgbImage>,
}

/// Fault of a sampled image against the previous sample and the running mean level.
fn image_fault(
    config: &HealthConfig,
    sample: &[u8],
    previous: &[u8],
    mean_level: Option<f64>,
) -> Option<CameraFault> {
    if sample.is_empty() {
        return Some(CameraFault::Missing);
    }
    let mean = sample.iter().map(|&v| f64::from(v)).sum::<f64>() / sample.len() as f64;
    let dark = mean_level.is_some_and(|m| mean < config.dark_fraction * m);
    if mean < config.black_max_mean_level || dark {
        return Some(CameraFault::Black);
    }
    if previous.len() == sample.len() {
        let diff: u64 = sample.iter().zip(previous).map(|(&a, &b)| u64::from(a.abs_diff(b))).sum();
        if (diff as f64) / (sample.len() as f64) < config.frozen_max_mean_diff_levels {
            return Some(CameraFault::Frozen);
        }
    }
    None
}

/// Every `step`-th pixel of `image` in x and y, its three channels, into `out`.
fn sample_image(image: &RgbImage, step: usize, out: &mut Vec<u8>) {
    out.clear();
    let (w, h) = (image.width(), image.height());
    let raw = image.as_raw();
    let step = step.max(1);
    for y in (step / 2..h).step_by(step) {
        for x in (step / 2..w).step_by(step) {
            let i = 3 * (y * w + x);
            out.extend_from_slice(&raw[i..i + 3]);
        }
    }
}

impl HealthMonitor {
    /// A monitor for cameras of these sizes (rig order).
    pub fn new(sizes: &[(usize, usize)], config: HealthConfig) -> Self {
        let cameras = sizes
            .iter()
            .map(|&(width, height)| CameraState {
                width,
                height,
                previous: Vec::new(),
                sample: Vec::new(),
                mean_level: None,
                condition: CameraCondition::Healthy,
                image_fault: None,
                good_streak: 0,
                flooded_streak: 0,
                command: Arc::new(AtomicU8::new(MODEL_RUN)),
            })
            .collect();
        Self {
            config,
            cameras,
            active: vec![true; sizes.len()],
            placeholders: sizes.iter().map(|&(w, h)| RgbImage::new(w, h)).collect(),
        }
    }

    /// The configuration.
    pub fn config(&self) -> &HealthConfig {
        &self.config
    }

    /// Wraps the cameras' background models (rig order) so that this monitor can pause and
    /// reset them; a model beyond the monitor's cameras is never paused.
    pub fn guard<M: BackgroundModel>(&self, models: Vec<M>) -> Vec<GuardedModel<M>> {
        models
            .into_iter()
            .enumerate()
            .map(|(c, inner)| GuardedModel {
                inner,
                command: self
                    .cameras
                    .get(c)
                    .map_or_else(|| Arc::new(AtomicU8::new(MODEL_RUN)), |s| Arc::clone(&s.command)),
            })
            .collect()
    }

    /// First half of a frame: judges each camera's image (missing, black, frozen) and pauses
    /// the background model of every camera whose image is bad. Returns whether any camera's
    /// frame is missing (then pass the frame set through [`HealthMonitor::patch`]).
    pub fn check_images(&mut self, frames: &FrameSet) -> bool {
        let mut any_missing = false;
        for (c, state) in self.cameras.iter_mut().enumerate() {
            let image =
                frames.images.get(c).filter(|i| (i.width(), i.height()) == (state.width, state.height));
            let fault = if !self.config.enabled {
                None
            } else if let Some(image) = image {
                sample_image(image, self.config.sample_step_px, &mut state.sample);
                let fault = image_fault(&self.config, &state.sample, &state.previous, state.mean_level);
                std::mem::swap(&mut state.sample, &mut state.previous);
                fault
            } else {
                state.previous.clear();
                Some(CameraFault::Missing)
            };
            any_missing |= image.is_none();
            state.image_fault = fault;
        }
        // Every live-looking camera frozen at once: the scene is still, the cameras are fine.
        let mut judged = self
            .cameras
            .iter()
            .filter(|c| !matches!(c.image_fault, Some(CameraFault::Missing) | Some(CameraFault::Black)));
        let all_frozen =
            judged.clone().next().is_some() && judged.all(|c| c.image_fault == Some(CameraFault::Frozen));
        for state in &mut self.cameras {
            if all_frozen && state.image_fault == Some(CameraFault::Frozen) {
                state.image_fault = None;
            }
            let command = if state.image_fault.is_some() { MODEL_SKIP } else { MODEL_RUN };
            // A pending reset survives a good frame until the model has run it.
            if command == MODEL_SKIP || state.command.load(Ordering::Relaxed) != MODEL_RESET {
                state.command.store(command, Ordering::Relaxed);
            }
        }
        any_missing
    }

    /// `frames` with every missing or wrongly sized image replaced by a black one of the
    /// camera's size, so later stages see consistent sizes (the camera is not used anyway).
    pub fn patch(&self, frames: &FrameSet) -> FrameSet {
        let mut patched = frames.clone();
        patched.images.resize_with(self.cameras.len(), || RgbImage::new(0, 0));
        for ((image, state), placeholder) in
            patched.images.iter_mut().zip(&self.cameras).zip(&self.placeholders)
        {
            if (image.width(), image.height()) != (state.width, state.height) {
                image.clone_from(placeholder);
            }
        }
        patched
    }

    /// Second half of a frame: judges each silhouette (flooded), updates each camera's
    /// condition with hysteresis, and returns which cameras carve (rig order). Call it once
    /// per frame, after [`HealthMonitor::check_images`] (or alone, for given silhouettes).
    pub fn check_masks(&mut self, masks: &[Mask]) -> &[bool] {
        let config = self.config;
        for (c, state) in self.cameras.iter_mut().enumerate() {
            let mut fault = state.image_fault.take();
            if config.enabled
                && fault.is_none()
                && let Some(mask) = masks.get(c)
            {
                let pixels = (mask.width() * mask.height()).max(1);
                if mask.count_ones() as f64 > config.flooded_min_fraction * pixels as f64 {
                    fault = Some(CameraFault::Flooded);
                }
            }
            state.flooded_streak =
                if fault == Some(CameraFault::Flooded) { state.flooded_streak + 1 } else { 0 };
            if config.relearn_flooded_frames > 0 && state.flooded_streak >= config.relearn_flooded_frames {
                state.command.store(MODEL_RESET, Ordering::Relaxed);
                state.flooded_streak = 0;
            }
            state.condition = match (fault, state.condition) {
                (Some(f), _) => {
                    state.good_streak = 0;
                    CameraCondition::Failed(f)
                }
                (None, CameraCondition::Healthy) => CameraCondition::Healthy,
                (None, _) => {
                    state.good_streak += 1;
                    if state.good_streak >= config.recover_frames {
                        CameraCondition::Healthy
                    } else {
                        CameraCondition::Recovering(state.good_streak)
                    }
                }
            };
            if fault.is_none()
                && let Some(mean) = mean_level(&state.previous)
            {
                state.mean_level = Some(match state.mean_level {
                    None => mean,
                    Some(m) => m + (mean - m) * MEAN_LEVEL_RATE,
                });
            }
            self.active[c] = state.condition.is_active();
        }
        &self.active
    }

    /// Which cameras carve, as decided by the last [`HealthMonitor::check_masks`].
    pub fn active(&self) -> &[bool] {
        &self.active
    }

    /// Each camera's condition after the last frame (rig order).
    pub fn conditions(&self) -> Vec<CameraCondition> {
        self.cameras.iter().map(|c| c.condition).collect()
    }

    /// Clears the silhouette of every camera that does not carve (for the skin features).
    pub fn clear_inactive(&self, masks: &mut [Mask]) {
        for (mask, active) in masks.iter_mut().zip(&self.active) {
            if !active {
                mask.clear();
            }
        }
    }
}

/// Mean of sampled levels (`None` when empty).
fn mean_level(sample: &[u8]) -> Option<f64> {
    (!sample.is_empty()).then(|| sample.iter().map(|&v| f64::from(v)).sum::<f64>() / sample.len() as f64)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use voxtrack_core::Timestamp;

    const W: usize = 64;
    const H: usize = 48;

    /// A textured image with per-frame "sensor noise" (deterministic).
    fn live_image(frame: usize, camera: usize) -> RgbImage {
        let mut image = RgbImage::new(W, H);
        for (i, v) in image.as_raw_mut().iter_mut().enumerate() {
            let noise = (i.wrapping_mul(2_654_435_761) ^ frame.wrapping_mul(40_503) ^ (camera * 977)) % 7;
            *v = (60 + (i / 3 % W) + noise) as u8;
        }
        image
    }

    fn frame_set(index: usize, images: Vec<RgbImage>) -> FrameSet {
        FrameSet { index, timestamp: Timestamp::from_secs(index as f64 / 30.0), images }
    }

    fn person_masks() -> Vec<Mask> {
        (0..2).map(|_| Mask::from_fn(W, H, |x, y| (20..30).contains(&x) && (10..40).contains(&y))).collect()
    }

    /// Runs frames 0..n where camera 1's image is given by `bad` inside `window`; returns the
    /// conditions of camera 1 per frame.
    fn run(
        n: usize,
        window: std::ops::Range<usize>,
        bad: impl Fn(usize) -> RgbImage,
    ) -> Vec<CameraCondition> {
        let mut monitor = HealthMonitor::new(&[(W, H), (W, H)], HealthConfig::default());
        let masks = person_masks();
        (0..n)
            .map(|k| {
                let second = if window.contains(&k) { bad(k) } else { live_image(k, 1) };
                let frames = frame_set(k, vec![live_image(k, 0), second]);
                let missing = monitor.check_images(&frames);
                if missing {
                    let patched = monitor.patch(&frames);
                    assert!(patched.images.iter().all(|i| (i.width(), i.height()) == (W, H)));
                }
                let active = monitor.check_masks(&masks).to_vec();
                assert!(active[0], "the healthy camera stays active at frame {k}");
                monitor.conditions()[1]
            })
            .collect()
    }

    fn assert_failure_then_recovery(
        conditions: &[CameraCondition],
        window: std::ops::Range<usize>,
        fault: CameraFault,
    ) {
        for (k, c) in conditions.iter().enumerate() {
            let expected = if window.contains(&k) {
                CameraCondition::Failed(fault)
            } else if k >= window.end && k < window.end + DEFAULT_RECOVER_FRAMES - 1 {
                CameraCondition::Recovering(k - window.end + 1)
            } else {
                CameraCondition::Healthy
            };
            assert_eq!(*c, expected, "frame {k}");
        }
    }

    #[test]
    fn black_camera_is_detected_and_taken_back() {
        let conditions = run(30, 10..20, |_| RgbImage::new(W, H));
        assert_failure_then_recovery(&conditions, 10..20, CameraFault::Black);
    }

    #[test]
    fn a_light_switched_off_reads_as_black() {
        let conditions = run(30, 10..20, |k| {
            let mut image = live_image(k, 1);
            image.as_raw_mut().iter_mut().for_each(|v| *v /= 5);
            image
        });
        assert_failure_then_recovery(&conditions, 10..20, CameraFault::Black);
    }

    #[test]
    fn frozen_camera_is_detected_and_taken_back() {
        // Frames 10..20 repeat frame 9's image: frame 10 is already identical to its predecessor.
        let conditions = run(30, 10..20, |_| live_image(9, 1));
        assert_failure_then_recovery(&conditions, 10..20, CameraFault::Frozen);
    }

    #[test]
    fn missing_frames_are_detected_and_taken_back() {
        let conditions = run(30, 10..20, |_| RgbImage::new(0, 0));
        assert_failure_then_recovery(&conditions, 10..20, CameraFault::Missing);
        // A wrong size counts as missing too.
        let conditions = run(30, 10..20, |_| RgbImage::new(W / 2, H));
        assert_failure_then_recovery(&conditions, 10..20, CameraFault::Missing);
    }

    #[test]
    fn a_still_scene_is_not_a_frozen_camera() {
        // Every camera repeats its image (a still scene, a duplicated frame set): none fails;
        // nor when, meanwhile, one of them goes black.
        let mut monitor = HealthMonitor::new(&[(W, H), (W, H), (W, H)], HealthConfig::default());
        let masks = vec![person_masks().remove(0), person_masks().remove(0), person_masks().remove(0)];
        for k in 0..10 {
            let third = if k >= 5 { RgbImage::new(W, H) } else { live_image(0, 2) };
            monitor.check_images(&frame_set(k, vec![live_image(0, 0), live_image(0, 1), third]));
            let active = monitor.check_masks(&masks).to_vec();
            assert!(active[0] && active[1], "frame {k}: {:?}", monitor.conditions());
            assert_eq!(active[2], k < 5, "frame {k}: {:?}", monitor.conditions());
        }
    }

    #[test]
    fn live_cameras_are_never_flagged() {
        let conditions = run(60, 0..0, |k| live_image(k, 1));
        assert!(conditions.iter().all(|c| *c == CameraCondition::Healthy));
    }

    #[test]
    fn flickering_camera_stays_out_until_it_is_steady() {
        // Bad every other frame from 10 to 20: never three good frames in a row until 21.
        let mut monitor = HealthMonitor::new(&[(W, H)], HealthConfig::default());
        let masks = vec![person_masks().remove(0)];
        let mut active = Vec::new();
        for k in 0..30 {
            let image =
                if (10..=20).contains(&k) && k % 2 == 0 { RgbImage::new(W, H) } else { live_image(k, 0) };
            monitor.check_images(&frame_set(k, vec![image]));
            active.push(monitor.check_masks(&masks)[0]);
        }
        assert!(active[..10].iter().all(|a| *a));
        assert!(active[10..20 + DEFAULT_RECOVER_FRAMES].iter().all(|a| !a));
        assert!(active[20 + DEFAULT_RECOVER_FRAMES..].iter().all(|a| *a));
    }

    #[test]
    fn flooded_silhouette_fails_and_long_floods_reset_the_model() {
        let config = HealthConfig { relearn_flooded_frames: 5, ..HealthConfig::default() };
        let mut monitor = HealthMonitor::new(&[(W, H)], config);
        let flooded = vec![Mask::from_fn(W, H, |_, _| true)];
        for k in 0..5 {
            monitor.check_images(&frame_set(k, vec![live_image(k, 0)]));
            assert!(!monitor.check_masks(&flooded)[0]);
            assert_eq!(monitor.conditions()[0], CameraCondition::Failed(CameraFault::Flooded));
        }
        assert_eq!(monitor.cameras[0].command.load(Ordering::Relaxed), MODEL_RESET);
        // The reset stays pending through good frames until the model has run.
        monitor.check_images(&frame_set(5, vec![live_image(5, 0)]));
        assert_eq!(monitor.cameras[0].command.load(Ordering::Relaxed), MODEL_RESET);
    }

    #[test]
    fn guarded_model_skips_and_resets() {
        use voxtrack_silhouette::{Mixture, MixtureConfig};
        let monitor = HealthMonitor::new(&[(W, H)], HealthConfig::default());
        let mut model = monitor.guard(vec![Mixture::new(MixtureConfig::default()).unwrap()]).remove(0);
        model.learn(&live_image(0, 0)).unwrap();
        let learned = model.frames_learned();
        let mut mask = Mask::new(W, H);
        monitor.cameras[0].command.store(MODEL_SKIP, Ordering::Relaxed);
        mask.set(1, 1, true);
        model.apply(&RgbImage::new(W, H), &mut mask).unwrap();
        assert_eq!(mask.count_ones(), 0, "a skipped frame gives an empty mask");
        assert_eq!(model.frames_learned(), learned, "and does not update the model");
        monitor.cameras[0].command.store(MODEL_RESET, Ordering::Relaxed);
        model.apply(&live_image(1, 0), &mut mask).unwrap();
        assert!(model.frames_learned() <= 1, "reset, then the frame learned");
        assert_eq!(monitor.cameras[0].command.load(Ordering::Relaxed), MODEL_RUN);
    }

    #[test]
    fn disabled_monitor_keeps_every_camera() {
        let config = HealthConfig { enabled: false, ..HealthConfig::default() };
        let mut monitor = HealthMonitor::new(&[(W, H)], config);
        monitor.check_images(&frame_set(0, vec![RgbImage::new(W, H)]));
        assert!(monitor.check_masks(&[Mask::from_fn(W, H, |_, _| true)])[0]);
    }
}
