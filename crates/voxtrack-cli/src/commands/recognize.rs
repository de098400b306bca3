//! `voxtrack recognize --model MODEL --motion CLIP.bvh [--through-tracker] [--json]`.
//!
//! Recognizes the movement of a clip with a model from `voxtrack learn`: the class of the
//! whole clip, the per-class log-likelihoods and the online label after every frame. From
//! the clip's truth poses by default; with `--through-tracker` the clip is rendered by four
//! cameras, tracked (`voxtrack::suite::run_motion`, the `voxtrack suite` pipeline) and
//! recognized from the *tracked* poses (frames the tracker lost count as missing).

use anyhow::Context;
use clap::Args;
use std::path::PathBuf;
use voxtrack::mocap::Motion;
use voxtrack::suite::{SuiteConfig, run_motion};
use voxtrack_motion::{MotionModelSet, Recognition, load_motion_file, recognize_with_gaps};

/// Arguments of `voxtrack recognize`.
#[derive(Debug, Args)]
pub struct RecognizeArgs {
    /// Model file from `voxtrack learn`.
    #[arg(long)]
    model: PathBuf,
    /// The clip (.bvh).
    #[arg(long)]
    motion: PathBuf,
    /// Render the clip, track it and recognize from the tracked poses.
    #[arg(long)]
    through_tracker: bool,
    /// Only the first S seconds of the clip (default: all of it).
    #[arg(long)]
    seconds: Option<f64>,
    /// With --through-tracker: track every K-th frame only.
    #[arg(long, default_value_t = 1)]
    every: usize,
    /// With --through-tracker: also write the tracked poses here (track JSON, as `voxtrack
    /// track` writes), e.g. to evaluate recognition on them again without tracking.
    #[arg(long, requires = "through_tracker")]
    save_track: Option<PathBuf>,
    /// Print one JSON object `{"clip","label","scores","frames","latency_frames"}`.
    #[arg(long)]
    json: bool,
}

/// Poses to recognize and their frame rate.
struct Input {
    poses: Vec<Option<voxtrack::core::JointPositions>>,
    fps: f64,
    /// What the tracker achieved, for the human-readable output.
    tracking: Option<String>,
}

fn truth_input(args: &RecognizeArgs) -> anyhow::Result<Input> {
    let (mut poses, fps) = load_motion_file(&args.motion)?;
    if let Some(s) = args.seconds {
        poses.truncate(((s * fps).round() as usize).max(1));
    }
    Ok(Input { poses: poses.into_iter().map(Some).collect(), fps, tracking: None })
}

/// Renders, tracks and returns the tracked poses (a local adapter over the facade's suite
/// runner: its `ClipResult::track` holds the tracked pose of every tracked frame).
fn tracked_input(args: &RecognizeArgs) -> anyhow::Result<Input> {
    anyhow::ensure!(args.every >= 1, "--every must be at least 1");
    let motion =
        Motion::from_bvh_file(&args.motion).with_context(|| format!("reading {}", args.motion.display()))?;
    let config = SuiteConfig {
        seconds: args.seconds.unwrap_or(f64::INFINITY),
        every: args.every,
        ..SuiteConfig::default()
    };
    let result = run_motion(&motion, &config)?;
    if let Some(path) = &args.save_track {
        result.track.write(path).with_context(|| format!("writing {}", path.display()))?;
    }
    let poses = result.track.frames.iter().map(|f| if f.lost { None } else { f.positions }).collect();
    let tracking = format!(
        "tracked {} frames at {:.1} fps: MPJPE {} mm, {} lost",
        result.frames,
        result.fps,
        result.mpjpe_mm.map_or_else(|| "-".to_string(), |m| format!("{m:.1}")),
        result.lost_frames
    );
    Ok(Input { poses, fps: motion.fps() / args.every as f64, tracking: Some(tracking) })
}

/// The online labels as runs: `0-12 walk, 13-89 run`.
fn runs(frames: &[Option<String>]) -> String {
    let mut out: Vec<String> = Vec::new();
    let mut start = 0;
    for t in 1..=frames.len() {
        if t == frames.len() || frames[t] != frames[start] {
            let label = frames[start].as_deref().unwrap_or("-");
            out.push(format!("{start}-{} {label}", t - 1));
            start = t;
        }
    }
    out.join(", ")
}

/// Runs `voxtrack recognize`.
pub fn run(args: &RecognizeArgs) -> anyhow::Result<()> {
    let model = MotionModelSet::load(&args.model)?;
    let input = if args.through_tracker { tracked_input(args)? } else { truth_input(args)? };
    let result: Recognition = recognize_with_gaps(&model, &input.poses, input.fps)?;
    let clip = args.motion.file_name().map_or_else(String::new, |s| s.to_string_lossy().into_owned());
    if args.json {
        println!("{}", serde_json::to_string(&result.for_clip(clip))?);
        return Ok(());
    }
    if let Some(t) = &input.tracking {
        println!("{t}");
    }
    println!(
        "{clip}: {} (latency {} frames, {:.2} s)",
        result.label,
        result.latency_frames,
        result.latency_frames as f64 / input.fps
    );
    let mut scores: Vec<(&String, &f64)> = result.scores.iter().collect();
    scores.sort_by(|a, b| b.1.total_cmp(a.1));
    for (label, ll) in scores {
        println!("  {label:<24} {ll:>12.1}");
    }
    println!("online: {}", runs(&result.frames));
    Ok(())
}
