//! The crate's one error type.

use std::fmt;

/// Where in an input a problem was found: file, line (when the format gives one) and camera.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Location {
    /// The file (or `<string>` for text given directly).
    pub file: String,
    /// 1-based line, where known.
    pub line: Option<usize>,
    /// The camera's name (or its section / position when it has no name yet).
    pub camera: Option<String>,
}

impl Location {
    /// A location in `file`, no line, no camera.
    pub fn file(file: impl Into<String>) -> Self {
        Self { file: file.into(), line: None, camera: None }
    }

    /// The same location, in camera `camera`.
    pub fn with_camera(&self, camera: impl Into<String>) -> Self {
        Self { camera: Some(camera.into()), ..self.clone() }
    }

    /// The same location, at 1-based line `line`.
    pub fn with_line(&self, line: usize) -> Self {
        Self { line: Some(line), ..self.clone() }
    }
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
        }
        if let Some(camera) = &self.camera {
            write!(f, ", camera `{camera}`")?;
        }
        Ok(())
    }
}

/// Everything that can go wrong in this crate: reading or writing calibration files, and
/// triangulating (one error enum per crate, as the style guide asks).
#[derive(Debug, thiserror::Error)]
pub enum CameraError {
    /// The file could not be read or written.
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: String,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// The text is not valid TOML / XML / YAML (for example, a truncated file).
    #[error("{at}: syntax error: {message}")]
    Syntax {
        /// Where.
        at: Box<Location>,
        /// The parser's message.
        message: String,
    },
    /// [`crate::load_any`] could not tell which calibration format the file is in.
    #[error("{file}: not a calibration format voxtrack knows ({reason})")]
    UnknownFormat {
        /// The file.
        file: String,
        /// What was seen instead.
        reason: String,
    },
    /// A required field is absent.
    #[error("{at}: missing field `{field}`")]
    MissingField {
        /// Where.
        at: Box<Location>,
        /// The field's name in the file.
        field: String,
    },
    /// A field is present but its value is unusable (not a number, not finite, non-positive
    /// focal length, ...).
    #[error("{at}: field `{field}` = {value}: {reason}")]
    InvalidValue {
        /// Where.
        at: Box<Location>,
        /// The field's name in the file.
        field: String,
        /// The value as found (or as parsed).
        value: String,
        /// Why it is rejected.
        reason: String,
    },
    /// A vector or matrix field has the wrong number of elements.
    #[error("{at}: field `{field}` has {actual} values, expected {expected}")]
    WrongSize {
        /// Where.
        at: Box<Location>,
        /// The field's name in the file.
        field: String,
        /// What was expected (`"3x3"`, `"4 or 5"`).
        expected: String,
        /// How many values there were.
        actual: usize,
    },
    /// A rotation matrix is not orthonormal with determinant +1 within
    /// [`crate::calibration::ROTATION_TOLERANCE`].
    #[error(
        "{at}: field `{field}` is not a rotation: max |RᵀR − I| = {orthogonality_error:.3e}, \
         det R = {determinant} (tolerance {tolerance:e})"
    )]
    NotRotation {
        /// Where.
        at: Box<Location>,
        /// The field's name in the file.
        field: String,
        /// Largest absolute entry of RᵀR − I.
        orthogonality_error: f64,
        /// det R.
        determinant: f64,
        /// The tolerance applied to both.
        tolerance: f64,
    },
    /// The file uses a feature voxtrack does not model (fisheye lenses, rational distortion, a
    /// rotated Qualisys view).
    #[error("{at}: unsupported: {what}")]
    Unsupported {
        /// Where.
        at: Box<Location>,
        /// What is not supported.
        what: String,
    },
    /// Triangulation was given fewer than two observations from distinct cameras.
    #[error("triangulation needs observations from at least 2 distinct cameras, got {views}")]
    TooFewViews {
        /// Distinct cameras observed.
        views: usize,
    },
    /// An observation names a camera the rig does not have.
    #[error("observation {index} refers to camera {camera}, but the rig has {rig_len} cameras")]
    UnknownCamera {
        /// Position of the observation in the input.
        index: usize,
        /// The camera index given.
        camera: usize,
        /// Cameras in the rig.
        rig_len: usize,
    },
    /// An observation has a non-finite pixel or a weight that is not finite and positive.
    #[error("observation {index} (camera {camera}): pixel ({x}, {y}) weight {weight} is unusable")]
    InvalidObservation {
        /// Position of the observation in the input.
        index: usize,
        /// Its camera index.
        camera: usize,
        /// Pixel x.
        x: f64,
        /// Pixel y.
        y: f64,
        /// Its weight.
        weight: f64,
    },
    /// The rays do not determine a point (parallel rays, point at infinity or behind a camera).
    #[error("triangulation is degenerate: {reason}")]
    Degenerate {
        /// What went wrong.
        reason: String,
    },
}
