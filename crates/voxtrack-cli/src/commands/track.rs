//! `voxtrack track DATASET --out DIR [--resolution R] [--no-predict] [--every K]`.

use anyhow::Context;
use clap::Args;
use std::path::PathBuf;
use voxtrack::core::FrameSet;
use voxtrack::mocap::{Track, TrackFrame};
use voxtrack::{Tracker, TrackerConfig};
use voxtrack_capture::{DatasetSource, FrameSource};

/// Arguments of `voxtrack track`.
#[derive(Debug, Args)]
pub struct TrackArgs {
    /// Dataset directory.
    dataset: PathBuf,
    /// Output directory (writes DIR/track.json).
    #[arg(long)]
    out: PathBuf,
    /// Voxels per axis over the workspace.
    #[arg(long, default_value_t = 128)]
    resolution: usize,
    /// Switch motion prediction off.
    #[arg(long)]
    no_predict: bool,
    /// Track every K-th frame only.
    #[arg(long, default_value_t = 1)]
    every: usize,
    /// Use the dataset's masks/ instead of background subtraction.
    #[arg(long)]
    given_masks: bool,
    /// Frame rate of the image folders (default: truth.json's, else 30).
    #[arg(long)]
    fps: Option<f64>,
}

/// Runs `voxtrack track`.
pub fn run(args: &TrackArgs) -> anyhow::Result<()> {
    anyhow::ensure!(args.every >= 1, "--every must be at least 1");
    anyhow::ensure!(
        (16..=512).contains(&args.resolution),
        "--resolution must be 16–512, got {}",
        args.resolution
    );
    let mut source = DatasetSource::open(&args.dataset, args.fps)?;
    let rig = source.rig().clone();
    let mut config = TrackerConfig::with_resolution(args.resolution)?;
    config.predict = !args.no_predict;
    let mut tracker = Tracker::new(&rig, config)?;
    if !args.given_masks {
        if let Some(plates) = source.plates()? {
            tracker.learn_background(&plates)?;
        } else {
            eprintln!("no background/ plates: the background model learns from the first frames");
        }
    }
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let mut frames = FrameSet { index: 0, timestamp: Default::default(), images: Vec::new() };
    let mut out = Vec::new();
    let mut total_ms = 0.0;
    let count = source.frame_count();
    for index in (0..count).step_by(args.every) {
        source.read_into(index, &mut frames)?;
        let state = if args.given_masks {
            let masks =
                source.masks(index)?.with_context(|| format!("frame {index}: no masks/ for every camera"))?;
            tracker.step_masks(index, frames.timestamp, &masks)?
        } else {
            tracker.step(&frames)?
        };
        total_ms += state.timings.total_ms();
        out.push(TrackFrame {
            index,
            time_s: frames.timestamp.secs,
            lost: state.lost,
            positions: state.joints,
        });
        if index % 30 == 0 {
            eprint!("\rtracking {index}/{count}");
        }
    }
    eprintln!("\rtracking {count}/{count}");
    let tracked = out.len().max(1) as f64;
    let track = Track {
        fps: source.fps(),
        tracker_fps: Some(1000.0 * tracked / total_ms.max(1e-9)),
        source: Some(args.dataset.display().to_string()),
        frames: out,
    };
    let path = args.out.join("track.json");
    track.write(&path)?;
    let lost = track.frames.iter().filter(|f| f.lost).count();
    println!(
        "wrote {}: {} frames, {} lost, tracker {:.1} fps",
        path.display(),
        track.frames.len(),
        lost,
        track.tracker_fps.unwrap_or(0.0)
    );
    Ok(())
}
