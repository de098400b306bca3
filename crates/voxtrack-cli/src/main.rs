//! The `voxtrack` command line: argument parsing only; the work is in the library crates.

use clap::{Parser, Subcommand};
use std::process::ExitCode;

mod commands;

/// Markerless full-body motion capture from calibrated cameras.
#[derive(Debug, Parser)]
#[command(name = "voxtrack", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run the stages that exist on the embedded default scene and print a summary.
    Demo(commands::demo::DemoArgs),
    /// Read calibration files of any supported format, print the cameras, write calibration.toml.
    Calibration(commands::calibration::CalibrationArgs),
    /// Per-stage timings on synthetic input, each beside its baseline in the same run.
    Bench(commands::bench::BenchArgs),
    /// Render a synthetic dataset directory from a motion clip.
    Synth(commands::synth::SynthArgs),
    /// Background subtraction: masks as PNG, quality against the dataset's masks.
    Silhouettes(commands::silhouettes::SilhouettesArgs),
    /// Silhouettes → voxel hull: one PLY mesh and PNG preview per frame.
    Hull(commands::hull::HullArgs),
    /// Track a dataset directory or dataset.toml: writes track.json, CSV, TRC, C3D and BVH as it goes.
    Track(commands::track::TrackArgs),
    /// Render every clip under a directory in memory, track and evaluate it.
    Suite(commands::suite::SuiteArgs),
    /// Compare a track with ground truth: MPJPE, PCK@50/100 mm, lost frames, per-joint error.
    Eval(commands::eval::EvalArgs),
    /// Camera calibration from checkerboards: intrinsics, then extrinsics in a shared world.
    Calibrate(commands::calibrate::CalibrateArgs),
    /// Learn movement models (HMMs) from motion clips, with or without labels.
    Learn(commands::learn::LearnArgs),
    /// Recognize the movement of a clip (from truth poses or through the tracker).
    Recognize(commands::recognize::RecognizeArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Demo(args) => commands::demo::run(&args),
        Command::Eval(args) => commands::eval::run(&args),
        Command::Bench(args) => commands::bench::run(&args),
        Command::Synth(args) => commands::synth::run(&args),
        Command::Silhouettes(args) => commands::silhouettes::run(&args),
        Command::Hull(args) => commands::hull::run(&args),
        Command::Track(args) => commands::track::run(&args),
        Command::Suite(args) => commands::suite::run(&args),
        Command::Calibration(args) => commands::calibration::run(&args),
        Command::Calibrate(args) => commands::calibrate::run(&args),
        Command::Learn(args) => commands::learn::run(&args),
        Command::Recognize(args) => commands::recognize::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {}", error_message(&error));
            ExitCode::FAILURE
        }
    }
}

/// The error and its causes joined by ": ", leaving out a cause whose text the message so far
/// already contains (our error types print their source inside their own message, and anyhow's
/// `{:#}` would print it a second time).
fn error_message(error: &anyhow::Error) -> String {
    let mut message = String::new();
    for cause in error.chain() {
        let text = cause.to_string();
        if message.contains(&text) {
            continue;
        }
        if !message.is_empty() {
            message.push_str(": ");
        }
        message.push_str(&text);
    }
    message
}
