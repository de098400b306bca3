//! `voxtrack recognize --model MODEL --motion CLIP.bvh [--through-tracker] [--json]`.

use clap::Args;

/// Arguments of `voxtrack recognize`.
#[derive(Debug, Args)]
pub struct RecognizeArgs {
    /// Arguments (the command is not built yet).
    rest: Vec<String>,
}

/// Runs `voxtrack recognize`.
pub fn run(args: &RecognizeArgs) -> anyhow::Result<()> {
    anyhow::bail!("recognize is not implemented yet (issue #9); got {:?}", args.rest)
}
