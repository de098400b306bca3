//! `voxtrack eval --truth DIR --track DIR [--json]`.

use anyhow::Context;
use clap::Args;
use std::path::PathBuf;
use voxtrack_mocap::eval::evaluate_paths;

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

/// Runs `voxtrack eval`.
pub fn run(args: &EvalArgs) -> anyhow::Result<()> {
    let report = evaluate_paths(&args.truth, &args.track).context("evaluating")?;
    if args.json {
        println!("{}", report.to_json_string());
    } else {
        println!("{report}");
    }
    Ok(())
}
