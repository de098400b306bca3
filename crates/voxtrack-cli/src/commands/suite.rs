//! `voxtrack suite --motions DIR [...]`: render every clip in memory, track, evaluate.

use clap::Args;
use std::path::PathBuf;
use voxtrack::mocap::Motion;
use voxtrack::suite::{
    ClipResult, FeatureErrors, MaskSource, SuiteConfig, bvh_files, overall, recovery_frames, run_motion,
};

/// Error tolerance of the missing-measurement test: recovered when a frame's error is within
/// this factor of the usual error (plus 10 mm).
const RECOVERY_TOLERANCE: f64 = 1.25;

/// Arguments of `voxtrack suite`.
#[derive(Debug, Args)]
pub struct SuiteArgs {
    /// Directory searched recursively for .bvh clips.
    #[arg(long)]
    motions: PathBuf,
    /// Seconds of each clip, from its start.
    #[arg(long, default_value_t = 10.0)]
    seconds: f64,
    /// Cameras in the ring.
    #[arg(long, default_value_t = 4)]
    cameras: usize,
    /// Voxels per axis.
    #[arg(long, default_value_t = 128)]
    resolution: usize,
    /// Track every K-th frame.
    #[arg(long, default_value_t = 1)]
    every: usize,
    /// Switch motion prediction off.
    #[arg(long)]
    no_predict: bool,
    /// Run every clip twice, with and without motion prediction, and print both.
    #[arg(long, conflicts_with = "no_predict")]
    compare: bool,
    /// Missing-measurement test: hide the hands' skin for 0.5 s from this second of each clip.
    #[arg(long)]
    hide_hands: Option<f64>,
    /// Track from the renderer's exact masks instead of background subtraction.
    #[arg(long)]
    truth_masks: bool,
    /// Only clips whose path contains this text.
    #[arg(long)]
    filter: Option<String>,
    /// Write a skeleton overlay PNG of every 30th tracked frame here.
    #[arg(long)]
    overlay: Option<PathBuf>,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

fn clip_json(r: &ClipResult) -> serde_json::Value {
    serde_json::json!({
        "name": r.name.rsplit('/').next().unwrap_or(&r.name),
        "frames": r.frames,
        "mpjpe_mm": r.mpjpe_mm,
        "pck50": r.pck50,
        "lost_frames": r.lost_frames,
        "fps": r.fps,
    })
}

fn features_json(f: &FeatureErrors) -> serde_json::Value {
    let skin = f.median_mm();
    let joint = f.median_joint_mm();
    let names = ["head", "left_hand", "right_hand"];
    let per: serde_json::Map<String, serde_json::Value> = (0..3)
        .map(|i| {
            (
                names[i].to_string(),
                serde_json::json!({
                    "found_fraction": f.found[i] as f64 / f.frames.max(1) as f64,
                    "median_mm": skin[i],
                    "median_vs_joint_mm": joint[i],
                }),
            )
        })
        .collect();
    serde_json::Value::Object(per)
}

/// One line per feature: found fraction and median errors.
pub fn print_features(label: &str, f: &FeatureErrors) {
    if f.frames == 0 {
        return;
    }
    let skin = f.median_mm();
    let joint = f.median_joint_mm();
    let text: Vec<String> = ["head", "left hand", "right hand"]
        .iter()
        .enumerate()
        .map(|(i, n)| {
            format!(
                "{n} found {:.1} %, median {:.1} mm (vs joint {:.1} mm)",
                100.0 * f.found[i] as f64 / f.frames as f64,
                skin[i].unwrap_or(f64::NAN),
                joint[i].unwrap_or(f64::NAN)
            )
        })
        .collect();
    println!("{label}features over {} frames: {}", f.frames, text.join("; "));
}

struct Run {
    label: &'static str,
    config: SuiteConfig,
    results: Vec<ClipResult>,
}

/// Runs `voxtrack suite`.
pub fn run(args: &SuiteArgs) -> anyhow::Result<()> {
    anyhow::ensure!(args.seconds.is_finite() && args.seconds > 0.0, "--seconds must be positive");
    anyhow::ensure!(args.every >= 1, "--every must be at least 1");
    let config = SuiteConfig {
        seconds: args.seconds,
        cameras: args.cameras,
        resolution: args.resolution,
        every: args.every,
        predict: !args.no_predict,
        masks: if args.truth_masks { MaskSource::Truth } else { MaskSource::Silhouettes },
        overlay: args.overlay.clone().map(|d| (d, 30)),
        hide_hands_s: args.hide_hands.map(|s| (s, 0.5)),
        ..SuiteConfig::default()
    };
    let mut runs = vec![Run { label: "", config: config.clone(), results: Vec::new() }];
    if args.compare {
        runs[0].label = "predict:    ";
        runs.push(Run {
            label: "no-predict: ",
            config: SuiteConfig { predict: false, overlay: None, ..config },
            results: Vec::new(),
        });
    }
    for path in bvh_files(&args.motions)? {
        if args.filter.as_ref().is_some_and(|f| !path.to_string_lossy().contains(f.as_str())) {
            continue;
        }
        let motion = Motion::from_bvh_file(&path)?;
        for run in &mut runs {
            let result = run_motion(&motion, &run.config)?;
            if !args.json {
                println!(
                    "{}{:58} {:5} frames  MPJPE {:7.1} mm  PCK50 {:5.1} %  lost {:4}  {:6.1} fps",
                    run.label,
                    path.file_name().unwrap_or_default().to_string_lossy(),
                    result.frames,
                    result.mpjpe_mm.unwrap_or(f64::NAN),
                    result.pck50.unwrap_or(f64::NAN) * 100.0,
                    result.lost_frames,
                    result.fps
                );
                if let Some((start, end)) = result.hidden_frames {
                    let frame_fps = motion.fps() / args.every as f64;
                    let window: Vec<String> = result
                        .frame_errors_mm
                        .iter()
                        .filter(|(i, _)| *i + 3 * args.every >= start && *i < end + 8 * args.every)
                        .map(|(i, e)| format!("{i}:{:.0}", e.unwrap_or(f64::NAN)))
                        .collect();
                    let recovered = recovery_frames(&result, frame_fps, RECOVERY_TOLERANCE);
                    println!(
                        "{}  hands' skin hidden in frames {start}..{end} ({} hand features found there); recovered after {} tracked frames (usual {:.1} mm); errors {}",
                        run.label,
                        result.hidden_hands_found,
                        recovered.map_or("never".to_string(), |(k, _)| k.to_string()),
                        recovered.map_or(f64::NAN, |(_, u)| u),
                        window.join(" ")
                    );
                }
            }
            run.results.push(result);
        }
    }
    anyhow::ensure!(runs.iter().all(|r| !r.results.is_empty()), "no clip matched");
    let mut json_runs = Vec::new();
    for run in &runs {
        let all = overall(&run.results);
        let mut features = FeatureErrors::default();
        for r in &run.results {
            features.extend(&r.features);
        }
        if args.json {
            let clips: Vec<_> = run.results.iter().map(clip_json).collect();
            let mut object = serde_json::json!({ "clips": clips, "overall": all });
            if features.frames > 0 {
                object["features"] = features_json(&features);
            }
            json_runs.push(object);
        } else {
            println!(
                "{}overall: {} frames, MPJPE {:.1} mm, PCK50 {:.1} %, lost {} ({:.2} %), tracker {:.1} fps",
                run.label,
                all.frames,
                all.mpjpe_mm.unwrap_or(f64::NAN),
                all.pck50.unwrap_or(f64::NAN) * 100.0,
                all.lost_frames,
                100.0 * all.lost_frames as f64 / all.frames.max(1) as f64,
                all.fps
            );
            print_features(run.label, &features);
        }
    }
    if args.json {
        let mut first = json_runs.remove(0);
        if let Some(without) = json_runs.pop() {
            first["no_predict"] = without;
        }
        println!("{first}");
    }
    Ok(())
}
