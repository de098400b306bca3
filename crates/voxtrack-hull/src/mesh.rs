//! Triangle meshes of an occupancy (marching tetrahedra), PLY export, connected components.

use std::collections::HashMap;
use std::io::Write;
use std::path::Path;

use crate::{HullError, Occupancy, VoxelGrid};

/// A triangle mesh in world coordinates (metres), triangles wound counter-clockwise seen from
/// outside.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mesh {
    /// Vertex positions, metres.
    pub vertices_m: Vec<[f32; 3]>,
    /// Triangles as vertex indices.
    pub triangles: Vec<[u32; 3]>,
}

/// The six tetrahedra of the Kuhn (Freudenthal) split of a cube, as corner indices (bit 0 = +x,
/// bit 1 = +y, bit 2 = +z). Every tetrahedron runs 0 → one axis → two axes → 7, so neighbouring
/// cubes split their shared faces the same way and the surface is closed.
const KUHN_TETRAHEDRA: [[usize; 4]; 6] =
    [[0, 1, 3, 7], [0, 1, 5, 7], [0, 2, 3, 7], [0, 2, 6, 7], [0, 4, 5, 7], [0, 4, 6, 7]];

impl Mesh {
    /// The iso-surface at 0.5 of the occupancy (1 full, 0 empty, and empty outside the grid),
    /// by marching tetrahedra — marching cubes with each cell cut into six tetrahedra, which
    /// needs no 256-case table and has no ambiguous cases. Cell corners are voxel centres;
    /// vertices sit on cell-edge midpoints, shared between triangles.
    pub fn from_occupancy(grid: &VoxelGrid, occ: &Occupancy) -> Self {
        let [nx, ny, nz] = occ.resolution();
        let value = |i: isize, j: isize, k: isize| -> bool {
            i >= 0 && j >= 0 && k >= 0 && occ.get(i as usize, j as usize, k as usize)
        };
        // Cells are indexed by their lowest corner, -1..n on each axis; only cells with a full
        // corner can carry surface, and those are the 8 cells around each full voxel.
        let (cx, cy) = (nx + 1, ny + 1);
        let mut cells = Occupancy::with_resolution([nx + 1, ny + 1, nz + 1]);
        for [i, j, k] in occ.iter() {
            for d in 0..8 {
                cells.set(i + (d & 1), j + (d >> 1 & 1), k + (d >> 2 & 1), true);
            }
        }
        let mut mesh = Mesh::default();
        let mut vertex_of_edge: HashMap<(u64, u64), u32> = HashMap::new();
        let lattice_key = |p: [isize; 3]| -> u64 {
            ((p[2] + 1) as u64 * (cy as u64 + 1) + (p[1] + 1) as u64) * (cx as u64 + 1) + (p[0] + 1) as u64
        };
        let centre = |p: [isize; 3]| -> [f64; 3] {
            let c = grid.centre(0, 0, 0);
            let s = grid.voxel_size_m();
            [c.x + p[0] as f64 * s.x, c.y + p[1] as f64 * s.y, c.z + p[2] as f64 * s.z]
        };
        for [ci, cj, ck] in cells.iter() {
            let base = [ci as isize - 1, cj as isize - 1, ck as isize - 1];
            let corner = |d: usize| {
                [base[0] + (d & 1) as isize, base[1] + (d >> 1 & 1) as isize, base[2] + (d >> 2 & 1) as isize]
            };
            let inside: [bool; 8] = std::array::from_fn(|d| {
                let p = corner(d);
                value(p[0], p[1], p[2])
            });
            if inside.iter().all(|v| *v) || inside.iter().all(|v| !*v) {
                continue;
            }
            for tet in KUHN_TETRAHEDRA {
                let pts = tet.map(corner);
                let ins = tet.map(|d| inside[d]);
                let n_in = ins.iter().filter(|v| **v).count();
                if n_in == 0 || n_in == 4 {
                    continue;
                }
                let mut vertex = |a: usize, b: usize, mesh: &mut Mesh| -> u32 {
                    let (ka, kb) = (lattice_key(pts[a]), lattice_key(pts[b]));
                    let key = (ka.min(kb), ka.max(kb));
                    *vertex_of_edge.entry(key).or_insert_with(|| {
                        let (pa, pb) = (centre(pts[a]), centre(pts[b]));
                        mesh.vertices_m.push(std::array::from_fn(|c| ((pa[c] + pb[c]) * 0.5) as f32));
                        (mesh.vertices_m.len() - 1) as u32
                    })
                };
                let inner: Vec<usize> = (0..4).filter(|&v| ins[v]).collect();
                let outer: Vec<usize> = (0..4).filter(|&v| !ins[v]).collect();
                let mut tris: [[u32; 3]; 2] = [[0; 3]; 2];
                let count = match n_in {
                    1 | 3 => {
                        let (lone, others) = if n_in == 1 { (inner[0], &outer) } else { (outer[0], &inner) };
                        tris[0] = [
                            vertex(lone, others[0], &mut mesh),
                            vertex(lone, others[1], &mut mesh),
                            vertex(lone, others[2], &mut mesh),
                        ];
                        1
                    }
                    _ => {
                        // Quad on edges a0-b0, a0-b1, a1-b1, a1-b0 (a: inside, b: outside).
                        let q = [
                            vertex(inner[0], outer[0], &mut mesh),
                            vertex(inner[0], outer[1], &mut mesh),
                            vertex(inner[1], outer[1], &mut mesh),
                            vertex(inner[1], outer[0], &mut mesh),
                        ];
                        tris[0] = [q[0], q[1], q[2]];
                        tris[1] = [q[0], q[2], q[3]];
                        2
                    }
                };
                // Orient outwards: the normal must point from the inside corners to the outside.
                let mean = |idx: &[usize]| -> [f64; 3] {
                    let mut m = [0.0; 3];
                    for &v in idx {
                        let c = centre(pts[v]);
                        for a in 0..3 {
                            m[a] += c[a] / idx.len() as f64;
                        }
                    }
                    m
                };
                let (mi, mo) = (mean(&inner), mean(&outer));
                let out_dir = [mo[0] - mi[0], mo[1] - mi[1], mo[2] - mi[2]];
                for t in tris.iter_mut().take(count) {
                    let v = t.map(|i| mesh.vertices_m[i as usize].map(f64::from));
                    let e1 = [v[1][0] - v[0][0], v[1][1] - v[0][1], v[1][2] - v[0][2]];
                    let e2 = [v[2][0] - v[0][0], v[2][1] - v[0][1], v[2][2] - v[0][2]];
                    let n = [
                        e1[1] * e2[2] - e1[2] * e2[1],
                        e1[2] * e2[0] - e1[0] * e2[2],
                        e1[0] * e2[1] - e1[1] * e2[0],
                    ];
                    if n[0] * out_dir[0] + n[1] * out_dir[1] + n[2] * out_dir[2] < 0.0 {
                        t.swap(1, 2);
                    }
                    mesh.triangles.push(*t);
                }
            }
        }
        mesh
    }

    /// The mesh as a binary little-endian PLY file.
    pub fn to_ply_bytes(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(64 + self.vertices_m.len() * 12 + self.triangles.len() * 13);
        out.extend_from_slice(
            format!(
                "ply\nformat binary_little_endian 1.0\ncomment voxtrack-hull visual hull, metres, z up\n\
                 element vertex {}\nproperty float x\nproperty float y\nproperty float z\n\
                 element face {}\nproperty list uchar int vertex_indices\nend_header\n",
                self.vertices_m.len(),
                self.triangles.len()
            )
            .as_bytes(),
        );
        for v in &self.vertices_m {
            for c in v {
                out.extend_from_slice(&c.to_le_bytes());
            }
        }
        for t in &self.triangles {
            out.push(3);
            for i in t {
                out.extend_from_slice(&(*i as i32).to_le_bytes());
            }
        }
        out
    }

    /// Writes the mesh as a binary PLY file.
    pub fn write_ply(&self, path: &Path) -> Result<(), HullError> {
        let io = |source| HullError::Io { path: path.to_path_buf(), source };
        let mut f = std::io::BufWriter::new(std::fs::File::create(path).map_err(io)?);
        f.write_all(&self.to_ply_bytes()).map_err(io)?;
        f.flush().map_err(io)
    }
}

/// The largest 6-connected component of the full voxels (ties: the first in memory order).
///
/// [`largest_component_reference`], fast, with the same result: the full voxels as runs along
/// x (a word's runs by trailing zeros and ones), each run joined by union–find to the runs it
/// overlaps in the previous row (y − 1) and the previous layer (z − 1), component sizes
/// summed per root; the winner's runs are written back as word masks. Work follows the number
/// of runs, not of voxels (checked against the reference by a property test).
pub fn largest_component(occ: &Occupancy) -> Occupancy {
    let [_, ny, nz] = occ.resolution();
    let wpr = occ.words_per_row();
    let mut out = Occupancy::with_resolution(occ.resolution());
    // Runs [start, end) in memory order, and where each row's runs begin.
    let mut runs: Vec<(u32, u32)> = Vec::new();
    let mut row_start = Vec::with_capacity(ny * nz + 1);
    let mut run_row: Vec<u32> = Vec::new();
    for (r, row) in occ.words().chunks(wpr.max(1)).take(ny * nz).enumerate() {
        row_start.push(runs.len());
        if row.iter().all(|&w| w == 0) {
            continue;
        }
        let mut open: Option<(u32, u32)> = None;
        for (w, &word) in row.iter().enumerate() {
            let (mut bits, mut pos) = (word, 64 * w as u32);
            while bits != 0 {
                let zeros = bits.trailing_zeros();
                bits >>= zeros;
                pos += zeros;
                let ones = bits.trailing_ones();
                let run = (pos, pos + ones);
                open = match open {
                    Some((start, end)) if end == run.0 => Some((start, run.1)),
                    Some(done) => {
                        runs.push(done);
                        Some(run)
                    }
                    None => Some(run),
                };
                bits = bits.checked_shr(ones).unwrap_or(0);
                pos += ones;
            }
        }
        runs.extend(open);
        run_row.resize(runs.len(), r as u32);
    }
    row_start.push(runs.len());
    if runs.is_empty() {
        return out;
    }
    let mut parent: Vec<u32> = (0..runs.len() as u32).collect();
    for row in 0..ny * nz {
        let here = row_start[row]..row_start[row + 1];
        if here.is_empty() {
            continue;
        }
        let (j, k) = (row % ny, row / ny);
        for other in [(j > 0).then(|| row - 1), (k > 0).then(|| row - ny)].into_iter().flatten() {
            // Both rows' runs are sorted: a merge walk finds every overlapping pair.
            let (mut a, mut b) = (here.start, row_start[other]);
            let b_end = row_start[other + 1];
            while a < here.end && b < b_end {
                let ((sa, ea), (sb, eb)) = (runs[a], runs[b]);
                if sa < eb && sb < ea {
                    union_runs(&mut parent, a as u32, b as u32);
                }
                if ea <= eb {
                    a += 1;
                } else {
                    b += 1;
                }
            }
        }
    }
    let mut size = vec![0usize; runs.len()];
    for (r, &(start, end)) in runs.iter().enumerate() {
        size[root_run(&mut parent, r as u32) as usize] += (end - start) as usize;
    }
    let largest = size.iter().copied().max().unwrap_or(0);
    // Runs are in memory order, so the first run of a largest component is the first voxel.
    let Some(winner) =
        (0..runs.len() as u32).map(|r| root_run(&mut parent, r)).find(|&r| size[r as usize] == largest)
    else {
        return out;
    };
    let words = out.words_mut();
    for (r, (&(start, end), &row)) in runs.iter().zip(&run_row).enumerate() {
        if root_run(&mut parent, r as u32) == winner {
            Occupancy::fill_row_range(words, wpr, row as usize, start as usize, end as usize);
        }
    }
    out
}

/// The root of run `r` (union–find with path halving).
fn root_run(parent: &mut [u32], mut r: u32) -> u32 {
    while parent[r as usize] != r {
        let grand = parent[parent[r as usize] as usize];
        parent[r as usize] = grand;
        r = grand;
    }
    r
}

/// Joins the sets of runs `a` and `b` (the lower root becomes the root).
fn union_runs(parent: &mut [u32], a: u32, b: u32) {
    let (ra, rb) = (root_run(parent, a), root_run(parent, b));
    if ra != rb {
        parent[ra.max(rb) as usize] = ra.min(rb);
    }
}

/// The plain reference of [`largest_component`]: a flood fill from every unseen full voxel in
/// memory order, one voxel at a time.
pub fn largest_component_reference(occ: &Occupancy) -> Occupancy {
    let [nx, ny, nz] = occ.resolution();
    let mut seen = Occupancy::with_resolution(occ.resolution());
    let mut best: Vec<[usize; 3]> = Vec::new();
    let mut stack = Vec::new();
    for start in occ.iter() {
        if seen.get(start[0], start[1], start[2]) {
            continue;
        }
        let mut component = Vec::new();
        seen.set(start[0], start[1], start[2], true);
        stack.push(start);
        while let Some([i, j, k]) = stack.pop() {
            component.push([i, j, k]);
            let mut push = |a: usize, b: usize, c: usize| {
                if a < nx && b < ny && c < nz && occ.get(a, b, c) && !seen.get(a, b, c) {
                    seen.set(a, b, c, true);
                    stack.push([a, b, c]);
                }
            };
            push(i.wrapping_sub(1), j, k);
            push(i + 1, j, k);
            push(i, j.wrapping_sub(1), k);
            push(i, j + 1, k);
            push(i, j, k.wrapping_sub(1));
            push(i, j, k + 1);
        }
        if component.len() > best.len() {
            best = component;
        }
    }
    let mut out = Occupancy::with_resolution(occ.resolution());
    for [i, j, k] in best {
        out.set(i, j, k, true);
    }
    out
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use nalgebra::Point3;

    proptest::proptest! {
        /// The run-based component is the reference's flood fill, voxel for voxel, ties
        /// included (rows of several words, runs across word boundaries, sparse and dense).
        #[test]
        fn largest_component_matches_the_reference(
            nx in 1usize..140,
            ny in 1usize..7,
            nz in 1usize..7,
            density in 0.0..1.0f64,
            seed in proptest::collection::vec(0.0..1.0f64, 1..200),
        ) {
            let mut occ = Occupancy::with_resolution([nx, ny, nz]);
            let mut n = 0;
            for k in 0..nz {
                for j in 0..ny {
                    for i in 0..nx {
                        // Runs of the seed's values, so that long x-runs appear.
                        if seed[(n / 5) % seed.len()] < density {
                            occ.set(i, j, k, true);
                        }
                        n += 1;
                    }
                }
            }
            proptest::prop_assert!(largest_component(&occ) == largest_component_reference(&occ));
        }
    }

    fn edge_counts(mesh: &Mesh) -> HashMap<(u32, u32), i32> {
        // +1 for a→b, −1 for b→a: a closed, consistently oriented surface sums to 0 per edge.
        let mut edges = HashMap::new();
        for t in &mesh.triangles {
            for e in 0..3 {
                let (a, b) = (t[e], t[(e + 1) % 3]);
                *edges.entry((a.min(b), a.max(b))).or_insert(0) += if a < b { 1 } else { -1 };
            }
        }
        edges
    }

    #[test]
    fn sphere_mesh_is_closed_and_outward() {
        let grid =
            VoxelGrid::new(Point3::new(-1.0, -1.0, -1.0), Point3::new(1.0, 1.0, 1.0), [20, 20, 20]).unwrap();
        let mut occ = Occupancy::new(&grid);
        for k in 0..20 {
            for j in 0..20 {
                for i in 0..20 {
                    if grid.centre(i, j, k).coords.norm() < 0.7 {
                        occ.set(i, j, k, true);
                    }
                }
            }
        }
        let mesh = Mesh::from_occupancy(&grid, &occ);
        assert!(!mesh.triangles.is_empty());
        assert!(edge_counts(&mesh).values().all(|c| *c == 0), "open or inconsistently wound");
        // Signed volume (divergence theorem) is positive for outward normals and near the ball's.
        let vol: f64 = mesh
            .triangles
            .iter()
            .map(|t| {
                let v = t.map(|i| mesh.vertices_m[i as usize].map(f64::from));
                (v[0][0] * (v[1][1] * v[2][2] - v[1][2] * v[2][1])
                    - v[0][1] * (v[1][0] * v[2][2] - v[1][2] * v[2][0])
                    + v[0][2] * (v[1][0] * v[2][1] - v[1][1] * v[2][0]))
                    / 6.0
            })
            .sum();
        let ball = 4.0 / 3.0 * std::f64::consts::PI * 0.7f64.powi(3);
        assert!(vol > 0.8 * ball && vol < 1.1 * ball, "volume {vol} vs {ball}");
        let ply = mesh.to_ply_bytes();
        assert!(ply.starts_with(b"ply\nformat binary_little_endian"));
    }

    #[test]
    fn largest_component_picks_the_big_blob() {
        let mut occ = Occupancy::with_resolution([10, 10, 10]);
        occ.set(0, 0, 0, true);
        for i in 3..7 {
            occ.set(i, 5, 5, true);
        }
        let big = largest_component(&occ);
        assert_eq!(big.count_ones(), 4);
        assert!(!big.get(0, 0, 0));
    }
}
