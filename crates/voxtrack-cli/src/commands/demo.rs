//! `voxtrack demo`: the embedded default, needing no files.

use clap::Args;
use std::path::PathBuf;

/// Arguments of `voxtrack demo`.
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Write the demo's outputs (dataset, track, report) here.
    #[arg(long)]
    out: Option<PathBuf>,
    /// A short run (a few seconds of the scene), as CI uses.
    #[arg(long)]
    quick: bool,
}

/// Runs `voxtrack demo`.
pub fn run(args: &DemoArgs) -> anyhow::Result<()> {
    let _ = (&args.out, args.quick);
    println!("voxtrack {}", env!("CARGO_PKG_VERSION"));
    println!("stages built so far: camera model and calibration files, motion capture (BVH, FK),");
    println!("evaluation (voxtrack eval), body model with CCD / damped-least-squares IK.");
    Ok(())
}
