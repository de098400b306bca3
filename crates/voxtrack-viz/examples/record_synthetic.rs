//! Renders the demo choreography (4 VGA cameras), tracks it and records the live view.
//!
//! `cargo run -p voxtrack-viz --features rerun --example record_synthetic -- OUT.rrd [FRAMES]`
//! writes a file (open it with `rerun OUT.rrd`); with `--viewer` instead of `OUT.rrd` it
//! streams to a rerun viewer (spawned, or the one already running).

use voxtrack::synth::{SceneRenderer, SynthConfig, clip_track_from_motion, demo_choreography};
use voxtrack::{Tracker, TrackerConfig};
use voxtrack_viz::{FrameLog, Recorder, StepData};

/// Frames recorded when not given.
const DEFAULT_FRAMES: usize = 60;
/// Voxels per axis of the tracker's grid.
const RESOLUTION: usize = 128;

fn main() -> std::process::ExitCode {
    match run() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let target = args.next().ok_or("usage: record_synthetic OUT.rrd|--viewer [FRAMES]")?;
    let frames: usize = args.next().map(|s| s.parse()).transpose()?.unwrap_or(DEFAULT_FRAMES);
    let config = SynthConfig { frames: Some(frames), ..SynthConfig::default() };
    let mut renderer = SceneRenderer::new(config, clip_track_from_motion(&demo_choreography())?)?;
    for warning in renderer.warnings() {
        eprintln!("{warning}");
    }
    let rig = renderer.rig().clone();
    let mut tracker = Tracker::new(&rig, TrackerConfig::with_resolution(RESOLUTION)?)?;
    tracker.learn_background(&renderer.background_plates())?;

    let mut recorder = if target == "--viewer" { Recorder::viewer()? } else { Recorder::to_file(&target)? };
    recorder.log_rig(&rig)?;
    let grid = &tracker.config().grid;
    let (min, max) = (grid.min_m(), grid.max_m());
    recorder.log_workspace([min.x, min.y, min.z], [max.x, max.y, max.z])?;
    let started = std::time::Instant::now();
    let mut logging_s = 0.0;
    for index in 0..renderer.frame_count() {
        let frame = renderer.render(index)?;
        let state = tracker.step(&frame.frame_set)?;
        let logging = std::time::Instant::now();
        let data = StepData::from_tracker(&tracker, &frame.frame_set, &state, recorder.options());
        // The synthetic truth stands in for a prediction here, to show the second skeleton.
        let log = FrameLog { predicted_joints: Some(&frame.truth), label: Some("demo"), ..data.frame_log() };
        recorder.log_frame(&log)?;
        logging_s += logging.elapsed().as_secs_f64();
    }
    recorder.finish()?;
    let total_s = started.elapsed().as_secs_f64();
    println!(
        "{} frames recorded to {target} in {total_s:.1} s; logging took {:.1} ms per frame",
        renderer.frame_count(),
        1e3 * logging_s / renderer.frame_count().max(1) as f64
    );
    Ok(())
}
