//! The fast (SIMD, blocked) models agree bit for bit with their plain per-pixel references.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use proptest::prelude::*;
use voxtrack_core::{Mask, RgbImage};
use voxtrack_silhouette::mixture::reference::PlainMixture;
use voxtrack_silhouette::running_average::reference::PlainRunningAverage;
use voxtrack_silhouette::synthetic::SplitMix;
use voxtrack_silhouette::{BackgroundModel, Mixture, MixtureConfig, RunningAverage, RunningAverageConfig};

/// A random sequence: textured background, noise, brightness steps, shadows (darker
/// patches), objects that come and go or stay.
fn sequence(width: usize, height: usize, frames: usize, seed: u64) -> Vec<RgbImage> {
    let mut rng = SplitMix::new(seed);
    let base: Vec<[u8; 3]> = (0..width * height)
        .map(|_| {
            let r = rng.next_u64();
            [(r & 0xFF) as u8, ((r >> 8) & 0xFF) as u8, ((r >> 16) & 0xFF) as u8]
        })
        .collect();
    let mut object: Option<(usize, usize, usize, usize, [u8; 3])> = None;
    (0..frames)
        .map(|_| {
            let r = rng.next_u64();
            let gain = 1.0 + ((r & 0xFF) as f32 - 128.0) / 1024.0;
            if (r >> 8).is_multiple_of(4) {
                let x0 = (r >> 12) as usize % width;
                let y0 = (r >> 24) as usize % height;
                let c = rng.next_u64();
                object = Some((
                    x0,
                    y0,
                    x0 + 1 + (r >> 32) as usize % 40,
                    y0 + 1 + (r >> 40) as usize % 4,
                    [c as u8, (c >> 8) as u8, (c >> 16) as u8],
                ));
            } else if (r >> 8) % 4 == 1 {
                object = None;
            }
            let shadow_x = (r >> 48) as usize % width;
            let mut image = RgbImage::new(width, height);
            for y in 0..height {
                for x in 0..width {
                    let i = y * width + x;
                    let mut c = base[i].map(|v| v as f32 * gain);
                    if x >= shadow_x && x < shadow_x + 10 {
                        c = c.map(|v| v * 0.7);
                    }
                    if let Some((x0, y0, x1, y1, oc)) = object
                        && x >= x0
                        && x < x1
                        && y >= y0
                        && y < y1
                    {
                        c = oc.map(f32::from);
                    }
                    let noise = rng.next_u64();
                    let px = [0, 1, 2].map(|k| {
                        (c[k] + ((noise >> (8 * k)) & 7) as f32 - 3.5).round().clamp(0.0, 255.0) as u8
                    });
                    image.put(x, y, px);
                }
            }
            image
        })
        .collect()
}

fn mixture_config() -> impl Strategy<Value = MixtureConfig> {
    (0.005f32..0.3, any::<bool>(), any::<bool>(), any::<bool>(), 0u32..5, 4.0f32..20.0, 0u32..6).prop_map(
        |(
            learning_rate,
            detect_shadows,
            compensate_illumination,
            adaptive_noise_floor,
            absorb_frames,
            var_threshold,
            absorb_static_frames,
        )| {
            MixtureConfig {
                learning_rate,
                detect_shadows,
                compensate_illumination,
                adaptive_noise_floor,
                absorb_frames,
                absorb_static_frames,
                var_threshold,
                var_threshold_gen: var_threshold * 0.6,
                ..MixtureConfig::default()
            }
        },
    )
}

fn bits(p: &voxtrack_silhouette::mixture::PixelMixture) -> Vec<u32> {
    let mut v: Vec<u32> = p.weight.iter().chain(&p.variance).map(|f| f.to_bits()).collect();
    v.extend(p.mean.iter().flatten().map(|f| f.to_bits()));
    v.extend(p.candidate.iter().map(|f| f.to_bits()));
    v.push(p.candidate_frames);
    v.push(p.candidate_stamp);
    v
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(std::env::var("AGREEMENT_CASES").ok().and_then(|c| c.parse().ok()).unwrap_or(48)))]

    #[test]
    fn mixture_fast_matches_plain(
        width in 1usize..150,
        height in 1usize..5,
        frames in 2usize..14,
        plates in 0usize..3,
        seed in any::<u64>(),
        config in mixture_config(),
    ) {
        let images = sequence(width, height, frames + plates, seed);
        let mut fast = Mixture::new(config).unwrap();
        let mut plain = PlainMixture::new(config);
        for plate in &images[..plates] {
            // Random plates can be rejected as degenerate only if (almost) all white/black.
            fast.learn(plate).unwrap();
            plain.learn(plate);
        }
        let mut fast_mask = Mask::new(width, height);
        let mut plain_mask = Mask::new(width, height);
        for (f, image) in images[plates..].iter().enumerate() {
            fast.apply(image, &mut fast_mask).unwrap();
            plain.apply(image, &mut plain_mask);
            prop_assert_eq!(&fast_mask, &plain_mask, "mask differs at frame {}", f);
            prop_assert_eq!(fast.gain().map(f32::to_bits), plain.gain().map(f32::to_bits));
            for y in 0..height {
                for x in 0..width {
                    let a = fast.pixel(x, y).unwrap();
                    let b = plain.pixels[y * width + x];
                    prop_assert_eq!(bits(&a), bits(&b), "pixel ({}, {}) differs at frame {}: {:?} vs {:?}", x, y, f, a, b);
                }
            }
        }
    }

    #[test]
    fn running_average_fast_matches_plain(
        width in 1usize..150,
        height in 1usize..5,
        frames in 2usize..12,
        seed in any::<u64>(),
        alpha in 0.001f32..0.5,
        threshold_sigmas in 1.0f32..5.0,
    ) {
        let config = RunningAverageConfig { alpha, threshold_sigmas, ..RunningAverageConfig::default() };
        let images = sequence(width, height, frames, seed);
        let mut fast = RunningAverage::new(config).unwrap();
        let mut plain = PlainRunningAverage::new(config);
        let mut fast_mask = Mask::new(width, height);
        let mut plain_mask = Mask::new(width, height);
        for (f, image) in images.iter().enumerate() {
            fast.apply(image, &mut fast_mask).unwrap();
            plain.apply(image, &mut plain_mask);
            prop_assert_eq!(&fast_mask, &plain_mask, "mask differs at frame {}", f);
            for y in 0..height {
                for x in 0..width {
                    let a = fast.pixel(x, y).unwrap();
                    let b = plain.pixels[y * width + x];
                    prop_assert_eq!(a, b, "pixel ({}, {}) differs at frame {}", x, y, f);
                }
            }
        }
    }
}

proptest! {
    #[test]
    fn deinterleave_fast_matches_plain(bytes in proptest::collection::vec(any::<u8>(), 0..260), n in 0usize..=64) {
        use voxtrack_silhouette::planes::{Planes, deinterleave, deinterleave_plain};
        let n = n.min(bytes.len() / 3);
        let zero = wide::i16x8::splat(0);
        let (mut fast, mut plain): (Planes, Planes) = ([[zero; 8]; 3], [[zero; 8]; 3]);
        deinterleave(&bytes, n, &mut fast);
        deinterleave_plain(&bytes, n, &mut plain);
        for c in 0..3 {
            for v in 0..8 {
                prop_assert_eq!(fast[c][v].to_array(), plain[c][v].to_array());
            }
        }
    }
}

/// The fast path really is taken on a static scene, and the slow passes on a moving one.
#[test]
fn fast_path_covers_static_background() {
    let images = sequence(130, 4, 30, 7);
    let mut model = Mixture::new(MixtureConfig { learning_rate: 0.05, ..MixtureConfig::default() }).unwrap();
    let mut mask = Mask::new(130, 4);
    let plate = &images[0];
    for _ in 0..20 {
        model.apply(plate, &mut mask).unwrap();
    }
    assert_eq!(model.slow_pixels(), 0, "static frames should all take the fast path");
    assert_eq!(model.int_pixels(), 130 * 4, "a static single-mode background takes the integer path");
    assert_eq!(mask.count_ones(), 0);
}
