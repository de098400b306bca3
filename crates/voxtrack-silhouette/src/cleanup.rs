//! Silhouette clean-up on bit-packed masks (thesis §2.2.2 and §4.1): remove isolated
//! pixels, optionally cut thin lines by opening, fill small gaps by closing, keep the
//! components that matter.
//!
//! Conventions: 8-connectivity; structuring element of the closing is the square
//! `(2r+1) × (2r+1)` (r passes of 3 × 3); dilation sees outside the image as empty and
//! erosion sees it as set, so a closing never removes pixels (it is extensive) and does not
//! eat a silhouette that touches the border.
//!
//! The fast versions work on whole `u64` words (shifts with carries between words, rows
//! ORed/ANDed) and on runs of set bits (union-find over runs for the components);
//! [`reference`](mod@reference) holds per-pixel versions, and property tests check they agree exactly.

use crate::SilhouetteError;
use voxtrack_core::Mask;

/// Settings of the clean-up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CleanupConfig {
    /// Clear set pixels with no set 8-neighbour (default true).
    pub remove_isolated: bool,
    /// Radius of an opening before the closing, pixels; 0 = none (default 0). An opening
    /// removes lines thinner than `2r + 1` (edges that moved between plate and video) and
    /// cuts them from the silhouette.
    pub opening_radius_px: usize,
    /// Radius of the closing, pixels; 0 = no closing (default 1).
    pub closing_radius_px: usize,
    /// Drop components smaller than this many pixels (default 64).
    pub min_component_area_px: usize,
    /// Drop components smaller than this fraction of the largest (default 0.1; 0 keeps all,
    /// 1 keeps only the largest and its equals).
    pub keep_fraction_of_largest: f32,
}

impl Default for CleanupConfig {
    fn default() -> Self {
        Self {
            remove_isolated: true,
            opening_radius_px: 0,
            closing_radius_px: 1,
            min_component_area_px: 64,
            keep_fraction_of_largest: 0.1,
        }
    }
}

impl CleanupConfig {
    /// No clean-up at all.
    pub fn none() -> Self {
        Self {
            remove_isolated: false,
            opening_radius_px: 0,
            closing_radius_px: 0,
            min_component_area_px: 0,
            keep_fraction_of_largest: 0.0,
        }
    }

    /// Checks the ranges of the settings.
    pub fn validate(&self) -> Result<(), SilhouetteError> {
        if !(0.0..=1.0).contains(&self.keep_fraction_of_largest) {
            return Err(SilhouetteError::InvalidConfig {
                field: "keep_fraction_of_largest",
                value: f64::from(self.keep_fraction_of_largest),
                reason: "must be in [0, 1]",
            });
        }
        Ok(())
    }
}

/// Mask of the valid bits of a row's last word.
fn last_word_mask(width: usize) -> u64 {
    match width % 64 {
        0 => u64::MAX,
        r => (1u64 << r) - 1,
    }
}

/// Horizontal 3-wide OR of one row (outside = 0) into `out`.
#[inline]
fn dilate_row(row: &[u64], out: &mut [u64], last_mask: u64) {
    let n = row.len();
    for j in 0..n {
        let w = row[j];
        let left = if j > 0 { row[j - 1] >> 63 } else { 0 };
        let right = if j + 1 < n { row[j + 1] << 63 } else { 0 };
        out[j] = w | (w << 1) | left | (w >> 1) | right;
    }
    if let Some(last) = out.last_mut() {
        *last &= last_mask;
    }
}

/// Set pixels with at least one set 8-neighbour, into `dst` (same size as `src`).
pub fn remove_isolated(src: &Mask, dst: &mut Mask, scratch: &mut Vec<u64>) {
    let (width, height, wpr) = (src.width(), src.height(), src.words_per_row());
    let last = last_word_mask(width);
    scratch.clear();
    scratch.resize(wpr * height, 0);
    for y in 0..height {
        dilate_row(src.row(y), &mut scratch[y * wpr..(y + 1) * wpr], last);
    }
    for y in 0..height {
        let center = src.row(y);
        let out = dst.row_mut(y);
        for j in 0..wpr {
            let w = center[j];
            let left = if j > 0 { center[j - 1] >> 63 } else { 0 };
            let right = if j + 1 < wpr { center[j + 1] << 63 } else { 0 };
            let mut neighbours = (w << 1) | left | (w >> 1) | right;
            if y > 0 {
                neighbours |= scratch[(y - 1) * wpr + j];
            }
            if y + 1 < height {
                neighbours |= scratch[(y + 1) * wpr + j];
            }
            out[j] = w & neighbours;
        }
    }
}

/// 3 × 3 dilation (outside = empty) of `src` into `dst`; `invert` dilates the complement
/// instead (for erosion), `scratch` holds one dilated row per image row.
fn dilate3(src: &Mask, dst: &mut Mask, scratch: &mut Vec<u64>, invert: bool) {
    let (width, height, wpr) = (src.width(), src.height(), src.words_per_row());
    let last = last_word_mask(width);
    scratch.clear();
    scratch.resize(wpr * height, 0);
    let mut row_buf = [0u64; 64];
    for y in 0..height {
        let out = &mut scratch[y * wpr..(y + 1) * wpr];
        if invert && wpr <= row_buf.len() {
            let row = &mut row_buf[..wpr];
            for (r, &w) in row.iter_mut().zip(src.row(y)) {
                *r = !w;
            }
            if let Some(l) = row.last_mut() {
                *l &= last;
            }
            dilate_row(row, out, last);
        } else if invert {
            let row: Vec<u64> = src.row(y).iter().map(|w| !w).collect();
            let mut row = row;
            if let Some(l) = row.last_mut() {
                *l &= last;
            }
            dilate_row(&row, out, last);
        } else {
            dilate_row(src.row(y), out, last);
        }
    }
    for y in 0..height {
        let out = dst.row_mut(y);
        for j in 0..wpr {
            let mut w = scratch[y * wpr + j];
            if y > 0 {
                w |= scratch[(y - 1) * wpr + j];
            }
            if y + 1 < height {
                w |= scratch[(y + 1) * wpr + j];
            }
            out[j] = if invert { !w } else { w };
        }
        if invert && let Some(l) = out.last_mut() {
            *l &= last;
        }
    }
}

/// 3 × 3 dilation of `src` into `dst` (outside = empty).
pub fn dilate(src: &Mask, dst: &mut Mask, scratch: &mut Vec<u64>) {
    dilate3(src, dst, scratch, false);
}

/// 3 × 3 erosion of `src` into `dst` (outside = set).
pub fn erode(src: &Mask, dst: &mut Mask, scratch: &mut Vec<u64>) {
    dilate3(src, dst, scratch, true);
}

/// Closing by the `(2r+1)²` square, in place; `tmp` must have the mask's size.
pub fn close(mask: &mut Mask, radius_px: usize, tmp: &mut Mask, scratch: &mut Vec<u64>) {
    for _ in 0..radius_px {
        dilate(mask, tmp, scratch);
        copy_mask(tmp, mask);
    }
    for _ in 0..radius_px {
        erode(mask, tmp, scratch);
        copy_mask(tmp, mask);
    }
}

/// Opening by the `(2r+1)²` square, in place; `tmp` must have the mask's size.
pub fn open(mask: &mut Mask, radius_px: usize, tmp: &mut Mask, scratch: &mut Vec<u64>) {
    for _ in 0..radius_px {
        erode(mask, tmp, scratch);
        copy_mask(tmp, mask);
    }
    for _ in 0..radius_px {
        dilate(mask, tmp, scratch);
        copy_mask(tmp, mask);
    }
}

fn copy_mask(src: &Mask, dst: &mut Mask) {
    for y in 0..src.height() {
        dst.row_mut(y).copy_from_slice(src.row(y));
    }
}

/// A run of set pixels `[start, end)` in row `y`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Run {
    pub(crate) y: usize,
    pub(crate) start: usize,
    pub(crate) end: usize,
}

/// Reusable buffers of [`keep_components`].
#[derive(Debug, Clone, Default)]
pub struct ComponentScratch {
    runs: Vec<Run>,
    row_first: Vec<usize>,
    parent: Vec<u32>,
    area: Vec<usize>,
}

/// What [`keep_components`] found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ComponentStats {
    /// Components before filtering.
    pub components: usize,
    /// Components kept.
    pub kept: usize,
    /// Area of the largest component, pixels.
    pub largest_area_px: usize,
}

/// Union-find root of `i`, halving the path (labels are `u32` indices into `parent`).
pub(crate) fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let p = parent[i as usize];
        parent[i as usize] = parent[p as usize];
        i = p;
    }
    i
}

/// Joins the sets of `a` and `b`; the smaller root index becomes the root.
pub(crate) fn union(parent: &mut [u32], a: u32, b: u32) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra != rb {
        let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
        parent[hi as usize] = lo;
    }
}

/// Appends the runs of set bits of one row.
pub(crate) fn push_runs(row: &[u64], y: usize, width: usize, runs: &mut Vec<Run>) {
    let mut open: Option<usize> = None;
    for (j, &word) in row.iter().enumerate() {
        let base = j * 64;
        let mut bit = 0u32;
        while bit < 64 {
            let rest = word >> bit;
            match open {
                Some(start) => {
                    let ones = (!rest).trailing_zeros();
                    if bit + ones >= 64 {
                        break;
                    }
                    runs.push(Run { y, start, end: base + (bit + ones) as usize });
                    open = None;
                    bit += ones;
                }
                None => {
                    if rest == 0 {
                        break;
                    }
                    let zeros = rest.trailing_zeros();
                    open = Some(base + (bit + zeros) as usize);
                    bit += zeros;
                }
            }
        }
    }
    if let Some(start) = open {
        runs.push(Run { y, start, end: width });
    }
}

/// Keeps the 8-connected components with at least `min_area_px` pixels and at least
/// `keep_fraction` of the largest component's area; clears the others, in place.
pub fn keep_components(
    mask: &mut Mask,
    min_area_px: usize,
    keep_fraction: f32,
    scratch: &mut ComponentScratch,
) -> ComponentStats {
    let ComponentScratch { runs, row_first, parent, area } = scratch;
    runs.clear();
    row_first.clear();
    for y in 0..mask.height() {
        row_first.push(runs.len());
        push_runs(mask.row(y), y, mask.width(), runs);
    }
    row_first.push(runs.len());
    parent.clear();
    parent.extend(0..runs.len() as u32);
    for y in 1..mask.height() {
        let (prev, cur) = (row_first[y - 1]..row_first[y], row_first[y]..row_first[y + 1]);
        let mut p = prev.start;
        for c in cur {
            // Skip previous runs that end before this one can touch them (8-connectivity).
            while p < prev.end && runs[p].end < runs[c].start {
                p += 1;
            }
            let mut q = p;
            while q < prev.end && runs[q].start <= runs[c].end {
                union(parent, c as u32, q as u32);
                q += 1;
            }
        }
    }
    area.clear();
    area.resize(runs.len(), 0);
    let mut stats = ComponentStats::default();
    for i in 0..runs.len() {
        let root = find(parent, i as u32) as usize;
        if root == i {
            stats.components += 1;
        }
        area[root] += runs[i].end - runs[i].start;
    }
    stats.largest_area_px = area.iter().copied().max().unwrap_or(0);
    let threshold = (keep_fraction as f64 * stats.largest_area_px as f64).ceil() as usize;
    let threshold = threshold.max(min_area_px);
    for (i, &a) in area.iter().enumerate() {
        if parent[i] == i as u32 && a >= threshold && a > 0 {
            stats.kept += 1;
        }
    }
    if stats.kept == stats.components {
        return stats;
    }
    for y in 0..mask.height() {
        mask.row_mut(y).fill(0);
    }
    for i in 0..runs.len() {
        let root = parent[i] as usize;
        let root = if parent[root] as usize == root { root } else { find(parent, i as u32) as usize };
        if area[root] >= threshold {
            set_run(mask.row_mut(runs[i].y), runs[i].start, runs[i].end);
        }
    }
    stats
}

/// Sets bits `[start, end)` of a row.
fn set_run(row: &mut [u64], start: usize, end: usize) {
    let (first, last) = (start / 64, (end - 1) / 64);
    for (j, word) in row.iter_mut().enumerate().take(last + 1).skip(first) {
        let lo = if j == first { start % 64 } else { 0 };
        let hi = if j == last { (end - 1) % 64 + 1 } else { 64 };
        let bits = if hi - lo == 64 { u64::MAX } else { ((1u64 << (hi - lo)) - 1) << lo };
        *word |= bits;
    }
}

/// The clean-up pipeline with its scratch buffers (allocated once per size).
#[derive(Debug, Clone)]
pub struct Cleaner {
    config: CleanupConfig,
    tmp: Mask,
    words: Vec<u64>,
    components: ComponentScratch,
    last_stats: ComponentStats,
}

impl Cleaner {
    /// A cleaner with the given settings (checked).
    pub fn new(config: CleanupConfig) -> Result<Self, SilhouetteError> {
        config.validate()?;
        Ok(Self {
            config,
            tmp: Mask::new(0, 0),
            words: Vec::new(),
            components: ComponentScratch::default(),
            last_stats: ComponentStats::default(),
        })
    }

    /// The settings.
    pub fn config(&self) -> &CleanupConfig {
        &self.config
    }

    /// Component statistics of the last [`clean`](Self::clean).
    pub fn last_stats(&self) -> ComponentStats {
        self.last_stats
    }

    /// Cleans `mask` in place: isolated pixels, opening, closing, components (in that order).
    pub fn clean(&mut self, mask: &mut Mask) {
        if (self.tmp.width(), self.tmp.height()) != (mask.width(), mask.height()) {
            self.tmp = Mask::new(mask.width(), mask.height());
        }
        if self.config.remove_isolated {
            remove_isolated(mask, &mut self.tmp, &mut self.words);
            copy_mask(&self.tmp, mask);
        }
        open(mask, self.config.opening_radius_px, &mut self.tmp, &mut self.words);
        close(mask, self.config.closing_radius_px, &mut self.tmp, &mut self.words);
        self.last_stats =
            if self.config.min_component_area_px > 0 || self.config.keep_fraction_of_largest > 0.0 {
                keep_components(
                    mask,
                    self.config.min_component_area_px,
                    self.config.keep_fraction_of_largest,
                    &mut self.components,
                )
            } else {
                ComponentStats::default()
            };
    }
}

pub mod reference {
    //! Per-pixel versions of the clean-up operations: the references for the word-parallel
    //! ones.

    use voxtrack_core::Mask;

    /// Clears set pixels without a set 8-neighbour.
    pub fn remove_isolated(src: &Mask) -> Mask {
        let (w, h) = (src.width() as i64, src.height() as i64);
        Mask::from_fn(src.width(), src.height(), |x, y| {
            if !src.get(x, y) {
                return false;
            }
            for dy in -1i64..=1 {
                for dx in -1i64..=1 {
                    let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                    if (dx, dy) != (0, 0)
                        && nx >= 0
                        && ny >= 0
                        && nx < w
                        && ny < h
                        && src.get(nx as usize, ny as usize)
                    {
                        return true;
                    }
                }
            }
            false
        })
    }

    /// 3 × 3 dilation, outside empty.
    pub fn dilate(src: &Mask) -> Mask {
        let (w, h) = (src.width() as i64, src.height() as i64);
        Mask::from_fn(src.width(), src.height(), |x, y| {
            (-1i64..=1).any(|dy| {
                (-1i64..=1).any(|dx| {
                    let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                    nx >= 0 && ny >= 0 && nx < w && ny < h && src.get(nx as usize, ny as usize)
                })
            })
        })
    }

    /// 3 × 3 erosion, outside set.
    pub fn erode(src: &Mask) -> Mask {
        let (w, h) = (src.width() as i64, src.height() as i64);
        Mask::from_fn(src.width(), src.height(), |x, y| {
            (-1i64..=1).all(|dy| {
                (-1i64..=1).all(|dx| {
                    let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                    !(nx >= 0 && ny >= 0 && nx < w && ny < h) || src.get(nx as usize, ny as usize)
                })
            })
        })
    }

    /// Closing by the `(2r+1)²` square.
    pub fn close(src: &Mask, radius_px: usize) -> Mask {
        let mut m = src.clone();
        for _ in 0..radius_px {
            m = dilate(&m);
        }
        for _ in 0..radius_px {
            m = erode(&m);
        }
        m
    }

    /// Opening by the `(2r+1)²` square.
    pub fn open(src: &Mask, radius_px: usize) -> Mask {
        let mut m = src.clone();
        for _ in 0..radius_px {
            m = erode(&m);
        }
        for _ in 0..radius_px {
            m = dilate(&m);
        }
        m
    }

    /// Flood-fill labelling (8-connected), then the same keep rule as the fast version.
    pub fn keep_components(src: &Mask, min_area_px: usize, keep_fraction: f32) -> Mask {
        let (w, h) = (src.width(), src.height());
        let mut label = vec![usize::MAX; w * h];
        let mut areas = Vec::new();
        let mut stack = Vec::new();
        for y in 0..h {
            for x in 0..w {
                if !src.get(x, y) || label[y * w + x] != usize::MAX {
                    continue;
                }
                let id = areas.len();
                let mut area = 0;
                label[y * w + x] = id;
                stack.push((x, y));
                while let Some((cx, cy)) = stack.pop() {
                    area += 1;
                    for ny in cy.saturating_sub(1)..=(cy + 1).min(h - 1) {
                        for nx in cx.saturating_sub(1)..=(cx + 1).min(w - 1) {
                            if src.get(nx, ny) && label[ny * w + nx] == usize::MAX {
                                label[ny * w + nx] = id;
                                stack.push((nx, ny));
                            }
                        }
                    }
                }
                areas.push(area);
            }
        }
        let largest = areas.iter().copied().max().unwrap_or(0);
        let threshold = ((keep_fraction as f64 * largest as f64).ceil() as usize).max(min_area_px);
        Mask::from_fn(w, h, |x, y| {
            let l = label[y * w + x];
            l != usize::MAX && areas[l] >= threshold
        })
    }
}
