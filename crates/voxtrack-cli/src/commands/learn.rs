//! `voxtrack learn --motions DIR --out MODEL [--unsupervised --classes K]`.

use clap::Args;

/// Arguments of `voxtrack learn`.
#[derive(Debug, Args)]
pub struct LearnArgs {
    /// Arguments (the command is not built yet).
    rest: Vec<String>,
}

/// Runs `voxtrack learn`.
pub fn run(args: &LearnArgs) -> anyhow::Result<()> {
    anyhow::bail!("learn is not implemented yet (issue #9); got {:?}", args.rest)
}
