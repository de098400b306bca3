//! Issue #11 item 5: a long synthetic stream in memory (the embedded choreography looped back
//! and forth, rendered on the fly, nothing kept), with resident memory and error per minute.
//!
//! ```sh
//! cargo build --release -p voxtrack --example long_run
//! nice target/release/examples/long_run [--minutes 30] [--cameras 4] [--width 640 --height 480] \
//!     [--resolution 128] [--frames N] [--dump FRAMES.tsv] > long_run.log
//! ```
//!
//! Prints one line per minute of stream (1800 frames at 30 fps) and a summary: RSS growth
//! after the first minute, and the MPJPE of the first and last minutes. `--dump FILE` also
//! writes one tab-separated line per frame (stream frame, clip frame, playback direction, lost,
//! initialized, voxels, error, the model's and the truth's heading and their difference); the
//! timings then include those writes.

use std::io::Write;
use voxtrack::core::{CanonicalJoint, JointPositions};
use voxtrack::robustness::{IntervalReport, LongRunConfig, LongRunFrame, SceneOptions, run_long};

/// Resident memory may grow by at most this fraction after the first minute (issue #11).
const MAX_RSS_GROWTH: f64 = 0.05;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut scene = SceneOptions::default();
    let mut minutes = 30.0_f64;
    let mut frames: Option<usize> = None;
    let mut dump: Option<String> = None;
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
            "--dump" => dump = Some(value()?),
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
    let clip = voxtrack::synth::clip_track_from_motion(&motion)?;
    let mut dump = match dump {
        Some(path) => {
            let mut out = std::io::BufWriter::new(
                std::fs::File::create(&path).map_err(|e| format!("--dump {path}: {e}"))?,
            );
            writeln!(
                out,
                "frame\tclip_frame\tdir\tlost\tinit\tvoxels\terror_mm\tmodel_deg\ttruth_deg\tdiff_deg"
            )?;
            Some(out)
        }
        None => None,
    };
    // The first write error stops the dump; it is returned after the run.
    let mut dump_error: Option<std::io::Error> = None;
    println!("minute  frames  MPJPE_mm  lost  inits  RSS_kB  wall_s  cpu_s  tracker_ms/frame");
    let config = LongRunConfig { scene, frames, report_every: per_minute };
    let mut reports: Vec<IntervalReport> = Vec::new();
    let on_frame = |f: &LongRunFrame<'_>| {
        if let Some(out) = dump.as_mut().filter(|_| dump_error.is_none()) {
            dump_error = dump_line(out, f).err();
        }
    };
    run_long(clip, &config, on_frame, |r| {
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
    if let Some(e) = dump_error {
        return Err(e.into());
    }
    if let Some(out) = dump.as_mut() {
        out.flush()?;
    }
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

/// Heading (degrees, about z) a body faces: perpendicular to its right-to-left hip and shoulder
/// axes.
fn heading_deg(joints: &JointPositions) -> f64 {
    let lateral = joints.get(CanonicalJoint::LHip) - joints.get(CanonicalJoint::RHip)
        + (joints.get(CanonicalJoint::LShoulder) - joints.get(CanonicalJoint::RShoulder));
    // x forward, y left, z up: forward = left × up.
    let forward = lateral.cross(&nalgebra::Vector3::z());
    forward.y.atan2(forward.x).to_degrees()
}

/// One frame's line of `--dump`.
fn dump_line(out: &mut impl Write, f: &LongRunFrame<'_>) -> std::io::Result<()> {
    let truth_deg = heading_deg(f.truth);
    let error = f.state.joints.as_ref().map(|j| voxtrack::robustness::mean_joint_error_mm(j, f.truth));
    let model_deg = f.state.joints.as_ref().map(heading_deg);
    let diff = model_deg.map(|m| (m - truth_deg + 540.0).rem_euclid(360.0) - 180.0);
    let show = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.1}"));
    writeln!(
        out,
        "{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{truth_deg:.1}\t{}",
        f.stream_frame,
        f.clip_frame,
        if f.forward { "+" } else { "-" },
        u8::from(f.state.lost),
        u8::from(f.state.initialized),
        f.state.voxels,
        show(error),
        show(model_deg),
        show(diff)
    )
}
