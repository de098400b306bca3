//! `voxtrack calibrate intrinsics|extrinsics …`: camera calibration from checkerboards.

use clap::Args;

/// Arguments of `voxtrack calibrate`.
#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// Arguments (the command is not built yet).
    rest: Vec<String>,
}

/// Runs `voxtrack calibrate`.
pub fn run(args: &CalibrateArgs) -> anyhow::Result<()> {
    anyhow::bail!("calibrate is not implemented yet (issue #10); got {:?}", args.rest)
}
