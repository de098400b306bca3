//! Summed-area tables (integral images) of bit-packed masks, cropped to the silhouette.

use voxtrack_core::Mask;

use crate::project::PixelRect;

/// `BYTE_PREFIX[b][i]`: set bits among bits `0..=i` of the byte `b`.
const BYTE_PREFIX: [[u32; 8]; 256] = {
    let mut table = [[0u32; 8]; 256];
    let mut b = 0;
    while b < 256 {
        let mut i = 0;
        let mut count = 0;
        while i < 8 {
            count += (b >> i) & 1;
            table[b][i] = count as u32;
            i += 1;
        }
        b += 1;
    }
    table
};

/// `n ≤ 8` bits of a bit-packed row starting at bit `start` (low bit first; bits past the
/// row's last word read as 0).
#[inline(always)]
fn bits_at(row: &[u64], start: usize, n: usize) -> u8 {
    let (word, shift) = (start / 64, start % 64);
    let lo = row.get(word).map_or(0, |w| w >> shift);
    let hi = if shift > 64 - n { row.get(word + 1).map_or(0, |w| w << (64 - shift)) } else { 0 };
    ((lo | hi) & ((1u64 << n) - 1)) as u8
}

/// A summed-area table over the bounding box of a mask's set pixels (everything outside it is
/// known to be zero, so the table costs the silhouette's box, not the image).
#[derive(Debug, Clone, Default)]
pub(crate) struct IntegralImage {
    /// Crop origin and size, pixels.
    x0: i64,
    y0: i64,
    w: i64,
    h: i64,
    /// `data[(y + 1) * (w + 1) + x + 1]` = set pixels in crop columns `0..=x`, rows `0..=y`.
    data: Vec<u32>,
    /// Scratch: prefix counts of one row.
    row_sum: Vec<u32>,
}

impl IntegralImage {
    /// A table with room for a mask of this size, so that [`IntegralImage::rebuild`] never
    /// allocates.
    pub(crate) fn with_capacity(width: usize, height: usize) -> Self {
        Self {
            data: Vec::with_capacity((width + 1) * (height + 1)),
            row_sum: Vec::with_capacity(width),
            ..Self::default()
        }
    }

    /// Recomputes the table for `mask`.
    pub(crate) fn rebuild(&mut self, mask: &Mask) {
        let wpr = mask.words_per_row();
        let (mut ymin, mut ymax) = (usize::MAX, 0);
        let (mut wlo, mut whi) = (usize::MAX, 0);
        for y in 0..mask.height() {
            for (w, &word) in mask.row(y).iter().enumerate() {
                if word != 0 {
                    ymin = ymin.min(y);
                    ymax = y;
                    wlo = wlo.min(w);
                    whi = whi.max(w);
                }
            }
        }
        if ymin == usize::MAX || wpr == 0 {
            self.w = 0;
            self.h = 0;
            return;
        }
        let (mut lo_bits, mut hi_bits) = (0u64, 0u64);
        for y in ymin..=ymax {
            let row = mask.row(y);
            lo_bits |= row[wlo];
            hi_bits |= row[whi];
        }
        let (or_words_lo, or_words_hi) = (wlo, whi);
        let xmin = or_words_lo * 64 + lo_bits.trailing_zeros() as usize;
        let xmax = or_words_hi * 64 + 63 - hi_bits.leading_zeros() as usize;
        let (w, h) = (xmax - xmin + 1, ymax - ymin + 1);
        self.x0 = xmin as i64;
        self.y0 = ymin as i64;
        self.w = w as i64;
        self.h = h as i64;
        let stride = w + 1;
        // Row 0 and column 0 are the zero border; every other entry is written below, so the
        // table is not cleared (that memset cost as much as the sums).
        self.data.resize(stride * (h + 1), 0);
        self.data[..stride].fill(0);
        self.row_sum.clear();
        self.row_sum.resize(w, 0);
        for y in 0..h {
            let row = mask.row(ymin + y);
            // Prefix counts of the row, a word at a time, then one vectorizable add per pixel.
            // Eight pixels at a time: the byte's prefix counts from a table, plus the count so
            // far (one vectorizable add of eight lanes).
            let mut running = 0u32;
            let mut chunks = self.row_sum.chunks_exact_mut(8);
            let mut px = xmin;
            for out in &mut chunks {
                let byte = bits_at(row, px, 8);
                let prefix = &BYTE_PREFIX[byte as usize];
                for (o, p) in out.iter_mut().zip(prefix) {
                    *o = running + p;
                }
                running += byte.count_ones();
                px += 8;
            }
            let tail = chunks.into_remainder();
            if !tail.is_empty() {
                let byte = bits_at(row, px, tail.len());
                for (o, p) in tail.iter_mut().zip(&BYTE_PREFIX[byte as usize]) {
                    *o = running + p;
                }
            }
            let (prev, cur) = self.data.split_at_mut((y + 1) * stride);
            let prev = &prev[y * stride + 1..y * stride + stride];
            cur[0] = 0;
            let cur = &mut cur[1..stride];
            for ((c, p), s) in cur.iter_mut().zip(prev).zip(&self.row_sum) {
                *c = p + s;
            }
        }
    }

    /// Set pixels in the inclusive rectangle (already clipped to the image).
    #[inline]
    pub(crate) fn sum(&self, r: &PixelRect) -> u64 {
        let x0 = (r.x0 - self.x0).max(0);
        let y0 = (r.y0 - self.y0).max(0);
        let x1 = (r.x1 - self.x0).min(self.w - 1);
        let y1 = (r.y1 - self.y0).min(self.h - 1);
        if x0 > x1 || y0 > y1 {
            return 0;
        }
        let stride = (self.w + 1) as usize;
        let (x0, y0, x1, y1) = (x0 as usize, y0 as usize, x1 as usize + 1, y1 as usize + 1);
        let d = &self.data;
        u64::from(d[y1 * stride + x1]) + u64::from(d[y0 * stride + x0])
            - u64::from(d[y0 * stride + x1])
            - u64::from(d[y1 * stride + x0])
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn sum_matches_counting(w in 1usize..150, h in 1usize..40, seed in any::<u64>(), density in 0u32..4,
                                 a in 0i64..160, b in 0i64..160, c in 0i64..50, d in 0i64..50) {
            let mask = Mask::from_fn(w, h, |x, y| {
                let v = (x as u64 * 31 + y as u64 * 1009).wrapping_mul(seed | 1).rotate_left(17).wrapping_mul(0x9E37_79B9_7F4A_7C15);
                (v >> 62) < u64::from(density)
            });
            let mut sat = IntegralImage::with_capacity(w, h);
            // A previous, different table must leave nothing behind.
            sat.rebuild(&Mask::from_fn(w, h, |x, y| (x * 3 + y) % 5 == 0));
            sat.rebuild(&mask);
            let r = PixelRect { x0: a.min(b).min(w as i64 - 1), x1: a.max(b).min(w as i64 - 1),
                                y0: c.min(d).min(h as i64 - 1), y1: c.max(d).min(h as i64 - 1) };
            let mut expected = 0u64;
            for y in r.y0..=r.y1 { for x in r.x0..=r.x1 { expected += u64::from(mask.get(x as usize, y as usize)); } }
            prop_assert_eq!(sat.sum(&r), expected);
        }
    }
}
