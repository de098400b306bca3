//! `export-check DIR`: re-reads a `voxtrack track` output directory with independent readers
//! and prints each file's frame count and largest joint error against `track.json`.
//!
//! `export-check --write DIR FRAMES DELAY_MS`: writes FRAMES synthetic frames (a moving
//! body model) to DIR, sleeping DELAY_MS after each and printing `frame K` when frame K
//! is complete, so a test can kill it mid-run and check what is left.

use std::path::Path;
use std::process::ExitCode;
use std::time::Duration;
use voxtrack_body::{BodyDimensions, human_skeleton, standing_pose};
use voxtrack_export::{ExportFrame, MotionOutputs, OutputConfig, check_outputs};

/// Frame rate of the synthetic run.
const SYNTHETIC_FPS: f64 = 30.0;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.as_slice() {
        [flag, dir, frames, delay] if flag == "--write" => write(Path::new(dir), frames, delay),
        [dir] => check(Path::new(dir)),
        _ => Err("usage: export-check DIR | export-check --write DIR FRAMES DELAY_MS".to_string()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("export-check: {e}");
            ExitCode::FAILURE
        }
    }
}

fn check(dir: &Path) -> Result<(), String> {
    let report = check_outputs(dir).map_err(|e| e.to_string())?;
    for f in &report.files {
        let error = f.max_error_m.map_or("-".to_string(), |e| format!("{:.3} mm", e * 1e3));
        println!("{}: {} frames, max joint error vs track.json {error}", f.path.display(), f.frames);
    }
    if let Some((min, max)) = report.frame_range() {
        println!("frames: {min}..={max} over {} files", report.files.len());
    }
    Ok(())
}

fn write(dir: &Path, frames: &str, delay: &str) -> Result<(), String> {
    let frames: usize = frames.parse().map_err(|_| format!("FRAMES {frames:?} is not a count"))?;
    let delay_ms: u64 = delay.parse().map_err(|_| format!("DELAY_MS {delay:?} is not a count"))?;
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let dims = BodyDimensions::from_height(1.75);
    let skeleton = human_skeleton(&dims).map_err(|e| e.to_string())?;
    let mut outputs =
        MotionOutputs::create(dir, &OutputConfig::all(SYNTHETIC_FPS)).map_err(|e| e.to_string())?;
    for index in 0..frames {
        let t = index as f64 / SYNTHETIC_FPS;
        let mut q = standing_pose(&skeleton, &dims, 0.3 * t.sin(), 0.2 * t.cos(), 0.5 * t);
        for (k, v) in q.iter_mut().enumerate().skip(6) {
            *v = 0.4 * (t + k as f64).sin();
        }
        skeleton.clamp(&mut q);
        let lost = index % 7 == 3;
        let joints = (!lost).then(|| skeleton.canonical_positions(&skeleton.forward(&q)));
        let frame = ExportFrame { index, time_s: t, lost, joints };
        outputs
            .write_frame(&frame, (!lost).then_some((&skeleton, q.as_slice())))
            .map_err(|e| e.to_string())?;
        outputs.set_tracker_fps(Some(1000.0 / (delay_ms.max(1) as f64))).map_err(|e| e.to_string())?;
        println!("frame {index}");
        std::thread::sleep(Duration::from_millis(delay_ms));
    }
    Ok(())
}
