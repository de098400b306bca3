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
//! after the first minute, and the MPJPE of the first and last minutes. `--dump FILE` writes
//! one tab-separated line per frame instead (stream frame, clip frame, playback direction,
//! lost, initialized, voxels, error, the model's and the truth's heading and their difference)
//! from its own loop over the same stream, and prints each minute's MPJPE, lost frames and
//! initializations (no memory or timing figures).

use std::io::Write;
use voxtrack::core::{CanonicalJoint, JointPositions};
use voxtrack::robustness::{IntervalReport, LongRunConfig, SceneOptions, ping_pong_frame, run_long};
use voxtrack::synth::SceneRenderer;
use voxtrack::{Tracker, TrackerConfig};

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
    if let Some(path) = dump {
        return dump_frames(clip, &scene, frames, &path);
    }
    println!("minute  frames  MPJPE_mm  lost  inits  RSS_kB  wall_s  cpu_s  tracker_ms/frame");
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

/// Heading (degrees, about z) a body faces: perpendicular to its right-to-left hip and shoulder
/// axes.
fn heading_deg(joints: &JointPositions) -> f64 {
    let lateral = joints.get(CanonicalJoint::LHip) - joints.get(CanonicalJoint::RHip)
        + (joints.get(CanonicalJoint::LShoulder) - joints.get(CanonicalJoint::RShoulder));
    // x forward, y left, z up: forward = left × up.
    let forward = lateral.cross(&nalgebra::Vector3::z());
    forward.y.atan2(forward.x).to_degrees()
}

/// The same stream as `run_long`, tracked frame by frame, one line per frame into `path`.
fn dump_frames(
    clip: voxtrack::synth::ClipTrack,
    scene: &SceneOptions,
    frames: usize,
    path: &str,
) -> Result<(), Box<dyn std::error::Error>> {
    let mut renderer = SceneRenderer::new(scene.synth(None), clip)?;
    let (fps, clip_frames) = (renderer.fps(), renderer.frame_count());
    let mut tracker = Tracker::new(renderer.rig(), TrackerConfig::with_resolution(scene.resolution)?)?;
    tracker.learn_background(&renderer.background_plates())?;
    let mut out = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(out, "frame\tclip_frame\tdir\tlost\tinit\tvoxels\terror_mm\tmodel_deg\ttruth_deg\tdiff_deg")?;
    let mut frame = renderer.blank_frame();
    let per_minute = (60.0 * fps).round() as usize;
    let (mut sum_mm, mut with_output, mut lost, mut inits) = (0.0, 0usize, 0usize, 0usize);
    for k in 0..frames {
        let clip_frame = ping_pong_frame(k, clip_frames);
        renderer.render_into(clip_frame, &mut frame)?;
        frame.frame_set.index = k;
        frame.frame_set.timestamp = voxtrack::core::Timestamp::from_secs(k as f64 / fps);
        let state = tracker.step(&frame.frame_set)?;
        let forward = ping_pong_frame(k + 1, clip_frames) > clip_frame;
        let truth_deg = heading_deg(&frame.truth);
        let error = state.joints.as_ref().map(|j| voxtrack::robustness::mean_joint_error_mm(j, &frame.truth));
        let model_deg = state.joints.as_ref().map(heading_deg);
        let diff = model_deg.map(|m| (m - truth_deg + 540.0).rem_euclid(360.0) - 180.0);
        let show = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.1}"));
        writeln!(
            out,
            "{k}\t{clip_frame}\t{}\t{}\t{}\t{}\t{}\t{}\t{truth_deg:.1}\t{}",
            if forward { "+" } else { "-" },
            u8::from(state.lost),
            u8::from(state.initialized),
            state.voxels,
            show(error),
            show(model_deg),
            show(diff)
        )?;
        if let Some(e) = error {
            sum_mm += e;
            with_output += 1;
        }
        lost += usize::from(error.is_none_or(|e| e > voxtrack::mocap::eval::LOST_FRAME_MEAN_ERROR_MM));
        inits += usize::from(state.initialized);
        if (k + 1) % per_minute == 0 || k + 1 == frames {
            let mpjpe = (with_output > 0).then(|| sum_mm / with_output as f64);
            println!(
                "{:>6}  frames to {:>6}  MPJPE {} mm  lost {lost}  inits {inits}",
                k / per_minute + 1,
                k + 1,
                show(mpjpe)
            );
            (sum_mm, with_output, lost, inits) = (0.0, 0, 0, 0);
        }
    }
    out.flush()?;
    Ok(())
}
