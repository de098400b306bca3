//! Issue #11 items 3 and 4: a failing camera, and a subject who leaves the workspace and
//! comes back, tracked through the whole pipeline (rendered in memory).
//!
//! ```sh
//! cargo build --release -p voxtrack --example robustness
//! B=target/release/examples/robustness
//! $B failures [--clip demo|CLIP.bvh] [--seconds 25] [--start 10] [--duration 2] [--camera 1] \
//!     [--kinds black,frozen,missing]
//! $B leave [--clip demo|CLIP.bvh] [--distance 3] [--speed 1.2] [--outside 2]
//! ```
//! Options common to both: `--cameras N --width W --height H --resolution R --seed S`.

use voxtrack::mocap::Motion;
use voxtrack::robustness::{
    ErrorSummary, FailureConfig, FailureKind, LeaveConfig, Presence, SceneOptions, leave_and_reenter_clip,
    run_camera_failures, run_leave_reenter,
};

/// The issue's target: at most this fraction of the clip's frames lost.
const MAX_LOST_FRACTION: f64 = 0.01;
/// The issue's target: re-initialized within this many seconds of re-entry.
const MAX_REINIT_S: f64 = 1.0;

fn mm(v: Option<f64>) -> String {
    v.map_or("-".into(), |m| format!("{m:.1}"))
}

fn summary(s: &ErrorSummary) -> String {
    format!(
        "MPJPE {} mm over {}/{} frames with output, lost {} ({:.2} %)",
        mm(s.mpjpe_mm),
        s.with_output,
        s.frames,
        s.lost_frames,
        100.0 * s.lost_fraction()
    )
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let command = args.next().ok_or("usage: robustness failures|leave [options]")?;
    let mut scene = SceneOptions::default();
    let mut clip_arg = "demo".to_string();
    let mut failure = FailureConfig::default();
    let mut leave = LeaveConfig::default();
    while let Some(flag) = args.next() {
        let mut value = || args.next().ok_or_else(|| format!("{flag} needs a value"));
        match flag.as_str() {
            "--clip" => clip_arg = value()?,
            "--cameras" => scene.cameras = value()?.parse()?,
            "--width" => scene.width_px = value()?.parse()?,
            "--height" => scene.height_px = value()?.parse()?,
            "--resolution" => scene.resolution = value()?.parse()?,
            "--seed" => scene.seed = value()?.parse()?,
            "--seconds" => failure.seconds = value()?.parse()?,
            "--start" => failure.start_s = value()?.parse()?,
            "--duration" => failure.duration_s = value()?.parse()?,
            "--camera" => failure.camera = value()?.parse()?,
            "--kinds" => {
                failure.kinds = value()?
                    .split(',')
                    .map(|k| match k {
                        "black" => Ok(FailureKind::Black),
                        "frozen" => Ok(FailureKind::Frozen),
                        "missing" => Ok(FailureKind::Missing),
                        other => Err(format!("unknown failure kind {other}")),
                    })
                    .collect::<Result<_, _>>()?
            }
            "--distance" => leave.distance_m = value()?.parse()?,
            "--speed" => leave.speed_m_s = value()?.parse()?,
            "--outside" => leave.outside_s = value()?.parse()?,
            other => return Err(format!("unknown argument {other}").into()),
        }
    }
    let motion = if clip_arg == "demo" {
        voxtrack::synth::demo_choreography()
    } else {
        Motion::from_bvh_file(&clip_arg)?
    };
    let clip = voxtrack::synth::clip_track_from_motion(&motion)?;
    let started = std::time::Instant::now();
    match command.as_str() {
        "failures" => {
            failure.scene = scene.clone();
            let report = run_camera_failures(clip, &failure)?;
            println!(
                "{}: {} frames at {} fps, {} cameras {}x{}, {}^3; camera {} fails for frames {}..{} ({:.1} s from {:.1} s)",
                report.clip,
                report.frames,
                report.fps,
                scene.cameras,
                scene.width_px,
                scene.height_px,
                scene.resolution,
                failure.camera,
                report.results.first().map_or(0, |r| r.window.0),
                report.results.first().map_or(0, |r| r.window.1),
                failure.duration_s,
                failure.start_s
            );
            println!(
                "healthy run: false alarms {} frames, tracker {:.1} ms/frame",
                report.healthy_false_alarm_frames, report.healthy_tracker_ms
            );
            let code = |e: Option<f64>| match e {
                None => '-',
                Some(e) if e > 150.0 => 'x',
                Some(_) => 'o',
            };
            let healthy: String = report.healthy_per_frame.iter().step_by(5).map(|e| code(*e)).collect();
            println!("every 5th frame (- lost, x > 150 mm, o tracked; ! failing camera not carving):");
            println!("  healthy: {healthy}");
            for r in &report.results {
                let line: String = r
                    .per_frame
                    .iter()
                    .step_by(5)
                    .map(|(e, carved)| if *carved { code(*e) } else { '!' })
                    .collect();
                println!("  {:<7}: {line}", r.kind.name());
            }
            for r in &report.results {
                let window = r.window.1 - r.window.0;
                println!("--- {} ---", r.kind.name());
                println!("  window, failing: {}", summary(&r.window_failing));
                println!("  window, healthy: {}", summary(&r.window_healthy));
                println!("  clip,   failing: {}", summary(&r.clip_failing));
                println!("  clip,   healthy: {}", summary(&r.clip_healthy));
                println!(
                    "  detected {}/{} window frames; carving again {} frames after the window; false alarms {} frames; tracker {:.1} ms/frame",
                    r.detected_frames,
                    window,
                    r.recovery_frames.map_or("never".into(), |f| f.to_string()),
                    r.false_alarm_frames,
                    r.tracker_ms
                );
                println!(
                    "  lost over the clip {:.2} % (target <= {:.0} %): {}",
                    100.0 * r.clip_failing.lost_fraction(),
                    100.0 * MAX_LOST_FRACTION,
                    if r.clip_failing.lost_fraction() <= MAX_LOST_FRACTION { "pass" } else { "FAIL" }
                );
            }
        }
        "leave" => {
            let clip = leave_and_reenter_clip(&clip, &leave);
            let report = run_leave_reenter(clip, &scene)?;
            println!(
                "leave and re-enter ({clip_arg}): {} frames at {} fps; out along +x by {} m at {} m/s, {} s out; {} cameras {}x{}, {}^3",
                report.frames,
                report.fps,
                leave.distance_m,
                leave.speed_m_s,
                leave.outside_s,
                scene.cameras,
                scene.width_px,
                scene.height_px,
                scene.resolution
            );
            println!(
                "outside: {} frames, reported lost {}, false output (joints) {} (target 0): {}",
                report.outside_frames,
                report.outside_lost,
                report.outside_false_output,
                if report.outside_false_output == 0 && report.outside_frames > 0 { "pass" } else { "FAIL" }
            );
            println!(
                "partly in: {} frames, joints output in {} (MPJPE {} mm, {} of them lost or > 150 mm)",
                report.partly_frames,
                report.partly_output.with_output,
                mm(report.partly_output.mpjpe_mm),
                report.partly_output.lost_frames
            );
            println!("inside: {}", summary(&report.inside));
            println!("(re-)initializations: {}", report.initializations);
            let secs = |f: Option<usize>| {
                f.map_or("never".into(), |f| format!("{f} frames = {:.2} s", f as f64 / report.fps))
            };
            println!(
                "starts coming back in at frame {}, fully inside at frame {}",
                report.entering_frame.map_or("-".into(), |f| f.to_string()),
                report.reentry_frame.map_or("-".into(), |f| f.to_string())
            );
            println!("  first joints after full re-entry: {}", secs(report.first_output_latency_frames));
            let ok = report.reinit_latency_frames.is_some_and(|f| f as f64 / report.fps <= MAX_REINIT_S);
            println!(
                "  re-initialized (joints within 150 mm) after full re-entry: {} (target <= {MAX_REINIT_S} s): {}",
                secs(report.reinit_latency_frames),
                if ok { "pass" } else { "FAIL" }
            );
            println!(
                "  re-initialized after the body starts coming back in: {}",
                secs(report.reinit_latency_from_entering_frames)
            );
            let line: String = report
                .per_frame
                .iter()
                .step_by(5)
                .map(|(p, lost, e)| match (p, lost, e) {
                    (Presence::Outside, _, None) => '.',
                    (Presence::Outside, _, Some(_)) => 'X',
                    (_, _, None) => '-',
                    (_, _, Some(e)) if *e > 150.0 => 'x',
                    _ => 'o',
                })
                .collect();
            println!(
                "every 5th frame (. out+lost, X out+joints, - in/partly+lost, x >150 mm, o tracked): {line}"
            );
        }
        other => return Err(format!("unknown command {other}").into()),
    }
    println!("wall {:.0} s", started.elapsed().as_secs_f64());
    Ok(())
}
