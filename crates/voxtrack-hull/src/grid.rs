//! The voxel grid (a box of the world cut into equal voxels) and bit-packed occupancy.

use nalgebra::{Point3, Vector3};

use crate::HullError;

/// An axis-aligned box of the world (metres, z up) cut into `resolution` voxels per axis.
///
/// Voxel `(i, j, k)` spans `min_m + (i, j, k) * voxel_size_m` to `min_m + (i + 1, j + 1, k + 1) *
/// voxel_size_m`; its centre is half a voxel further. Voxels may be non-cubic when the box's
/// aspect ratio differs from the resolution's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VoxelGrid {
    min_m: Point3<f64>,
    max_m: Point3<f64>,
    resolution: [usize; 3],
    voxel_size_m: Vector3<f64>,
}

impl VoxelGrid {
    /// A grid over the box `[min_m, max_m]` with `resolution` voxels along x, y and z.
    ///
    /// Fails when the box is empty or not finite, or a resolution is zero.
    pub fn new(min_m: Point3<f64>, max_m: Point3<f64>, resolution: [usize; 3]) -> Result<Self, HullError> {
        for axis in 0..3 {
            let extent = max_m[axis] - min_m[axis];
            if !(extent.is_finite() && extent > 0.0) {
                return Err(HullError::InvalidGrid {
                    axis,
                    reason: format!("box extent {extent} m is not positive and finite"),
                });
            }
            if resolution[axis] == 0 {
                return Err(HullError::InvalidGrid { axis, reason: "resolution is zero".into() });
            }
        }
        let voxel_size_m = Vector3::new(
            (max_m.x - min_m.x) / resolution[0] as f64,
            (max_m.y - min_m.y) / resolution[1] as f64,
            (max_m.z - min_m.z) / resolution[2] as f64,
        );
        Ok(Self { min_m, max_m, resolution, voxel_size_m })
    }

    /// The default workspace of the design: 2.5 × 2.5 × 2.2 m, centred on the origin in x and y,
    /// floor at z = 0, with `resolution` voxels along every axis.
    pub fn default_workspace(resolution: usize) -> Result<Self, HullError> {
        Self::new(
            Point3::new(-DEFAULT_WORKSPACE_XY_M / 2.0, -DEFAULT_WORKSPACE_XY_M / 2.0, 0.0),
            Point3::new(
                DEFAULT_WORKSPACE_XY_M / 2.0,
                DEFAULT_WORKSPACE_XY_M / 2.0,
                DEFAULT_WORKSPACE_HEIGHT_M,
            ),
            [resolution; 3],
        )
    }

    /// The box's lower corner, metres.
    pub fn min_m(&self) -> Point3<f64> {
        self.min_m
    }

    /// The box's upper corner, metres.
    pub fn max_m(&self) -> Point3<f64> {
        self.max_m
    }

    /// Voxels along x, y, z.
    pub fn resolution(&self) -> [usize; 3] {
        self.resolution
    }

    /// Edge lengths of one voxel, metres.
    pub fn voxel_size_m(&self) -> Vector3<f64> {
        self.voxel_size_m
    }

    /// Number of voxels.
    pub fn voxel_count(&self) -> usize {
        self.resolution.iter().product()
    }

    /// The centre of voxel `(i, j, k)` in world coordinates (indices need not be in range).
    #[inline]
    pub fn centre(&self, i: usize, j: usize, k: usize) -> Point3<f64> {
        Point3::new(
            self.min_m.x + (i as f64 + 0.5) * self.voxel_size_m.x,
            self.min_m.y + (j as f64 + 0.5) * self.voxel_size_m.y,
            self.min_m.z + (k as f64 + 0.5) * self.voxel_size_m.z,
        )
    }

    /// The voxel containing `point_m`, if it is inside the box.
    pub fn voxel_of(&self, point_m: &Point3<f64>) -> Option<[usize; 3]> {
        let mut out = [0; 3];
        for axis in 0..3 {
            let f = (point_m[axis] - self.min_m[axis]) / self.voxel_size_m[axis];
            if !(f >= 0.0 && f < self.resolution[axis] as f64) {
                return None;
            }
            out[axis] = f as usize;
        }
        Some(out)
    }
}

/// Width and depth of the default workspace, metres (design: 2.5 × 2.5 × 2.2 m).
pub const DEFAULT_WORKSPACE_XY_M: f64 = 2.5;
/// Height of the default workspace, metres.
pub const DEFAULT_WORKSPACE_HEIGHT_M: f64 = 2.2;

/// Bit-packed voxel occupancy: 64 voxels per `u64` along x, each x-row starting on a word.
///
/// Bit `i % 64` of word `(k * ny + j) * words_per_row + i / 64` is voxel `(i, j, k)`; bits past
/// `nx` in the last word of a row are always zero.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Occupancy {
    resolution: [usize; 3],
    words_per_row: usize,
    words: Vec<u64>,
}

impl Occupancy {
    /// All-empty occupancy for `grid`.
    pub fn new(grid: &VoxelGrid) -> Self {
        Self::with_resolution(grid.resolution())
    }

    /// All-empty occupancy with this many voxels along x, y, z.
    pub fn with_resolution(resolution: [usize; 3]) -> Self {
        let words_per_row = resolution[0].div_ceil(64);
        Self { resolution, words_per_row, words: vec![0; words_per_row * resolution[1] * resolution[2]] }
    }

    /// Voxels along x, y, z.
    pub fn resolution(&self) -> [usize; 3] {
        self.resolution
    }

    /// Words per x-row.
    pub fn words_per_row(&self) -> usize {
        self.words_per_row
    }

    /// The packed words, rows ordered by (k, j).
    pub fn words(&self) -> &[u64] {
        &self.words
    }

    /// The packed words, mutable. Callers must keep bits past `nx` zero.
    pub fn words_mut(&mut self) -> &mut [u64] {
        &mut self.words
    }

    /// The words of x-row `(j, k)`.
    pub fn row(&self, j: usize, k: usize) -> &[u64] {
        let start = (k * self.resolution[1] + j) * self.words_per_row;
        &self.words[start..start + self.words_per_row]
    }

    /// Whether voxel `(i, j, k)` is full; `false` outside the grid.
    #[inline]
    pub fn get(&self, i: usize, j: usize, k: usize) -> bool {
        let [nx, ny, nz] = self.resolution;
        if i >= nx || j >= ny || k >= nz {
            return false;
        }
        (self.words[(k * ny + j) * self.words_per_row + i / 64] >> (i % 64)) & 1 == 1
    }

    /// Sets or clears voxel `(i, j, k)`; ignored outside the grid.
    #[inline]
    pub fn set(&mut self, i: usize, j: usize, k: usize, value: bool) {
        let [nx, ny, nz] = self.resolution;
        if i >= nx || j >= ny || k >= nz {
            return;
        }
        let word = &mut self.words[(k * ny + j) * self.words_per_row + i / 64];
        let bit = 1u64 << (i % 64);
        if value {
            *word |= bit;
        } else {
            *word &= !bit;
        }
    }

    /// Empties every voxel.
    pub fn clear(&mut self) {
        self.words.fill(0);
    }

    /// Number of full voxels.
    pub fn count_ones(&self) -> usize {
        self.words.iter().map(|w| w.count_ones() as usize).sum()
    }

    /// Number of voxels full in both `self` and `other` (which must have the same resolution;
    /// otherwise 0).
    pub fn count_and(&self, other: &Occupancy) -> usize {
        if self.resolution != other.resolution {
            return 0;
        }
        self.words.iter().zip(&other.words).map(|(a, b)| (a & b).count_ones() as usize).sum()
    }

    /// Intersection over union with `other` (1 when both are empty; 0 on resolution mismatch).
    pub fn iou(&self, other: &Occupancy) -> f64 {
        if self.resolution != other.resolution {
            return 0.0;
        }
        let (inter, union) = self.words.iter().zip(&other.words).fold((0usize, 0usize), |(i, u), (a, b)| {
            (i + (a & b).count_ones() as usize, u + (a | b).count_ones() as usize)
        });
        if union == 0 { 1.0 } else { inter as f64 / union as f64 }
    }

    /// Whether every voxel full in `self` is full in `other`.
    pub fn is_subset_of(&self, other: &Occupancy) -> bool {
        self.resolution == other.resolution && self.words.iter().zip(&other.words).all(|(a, b)| a & !b == 0)
    }

    /// The full voxels as `[i, j, k]`, sorted by (k, j, i) (memory order).
    pub fn iter(&self) -> impl Iterator<Item = [usize; 3]> + '_ {
        let [_, ny, _] = self.resolution;
        let wpr = self.words_per_row;
        self.words.iter().enumerate().flat_map(move |(w, &word)| {
            let row = w / wpr;
            let (j, k) = (row % ny, row / ny);
            let base = (w % wpr) * 64;
            BitIter(word).map(move |b| [base + b, j, k])
        })
    }

    /// Sets voxels `i0..i1` of x-row `(j, k)` in a slab of words that starts at row 0 of
    /// z-layer `k0` (used by the carvers, which own disjoint z-slabs).
    #[inline]
    pub(crate) fn fill_row_range(slab: &mut [u64], wpr: usize, row: usize, i0: usize, i1: usize) {
        let words = &mut slab[row * wpr..(row + 1) * wpr];
        let mut i = i0;
        while i < i1 {
            let w = i / 64;
            let lo = i % 64;
            let hi = (i1 - w * 64).min(64);
            let mask = if hi - lo == 64 { u64::MAX } else { ((1u64 << (hi - lo)) - 1) << lo };
            words[w] |= mask;
            i = w * 64 + hi;
        }
    }
}

/// Iterates the set bits of a word, lowest first.
struct BitIter(u64);

impl Iterator for BitIter {
    type Item = usize;
    #[inline]
    fn next(&mut self) -> Option<usize> {
        if self.0 == 0 {
            return None;
        }
        let b = self.0.trailing_zeros() as usize;
        self.0 &= self.0 - 1;
        Some(b)
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn set_get_iter_agree(nx in 1usize..140, ny in 1usize..5, nz in 1usize..5, seed in any::<u64>()) {
            let mut occ = Occupancy::with_resolution([nx, ny, nz]);
            let mut plain = vec![false; nx * ny * nz];
            let mut s = seed;
            for (idx, p) in plain.iter_mut().enumerate() {
                s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                if s >> 62 == 0 {
                    *p = true;
                    occ.set(idx % nx, (idx / nx) % ny, idx / (nx * ny), true);
                }
            }
            let listed: Vec<[usize; 3]> = occ.iter().collect();
            let expected: Vec<[usize; 3]> = plain.iter().enumerate().filter(|(_, p)| **p)
                .map(|(idx, _)| [idx % nx, (idx / nx) % ny, idx / (nx * ny)]).collect();
            prop_assert_eq!(listed, expected);
            prop_assert_eq!(occ.count_ones(), plain.iter().filter(|p| **p).count());
        }

        #[test]
        fn fill_row_range_matches_set(nx in 1usize..200, a in 0usize..200, b in 0usize..200) {
            let (i0, i1) = (a.min(b).min(nx), a.max(b).min(nx));
            let mut occ = Occupancy::with_resolution([nx, 1, 1]);
            let wpr = occ.words_per_row();
            Occupancy::fill_row_range(occ.words_mut(), wpr, 0, i0, i1);
            let mut plain = Occupancy::with_resolution([nx, 1, 1]);
            for i in i0..i1 { plain.set(i, 0, 0, true); }
            prop_assert_eq!(occ, plain);
        }
    }

    #[test]
    fn centre_and_voxel_of_round_trip() {
        let grid = VoxelGrid::default_workspace(10).unwrap();
        let c = grid.centre(3, 4, 5);
        assert_eq!(grid.voxel_of(&c), Some([3, 4, 5]));
        assert!(grid.voxel_of(&Point3::new(0.0, 0.0, -0.1)).is_none());
        assert!(VoxelGrid::new(Point3::origin(), Point3::origin(), [1, 1, 1]).is_err());
    }
}
