//! Ground truth for a triangle mesh: the voxels whose centre lies inside a closed surface.
//!
//! "Inside" is a non-zero winding number, so a skinned body whose limbs pass into each other
//! (two closed sheets overlapping) is still solid where they overlap — parity would make the
//! overlap hollow.
//!
//! - [`voxelize_mesh`]: one vertical ray per voxel column. Each triangle is tested against the
//!   columns under its xy bounding box; a crossing carries the sign of the triangle's facing
//!   (`+1` where the surface is entered going up, i.e. its normal points down), and a voxel
//!   is inside when the signed crossings below its centre sum to non-zero. Edge functions are
//!   evaluated with each edge's endpoints in a canonical order (the lower vertex index first),
//!   so two triangles sharing an edge give the same value with opposite signs, and a column
//!   exactly on that edge is counted by exactly one of them (`0` counts as the side of the
//!   canonical orientation). A column through a vertex exactly is not handled (measure zero;
//!   f32 vertices and grid centres never met in tests).
//! - [`voxelize_mesh_reference`]: the generalized winding number (sum of the triangles' solid
//!   angles over 4π, Van Oosterom & Strackee) at every voxel centre; slow, obviously right.

use nalgebra::{Point3, Vector3};

use crate::{Occupancy, VoxelGrid};

/// Winding numbers at or above this (in absolute value) count as inside for the reference;
/// a closed surface gives integers, so anything between 0 and 1 is rounding.
const WINDING_INSIDE: f64 = 0.5;

/// Voxels of `grid` whose centre is inside the closed triangle mesh (non-zero winding number).
/// `triangles` index `positions`; indices out of range and degenerate triangles are skipped.
/// The mesh's orientation does not matter (either way gives the same inside).
pub fn voxelize_mesh(grid: &VoxelGrid, positions: &[Point3<f32>], triangles: &[[u32; 3]]) -> Occupancy {
    let [nx, ny, nz] = grid.resolution();
    let lo = grid.min_m();
    let s = grid.voxel_size_m();
    // Crossings: (column index, z, sign).
    let mut crossings: Vec<(usize, f64, i32)> = Vec::new();
    let vertex = |i: u32| positions.get(i as usize).map(|p| p.cast::<f64>());
    for t in triangles {
        let (Some(a), Some(b), Some(c)) = (vertex(t[0]), vertex(t[1]), vertex(t[2])) else {
            continue;
        };
        let area2 = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
        if area2 == 0.0 {
            continue; // vertical or degenerate: no column crosses its interior
        }
        let x_min = a.x.min(b.x).min(c.x);
        let x_max = a.x.max(b.x).max(c.x);
        let y_min = a.y.min(b.y).min(c.y);
        let y_max = a.y.max(b.y).max(c.y);
        // Columns i with centre lo.x + (i + 0.5) s.x in [x_min, x_max].
        let first = |v: f64, o: f64, step: f64| ((v - o) / step - 0.5).ceil().max(0.0);
        let last = |v: f64, o: f64, step: f64, n: usize| ((v - o) / step - 0.5).floor().min(n as f64 - 1.0);
        let (i0, i1) = (first(x_min, lo.x, s.x), last(x_max, lo.x, s.x, nx));
        let (j0, j1) = (first(y_min, lo.y, s.y), last(y_max, lo.y, s.y, ny));
        if i0 > i1 || j0 > j1 {
            continue;
        }
        let (i0, i1, j0, j1) = (i0 as usize, i1 as usize, j0 as usize, j1 as usize);
        // Triangle facing up (counter-clockwise seen from +z) → leaving the solid going up.
        let sign = if area2 > 0.0 { -1 } else { 1 };
        let edges = [(t[0], t[1], a, b), (t[1], t[2], b, c), (t[2], t[0], c, a)];
        for j in j0..=j1 {
            let y = lo.y + (j as f64 + 0.5) * s.y;
            for i in i0..=i1 {
                let x = lo.x + (i as f64 + 0.5) * s.x;
                let mut w = [0.0; 3];
                let mut inside = true;
                for (e, &(ia, ib, pa, pb)) in edges.iter().enumerate() {
                    // Canonical order: the same edge in the neighbouring triangle gives the
                    // same number; `flip` restores this triangle's orientation.
                    let (p, q, flip) = if ia < ib { (pa, pb, 1.0) } else { (pb, pa, -1.0) };
                    let raw = (q.x - p.x) * (y - p.y) - (q.y - p.y) * (x - p.x);
                    // On the edge: belongs to the canonical edge's left side.
                    let oriented = if raw == 0.0 { flip } else { raw * flip };
                    // Inside when every edge has the triangle's own orientation.
                    if oriented * area2 < 0.0 {
                        inside = false;
                        break;
                    }
                    w[e] = raw * flip;
                }
                if !inside {
                    continue;
                }
                // Barycentric weights from the edge functions: w[e] is opposite vertex e + 2.
                let sum = w[0] + w[1] + w[2];
                if sum == 0.0 {
                    continue;
                }
                let z = (w[1] * a.z + w[2] * b.z + w[0] * c.z) / sum;
                crossings.push((j * nx + i, z, sign));
            }
        }
    }
    crossings.sort_by(|p, q| p.0.cmp(&q.0).then(p.1.total_cmp(&q.1)));
    let mut occ = Occupancy::new(grid);
    let mut start = 0;
    while start < crossings.len() {
        let column = crossings[start].0;
        let mut end = start;
        while end < crossings.len() && crossings[end].0 == column {
            end += 1;
        }
        let (i, j) = (column % nx, column / nx);
        let mut winding = 0;
        let mut next = start;
        for k in 0..nz {
            let z = lo.z + (k as f64 + 0.5) * s.z;
            while next < end && crossings[next].1 < z {
                winding += crossings[next].2;
                next += 1;
            }
            if winding != 0 {
                occ.set(i, j, k, true);
            }
        }
        start = end;
    }
    occ
}

/// Solid angle of triangle `abc` seen from the origin (Van Oosterom & Strackee), signed by
/// the triangle's orientation.
fn solid_angle(a: Vector3<f64>, b: Vector3<f64>, c: Vector3<f64>) -> f64 {
    let (la, lb, lc) = (a.norm(), b.norm(), c.norm());
    let numerator = a.dot(&b.cross(&c));
    let denominator = la * lb * lc + a.dot(&b) * lc + b.dot(&c) * la + c.dot(&a) * lb;
    2.0 * numerator.atan2(denominator)
}

/// As [`voxelize_mesh`], by the generalized winding number at every voxel centre
/// (O(voxels × triangles): for tests on small meshes).
pub fn voxelize_mesh_reference(
    grid: &VoxelGrid,
    positions: &[Point3<f32>],
    triangles: &[[u32; 3]],
) -> Occupancy {
    let [nx, ny, nz] = grid.resolution();
    let mut occ = Occupancy::new(grid);
    let vertex = |i: u32| positions.get(i as usize).map(|p| p.cast::<f64>());
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let c = grid.centre(i, j, k);
                let mut total = 0.0;
                for t in triangles {
                    if let (Some(a), Some(b), Some(d)) = (vertex(t[0]), vertex(t[1]), vertex(t[2])) {
                        total += solid_angle(a - c, b - c, d - c);
                    }
                }
                if (total / (4.0 * std::f64::consts::PI)).abs() >= WINDING_INSIDE {
                    occ.set(i, j, k, true);
                }
            }
        }
    }
    occ
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use nalgebra::{Rotation3, Vector3};
    use proptest::prelude::*;

    /// A box mesh (12 triangles, counter-clockwise from outside), appended to the buffers.
    fn push_box(
        centre: Point3<f64>,
        half: Vector3<f64>,
        rotation: Rotation3<f64>,
        positions: &mut Vec<Point3<f32>>,
        triangles: &mut Vec<[u32; 3]>,
    ) {
        let base = positions.len() as u32;
        for c in 0..8 {
            let sx = if c & 1 == 0 { -1.0 } else { 1.0 };
            let sy = if c & 2 == 0 { -1.0 } else { 1.0 };
            let sz = if c & 4 == 0 { -1.0 } else { 1.0 };
            let p = centre + rotation * Vector3::new(sx * half.x, sy * half.y, sz * half.z);
            positions.push(p.cast::<f32>());
        }
        // Faces as quads of corner indices, counter-clockwise seen from outside.
        let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
        for q in quads {
            triangles.push([base + q[0], base + q[1], base + q[2]]);
            triangles.push([base + q[0], base + q[2], base + q[3]]);
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]
        /// Unions of up to three overlapping rotated boxes: the column method, the winding
        /// number and the analytic inside test agree (away from the surface by 1e-6 m).
        #[test]
        fn column_voxelization_matches_winding_number(
            boxes in proptest::collection::vec(
                ((-0.3f64..0.3, -0.3f64..0.3, -0.3f64..0.3), (0.05f64..0.4, 0.05f64..0.4, 0.05f64..0.4),
                 (-3.2f64..3.2, -3.2f64..3.2, -3.2f64..3.2)), 1..4),
            flip in any::<bool>(),
        ) {
            let grid = VoxelGrid::new(Point3::new(-0.5, -0.5, -0.5), Point3::new(0.5, 0.5, 0.5), [13, 11, 12]).unwrap();
            let (mut positions, mut triangles) = (Vec::new(), Vec::new());
            let mut solids = Vec::new();
            for ((cx, cy, cz), (hx, hy, hz), (r, p, y)) in boxes {
                let centre = Point3::new(cx, cy, cz);
                let half = Vector3::new(hx, hy, hz);
                let rotation = Rotation3::from_euler_angles(r, p, y);
                push_box(centre, half, rotation, &mut positions, &mut triangles);
                solids.push((centre, half, rotation));
            }
            if flip {
                for t in &mut triangles {
                    t.swap(1, 2);
                }
            }
            let fast = voxelize_mesh(&grid, &positions, &triangles);
            let slow = voxelize_mesh_reference(&grid, &positions, &triangles);
            let [nx, ny, nz] = grid.resolution();
            for k in 0..nz {
                for j in 0..ny {
                    for i in 0..nx {
                        let c = grid.centre(i, j, k);
                        // Signed distance-like margin to the nearest box face (f32 vertices).
                        let mut inside = false;
                        let mut margin = f64::INFINITY;
                        for (centre, half, rotation) in &solids {
                            let l = rotation.inverse() * (c - centre);
                            let d = (half.x - l.x.abs()).min(half.y - l.y.abs()).min(half.z - l.z.abs());
                            inside |= d > 0.0;
                            margin = margin.min(d.abs());
                        }
                        if margin < 1e-6 {
                            continue;
                        }
                        prop_assert_eq!(fast.get(i, j, k), inside, "fast at {:?}", (i, j, k));
                        prop_assert_eq!(slow.get(i, j, k), inside, "reference at {:?}", (i, j, k));
                    }
                }
            }
        }
    }
}
