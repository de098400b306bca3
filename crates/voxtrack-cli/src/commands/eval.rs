//! `voxtrack eval --truth DIR --track DIR [--json]`.

use anyhow::Context;
use clap::Args;
use std::path::{Path, PathBuf};
use voxtrack_mocap::{Track, evaluate};

/// Arguments of `voxtrack eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// Dataset directory holding `truth.json` (or the truth file itself).
    #[arg(long)]
    truth: PathBuf,
    /// Tracker output directory holding `track.json` (or the track file itself).
    #[arg(long)]
    track: PathBuf,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
}

/// `dir/name` when `path` is a directory, else `path`.
fn file_in(path: &Path, name: &str) -> PathBuf {
    if path.is_dir() { path.join(name) } else { path.to_path_buf() }
}

/// Runs `voxtrack eval`.
pub fn run(args: &EvalArgs) -> anyhow::Result<()> {
    let truth_path = file_in(&args.truth, "truth.json");
    let track_path = file_in(&args.track, "track.json");
    let truth =
        Track::read(&truth_path).with_context(|| format!("reading the truth {}", truth_path.display()))?;
    let track =
        Track::read(&track_path).with_context(|| format!("reading the track {}", track_path.display()))?;
    let report = evaluate(&truth, &track).context("evaluating")?;
    if args.json {
        println!("{}", report.to_json_string());
    } else {
        println!("{report}");
    }
    Ok(())
}
