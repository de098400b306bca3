//! Running-average background (thesis eq. 2.1) with a per-pixel threshold.
//!
//! Per pixel: background colour `B` (3 × f32) and a running mean squared distance `v`
//! (level², summed over the three channels). With `d = I − B` and `d² = |d|²`:
//! - foreground iff `d² > k² · max(v, v_floor)` (a k-sigma test with a noise floor);
//! - update `B ← B + a·d` (that is eq. 2.1, `B ← aI + (1−a)B`) and `v ← v + a·(d² − v)`,
//!   with `a = alpha` on background pixels and `a = foreground_alpha` on foreground pixels
//!   (small, so a newly static object is slowly absorbed, as §4.1 describes).
//!
//! The fast path works on structure-of-arrays f32 blocks of 64 pixels (one mask word),
//! branch-free with fixed-length loops so the compiler vectorizes it; [`reference`](mod@reference) is the plain per-pixel
//! loop. Both give bit-identical results (same operations in the same order).

use crate::SilhouetteError;
use crate::model::{BackgroundModel, check_sizes, validate_plate};
use voxtrack_core::{Mask, RgbImage};
use wide::f32x8;

/// Settings of the [`RunningAverage`] model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunningAverageConfig {
    /// Learning rate `alpha` of eq. 2.1 on background pixels (default 0.02).
    pub alpha: f32,
    /// Learning rate on foreground pixels (default 0.001: a static object is absorbed in
    /// a few hundred frames).
    pub foreground_alpha: f32,
    /// Threshold in deviations `k` (default 3.5).
    pub threshold_sigmas: f32,
    /// Floor of the mean squared distance, level² summed over channels (default 3 · 4²).
    pub variance_floor: f32,
    /// Initial mean squared distance after the first plate or frame (default 3 · 6²).
    pub variance_init: f32,
}

impl Default for RunningAverageConfig {
    fn default() -> Self {
        Self {
            alpha: 0.02,
            foreground_alpha: 0.001,
            threshold_sigmas: 3.5,
            variance_floor: 3.0 * 4.0 * 4.0,
            variance_init: 3.0 * 6.0 * 6.0,
        }
    }
}

impl RunningAverageConfig {
    /// Checks the ranges of the settings.
    pub fn validate(&self) -> Result<(), SilhouetteError> {
        let rate = |field, value: f32| {
            if value > 0.0 && value <= 1.0 {
                Ok(())
            } else {
                Err(SilhouetteError::InvalidConfig {
                    field,
                    value: f64::from(value),
                    reason: "must be in (0, 1]",
                })
            }
        };
        rate("alpha", self.alpha)?;
        if !(self.foreground_alpha >= 0.0 && self.foreground_alpha <= 1.0) {
            return Err(SilhouetteError::InvalidConfig {
                field: "foreground_alpha",
                value: f64::from(self.foreground_alpha),
                reason: "must be in [0, 1]",
            });
        }
        for (field, value) in [
            ("threshold_sigmas", self.threshold_sigmas),
            ("variance_floor", self.variance_floor),
            ("variance_init", self.variance_init),
        ] {
            if !(value > 0.0 && value.is_finite()) {
                return Err(SilhouetteError::InvalidConfig {
                    field,
                    value: f64::from(value),
                    reason: "must be > 0",
                });
            }
        }
        Ok(())
    }
}

/// Learning rates of one step (they depend on the number of frames already learned).
#[derive(Debug, Clone, Copy)]
pub(crate) struct AverageStep {
    pub alpha: f32,
    pub foreground_alpha: f32,
    pub threshold2: f32,
    pub variance_floor: f32,
}

/// `max(v, floor)` written as a select, so the fast and plain paths compile to the same maths.
#[inline(always)]
fn floored(v: f32, floor: f32) -> f32 {
    if v > floor { v } else { floor }
}

/// One pixel of the running-average model.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PixelAverage {
    /// Background colour (levels).
    pub mean: [f32; 3],
    /// Running mean squared distance (level², summed over channels).
    pub variance: f32,
}

impl PixelAverage {
    /// Classifies `px` (true = foreground) and updates the pixel (plain reference).
    #[inline(always)]
    pub(crate) fn step(&mut self, px: [f32; 3], step: &AverageStep) -> bool {
        let dr = px[0] - self.mean[0];
        let dg = px[1] - self.mean[1];
        let db = px[2] - self.mean[2];
        let d2 = dr * dr + dg * dg + db * db;
        let foreground = d2 > step.threshold2 * floored(self.variance, step.variance_floor);
        let a = if foreground { step.foreground_alpha } else { step.alpha };
        self.mean[0] += a * dr;
        self.mean[1] += a * dg;
        self.mean[2] += a * db;
        self.variance += a * (d2 - self.variance);
        foreground
    }
}

/// Pixels per block: one mask word.
const LANES: usize = 64;
/// SIMD vectors per block.
const VECS: usize = LANES / 8;

/// The state of 64 pixels, each field contiguous.
#[derive(Debug, Clone)]
struct Block {
    mean: [[f32x8; VECS]; 3],
    variance: [f32x8; VECS],
}

impl Default for Block {
    fn default() -> Self {
        Self { mean: [[f32x8::ZERO; VECS]; 3], variance: [f32x8::ZERO; VECS] }
    }
}

#[inline(always)]
fn lane(v: &[f32x8; VECS], l: usize) -> f32 {
    v[l / 8].as_array()[l % 8]
}

#[inline(always)]
fn set_lane(v: &mut [f32x8; VECS], l: usize, x: f32) {
    v[l / 8].as_mut_array()[l % 8] = x;
}

/// Running-average background model (eq. 2.1), f32 structure-of-arrays in 64-pixel blocks.
#[derive(Debug, Clone)]
pub struct RunningAverage {
    config: RunningAverageConfig,
    size: Option<(usize, usize)>,
    words_per_row: usize,
    frames: u64,
    blocks: Vec<Block>,
}

impl RunningAverage {
    /// A model with the given settings (checked).
    pub fn new(config: RunningAverageConfig) -> Result<Self, SilhouetteError> {
        config.validate()?;
        Ok(Self { config, size: None, words_per_row: 0, frames: 0, blocks: Vec::new() })
    }

    /// The settings.
    pub fn config(&self) -> &RunningAverageConfig {
        &self.config
    }

    /// The state of pixel (x, y), if learned.
    pub fn pixel(&self, x: usize, y: usize) -> Option<PixelAverage> {
        let (w, h) = self.size?;
        if x >= w || y >= h {
            return None;
        }
        let block = &self.blocks[y * self.words_per_row + x / LANES];
        let l = x % LANES;
        Some(PixelAverage {
            mean: [lane(&block.mean[0], l), lane(&block.mean[1], l), lane(&block.mean[2], l)],
            variance: lane(&block.variance, l),
        })
    }

    fn initialize(&mut self, image: &RgbImage) {
        self.words_per_row = image.width().div_ceil(LANES);
        self.blocks.clear();
        self.blocks.resize(self.words_per_row * image.height(), Block::default());
        let width = image.width();
        for (i, px) in image.as_raw().chunks_exact(3).enumerate() {
            let (x, y) = (i % width, i / width);
            let block = &mut self.blocks[y * self.words_per_row + x / LANES];
            for c in 0..3 {
                set_lane(&mut block.mean[c], x % LANES, f32::from(px[c]));
            }
            set_lane(&mut block.variance, x % LANES, self.config.variance_init);
        }
        self.size = Some((image.width(), image.height()));
        self.frames = 1;
    }

    fn step_params(&self) -> AverageStep {
        // Cumulative mean over the first frames, then the configured rate.
        let warm = 1.0 / (self.frames as f32 + 1.0);
        let alpha = if warm > self.config.alpha { warm } else { self.config.alpha };
        AverageStep {
            alpha,
            foreground_alpha: self.config.foreground_alpha,
            threshold2: self.config.threshold_sigmas * self.config.threshold_sigmas,
            variance_floor: self.config.variance_floor,
        }
    }

    fn run(&mut self, image: &RgbImage, step: &AverageStep, mut mask: Option<&mut Mask>) {
        let width = image.width();
        let raw = image.as_raw();
        let mut px = [[f32x8::ZERO; VECS]; 3];
        for y in 0..image.height() {
            for j in 0..self.words_per_row {
                let x0 = j * LANES;
                let n = LANES.min(width - x0);
                let i0 = y * width + x0;
                for (v, chunk) in raw[3 * i0..3 * (i0 + n)].chunks(24).enumerate().take(VECS) {
                    let mut planes = [[0f32; 8]; 3];
                    for (l, p) in chunk.chunks_exact(3).enumerate() {
                        planes[0][l] = f32::from(p[0]);
                        planes[1][l] = f32::from(p[1]);
                        planes[2][l] = f32::from(p[2]);
                    }
                    for c in 0..3 {
                        px[c][v] = f32x8::new(planes[c]);
                    }
                }
                let valid = if n == LANES { u64::MAX } else { (1u64 << n) - 1 };
                let word = average_block(&px, &mut self.blocks[y * self.words_per_row + j], step) & valid;
                if let Some(mask) = mask.as_deref_mut() {
                    mask.row_mut(y)[j] = word;
                }
            }
        }
    }
}

impl BackgroundModel for RunningAverage {
    fn learn(&mut self, plate: &RgbImage) -> Result<(), SilhouetteError> {
        validate_plate(plate)?;
        if self.size.is_none() {
            self.initialize(plate);
            return Ok(());
        }
        check_sizes(self.size, plate, &Mask::new(plate.width(), plate.height()))?;
        // A plate is background everywhere: plain cumulative mean.
        let mut step = self.step_params();
        step.foreground_alpha = step.alpha;
        self.run(plate, &step, None);
        self.frames += 1;
        Ok(())
    }

    fn apply(&mut self, image: &RgbImage, mask: &mut Mask) -> Result<(), SilhouetteError> {
        check_sizes(self.size, image, mask)?;
        if self.size.is_none() {
            self.initialize(image);
            mask.clear();
            return Ok(());
        }
        let step = self.step_params();
        self.run(image, &step, Some(mask));
        self.frames += 1;
        Ok(())
    }

    fn reset(&mut self) {
        self.size = None;
        self.frames = 0;
        self.words_per_row = 0;
        self.blocks.clear();
    }

    fn frames_learned(&self) -> u64 {
        self.frames
    }

    fn size(&self) -> Option<(usize, usize)> {
        self.size
    }
}

/// 64 lanes (8 × f32x8), branch-free, the same f32 operations as [`PixelAverage::step`];
/// returns the foreground bits (padding lanes included: mask them).
#[inline(always)]
fn average_block(px: &[[f32x8; VECS]; 3], block: &mut Block, step: &AverageStep) -> u64 {
    let threshold2 = f32x8::splat(step.threshold2);
    let floor = f32x8::splat(step.variance_floor);
    let (alpha, foreground_alpha) = (f32x8::splat(step.alpha), f32x8::splat(step.foreground_alpha));
    let mut bits = 0u64;
    for v in 0..VECS {
        let (mr, mg, mb) = (block.mean[0][v], block.mean[1][v], block.mean[2][v]);
        let var = block.variance[v];
        let dr = px[0][v] - mr;
        let dg = px[1][v] - mg;
        let db = px[2][v] - mb;
        let d2 = dr * dr + dg * dg + db * db;
        let floored = var.simd_gt(floor).bitselect(var, floor);
        let foreground = d2.simd_gt(threshold2 * floored);
        let a = foreground.bitselect(foreground_alpha, alpha);
        block.mean[0][v] = mr + a * dr;
        block.mean[1][v] = mg + a * dg;
        block.mean[2][v] = mb + a * db;
        block.variance[v] = var + a * (d2 - var);
        bits |= u64::from(foreground.to_bitmask() & 0xFF) << (8 * v);
    }
    bits
}

pub mod reference {
    //! Plain per-pixel running average, array-of-structs: the reference for the fast path.

    use super::{AverageStep, PixelAverage, RunningAverageConfig};
    use voxtrack_core::{Mask, RgbImage};

    /// The plain model: a `Vec<PixelAverage>` and a per-pixel loop.
    #[derive(Debug, Clone)]
    pub struct PlainRunningAverage {
        config: RunningAverageConfig,
        frames: u64,
        /// Pixel states, row-major.
        pub pixels: Vec<PixelAverage>,
    }

    impl PlainRunningAverage {
        /// An empty model.
        pub fn new(config: RunningAverageConfig) -> Self {
            Self { config, frames: 0, pixels: Vec::new() }
        }

        /// Classifies and updates; the first call learns the frame (empty mask). Sizes are
        /// the caller's responsibility.
        pub fn apply(&mut self, image: &RgbImage, mask: &mut Mask) {
            mask.clear();
            if self.frames == 0 {
                self.pixels = image
                    .as_raw()
                    .chunks_exact(3)
                    .map(|px| PixelAverage {
                        mean: [f32::from(px[0]), f32::from(px[1]), f32::from(px[2])],
                        variance: self.config.variance_init,
                    })
                    .collect();
                self.frames = 1;
                return;
            }
            let warm = 1.0 / (self.frames as f32 + 1.0);
            let step = AverageStep {
                alpha: if warm > self.config.alpha { warm } else { self.config.alpha },
                foreground_alpha: self.config.foreground_alpha,
                threshold2: self.config.threshold_sigmas * self.config.threshold_sigmas,
                variance_floor: self.config.variance_floor,
            };
            let width = image.width();
            for (i, (p, px)) in self.pixels.iter_mut().zip(image.as_raw().chunks_exact(3)).enumerate() {
                let fg = p.step([f32::from(px[0]), f32::from(px[1]), f32::from(px[2])], &step);
                mask.set(i % width, i / width, fg);
            }
            self.frames += 1;
        }
    }
}
