//! Plain conversions from voxtrack's types to what rerun logs (no rerun types: tested without
//! the feature).

use nalgebra::{Point2, Point3};
use voxtrack::camera::Camera;
use voxtrack::core::{JointPositions, Mask};
use voxtrack::hull::{Occupancy, VoxelGrid};
use voxtrack::overlay::CANONICAL_BONES;

/// Number of bones drawn between canonical joints.
pub const BONE_COUNT: usize = CANONICAL_BONES.len();

/// Offset from our pixel coordinates (centres at integers) to rerun's (centres at +0.5).
const RERUN_PIXEL_OFFSET: f64 = 0.5;

/// Bits in one mask word.
const WORD_BITS: usize = 64;

/// Unpacks a bit-packed mask into one byte per pixel (0 or 1, row-major), reusing `out`.
pub fn mask_to_classes(mask: &Mask, out: &mut Vec<u8>) {
    let (width, height) = (mask.width(), mask.height());
    out.clear();
    out.resize(width * height, 0);
    if width == 0 {
        return;
    }
    for (y, row_out) in out.chunks_exact_mut(width).enumerate().take(height) {
        for (chunk, &word) in row_out.chunks_mut(WORD_BITS).zip(mask.row(y)) {
            if word == 0 {
                continue; // already zero
            }
            if word == u64::MAX {
                chunk.fill(1);
                continue;
            }
            for (bit, value) in chunk.iter_mut().enumerate() {
                *value = ((word >> bit) & 1) as u8;
            }
        }
    }
}

/// Plain reference of [`mask_to_classes`]: one [`Mask::get`] per pixel.
pub fn mask_to_classes_reference(mask: &Mask) -> Vec<u8> {
    let mut out = Vec::with_capacity(mask.width() * mask.height());
    for y in 0..mask.height() {
        for x in 0..mask.width() {
            out.push(u8::from(mask.get(x, y)));
        }
    }
    out
}

/// The pinhole matrix (image_from_camera) in rerun's column-major layout and pixel convention
/// (centres at +0.5).
pub fn image_from_camera_columns(camera: &Camera) -> [[f32; 3]; 3] {
    let k = &camera.intrinsics;
    [
        [k.fx_px as f32, 0.0, 0.0],
        [k.skew_px as f32, k.fy_px as f32, 0.0],
        [(k.cx_px + RERUN_PIXEL_OFFSET) as f32, (k.cy_px + RERUN_PIXEL_OFFSET) as f32, 1.0],
    ]
}

/// The camera's pose in the world (world_from_camera) as a translation (metres) and a
/// rotation quaternion `[x, y, z, w]`.
pub fn world_from_camera_parts(camera: &Camera) -> ([f32; 3], [f32; 4]) {
    let world_from_camera = camera.world_from_camera();
    let t = world_from_camera.translation.vector;
    let q = world_from_camera.rotation.quaternion().coords; // [i, j, k, w]
    ([t.x as f32, t.y as f32, t.z as f32], [q.x as f32, q.y as f32, q.z as f32, q.w as f32])
}

/// A pixel in our convention moved to rerun's.
pub fn pixel_to_rerun(pixel: &Point2<f64>) -> [f32; 2] {
    [(pixel.x + RERUN_PIXEL_OFFSET) as f32, (pixel.y + RERUN_PIXEL_OFFSET) as f32]
}

/// The bones as 2-point segments in world metres (`f32`), in [`CANONICAL_BONES`] order;
/// bones with a non-finite end are left out.
pub fn bone_segments(joints: &JointPositions) -> Vec<[[f32; 3]; 2]> {
    CANONICAL_BONES
        .iter()
        .map(|&(a, b)| [point_f32(&joints.get(a)), point_f32(&joints.get(b))])
        .filter(|s| s.iter().flatten().all(|v| v.is_finite()))
        .collect()
}

/// A point as `f32` metres.
pub(crate) fn point_f32(p: &Point3<f64>) -> [f32; 3] {
    [p.x as f32, p.y as f32, p.z as f32]
}

/// Centres of the occupied voxels (world metres), evenly subsampled to at most `max`
/// (`max == 0`: none).
pub fn voxel_centres(grid: &VoxelGrid, occupancy: &Occupancy, max: usize) -> Vec<Point3<f64>> {
    if max == 0 {
        return Vec::new();
    }
    let count = occupancy.count_ones();
    let stride = count.div_ceil(max).max(1);
    occupancy.iter().step_by(stride).map(|[i, j, k]| grid.centre(i, j, k)).collect()
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use nalgebra::{Point3, Vector3};
    use proptest::prelude::*;
    use voxtrack::camera::Intrinsics;

    proptest! {
        #[test]
        fn mask_unpacking_matches_reference(width in 0usize..200, height in 0usize..6, seed in any::<u64>(), density in 0u8..4) {
            let mut state = seed | 1;
            let mask = Mask::from_fn(width, height, |_, _| {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                // density 0: empty, 3: full, else random (exercises the all-0 / all-1 word paths)
                match density { 0 => false, 3 => true, _ => state % 3 != 0 }
            });
            let mut fast = vec![7u8; 3];
            mask_to_classes(&mask, &mut fast);
            prop_assert_eq!(fast, mask_to_classes_reference(&mask));
        }
    }

    fn camera() -> Camera {
        Camera::look_at(
            "c",
            640,
            480,
            Intrinsics { fx_px: 500.0, fy_px: 510.0, cx_px: 319.5, cy_px: 239.5, skew_px: 0.0 },
            &Point3::new(3.0, -2.0, 1.5),
            &Point3::new(0.0, 0.0, 1.0),
            &Vector3::z(),
        )
        .unwrap()
    }

    /// Projecting with the logged transform and pinhole lands where our camera projects
    /// (plus rerun's half-pixel offset).
    #[test]
    fn logged_pose_and_pinhole_reproduce_the_projection() {
        let cam = camera();
        let (t, q) = world_from_camera_parts(&cam);
        let k = image_from_camera_columns(&cam);
        let rotation = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            f64::from(q[3]),
            f64::from(q[0]),
            f64::from(q[1]),
            f64::from(q[2]),
        ));
        let translation = Vector3::new(f64::from(t[0]), f64::from(t[1]), f64::from(t[2]));
        for p in [Point3::new(0.0, 0.0, 1.0), Point3::new(0.4, 0.3, 1.8), Point3::new(-0.5, 0.2, 0.1)] {
            let ours = cam.project(&p).unwrap();
            let in_camera = rotation.inverse() * (p.coords - translation);
            let u = f64::from(k[0][0]) * in_camera.x / in_camera.z
                + f64::from(k[1][0]) * in_camera.y / in_camera.z
                + f64::from(k[2][0]);
            let v = f64::from(k[1][1]) * in_camera.y / in_camera.z + f64::from(k[2][1]);
            let expected = pixel_to_rerun(&ours);
            assert!((u - f64::from(expected[0])).abs() < 1e-3, "{u} vs {expected:?}");
            assert!((v - f64::from(expected[1])).abs() < 1e-3, "{v} vs {expected:?}");
        }
    }

    #[test]
    fn bones_skip_non_finite_joints() {
        let mut joints = JointPositions::zeros();
        assert_eq!(bone_segments(&joints).len(), BONE_COUNT);
        joints.set(voxtrack::core::CanonicalJoint::Head, Point3::new(f64::NAN, 0.0, 0.0));
        assert_eq!(bone_segments(&joints).len(), BONE_COUNT - 1);
    }

    #[test]
    fn voxel_centres_are_capped() {
        let grid = VoxelGrid::default_workspace(16).unwrap();
        let mut occupancy = Occupancy::new(&grid);
        for i in 0..10 {
            occupancy.set(i, 3, 4, true);
        }
        assert_eq!(voxel_centres(&grid, &occupancy, 100).len(), 10);
        assert_eq!(voxel_centres(&grid, &occupancy, 5).len(), 5);
        assert_eq!(voxel_centres(&grid, &occupancy, 3).len(), 3);
        assert!(voxel_centres(&grid, &occupancy, 0).is_empty());
        assert_eq!(voxel_centres(&grid, &occupancy, 100)[0], grid.centre(0, 3, 4));
    }
}
