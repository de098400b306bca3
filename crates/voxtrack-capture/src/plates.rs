//! Background plates from several frames: per-pixel temporal median (robust to a person
//! passing through: a pixel's plate is right when it shows the empty scene in more than half
//! the samples) and the plain mean.

use voxtrack_core::RgbImage;

/// Which frames of `count` to sample for a plate: `samples` indices spread evenly, first and
/// last included, sorted, without repeats.
pub fn sample_indices(count: usize, samples: usize) -> Vec<usize> {
    if count == 0 || samples == 0 {
        return Vec::new();
    }
    if samples >= count {
        return (0..count).collect();
    }
    if samples == 1 {
        return vec![count / 2];
    }
    let mut out: Vec<usize> = (0..samples)
        .map(|s| (s as f64 * (count - 1) as f64 / (samples - 1) as f64).round() as usize)
        .collect();
    out.dedup();
    out
}

/// Per-channel temporal median of equally sized images (the lower median for an even count).
/// `None` when `images` is empty or the sizes differ.
pub fn median_plate(images: &[RgbImage]) -> Option<RgbImage> {
    let first = images.first()?;
    let (w, h) = (first.width(), first.height());
    if images.iter().any(|i| i.width() != w || i.height() != h) {
        return None;
    }
    let mut out = RgbImage::new(w, h);
    let n = images.len();
    let mid = (n - 1) / 2;
    // A 256-bin counting select would do fewer comparisons for big `n`; for the 25 samples we
    // take, one reused scratch vector and `select_nth_unstable` is simpler and as fast.
    let mut scratch = vec![0u8; n];
    let raws: Vec<&[u8]> = images.iter().map(RgbImage::as_raw).collect();
    for (i, value) in out.as_raw_mut().iter_mut().enumerate() {
        for (s, raw) in scratch.iter_mut().zip(&raws) {
            *s = raw[i];
        }
        *value = *scratch.select_nth_unstable(mid).1;
    }
    Some(out)
}

/// The plain per-pixel median: sorts every pixel's samples (reference for [`median_plate`]).
pub fn median_plate_reference(images: &[RgbImage]) -> Option<RgbImage> {
    let first = images.first()?;
    let (w, h) = (first.width(), first.height());
    if images.iter().any(|i| i.width() != w || i.height() != h) {
        return None;
    }
    let mut out = RgbImage::new(w, h);
    for y in 0..h {
        for x in 0..w {
            let mut rgb = [0u8; 3];
            for (c, value) in rgb.iter_mut().enumerate() {
                let mut v: Vec<u8> = images.iter().filter_map(|i| i.get(x, y)).map(|p| p[c]).collect();
                v.sort_unstable();
                *value = v[(v.len() - 1) / 2];
            }
            out.put(x, y, rgb);
        }
    }
    Some(out)
}

/// Per-channel mean, rounded. `None` when `images` is empty or the sizes differ.
pub fn mean_plate(images: &[RgbImage]) -> Option<RgbImage> {
    let first = images.first()?;
    let (w, h) = (first.width(), first.height());
    if images.iter().any(|i| i.width() != w || i.height() != h) {
        return None;
    }
    let mut sums = vec![0u32; w * h * 3];
    for image in images {
        for (s, v) in sums.iter_mut().zip(image.as_raw()) {
            *s += u32::from(*v);
        }
    }
    let n = images.len() as u32;
    let mut out = RgbImage::new(w, h);
    for (o, s) in out.as_raw_mut().iter_mut().zip(&sums) {
        *o = ((s + n / 2) / n) as u8;
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use proptest::prelude::*;

    fn image(w: usize, h: usize, data: Vec<u8>) -> RgbImage {
        RgbImage::from_raw(w, h, data).unwrap()
    }

    proptest! {
        #[test]
        fn median_agrees_with_reference(
            w in 1usize..6, h in 1usize..5, n in 1usize..9, seed in any::<u64>()
        ) {
            let mut state = seed | 1;
            let mut next = || { state ^= state << 13; state ^= state >> 7; state ^= state << 17; (state >> 24) as u8 };
            let images: Vec<RgbImage> =
                (0..n).map(|_| image(w, h, (0..w * h * 3).map(|_| next()).collect())).collect();
            prop_assert_eq!(median_plate(&images), median_plate_reference(&images));
        }
    }

    #[test]
    fn median_ignores_a_passer_by_and_mean_does_not() {
        let empty = image(1, 1, vec![10, 20, 30]);
        let person = image(1, 1, vec![200, 200, 200]);
        let images = vec![empty.clone(), person.clone(), empty.clone(), person, empty.clone()];
        assert_eq!(median_plate(&images).unwrap(), empty);
        assert_ne!(mean_plate(&images).unwrap(), empty);
        assert!(median_plate(&[]).is_none());
        assert!(median_plate(&[empty, image(2, 1, vec![0; 6])]).is_none());
    }

    #[test]
    fn samples_spread_evenly() {
        assert_eq!(sample_indices(10, 3), vec![0, 5, 9]);
        assert_eq!(sample_indices(3, 10), vec![0, 1, 2]);
        assert_eq!(sample_indices(0, 3), Vec::<usize>::new());
        assert_eq!(sample_indices(7, 1), vec![3]);
    }
}
