//! The crate's one error type.

use std::path::PathBuf;

/// Everything that can go wrong learning, loading or running movement models.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MotionError {
    /// A file or directory could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The operating-system error.
        source: std::io::Error,
    },
    /// A motion clip could not be read.
    #[error("{path}: {source}")]
    Mocap {
        /// The clip.
        path: PathBuf,
        /// What the mocap reader said.
        source: Box<voxtrack_mocap::MocapError>,
    },
    /// A JSON file (model or label) could not be parsed or written.
    #[error("{path}: {what}: {message}")]
    Json {
        /// The file (`<memory>` for text handed over in memory).
        path: PathBuf,
        /// What was being read or written (`model file`, `label file`).
        what: &'static str,
        /// The serde_json message, with its line and column.
        message: String,
    },
    /// A label file names a class index that `content_label.txt` does not have.
    #[error("{path}: field `content` = {index} but {labels} has {count} labels")]
    LabelIndex {
        /// The JSON label file.
        path: PathBuf,
        /// The index read.
        index: u64,
        /// The label list used.
        labels: PathBuf,
        /// How many labels it has.
        count: usize,
    },
    /// A clip's class could be found neither in a JSON label nor in its file name.
    #[error("{path}: no class label (no JSON label and the name is not `<dataset>_<class>_<style>_<NNN>`)")]
    NoLabel {
        /// The clip.
        path: PathBuf,
    },
    /// A parameter is out of range.
    #[error("invalid {field}: {value} ({why})")]
    InvalidParameter {
        /// Which parameter (`fps`, `states`, `k`).
        field: &'static str,
        /// Its value, as text.
        value: String,
        /// What it must be.
        why: &'static str,
    },
    /// Learning got too little data.
    #[error("not enough data for {what}: {why}")]
    NotEnoughData {
        /// What was being learned (`class walk`, `k-means`).
        what: String,
        /// What was missing.
        why: String,
    },
    /// A model (loaded or built) is internally inconsistent.
    #[error("invalid model: {field}: {why}")]
    InvalidModel {
        /// The part of the model (`class walk: transition row 3`).
        field: String,
        /// What is wrong.
        why: String,
    },
    /// A model file has a format version this build does not read.
    #[error("{path}: model format version {found}, this build reads {expected}")]
    ModelVersion {
        /// The model file.
        path: PathBuf,
        /// Version in the file.
        found: u32,
        /// Version this build writes and reads.
        expected: u32,
    },
    /// A feature vector has the wrong length for the model.
    #[error("feature vector of length {found}, the model expects {expected}")]
    FeatureDimension {
        /// Length given.
        found: usize,
        /// Length the model was learned with.
        expected: usize,
    },
}
