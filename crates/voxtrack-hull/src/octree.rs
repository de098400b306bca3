//! Fast carving: octree subdivision over per-camera summed-area tables (thesis §2.2.3,
//! "Octrees [CA86] … coarse-to-fine hierarchy"), parallel over z-slabs with rayon.

use rayon::prelude::*;
use voxtrack_camera::CameraRig;
use voxtrack_core::Mask;

use crate::lut::BitCounter;
use crate::project::{FOOTPRINT_SLACK_PX, PixelRect, Projector};
use crate::reference::{ViewPolicy, check_masks, floor_i64, pixel_of};
use crate::sat::IntegralImage;
use crate::{HullError, Occupancy, VoxelGrid};

/// Most cameras a carver handles (camera states live in fixed arrays on the stack).
pub const MAX_CAMERAS: usize = 32;
/// Edge of the top-level cubes, voxels; also the thickness of the z-slabs that rayon splits.
pub const TOP_EDGE: usize = 16;
/// Nodes with no edge longer than this are decided voxel by voxel.
pub const LEAF_EDGE: usize = 4;
/// Voxels in a full leaf (one bit each in the leaf's `u64` masks).
const LEAF_VOXELS: usize = LEAF_EDGE * LEAF_EDGE * LEAF_EDGE;

/// Nodes reaching closer than this to the camera plane (metres of depth) are not classified
/// by the fast footprint bound: it needs a positive minimum depth.
const MIN_FAST_DEPTH_M: f64 = 1e-3;

/// What the voxel centres of a node can be in one camera: a set of these bits.
const UNSEEN: u8 = 1;
const MISS: u8 = 2;
const HIT: u8 = 4;
const ANY: u8 = UNSEEN | MISS | HIT;

/// A box of voxels `[i0, i1) × [j0, j1) × [k0, k1)`.
#[derive(Debug, Clone, Copy)]
struct Node {
    lo: [usize; 3],
    hi: [usize; 3],
}

/// Cameras still undecided for a node, with what each can be, and the counts of the settled
/// ones.
#[derive(Debug, Clone, Copy)]
struct CamStates {
    ids: [u8; MAX_CAMERAS],
    sets: [u8; MAX_CAMERAS],
    n: usize,
    hits: usize,
    misses: usize,
}

/// Octree carver over summed-area tables. Built once per rig and grid (it keeps the cameras in
/// projection form and one table per camera); [`OctreeCarver::carve`] allocates nothing.
///
/// Each node (a box of voxels) is classified per camera by the footprint of the convex hull of
/// its voxel centres (see the crate docs): outside the image → no centre seen; SAT sum = area →
/// every centre inside the silhouette; sum = 0 → every centre outside; otherwise mixed. Nodes
/// whose outcome the [`ViewPolicy`] already fixes are filled or dropped; others split into
/// octants down to [`LEAF_EDGE`], where voxel centres are projected one by one with the same
/// rule as [`crate::carve_reference`].
#[derive(Debug, Clone)]
pub struct OctreeCarver {
    grid: VoxelGrid,
    policy: ViewPolicy,
    projectors: Vec<Projector>,
    /// Per camera, voxel centres in work space are `origin + i·step[0] + j·step[1] + k·step[2]`.
    affine: Vec<GridAffine>,
    sats: Vec<IntegralImage>,
}

/// Work-space coordinates (see `Projector::work_from_camera`) of voxel centres as an affine
/// function of the voxel index.
#[derive(Debug, Clone, Copy)]
struct GridAffine {
    origin: [f64; 3],
    step: [[f64; 3]; 3],
    /// Offset of voxel `v = dx + 4 (dy + 4 dz)` of a leaf from the leaf's first voxel:
    /// `dx · step[0] + dy · step[1] + dz · step[2]`.
    offsets: [[f64; 3]; LEAF_VOXELS],
}

impl GridAffine {
    fn new(p: &Projector, grid: &VoxelGrid) -> Self {
        let c0 = grid.centre(0, 0, 0);
        let origin = p.work_from_camera(p.to_camera([c0.x, c0.y, c0.z]));
        let s = grid.voxel_size_m();
        let step = std::array::from_fn(|axis| {
            let mut d = [0.0; 3];
            d[axis] = s[axis];
            p.work_from_camera(p.rotate(d))
        });
        let offsets = std::array::from_fn(|v| {
            let d = [v % LEAF_EDGE, v / LEAF_EDGE % LEAF_EDGE, v / (LEAF_EDGE * LEAF_EDGE)];
            let [fx, fy, fz] = d.map(|d| d as i64 as f64);
            std::array::from_fn(|c| fx * step[0][c] + fy * step[1][c] + fz * step[2][c])
        });
        Self { origin, step, offsets }
    }

    #[inline(always)]
    fn at(&self, i: usize, j: usize, k: usize) -> [f64; 3] {
        // Through i64: an unsigned 64-bit → f64 conversion is several instructions on x86-64.
        self.at_f64(&[i as i64 as f64, j as i64 as f64, k as i64 as f64])
    }

    /// As [`GridAffine::at`] with the index already in floating point.
    #[inline(always)]
    fn at_f64(&self, index: &[f64; 3]) -> [f64; 3] {
        let [i, j, k] = *index;
        let (o, s) = (&self.origin, &self.step);
        [
            o[0] + i * s[0][0] + j * s[1][0] + k * s[2][0],
            o[1] + i * s[0][1] + j * s[1][1] + k * s[2][1],
            o[2] + i * s[0][2] + j * s[1][2] + k * s[2][2],
        ]
    }
}

impl OctreeCarver {
    /// Prepares the carver for `rig` and `grid`.
    pub fn new(grid: &VoxelGrid, rig: &CameraRig, policy: ViewPolicy) -> Result<Self, HullError> {
        if rig.len() > MAX_CAMERAS {
            return Err(HullError::TooManyCameras { cameras: rig.len(), max: MAX_CAMERAS });
        }
        Ok(Self {
            grid: *grid,
            policy,
            affine: rig.cameras.iter().map(|c| GridAffine::new(&Projector::new(c), grid)).collect(),
            projectors: rig.cameras.iter().map(Projector::new).collect(),
            sats: rig
                .cameras
                .iter()
                .map(|c| IntegralImage::with_capacity(c.width as usize, c.height as usize))
                .collect(),
        })
    }

    /// The grid this carver fills.
    pub fn grid(&self) -> &VoxelGrid {
        &self.grid
    }

    /// Carves `masks` (one per camera, rig order) into `out`, which is overwritten.
    pub fn carve(&mut self, masks: &[Mask], out: &mut Occupancy) -> Result<(), HullError> {
        self.carve_active(masks, &[true; MAX_CAMERAS][..masks.len().min(MAX_CAMERAS)], out)
    }

    /// As [`OctreeCarver::carve`], with only the cameras whose `active` flag is set (rig order,
    /// one per camera): an inactive camera is treated as seeing no voxel, so the
    /// [`ViewPolicy`] counts only the active ones (a failed camera must not carve). The
    /// inactive cameras' masks must still have their camera's size; their content is ignored.
    /// Same result as [`crate::carve_reference_active`].
    pub fn carve_active(
        &mut self,
        masks: &[Mask],
        active: &[bool],
        out: &mut Occupancy,
    ) -> Result<(), HullError> {
        if masks.len() != self.projectors.len() {
            return Err(HullError::MaskCount { cameras: self.projectors.len(), masks: masks.len() });
        }
        for (index, (p, m)) in self.projectors.iter().zip(masks).enumerate() {
            if m.width() != p.width as usize || m.height() != p.height as usize {
                return Err(HullError::MaskSize {
                    camera: index,
                    expected: (p.width as usize, p.height as usize),
                    actual: (m.width(), m.height()),
                });
            }
        }
        if out.resolution() != self.grid.resolution() {
            return Err(HullError::OccupancySize {
                grid: self.grid.resolution(),
                occupancy: out.resolution(),
            });
        }
        if active.len() != masks.len() {
            return Err(HullError::ActiveCount { cameras: masks.len(), flags: active.len() });
        }
        for ((sat, mask), _) in self.sats.iter_mut().zip(masks).zip(active).filter(|(_, a)| **a) {
            sat.rebuild(mask);
        }
        let [nx, ny, nz] = self.grid.resolution();
        let wpr = out.words_per_row();
        let slab_words = wpr * ny * TOP_EDGE;
        let mut root =
            CamStates { ids: [0; MAX_CAMERAS], sets: [ANY; MAX_CAMERAS], n: 0, hits: 0, misses: 0 };
        for c in (0..masks.len()).filter(|&c| active[c]) {
            root.ids[root.n] = c as u8;
            root.n += 1;
        }
        let this = &*self;
        out.words_mut().par_chunks_mut(slab_words).enumerate().for_each(|(s, slab)| {
            slab.fill(0);
            let k0 = s * TOP_EDGE;
            let k1 = (k0 + TOP_EDGE).min(nz);
            let mut ctx = Ctx { carver: this, masks, slab, wpr, ny, k_base: k0, last_reject: 0 };
            for j0 in (0..ny).step_by(TOP_EDGE) {
                for i0 in (0..nx).step_by(TOP_EDGE) {
                    let node =
                        Node { lo: [i0, j0, k0], hi: [(i0 + TOP_EDGE).min(nx), (j0 + TOP_EDGE).min(ny), k1] };
                    ctx.visit(node, &root);
                }
            }
        });
        Ok(())
    }
}

/// Per-slab carving state.
struct Ctx<'a> {
    carver: &'a OctreeCarver,
    masks: &'a [Mask],
    slab: &'a mut [u64],
    wpr: usize,
    ny: usize,
    k_base: usize,
    /// The camera whose silhouette last emptied a node.
    last_reject: u8,
}

impl Ctx<'_> {
    fn fill(&mut self, node: &Node) {
        for k in node.lo[2]..node.hi[2] {
            for j in node.lo[1]..node.hi[1] {
                let row = (k - self.k_base) * self.ny + j;
                Occupancy::fill_row_range(self.slab, self.wpr, row, node.lo[0], node.hi[0]);
            }
        }
    }

    /// What the centres of `node` can be in camera `cam`.
    #[inline]
    fn classify(&self, cam: usize, lo: &[f64; 3], extent: &[f64; 3]) -> u8 {
        let p = &self.carver.projectors[cam];
        let g = &self.carver.affine[cam];
        let base = g.at_f64(lo);
        let span = |axis: usize| -> [f64; 3] {
            let n = extent[axis];
            let s = g.step[axis];
            [s[0] * n, s[1] * n, s[2] * n]
        };
        let (dx, dy, dz) = (span(0), span(1), span(2));
        let rect = if p.is_distorted() {
            let add = |p: [f64; 3], d: [f64; 3]| [p[0] + d[0], p[1] + d[1], p[2] + d[2]];
            let c1 = add(base, dx);
            let c2 = add(base, dy);
            let c3 = add(c1, dy);
            let cc = [base, c1, c2, c3, add(base, dz), add(c1, dz), add(c2, dz), add(c3, dz)];
            match p.footprint(&cc) {
                Ok(r) => r,
                Err(true) => return UNSEEN,
                Err(false) => return ANY,
            }
        } else {
            // Work space is K·p: a corner's pixel is (q0, q1) / q2 with q = centre ± half spans.
            // x − x_c = (δ0 − x_c δ2) / (q2_c + δ2), whose numerator over the box's corners is
            // at most Σ|h0 − x_c h2| and whose denominator is at least q2_c − Σ|h2|: a
            // rectangle around the centre's pixel that contains all 8 corners' pixels, at
            // 2 divisions instead of 8 (and looser than their bounding box by the relative depth
            // spread, ~1 % for the smallest nodes).
            let h = [
                [dx[0] * 0.5, dx[1] * 0.5, dx[2] * 0.5],
                [dy[0] * 0.5, dy[1] * 0.5, dy[2] * 0.5],
                [dz[0] * 0.5, dz[1] * 0.5, dz[2] * 0.5],
            ];
            let qc = [
                base[0] + h[0][0] + h[1][0] + h[2][0],
                base[1] + h[0][1] + h[1][1] + h[2][1],
                base[2] + h[0][2] + h[1][2] + h[2][2],
            ];
            let depth_spread = h[0][2].abs() + h[1][2].abs() + h[2][2].abs();
            let min_depth = qc[2] - depth_spread;
            if min_depth <= MIN_FAST_DEPTH_M {
                if qc[2] + depth_spread <= 0.0 {
                    return UNSEEN;
                }
                return ANY;
            }
            let inv = 1.0 / qc[2];
            let (xc, yc) = (qc[0] * inv, qc[1] * inv);
            let nx = (h[0][0] - xc * h[0][2]).abs()
                + (h[1][0] - xc * h[1][2]).abs()
                + (h[2][0] - xc * h[2][2]).abs();
            let ny = (h[0][1] - yc * h[0][2]).abs()
                + (h[1][1] - yc * h[1][2]).abs()
                + (h[2][1] - yc * h[2][2]).abs();
            let inv_min = 1.0 / min_depth;
            let (rx, ry) = (nx * inv_min, ny * inv_min);
            PixelRect {
                x0: floor_i64(xc - rx + 0.5 - FOOTPRINT_SLACK_PX),
                x1: floor_i64(xc + rx + 0.5 + FOOTPRINT_SLACK_PX),
                y0: floor_i64(yc - ry + 0.5 - FOOTPRINT_SLACK_PX),
                y1: floor_i64(yc + ry + 0.5 + FOOTPRINT_SLACK_PX),
            }
        };
        let (w, h) = (i64::from(p.width), i64::from(p.height));
        if rect.x1 < 0 || rect.y1 < 0 || rect.x0 >= w || rect.y0 >= h {
            return UNSEEN;
        }
        let clipped = PixelRect {
            x0: rect.x0.max(0),
            y0: rect.y0.max(0),
            x1: rect.x1.min(w - 1),
            y1: rect.y1.min(h - 1),
        };
        let area = ((clipped.x1 - clipped.x0 + 1) * (clipped.y1 - clipped.y0 + 1)) as u64;
        let sum = self.carver.sats[cam].sum(&clipped);
        let seen = if sum == 0 {
            MISS
        } else if sum == area {
            HIT
        } else {
            MISS | HIT
        };
        if clipped == rect { seen } else { seen | UNSEEN }
    }

    fn visit(&mut self, node: Node, parent: &CamStates) {
        let policy = self.carver.policy;
        let (a, b) = (node.lo, node.hi);
        let size = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        // Try first the camera that rejected the previous node: neighbours tend to fall outside
        // the same silhouette, and one rejection ends the node.
        let mut order = *parent;
        if let Some(p) = order.ids[..order.n].iter().position(|&c| c == self.last_reject) {
            order.ids.swap(0, p);
            order.sets.swap(0, p);
        }
        let parent = &order;
        // The node's lowest voxel and its extent minus one, as floats, shared by every camera.
        let lo_f = [a[0] as i64 as f64, a[1] as i64 as f64, a[2] as i64 as f64];
        let extent_f =
            [(size[0] - 1) as i64 as f64, (size[1] - 1) as i64 as f64, (size[2] - 1) as i64 as f64];
        let mut st = CamStates {
            ids: [0; MAX_CAMERAS],
            sets: [0; MAX_CAMERAS],
            n: 0,
            hits: parent.hits,
            misses: parent.misses,
        };
        // Hits still possible from cameras not yet classified at this node.
        let mut rest_hit = parent.sets[..parent.n].iter().filter(|s| *s & HIT != 0).count();
        let (mut open_hit, mut open_miss) = (0, 0);
        for idx in 0..parent.n {
            let cam = parent.ids[idx] as usize;
            let pset = parent.sets[idx];
            if pset & HIT != 0 {
                rest_hit -= 1;
            }
            // A child's centres are a subset of its parent's.
            let set = match self.classify(cam, &lo_f, &extent_f) & pset {
                0 => pset,
                s => s,
            };
            match set {
                HIT => st.hits += 1,
                MISS => st.misses += 1,
                UNSEEN => {}
                s => {
                    st.ids[st.n] = cam as u8;
                    st.sets[st.n] = s;
                    st.n += 1;
                    open_hit += usize::from(s & HIT != 0);
                    open_miss += usize::from(s & MISS != 0);
                }
            }
            if st.misses > policy.max_misses || st.hits + open_hit + rest_hit < policy.min_views {
                if set == MISS {
                    self.last_reject = cam as u8;
                }
                return; // empty whatever the other cameras say
            }
        }
        if st.hits >= policy.min_views && st.misses + open_miss <= policy.max_misses {
            self.fill(&node);
            return;
        }
        if size.iter().all(|s| *s <= LEAF_EDGE) {
            self.leaf(&node, &st);
            return;
        }
        let mid = [a[0] + size[0].div_ceil(2), a[1] + size[1].div_ceil(2), a[2] + size[2].div_ceil(2)];
        for octant in 0..8 {
            let mut child = node;
            let mut empty = false;
            for (axis, &m) in mid.iter().enumerate() {
                if octant >> axis & 1 == 0 {
                    child.hi[axis] = m;
                } else {
                    child.lo[axis] = m;
                }
                empty |= child.lo[axis] >= child.hi[axis];
            }
            if !empty {
                self.visit(child, &st);
            }
        }
    }

    /// Decides each voxel of a node of at most [`LEAF_EDGE`]³ = 64 voxels, one open camera at
    /// a time: the centres' pixels are looked up (the projection steps along x by one add), and
    /// hits and misses are counted bit-sliced, 64 voxels per word operation. Stops once every
    /// voxel is rejected.
    fn leaf(&mut self, node: &Node, st: &CamStates) {
        let policy = self.carver.policy;
        let (a, b) = (node.lo, node.hi);
        let size = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        // Voxel (dx, dy, dz) is bit dx + 4 (dy + 4 dz).
        let row_bits = (1u64 << size[0]) - 1;
        let mut alive = 0u64;
        for dz in 0..size[2] {
            for dy in 0..size[1] {
                alive |= row_bits << (LEAF_EDGE * (dy + LEAF_EDGE * dz));
            }
        }
        // The parent checked st.misses ≤ max_misses.
        let allowed_misses = policy.max_misses - st.misses;
        let needed_hits = policy.min_views.saturating_sub(st.hits);
        let (mut hits, mut misses) = (BitCounter::default(), BitCounter::default());
        for (&cam, &set) in st.ids[..st.n].iter().zip(&st.sets[..st.n]) {
            let cam = cam as usize;
            let p = &self.carver.projectors[cam];
            let g = &self.carver.affine[cam];
            let mask = &self.masks[cam];
            let (bits, bits_per_row) = (mask.words(), mask.words_per_row() * 64);
            let base = g.at(a[0], a[1], a[2]);
            let (mut hit, mut seen) = (0u64, 0u64);
            if !p.is_distorted() && set & UNSEEN == 0 {
                // Every centre of the node projects into the image (its footprint did, unclipped,
                // in front of the camera): no visibility test. Work space is K·p, so a pixel is
                // two divisions away; only live voxels are projected.
                let off = &g.offsets;
                let mut live = alive;
                while live != 0 {
                    let v = live.trailing_zeros() as usize;
                    live &= live - 1;
                    let o = &off[v];
                    let q = [base[0] + o[0], base[1] + o[1], base[2] + o[2]];
                    let inv = 1.0 / q[2];
                    let (x, y) = ((q[0] * inv + 0.5) as u32 as usize, (q[1] * inv + 0.5) as u32 as usize);
                    let e = y * bits_per_row + x;
                    hit |= bits.get(e >> 6).map_or(0, |w| (w >> (e & 63)) & 1) << v;
                }
                seen = alive;
            } else {
                for dz in 0..size[2] {
                    for dy in 0..size[1] {
                        let (fy, fz) = (dy as i64 as f64, dz as i64 as f64);
                        let mut q: [f64; 3] =
                            std::array::from_fn(|c| base[c] + fy * g.step[1][c] + fz * g.step[2][c]);
                        let row0 = LEAF_EDGE * (dy + LEAF_EDGE * dz);
                        for dx in 0..size[0] {
                            let v = row0 + dx;
                            if alive >> v & 1 == 1
                                && let Some((px, py)) = p.pixel_from_work(q)
                                && let (Some(x), Some(y)) =
                                    (pixel_of(px, p.width_f), pixel_of(py, p.height_f))
                            {
                                let e = y as usize * bits_per_row + x as usize;
                                seen |= 1 << v;
                                hit |= ((bits[e >> 6] >> (e & 63)) & 1) << v;
                            }
                            q = [q[0] + g.step[0][0], q[1] + g.step[0][1], q[2] + g.step[0][2]];
                        }
                    }
                }
            }
            hits.add(hit);
            misses.add(seen & !hit);
            alive &= !misses.at_least(allowed_misses + 1);
            if alive == 0 {
                self.last_reject = cam as u8;
                return;
            }
        }
        let keep = alive & hits.at_least(needed_hits);
        if keep == 0 {
            return;
        }
        for dz in 0..size[2] {
            for dy in 0..size[1] {
                let row_keep = (keep >> (LEAF_EDGE * (dy + LEAF_EDGE * dz))) & row_bits;
                if row_keep == 0 {
                    continue;
                }
                let row = (a[2] + dz - self.k_base) * self.ny + a[1] + dy;
                let (w, shift) = (a[0] / 64, a[0] % 64);
                self.slab[row * self.wpr + w] |= row_keep << shift;
                if shift + size[0] > 64 {
                    self.slab[row * self.wpr + w + 1] |= row_keep >> (64 - shift);
                }
            }
        }
    }
}

/// Convenience: builds an [`OctreeCarver`] and carves once (use the carver itself in a frame
/// loop).
pub fn carve_octree(
    grid: &VoxelGrid,
    rig: &CameraRig,
    masks: &[Mask],
    policy: ViewPolicy,
    out: &mut Occupancy,
) -> Result<(), HullError> {
    check_masks(rig, masks)?;
    OctreeCarver::new(grid, rig, policy)?.carve(masks, out)
}
