//! Live 3D view and recordings through rerun (feature `rerun`).
//!
//! Work in progress (issue #7): the recorder lands here; nothing is logged yet.
