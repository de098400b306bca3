//! Instruction counts per VGA frame (load-independent, unlike CPU time): runs one model on
//! the benchmark sequence of [`voxtrack_silhouette::bench`], with the timed frames inside
//! `timed_frames`, for callgrind to count.
//!
//! ```text
//! cargo build --release -p voxtrack-silhouette --example instructions
//! valgrind --tool=callgrind --toggle-collect='*timed_frames*' --callgrind-out-file=/tmp/cg.out \
//!     target/release/examples/instructions average 50
//! callgrind_annotate /tmp/cg.out | head     # total Ir / 50 = instructions per frame
//! ```
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use voxtrack_core::{Mask, RgbImage};
use voxtrack_silhouette::{
    BackgroundModel, Mixture, MixtureConfig, RunningAverage, RunningAverageConfig, bench,
};

#[inline(never)]
fn timed_frames(model: &mut dyn BackgroundModel, images: &[RgbImage], mask: &mut Mask, frames: usize) {
    for i in bench::WARMUP_FRAMES..bench::WARMUP_FRAMES + frames {
        model.apply(&images[bench::bench_frame(i)], mask).unwrap();
    }
}

fn main() {
    let name = std::env::args().nth(1).unwrap_or_else(|| "average".into());
    let frames: usize = std::env::args().nth(2).and_then(|a| a.parse().ok()).unwrap_or(50);
    let mut model: Box<dyn BackgroundModel> = match name.as_str() {
        "average" => Box::new(RunningAverage::new(RunningAverageConfig::default()).unwrap()),
        "mixture" => Box::new(Mixture::new(MixtureConfig::default()).unwrap()),
        other => panic!("unknown model {other} (average, mixture)"),
    };
    let (plate, images) = bench::vga_frames(bench::BENCH_FRAMES);
    model.learn(&plate).unwrap();
    let mut mask = Mask::new(plate.width(), plate.height());
    for i in 0..bench::WARMUP_FRAMES {
        model.apply(&images[bench::bench_frame(i)], &mut mask).unwrap();
    }
    timed_frames(model.as_mut(), &images, &mut mask, frames);
    println!("{name}: {frames} frames, {} foreground px in the last", mask.count_ones());
}
