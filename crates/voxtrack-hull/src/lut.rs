//! The pixel lookup-table carver (thesis §4.2.2, first method): every voxel centre's pixel
//! in every camera is computed once per rig; carving is then one mask-bit lookup per voxel
//! per camera.

use rayon::prelude::*;
use voxtrack_camera::CameraRig;
use voxtrack_core::Mask;

use crate::project::Projector;
use crate::reference::ViewPolicy;
use crate::{HullError, Occupancy, VoxelGrid};

/// Table entry for a voxel centre that a camera does not see (any valid bit index: the
/// `seen` bits mask it out, so the lookup needs no branch).
const UNSEEN_ENTRY: u32 = 0;
/// x-rows per rayon task.
const ROWS_PER_TASK: usize = 64;

/// Lookup-table carver: 4 bytes per voxel per camera (a 128³ grid with 4 cameras: 32 MiB;
/// 256³ with 8: 512 MiB), streamed once per carve, so it runs at memory bandwidth.
#[derive(Debug, Clone)]
pub struct LutCarver {
    grid: VoxelGrid,
    policy: ViewPolicy,
    sizes: Vec<(usize, usize)>,
    /// Per camera, per voxel (memory order, x fastest, each x-row padded to a multiple of 64):
    /// the mask bit index `y * words_per_row * 64 + x`, or [`UNSEEN_ENTRY`].
    tables: Vec<Vec<u32>>,
    /// Per camera, which voxel centres it sees, packed like [`Occupancy`].
    seen: Vec<Occupancy>,
    /// Per camera, the current mask unpacked to one byte (0 or 1) per bit of the packed mask,
    /// so that a lookup is one load (rebuilt by every carve; allocated once).
    bytes: Vec<Vec<u8>>,
}

/// Per-voxel counters, bit-sliced: bit `i` of `planes[b]` is bit `b` of voxel `i`'s count.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct BitCounter {
    planes: [u64; COUNTER_PLANES],
}

/// Counter planes: counts up to 63 cameras.
const COUNTER_PLANES: usize = 6;

impl BitCounter {
    #[inline(always)]
    pub(crate) fn add(&mut self, mut bits: u64) {
        for p in &mut self.planes {
            let carry = *p & bits;
            *p ^= bits;
            bits = carry;
        }
    }

    /// Bits whose count is ≥ `k`.
    #[inline(always)]
    pub(crate) fn at_least(&self, k: usize) -> u64 {
        if k == 0 {
            return u64::MAX;
        }
        if k >= 1 << COUNTER_PLANES {
            return 0;
        }
        let (mut greater, mut equal) = (0u64, u64::MAX);
        for b in (0..COUNTER_PLANES).rev() {
            let p = self.planes[b];
            if (k >> b) & 1 == 1 {
                equal &= p;
            } else {
                greater |= equal & p;
                equal &= !p;
            }
        }
        greater | equal
    }
}

impl LutCarver {
    /// Bytes the tables take for this grid and number of cameras.
    pub fn table_bytes(grid: &VoxelGrid, cameras: usize) -> usize {
        grid.voxel_count() * cameras * std::mem::size_of::<u32>()
    }

    /// Precomputes the tables (one projection per voxel per camera).
    pub fn new(grid: &VoxelGrid, rig: &CameraRig, policy: ViewPolicy) -> Result<Self, HullError> {
        let [nx, ny, nz] = grid.resolution();
        let mut tables = Vec::with_capacity(rig.len());
        let mut seen_all = Vec::with_capacity(rig.len());
        for (index, camera) in rig.cameras.iter().enumerate() {
            let bits_per_row = (camera.width as usize).div_ceil(64) * 64;
            if bits_per_row * camera.height as usize > u32::MAX as usize {
                return Err(HullError::ImageTooLarge {
                    camera: index,
                    width: camera.width,
                    height: camera.height,
                });
            }
            let p = Projector::new(camera);
            let row_len = nx.div_ceil(64) * 64;
            let mut table = vec![UNSEEN_ENTRY; row_len * ny * nz];
            let mut seen = Occupancy::new(grid);
            for (row, out) in table.chunks_mut(row_len).enumerate() {
                let (j, k) = (row % ny, row / ny);
                for (i, e) in out.iter_mut().take(nx).enumerate() {
                    let c = grid.centre(i, j, k);
                    if let Some((x, y)) = p.observe([c.x, c.y, c.z]) {
                        *e = (y as usize * bits_per_row + x as usize) as u32;
                        seen.set(i, j, k, true);
                    }
                }
            }
            tables.push(table);
            seen_all.push(seen);
        }
        Ok(Self {
            grid: *grid,
            policy,
            sizes: rig.cameras.iter().map(|c| (c.width as usize, c.height as usize)).collect(),
            bytes: rig
                .cameras
                .iter()
                .map(|c| vec![0u8; (c.width as usize).div_ceil(64) * 64 * c.height as usize])
                .collect(),
            tables,
            seen: seen_all,
        })
    }

    /// Carves `masks` (one per camera, rig order) into `out`, which is overwritten.
    pub fn carve(&mut self, masks: &[Mask], out: &mut Occupancy) -> Result<(), HullError> {
        if masks.len() != self.tables.len() {
            return Err(HullError::MaskCount { cameras: self.tables.len(), masks: masks.len() });
        }
        for (index, (&(w, h), m)) in self.sizes.iter().zip(masks).enumerate() {
            if m.width() != w || m.height() != h {
                return Err(HullError::MaskSize {
                    camera: index,
                    expected: (w, h),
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
        for (bytes, mask) in self.bytes.iter_mut().zip(masks) {
            for (chunk, &word) in bytes.chunks_exact_mut(64).zip(mask.words()) {
                for (t, b) in chunk.iter_mut().enumerate() {
                    *b = ((word >> t) & 1) as u8;
                }
            }
        }
        let this = &*self;
        let wpr = out.words_per_row();
        let policy = self.policy;
        let words_per_task = wpr * ROWS_PER_TASK;
        let nx = self.grid.resolution()[0];
        let last_word_bits = if nx.is_multiple_of(64) { u64::MAX } else { (1u64 << (nx % 64)) - 1 };
        out.words_mut().par_chunks_mut(words_per_task).enumerate().for_each(|(task, words)| {
            for (w, word) in words.iter_mut().enumerate() {
                let global = task * words_per_task + w;
                // 64 voxels at a time: per camera, their mask bits and seen bits.
                let (mut hits, mut misses) = (BitCounter::default(), BitCounter::default());
                for ((table, seen), bytes) in this.tables.iter().zip(&this.seen).zip(&this.bytes) {
                    let entries = &table[global * 64..global * 64 + 64];
                    let mut hit = 0u64;
                    for (t, &e) in entries.iter().enumerate() {
                        hit |= u64::from(bytes[e as usize]) << t;
                    }
                    let seen = seen.words()[global];
                    hits.add(hit & seen);
                    misses.add(!hit & seen);
                }
                // Bits past nx must stay zero (they would pass a policy with min_views = 0).
                let valid = if global % wpr == wpr - 1 { last_word_bits } else { u64::MAX };
                *word = hits.at_least(policy.min_views) & !misses.at_least(policy.max_misses + 1) & valid;
            }
        });
        Ok(())
    }
}
