//! `voxtrack demo`: the embedded default, needing no files: renders the choreography authored
//! in code, tracks it through the whole pipeline and evaluates it against its truth.

use anyhow::Context;
use clap::Args;
use std::path::PathBuf;
use voxtrack::suite::{MaskSource, SuiteConfig, run_motion};

/// Arguments of `voxtrack demo`.
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Write truth.json, track.json and skeleton overlays here.
    #[arg(long)]
    out: Option<PathBuf>,
    /// A short run (the first 3 s), as CI uses.
    #[arg(long)]
    quick: bool,
    /// Switch motion prediction off.
    #[arg(long)]
    no_predict: bool,
    /// Track twice, with and without motion prediction, and print both summaries.
    #[arg(long, conflicts_with = "no_predict")]
    compare: bool,
}

/// Runs `voxtrack demo`.
pub fn run(args: &DemoArgs) -> anyhow::Result<()> {
    let motion = voxtrack::synth::demo_choreography();
    let seconds = if args.quick { 3.0 } else { motion.frame_count() as f64 / motion.fps() };
    println!(
        "voxtrack demo: {:.0} s of an embedded choreography (walk a circle, waves, arms up, squat, turn),",
        seconds
    );
    println!(
        "rendered in memory by 4 virtual VGA cameras, tracked: silhouettes → 128³ voxel hull → 43-DOF body fit."
    );
    let config = SuiteConfig {
        seconds,
        masks: MaskSource::Silhouettes,
        overlay: args.out.as_ref().map(|d| (d.join("overlays"), 60)),
        predict: !args.no_predict,
        ..SuiteConfig::default()
    };
    if args.compare {
        let without = run_motion(&motion, &SuiteConfig { predict: false, overlay: None, ..config.clone() })?;
        println!("--- without motion prediction (--no-predict) ---");
        print_summary(&without);
        println!("--- with motion prediction ---");
    }
    let result = run_motion(&motion, &config)?;
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        result.truth.write(dir.join("truth.json"))?;
        result.track.write(dir.join("track.json"))?;
        println!("wrote {}/truth.json, track.json and overlays/", dir.display());
    }
    print_summary(&result);
    Ok(())
}

fn print_summary(result: &voxtrack::suite::ClipResult) {
    for warning in &result.renderer_warnings {
        eprintln!("warning: {warning}");
    }
    println!("{}", result.report);
    println!(
        "per frame: silhouettes {:.2} ms, hull {:.2} ms, fit {:.2} ms, features + filter {:.2} ms → tracker {:.1} fps; {} (re)initializations",
        result.mean_timings.silhouette_ms,
        result.mean_timings.hull_ms,
        result.mean_timings.fit_ms,
        result.mean_timings.predict_ms,
        result.fps,
        result.initializations
    );
    super::suite::print_features("", &result.features);
}
