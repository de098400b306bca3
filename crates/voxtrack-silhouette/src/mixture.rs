//! Per-pixel Gaussian mixture background (Stauffer–Grimson, with Zivkovic's adaptive number
//! of components, as OpenCV's MOG2), with shadow detection, selective update and absorption
//! of newly static objects.
//!
//! # Per pixel
//! Up to [`MAX_MODES`] modes, each a weight `w`, an RGB mean `μ` and one variance `σ²`
//! (level², compared with the squared distance summed over channels, as MOG2). Modes are
//! kept sorted by decreasing weight; a mode with `w = 0` is unused (Zivkovic: modes whose
//! weight the prior `−α·c_T` drives below zero are dropped, so the number of live modes
//! adapts per pixel). With `d²ₖ = |I − μₖ|²`:
//! - **background** iff some mode `k` with `Σ_{j<k} w_j < T_B` has `d²ₖ < T_b·σ²ₖ`;
//! - the **matched** mode is the first (heaviest) with `d²ₖ < T_g·σ²ₖ`;
//! - **shadow** (only tested when not background): for a background mode, with brightness
//!   ratio `a = I·μ / μ·μ ∈ [τ, 1]`, the chromaticity distortion `|I − aμ|² < T_b·σ²·a²`
//!   (MOG2's test, after Horprasert et al.); evaluated without divisions as
//!   `(|I|²·μ·μ − (I·μ)²)·μ·μ < T_b·σ²·(I·μ)²`;
//! - **update, background pixels only** (selective update): `wₖ ← (1−α)wₖ − α·c_T (+α if
//!   matched)`, clipped at 0, renormalized; the matched mode's mean and variance move with
//!   rate `α / w`; no match → a new mode `(w = α, μ = I, σ² = σ²_init)` replaces the weakest;
//! - **foreground pixels are not learned**. Instead each pixel tracks a candidate colour
//!   and for how many consecutive frames the foreground stayed close to it. Newly static
//!   objects are absorbed by component after `absorb_static_frames` (see [`crate::absorb`]:
//!   static components that are not the person); optionally (`absorb_frames` > 0, off by
//!   default) any pixel whose candidate count reaches `absorb_frames` is absorbed, person
//!   or not. Absorbing makes the candidate a mode of weight [`ABSORBED_WEIGHT`] (the
//!   heaviest, so background); the others keep the rest.
//!
//! Shadow pixels are not foreground in the output mask and are not learned.
//!
//! **Illumination compensation** (on by default): before each frame a per-channel gain
//! `g_c = Σμ₀,c / ΣI_c` is estimated over a 1-in-64 subsample of the pixels whose heaviest
//! mode matches, and the frame is scaled by it, so a global drift of the light is absorbed
//! at once instead of leaking into the foreground while the means catch up.
//!
//! **Noise floor** (on by default): on the same subsample, the mean `d²` of the matching
//! samples estimates the sensor noise; every variance in the tests is at least that value.
//! With a single plate the learned variances can sit below the real noise, and since
//! foreground pixels are not learned those pixels would otherwise stay foreground.
//!
//! # Fast path
//! State is structure-of-arrays in blocks of 64 pixels (one mask word; a block holds each
//! field of its 64 pixels contiguously, so every loop has a fixed length). The pixels are
//! split into channel planes once ([`crate::planes`]). Pass 0 is integer (SSE2 i16x8): a
//! pixel whose only live mode has weight 1 and matches it — the common case on a static
//! background, 95–97 % of the pixels in the quality scenes — gets an integer update on the
//! stored fixed point and nothing else; a block whose every pixel took it is done. That
//! update: the pixel scaled by the gain in Q6 (`⌊I·g_q14 / 256⌋`), `d` in Q6, `d²` per
//! channel as `round((8d)² / 65536)` in 1/4 level² (saturating; pixels with `d²` of
//! [`INT_D2_LIMIT`] or more go on to pass 1), the match test `d² < T_g/4 · max(σ², floor)`
//! (σ² in Q4) in f32, then `μ += round(α·d)` and `σ² += round(α·(4d² − σ²))` with `α` in
//! Q16, clamped to `[var_min, var_max]`; the weights stay `[1, 0, 0]` (a fixed point of
//! their update). It is off while `α` > 0.49998 (the first frames without a plate).
//! Pass 1, branch-free f32, handles "the heaviest mode matches" for the rest (which implies
//! background and needs no re-sorting). For the other pixels a second branch-free pass
//! classifies them and handles plain foreground (candidate tracking) and shadow; the rare
//! rest (a lighter mode matches, a new mode, absorption) runs the plain per-pixel step
//! (`PixelMixture::step`). The fields the first passes stream (every weight, the heaviest
//! mode's variance and mean) are stored in i16 fixed point ([`WEIGHT_SCALE`],
//! [`VARIANCE_SCALE`], [`MEAN_SCALE`]: 1/16384, 1/16 level², 1/64 level), which halves the
//! memory traffic; the plain step rounds the same fields the same way after each update.
//! The passes perform the same operations in the same order as the plain model
//! ([`reference::PlainMixture`], which takes the integer path for the same pixels), so the
//! two give bit-identical states and masks (checked by a property test).

use crate::SilhouetteError;
use crate::absorb::{CandidateAccess, StaticAbsorber};
use crate::model::{BackgroundModel, check_sizes, validate_plate};
use crate::planes::{Planes, deinterleave as deinterleave_planes, mul_round, mul_round_v};
use voxtrack_core::{Mask, RgbImage};
use wide::{f32x8, i16x8, i32x8, u16x8};

/// Modes per pixel.
pub const MAX_MODES: usize = 3;
/// Default of [`MixtureConfig::absorb_static_frames`] (0.67 s at 30 fps; 30 frames gave F
/// 0.950 / 0.944 on the distractor / all conditions, 20 frames 0.959 / 0.953).
pub const DEFAULT_ABSORB_STATIC_FRAMES: u32 = 20;
/// Weight given to an absorbed object's mode (the other modes share the rest).
pub const ABSORBED_WEIGHT: f32 = 0.5;
/// The candidate colour of a foreground pixel follows a running mean over at most this
/// many frames.
pub const CANDIDATE_WINDOW_FRAMES: u32 = 16;
/// Illumination gain is estimated on every `GAIN_STRIDE_PX`-th pixel of every
/// `GAIN_STRIDE_PX`-th row.
pub const GAIN_STRIDE_PX: usize = 8;
/// The gain is updated only when at least this fraction of the samples match the
/// background.
pub const GAIN_MIN_MATCHED_FRACTION: f64 = 0.05;
/// Range of the illumination gain (scaled pixels stay below the mean's storage range).
pub const GAIN_RANGE: (f32, f32) = (0.5, 2.0);
/// Fixed-point scale of stored weights (Q1.14).
pub const WEIGHT_SCALE: f32 = 16384.0;
/// Fixed-point scale of the stored variance of the heaviest mode (Q11.4).
pub const VARIANCE_SCALE: f32 = 16.0;
/// Fixed-point scale of the stored mean of the heaviest mode (Q9.6).
pub const MEAN_SCALE: f32 = 64.0;
/// Largest `var_max` the variance storage holds.
pub const VAR_MAX_LIMIT: f32 = 2047.0;

/// `x` as stored in i16 fixed point with `scale` (round half to even, saturating).
#[inline(always)]
fn quantize(x: f32, scale: f32) -> i16 {
    (x * scale).round_ties_even().clamp(-32768.0, 32767.0) as i16
}

#[inline(always)]
fn dequantize(q: i16, scale: f32) -> f32 {
    f32::from(q) * (1.0 / scale)
}

/// `x` after a round trip through storage.
#[inline(always)]
fn stored(x: f32, scale: f32) -> f32 {
    dequantize(quantize(x, scale), scale)
}

/// Settings of the [`Mixture`] model (defaults follow MOG2 where they exist).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MixtureConfig {
    /// Learning rate `α` (default 0.02; MOG2 uses 1/history = 0.002, but our selective
    /// update keeps a still person out of the background, so the model can follow the
    /// light faster).
    pub learning_rate: f32,
    /// Background test `d² < T_b·σ²` (MOG2 `varThreshold`, default 16).
    pub var_threshold: f32,
    /// Match test `d² < T_g·σ²` for updating a mode (MOG2 `varThresholdGen`, default 9);
    /// must not exceed `var_threshold`.
    pub var_threshold_gen: f32,
    /// Background weight ratio `T_B` (MOG2 `backgroundRatio`, default 0.9).
    pub background_ratio: f32,
    /// Variance of a new mode (default 15).
    pub var_init: f32,
    /// Lower bound of a mode's variance (default 4).
    pub var_min: f32,
    /// Upper bound of a mode's variance (default 75).
    pub var_max: f32,
    /// Complexity reduction prior `c_T` (Zivkovic; default 0.05).
    pub complexity_reduction: f32,
    /// Detect shadows (default true).
    pub detect_shadows: bool,
    /// Darkest brightness ratio still taken as shadow `τ` (default 0.5).
    pub shadow_tau: f32,
    /// Frames a foreground pixel must keep one colour before it is absorbed into the
    /// background, whatever component it belongs to (a person who keeps still too); 0
    /// disables this per-pixel absorption (default 0: static objects are absorbed by
    /// component instead, see `absorb_static_frames`).
    pub absorb_frames: u32,
    /// Frames a foreground pixel of a static component that is not the person must keep
    /// one colour before it is absorbed (default [`DEFAULT_ABSORB_STATIC_FRAMES`] = 20, 0.67 s at
    /// 30 fps; 0 disables it).
    /// See [`crate::absorb`] for how the person is told apart.
    pub absorb_static_frames: u32,
    /// Estimate and remove a global per-channel illumination gain each frame (default true).
    pub compensate_illumination: bool,
    /// Estimate the sensor noise each frame (mean squared distance of matching samples)
    /// and use it as a lower bound of every variance in the tests (default true). Without
    /// it, pixels whose single plate under-estimated the noise stay foreground (they are
    /// not learned while foreground).
    pub adaptive_noise_floor: bool,
}

impl Default for MixtureConfig {
    fn default() -> Self {
        Self {
            learning_rate: 0.02,
            var_threshold: 16.0,
            var_threshold_gen: 9.0,
            background_ratio: 0.9,
            var_init: 15.0,
            var_min: 4.0,
            var_max: 75.0,
            complexity_reduction: 0.05,
            detect_shadows: true,
            shadow_tau: 0.5,
            absorb_frames: 0,
            absorb_static_frames: DEFAULT_ABSORB_STATIC_FRAMES,
            compensate_illumination: true,
            adaptive_noise_floor: true,
        }
    }
}

impl MixtureConfig {
    /// Checks the ranges of the settings.
    pub fn validate(&self) -> Result<(), SilhouetteError> {
        let check = |field, value: f32, ok: bool, reason| {
            if ok {
                Ok(())
            } else {
                Err(SilhouetteError::InvalidConfig { field, value: f64::from(value), reason })
            }
        };
        check(
            "learning_rate",
            self.learning_rate,
            self.learning_rate > 0.0 && self.learning_rate <= 1.0,
            "must be in (0, 1]",
        )?;
        check(
            "var_threshold",
            self.var_threshold,
            self.var_threshold > 0.0 && self.var_threshold.is_finite(),
            "must be > 0",
        )?;
        check(
            "var_threshold_gen",
            self.var_threshold_gen,
            self.var_threshold_gen > 0.0 && self.var_threshold_gen <= self.var_threshold,
            "must be in (0, var_threshold]",
        )?;
        check(
            "background_ratio",
            self.background_ratio,
            self.background_ratio > 0.0 && self.background_ratio <= 1.0,
            "must be in (0, 1]",
        )?;
        check("var_min", self.var_min, self.var_min > 0.0, "must be > 0")?;
        check(
            "var_max",
            self.var_max,
            self.var_max >= self.var_min && self.var_max <= VAR_MAX_LIMIT,
            "must be in [var_min, 2047]",
        )?;
        check(
            "var_init",
            self.var_init,
            self.var_init >= self.var_min && self.var_init <= self.var_max,
            "must be in [var_min, var_max]",
        )?;
        check(
            "complexity_reduction",
            self.complexity_reduction,
            (0.0..1.0).contains(&self.complexity_reduction),
            "must be in [0, 1)",
        )?;
        check(
            "shadow_tau",
            self.shadow_tau,
            self.shadow_tau > 0.0 && self.shadow_tau <= 1.0,
            "must be in (0, 1]",
        )?;
        Ok(())
    }
}

/// Per-frame constants of one step.
#[derive(Debug, Clone, Copy)]
pub(crate) struct MixtureStep {
    alpha: f32,
    /// `1 − α`.
    keep: f32,
    /// `−α·c_T`.
    prune: f32,
    tb: f32,
    tg: f32,
    background_ratio: f32,
    var_init: f32,
    var_min: f32,
    var_max: f32,
    detect_shadows: bool,
    tau: f32,
    absorb_frames: u32,
    /// Component absorption time (0 = off).
    pub(crate) absorb_static_frames: u32,
    /// Plate learning: every pixel is background.
    force_background: bool,
    /// This frame's number (for "consecutive foreground" stamps).
    now: u32,
    /// Lower bound of every variance in the tests (the frame's estimated sensor noise).
    noise_floor: f32,
}

impl MixtureStep {
    fn new(config: &MixtureConfig, frames: u64, force_background: bool, noise_floor: f32) -> Self {
        let warm = 1.0 / (frames as f32 + 1.0);
        let alpha = if warm > config.learning_rate { warm } else { config.learning_rate };
        Self {
            alpha,
            keep: 1.0 - alpha,
            prune: -alpha * config.complexity_reduction,
            tb: config.var_threshold,
            tg: config.var_threshold_gen,
            background_ratio: config.background_ratio,
            var_init: config.var_init,
            var_min: config.var_min,
            var_max: config.var_max,
            detect_shadows: config.detect_shadows,
            tau: config.shadow_tau,
            absorb_frames: config.absorb_frames,
            absorb_static_frames: config.absorb_static_frames,
            force_background,
            // Frame numbers wrap after 2³² frames; only equality with `now − 1` matters.
            now: frames as u32,
            noise_floor,
        }
    }

    /// A variance as the tests use it: at least the noise floor.
    #[inline(always)]
    fn floored(&self, variance: f32) -> f32 {
        if variance > self.noise_floor { variance } else { self.noise_floor }
    }
}

/// Stored weight of a pixel with a single live mode (`w = [1, 0, 0]`).
const SINGLE_MODE_WEIGHT_Q: i16 = 16384;
/// The integer path handles squared distances below this, in 1/4 level² (2048 level²,
/// so that `4·d²` still fits an i16).
pub const INT_D2_LIMIT: i16 = 8192;

/// Constants of the integer single-mode path of one frame.
///
/// A pixel whose only live mode has weight 1 (the common case on a static background)
/// and which matches it is updated in integer arithmetic on the stored fixed point: the
/// pixel scaled by the gain in Q6 (`⌊I·g_q14 / 256⌋`), `d` in Q6, `d²` per channel as
/// `round((8d)² / 65536)` in 1/4 level² (saturating), the match test
/// `d² < T_g/4 · max(σ², floor)` (σ² in Q4) in f32, and `μ += round(α·d)`,
/// `σ² += round(α·(4d² − σ²))` with `α` in Q16, clamped to `[var_min, var_max]`; the
/// weights stay `[1, 0, 0]` (they are a fixed point of the update). Both implementations
/// take this path for the same pixels (the plain one through
/// `PixelMixture::single_mode_step`), so they stay bit-exact.
#[derive(Debug, Clone, Copy)]
pub(crate) struct IntStep {
    enabled: bool,
    gain_q14: [u16; 3],
    alpha_q16: i16,
    tg_quarter: f32,
    floor_q4: i16,
    var_min_q4: i16,
    var_max_q4: i16,
}

impl IntStep {
    fn new(s: &MixtureStep, gain: [f32; 3]) -> Self {
        let in_range = gain.iter().all(|g| (0.0..=2.0).contains(g));
        Self {
            enabled: !s.force_background && s.alpha <= 32767.0 / 65536.0 && in_range,
            gain_q14: gain.map(|g| (g * 16384.0).round().clamp(0.0, 65535.0) as u16),
            alpha_q16: (s.alpha * 65536.0).round().clamp(0.0, 32767.0) as i16,
            tg_quarter: s.tg * 0.25,
            floor_q4: quantize(s.noise_floor, VARIANCE_SCALE),
            var_min_q4: quantize(s.var_min, VARIANCE_SCALE),
            var_max_q4: quantize(s.var_max, VARIANCE_SCALE),
        }
    }
}

/// What a pixel was classified as.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Label {
    /// Matches the background.
    Background,
    /// Darker than the background with the same chromaticity.
    Shadow,
    /// Foreground.
    Foreground,
}

#[inline(always)]
fn clip_weight(w: f32) -> f32 {
    if w < 0.0 { 0.0 } else { w }
}

#[inline(always)]
fn clamp_var(v: f32, lo: f32, hi: f32) -> f32 {
    if v < lo {
        lo
    } else if v > hi {
        hi
    } else {
        v
    }
}

/// Follows the candidate colour of a foreground pixel (running mean over consecutive
/// frames that stay close to it); returns whether it has been stable long enough to be
/// absorbed.
#[inline(always)]
fn update_candidate(
    candidate: &mut [f32; 3],
    frames: &mut u32,
    stamp: &mut u32,
    px: [f32; 3],
    s: &MixtureStep,
) -> bool {
    let dr = px[0] - candidate[0];
    let dg = px[1] - candidate[1];
    let db = px[2] - candidate[2];
    let d2 = dr * dr + dg * dg + db * db;
    // "Same colour" within the noise: the new-mode variance or the frame's noise floor.
    let close = *stamp == s.now.wrapping_sub(1) && d2 < s.tg * s.floored(s.var_init);
    let count = if close { frames.saturating_add(1) } else { 1 };
    let window = if count < CANDIDATE_WINDOW_FRAMES { count } else { CANDIDATE_WINDOW_FRAMES };
    let rate = 1.0 / window as f32;
    *candidate = if close {
        [candidate[0] + rate * dr, candidate[1] + rate * dg, candidate[2] + rate * db]
    } else {
        px
    };
    *frames = count;
    *stamp = s.now;
    s.absorb_frames > 0 && count >= s.absorb_frames
}

/// One pixel of the mixture model (array-of-structs form; the plain reference).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PixelMixture {
    /// Mode weights, decreasing; 0 = unused.
    pub weight: [f32; MAX_MODES],
    /// Mode variances (level², summed over channels).
    pub variance: [f32; MAX_MODES],
    /// Mode means (levels).
    pub mean: [[f32; 3]; MAX_MODES],
    /// Candidate colour of a persistent foreground.
    pub candidate: [f32; 3],
    /// Consecutive foreground frames close to `candidate`.
    pub candidate_frames: u32,
    /// Frame number of the last candidate update.
    pub candidate_stamp: u32,
}

impl PixelMixture {
    /// Classifies `px` (already scaled by the illumination gain) and updates the pixel:
    /// the plain per-pixel algorithm.
    pub(crate) fn step(&mut self, px: [f32; 3], s: &MixtureStep) -> Label {
        let label = self.step_unquantized(px, s);
        self.quantize_hot();
        label
    }

    /// Rounds the fields the fast pass stores in fixed point (every weight, the heaviest
    /// mode's variance and mean) to their stored values.
    pub(crate) fn quantize_hot(&mut self) {
        for w in &mut self.weight {
            *w = stored(*w, WEIGHT_SCALE);
        }
        self.variance[0] = stored(self.variance[0], VARIANCE_SCALE);
        for m in &mut self.mean[0] {
            *m = stored(*m, MEAN_SCALE);
        }
    }

    /// The integer single-mode path (see [`IntStep`]): updates the pixel and returns true
    /// when it applies, else leaves the pixel alone and returns false.
    pub(crate) fn single_mode_step(&mut self, px: &[u8], s: &IntStep) -> bool {
        if !s.enabled {
            return false;
        }
        let w = self.weight.map(|w| quantize(w, WEIGHT_SCALE));
        if w != [SINGLE_MODE_WEIGHT_Q, 0, 0] {
            return false;
        }
        let mean = self.mean[0].map(|m| quantize(m, MEAN_SCALE));
        let var = quantize(self.variance[0], VARIANCE_SCALE);
        let mut d = [0i16; 3];
        let mut d2 = 0i16;
        for c in 0..3 {
            let scaled = ((u32::from(u16::from(px[c]) << 8) * u32::from(s.gain_q14[c])) >> 16) as i16;
            d[c] = scaled.wrapping_sub(mean[c]);
            // 8d, saturating: each square is at most 16384 (4096 level²).
            let mut e = d[c].saturating_add(d[c]);
            e = e.saturating_add(e);
            e = e.saturating_add(e);
            d2 = d2.saturating_add(mul_round(e, e));
        }
        let floored = var.max(s.floor_q4);
        if !(d2 < INT_D2_LIMIT && f32::from(d2) < s.tg_quarter * f32::from(floored)) {
            return false;
        }
        for c in 0..3 {
            let m = mean[c].wrapping_add(mul_round(s.alpha_q16, d[c]));
            self.mean[0][c] = dequantize(m, MEAN_SCALE);
        }
        let v = var.wrapping_add(mul_round(s.alpha_q16, (d2 << 2).wrapping_sub(var)));
        self.variance[0] = dequantize(v.max(s.var_min_q4).min(s.var_max_q4), VARIANCE_SCALE);
        true
    }

    fn step_unquantized(&mut self, px: [f32; 3], s: &MixtureStep) -> Label {
        let mut d2 = [0f32; MAX_MODES];
        for (k, d) in d2.iter_mut().enumerate() {
            let dr = px[0] - self.mean[k][0];
            let dg = px[1] - self.mean[k][1];
            let db = px[2] - self.mean[k][2];
            *d = dr * dr + dg * dg + db * db;
        }
        let mut background = s.force_background;
        let mut cumulative = 0f32;
        let mut matched = None;
        for k in 0..MAX_MODES {
            if self.weight[k] <= 0.0 {
                break;
            }
            let variance = s.floored(self.variance[k]);
            if cumulative < s.background_ratio && d2[k] < s.tb * variance {
                background = true;
            }
            if matched.is_none() && d2[k] < s.tg * variance {
                matched = Some(k);
            }
            cumulative += self.weight[k];
        }
        if !background {
            if s.detect_shadows && self.is_shadow(px, s) {
                return Label::Shadow;
            }
            self.track_candidate(px, s);
            return Label::Foreground;
        }
        match matched {
            Some(m) => {
                let mut w = [0f32; MAX_MODES];
                for (k, wk) in w.iter_mut().enumerate() {
                    let mut v = s.keep * self.weight[k] + s.prune;
                    if k == m {
                        v += s.alpha;
                    }
                    *wk = clip_weight(v);
                }
                let sum = w[0] + w[1] + w[2];
                let inv = 1.0 / sum;
                for k in 0..MAX_MODES {
                    self.weight[k] = w[k] * inv;
                }
                let rate = s.alpha / self.weight[m];
                for c in 0..3 {
                    self.mean[m][c] += rate * (px[c] - self.mean[m][c]);
                }
                let v = self.variance[m] + rate * (d2[m] - self.variance[m]);
                self.variance[m] = clamp_var(v, s.var_min, s.var_max);
                self.sort_up(m);
            }
            None => self.add_mode(px, s),
        }
        Label::Background
    }

    fn is_shadow(&self, px: [f32; 3], s: &MixtureStep) -> bool {
        let norm2 = px[0] * px[0] + px[1] * px[1] + px[2] * px[2];
        let mut cumulative = 0f32;
        for k in 0..MAX_MODES {
            if self.weight[k] <= 0.0 || cumulative >= s.background_ratio {
                break;
            }
            let m = self.mean[k];
            let dot = px[0] * m[0] + px[1] * m[1] + px[2] * m[2];
            let den = m[0] * m[0] + m[1] * m[1] + m[2] * m[2];
            if den > 0.0
                && dot <= den
                && dot >= s.tau * den
                && (norm2 * den - dot * dot) * den < s.tb * s.floored(self.variance[k]) * dot * dot
            {
                return true;
            }
            cumulative += self.weight[k];
        }
        false
    }

    fn track_candidate(&mut self, px: [f32; 3], s: &MixtureStep) {
        if update_candidate(&mut self.candidate, &mut self.candidate_frames, &mut self.candidate_stamp, px, s)
        {
            self.absorb(s);
        }
    }

    /// Absorbs the candidate: it becomes the heaviest mode; the weakest mode is dropped.
    pub(crate) fn absorb(&mut self, s: &MixtureStep) {
        for k in (1..MAX_MODES).rev() {
            self.weight[k] = self.weight[k - 1] * (1.0 - ABSORBED_WEIGHT);
            self.variance[k] = self.variance[k - 1];
            self.mean[k] = self.mean[k - 1];
        }
        self.weight[0] = ABSORBED_WEIGHT;
        self.variance[0] = s.var_init;
        self.mean[0] = self.candidate;
        let sum = self.weight[0] + self.weight[1] + self.weight[2];
        let inv = 1.0 / sum;
        for wk in &mut self.weight {
            *wk *= inv;
        }
        self.sort_up(0);
        self.candidate_frames = 0;
    }

    fn add_mode(&mut self, px: [f32; 3], s: &MixtureStep) {
        let mut slot = MAX_MODES - 1;
        for k in 0..MAX_MODES {
            self.weight[k] = clip_weight(s.keep * self.weight[k] + s.prune);
        }
        for k in 0..MAX_MODES {
            if self.weight[k] <= 0.0 {
                slot = k;
                break;
            }
        }
        self.weight[slot] = s.alpha;
        self.mean[slot] = px;
        self.variance[slot] = s.var_init;
        let sum = self.weight[0] + self.weight[1] + self.weight[2];
        let inv = 1.0 / sum;
        for wk in &mut self.weight {
            *wk *= inv;
        }
        self.sort_up(slot);
    }

    /// Moves mode `k` up while it is heavier than its predecessor.
    fn sort_up(&mut self, mut k: usize) {
        while k > 0 && self.weight[k] > self.weight[k - 1] {
            self.weight.swap(k, k - 1);
            self.variance.swap(k, k - 1);
            self.mean.swap(k, k - 1);
            k -= 1;
        }
    }
}

const _: () = assert!(MAX_MODES == 3, "the fast passes are written for three modes");

/// Pixels per block: one mask word.
const LANES: usize = 64;
/// SIMD vectors per block.
const VECS: usize = LANES / 8;

/// Eight lanes of a block field.
type Lanes = [f32x8; VECS];

#[inline(always)]
fn lane(v: &Lanes, l: usize) -> f32 {
    v[l / 8].as_array()[l % 8]
}

#[inline(always)]
fn set_lane(v: &mut Lanes, l: usize, x: f32) {
    v[l / 8].as_mut_array()[l % 8] = x;
}

/// Eight lanes of a fixed-point block field.
type QLanes = [i16x8; VECS];

/// The fields of 64 pixels that the first pass reads and writes (streamed every frame),
/// in i16 fixed point to halve the memory traffic.
#[derive(Debug, Clone)]
struct Hot {
    weight: [QLanes; MAX_MODES],
    variance0: QLanes,
    mean0: [QLanes; 3],
}

#[inline(always)]
fn qlane(v: &QLanes, l: usize, scale: f32) -> f32 {
    dequantize(v[l / 8].as_array()[l % 8], scale)
}

#[inline(always)]
fn set_qlane(v: &mut QLanes, l: usize, x: f32, scale: f32) {
    v[l / 8].as_mut_array()[l % 8] = quantize(x, scale);
}

#[inline(always)]
fn load_q(q: i16x8, inv_scale: f32x8) -> f32x8 {
    f32x8::from_i32x8(i32x8::from_i16x8(q)) * inv_scale
}

#[inline(always)]
fn store_q(x: f32x8, scale: f32x8) -> i16x8 {
    // Stored values are finite (lanes not updated store their old value), and for finite
    // values within i32 the plain conversion equals `quantize` (round half to even).
    i16x8::from_i32x8_saturate((x * scale).fast_round_int())
}

/// The fields of 64 pixels that only the slow lanes touch.
#[derive(Debug, Clone)]
struct Cold {
    /// Variances of modes 1.. .
    variance: [Lanes; MAX_MODES - 1],
    /// Means of modes 1.. .
    mean: [[Lanes; 3]; MAX_MODES - 1],
    candidate: [[f32; 3]; LANES],
    candidate_frames: [u32; LANES],
    candidate_stamp: [u32; LANES],
}

impl Default for Hot {
    fn default() -> Self {
        let zero = [i16x8::splat(0); VECS];
        Self { weight: [zero; MAX_MODES], variance0: zero, mean0: [zero; 3] }
    }
}

impl Default for Cold {
    fn default() -> Self {
        let zero = [f32x8::ZERO; VECS];
        Self {
            variance: [zero; MAX_MODES - 1],
            mean: [[zero; 3]; MAX_MODES - 1],
            candidate: [[0.0; 3]; LANES],
            candidate_frames: [0; LANES],
            // Never "the previous frame" of a real frame number before wrapping.
            candidate_stamp: [u32::MAX - 1; LANES],
        }
    }
}

fn get_pixel(hot: &Hot, cold: &Cold, l: usize) -> PixelMixture {
    let mut p = PixelMixture::default();
    for k in 0..MAX_MODES {
        p.weight[k] = qlane(&hot.weight[k], l, WEIGHT_SCALE);
    }
    p.variance[0] = qlane(&hot.variance0, l, VARIANCE_SCALE);
    for c in 0..3 {
        p.mean[0][c] = qlane(&hot.mean0[c], l, MEAN_SCALE);
    }
    for k in 1..MAX_MODES {
        p.variance[k] = lane(&cold.variance[k - 1], l);
        for c in 0..3 {
            p.mean[k][c] = lane(&cold.mean[k - 1][c], l);
        }
    }
    p.candidate = cold.candidate[l];
    p.candidate_frames = cold.candidate_frames[l];
    p.candidate_stamp = cold.candidate_stamp[l];
    p
}

fn put_pixel(hot: &mut Hot, cold: &mut Cold, l: usize, p: &PixelMixture) {
    for k in 0..MAX_MODES {
        set_qlane(&mut hot.weight[k], l, p.weight[k], WEIGHT_SCALE);
    }
    set_qlane(&mut hot.variance0, l, p.variance[0], VARIANCE_SCALE);
    for c in 0..3 {
        set_qlane(&mut hot.mean0[c], l, p.mean[0][c], MEAN_SCALE);
    }
    for k in 1..MAX_MODES {
        set_lane(&mut cold.variance[k - 1], l, p.variance[k]);
        for c in 0..3 {
            set_lane(&mut cold.mean[k - 1][c], l, p.mean[k][c]);
        }
    }
    cold.candidate[l] = p.candidate;
    cold.candidate_frames[l] = p.candidate_frames;
    cold.candidate_stamp[l] = p.candidate_stamp;
}

/// A new pixel state as the plain model starts it.
pub(crate) fn initial_pixel() -> PixelMixture {
    PixelMixture { candidate_stamp: u32::MAX - 1, ..PixelMixture::default() }
}

/// Gaussian-mixture background model with shadows, selective update and absorption.
#[derive(Debug, Clone)]
pub struct Mixture {
    config: MixtureConfig,
    size: Option<(usize, usize)>,
    words_per_row: usize,
    frames: u64,
    hot: Vec<Hot>,
    cold: Vec<Cold>,
    gain: [f32; 3],
    noise_floor: f32,
    shadow_pixels: usize,
    slow_pixels: usize,
    plain_pixels: usize,
    int_pixels: usize,
    absorber: StaticAbsorber,
}

/// [`CandidateAccess`] over the blocked state.
struct BlockAccess<'a> {
    hot: &'a mut [Hot],
    cold: &'a mut [Cold],
    words_per_row: usize,
}

impl CandidateAccess for BlockAccess<'_> {
    fn candidate_frames(&self, x: usize, y: usize) -> u32 {
        self.cold[y * self.words_per_row + x / LANES].candidate_frames[x % LANES]
    }

    fn absorb(&mut self, x: usize, y: usize, s: &MixtureStep) {
        let b = y * self.words_per_row + x / LANES;
        let mut p = get_pixel(&self.hot[b], &self.cold[b], x % LANES);
        p.absorb(s);
        put_pixel(&mut self.hot[b], &mut self.cold[b], x % LANES, &p);
    }
}

/// Pixel `px` (u8) scaled by the gain, as every path computes it.
#[inline(always)]
fn scaled(px: &[u8], gain: &[f32; 3]) -> [f32; 3] {
    [f32::from(px[0]) * gain[0], f32::from(px[1]) * gain[1], f32::from(px[2]) * gain[2]]
}

/// New per-channel gain from sums over matched samples (shared by both implementations).
pub(crate) fn gain_from_sums(
    old: [f32; 3],
    sum_image: [f64; 3],
    sum_mean: [f64; 3],
    matched: usize,
    samples: usize,
) -> [f32; 3] {
    if samples == 0 || (matched as f64) < GAIN_MIN_MATCHED_FRACTION * samples as f64 {
        return old;
    }
    let mut gain = old;
    for c in 0..3 {
        if sum_image[c] > 0.0 {
            gain[c] = ((sum_mean[c] / sum_image[c]) as f32).clamp(GAIN_RANGE.0, GAIN_RANGE.1);
        }
    }
    gain
}

impl Mixture {
    /// A model with the given settings (checked).
    pub fn new(config: MixtureConfig) -> Result<Self, SilhouetteError> {
        config.validate()?;
        Ok(Self {
            config,
            size: None,
            words_per_row: 0,
            frames: 0,
            hot: Vec::new(),
            cold: Vec::new(),
            gain: [1.0; 3],
            noise_floor: config.var_min,
            shadow_pixels: 0,
            slow_pixels: 0,
            plain_pixels: 0,
            int_pixels: 0,
            absorber: StaticAbsorber::default(),
        })
    }

    /// The settings.
    pub fn config(&self) -> &MixtureConfig {
        &self.config
    }

    /// The state of pixel (x, y), if learned.
    pub fn pixel(&self, x: usize, y: usize) -> Option<PixelMixture> {
        let (w, h) = self.size?;
        let b = y * self.words_per_row + x / LANES;
        (x < w && y < h).then(|| get_pixel(&self.hot[b], &self.cold[b], x % LANES))
    }

    /// The current per-channel illumination gain (1 = the learned light).
    pub fn gain(&self) -> [f32; 3] {
        self.gain
    }

    /// The current noise floor of the variances (level², summed over channels).
    pub fn noise_floor(&self) -> f32 {
        self.noise_floor
    }

    /// Pixels classified as shadow in the last frame.
    pub fn shadow_pixels(&self) -> usize {
        self.shadow_pixels
    }

    /// Pixels that left the first fast pass in the last frame.
    pub fn slow_pixels(&self) -> usize {
        self.slow_pixels
    }

    /// Pixels that ran the plain per-pixel step in the last frame.
    pub fn plain_pixels(&self) -> usize {
        self.plain_pixels
    }

    /// Pixels that took the integer single-mode path in the last frame.
    pub fn int_pixels(&self) -> usize {
        self.int_pixels
    }

    /// Pixels absorbed by component (static, not the person) in the last frame.
    pub fn absorbed_pixels(&self) -> usize {
        self.absorber.absorbed_px()
    }

    fn ensure_size(&mut self, image: &RgbImage) {
        if self.size.is_none() {
            self.words_per_row = image.width().div_ceil(LANES);
            let blocks = self.words_per_row * image.height();
            self.hot.clear();
            self.hot.resize(blocks, Hot::default());
            self.cold.clear();
            self.cold.resize(blocks, Cold::default());
            self.size = Some((image.width(), image.height()));
            self.frames = 0;
            self.gain = [1.0; 3];
            self.noise_floor = self.config.var_min;
            self.absorber.reset();
        }
    }

    /// Runs the plain step on every pixel (plates, first frame).
    fn plain_pass(&mut self, image: &RgbImage, step: &MixtureStep) {
        let width = image.width();
        for (i, px) in image.as_raw().chunks_exact(3).enumerate() {
            let (x, y) = (i % width, i / width);
            let b = y * self.words_per_row + x / LANES;
            let mut p = get_pixel(&self.hot[b], &self.cold[b], x % LANES);
            p.step(scaled(px, &self.gain), step);
            put_pixel(&mut self.hot[b], &mut self.cold[b], x % LANES, &p);
        }
    }

    /// Re-estimates the illumination gain and the noise floor on a subsample.
    fn estimate_light_and_noise(&mut self, image: &RgbImage) {
        let wpr = self.words_per_row;
        let hot = &self.hot;
        let (gain, floor) =
            estimate_light_and_noise(image, self.gain, self.noise_floor, &self.config, |x, y| {
                let block = &hot[y * wpr + x / LANES];
                let l = x % LANES;
                (
                    qlane(&block.weight[0], l, WEIGHT_SCALE),
                    qlane(&block.variance0, l, VARIANCE_SCALE),
                    [
                        qlane(&block.mean0[0], l, MEAN_SCALE),
                        qlane(&block.mean0[1], l, MEAN_SCALE),
                        qlane(&block.mean0[2], l, MEAN_SCALE),
                    ],
                )
            });
        self.gain = gain;
        self.noise_floor = floor;
    }
}

/// The per-channel illumination gain and the noise floor, re-estimated on every
/// [`GAIN_STRIDE_PX`]-th pixel of every [`GAIN_STRIDE_PX`]-th row whose heaviest mode
/// matches; `mode0(x, y)` gives that mode's (weight, variance, mean). Shared by both
/// implementations, so the order of the sums is the same.
pub(crate) fn estimate_light_and_noise(
    image: &RgbImage,
    gain: [f32; 3],
    noise_floor: f32,
    config: &MixtureConfig,
    mode0: impl Fn(usize, usize) -> (f32, f32, [f32; 3]),
) -> ([f32; 3], f32) {
    let width = image.width();
    let raw = image.as_raw();
    let (mut sum_image, mut sum_mean, mut sum_d2) = ([0f64; 3], [0f64; 3], 0f64);
    let (mut matched, mut samples) = (0usize, 0usize);
    for y in (0..image.height()).step_by(GAIN_STRIDE_PX) {
        for x in (0..width).step_by(GAIN_STRIDE_PX) {
            let i = y * width + x;
            let px = &raw[3 * i..3 * i + 3];
            let (w0, var0, mean0) = mode0(x, y);
            samples += 1;
            let s = scaled(px, &gain);
            let (dr, dg, db) = (s[0] - mean0[0], s[1] - mean0[1], s[2] - mean0[2]);
            let d2 = dr * dr + dg * dg + db * db;
            let var = if var0 > noise_floor { var0 } else { noise_floor };
            if w0 > 0.0 && d2 < config.var_threshold_gen * var {
                matched += 1;
                sum_d2 += f64::from(d2);
                for c in 0..3 {
                    sum_image[c] += f64::from(px[c]);
                    sum_mean[c] += f64::from(mean0[c]);
                }
            }
        }
    }
    let enough = samples > 0 && matched as f64 >= GAIN_MIN_MATCHED_FRACTION * samples as f64;
    let gain = if config.compensate_illumination {
        gain_from_sums(gain, sum_image, sum_mean, matched, samples)
    } else {
        gain
    };
    let floor = if config.adaptive_noise_floor && enough {
        ((sum_d2 / matched as f64) as f32).clamp(config.var_min, config.var_max)
    } else {
        noise_floor
    };
    (gain, floor)
}

impl BackgroundModel for Mixture {
    fn learn(&mut self, plate: &RgbImage) -> Result<(), SilhouetteError> {
        validate_plate(plate)?;
        let scratch = Mask::new(plate.width(), plate.height());
        check_sizes(self.size, plate, &scratch)?;
        self.ensure_size(plate);
        let step = MixtureStep::new(&self.config, self.frames, true, self.noise_floor);
        self.plain_pass(plate, &step);
        self.frames += 1;
        Ok(())
    }

    fn apply(&mut self, image: &RgbImage, mask: &mut Mask) -> Result<(), SilhouetteError> {
        check_sizes(self.size, image, mask)?;
        self.ensure_size(image);
        if self.frames == 0 {
            let step = MixtureStep::new(&self.config, 0, true, self.noise_floor);
            self.plain_pass(image, &step);
            mask.clear();
            self.frames = 1;
            return Ok(());
        }
        if self.config.compensate_illumination || self.config.adaptive_noise_floor {
            self.estimate_light_and_noise(image);
        }
        let step = MixtureStep::new(&self.config, self.frames, false, self.noise_floor);
        let width = image.width();
        let raw = image.as_raw();
        let gain = self.gain;
        self.shadow_pixels = 0;
        self.slow_pixels = 0;
        self.plain_pixels = 0;
        self.int_pixels = 0;
        let mut px: [Lanes; 3] = [[f32x8::ZERO; VECS]; 3];
        let mut planes: Planes = [[i16x8::splat(0); VECS]; 3];
        let int_step = IntStep::new(&step, gain);
        for y in 0..image.height() {
            for j in 0..self.words_per_row {
                let x0 = j * LANES;
                let n = LANES.min(width - x0);
                let i0 = y * width + x0;
                let valid = if n == LANES { u64::MAX } else { (1u64 << n) - 1 };
                let b = y * self.words_per_row + j;
                let (hot, cold) = (&mut self.hot[b], &mut self.cold[b]);
                deinterleave_planes(&raw[3 * i0..], n, &mut planes);
                let done = if int_step.enabled { int_pass(&planes, hot, &int_step) & valid } else { 0 };
                self.int_pixels += done.count_ones() as usize;
                if done == valid {
                    mask.row_mut(y)[j] = 0;
                    continue;
                }
                planes_to_f32(&planes, &gain, &mut px);
                let slow = fast_pass(&px, hot, &step, done) & valid;
                let mut foreground = 0u64;
                if slow != 0 {
                    self.slow_pixels += slow.count_ones() as usize;
                    let (background, shadow) = classify_pass(&px, hot, cold, &step, slow);
                    self.shadow_pixels += (slow & shadow).count_ones() as usize;
                    let mut plain = slow & background;
                    self.plain_pixels += plain.count_ones() as usize;
                    // Plain foreground: candidate tracking only (absorption is rare).
                    let mut fg = slow & !background & !shadow;
                    foreground = fg;
                    while fg != 0 {
                        let l = fg.trailing_zeros() as usize;
                        fg &= fg - 1;
                        let p = [lane(&px[0], l), lane(&px[1], l), lane(&px[2], l)];
                        if update_candidate(
                            &mut cold.candidate[l],
                            &mut cold.candidate_frames[l],
                            &mut cold.candidate_stamp[l],
                            p,
                            &step,
                        ) {
                            let mut state = get_pixel(hot, cold, l);
                            state.absorb(&step);
                            put_pixel(hot, cold, l, &state);
                            self.plain_pixels += 1;
                        }
                    }
                    while plain != 0 {
                        let l = plain.trailing_zeros() as usize;
                        plain &= plain - 1;
                        let mut state = get_pixel(hot, cold, l);
                        let label = state.step([lane(&px[0], l), lane(&px[1], l), lane(&px[2], l)], &step);
                        put_pixel(hot, cold, l, &state);
                        match label {
                            Label::Foreground => foreground |= 1 << l,
                            Label::Shadow => self.shadow_pixels += 1,
                            Label::Background => {}
                        }
                    }
                }
                mask.row_mut(y)[j] = foreground;
            }
        }
        let mut access =
            BlockAccess { hot: &mut self.hot, cold: &mut self.cold, words_per_row: self.words_per_row };
        self.absorber.process(mask, &mut access, &step);
        self.frames += 1;
        Ok(())
    }

    fn reset(&mut self) {
        self.size = None;
        self.frames = 0;
        self.words_per_row = 0;
        self.hot.clear();
        self.cold.clear();
        self.gain = [1.0; 3];
        self.noise_floor = self.config.var_min;
        self.absorber.reset();
    }

    fn frames_learned(&self) -> u64 {
        self.frames
    }

    fn size(&self) -> Option<(usize, usize)> {
        self.size
    }
}

/// Channel planes as f32 lanes scaled by the gain (exactly `f32::from(level) · gain`).
#[inline(always)]
fn planes_to_f32(planes: &Planes, gain: &[f32; 3], px: &mut [Lanes; 3]) {
    for c in 0..3 {
        let g = f32x8::splat(gain[c]);
        for v in 0..VECS {
            px[c][v] = f32x8::from_i32x8(i32x8::from_i16x8(planes[c][v])) * g;
        }
    }
}

#[inline(always)]
fn clip_weights(w: f32x8) -> f32x8 {
    w.simd_lt(f32x8::ZERO).bitselect(f32x8::ZERO, w)
}

#[inline(always)]
fn clamp_vars(v: f32x8, lo: f32x8, hi: f32x8) -> f32x8 {
    v.simd_lt(lo).bitselect(lo, v.simd_gt(hi).bitselect(hi, v))
}

/// Lane masks of the bits of a byte.
const LANE_BITS: [i16; 8] = [1, 2, 4, 8, 16, 32, 64, 128];

/// Pass 0, integer, branch-free over 64 lanes (8 × i16x8, SSE2): the single-mode path
/// of [`IntStep`] with the same integer operations as `PixelMixture::single_mode_step`;
/// updates the lanes it applies to and returns their bits.
#[inline(always)]
fn int_pass(planes: &Planes, block: &mut Hot, s: &IntStep) -> u64 {
    let gain = s.gain_q14.map(u16x8::splat);
    let alpha = i16x8::splat(s.alpha_q16);
    let (floor, vmin, vmax) =
        (i16x8::splat(s.floor_q4), i16x8::splat(s.var_min_q4), i16x8::splat(s.var_max_q4));
    let (single, zero) = (i16x8::splat(SINGLE_MODE_WEIGHT_Q), i16x8::splat(0));
    let (limit, tg) = (i16x8::splat(INT_D2_LIMIT), f32x8::splat(s.tg_quarter));
    let lane_bits = i16x8::new(LANE_BITS);
    let mut done = 0u64;
    for v in 0..VECS {
        {
            let one_mode = block.weight[0][v].simd_eq(single)
                & block.weight[1][v].simd_eq(zero)
                & block.weight[2][v].simd_eq(zero);
            if one_mode.to_bitmask() == 0 {
                continue;
            }
            let mean = [block.mean0[0][v], block.mean0[1][v], block.mean0[2][v]];
            let var = block.variance0[v];
            let mut d = [zero; 3];
            let mut d2 = zero;
            for c in 0..3 {
                let high: u16x8 = planes[c][v].cast_unsigned() << 8;
                d[c] = high.mul_keep_high(gain[c]).cast_signed() - mean[c];
                let mut e = d[c].saturating_add(d[c]);
                e = e.saturating_add(e);
                e = e.saturating_add(e);
                d2 = d2.saturating_add(mul_round_v(e, e));
            }
            let floored = var.max(floor);
            let matched = f32x8::from_i32x8(i32x8::from_i16x8(d2))
                .simd_lt(tg * f32x8::from_i32x8(i32x8::from_i16x8(floored)));
            let bits = one_mode.to_bitmask() & d2.simd_lt(limit).to_bitmask() & matched.to_bitmask() & 0xFF;
            if bits == 0 {
                continue;
            }
            let take = (i16x8::splat(bits as i16) & lane_bits).simd_eq(lane_bits);
            for c in 0..3 {
                block.mean0[c][v] = take.bitselect(mean[c] + mul_round_v(alpha, d[c]), mean[c]);
            }
            let nv = (var + mul_round_v(alpha, (d2 << 2) - var)).max(vmin).min(vmax);
            block.variance0[v] = take.bitselect(nv, var);
            done |= u64::from(bits) << (8 * v);
        }
    }
    done
}

/// Pass 1, branch-free over 64 lanes (8 × f32x8): updates the lanes whose heaviest mode
/// matches, exactly as the plain step would, and returns the bits of the others.
#[inline(always)]
fn fast_pass(px: &[Lanes; 3], block: &mut Hot, s: &MixtureStep, done: u64) -> u64 {
    let (keep, prune, alpha) = (f32x8::splat(s.keep), f32x8::splat(s.prune), f32x8::splat(s.alpha));
    let (tg, var_min, var_max) = (f32x8::splat(s.tg), f32x8::splat(s.var_min), f32x8::splat(s.var_max));
    let floor = f32x8::splat(s.noise_floor);
    let one = f32x8::ONE;
    let (ws, vs, ms) = (f32x8::splat(WEIGHT_SCALE), f32x8::splat(VARIANCE_SCALE), f32x8::splat(MEAN_SCALE));
    let (iws, ivs, ims) = (
        f32x8::splat(1.0 / WEIGHT_SCALE),
        f32x8::splat(1.0 / VARIANCE_SCALE),
        f32x8::splat(1.0 / MEAN_SCALE),
    );
    let mut slow = 0u64;
    for v in 0..VECS {
        let done_bits = ((done >> (8 * v)) & 0xFF) as u32;
        if done_bits == 0xFF {
            continue;
        }
        let todo = f32x8::new(std::array::from_fn(|l| if done_bits >> l & 1 == 0 { 1.0 } else { 0.0 }))
            .simd_gt(f32x8::ZERO);
        let w0 = load_q(block.weight[0][v], iws);
        let w1 = load_q(block.weight[1][v], iws);
        let w2 = load_q(block.weight[2][v], iws);
        let v0 = load_q(block.variance0[v], ivs);
        let m0r = load_q(block.mean0[0][v], ims);
        let m0g = load_q(block.mean0[1][v], ims);
        let m0b = load_q(block.mean0[2][v], ims);
        let dr = px[0][v] - m0r;
        let dg = px[1][v] - m0g;
        let db = px[2][v] - m0b;
        let d2 = dr * dr + dg * dg + db * db;
        let fast = todo & w0.simd_gt(f32x8::ZERO) & d2.simd_lt(tg * v0.simd_gt(floor).bitselect(v0, floor));
        let a0 = clip_weights(keep * w0 + prune + alpha);
        let a1 = clip_weights(keep * w1 + prune);
        let a2 = clip_weights(keep * w2 + prune);
        let sum = a0 + a1 + a2;
        let inv = one / sum;
        let nw0 = a0 * inv;
        let rate = alpha / nw0;
        let nv = clamp_vars(v0 + rate * (d2 - v0), var_min, var_max);
        // Lanes left alone keep their stored values (a round trip is exact for them).
        block.weight[0][v] = store_q(fast.bitselect(nw0, w0), ws);
        block.weight[1][v] = store_q(fast.bitselect(a1 * inv, w1), ws);
        block.weight[2][v] = store_q(fast.bitselect(a2 * inv, w2), ws);
        block.mean0[0][v] = store_q(fast.bitselect(m0r + rate * dr, m0r), ms);
        block.mean0[1][v] = store_q(fast.bitselect(m0g + rate * dg, m0g), ms);
        block.mean0[2][v] = store_q(fast.bitselect(m0b + rate * db, m0b), ms);
        block.variance0[v] = store_q(fast.bitselect(nv, v0), vs);
        slow |= u64::from(!fast.to_bitmask() & !done_bits & 0xFF) << (8 * v);
    }
    slow
}

/// Pass 2, branch-free over the 8-lane groups holding slow lanes: the plain step's
/// background and shadow tests for every lane; returns (background, shadow) bits.
#[inline(always)]
fn classify_pass(px: &[Lanes; 3], hot: &Hot, cold: &Cold, s: &MixtureStep, slow: u64) -> (u64, u64) {
    let (tb, tau, ratio) = (f32x8::splat(s.tb), f32x8::splat(s.tau), f32x8::splat(s.background_ratio));
    let floor = f32x8::splat(s.noise_floor);
    let zero = f32x8::ZERO;
    let (iws, ivs, ims) = (
        f32x8::splat(1.0 / WEIGHT_SCALE),
        f32x8::splat(1.0 / VARIANCE_SCALE),
        f32x8::splat(1.0 / MEAN_SCALE),
    );
    let (mut background_bits, mut shadow_bits) = (0u64, 0u64);
    for v in 0..VECS {
        if (slow >> (8 * v)) & 0xFF == 0 {
            continue;
        }
        let (x0, x1, x2) = (px[0][v], px[1][v], px[2][v]);
        let norm2 = x0 * x0 + x1 * x1 + x2 * x2;
        let mut background = zero.simd_gt(zero);
        let mut shadow = background;
        let mut cumulative = zero;
        for k in 0..MAX_MODES {
            // Modes are sorted: when mode k is unused in all eight lanes, so are the rest
            // (and the plain loop stops there too); skip loading their cold fields.
            if k > 0 && hot.weight[k][v].simd_eq(i16x8::splat(0)).to_bitmask() == 0xFF {
                break;
            }
            let (mr, mg, mb, var) = if k == 0 {
                (
                    load_q(hot.mean0[0][v], ims),
                    load_q(hot.mean0[1][v], ims),
                    load_q(hot.mean0[2][v], ims),
                    load_q(hot.variance0[v], ivs),
                )
            } else {
                let m = &cold.mean[k - 1];
                (m[0][v], m[1][v], m[2][v], cold.variance[k - 1][v])
            };
            let w = load_q(hot.weight[k][v], iws);
            let var = var.simd_gt(floor).bitselect(var, floor);
            let dr = x0 - mr;
            let dg = x1 - mg;
            let db = x2 - mb;
            let d2 = dr * dr + dg * dg + db * db;
            // Modes are sorted and unused ones last, so "live and before T_B" is the
            // plain loop's condition.
            let candidate_mode = w.simd_gt(zero) & cumulative.simd_lt(ratio);
            background |= candidate_mode & d2.simd_lt(tb * var);
            let dot = x0 * mr + x1 * mg + x2 * mb;
            let den = mr * mr + mg * mg + mb * mb;
            shadow |= candidate_mode
                & den.simd_gt(zero)
                & dot.simd_le(den)
                & dot.simd_ge(tau * den)
                & ((norm2 * den - dot * dot) * den).simd_lt(tb * var * dot * dot);
            cumulative += w;
        }
        background_bits |= u64::from(background.to_bitmask() & 0xFF) << (8 * v);
        shadow_bits |= u64::from(shadow.to_bitmask() & 0xFF) << (8 * v);
    }
    if !s.detect_shadows {
        shadow_bits = 0;
    }
    (background_bits, shadow_bits & !background_bits)
}

pub mod reference {
    //! Plain per-pixel mixture model, array-of-structs: the reference for the fast passes.

    use super::{
        IntStep, Label, MixtureConfig, MixtureStep, PixelMixture, estimate_light_and_noise, initial_pixel,
        scaled,
    };
    use crate::absorb::{CandidateAccess, StaticAbsorber};
    use voxtrack_core::{Mask, RgbImage};

    /// The plain model: a `Vec<PixelMixture>` and a per-pixel loop.
    #[derive(Debug, Clone)]
    pub struct PlainMixture {
        config: MixtureConfig,
        frames: u64,
        gain: [f32; 3],
        noise_floor: f32,
        absorber: StaticAbsorber,
        /// Pixel states, row-major.
        pub pixels: Vec<PixelMixture>,
    }

    struct RowMajor<'a> {
        pixels: &'a mut [PixelMixture],
        width: usize,
    }

    impl CandidateAccess for RowMajor<'_> {
        fn candidate_frames(&self, x: usize, y: usize) -> u32 {
            self.pixels[y * self.width + x].candidate_frames
        }

        fn absorb(&mut self, x: usize, y: usize, s: &MixtureStep) {
            let p = &mut self.pixels[y * self.width + x];
            p.absorb(s);
            p.quantize_hot();
        }
    }

    impl PlainMixture {
        /// An empty model.
        pub fn new(config: MixtureConfig) -> Self {
            Self {
                config,
                frames: 0,
                gain: [1.0; 3],
                noise_floor: config.var_min,
                absorber: StaticAbsorber::default(),
                pixels: Vec::new(),
            }
        }

        /// The current illumination gain.
        pub fn gain(&self) -> [f32; 3] {
            self.gain
        }

        /// Learns a plate (every pixel background). Sizes are the caller's responsibility.
        pub fn learn(&mut self, plate: &RgbImage) {
            self.run(plate, true, None);
        }

        /// Classifies and updates; the first frame is learned as a plate (empty mask).
        pub fn apply(&mut self, image: &RgbImage, mask: &mut Mask) {
            mask.clear();
            let force = self.frames == 0;
            self.run(image, force, if force { None } else { Some(mask) });
        }

        fn run(&mut self, image: &RgbImage, force: bool, mut mask: Option<&mut Mask>) {
            if self.pixels.len() != image.width() * image.height() {
                self.pixels = vec![initial_pixel(); image.width() * image.height()];
            }
            let width = image.width();
            if !force && (self.config.compensate_illumination || self.config.adaptive_noise_floor) {
                let pixels = &self.pixels;
                let (gain, floor) =
                    estimate_light_and_noise(image, self.gain, self.noise_floor, &self.config, |x, y| {
                        let p = &pixels[y * width + x];
                        (p.weight[0], p.variance[0], p.mean[0])
                    });
                self.gain = gain;
                self.noise_floor = floor;
            }
            let step = MixtureStep::new(&self.config, self.frames, force, self.noise_floor);
            let int_step = IntStep::new(&step, self.gain);
            for (i, (p, px)) in self.pixels.iter_mut().zip(image.as_raw().chunks_exact(3)).enumerate() {
                let label = if p.single_mode_step(px, &int_step) {
                    Label::Background
                } else {
                    p.step(scaled(px, &self.gain), &step)
                };
                if let Some(mask) = mask.as_deref_mut() {
                    mask.set(i % width, i / width, label == Label::Foreground);
                }
            }
            if let Some(mask) = mask {
                self.absorber.process(mask, &mut RowMajor { pixels: &mut self.pixels, width }, &step);
            }
            self.frames += 1;
        }
    }
}
