//! Surface voxels: full voxels with at least one empty 6-neighbour (thesis §4.2.2, "removal of
//! the internal voxels"). Outside the grid counts as empty.

use crate::{HullError, Occupancy};

/// Writes into `out` the voxels of `full` that have an empty 6-neighbour, 64 voxels per
/// word operation. `out` must have `full`'s resolution.
pub fn surface_voxels(full: &Occupancy, out: &mut Occupancy) -> Result<(), HullError> {
    let [_, ny, nz] = full.resolution();
    if out.resolution() != full.resolution() {
        return Err(HullError::OccupancySize { grid: full.resolution(), occupancy: out.resolution() });
    }
    let wpr = full.words_per_row();
    let words = full.words();
    let row = |j: usize, k: usize| -> &[u64] { &words[(k * ny + j) * wpr..(k * ny + j + 1) * wpr] };
    let zero = vec![0u64; wpr];
    let dst = out.words_mut();
    for k in 0..nz {
        for j in 0..ny {
            let here = row(j, k);
            let ym = if j > 0 { row(j - 1, k) } else { &zero };
            let yp = if j + 1 < ny { row(j + 1, k) } else { &zero };
            let zm = if k > 0 { row(j, k - 1) } else { &zero };
            let zp = if k + 1 < nz { row(j, k + 1) } else { &zero };
            let base = (k * ny + j) * wpr;
            for w in 0..wpr {
                let c = here[w];
                let prev = if w > 0 { here[w - 1] } else { 0 };
                let next = if w + 1 < wpr { here[w + 1] } else { 0 };
                // Bit i of `left` is voxel i − 1; bits past nx are zero, so the last voxel's right
                // neighbour reads as empty.
                let left = (c << 1) | (prev >> 63);
                let right = (c >> 1) | (next << 63);
                let interior = c & left & right & ym[w] & yp[w] & zm[w] & zp[w];
                dst[base + w] = c & !interior;
            }
        }
    }
    Ok(())
}

/// Plain reference for [`surface_voxels`]: one voxel at a time.
pub fn surface_voxels_reference(full: &Occupancy) -> Occupancy {
    let [nx, ny, nz] = full.resolution();
    let mut out = Occupancy::with_resolution(full.resolution());
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                if !full.get(i, j, k) {
                    continue;
                }
                let neighbour = |di: isize, dj: isize, dk: isize| {
                    let (a, b, c) = (i as isize + di, j as isize + dj, k as isize + dk);
                    a >= 0 && b >= 0 && c >= 0 && full.get(a as usize, b as usize, c as usize)
                };
                let all = neighbour(-1, 0, 0)
                    && neighbour(1, 0, 0)
                    && neighbour(0, -1, 0)
                    && neighbour(0, 1, 0)
                    && neighbour(0, 0, -1)
                    && neighbour(0, 0, 1);
                if !all {
                    out.set(i, j, k, true);
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn fast_surface_matches_reference(nx in 1usize..140, ny in 1usize..7, nz in 1usize..7,
                                          seed in any::<u64>(), density in 1u64..16) {
            let mut full = Occupancy::with_resolution([nx, ny, nz]);
            let mut s = seed;
            for k in 0..nz { for j in 0..ny { for i in 0..nx {
                s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                if (s >> 60) < density { full.set(i, j, k, true); }
            }}}
            let mut fast = Occupancy::with_resolution([nx, ny, nz]);
            surface_voxels(&full, &mut fast).unwrap();
            prop_assert_eq!(fast, surface_voxels_reference(&full));
        }
    }

    #[test]
    fn solid_cube_keeps_its_shell() {
        let mut full = Occupancy::with_resolution([70, 5, 5]);
        for k in 0..5 {
            for j in 0..5 {
                for i in 0..70 {
                    full.set(i, j, k, true);
                }
            }
        }
        let mut s = Occupancy::with_resolution([70, 5, 5]);
        surface_voxels(&full, &mut s).unwrap();
        assert_eq!(s.count_ones(), 70 * 25 - 68 * 9);
    }
}
