//! The pixel lookup-table carver (thesis §4.2.2, first method): every voxel centre's pixel
//! in every camera is computed once per rig; carving is then one mask-bit lookup per voxel
//! per camera.

use rayon::prelude::*;
use voxtrack_camera::CameraRig;
use voxtrack_core::Mask;

use crate::project::Projector;
use crate::reference::ViewPolicy;
use crate::{HullError, Occupancy, VoxelGrid};

/// Table entry for a voxel centre that a camera does not see.
const UNSEEN_ENTRY: u32 = u32::MAX;
/// x-rows per rayon task.
const ROWS_PER_TASK: usize = 64;

/// Lookup-table carver: 4 bytes per voxel per camera (a 128³ grid with 4 cameras: 32 MiB;
/// 256³ with 8: 512 MiB), streamed once per carve, so it runs at memory bandwidth.
#[derive(Debug, Clone)]
pub struct LutCarver {
    grid: VoxelGrid,
    policy: ViewPolicy,
    sizes: Vec<(usize, usize)>,
    /// Per camera, per voxel (memory order, x fastest): the mask bit index
    /// `y * words_per_row * 64 + x`, or [`UNSEEN_ENTRY`].
    tables: Vec<Vec<u32>>,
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
        for (index, camera) in rig.cameras.iter().enumerate() {
            let bits_per_row = (camera.width as usize).div_ceil(64) * 64;
            if bits_per_row * camera.height as usize >= UNSEEN_ENTRY as usize {
                return Err(HullError::ImageTooLarge {
                    camera: index,
                    width: camera.width,
                    height: camera.height,
                });
            }
            let p = Projector::new(camera);
            let mut table = vec![UNSEEN_ENTRY; nx * ny * nz];
            table.par_chunks_mut(nx).enumerate().for_each(|(row, out)| {
                let (j, k) = (row % ny, row / ny);
                for (i, e) in out.iter_mut().enumerate() {
                    let c = grid.centre(i, j, k);
                    if let Some((x, y)) = p.observe([c.x, c.y, c.z]) {
                        *e = (y as usize * bits_per_row + x as usize) as u32;
                    }
                }
            });
            tables.push(table);
        }
        Ok(Self {
            grid: *grid,
            policy,
            sizes: rig.cameras.iter().map(|c| (c.width as usize, c.height as usize)).collect(),
            tables,
        })
    }

    /// Carves `masks` (one per camera, rig order) into `out`, which is overwritten.
    pub fn carve(&self, masks: &[Mask], out: &mut Occupancy) -> Result<(), HullError> {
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
        let nx = self.grid.resolution()[0];
        let wpr = out.words_per_row();
        let policy = self.policy;
        out.words_mut().par_chunks_mut(wpr * ROWS_PER_TASK).enumerate().for_each(|(task, words)| {
            words.fill(0);
            for (r, row_words) in words.chunks_mut(wpr).enumerate() {
                let base = (task * ROWS_PER_TASK + r) * nx;
                for i in 0..nx {
                    let (mut hits, mut misses) = (0, 0);
                    for (table, mask) in self.tables.iter().zip(masks) {
                        let e = table[base + i];
                        if e != UNSEEN_ENTRY {
                            let e = e as usize;
                            if (mask.words()[e >> 6] >> (e & 63)) & 1 == 1 {
                                hits += 1;
                            } else {
                                misses += 1;
                            }
                        }
                    }
                    if policy.keeps(hits, misses) {
                        row_words[i / 64] |= 1u64 << (i % 64);
                    }
                }
            }
        });
        Ok(())
    }
}
