//! Background subtraction and silhouette clean-up (thesis §2.2.2, §4.1).
//!
//! # Entry points
//! - [`BackgroundModel`]: `learn(&plate)`, `apply(&image, &mut mask)`, `reset()`; two
//!   models: [`RunningAverage`] (eq. 2.1 with a per-pixel k-sigma threshold) and
//!   [`Mixture`] (Stauffer–Grimson / Zivkovic mixture with shadow detection, selective
//!   update and absorption of newly static objects).
//! - [`Cleaner`] / [`cleanup`]: isolated pixels, closing, components, on bit-packed masks.
//! - [`SilhouetteExtractor`]: every camera of a [`FrameSet`](voxtrack_core::FrameSet) in
//!   parallel into pre-allocated masks.
//! - [`quality()`] / [`QualityAccumulator`] / [`QualityReport`]: precision, recall, F.
//! - [`plate_from_recording`]: a background plate from a recording in which the person is
//!   always in view (median over the samples in which each pixel is away from the person).
//! - [`bench`](mod@bench): timings for `voxtrack bench`; [`synthetic`]: a seeded test scene.
//!
//! # Conventions
//! - Images are 8-bit RGB, row-major, origin top-left ([`voxtrack_core::RgbImage`]); masks
//!   are [`voxtrack_core::Mask`], bit set = foreground (the person), shadow pixels clear.
//! - Model state is structure-of-arrays fixed point in blocks of 64 pixels (one mask
//!   word): the running average entirely in i16 (Q8.7 means, level² variance), the mixture
//!   in i16 for the fields every pixel touches (weights, heaviest mode) and f32 for the
//!   rest; colours in levels (0–255), variances in level² summed over the three channels
//!   (as OpenCV MOG2).
//! - Each model is single-threaded; parallelism is across cameras. The fast paths use
//!   SSE2 through `wide` (the x86-64 baseline; no `unsafe`, no runtime dispatch).
//! - Every fast path has a plain reference (`reference` modules, [`planes::deinterleave_plain`])
//!   and a property test that they agree bit for bit.
//! - Newly static objects are absorbed by component ([`absorb`]): a static component that
//!   is not the person joins the background after `absorb_static_frames` (default 20); the
//!   person, once seen moving, is not absorbed while they keep still.

//! # Bad input
//! Empty images, size changes mid-stream ([`SilhouetteError::SizeChanged`]; recover with
//! `reset()`), channel-count changes of raw streams ([`StreamGuard`],
//! [`SilhouetteError::ChannelsChanged`]) and all-white or all-black plates
//! ([`SilhouetteError::DegeneratePlate`]; the model then learns from the first frames) are
//! errors, never panics.
//!
//! ```
//! use voxtrack_core::{Mask, RgbImage};
//! use voxtrack_silhouette::{BackgroundModel, Mixture, MixtureConfig};
//!
//! let mut model = Mixture::new(MixtureConfig::default())?;
//! let plate = RgbImage::from_raw(2, 1, vec![100, 100, 100, 100, 100, 100])?;
//! model.learn(&plate)?;
//! let frame = RgbImage::from_raw(2, 1, vec![100, 100, 100, 250, 10, 10])?;
//! let mut mask = Mask::new(2, 1);
//! model.apply(&frame, &mut mask)?;
//! assert!(!mask.get(0, 0) && mask.get(1, 0));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

// Parallel arrays indexed by mode and channel read more clearly with an index.
#![allow(clippy::needless_range_loop)]

pub mod absorb;
pub mod bench;
pub mod cleanup;
mod error;
mod extractor;
pub mod mixture;
mod model;
pub mod planes;
pub mod quality;
pub mod recording_plate;
pub mod running_average;
pub mod synthetic;

pub use cleanup::{Cleaner, CleanupConfig, ComponentStats};
pub use error::SilhouetteError;
pub use extractor::SilhouetteExtractor;
pub use mixture::{Label, Mixture, MixtureConfig};
pub use model::{
    BLACK_LEVEL, BackgroundModel, DEGENERATE_PLATE_FRACTION, FrameFormat, SATURATED_LEVEL, StreamGuard,
    rgb_from_raw, validate_plate,
};
pub use quality::{CameraQuality, Quality, QualityAccumulator, QualityCounts, QualityReport, quality};
pub use recording_plate::{RecordingPlate, RecordingPlateConfig, plate_from_recording};
pub use running_average::{RunningAverage, RunningAverageConfig};
