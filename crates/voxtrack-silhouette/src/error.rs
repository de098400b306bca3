//! The crate's error type.

/// Everything that can go wrong in background subtraction, clean-up and scoring.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SilhouetteError {
    /// An image or mask with no pixels.
    #[error("empty image ({width}x{height}): nothing to learn or classify")]
    EmptyImage {
        /// Width in pixels.
        width: usize,
        /// Height in pixels.
        height: usize,
    },
    /// A frame whose size differs from the size the model learned.
    #[error(
        "frame is {actual_width}x{actual_height} but the model was learned at \
         {expected_width}x{expected_height}; call reset() to relearn at the new size"
    )]
    SizeChanged {
        /// Width the model holds.
        expected_width: usize,
        /// Height the model holds.
        expected_height: usize,
        /// Width of the frame given.
        actual_width: usize,
        /// Height of the frame given.
        actual_height: usize,
    },
    /// An output or truth mask whose size differs from the frame's.
    #[error("mask is {actual_width}x{actual_height} but the frame is {expected_width}x{expected_height}")]
    MaskSize {
        /// Width expected (the frame's).
        expected_width: usize,
        /// Height expected (the frame's).
        expected_height: usize,
        /// Width of the mask given.
        actual_width: usize,
        /// Height of the mask given.
        actual_height: usize,
    },
    /// The channel count of a raw stream changed between frames.
    #[error("frame has {actual} channels but the stream started with {expected}")]
    ChannelsChanged {
        /// Channels of the first frame.
        expected: usize,
        /// Channels of this frame.
        actual: usize,
    },
    /// A raw frame with a channel count that is not 1 (grey), 3 (RGB) or 4 (RGBA).
    #[error("unsupported channel count {channels} (expected 1, 3 or 4)")]
    UnsupportedChannels {
        /// Channels given.
        channels: usize,
    },
    /// A raw buffer whose length does not match its declared size.
    #[error("raw frame {width}x{height}x{channels} needs {expected} bytes, got {actual}")]
    BufferSize {
        /// Width in pixels.
        width: usize,
        /// Height in pixels.
        height: usize,
        /// Channels per pixel.
        channels: usize,
        /// Bytes expected.
        expected: usize,
        /// Bytes given.
        actual: usize,
    },
    /// A background plate that carries no usable information (all white or all black).
    #[error(
        "background plate rejected: {fraction_saturated:.3} of its pixels are {reason}; \
         the model was left unchanged and will learn from the first frames instead"
    )]
    DegeneratePlate {
        /// What is wrong (`"saturated white"`, `"black"`).
        reason: &'static str,
        /// Fraction of pixels in that state.
        fraction_saturated: f32,
    },
    /// The number of images, models or masks disagree.
    #[error("{what}: expected {expected} cameras, got {actual}")]
    CameraCount {
        /// Which collection disagrees (`"images"`, `"masks"`, `"names"`).
        what: &'static str,
        /// Number of cameras the extractor holds.
        expected: usize,
        /// Number given.
        actual: usize,
    },
    /// An error for one camera of a frame set.
    #[error("camera {camera}, frame {frame}: {source}")]
    Camera {
        /// Camera index in the frame set.
        camera: usize,
        /// Frame index of the frame set.
        frame: usize,
        /// The underlying error.
        source: Box<SilhouetteError>,
    },
    /// A configuration value outside its valid range.
    #[error("invalid configuration: {field} = {value} ({reason})")]
    InvalidConfig {
        /// Field name.
        field: &'static str,
        /// Value given.
        value: f64,
        /// The valid range or relation.
        reason: &'static str,
    },
}
