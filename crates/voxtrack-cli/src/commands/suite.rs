//! `voxtrack suite --motions DIR [...]`: render every clip in memory, track, evaluate.

use clap::Args;
use std::path::PathBuf;
use voxtrack::mocap::Motion;
use voxtrack::suite::{ClipResult, MaskSource, SuiteConfig, bvh_files, overall, run_motion};

/// Arguments of `voxtrack suite`.
#[derive(Debug, Args)]
pub struct SuiteArgs {
    /// Directory searched recursively for .bvh clips.
    #[arg(long)]
    motions: PathBuf,
    /// Seconds of each clip, from its start.
    #[arg(long, default_value_t = 10.0)]
    seconds: f64,
    /// Cameras in the ring.
    #[arg(long, default_value_t = 4)]
    cameras: usize,
    /// Voxels per axis.
    #[arg(long, default_value_t = 128)]
    resolution: usize,
    /// Track every K-th frame.
    #[arg(long, default_value_t = 1)]
    every: usize,
    /// Switch motion prediction off.
    #[arg(long)]
    no_predict: bool,
    /// Track from the renderer's exact masks instead of background subtraction.
    #[arg(long)]
    truth_masks: bool,
    /// Only clips whose path contains this text.
    #[arg(long)]
    filter: Option<String>,
    /// Write a skeleton overlay PNG of every 30th tracked frame here.
    #[arg(long)]
    overlay: Option<PathBuf>,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

fn clip_json(r: &ClipResult) -> serde_json::Value {
    serde_json::json!({
        "name": r.name.rsplit('/').next().unwrap_or(&r.name),
        "frames": r.frames,
        "mpjpe_mm": r.mpjpe_mm,
        "pck50": r.pck50,
        "lost_frames": r.lost_frames,
        "fps": r.fps,
    })
}

/// Runs `voxtrack suite`.
pub fn run(args: &SuiteArgs) -> anyhow::Result<()> {
    anyhow::ensure!(args.seconds.is_finite() && args.seconds > 0.0, "--seconds must be positive");
    anyhow::ensure!(args.every >= 1, "--every must be at least 1");
    let config = SuiteConfig {
        seconds: args.seconds,
        cameras: args.cameras,
        resolution: args.resolution,
        every: args.every,
        predict: !args.no_predict,
        masks: if args.truth_masks { MaskSource::Truth } else { MaskSource::Silhouettes },
        overlay: args.overlay.clone().map(|d| (d, 30)),
        ..SuiteConfig::default()
    };
    let mut results = Vec::new();
    for path in bvh_files(&args.motions)? {
        if args.filter.as_ref().is_some_and(|f| !path.to_string_lossy().contains(f.as_str())) {
            continue;
        }
        let motion = Motion::from_bvh_file(&path)?;
        let result = run_motion(&motion, &config)?;
        if !args.json {
            println!(
                "{:58} {:5} frames  MPJPE {:7.1} mm  PCK50 {:5.1} %  lost {:4}  {:6.1} fps",
                path.file_name().unwrap_or_default().to_string_lossy(),
                result.frames,
                result.mpjpe_mm.unwrap_or(f64::NAN),
                result.pck50.unwrap_or(f64::NAN) * 100.0,
                result.lost_frames,
                result.fps
            );
        }
        results.push(result);
    }
    anyhow::ensure!(!results.is_empty(), "no clip matched");
    let all = overall(&results);
    if args.json {
        let clips: Vec<_> = results.iter().map(clip_json).collect();
        println!("{}", serde_json::json!({ "clips": clips, "overall": all }));
    } else {
        println!(
            "overall: {} frames, MPJPE {:.1} mm, PCK50 {:.1} %, lost {} ({:.2} %), tracker {:.1} fps",
            all.frames,
            all.mpjpe_mm.unwrap_or(f64::NAN),
            all.pck50.unwrap_or(f64::NAN) * 100.0,
            all.lost_frames,
            100.0 * all.lost_frames as f64 / all.frames.max(1) as f64,
            all.fps
        );
    }
    Ok(())
}
