//! The figures `voxtrack bench` reports for this stage, with the baseline beside them.
//!
//! `cargo run --release -p voxtrack-silhouette --example bench_figures [-- ITERATIONS]`
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used)]

use voxtrack_core::Mask;
use voxtrack_silhouette::{BackgroundModel, Mixture, MixtureConfig, bench};

fn main() {
    let iterations: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(200);
    let baseline = bench::time_abs_diff_baseline_vga_ms(iterations);
    let average = bench::time_running_average_vga_ms(iterations).unwrap();
    let mixture = bench::time_mixture_vga_ms(iterations).unwrap();
    let cpu = if bench::thread_cpu_ns().is_some() { "on-CPU" } else { "wall" };
    println!("silhouette_abs_diff_baseline_vga_ms {baseline:.3}  ({cpu}, {iterations} frames)");
    println!("silhouette_running_average_vga_ms   {average:.3}  ({:.2}x baseline)", average / baseline);
    println!("silhouette_mixture_vga_ms           {mixture:.3}  ({:.2}x baseline)", mixture / baseline);
    let (plate, images) = bench::vga_frames(bench::BENCH_FRAMES);
    let absorb: u32 = std::env::var("ABS").ok().and_then(|a| a.parse().ok()).unwrap_or(20);
    let mut model =
        Mixture::new(MixtureConfig { absorb_static_frames: absorb, ..MixtureConfig::default() }).unwrap();
    model.learn(&plate).unwrap();
    let mut mask = Mask::new(plate.width(), plate.height());
    let (mut int, mut slow) = (0, 0);
    for i in 0..2 * bench::BENCH_FRAMES {
        model.apply(&images[i % images.len()], &mut mask).unwrap();
        int += model.int_pixels();
        slow += model.slow_pixels();
        if model.absorbed_pixels() > 0 {
            println!("frame {i}: absorbed {}", model.absorbed_pixels());
        }
    }
    let mut single = 0;
    for y in 0..plate.height() {
        for x in 0..plate.width() {
            let p = model.pixel(x, y).unwrap();
            single += usize::from(p.weight == [1.0, 0.0, 0.0]);
        }
    }
    println!(
        "single-mode pixels {:.1} %, shadow {} fg {}",
        100.0 * single as f64 / (plate.width() * plate.height()) as f64,
        model.shadow_pixels(),
        mask.count_ones()
    );
    let pixels = (2 * bench::BENCH_FRAMES * plate.width() * plate.height()) as f64;
    println!(
        "mixture paths: integer {:.1} %, slow {:.1} %",
        100.0 * int as f64 / pixels,
        100.0 * slow as f64 / pixels
    );
}
