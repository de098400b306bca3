//! The crate's one error type.

/// Errors of the export writers (and of the small C3D reader).
///
/// Every variant names the file (the path, or the name a writer was given for an in-memory
/// target) so a message says where it went wrong.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// Creating, writing, seeking or reading failed.
    #[error("{file}: {action}: {source}")]
    Io {
        /// The file.
        file: String,
        /// What was being done (`creating`, `writing frame 12`, …).
        action: String,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A number to be written is NaN or infinite.
    #[error("{file}: frame {frame}: {field} is not finite ({value})")]
    NonFinite {
        /// The file.
        file: String,
        /// Frame index (the sequence's frame number).
        frame: usize,
        /// Which value (`l_wrist.y`, `time_s`, `pose[7]`).
        field: String,
        /// The value.
        value: f64,
    },
    /// Frame indices must increase from one written frame to the next.
    #[error("{file}: frame index {index} does not come after the previous frame {previous}")]
    FrameOrder {
        /// The file.
        file: String,
        /// The rejected index.
        index: usize,
        /// The last written index.
        previous: usize,
    },
    /// The format cannot hold more frames.
    #[error("{file}: {format} holds at most {max} frames; frame {index} was not written")]
    TooManyFrames {
        /// The file.
        file: String,
        /// `C3D`, …
        format: &'static str,
        /// Largest frame count.
        max: usize,
        /// The index of the rejected frame.
        index: usize,
    },
    /// A setting is out of range (a frame rate that is not positive, …).
    #[error("{file}: {field} = {value}: {requirement}")]
    InvalidSetting {
        /// The file.
        file: String,
        /// The setting.
        field: &'static str,
        /// Its value, as text.
        value: String,
        /// What it must be.
        requirement: &'static str,
    },
    /// The body model cannot be written as a BVH hierarchy.
    #[error("{file}: skeleton cannot be written as BVH: {reason}")]
    UnsupportedSkeleton {
        /// The file.
        file: String,
        /// Why.
        reason: String,
    },
    /// A pose vector does not fit the skeleton.
    #[error("{file}: frame {frame}: pose has {got} values, the skeleton {expected} DOFs")]
    PoseLength {
        /// The file.
        file: String,
        /// Frame index.
        frame: usize,
        /// Values given.
        got: usize,
        /// DOFs of the skeleton.
        expected: usize,
    },
    /// The tracker's skeleton changed to one with a different DOF tree mid-run.
    #[error("{file}: frame {frame}: skeleton changed shape ({reason}); BVH keeps one hierarchy")]
    SkeletonChanged {
        /// The file.
        file: String,
        /// Frame index.
        frame: usize,
        /// What differs.
        reason: String,
    },
    /// A written file did not read back (from [`crate::check_outputs`]).
    #[error("{file}: does not read back: {message}")]
    Reread {
        /// The file.
        file: String,
        /// What the reader said.
        message: String,
    },
    /// A C3D file could not be parsed.
    #[error("{file}: byte {offset}: {what}")]
    C3dRead {
        /// The file.
        file: String,
        /// Byte offset where the problem is.
        offset: usize,
        /// What is wrong.
        what: String,
    },
}

impl ExportError {
    /// An [`ExportError::Io`] with context.
    pub fn io(file: &str, action: impl Into<String>, source: std::io::Error) -> Self {
        Self::Io { file: file.to_string(), action: action.into(), source }
    }
}
