//! A Euclidean distance field of the observed shape, for the fitter's model→data term.

use crate::fit::ShapeDistance;
use nalgebra::{Point3, Vector3};

/// Distances (metres) from each cell centre of a regular grid to the nearest occupied cell,
/// exact (squared Euclidean distance transform of Felzenszwalb & Huttenlocher, one axis at a
/// time), sampled with trilinear interpolation.
#[derive(Debug, Clone, PartialEq)]
pub struct DistanceField {
    origin: Point3<f64>,
    cell_m: f64,
    dims: [usize; 3],
    distances_m: Vec<f32>,
    scratch: Vec<f64>,
}

/// Squared distance standing for "no occupied cell on this line".
const FAR: f64 = 1e20;

impl DistanceField {
    /// An empty field over the box `[origin, origin + dims * cell_m]`.
    pub fn new(origin: Point3<f64>, cell_m: f64, dims: [usize; 3]) -> Self {
        let n = dims[0] * dims[1] * dims[2];
        Self { origin, cell_m, dims, distances_m: vec![0.0; n], scratch: Vec::new() }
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

    /// Recomputes the field from occupied points (world metres); points outside the box are
    /// ignored. Allocation-free after the first call of a given size.
    pub fn rebuild(&mut self, occupied: impl IntoIterator<Item = Point3<f64>>) {
        let [nx, ny, nz] = self.dims;
        let mut squared: Vec<f64> = std::mem::take(&mut self.scratch);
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
        self.scratch = squared;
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
    k = 0;
    for (q, slot) in out.iter_mut().enumerate() {
        let qf = q as f64;
        while z[k + 1] < qf {
            k += 1;
        }
        let p = v[k] as f64;
        *slot = (qf - p) * (qf - p) + f[v[k]];
    }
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
        }
    }
}
