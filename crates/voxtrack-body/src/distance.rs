//! A Euclidean distance field of the observed shape, for the fitter's model→data term.

use crate::fit::ShapeDistance;
use nalgebra::{Point3, Vector3};

/// Distances (metres) from each cell centre of a regular grid to the nearest occupied cell,
/// exact (squared Euclidean distance transform of Felzenszwalb & Huttenlocher, one axis at a
/// time), sampled with trilinear interpolation.
#[derive(Debug, Clone)]
pub struct DistanceField {
    origin: Point3<f64>,
    cell_m: f64,
    dims: [usize; 3],
    distances_m: Vec<f32>,
    /// Squared distances in cells, x fastest (the first two passes of [`DistanceField::rebuild`]).
    squared: Vec<f64>,
    /// Squared distances in cells, z fastest (its last pass).
    columns: Vec<f64>,
    /// Line buffers, one set per parallel part.
    lines: Vec<LineScratch>,
}

impl PartialEq for DistanceField {
    /// Equal region and distances (the scratch buffers do not count).
    fn eq(&self, other: &Self) -> bool {
        self.origin == other.origin
            && self.cell_m == other.cell_m
            && self.dims == other.dims
            && self.distances_m == other.distances_m
    }
}

/// Squared distance standing for "no occupied cell on this line".
const FAR: f64 = 1e20;

/// The buffers of one 1-D transform ([`squared_edt_1d_finite`]) at a time.
#[derive(Debug, Clone, Default)]
struct LineScratch {
    line: Vec<f64>,
    out: Vec<f64>,
    hull_v: Vec<usize>,
    hull_h: Vec<f64>,
    hull_z: Vec<f64>,
}

impl LineScratch {
    fn fit(&mut self, longest: usize) {
        self.line.resize(longest, 0.0);
        self.out.resize(longest, 0.0);
        self.hull_v.resize(longest, 0);
        self.hull_h.resize(longest, 0.0);
        self.hull_z.resize(longest + 1, 0.0);
    }

    /// The 1-D transform of `self.line[..n]` into `out` (`n` entries).
    fn transform(&mut self, n: usize, out: &mut [f64]) {
        squared_edt_1d_finite(
            &self.line[..n],
            &mut out[..n],
            &mut self.hull_v,
            &mut self.hull_h,
            &mut self.hull_z,
        );
    }
}

/// The first pass over a row of 0 (occupied) / [`FAR`] (free) cells, in place: the squared
/// distance to the nearest occupied cell of the row, by a sweep each way (the parabolas of
/// [`squared_edt_1d`] are not needed while the input is binary); a row without an occupied
/// cell stays [`FAR`].
fn binary_row(row: &mut [f64]) {
    if !row.contains(&0.0) {
        return;
    }
    // Before the first occupied cell the forward sweep's distance is huge; the backward
    // sweep's minimum replaces it.
    let mut last = -1e15;
    for (x, value) in row.iter_mut().enumerate() {
        let x = x as f64;
        if *value == 0.0 {
            last = x;
        }
        *value = (x - last) * (x - last);
    }
    let mut next = f64::INFINITY;
    for (x, value) in row.iter_mut().enumerate().rev() {
        let x = x as f64;
        if *value == 0.0 {
            next = x;
        }
        *value = value.min((next - x) * (next - x));
    }
}

impl DistanceField {
    /// An empty field over the box `[origin, origin + dims * cell_m]`.
    pub fn new(origin: Point3<f64>, cell_m: f64, dims: [usize; 3]) -> Self {
        let n = dims[0] * dims[1] * dims[2];
        Self {
            origin,
            cell_m,
            dims,
            distances_m: vec![0.0; n],
            squared: Vec::new(),
            columns: Vec::new(),
            lines: Vec::new(),
        }
    }

    /// Moves and resizes the field (cell size kept); call [`DistanceField::rebuild`] after.
    /// Reuses its buffers, so a frame loop that keeps the region small allocates nothing.
    pub fn set_region(&mut self, origin: Point3<f64>, dims: [usize; 3]) {
        self.origin = origin;
        self.dims = dims;
        self.distances_m.resize(dims[0] * dims[1] * dims[2], 0.0);
    }

    /// The box's corner with the smallest coordinates (metres).
    pub fn origin(&self) -> Point3<f64> {
        self.origin
    }

    /// Cell size (metres).
    pub fn cell_m(&self) -> f64 {
        self.cell_m
    }

    /// Grid size in cells.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    fn index(&self, x: usize, y: usize, z: usize) -> usize {
        (z * self.dims[1] + y) * self.dims[0] + x
    }

    /// `squared` sized to the grid, 0 at the cells of `occupied` and [`FAR`] elsewhere.
    fn mark(&self, occupied: impl IntoIterator<Item = Point3<f64>>, squared: &mut Vec<f64>) {
        let [nx, ny, nz] = self.dims;
        squared.clear();
        squared.resize(nx * ny * nz, FAR);
        for p in occupied {
            let c = (p - self.origin) / self.cell_m;
            if c.x < 0.0 || c.y < 0.0 || c.z < 0.0 {
                continue;
            }
            let (x, y, z) = (c.x as usize, c.y as usize, c.z as usize);
            if x < nx && y < ny && z < nz {
                squared[self.index(x, y, z)] = 0.0;
            }
        }
    }

    /// Recomputes the field from occupied points (world metres); points outside the box are
    /// ignored. Allocation-free after the first call of a given size.
    ///
    /// [`DistanceField::rebuild_reference`], fast, with the same result: the first pass (along
    /// x) sweeps the binary rows instead of fitting parabolas, lines without an occupied cell
    /// are skipped, and the work is split over the rayon threads — z-slices for the passes
    /// along x and y, rows of y for the pass along z, which writes a z-fastest copy so that
    /// every part writes a contiguous block. Every pass computes exact integer squared
    /// distances, so the order of the passes and the skipped lines change no value (checked
    /// against the reference by a property test).
    pub fn rebuild(&mut self, occupied: impl IntoIterator<Item = Point3<f64>>) {
        use rayon::prelude::*;
        let [nx, ny, nz] = self.dims;
        let mut squared = std::mem::take(&mut self.squared);
        self.mark(occupied, &mut squared);
        let mut columns = std::mem::take(&mut self.columns);
        columns.resize(nx * ny * nz, 0.0);
        let parts = rayon::current_num_threads().clamp(1, nz.max(1));
        let longest = nx.max(ny).max(nz);
        self.lines.resize_with(parts, LineScratch::default);
        self.lines.iter_mut().for_each(|l| l.fit(longest));
        if nx * ny * nz > 0 {
            let slice = nx * ny;
            let slices_per_part = nz.div_ceil(parts);
            squared.par_chunks_mut(slice * slices_per_part).zip(self.lines.par_iter_mut()).for_each(
                |(slices, scratch)| {
                    for slice in slices.chunks_mut(nx * ny) {
                        slice.chunks_mut(nx).for_each(binary_row);
                        for x in 0..nx {
                            for y in 0..ny {
                                scratch.line[y] = slice[y * nx + x];
                            }
                            let mut out = std::mem::take(&mut scratch.out);
                            scratch.transform(ny, &mut out);
                            for y in 0..ny {
                                slice[y * nx + x] = out[y];
                            }
                            scratch.out = out;
                        }
                    }
                },
            );
            let rows_per_part = ny.div_ceil(parts);
            let squared = &squared;
            columns
                .par_chunks_mut(nx * nz * rows_per_part)
                .zip(self.lines.par_iter_mut())
                .enumerate()
                .for_each(|(part, (rows, scratch))| {
                    for (r, row) in rows.chunks_mut(nx * nz).enumerate() {
                        let y = part * rows_per_part + r;
                        for (x, column) in row.chunks_mut(nz).enumerate() {
                            for z in 0..nz {
                                scratch.line[z] = squared[(z * ny + y) * nx + x];
                            }
                            scratch.transform(nz, column);
                        }
                    }
                });
            let cell_m = self.cell_m;
            let columns = &columns;
            self.distances_m.par_chunks_mut(slice * slices_per_part).enumerate().for_each(
                |(part, slices)| {
                    for (s, slice) in slices.chunks_mut(slice).enumerate() {
                        let z = part * slices_per_part + s;
                        for (y, row) in slice.chunks_mut(nx).enumerate() {
                            for (x, d) in row.iter_mut().enumerate() {
                                *d = (columns[(y * nx + x) * nz + z].sqrt() * cell_m) as f32;
                            }
                        }
                    }
                },
            );
        }
        self.squared = squared;
        self.columns = columns;
    }

    /// The plain reference of [`DistanceField::rebuild`]: the 1-D transform of Felzenszwalb &
    /// Huttenlocher along x, then y, then z, over every line, on one thread.
    pub fn rebuild_reference(&mut self, occupied: impl IntoIterator<Item = Point3<f64>>) {
        let [nx, ny, nz] = self.dims;
        let mut squared = std::mem::take(&mut self.squared);
        self.mark(occupied, &mut squared);
        let longest = nx.max(ny).max(nz);
        let mut line = vec![0.0; longest];
        let mut out = vec![0.0; longest];
        let mut hull_v = vec![0usize; longest];
        let mut hull_z = vec![0.0; longest + 1];
        for axis in 0..3 {
            let n = self.dims[axis];
            let (a, b) = match axis {
                0 => (1, 2),
                1 => (0, 2),
                _ => (0, 1),
            };
            for j in 0..self.dims[b] {
                for i in 0..self.dims[a] {
                    let at = |k: usize| {
                        let mut c = [0usize; 3];
                        c[axis] = k;
                        c[a] = i;
                        c[b] = j;
                        (c[2] * ny + c[1]) * nx + c[0]
                    };
                    for k in 0..n {
                        line[k] = squared[at(k)];
                    }
                    squared_edt_1d(&line[..n], &mut out[..n], &mut hull_v, &mut hull_z);
                    for k in 0..n {
                        squared[at(k)] = out[k];
                    }
                }
            }
        }
        for (d, s) in self.distances_m.iter_mut().zip(&squared) {
            *d = (s.sqrt() * self.cell_m) as f32;
        }
        self.squared = squared;
    }

    /// Distance at a cell (metres), clamped to the grid.
    fn at_cell(&self, x: isize, y: isize, z: isize) -> f64 {
        let clamp = |v: isize, n: usize| v.clamp(0, n as isize - 1) as usize;
        let (x, y, z) = (clamp(x, self.dims[0]), clamp(y, self.dims[1]), clamp(z, self.dims[2]));
        f64::from(self.distances_m[self.index(x, y, z)])
    }

    /// Trilinear sample; outside the box, the distance to the box is added.
    pub fn sample(&self, p: &Point3<f64>) -> f64 {
        let c = (p - self.origin) / self.cell_m - Vector3::repeat(0.5);
        let base = c.map(f64::floor);
        let f = c - base;
        let (x, y, z) = (base.x as isize, base.y as isize, base.z as isize);
        let mut value = 0.0;
        for (dz, wz) in [(0, 1.0 - f.z), (1, f.z)] {
            for (dy, wy) in [(0, 1.0 - f.y), (1, f.y)] {
                for (dx, wx) in [(0, 1.0 - f.x), (1, f.x)] {
                    value += wx * wy * wz * self.at_cell(x + dx, y + dy, z + dz);
                }
            }
        }
        let extent =
            Vector3::new(self.dims[0] as f64, self.dims[1] as f64, self.dims[2] as f64) * self.cell_m;
        let rel = p - self.origin;
        let outside = Vector3::new(
            (-rel.x).max(rel.x - extent.x).max(0.0),
            (-rel.y).max(rel.y - extent.y).max(0.0),
            (-rel.z).max(rel.z - extent.z).max(0.0),
        );
        value + outside.norm()
    }
}

/// 1-D squared distance transform of a sampled function (Felzenszwalb & Huttenlocher 2012):
/// `out[q] = min_p (q − p)² + f[p]`.
fn squared_edt_1d(f: &[f64], out: &mut [f64], v: &mut [usize], z: &mut [f64]) {
    let n = f.len();
    if n == 0 {
        return;
    }
    let mut k = 0usize;
    v[0] = 0;
    z[0] = f64::NEG_INFINITY;
    z[1] = f64::INFINITY;
    for q in 1..n {
        let qf = q as f64;
        let intersection = |k: usize| {
            let p = v[k] as f64;
            ((f[q] + qf * qf) - (f[v[k]] + p * p)) / (2.0 * qf - 2.0 * p)
        };
        let mut s = intersection(k);
        // z[0] is −∞, so this stops at k = 0 at the latest.
        while s <= z[k] {
            k -= 1;
            s = intersection(k);
        }
        k += 1;
        v[k] = q;
        z[k] = s;
        z[k + 1] = f64::INFINITY;
    }
    envelope_values(f, out, v, z);
}

/// `out[q]`: the lower envelope of the parabolas `(q − v[k])² + f[v[k]]` whose ranges start at
/// `z[k]` (the second half of [`squared_edt_1d`]).
fn envelope_values(f: &[f64], out: &mut [f64], v: &[usize], z: &[f64]) {
    let mut k = 0;
    for (q, slot) in out.iter_mut().enumerate() {
        let qf = q as f64;
        while z[k + 1] < qf {
            k += 1;
        }
        let p = v[k] as f64;
        *slot = (qf - p) * (qf - p) + f[v[k]];
    }
}

/// [`squared_edt_1d`] over the finite entries only: entries of [`FAR`] or more (no occupied
/// cell) never reach the lower envelope of a line that has a finite one, so they are left out
/// of it, and a line without a finite entry stays [`FAR`]; each parabola's `f[p] + p²` is kept
/// with it. The minima are exact integers either way, so the result is the reference's.
fn squared_edt_1d_finite(f: &[f64], out: &mut [f64], v: &mut [usize], h: &mut [f64], z: &mut [f64]) {
    let mut k = usize::MAX;
    for (q, &fq) in f.iter().enumerate() {
        if fq >= FAR {
            continue;
        }
        let qf = q as f64;
        let hq = fq + qf * qf;
        if k == usize::MAX {
            k = 0;
            (v[0], h[0], z[0], z[1]) = (q, hq, f64::NEG_INFINITY, f64::INFINITY);
            continue;
        }
        let mut s = (hq - h[k]) / (2.0 * (qf - v[k] as f64));
        // z[0] is −∞, so this stops at k = 0 at the latest.
        while s <= z[k] {
            k -= 1;
            s = (hq - h[k]) / (2.0 * (qf - v[k] as f64));
        }
        k += 1;
        (v[k], h[k], z[k], z[k + 1]) = (q, hq, s, f64::INFINITY);
    }
    if k == usize::MAX {
        out.fill(FAR);
        return;
    }
    envelope_values(f, out, v, z);
}

/// Half-width of the central difference used for the gradient, in cells.
const GRADIENT_STEP_CELLS: f64 = 0.5;

impl ShapeDistance for DistanceField {
    fn distance_outside(&self, point: &Point3<f64>) -> f64 {
        // Inside a cell of the shape the field is 0; half a cell counts as inside.
        (self.sample(point) - 0.5 * self.cell_m).max(0.0)
    }

    fn gradient(&self, point: &Point3<f64>) -> Vector3<f64> {
        let h = GRADIENT_STEP_CELLS * self.cell_m;
        let mut g = Vector3::zeros();
        for axis in 0..3 {
            let mut plus = *point;
            let mut minus = *point;
            plus[axis] += h;
            minus[axis] -= h;
            g[axis] = (self.sample(&plus) - self.sample(&minus)) / (2.0 * h);
        }
        g
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Brute force: distance from each cell centre to the nearest occupied cell centre.
    fn brute(dims: [usize; 3], occupied: &[[usize; 3]]) -> Vec<f64> {
        let mut out = Vec::new();
        for z in 0..dims[2] {
            for y in 0..dims[1] {
                for x in 0..dims[0] {
                    let d = occupied
                        .iter()
                        .map(|o| {
                            let dx = x as f64 - o[0] as f64;
                            let dy = y as f64 - o[1] as f64;
                            let dz = z as f64 - o[2] as f64;
                            (dx * dx + dy * dy + dz * dz).sqrt()
                        })
                        .fold(1e10, f64::min);
                    out.push(d);
                }
            }
        }
        out
    }

    proptest! {
        #[test]
        fn matches_brute_force(
            dims in (1usize..9, 1usize..9, 1usize..9),
            cells in proptest::collection::vec((0usize..9, 0usize..9, 0usize..9), 1..12),
        ) {
            let dims = [dims.0, dims.1, dims.2];
            let occupied: Vec<[usize; 3]> =
                cells.iter().map(|(x, y, z)| [x % dims[0], y % dims[1], z % dims[2]]).collect();
            let mut field = DistanceField::new(Point3::origin(), 1.0, dims);
            field.rebuild(occupied.iter().map(|c| Point3::new(c[0] as f64 + 0.5, c[1] as f64 + 0.5, c[2] as f64 + 0.5)));
            let expected = brute(dims, &occupied);
            for (got, want) in field.distances_m.iter().zip(&expected) {
                prop_assert!((f64::from(*got) - want).abs() < 1e-4, "{got} vs {want}");
            }
            let mut plain = DistanceField::new(Point3::origin(), 1.0, dims);
            plain.rebuild_reference(occupied.iter().map(|c| Point3::new(c[0] as f64 + 0.5, c[1] as f64 + 0.5, c[2] as f64 + 0.5)));
            for (got, want) in plain.distances_m.iter().zip(&expected) {
                prop_assert!((f64::from(*got) - want).abs() < 1e-4, "reference {got} vs {want}");
            }
        }

        /// The fast rebuild gives the reference's distances bit for bit, on grids with long
        /// empty lines (sparse points, boxes up to 40 cells a side, points outside the box),
        /// and reused at another size.
        #[test]
        fn fast_rebuild_matches_the_reference(
            dims in (1usize..41, 1usize..41, 1usize..41),
            second in (1usize..25, 1usize..25, 1usize..25),
            points in proptest::collection::vec((-2.0..42.0f64, -2.0..42.0f64, -2.0..42.0f64), 1..30),
            cell in 0.02..1.5f64,
        ) {
            let points: Vec<Point3<f64>> = points.iter().map(|&(x, y, z)| Point3::new(x, y, z) * cell).collect();
            let origin = Point3::new(0.1, -0.2, 0.05);
            let mut fast = DistanceField::new(origin, cell, [dims.0, dims.1, dims.2]);
            for dims in [[dims.0, dims.1, dims.2], [second.0, second.1, second.2]] {
                fast.set_region(origin, dims);
                fast.rebuild(points.iter().copied());
                let mut plain = DistanceField::new(origin, cell, dims);
                plain.rebuild_reference(points.iter().copied());
                let inside = plain.distances_m.contains(&0.0);
                // Without an occupied cell both are "far" everywhere, by different roundings.
                if inside {
                    prop_assert!(fast == plain, "fields differ at {dims:?}");
                } else {
                    prop_assert!(fast.distances_m.iter().all(|&d| d > 1e9 * cell as f32));
                }
            }
        }
    }
}
