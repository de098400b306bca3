//! The figures `voxtrack bench` reports for this stage, with the baseline beside them.
//!
//! `cargo run --release -p voxtrack-silhouette --example bench_figures [-- ITERATIONS]`
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used)]

use voxtrack_silhouette::bench;

fn main() {
    let iterations: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(200);
    let baseline = bench::time_abs_diff_baseline_vga_ms(iterations);
    let average = bench::time_running_average_vga_ms(iterations).unwrap();
    let mixture = bench::time_mixture_vga_ms(iterations).unwrap();
    let cpu = if bench::thread_cpu_ns().is_some() { "on-CPU" } else { "wall" };
    println!("silhouette_abs_diff_baseline_vga_ms {baseline:.3}  ({cpu}, {iterations} frames)");
    println!("silhouette_running_average_vga_ms   {average:.3}  ({:.2}x baseline)", average / baseline);
    println!("silhouette_mixture_vga_ms           {mixture:.3}  ({:.2}x baseline)", mixture / baseline);
}
