//! `voxtrack suite --motions DIR [...]`: render every clip in memory, track, evaluate.

use anyhow::Context;
use clap::Args;
use std::path::PathBuf;
use std::sync::Arc;
use voxtrack::mocap::Motion;
use voxtrack::recognition::RecognitionConfig;
use voxtrack::suite::{
    ClipResult, FeatureErrors, JointError, MaskSource, SuiteConfig, bvh_files, joint_errors, overall,
    recovery_frames, run_motion,
};
use voxtrack_motion::MotionModelSet;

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
    /// Write a skeleton overlay PNG (truth and tracked skeletons over every view) of every
    /// `--overlay-every`-th tracked frame here.
    #[arg(long)]
    overlay: Option<PathBuf>,
    /// With --overlay: one PNG every this many tracked frames.
    #[arg(long, default_value_t = 30, value_parser = clap::value_parser!(u64).range(1..))]
    overlay_every: u64,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
    /// Also report each joint's error in the body's heading frame over the frames not lost
    /// with the person inside the box: mean distance, bias (mean of tracked minus truth,
    /// forward / outwards / up) and spread; in the JSON as `per_joint`.
    #[arg(long)]
    per_joint: bool,
    /// Movement model (`voxtrack learn`): recognize each clip online from its tracked poses
    /// and print the label (the recognizer does not steer the tracker).
    #[arg(long, value_name = "MODEL", conflicts_with = "hmm_control")]
    model: Option<PathBuf>,
    /// Movement model whose prediction is the filter's control input (thesis §5.1): every
    /// clip is tracked twice, with constant-velocity prediction alone and with the HMM's
    /// control input, and both are printed with the change of MPJPE.
    #[arg(long, value_name = "MODEL", conflicts_with_all = ["compare", "no_predict"])]
    hmm_control: Option<PathBuf>,
    /// The control input's ceiling (a diagnostic that reads the truth): every clip is tracked
    /// twice, with constant-velocity prediction alone and with the truth wrists of the next
    /// tracked frame as the control's targets (what a perfect movement model could give),
    /// and both are printed with the change of MPJPE.
    #[arg(long, conflicts_with_all = ["compare", "no_predict", "hmm_control"])]
    oracle_control: bool,
    /// With --hmm-control or --oracle-control: how far the control moves the wrists from the constant-velocity
    /// prediction towards the HMM's (0–1).
    #[arg(long, default_value_t = voxtrack::recognition::DEFAULT_CONTROL_GAIN)]
    control_gain: f64,
    /// With --hmm-control: no control while the online label's posterior is below this.
    #[arg(long, default_value_t = voxtrack::recognition::DEFAULT_MIN_CONFIDENCE)]
    control_min_confidence: f64,
    /// Write each clip's track (the first run's) to DIR/<clip stem>.json, the format of
    /// `voxtrack track`'s track.json: e.g. to learn a movement model from tracked poses
    /// (`voxtrack learn --tracks DIR`).
    #[arg(long, value_name = "DIR")]
    save_tracks: Option<PathBuf>,
}

fn clip_json(r: &ClipResult) -> serde_json::Value {
    serde_json::json!({
        "name": r.name.rsplit('/').next().unwrap_or(&r.name),
        "frames": r.frames,
        "mpjpe_mm": r.mpjpe_mm,
        "pck50": r.pck50,
        "lost_frames": r.lost_frames,
        "fps": r.fps,
        "out_of_volume_frames": r.out_of_volume_frames,
        "in_volume": r.in_volume.as_ref().map(|e| serde_json::json!({
            "frames": e.frames,
            "mpjpe_mm": e.mpjpe_mm,
            "lost_frames": e.lost_frames,
        })),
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

/// The per-joint table of `--per-joint`.
fn print_joint_errors(label: &str, errors: &[JointError]) {
    println!(
        "{label}per joint, in the box, not lost (mm; bias = mean tracked - truth, forward / outwards / up):"
    );
    println!("{label}  {:<11} {:>6} {:>7} {:>22} {:>22}", "joint", "frames", "mean", "bias", "spread");
    for (joint, e) in voxtrack::core::CanonicalJoint::ALL.iter().zip(errors) {
        println!(
            "{label}  {:<11} {:>6} {:>7.1} {:>6.1} {:>6.1} {:>6.1}    {:>6.1} {:>6.1} {:>6.1}",
            joint.name(),
            e.frames,
            e.mean_mm,
            e.bias_mm[0],
            e.bias_mm[1],
            e.bias_mm[2],
            e.spread_mm[0],
            e.spread_mm[1],
            e.spread_mm[2]
        );
    }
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
        overlay: args.overlay.clone().map(|d| (d, args.overlay_every as usize)),
        hide_hands_s: args.hide_hands.map(|s| (s, 0.5)),
        ..SuiteConfig::default()
    };
    let load = |path: &PathBuf| -> anyhow::Result<Arc<MotionModelSet>> {
        Ok(Arc::new(MotionModelSet::load(path).with_context(|| format!("reading {}", path.display()))?))
    };
    let config = match (&args.model, &args.hmm_control) {
        (Some(path), _) => {
            SuiteConfig { recognition: Some((load(path)?, RecognitionConfig::default())), ..config }
        }
        _ => config,
    };
    let mut runs = vec![Run { label: "", config: config.clone(), results: Vec::new() }];
    if let Some(path) = &args.hmm_control {
        let control = RecognitionConfig {
            control: true,
            gain: args.control_gain,
            min_confidence: args.control_min_confidence,
            ..RecognitionConfig::default()
        };
        runs[0].label = "cv:  ";
        runs.push(Run {
            label: "hmm: ",
            config: SuiteConfig {
                recognition: Some((load(path)?, control)),
                overlay: None,
                ..config.clone()
            },
            results: Vec::new(),
        });
    }
    if args.oracle_control {
        let oracle = RecognitionConfig {
            control: true,
            gain: args.control_gain,
            max_shift_m: f64::INFINITY,
            iterations: 10,
            ..RecognitionConfig::default()
        };
        runs[0].label = "cv:     ";
        runs.push(Run {
            label: "oracle: ",
            config: SuiteConfig { oracle_control: Some(oracle), overlay: None, ..config.clone() },
            results: Vec::new(),
        });
    }
    if let Some(dir) = &args.save_tracks {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    if args.compare {
        runs[0].label = "predict:    ";
        runs.push(Run {
            label: "no-predict: ",
            config: SuiteConfig { predict: false, overlay: None, ..config },
            results: Vec::new(),
        });
    }
    let mut warned: Vec<String> = Vec::new();
    for path in bvh_files(&args.motions)? {
        if args.filter.as_ref().is_some_and(|f| !path.to_string_lossy().contains(f.as_str())) {
            continue;
        }
        let motion = Motion::from_bvh_file(&path)?;
        for (k, run) in runs.iter_mut().enumerate() {
            let result = run_motion(&motion, &run.config)?;
            for warning in &result.renderer_warnings {
                if !warned.contains(warning) {
                    eprintln!("warning: {warning}");
                    warned.push(warning.clone());
                }
            }
            if let (Some(dir), 0) = (&args.save_tracks, k) {
                let stem = path.file_stem().unwrap_or_default().to_string_lossy();
                let out = dir.join(format!("{stem}.json"));
                result.track.write(&out).with_context(|| format!("writing {}", out.display()))?;
            }
            if !args.json {
                println!(
                    "{}{:58} {:5} frames  MPJPE {:7.1} mm  PCK50 {:5.1} %  lost {:4}  {:6.1} fps{}",
                    run.label,
                    path.file_name().unwrap_or_default().to_string_lossy(),
                    result.frames,
                    result.mpjpe_mm.unwrap_or(f64::NAN),
                    result.pck50.unwrap_or(f64::NAN) * 100.0,
                    result.lost_frames,
                    result.fps,
                    if result.out_of_volume_frames > 0 {
                        format!("  ({} frames out of the box)", result.out_of_volume_frames)
                    } else {
                        String::new()
                    }
                );
                if run.config.recognition.is_some() {
                    println!(
                        "{}  movement: {} (online: {}){}",
                        run.label,
                        result.label.as_deref().unwrap_or("-"),
                        voxtrack::recognition::label_runs(&result.labels),
                        if result.controlled_frames > 0 {
                            format!(
                                "; control input in {} of {} tracked frames",
                                result.controlled_frames,
                                result.labels.len()
                            )
                        } else {
                            String::new()
                        }
                    );
                }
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
    let grid = voxtrack::TrackerConfig::with_resolution(args.resolution)?.grid;
    for run in &runs {
        let all = overall(&run.results);
        let per_joint = args.per_joint.then(|| joint_errors(&run.results, &grid, true));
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
            if let Some(per_joint) = &per_joint {
                let names = voxtrack::core::CanonicalJoint::ALL.map(|j| j.name());
                object["per_joint"] = serde_json::json!(
                    names
                        .iter()
                        .zip(per_joint)
                        .map(|(n, e)| (n.to_string(), serde_json::json!(e)))
                        .collect::<serde_json::Map<_, _>>()
                );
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
            if all.out_of_volume_frames > 0 {
                let inside = all.frames - all.out_of_volume_frames;
                println!(
                    "{}  {} frames with the person partly out of the workspace box; in it: {} frames, MPJPE {:.1} mm, lost {} ({:.2} %)",
                    run.label,
                    all.out_of_volume_frames,
                    inside,
                    all.in_volume_mpjpe_mm.unwrap_or(f64::NAN),
                    all.in_volume_lost_frames,
                    100.0 * all.in_volume_lost_frames as f64 / inside.max(1) as f64
                );
            }
            print_features(run.label, &features);
            if let Some(per_joint) = &per_joint {
                print_joint_errors(run.label, per_joint);
            }
        }
    }
    if let [cv, hmm] = runs.as_slice()
        && (args.hmm_control.is_some() || args.oracle_control)
    {
        let (a, b) = (overall(&cv.results).mpjpe_mm, overall(&hmm.results).mpjpe_mm);
        if let (Some(a), Some(b), false) = (a, b, args.json) {
            let wrists = |run: &Run| {
                let e: Vec<f64> = run
                    .results
                    .iter()
                    .flat_map(|r| r.predicted_wrist_errors_m.iter().flatten().copied())
                    .collect();
                1e3 * e.iter().sum::<f64>() / e.len().max(1) as f64
            };
            println!(
                "{} control vs constant velocity alone: MPJPE {b:.1} vs {a:.1} mm ({:+.1} %); predicted wrists {:.1} vs {:.1} mm from the truth",
                if args.oracle_control { "Oracle (truth)" } else { "HMM" },
                100.0 * (b - a) / a.max(1e-9),
                wrists(hmm),
                wrists(cv)
            );
        }
    }
    if args.json {
        let mut first = json_runs.remove(0);
        if let Some(second) = json_runs.pop() {
            let key = if args.hmm_control.is_some() {
                "hmm_control"
            } else if args.oracle_control {
                "oracle_control"
            } else {
                "no_predict"
            };
            first[key] = second;
        }
        println!("{first}");
    }
    Ok(())
}
