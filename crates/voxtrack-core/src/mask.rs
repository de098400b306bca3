//! Bit-packed binary masks (silhouettes).

/// A binary image packed 64 pixels to a word, each row starting on a word boundary.
///
/// Bit `x % 64` of word `y * words_per_row + x / 64` is pixel (x, y); bits past the
/// width in the last word of a row are always zero.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Mask {
    width: usize,
    height: usize,
    words_per_row: usize,
    words: Vec<u64>,
}

impl Mask {
    /// An all-empty mask.
    pub fn new(width: usize, height: usize) -> Self {
        let words_per_row = width.div_ceil(64);
        Self { width, height, words_per_row, words: vec![0; words_per_row * height] }
    }

    /// A mask from a predicate on pixel coordinates.
    pub fn from_fn(width: usize, height: usize, mut inside: impl FnMut(usize, usize) -> bool) -> Self {
        let mut mask = Self::new(width, height);
        for y in 0..height {
            for x in 0..width {
                if inside(x, y) {
                    mask.set(x, y, true);
                }
            }
        }
        mask
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Words (u64) per row.
    pub fn words_per_row(&self) -> usize {
        self.words_per_row
    }

    /// The packed words, row-major.
    pub fn words(&self) -> &[u64] {
        &self.words
    }

    /// The packed words of row `y`.
    pub fn row(&self, y: usize) -> &[u64] {
        &self.words[y * self.words_per_row..(y + 1) * self.words_per_row]
    }

    /// The packed words of row `y`, mutable. Callers must keep bits past the width zero.
    pub fn row_mut(&mut self, y: usize) -> &mut [u64] {
        &mut self.words[y * self.words_per_row..(y + 1) * self.words_per_row]
    }

    /// Whether pixel (x, y) is set; `false` outside the image.
    #[inline]
    pub fn get(&self, x: usize, y: usize) -> bool {
        if x >= self.width || y >= self.height {
            return false;
        }
        (self.words[y * self.words_per_row + x / 64] >> (x % 64)) & 1 == 1
    }

    /// Sets or clears pixel (x, y); ignored outside the image.
    #[inline]
    pub fn set(&mut self, x: usize, y: usize, value: bool) {
        if x >= self.width || y >= self.height {
            return;
        }
        let word = &mut self.words[y * self.words_per_row + x / 64];
        let bit = 1u64 << (x % 64);
        if value {
            *word |= bit;
        } else {
            *word &= !bit;
        }
    }

    /// Clears every pixel.
    pub fn clear(&mut self) {
        self.words.fill(0);
    }

    /// Number of set pixels.
    pub fn count_ones(&self) -> usize {
        self.words.iter().map(|w| w.count_ones() as usize).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn packed_matches_plain(width in 1usize..150, height in 1usize..20, seed in any::<u64>()) {
            let plain: Vec<bool> = (0..width * height)
                .map(|i| (seed.wrapping_mul(i as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 61) & 1 == 1)
                .collect();
            let mask = Mask::from_fn(width, height, |x, y| plain[y * width + x]);
            for y in 0..height {
                for x in 0..width {
                    prop_assert_eq!(mask.get(x, y), plain[y * width + x]);
                }
            }
            prop_assert_eq!(mask.count_ones(), plain.iter().filter(|b| **b).count());
        }
    }

    #[test]
    fn outside_is_empty_and_ignored() {
        let mut mask = Mask::new(10, 3);
        mask.set(10, 0, true);
        mask.set(0, 3, true);
        assert_eq!(mask.count_ones(), 0);
        assert!(!mask.get(100, 100));
    }
}
