//! Issue #11 item 5: a long synthetic stream in memory (the embedded choreography looped back
//! and forth, rendered on the fly, nothing kept), with resident memory and error per minute.
//!
//! ```sh
//! cargo build --release -p voxtrack --example long_run
//! nice target/release/examples/long_run [--minutes 30] [--cameras 4] [--width 640 --height 480] \
//!     [--resolution 128] [--frames N] > long_run.log
//! ```
//!
//! Prints one line per minute of stream (1800 frames at 30 fps) and a summary: RSS growth
//! after the first minute, and the MPJPE of the first and last minutes.

use voxtrack::robustness::{IntervalReport, LongRunConfig, SceneOptions, run_long};

/// Resident memory may grow by at most this fraction after the first minute (issue #11).
const MAX_RSS_GROWTH: f64 = 0.05;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut scene = SceneOptions::default();
    let mut minutes = 30.0_f64;
    let mut frames: Option<usize> = None;
    let mut args = std::env::args().skip(1);
    while let Some(flag) = args.next() {
        let mut value = || args.next().ok_or_else(|| format!("{flag} needs a value"));
        match flag.as_str() {
            "--minutes" => minutes = value()?.parse()?,
            "--cameras" => scene.cameras = value()?.parse()?,
            "--width" => scene.width_px = value()?.parse()?,
            "--height" => scene.height_px = value()?.parse()?,
            "--resolution" => scene.resolution = value()?.parse()?,
            "--frames" => frames = Some(value()?.parse()?),
            "--seed" => scene.seed = value()?.parse()?,
            other => return Err(format!("unknown argument {other}").into()),
        }
    }
    let motion = voxtrack::synth::demo_choreography();
    let fps = motion.fps();
    let per_minute = (60.0 * fps).round() as usize;
    let frames = frames.unwrap_or((minutes * 60.0 * fps).round() as usize);
    println!(
        "long run: {frames} frames ({:.1} min at {fps} fps) of the embedded choreography looped back and forth; \
         {} cameras {}x{}, {}^3 voxels, every stage (render, silhouettes, health, hull, fit, filter)",
        frames as f64 / fps / 60.0,
        scene.cameras,
        scene.width_px,
        scene.height_px,
        scene.resolution
    );
    println!("minute  frames  MPJPE_mm  lost  inits  RSS_kB  wall_s  cpu_s  tracker_ms/frame");
    let clip = voxtrack::synth::clip_track_from_motion(&motion)?;
    let config = LongRunConfig { scene, frames, report_every: per_minute };
    let mut reports: Vec<IntervalReport> = Vec::new();
    run_long(clip, &config, |r| {
        println!(
            "{:>6}  {:>6}  {:>8}  {:>4}  {:>5}  {:>6}  {:>6.0}  {:>5}  {:>6.1}",
            r.interval + 1,
            r.frames,
            r.mpjpe_mm.map_or("-".into(), |m| format!("{m:.1}")),
            r.lost_frames,
            r.initializations,
            r.rss_kb.map_or("-".into(), |k| k.to_string()),
            r.wall_s,
            r.process_cpu_s.map_or("-".into(), |c| format!("{c:.0}")),
            r.tracker_ms
        );
        reports.push(*r);
    })?;
    let rss: Vec<u64> = reports.iter().filter_map(|r| r.rss_kb).collect();
    if let (Some(first), Some(max)) = (rss.first(), rss.iter().max()) {
        let growth = (*max as f64 - *first as f64) / *first as f64;
        println!(
            "RSS after minute 1: {first} kB, max later: {max} kB → growth {:+.2} % (target < {:.0} %): {}",
            100.0 * growth,
            100.0 * MAX_RSS_GROWTH,
            if growth < MAX_RSS_GROWTH { "pass" } else { "FAIL" }
        );
    }
    let total_frames: usize = reports.iter().map(|r| r.frames).sum();
    let lost: usize = reports.iter().map(|r| r.lost_frames).sum();
    println!("lost frames over the stream: {lost} / {total_frames}");
    if let (Some(first), Some(last)) = (reports.first(), reports.last()) {
        println!(
            "MPJPE first minute {} mm, last minute {} mm",
            first.mpjpe_mm.map_or("-".into(), |m| format!("{m:.1}")),
            last.mpjpe_mm.map_or("-".into(), |m| format!("{m:.1}"))
        );
    }
    Ok(())
}
