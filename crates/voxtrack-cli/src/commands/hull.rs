//! `voxtrack hull DATASET --out DIR [--resolution R]`: silhouettes → hull, one PLY and one PNG
//! preview per frame.

use anyhow::Context;
use clap::Args;
use std::path::PathBuf;
use voxtrack::hull::dataset::{HullConfig, hull_dataset};

/// Arguments of `voxtrack hull`.
#[derive(Debug, Args)]
pub struct HullArgs {
    /// Dataset directory (calibration + masks), or a silhouette set such as dancer-8view.
    dataset: PathBuf,
    /// Output directory.
    #[arg(long)]
    out: PathBuf,
    /// Voxels along the longest side of the workspace.
    #[arg(long, default_value_t = 128)]
    resolution: usize,
}

/// Runs `voxtrack hull`.
pub fn run(args: &HullArgs) -> anyhow::Result<()> {
    anyhow::ensure!(
        (8..=1024).contains(&args.resolution),
        "--resolution must be 8–1024, got {}",
        args.resolution
    );
    let config = HullConfig { resolution: args.resolution, ..HullConfig::default() };
    let frames = hull_dataset(&args.dataset, &args.out, &config)
        .with_context(|| format!("carving {}", args.dataset.display()))?;
    for f in &frames {
        let coverage: Vec<String> = f.coverage.iter().map(|c| format!("{:.1}%", c * 100.0)).collect();
        println!(
            "{}: {} voxels, {:.2} m tall, coverage {} → {}",
            f.name,
            f.voxels,
            f.height_m,
            coverage.join(" "),
            f.ply.display()
        );
    }
    Ok(())
}
