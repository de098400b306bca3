//! Skin pixels on a subsampled grid and their 8-connected components (simplified Pfinder
//! blobs, thesis §2.1: a blob is a Gaussian in image position with its support's colour class).

use nalgebra::{Matrix2, Point2};
use voxtrack_core::{Mask, RgbImage};

use crate::skin::SkinModel;

/// A binary grid of skin cells: cell (i, j) is pixel (i·step, j·step).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct SkinGrid {
    /// Cells per row.
    pub width_cells: usize,
    /// Rows of cells.
    pub height_cells: usize,
    /// Pixels between cells, both axes.
    pub step_px: usize,
    /// Row-major cells, `true` = skin.
    pub cells: Vec<bool>,
}

impl SkinGrid {
    /// Resizes (reusing the allocation) and clears the grid for a `width`×`height` image.
    pub fn reset(&mut self, width_px: usize, height_px: usize, step_px: usize) {
        let step = step_px.max(1);
        self.step_px = step;
        self.width_cells = width_px.div_ceil(step);
        self.height_cells = height_px.div_ceil(step);
        self.cells.clear();
        self.cells.resize(self.width_cells * self.height_cells, false);
    }

    /// Classifies every `step`-th pixel of `image` that is inside `mask` (sizes must agree;
    /// the caller checks).
    pub fn classify(&mut self, image: &RgbImage, mask: &Mask, model: &SkinModel, step_px: usize) {
        self.reset(image.width(), image.height(), step_px);
        let step = self.step_px;
        let raw = image.as_raw();
        let width = image.width();
        for gy in 0..self.height_cells {
            let y = gy * step;
            let row = mask.row(y);
            if row.iter().all(|&w| w == 0) {
                continue;
            }
            let cells = &mut self.cells[gy * self.width_cells..(gy + 1) * self.width_cells];
            for (gx, cell) in cells.iter_mut().enumerate() {
                let x = gx * step;
                if (row[x / 64] >> (x % 64)) & 1 == 0 {
                    continue;
                }
                let i = (y * width + x) * 3;
                *cell = model.is_skin([raw[i], raw[i + 1], raw[i + 2]]);
            }
        }
    }
}

/// One connected component of skin cells.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Blob {
    /// Centroid, full-resolution pixels.
    pub centroid_px: Point2<f64>,
    /// Number of grid cells.
    pub cells: usize,
    /// Area in full-resolution pixels (cells × step²).
    pub area_px: usize,
    /// Covariance of the cell positions, pixels².
    pub covariance_px2: Matrix2<f64>,
}

/// Integer moments of a component, in cell coordinates (exact, so the fast and the reference
/// labelling give bit-identical blobs).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
struct Moments {
    n: u64,
    sx: u64,
    sy: u64,
    sxx: u64,
    sxy: u64,
    syy: u64,
}

impl Moments {
    fn add(&mut self, x: u64, y: u64) {
        self.n += 1;
        self.sx += x;
        self.sy += y;
        self.sxx += x * x;
        self.sxy += x * y;
        self.syy += y * y;
    }

    fn blob(&self, step: usize) -> Blob {
        let n = self.n as f64;
        let s = step as f64;
        let (mx, my) = (self.sx as f64 / n, self.sy as f64 / n);
        let cxx = self.sxx as f64 / n - mx * mx;
        let cxy = self.sxy as f64 / n - mx * my;
        let cyy = self.syy as f64 / n - my * my;
        Blob {
            centroid_px: Point2::new(mx * s, my * s),
            cells: self.n as usize,
            area_px: self.n as usize * step * step,
            covariance_px2: Matrix2::new(cxx, cxy, cxy, cyy) * (s * s),
        }
    }
}

/// Reusable buffers of [`extract_blobs`].
#[derive(Debug, Clone, Default)]
pub struct BlobScratch {
    labels: Vec<u32>,
    parent: Vec<u32>,
    moments: Vec<Moments>,
}

fn find(parent: &mut [u32], mut a: u32) -> u32 {
    while parent[a as usize] != a {
        let up = parent[parent[a as usize] as usize];
        parent[a as usize] = up;
        a = up;
    }
    a
}

fn union(parent: &mut [u32], a: u32, b: u32) -> u32 {
    let (ra, rb) = (find(parent, a), find(parent, b));
    let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
    parent[hi as usize] = lo;
    lo
}

/// Sorts blobs: most cells first, then by centroid y, then x (deterministic output).
fn sort_blobs(blobs: &mut [Blob]) {
    blobs.sort_by(|a, b| {
        b.cells
            .cmp(&a.cells)
            .then(a.centroid_px.y.total_cmp(&b.centroid_px.y))
            .then(a.centroid_px.x.total_cmp(&b.centroid_px.x))
    });
}

/// 8-connected components of `grid` with at least `min_cells` cells, into `out` (cleared),
/// sorted by [`Blob::cells`] descending, then centroid y, x. Two-pass union–find labelling
/// on reused buffers: no allocation once the buffers have grown.
pub fn extract_blobs(grid: &SkinGrid, min_cells: usize, scratch: &mut BlobScratch, out: &mut Vec<Blob>) {
    out.clear();
    let (w, h) = (grid.width_cells, grid.height_cells);
    scratch.labels.clear();
    scratch.labels.resize(w * h, 0);
    scratch.parent.clear();
    scratch.parent.push(0); // label 0 = background
    let labels = &mut scratch.labels;
    let parent = &mut scratch.parent;
    for y in 0..h {
        for x in 0..w {
            if !grid.cells[y * w + x] {
                continue;
            }
            let mut label = 0u32;
            let consider = |l: u32, label: &mut u32, parent: &mut Vec<u32>| {
                if l != 0 {
                    *label = if *label == 0 { l } else { union(parent, *label, l) };
                }
            };
            if x > 0 {
                consider(labels[y * w + x - 1], &mut label, parent);
            }
            if y > 0 {
                let up = (y - 1) * w;
                if x > 0 {
                    consider(labels[up + x - 1], &mut label, parent);
                }
                consider(labels[up + x], &mut label, parent);
                if x + 1 < w {
                    consider(labels[up + x + 1], &mut label, parent);
                }
            }
            if label == 0 {
                label = parent.len() as u32;
                parent.push(label);
            }
            labels[y * w + x] = label;
        }
    }
    scratch.moments.clear();
    scratch.moments.resize(parent.len(), Moments::default());
    for y in 0..h {
        for x in 0..w {
            let l = labels[y * w + x];
            if l != 0 {
                let root = find(parent, l);
                scratch.moments[root as usize].add(x as u64, y as u64);
            }
        }
    }
    for m in &scratch.moments {
        if m.n > 0 && m.n as usize >= min_cells.max(1) {
            out.push(m.blob(grid.step_px));
        }
    }
    sort_blobs(out);
}

/// Plain reference of [`extract_blobs`]: flood fill from every unvisited skin cell.
pub fn extract_blobs_reference(grid: &SkinGrid, min_cells: usize) -> Vec<Blob> {
    let (w, h) = (grid.width_cells, grid.height_cells);
    let mut seen = vec![false; w * h];
    let mut out = Vec::new();
    for start in 0..w * h {
        if !grid.cells[start] || seen[start] {
            continue;
        }
        let mut m = Moments::default();
        let mut stack = vec![start];
        seen[start] = true;
        while let Some(i) = stack.pop() {
            let (x, y) = (i % w, i / w);
            m.add(x as u64, y as u64);
            for dy in -1i64..=1 {
                for dx in -1i64..=1 {
                    let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                    if nx < 0 || ny < 0 || nx >= w as i64 || ny >= h as i64 {
                        continue;
                    }
                    let j = ny as usize * w + nx as usize;
                    if grid.cells[j] && !seen[j] {
                        seen[j] = true;
                        stack.push(j);
                    }
                }
            }
        }
        if m.n as usize >= min_cells.max(1) {
            out.push(m.blob(grid.step_px));
        }
    }
    sort_blobs(&mut out);
    out
}
