//! Timings on a seeded synthetic VGA frame, for `voxtrack bench` (criterion benches hold
//! the detailed figures). Each function times single-threaded calls on the calling thread
//! and returns the mean milliseconds per frame, measured as the thread's on-CPU time
//! (Linux `/proc/thread-self/schedstat`, so other processes sharing the cores do not count)
//! or, where that file is missing, wall-clock time.

use crate::SilhouetteError;
use crate::mixture::{Mixture, MixtureConfig};
use crate::model::BackgroundModel;
use crate::running_average::{RunningAverage, RunningAverageConfig};
use crate::synthetic::{SceneConfig, SyntheticScene};
use std::time::Instant;
use voxtrack_core::{Mask, RgbImage};

/// Seed of the benchmark scene.
pub const BENCH_SEED: u64 = 42;
/// Consecutive frames of the benchmark sequence (timed calls go back and forth through
/// them, see [`bench_frame`]).
pub const BENCH_FRAMES: usize = 32;

/// The frame of the `i`-th timed call: forwards through the sequence, then backwards
/// (0, 1, …, 31, 30, …, 1, 0, 1, …), so the light drift and the figure's motion stay
/// continuous. (Wrapping from the last frame to the first made the light jump by 12.7 %
/// every 32 frames, which spawned spurious modes in a fifth of the pixels: a step, not
/// the drift the scene stands for.)
pub fn bench_frame(i: usize) -> usize {
    let period = 2 * BENCH_FRAMES.max(2) - 2;
    let k = i % period;
    if k < BENCH_FRAMES { k } else { period - k }
}
/// Frames applied before timing starts.
pub const WARMUP_FRAMES: usize = BENCH_FRAMES;
/// Sensor noise of the benchmark scene, levels.
pub const BENCH_NOISE_SIGMA: f32 = 3.0;

/// A VGA plate and `frames` consecutive frames with a walking figure (about 7 % of the
/// pixels), σ = 3 noise, ±20 % light drift and a cast shadow.
pub fn vga_frames(frames: usize) -> (RgbImage, Vec<RgbImage>) {
    let mut config = SceneConfig::hard(640, 480, BENCH_SEED);
    config.distractor_frame = None;
    config.noise_sigma = BENCH_NOISE_SIGMA;
    let scene = SyntheticScene::new(config, 0);
    let plate = scene.background_plate(1);
    let mut truth = Mask::new(0, 0);
    let images = (0..frames.max(1))
        .map(|f| {
            let mut image = RgbImage::new(0, 0);
            scene.render(f, &mut image, &mut truth);
            image
        })
        .collect();
    (plate, images)
}

/// A clock for the calling thread: on-CPU nanoseconds where Linux reports them, else wall.
#[derive(Debug, Clone, Copy)]
pub struct ThreadClock {
    start_cpu_ns: Option<u64>,
    start_wall: Instant,
}

/// Nanoseconds the calling thread has run on a CPU (Linux), if known.
pub fn thread_cpu_ns() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    text.split_whitespace().next()?.parse().ok()
}

impl ThreadClock {
    /// Starts the clock.
    pub fn start() -> Self {
        Self { start_cpu_ns: thread_cpu_ns(), start_wall: Instant::now() }
    }

    /// Seconds since `start` (on-CPU when available).
    pub fn elapsed_secs(&self) -> f64 {
        match (self.start_cpu_ns, thread_cpu_ns()) {
            (Some(a), Some(b)) => b.saturating_sub(a) as f64 * 1e-9,
            _ => self.start_wall.elapsed().as_secs_f64(),
        }
    }
}

fn time_model<M: BackgroundModel>(model: &mut M, iterations: usize) -> Result<f64, SilhouetteError> {
    let (plate, images) = vga_frames(BENCH_FRAMES);
    model.learn(&plate)?;
    let mut mask = Mask::new(plate.width(), plate.height());
    for i in 0..WARMUP_FRAMES {
        model.apply(&images[bench_frame(i)], &mut mask)?;
    }
    let clock = ThreadClock::start();
    for i in WARMUP_FRAMES..WARMUP_FRAMES + iterations.max(1) {
        model.apply(&images[bench_frame(i)], &mut mask)?;
    }
    Ok(clock.elapsed_secs() * 1e3 / iterations.max(1) as f64)
}

/// `silhouette_running_average_vga_ms`: running average (default settings) per VGA frame.
pub fn time_running_average_vga_ms(iterations: usize) -> Result<f64, SilhouetteError> {
    time_model(&mut RunningAverage::new(RunningAverageConfig::default())?, iterations)
}

/// `silhouette_mixture_vga_ms`: Gaussian mixture (default settings) per VGA frame.
pub fn time_mixture_vga_ms(iterations: usize) -> Result<f64, SilhouetteError> {
    time_model(&mut Mixture::new(MixtureConfig::default())?, iterations)
}

/// Baseline: the naive per-pixel `|I − B|₁ > T` threshold against a fixed plate.
pub fn time_abs_diff_baseline_vga_ms(iterations: usize) -> f64 {
    let (plate, images) = vga_frames(BENCH_FRAMES);
    let mut mask = Mask::new(plate.width(), plate.height());
    let clock = ThreadClock::start();
    for i in 0..iterations.max(1) {
        abs_diff_threshold(&images[bench_frame(i)], &plate, ABS_DIFF_THRESHOLD, &mut mask);
    }
    clock.elapsed_secs() * 1e3 / iterations.max(1) as f64
}

/// Default threshold of the baseline, levels summed over channels.
pub const ABS_DIFF_THRESHOLD: u32 = 60;

/// The naive baseline: pixel set where `Σ_c |I_c − B_c| > threshold` (per-pixel `set`).
/// Sizes must agree (pixels outside either are ignored).
pub fn abs_diff_threshold(image: &RgbImage, background: &RgbImage, threshold: u32, mask: &mut Mask) {
    let width = image.width();
    for (i, (a, b)) in image.as_raw().chunks_exact(3).zip(background.as_raw().chunks_exact(3)).enumerate() {
        let d: u32 = a.iter().zip(b).map(|(&p, &q)| u32::from(p.abs_diff(q))).sum();
        mask.set(i % width, i / width, d > threshold);
    }
}
