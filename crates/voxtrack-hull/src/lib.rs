//! Voxel visual hull (thesis §2.2.3 and §4.2): carving silhouettes into a bit-packed voxel
//! grid, surface voxels, mesh export and previews.
//!
//! # Entry points
//! - [`VoxelGrid`] (a world box in metres cut into voxels) and [`Occupancy`] (1 bit per voxel).
//! - [`carve_reference`]: every voxel centre projected into every camera with
//!   [`voxtrack_camera::Camera::project`] — plain, slow, the definition of the result.
//! - [`OctreeCarver`]: the fast path. Octree subdivision over per-camera summed-area tables,
//!   rayon over z-slabs; `carve(&masks, &mut occupancy)` allocates nothing.
//! - [`LutCarver`]: the pixel lookup-table variant (one table entry per voxel per camera).
//! - [`ViewPolicy`]: the k-of-n rule for voxels seen by only some cameras.
//! - [`OctreeCarver::carve_active`] / [`carve_reference_active`]: carving with some cameras
//!   excluded for one frame (a failed camera: it sees no voxel, so the policy counts only the
//!   others).
//! - [`surface_voxels`], [`largest_component`], [`Mesh::from_occupancy`] (marching
//!   tetrahedra) with [`Mesh::write_ply`], [`write_preview_png`].
//! - [`dataset`]: loading a multi-view silhouette set and writing hull outputs (for the
//!   `voxtrack hull` command); [`mod@bench`]: timings on seeded synthetic scenes (for
//!   `voxtrack bench`); [`synth`]: the synthetic body, rig and masks those use.
//! - [`rigs`]: camera layouts a user could build ([`rigs::RigPreset`], with the measured
//!   four-camera recommendation) and [`rigs::rig_from_placements`].
//! - [`clean_mask`] ([`MaskCleanup`]): silhouette clean-up before carving given silhouettes.
//! - [`voxelize_mesh`]: ground truth from a closed triangle mesh (non-zero winding number).
//! - [`consistency`]: how far the other views are from confirming a silhouette pixel
//!   (calibration and segmentation checks on real data).
//!
//! # Conventions
//! - World frame: right-handed, metres, z up. Camera frame: OpenCV (x right, y down, z forward).
//! - Pixels: origin top-left, pixel centres at integer coordinates; a point at pixel position
//!   `p` lies in pixel `floor(p + 0.5)`, and is in the image when
//!   [`voxtrack_camera::Camera::contains`] says so.
//! - Voxel `(i, j, k)` is indexed x, y, z; occupancy is packed 64 voxels per `u64` along x,
//!   rows ordered by (k, j). Iteration over set voxels is in that (sorted) order.
//! - A voxel is decided by its **centre** only (thesis §4.2.1: one voxel projects to one pixel).
//!   A camera *sees* a voxel when the centre projects inside its image (in front of it); the
//!   voxel is kept when [`ViewPolicy::keeps`] the numbers of seeing cameras whose silhouette
//!   does / does not contain that pixel.
//! - Geometry in `f64`; mesh vertices in `f32`.
//!
//! # Fast == reference
//! The octree classifies a node (a box of voxels) by a pixel rectangle that provably contains
//! the pixel of every voxel centre in it, then decides leaves (≤ 4 × 4 × 4) by projecting each
//! centre (where the leaf's rectangle lies unclipped in the image and in front of the camera,
//! every centre is seen, so the visibility test is skipped). The rectangle is, without
//! distortion, a box around the pixel of the node's centre bounded through the node's minimum
//! depth (2 divisions, see `octree.rs`); with distortion,
//! the boundary of the undistorted normalized rectangle of the 8 corners, sampled and padded
//! by a second-derivative bound of the distortion inside the disk where it is a local
//! diffeomorphism (see `project.rs`; nodes outside that disk are subdivided down to
//! leaves). So the octree is exact, with one caveat: the fast projection uses a rotation
//! matrix (and `K` premultiplied) where [`voxtrack_camera::Camera::project`] uses a
//! quaternion, so a voxel centre whose projection lies within ~1e-9 px of a pixel boundary
//! could land in the neighbouring pixel. The property test (`tests/carve.rs`) allows a
//! difference only at voxels within 1e-6 px of a pixel boundary in some camera; in 1000 + 600
//! random cases (random rigs with and without distortion, grids, masks, policies) there was
//! no difference at all.
//!
#![doc = include_str!("../README.md")]

mod cleanup;
mod grid;
mod lut;
mod mesh;
mod octree;
mod pbm;
mod preview;
mod project;
mod reference;
mod sat;
mod surface;
mod voxelize;

pub mod bench;
pub mod consistency;
pub mod dataset;
pub mod rigs;
pub mod synth;

pub use cleanup::{MaskCleanup, clean_mask};
pub use grid::{DEFAULT_WORKSPACE_HEIGHT_M, DEFAULT_WORKSPACE_XY_M, Occupancy, VoxelGrid};
pub use lut::LutCarver;
pub use mesh::{Mesh, largest_component, largest_component_reference};
pub use octree::{LEAF_EDGE, MAX_CAMERAS, OctreeCarver, TOP_EDGE, carve_octree};
pub use pbm::{PbmForeground, read_pbm_mask};
pub use preview::{preview_image, write_preview_png};
pub use reference::{
    DEFAULT_MAX_MISSES, DEFAULT_MIN_VIEWS, ViewPolicy, carve_reference, carve_reference_active,
};
pub use surface::{surface_voxels, surface_voxels_reference};
pub use voxelize::{voxelize_mesh, voxelize_mesh_reference};

use std::path::PathBuf;

/// Everything that can go wrong in this crate.
#[derive(Debug, thiserror::Error)]
pub enum HullError {
    /// A grid with an empty box or zero resolution.
    #[error("invalid voxel grid on axis {axis}: {reason}")]
    InvalidGrid {
        /// 0 = x, 1 = y, 2 = z.
        axis: usize,
        /// What is wrong.
        reason: String,
    },
    /// The number of active-camera flags is not the number of cameras.
    #[error("{flags} active-camera flags for {cameras} cameras")]
    ActiveCount {
        /// Cameras in the rig.
        cameras: usize,
        /// Flags given.
        flags: usize,
    },
    /// The number of masks is not the number of cameras.
    #[error("{masks} masks for {cameras} cameras")]
    MaskCount {
        /// Cameras in the rig.
        cameras: usize,
        /// Masks given.
        masks: usize,
    },
    /// A mask is not its camera's image size.
    #[error("mask for camera {camera} is {actual:?}, camera image is {expected:?}")]
    MaskSize {
        /// Camera index in the rig.
        camera: usize,
        /// (width, height) of the camera.
        expected: (usize, usize),
        /// (width, height) of the mask.
        actual: (usize, usize),
    },
    /// The output occupancy does not match the grid.
    #[error("occupancy resolution {occupancy:?} does not match grid {grid:?}")]
    OccupancySize {
        /// The grid's resolution.
        grid: [usize; 3],
        /// The occupancy's resolution.
        occupancy: [usize; 3],
    },
    /// More cameras than the fast carver supports.
    #[error("{cameras} cameras; the octree carver handles at most {max}")]
    TooManyCameras {
        /// Cameras in the rig.
        cameras: usize,
        /// The limit, [`MAX_CAMERAS`].
        max: usize,
    },
    /// An image too large for 32-bit lookup-table entries.
    #[error("camera {camera} image {width}x{height} is too large for the lookup table")]
    ImageTooLarge {
        /// Camera index.
        camera: usize,
        /// Width, pixels.
        width: u32,
        /// Height, pixels.
        height: u32,
    },
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A malformed PBM file.
    #[error("{path}: bad PBM: {reason}")]
    Pbm {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A malformed or unusable calibration.
    #[error("{path}: bad calibration: {reason}")]
    Calibration {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// An image could not be encoded or decoded.
    #[error("{path}: image: {reason}")]
    Image {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// No voxel survived the search for the subject ([`dataset::fit_workspace`]).
    #[error(
        "no subject found: carving {cameras} silhouettes (each voxel inside at least {min_views}) left nothing"
    )]
    NoSubject {
        /// Cameras in the rig.
        cameras: usize,
        /// The search policy's minimum number of silhouettes.
        min_views: usize,
    },
    /// A rayon thread pool could not be built.
    #[error("thread pool of {threads}: {reason}")]
    ThreadPool {
        /// Threads asked for.
        threads: usize,
        /// The pool builder's message.
        reason: String,
    },
    /// A dataset folder with missing or inconsistent parts.
    #[error("{path}: {reason}")]
    Dataset {
        /// The dataset folder or file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
}
