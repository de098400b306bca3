//! The crate's one error type.

use std::path::PathBuf;

/// Everything that can go wrong reading, building or evaluating motion data.
///
/// `file` is the path the text came from, or `"<string>"` (or the name given to a
/// `*_named` constructor) for text handed over in memory. `line` is 1-based.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MocapError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating-system error.
        source: std::io::Error,
    },
    /// A token other than the one the BVH grammar needs here.
    #[error("{file}:{line}: expected {expected}, found {found:?}")]
    BvhUnexpected {
        /// Source file.
        file: String,
        /// 1-based line.
        line: usize,
        /// What the grammar needed.
        expected: &'static str,
        /// What was there.
        found: String,
    },
    /// The text ended inside the hierarchy or the motion header.
    #[error("{file}:{line}: unexpected end of file, expected {expected}")]
    BvhUnexpectedEof {
        /// Source file.
        file: String,
        /// Last line of the file.
        line: usize,
        /// What the grammar needed.
        expected: &'static str,
    },
    /// A number that does not parse.
    #[error("{file}:{line}: {field}: {value:?} is not a number")]
    BvhBadNumber {
        /// Source file.
        file: String,
        /// 1-based line.
        line: usize,
        /// Which field (`OFFSET of LeftKnee`, `frame 3, LeftKnee Zrotation`, `Frames`).
        field: String,
        /// The text that failed to parse.
        value: String,
    },
    /// A number that parses but is NaN or infinite.
    #[error("{file}:{line}: {field}: {value:?} is not finite")]
    BvhNonFinite {
        /// Source file.
        file: String,
        /// 1-based line.
        line: usize,
        /// Which field.
        field: String,
        /// The text as written.
        value: String,
    },
    /// A `CHANNELS` entry that is none of `X/Y/Z` + `position/rotation`.
    #[error("{file}:{line}: unknown channel {value:?} in joint {joint}")]
    BvhUnknownChannel {
        /// Source file.
        file: String,
        /// 1-based line.
        line: usize,
        /// Joint whose `CHANNELS` line it is.
        joint: String,
        /// The unknown name.
        value: String,
    },
    /// A motion line with more or fewer values than the hierarchy has channels.
    #[error("{file}:{line}: frame {frame} has {found} values, the hierarchy declares {expected} channels")]
    BvhChannelCount {
        /// Source file.
        file: String,
        /// 1-based line.
        line: usize,
        /// 0-based frame index.
        frame: usize,
        /// Channels declared by the hierarchy.
        expected: usize,
        /// Values on the line.
        found: usize,
    },
    /// The motion block has fewer frame lines than `Frames:` declares.
    #[error("{file}:{line}: motion block truncated: header declares {declared} frames, found {found}")]
    BvhTruncated {
        /// Source file.
        file: String,
        /// Last line of the file.
        line: usize,
        /// `Frames:` value.
        declared: usize,
        /// Complete frame lines found.
        found: usize,
    },
    /// Non-empty lines after the last declared frame.
    #[error("{file}:{line}: extra motion data after the {declared} frames the header declares: {value:?}")]
    BvhExtraData {
        /// Source file.
        file: String,
        /// 1-based line of the first extra line.
        line: usize,
        /// `Frames:` value.
        declared: usize,
        /// Start of the extra line.
        value: String,
    },
    /// A header value that parses but is out of range (`Frame Time: 0`).
    #[error("{file}:{line}: {field} must be {requirement}, found {value:?}")]
    BvhOutOfRange {
        /// Source file.
        file: String,
        /// 1-based line.
        line: usize,
        /// Which field.
        field: &'static str,
        /// What it must be.
        requirement: &'static str,
        /// The value as written.
        value: String,
    },
    /// A skeleton or channel array given to [`crate::Motion::new`] that does not hold together.
    #[error("invalid motion {source_name}: {what}")]
    InvalidMotion {
        /// Name of the motion (file or caller-given name).
        source_name: String,
        /// What is wrong.
        what: String,
    },
    /// A frame index past the end of a motion.
    #[error("frame {frame} out of range: {source_name} has {frame_count} frames")]
    FrameOutOfRange {
        /// Name of the motion.
        source_name: String,
        /// Requested frame.
        frame: usize,
        /// Frames in the motion.
        frame_count: usize,
    },
    /// The skeleton has no mapping onto the canonical joints.
    #[error("{source_name}: no canonical joint mapping for this skeleton ({why})")]
    NoCanonicalMap {
        /// Name of the motion.
        source_name: String,
        /// Which joint is missing or why no table applies.
        why: String,
    },
    /// A track file that is not valid JSON.
    #[error("{file}:{line}:{column}: invalid JSON: {message}")]
    TrackJson {
        /// Source file.
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// serde_json's message.
        message: String,
    },
    /// A track file field that is missing, of the wrong type or out of range.
    #[error("{file}: {}field {field:?}: {message} (found {value})", frame.map(|f| format!("frame {f}: ")).unwrap_or_default())]
    TrackField {
        /// Source file.
        file: String,
        /// Position in the `frames` array, where the problem is inside one.
        frame: Option<usize>,
        /// JSON path of the field (`format`, `frames[3].positions[2][1]`).
        field: String,
        /// What is wrong.
        message: String,
        /// The value found (JSON text, or `missing`).
        value: String,
    },
    /// Two evaluation inputs that cannot be compared.
    #[error("cannot evaluate {track} against {truth}: {what}")]
    Eval {
        /// Truth track's name.
        truth: String,
        /// Evaluated track's name.
        track: String,
        /// Why.
        what: String,
    },
}
