//! Quick probe: slow-path fraction and timing of the mixture on the bench scene.
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used, clippy::panic)]
use std::time::Instant;
use voxtrack_core::{Mask, RgbImage};
use voxtrack_silhouette::synthetic::{SceneConfig, SyntheticScene};
use voxtrack_silhouette::{BackgroundModel, Mixture, MixtureConfig, RunningAverage, RunningAverageConfig};

fn main() {
    let mut config = SceneConfig::hard(640, 480, 42);
    if std::env::args().nth(1).as_deref() == Some("easy") {
        config.drift_amplitude = 0.0;
        config.noise_sigma = 2.0;
        config.shadow = false;
    }
    let scene = SyntheticScene::new(config, 0);
    let mut frames = Vec::new();
    let mut truth = Mask::new(0, 0);
    for f in 0..40 {
        let mut im = RgbImage::new(0, 0);
        scene.render(f, &mut im, &mut truth);
        if std::env::args().nth(2).as_deref() == Some("plate") {
            im = scene.background_plate(100 + f as u64);
        }
        frames.push(im);
    }
    let mut m = Mixture::new(MixtureConfig::default()).unwrap();
    let mut a = RunningAverage::new(RunningAverageConfig::default()).unwrap();
    for s in 0..10 {
        let p = scene.background_plate(s);
        m.learn(&p).unwrap();
        a.learn(&p).unwrap();
    }
    let mut mask = Mask::new(640, 480);
    for round in 0..3 {
        let t = Instant::now();
        for f in &frames {
            m.apply(f, &mut mask).unwrap();
        }
        let mix = t.elapsed().as_secs_f64() * 1e3 / frames.len() as f64;
        let fg = mask.count_ones();
        let t = Instant::now();
        for f in &frames {
            a.apply(f, &mut mask).unwrap();
        }
        let avg = t.elapsed().as_secs_f64() * 1e3 / frames.len() as f64;
        println!(
            "round {round}: mixture {mix:.3} ms (fg {fg}, shadow {}, slow {}, plain {}, gain {:?}), average {avg:.3} ms (fg {})",
            m.shadow_pixels(),
            m.slow_pixels(),
            m.plain_pixels(),
            m.gain(),
            mask.count_ones()
        );
    }
    println!("truth {}", truth.count_ones());
}
