//! The view policy and the plain reference carving (one projection per voxel per camera).

use nalgebra::Point2;
use voxtrack_camera::{Camera, CameraRig};
use voxtrack_core::Mask;

use crate::{HullError, Occupancy, VoxelGrid};

/// Default [`ViewPolicy::min_views`]: a voxel must fall inside at least this many silhouettes.
pub const DEFAULT_MIN_VIEWS: usize = 2;
/// Default [`ViewPolicy::max_misses`]: no camera that sees a voxel may disagree.
pub const DEFAULT_MAX_MISSES: usize = 0;

/// Which voxels survive carving: the k-of-n rule for voxels that only some cameras see.
///
/// A camera *sees* a voxel when the voxel centre projects inside its image; it *hits* when that
/// pixel is in its silhouette and *misses* otherwise. A voxel is kept when
/// `hits >= min_views` and `misses <= max_misses`. The default (`2`, `0`) is "inside every
/// silhouette that sees it, and seen by at least two cameras"; `max_misses = 1` tolerates one
/// bad silhouette (k = n − 1 of the seeing cameras).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ViewPolicy {
    /// Minimum number of silhouettes the voxel centre must fall inside.
    pub min_views: usize,
    /// Maximum number of seeing cameras whose silhouette may not contain the voxel centre.
    pub max_misses: usize,
}

impl Default for ViewPolicy {
    fn default() -> Self {
        Self { min_views: DEFAULT_MIN_VIEWS, max_misses: DEFAULT_MAX_MISSES }
    }
}

impl ViewPolicy {
    /// Whether a voxel with these counts is kept.
    #[inline]
    pub fn keeps(&self, hits: usize, misses: usize) -> bool {
        hits >= self.min_views && misses <= self.max_misses
    }
}

/// The pixel (column, row) that contains a projected point: pixel centres are at integer
/// coordinates, so pixel `x` spans `[x − 0.5, x + 0.5)`. `None` outside an image of `size`
/// pixels — the same
/// test as [`Camera::contains`].
#[inline]
pub(crate) fn pixel_of(pixel: f64, size: f64) -> Option<u32> {
    let p = pixel + 0.5;
    // For p ≥ 0 truncation is floor (and avoids a libm call); NaN fails the test.
    if p >= 0.0 && p < size { Some(p as u32) } else { None }
}

/// Offset that makes [`floor_i64`] a truncation of a positive number.
const FLOOR_OFFSET: f64 = (1u64 << 31) as f64;

/// `floor(x)` for `x ≥ −2³¹`, without a libm call. Below that it returns `ceil(x)`, which is
/// still below −2³¹ + 1: far outside any image, which is all the footprint code needs.
#[inline(always)]
pub(crate) fn floor_i64(x: f64) -> i64 {
    (x + FLOOR_OFFSET) as i64 - FLOOR_OFFSET as i64
}

/// The visibility of one voxel centre in one camera, by the plain camera model.
fn observe(camera: &Camera, mask: &Mask, centre: &nalgebra::Point3<f64>) -> Observation {
    let Some(p) = camera.project(centre) else { return Observation::Unseen };
    if !camera.contains(&Point2::new(p.x, p.y)) {
        return Observation::Unseen;
    }
    match (pixel_of(p.x, f64::from(camera.width)), pixel_of(p.y, f64::from(camera.height))) {
        (Some(x), Some(y)) if mask.get(x as usize, y as usize) => Observation::Hit,
        (Some(_), Some(_)) => Observation::Miss,
        _ => Observation::Unseen,
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Observation {
    Unseen,
    Hit,
    Miss,
}

/// Checks that there is one mask per camera, each of its camera's size.
pub(crate) fn check_masks(rig: &CameraRig, masks: &[Mask]) -> Result<(), HullError> {
    if masks.len() != rig.len() {
        return Err(HullError::MaskCount { cameras: rig.len(), masks: masks.len() });
    }
    for (index, (camera, mask)) in rig.cameras.iter().zip(masks).enumerate() {
        if mask.width() != camera.width as usize || mask.height() != camera.height as usize {
            return Err(HullError::MaskSize {
                camera: index,
                expected: (camera.width as usize, camera.height as usize),
                actual: (mask.width(), mask.height()),
            });
        }
    }
    Ok(())
}

/// Reference carving: projects every voxel centre into every camera with
/// [`Camera::project`] (distortion included) and keeps it by `policy`. Plain and slow; the
/// fast carvers are tested against it.
pub fn carve_reference(
    grid: &VoxelGrid,
    rig: &CameraRig,
    masks: &[Mask],
    policy: ViewPolicy,
    out: &mut Occupancy,
) -> Result<(), HullError> {
    carve_reference_active(grid, rig, masks, &vec![true; masks.len()], policy, out)
}

/// As [`carve_reference`], with only the cameras whose `active` flag is set (one per camera,
/// rig order): an inactive camera sees no voxel, so `policy` counts only the active ones.
pub fn carve_reference_active(
    grid: &VoxelGrid,
    rig: &CameraRig,
    masks: &[Mask],
    active: &[bool],
    policy: ViewPolicy,
    out: &mut Occupancy,
) -> Result<(), HullError> {
    check_masks(rig, masks)?;
    if active.len() != masks.len() {
        return Err(HullError::ActiveCount { cameras: masks.len(), flags: active.len() });
    }
    if out.resolution() != grid.resolution() {
        return Err(HullError::OccupancySize { grid: grid.resolution(), occupancy: out.resolution() });
    }
    out.clear();
    let [nx, ny, nz] = grid.resolution();
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let centre = grid.centre(i, j, k);
                let (mut hits, mut misses) = (0, 0);
                for ((camera, mask), _) in rig.cameras.iter().zip(masks).zip(active).filter(|(_, a)| **a) {
                    match observe(camera, mask, &centre) {
                        Observation::Hit => hits += 1,
                        Observation::Miss => misses += 1,
                        Observation::Unseen => {}
                    }
                }
                if policy.keeps(hits, misses) {
                    out.set(i, j, k, true);
                }
            }
        }
    }
    Ok(())
}
