//! Running-average background (thesis eq. 2.1) with a per-pixel threshold.
//!
//! Per pixel: background colour `B` (3 channels) and a running mean squared distance `v`
//! (level², summed over the three channels). With `d = I − B` and `d² = |d|²`:
//! - foreground iff `d² > k² · max(v, v_floor)` (a k-sigma test with a noise floor);
//! - update `B ← B + a·d` (that is eq. 2.1, `B ← aI + (1−a)B`) and `v ← v + a·(d² − v)`,
//!   with `a = alpha` on background pixels and `a = foreground_alpha` on foreground pixels
//!   (small, so a newly static object is slowly absorbed, as §4.1 describes).
//!
//! # Fixed point
//! All arithmetic is integer: `B` is stored in Q8.7 (levels × 128, an i16), `v` in whole
//! level² (an i16, saturating at [`VARIANCE_LIMIT`]); `d²` is computed exactly in Q14 and
//! truncated to Q12 per channel; `k²` is Q8, the rates Q15 (means) and Q14 (variance), and
//! every update rounds half up. Compared with the f32 formulation the means carry 1/128
//! level and the variance 1 level² of resolution, so an update smaller than half a step is
//! lost (with `alpha` = 0.02 the mean stops within 0.2 levels of a constant input).
//!
//! # Fast path
//! Structure-of-arrays i16 planes in blocks of 64 pixels (one mask word, 8 bytes a pixel),
//! branch-free fixed-length loops on SSE2 i16x8 vectors; [`reference`](mod@reference) is the
//! plain per-pixel loop. Both perform the same integer operations, so they agree bit for
//! bit (property test). A block is first split into channel planes ([`crate::planes`]'
//! SSE2 byte-interleaving split, 16 pixels at a time), then processed one i16x8 at a time.
//! (Feeding the split registers straight into the arithmetic took fewer instructions but
//! ran slower, about 0.55 against 0.37 ms per VGA frame: keep the two loops apart.)

use crate::SilhouetteError;
use crate::model::{BackgroundModel, check_sizes, validate_plate};
use crate::planes::{LANES, Planes, VECS, deinterleave, mul_round, mul_round_v, mulhi};
use voxtrack_core::{Mask, RgbImage};
use wide::{i16x8, u16x8};

/// Settings of the [`RunningAverage`] model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunningAverageConfig {
    /// Learning rate `alpha` of eq. 2.1 on background pixels (default 0.02). Rates are held
    /// in Q16 fixed point: a rate above [`MAX_RATE`] (just under 0.5) acts as `MAX_RATE`.
    pub alpha: f32,
    /// Learning rate on foreground pixels (default 0.001: a static object is absorbed in
    /// a few hundred frames).
    pub foreground_alpha: f32,
    /// Threshold in deviations `k`, at least 1 (default 3.5).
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
        if !(self.threshold_sigmas >= 1.0 && self.threshold_sigmas.is_finite()) {
            return Err(SilhouetteError::InvalidConfig {
                field: "threshold_sigmas",
                value: f64::from(self.threshold_sigmas),
                reason: "must be >= 1",
            });
        }
        for (field, value) in [("variance_floor", self.variance_floor), ("variance_init", self.variance_init)]
        {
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

/// Fractional bits of the stored means (Q8.7: levels × 128 fit an i16).
pub const MEAN_FRAC_BITS: u32 = 7;
/// Largest stored variance and squared distance, level² (the i16 range).
pub const VARIANCE_LIMIT: i16 = i16::MAX;
/// Largest learning rate the Q16 fixed point holds (rates above act as this one).
pub const MAX_RATE: f32 = 32767.0 / 65536.0;

/// A learning rate in Q16, at most 32767 (just under 0.5).
fn rate_q16(rate: f32) -> i16 {
    (rate * 65536.0).round().clamp(0.0, 32767.0) as i16
}

/// Fixed-point constants of one step (the rates depend on the frames already learned).
#[derive(Debug, Clone, Copy)]
pub(crate) struct AverageStep {
    /// Background rate, Q16.
    pub alpha_q16: i16,
    /// Foreground rate, Q16.
    pub foreground_alpha_q16: i16,
    /// `1 / k²`, Q16 (k ≥ 1).
    pub inv_threshold2_q16: u16,
    /// Variance floor, level².
    pub variance_floor: i16,
}

impl AverageStep {
    fn new(config: &RunningAverageConfig, frames: u64, plate: bool) -> Self {
        // Cumulative mean over the first frames, then the configured rate.
        let warm = 1.0 / (frames as f32 + 1.0);
        let alpha = if warm > config.alpha { warm } else { config.alpha };
        let foreground_alpha = if plate { alpha } else { config.foreground_alpha };
        let k2 = config.threshold_sigmas * config.threshold_sigmas;
        Self {
            alpha_q16: rate_q16(alpha),
            foreground_alpha_q16: rate_q16(foreground_alpha),
            inv_threshold2_q16: (65536.0 / k2).round().clamp(1.0, 65535.0) as u16,
            variance_floor: config.variance_floor.round().clamp(1.0, 32767.0) as i16,
        }
    }
}

/// One pixel of the running-average model, in the stored fixed point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PixelAverage {
    /// Background colour, levels × 2^[`MEAN_FRAC_BITS`].
    pub mean_q: [i16; 3],
    /// Running mean squared distance, level² summed over channels (saturates at
    /// [`VARIANCE_LIMIT`]).
    pub variance: i16,
}

impl PixelAverage {
    /// The background colour in levels.
    pub fn mean(&self) -> [f32; 3] {
        self.mean_q.map(|m| f32::from(m) / (1 << MEAN_FRAC_BITS) as f32)
    }

    fn from_pixel(px: &[u8], variance_init: f32) -> Self {
        Self {
            mean_q: [0, 1, 2].map(|c| i16::from(px[c]) << MEAN_FRAC_BITS),
            variance: variance_init.round().clamp(0.0, 32767.0) as i16,
        }
    }

    /// Classifies `px` (true = foreground) and updates the pixel: the plain reference.
    #[inline(always)]
    pub(crate) fn step(&mut self, px: [u8; 3], s: &AverageStep) -> bool {
        let mut d = [0i16; 3];
        let mut d2 = 0i16;
        for c in 0..3 {
            d[c] = (i16::from(px[c]) << MEAN_FRAC_BITS).wrapping_sub(self.mean_q[c]);
            // 2d saturates for |d| ≥ 128 levels, so each square is at most 16383 level².
            let e = d[c].saturating_add(d[c]);
            d2 = d2.saturating_add(mulhi(e, e));
        }
        let floored = self.variance.max(s.variance_floor);
        let scaled = ((u32::from(d2 as u16) * u32::from(s.inv_threshold2_q16)) >> 16) as i16;
        let foreground = scaled > floored;
        let a = if foreground { s.foreground_alpha_q16 } else { s.alpha_q16 };
        for c in 0..3 {
            self.mean_q[c] = self.mean_q[c].wrapping_add(mul_round(a, d[c]));
        }
        self.variance = self.variance.wrapping_add(mul_round(a, d2.wrapping_sub(self.variance)));
        foreground
    }
}

/// The state of 64 pixels, each field contiguous (i16 fixed point, 8 bytes a pixel).
#[derive(Debug, Clone)]
struct Block {
    mean: [[i16x8; VECS]; 3],
    variance: [i16x8; VECS],
}

impl Default for Block {
    fn default() -> Self {
        let zero = [i16x8::splat(0); VECS];
        Self { mean: [zero; 3], variance: zero }
    }
}

#[inline(always)]
fn lane(v: &[i16x8; VECS], l: usize) -> i16 {
    v[l / 8].as_array()[l % 8]
}

#[inline(always)]
fn set_lane(v: &mut [i16x8; VECS], l: usize, x: i16) {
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
            mean_q: [lane(&block.mean[0], l), lane(&block.mean[1], l), lane(&block.mean[2], l)],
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
            let p = PixelAverage::from_pixel(px, self.config.variance_init);
            for c in 0..3 {
                set_lane(&mut block.mean[c], x % LANES, p.mean_q[c]);
            }
            set_lane(&mut block.variance, x % LANES, p.variance);
        }
        self.size = Some((image.width(), image.height()));
        self.frames = 1;
    }

    fn run(&mut self, image: &RgbImage, step: &AverageStep, mut mask: Option<&mut Mask>) {
        let width = image.width();
        if width == 0 {
            return;
        }
        let k = AverageVectors::new(step);
        let mut px: Planes = [[i16x8::splat(0); VECS]; 3];
        for (y, row) in image.as_raw().chunks_exact(3 * width).enumerate() {
            for j in 0..self.words_per_row {
                let x0 = j * LANES;
                let n = LANES.min(width - x0);
                let block = &mut self.blocks[y * self.words_per_row + j];
                let rgb = &row[3 * x0..];
                deinterleave(rgb, n, &mut px);
                let valid = if n == LANES { u64::MAX } else { (1u64 << n) - 1 };
                let word = average_block(&px, block, &k) & valid;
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
        let step = AverageStep::new(&self.config, self.frames, true);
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
        let step = AverageStep::new(&self.config, self.frames, false);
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

/// The per-frame vector constants of [`average_vec`].
#[derive(Debug, Clone, Copy)]
struct AverageVectors {
    floor: i16x8,
    inv_k2: u16x8,
    alpha: i16x8,
    foreground_alpha: i16x8,
}

impl AverageVectors {
    fn new(s: &AverageStep) -> Self {
        Self {
            floor: i16x8::splat(s.variance_floor),
            inv_k2: u16x8::splat(s.inv_threshold2_q16),
            alpha: i16x8::splat(s.alpha_q16),
            foreground_alpha: i16x8::splat(s.foreground_alpha_q16),
        }
    }
}

/// 8 lanes (one i16x8, SSE2) of vector `v` of `block`, branch-free: the same integer
/// operations as [`PixelAverage::step`]; returns the foreground lanes (all ones).
#[inline(always)]
fn average_vec(px: [i16x8; 3], block: &mut Block, v: usize, k: &AverageVectors) -> i16x8 {
    let (mr, mg, mb) = (block.mean[0][v], block.mean[1][v], block.mean[2][v]);
    let var = block.variance[v];
    let dr = (px[0] << MEAN_FRAC_BITS) - mr;
    let dg = (px[1] << MEAN_FRAC_BITS) - mg;
    let db = (px[2] << MEAN_FRAC_BITS) - mb;
    let (er, eg, eb) = (dr.saturating_add(dr), dg.saturating_add(dg), db.saturating_add(db));
    let d2 = er.mul_keep_high(er).saturating_add(eg.mul_keep_high(eg)).saturating_add(eb.mul_keep_high(eb));
    // `black_box`: with the loop-invariant splat visible, LLVM hoists its zero extension
    // and lowers the product as four 32-bit multiplies and shuffles (about 20
    // instructions) instead of one `pmulhuw`.
    let scaled = d2.cast_unsigned().mul_keep_high(std::hint::black_box(k.inv_k2)).cast_signed();
    let foreground = scaled.simd_gt(var.max(k.floor));
    let a = foreground.bitselect(k.foreground_alpha, k.alpha);
    block.mean[0][v] = mr + mul_round_v(a, dr);
    block.mean[1][v] = mg + mul_round_v(a, dg);
    block.mean[2][v] = mb + mul_round_v(a, db);
    block.variance[v] = var + mul_round_v(a, d2 - var);
    foreground
}

/// 64 lanes from channel planes: returns the foreground bits (padding lanes included:
/// mask them).
#[inline(always)]
fn average_block(px: &Planes, block: &mut Block, k: &AverageVectors) -> u64 {
    let mut bits = 0u64;
    for v in 0..VECS {
        let foreground = average_vec([px[0][v], px[1][v], px[2][v]], block, v, k);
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
                    .map(|px| PixelAverage::from_pixel(px, self.config.variance_init))
                    .collect();
                self.frames = 1;
                return;
            }
            let step = AverageStep::new(&self.config, self.frames, false);
            let width = image.width();
            for (i, (p, px)) in self.pixels.iter_mut().zip(image.as_raw().chunks_exact(3)).enumerate() {
                let fg = p.step([px[0], px[1], px[2]], &step);
                mask.set(i % width, i / width, fg);
            }
            self.frames += 1;
        }
    }
}
