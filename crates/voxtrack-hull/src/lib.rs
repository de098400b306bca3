//! Voxel visual hull: carving, surface voxels, mesh export.
