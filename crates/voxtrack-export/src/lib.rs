//! Skeleton motion out: BVH, JSON, CSV, TRC (OpenSim) and C3D writers.
//!
//! Work in progress (issue #7): the writers land here; nothing is exported yet.
