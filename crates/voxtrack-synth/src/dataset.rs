//! Dataset directories on disk.

/// Placeholder.
pub struct DatasetSummary;
/// Placeholder.
pub fn write_dataset() {}
/// Placeholder.
pub fn write_dataset_from_track() {}
