//! The crate's error type.

use std::path::PathBuf;

/// Everything that can go wrong while loading avatar data, configuring or writing a scene.
#[derive(Debug, thiserror::Error)]
pub enum SynthError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A JSON file did not parse as expected.
    #[error("{path}: invalid JSON: {source}")]
    Json {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: serde_json::Error,
    },
    /// A Wavefront OBJ line could not be parsed.
    #[error("{path}:{line}: {message}")]
    Obj {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What was wrong.
        message: String,
    },
    /// The avatar files parsed but disagree with each other or with what the skinning needs.
    #[error("avatar data in {path}: {message}")]
    Avatar {
        /// The avatar folder or file.
        path: PathBuf,
        /// What was wrong.
        message: String,
    },
    /// A configuration value is out of its valid range.
    #[error("invalid {field} = {value}: {reason}")]
    Config {
        /// The field name.
        field: &'static str,
        /// The value given, formatted.
        value: String,
        /// Why it was refused.
        reason: &'static str,
    },
    /// A frame index past the end of the clip.
    #[error("frame {frame} out of range: the scene has {count} frames")]
    FrameOutOfRange {
        /// The index asked for.
        frame: usize,
        /// Number of frames.
        count: usize,
    },
    /// The motion clip could not be evaluated.
    #[error("motion {source_name}: {message}")]
    Motion {
        /// The clip's name.
        source_name: String,
        /// The mocap crate's error, formatted.
        message: String,
    },
    /// An image could not be encoded or written.
    #[error("{path}: {source}")]
    Image {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: image::ImageError,
    },
    /// Writing a calibration or truth file failed in another crate.
    #[error("{path}: {message}")]
    Write {
        /// The file.
        path: PathBuf,
        /// The other crate's error, formatted.
        message: String,
    },
}
