//! The [`BackgroundModel`] trait, plate validation and raw-frame input checks.

use crate::SilhouetteError;
use voxtrack_core::{Mask, RgbImage};

/// A per-pixel model of one fixed camera's background.
///
/// Life cycle: [`learn`](Self::learn) zero or more background plates, then call
/// [`apply`](Self::apply) once per frame: it classifies the frame into `mask` (bit set =
/// foreground) and updates the model. Without plates the first frame given to `apply` is
/// learned as the background (its mask comes back empty) and the next frames refine it
/// with a faster learning rate that decays to the configured one (`max(alpha, 1/(n+1))`).
///
/// A frame whose size differs from the learned size is an error
/// ([`SilhouetteError::SizeChanged`]) and leaves the model unchanged; call
/// [`reset`](Self::reset) to relearn at the new size.
pub trait BackgroundModel: Send {
    /// Adds a background plate (an image of the empty scene) to the model.
    ///
    /// A plate that is empty, or (almost) all white or all black, is rejected with an error
    /// and the model is left unchanged.
    fn learn(&mut self, plate: &RgbImage) -> Result<(), SilhouetteError>;

    /// Classifies `image` into `mask` (foreground bits set) and updates the model.
    ///
    /// `mask` must have the image's size.
    fn apply(&mut self, image: &RgbImage, mask: &mut Mask) -> Result<(), SilhouetteError>;

    /// Forgets everything learned (size included).
    fn reset(&mut self);

    /// Number of plates and frames learned since the last reset.
    fn frames_learned(&self) -> u64;

    /// The learned frame size `(width, height)`, or `None` before the first plate or frame.
    fn size(&self) -> Option<(usize, usize)>;
}

/// A channel value at or above which a pixel counts as saturated white.
pub const SATURATED_LEVEL: u8 = 250;
/// A channel value at or below which a pixel counts as black.
pub const BLACK_LEVEL: u8 = 5;
/// A plate with more than this fraction of saturated (or black) pixels is rejected.
pub const DEGENERATE_PLATE_FRACTION: f32 = 0.98;

/// Checks that a background plate can be learned: not empty, not (almost) all white, not
/// (almost) all black.
pub fn validate_plate(plate: &RgbImage) -> Result<(), SilhouetteError> {
    let pixels = plate.width() * plate.height();
    if pixels == 0 {
        return Err(SilhouetteError::EmptyImage { width: plate.width(), height: plate.height() });
    }
    let mut white = 0usize;
    let mut black = 0usize;
    for px in plate.as_raw().chunks_exact(3) {
        white += usize::from(px.iter().all(|&c| c >= SATURATED_LEVEL));
        black += usize::from(px.iter().all(|&c| c <= BLACK_LEVEL));
    }
    let white_fraction = white as f32 / pixels as f32;
    let black_fraction = black as f32 / pixels as f32;
    if white_fraction > DEGENERATE_PLATE_FRACTION {
        return Err(SilhouetteError::DegeneratePlate {
            reason: "saturated white",
            fraction_saturated: white_fraction,
        });
    }
    if black_fraction > DEGENERATE_PLATE_FRACTION {
        return Err(SilhouetteError::DegeneratePlate { reason: "black", fraction_saturated: black_fraction });
    }
    Ok(())
}

/// Checks that an image is not empty and matches the learned size, and that the mask has
/// the image's size.
pub(crate) fn check_sizes(
    learned: Option<(usize, usize)>,
    image: &RgbImage,
    mask: &Mask,
) -> Result<(), SilhouetteError> {
    let (width, height) = (image.width(), image.height());
    if width == 0 || height == 0 {
        return Err(SilhouetteError::EmptyImage { width, height });
    }
    if let Some((expected_width, expected_height)) = learned
        && (expected_width, expected_height) != (width, height)
    {
        return Err(SilhouetteError::SizeChanged {
            expected_width,
            expected_height,
            actual_width: width,
            actual_height: height,
        });
    }
    if (mask.width(), mask.height()) != (width, height) {
        return Err(SilhouetteError::MaskSize {
            expected_width: width,
            expected_height: height,
            actual_width: mask.width(),
            actual_height: mask.height(),
        });
    }
    Ok(())
}

/// Size and channel count of a raw (not yet RGB) frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameFormat {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Bytes per pixel: 1 (grey), 3 (RGB) or 4 (RGBA).
    pub channels: usize,
}

/// Remembers the format of the first raw frame of a stream and rejects frames that differ.
///
/// Recovery after an error: [`StreamGuard::reset`] and reset the model, then go on.
#[derive(Debug, Clone, Default)]
pub struct StreamGuard {
    format: Option<FrameFormat>,
}

impl StreamGuard {
    /// A guard that has seen no frame yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Forgets the stream's format.
    pub fn reset(&mut self) {
        self.format = None;
    }

    /// The format of the stream's first frame, if any.
    pub fn format(&self) -> Option<FrameFormat> {
        self.format
    }

    /// Checks `format` against the stream's first frame (and records it on the first call).
    pub fn check(&mut self, format: FrameFormat) -> Result<(), SilhouetteError> {
        match self.format {
            None => {
                self.format = Some(format);
                Ok(())
            }
            Some(first) if first.channels != format.channels => {
                Err(SilhouetteError::ChannelsChanged { expected: first.channels, actual: format.channels })
            }
            Some(first) if (first.width, first.height) != (format.width, format.height) => {
                Err(SilhouetteError::SizeChanged {
                    expected_width: first.width,
                    expected_height: first.height,
                    actual_width: format.width,
                    actual_height: format.height,
                })
            }
            Some(_) => Ok(()),
        }
    }
}

/// Converts a raw grey, RGB or RGBA buffer into `out` (reused when it already has the size).
///
/// Grey is replicated to three channels; alpha is dropped.
pub fn rgb_from_raw(format: FrameFormat, data: &[u8], out: &mut RgbImage) -> Result<(), SilhouetteError> {
    let FrameFormat { width, height, channels } = format;
    if !matches!(channels, 1 | 3 | 4) {
        return Err(SilhouetteError::UnsupportedChannels { channels });
    }
    let expected = width * height * channels;
    if data.len() != expected {
        return Err(SilhouetteError::BufferSize { width, height, channels, expected, actual: data.len() });
    }
    if (out.width(), out.height()) != (width, height) {
        *out = RgbImage::new(width, height);
    }
    let dst = out.as_raw_mut();
    match channels {
        3 => dst.copy_from_slice(data),
        1 => {
            for (d, &g) in dst.chunks_exact_mut(3).zip(data) {
                d.fill(g);
            }
        }
        _ => {
            for (d, s) in dst.chunks_exact_mut(3).zip(data.chunks_exact(4)) {
                d.copy_from_slice(&s[..3]);
            }
        }
    }
    Ok(())
}
