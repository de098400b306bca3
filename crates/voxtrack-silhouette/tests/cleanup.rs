//! Word-parallel clean-up agrees with the per-pixel references.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use proptest::prelude::*;
use voxtrack_core::Mask;
use voxtrack_silhouette::cleanup::{self, ComponentScratch, reference};
use voxtrack_silhouette::synthetic::SplitMix;
use voxtrack_silhouette::{Cleaner, CleanupConfig};

/// A random mask with blobs and speckle (density in 1/8ths).
fn random_mask(width: usize, height: usize, seed: u64, density: u64) -> Mask {
    let mut rng = SplitMix::new(seed);
    let blobs: Vec<(f32, f32, f32)> = (0..4)
        .map(|_| {
            let r = rng.next_u64();
            ((r % width as u64) as f32, ((r >> 20) % height as u64) as f32, 1.0 + ((r >> 40) % 12) as f32)
        })
        .collect();
    Mask::from_fn(width, height, |x, y| {
        let speckle = rng.next_u64() % 8 < density;
        let blob = blobs.iter().any(|&(cx, cy, r)| {
            let (dx, dy) = (x as f32 - cx, y as f32 - cy);
            dx * dx + dy * dy <= r * r
        });
        blob ^ speckle
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn remove_isolated_matches(width in 1usize..200, height in 1usize..24, seed in any::<u64>(), density in 0u64..4) {
        let src = random_mask(width, height, seed, density);
        let mut dst = Mask::new(width, height);
        cleanup::remove_isolated(&src, &mut dst, &mut Vec::new());
        prop_assert_eq!(dst, reference::remove_isolated(&src));
    }

    #[test]
    fn dilate_erode_match(width in 1usize..200, height in 1usize..24, seed in any::<u64>(), density in 0u64..5) {
        let src = random_mask(width, height, seed, density);
        let mut dst = Mask::new(width, height);
        cleanup::dilate(&src, &mut dst, &mut Vec::new());
        prop_assert_eq!(&dst, &reference::dilate(&src));
        cleanup::erode(&src, &mut dst, &mut Vec::new());
        prop_assert_eq!(&dst, &reference::erode(&src));
    }

    #[test]
    fn close_matches(width in 1usize..150, height in 1usize..20, seed in any::<u64>(), radius in 0usize..4) {
        let src = random_mask(width, height, seed, 2);
        let mut fast = src.clone();
        cleanup::close(&mut fast, radius, &mut Mask::new(width, height), &mut Vec::new());
        let plain = reference::close(&src, radius);
        prop_assert_eq!(&fast, &plain);
        // A closing is extensive.
        for y in 0..height {
            for x in 0..width {
                prop_assert!(!src.get(x, y) || fast.get(x, y));
            }
        }
    }

    #[test]
    fn open_matches(width in 1usize..150, height in 1usize..20, seed in any::<u64>(), radius in 0usize..3) {
        let src = random_mask(width, height, seed, 3);
        let mut fast = src.clone();
        cleanup::open(&mut fast, radius, &mut Mask::new(width, height), &mut Vec::new());
        prop_assert_eq!(&fast, &reference::open(&src, radius));
    }

    #[test]
    fn components_match(
        width in 1usize..200,
        height in 1usize..24,
        seed in any::<u64>(),
        density in 0u64..4,
        min_area in 0usize..30,
        fraction in 0.0f32..1.0,
    ) {
        let src = random_mask(width, height, seed, density);
        let mut fast = src.clone();
        cleanup::keep_components(&mut fast, min_area, fraction, &mut ComponentScratch::default());
        prop_assert_eq!(fast, reference::keep_components(&src, min_area, fraction));
    }
}

#[test]
fn components_across_word_boundaries_are_one() {
    // A horizontal bar crossing three words, and a diagonal chain (8-connected).
    let mask = Mask::from_fn(200, 6, |x, y| (y == 1 && (10..190).contains(&x)) || (x == y + 100 && y >= 2));
    let mut m = mask.clone();
    let stats = cleanup::keep_components(&mut m, 0, 0.0, &mut ComponentScratch::default());
    assert_eq!(stats.components, 1, "bar and diagonal touch diagonally at (101, 1)-(102, 2)");
    assert_eq!(m, mask);
}

#[test]
fn cleaner_keeps_the_person_and_drops_speckle() {
    let person = Mask::from_fn(120, 100, |x, y| {
        let (dx, dy) = (x as f32 - 60.0, y as f32 - 50.0);
        dx * dx / 400.0 + dy * dy / 1600.0 <= 1.0 && !(x == 60 && y == 50)
    });
    let mut noisy = person.clone();
    noisy.set(5, 5, true);
    noisy.set(100, 90, true);
    noisy.set(101, 90, true);
    noisy.set(60, 50, false); // a pinhole
    let mut cleaner = Cleaner::new(CleanupConfig::default()).unwrap();
    cleaner.clean(&mut noisy);
    assert!(!noisy.get(5, 5) && !noisy.get(100, 90) && !noisy.get(101, 90));
    assert!(noisy.get(60, 50), "closing fills the pinhole");
    assert_eq!(cleaner.last_stats().kept, 1);
}

#[test]
fn empty_and_full_masks() {
    let mut cleaner = Cleaner::new(CleanupConfig::default()).unwrap();
    let mut empty = Mask::new(70, 3);
    cleaner.clean(&mut empty);
    assert_eq!(empty.count_ones(), 0);
    let mut full = Mask::from_fn(70, 3, |_, _| true);
    cleaner.clean(&mut full);
    assert_eq!(full.count_ones(), 210);
    let mut zero = Mask::new(0, 0);
    cleaner.clean(&mut zero);
}
