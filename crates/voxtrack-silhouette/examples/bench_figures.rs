//! The figures `voxtrack bench` reports for this stage, with the baseline beside them, and
//! which paths the mixture's pixels took on the benchmark sequence.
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
    let mut model = Mixture::new(MixtureConfig::default()).unwrap();
    model.learn(&plate).unwrap();
    let mut mask = Mask::new(plate.width(), plate.height());
    let frames = 2 * bench::BENCH_FRAMES;
    let (mut int, mut slow, mut plain) = (0, 0, 0);
    for i in 0..frames {
        model.apply(&images[bench::bench_frame(i)], &mut mask).unwrap();
        int += model.int_pixels();
        slow += model.slow_pixels();
        plain += model.plain_pixels();
    }
    let pixels = (frames * plate.width() * plate.height()) as f64;
    println!(
        "mixture paths over {frames} frames: integer {:.1} %, f32 fast {:.1} %, slow {:.1} % (plain step {:.2} %)",
        100.0 * int as f64 / pixels,
        100.0 * (pixels - int as f64 - slow as f64) / pixels,
        100.0 * slow as f64 / pixels,
        100.0 * plain as f64 / pixels,
    );
}
