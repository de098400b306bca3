//! A background plate from a recording in which the person never leaves the view (no
//! empty-scene frames, e.g. the pose2sim ski-simulator clips): the per-pixel temporal median
//! learns a person who stays near one place as background, so the median is taken only
//! over the frames in which the pixel is *away from the person*.
//!
//! # Method ("least-foreground" samples)
//! The frames are time-ordered samples of the recording (say every 4th frame). For each
//! sample `t`:
//! 1. **motion**: pixels whose colour differs from sample `t − 1` or `t + 1` by more than
//!    [`RecordingPlateConfig::motion_threshold_levels`] (summed over the three channels);
//! 2. on a grid of [`RecordingPlateConfig::cell_px`]-pixel cells, a cell moves when it holds
//!    at least [`RecordingPlateConfig::cell_min_moving_px`] moving pixels;
//! 3. the **person envelope** of the sample: the moving cells, dilated by
//!    [`RecordingPlateConfig::envelope_radius_cells`] cells (a person's uniform skin or
//!    clothing produces motion only at its edges), with the holes filled (cells not
//!    4-connected to the image border through cells outside the envelope: the still
//!    interior of the body).
//!
//! A pixel's plate colour is the per-channel (lower) median over the samples in which its
//! cell is outside the envelope (*resolved* pixels). A pixel inside the envelope in every
//! sample falls back to the samples in which it is outside the undilated envelope, and
//! then to all samples (the plain median): such pixels are *unresolved*, the person (or
//! something moving) covered them all along, and they are reported in
//! [`RecordingPlate::resolved`].
//!
//! # What it assumes
//! The person moves enough over the recording that most of the background behind them is
//! seen at some time, and the rest of the scene is still (a second person walking through
//! is excluded like the first: they move). Slow global light changes are not modelled.

use crate::SilhouetteError;
use voxtrack_core::{Mask, RgbImage};

/// Settings of [`plate_from_recording`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RecordingPlateConfig {
    /// A pixel moves between two samples when its colour changes by more than this,
    /// levels summed over the channels (default 40: well above compressed-video noise).
    pub motion_threshold_levels: u32,
    /// Side of a cell, pixels (default 8).
    pub cell_px: usize,
    /// Moving pixels that make a cell move (default 6 of 64).
    pub cell_min_moving_px: u32,
    /// Dilation of the moving cells, cells (default 3).
    pub envelope_radius_cells: usize,
}

impl Default for RecordingPlateConfig {
    fn default() -> Self {
        Self { motion_threshold_levels: 40, cell_px: 8, cell_min_moving_px: 6, envelope_radius_cells: 3 }
    }
}

/// Fewest samples [`plate_from_recording`] accepts (motion needs a neighbour on each side).
pub const MIN_RECORDING_SAMPLES: usize = 3;

/// The result of [`plate_from_recording`].
#[derive(Debug, Clone)]
pub struct RecordingPlate {
    /// The background plate.
    pub plate: RgbImage,
    /// Pixels whose plate colour comes from samples outside the person envelope.
    pub resolved: Mask,
    /// Per pixel, row-major: the samples outside the envelope.
    pub clean_samples: Vec<u16>,
}

impl RecordingPlate {
    /// Fraction of the pixels that are resolved.
    pub fn resolved_fraction(&self) -> f64 {
        let n = self.plate.width() * self.plate.height();
        if n == 0 { 0.0 } else { self.resolved.count_ones() as f64 / n as f64 }
    }
}

/// Cell grid of one size.
#[derive(Debug, Clone, Copy)]
struct Grid {
    w: usize,
    h: usize,
}

/// Dilates `cells` by `r` (Chebyshev distance), into `out`.
fn dilate(cells: &[bool], grid: Grid, r: usize, out: &mut [bool]) {
    for cy in 0..grid.h {
        for cx in 0..grid.w {
            let (y0, y1) = (cy.saturating_sub(r), (cy + r + 1).min(grid.h));
            let (x0, x1) = (cx.saturating_sub(r), (cx + r + 1).min(grid.w));
            out[cy * grid.w + cx] =
                (y0..y1).any(|y| cells[y * grid.w + x0..y * grid.w + x1].iter().any(|&c| c));
        }
    }
}

/// Sets the holes of `cells` (cells outside it not 4-connected to the border through
/// cells outside it); `seen` and `stack` are scratch.
fn fill_holes(cells: &mut [bool], grid: Grid, seen: &mut Vec<bool>, stack: &mut Vec<usize>) {
    seen.clear();
    seen.resize(cells.len(), false);
    stack.clear();
    for cy in 0..grid.h {
        for cx in 0..grid.w {
            let border = cy == 0 || cx == 0 || cy + 1 == grid.h || cx + 1 == grid.w;
            let c = cy * grid.w + cx;
            if border && !cells[c] && !seen[c] {
                seen[c] = true;
                stack.push(c);
            }
        }
    }
    while let Some(c) = stack.pop() {
        let (cx, cy) = (c % grid.w, c / grid.w);
        let mut visit = |n: usize| {
            if !cells[n] && !seen[n] {
                seen[n] = true;
                stack.push(n);
            }
        };
        if cx > 0 {
            visit(c - 1);
        }
        if cx + 1 < grid.w {
            visit(c + 1);
        }
        if cy > 0 {
            visit(c - grid.w);
        }
        if cy + 1 < grid.h {
            visit(c + grid.w);
        }
    }
    for (cell, &s) in cells.iter_mut().zip(seen.iter()) {
        *cell = !s;
    }
}

/// A background plate from time-ordered samples of a recording in which the person is
/// always in view (see the module docs). Errors: fewer than [`MIN_RECORDING_SAMPLES`]
/// samples, an empty image, sizes that differ, or a zero `cell_px`.
pub fn plate_from_recording(
    frames: &[RgbImage],
    config: &RecordingPlateConfig,
) -> Result<RecordingPlate, SilhouetteError> {
    if frames.len() < MIN_RECORDING_SAMPLES {
        return Err(SilhouetteError::InvalidConfig {
            field: "frames",
            value: frames.len() as f64,
            reason: "a recording plate needs at least 3 samples",
        });
    }
    if config.cell_px == 0 {
        return Err(SilhouetteError::InvalidConfig { field: "cell_px", value: 0.0, reason: "must be > 0" });
    }
    let (w, h) = (frames[0].width(), frames[0].height());
    if w == 0 || h == 0 {
        return Err(SilhouetteError::EmptyImage { width: w, height: h });
    }
    if let Some(f) = frames.iter().find(|f| (f.width(), f.height()) != (w, h)) {
        return Err(SilhouetteError::SizeChanged {
            expected_width: w,
            expected_height: h,
            actual_width: f.width(),
            actual_height: f.height(),
        });
    }
    let n = frames.len();
    let cell = config.cell_px;
    let grid = Grid { w: w.div_ceil(cell), h: h.div_ceil(cell) };
    let cells = grid.w * grid.h;
    // Per sample: outside the dilated envelope (`free`) and outside the undilated one.
    let mut free = vec![false; n * cells];
    let mut free_core = vec![false; n * cells];
    let mut moving = vec![0u32; cells];
    let mut core = vec![false; cells];
    let mut envelope = vec![false; cells];
    let (mut seen, mut stack) = (Vec::new(), Vec::new());
    for t in 0..n {
        moving.fill(0);
        let raw = frames[t].as_raw();
        let neighbours: Vec<&[u8]> = [t.checked_sub(1), (t + 1 < n).then_some(t + 1)]
            .into_iter()
            .flatten()
            .map(|u| frames[u].as_raw())
            .collect();
        for y in 0..h {
            for x in 0..w {
                let i = 3 * (y * w + x);
                let changed = neighbours.iter().any(|other| {
                    let d: u32 = (0..3).map(|c| u32::from(raw[i + c].abs_diff(other[i + c]))).sum();
                    d > config.motion_threshold_levels
                });
                moving[(y / cell) * grid.w + x / cell] += u32::from(changed);
            }
        }
        for (c, &m) in core.iter_mut().zip(&moving) {
            *c = m >= config.cell_min_moving_px;
        }
        dilate(&core, grid, config.envelope_radius_cells, &mut envelope);
        fill_holes(&mut envelope, grid, &mut seen, &mut stack);
        fill_holes(&mut core, grid, &mut seen, &mut stack);
        for c in 0..cells {
            free[t * cells + c] = !envelope[c];
            free_core[t * cells + c] = !core[c];
        }
    }
    let mut plate = RgbImage::new(w, h);
    let mut resolved = Mask::new(w, h);
    let mut clean_samples = vec![0u16; w * h];
    let raws: Vec<&[u8]> = frames.iter().map(RgbImage::as_raw).collect();
    let mut scratch: Vec<u8> = Vec::with_capacity(n);
    let out = plate.as_raw_mut();
    for y in 0..h {
        for x in 0..w {
            let c = (y / cell) * grid.w + x / cell;
            let clean = (0..n).filter(|&t| free[t * cells + c]).count();
            clean_samples[y * w + x] = clean.min(usize::from(u16::MAX)) as u16;
            let chosen: &[bool] = if clean > 0 {
                resolved.set(x, y, true);
                &free
            } else if (0..n).any(|t| free_core[t * cells + c]) {
                &free_core
            } else {
                &[]
            };
            let i = 3 * (y * w + x);
            for ch in 0..3 {
                scratch.clear();
                scratch.extend(
                    (0..n).filter(|&t| chosen.is_empty() || chosen[t * cells + c]).map(|t| raws[t][i + ch]),
                );
                let mid = (scratch.len() - 1) / 2;
                out[i + ch] = *scratch.select_nth_unstable(mid).1;
            }
        }
    }
    Ok(RecordingPlate { plate, resolved, clean_samples })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    /// A textured scene with a "person" (a striped bar) that stands over x 20..36 in most
    /// samples and steps aside to x 60..76 in a few: the median learns the person, the
    /// recording plate does not.
    #[test]
    fn person_who_mostly_stands_still_is_not_learned() {
        let (w, h) = (96, 48);
        let background: Vec<u8> = (0..w * h * 3).map(|i| (60 + (i * 7) % 50) as u8).collect();
        let frames: Vec<RgbImage> = (0..21)
            .map(|t| {
                let mut image = RgbImage::from_raw(w, h, background.clone()).unwrap();
                // Sways by a pixel or two (motion at the edges), away at samples 8..12.
                let x0 = if (8..12).contains(&t) { 60 } else { 20 + t % 3 };
                for y in 8..40 {
                    for x in x0..x0 + 16 {
                        image.put(x, y, if (y / 4) % 2 == 0 { [220, 40, 40] } else { [200, 60, 50] });
                    }
                }
                image
            })
            .collect();
        let median = {
            let mut v: Vec<u8> = frames.iter().map(|f| f.get(28, 20).unwrap()[0]).collect();
            v.sort_unstable();
            v[(v.len() - 1) / 2]
        };
        assert!(median >= 200, "the plain median learns the person ({median})");
        let result = plate_from_recording(&frames, &RecordingPlateConfig::default()).unwrap();
        for (x, y) in [(28, 20), (24, 12), (34, 36)] {
            let i = 3 * (y * w + x);
            let empty = [background[i], background[i + 1], background[i + 2]];
            assert_eq!(result.plate.get(x, y), Some(empty), "pixel ({x}, {y})");
            assert!(result.resolved.get(x, y));
        }
        assert!(result.resolved_fraction() > 0.99, "{}", result.resolved_fraction());
        assert!(plate_from_recording(&frames[..2], &RecordingPlateConfig::default()).is_err());
    }
}
