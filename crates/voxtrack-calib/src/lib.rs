//! Camera calibration from checkerboards (issue #10).
//!
//! Work in progress: the detector and solvers land here; nothing is exported yet.
