//! Tracks a few clips with motion-prediction options from the environment, beside
//! `--no-predict` in the same run, and prints MPJPE, lost frames and the features' errors:
//! for choosing the filter's defaults by measurement.
//!
//! `VT_GOALS=1 cargo run --release -p voxtrack --example predict_tune -- SECONDS CLIP.bvh|demo...`
//!
//! Options (unset: the defaults of `PredictionConfig`): VT_ACC (angle acceleration density),
//! VT_ROOTACC, VT_FITSIG (rad), VT_FLOOR (m), VT_GOALS (0/1), VT_HEADGOAL (0/1), VT_GOALW, VT_GOALNIS,
//! VT_FILTERED (0/1), VT_FEATURES (0/1), VT_GATE (probability, 0: none), VT_ADAPT (0/1),
//! VT_EVERY (track every K-th frame), VT_HIDE (hide the hands' skin for 0.5 s from this
//! second), VT_ONLY (1: prediction only, skip the `--no-predict` run).

use voxtrack::mocap::Motion;
use voxtrack::prediction::PredictionConfig;
use voxtrack::suite::{
    ClipResult, FeatureErrors, MaskSource, SuiteConfig, overall, recovery_frames, run_motion,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let seconds: f64 = args.next().ok_or("usage: predict_tune SECONDS CLIP.bvh|demo...")?.parse()?;
    let env = |name: &str| std::env::var(name).ok().and_then(|v| v.parse::<f64>().ok());
    let mut p = PredictionConfig::default();
    if let Some(v) = env("VT_ACC") {
        p.angle_accel_density = v;
    }
    if let Some(v) = env("VT_ROOTACC") {
        p.root_accel_density = v;
    }
    if let Some(v) = env("VT_FITSIG") {
        p.fit_sigma_rad = v;
    }
    if let Some(v) = env("VT_FLOOR") {
        p.feature_floor_sigma_m = v;
    }
    if let Some(v) = env("VT_GOALS") {
        p.feature_goals = v > 0.0;
    }
    if let Some(v) = env("VT_HEADGOAL") {
        p.head_goal = v > 0.0;
    }
    if let Some(v) = env("VT_GOALW") {
        p.feature_goal_weight = v;
    }
    if let Some(v) = env("VT_GOALNIS") {
        p.feature_goal_max_nis = v;
    }
    if let Some(v) = env("VT_FILTERED") {
        p.output_filtered = v > 0.0;
    }
    if let Some(v) = env("VT_FEATURES") {
        p.features = v > 0.0;
    }
    if let Some(v) = env("VT_GATE") {
        p.feature_gate_probability = (v > 0.0).then_some(v);
    }
    if let Some(v) = env("VT_ADAPT") {
        p.adaptive = v > 0.0;
    }
    let every = env("VT_EVERY").map_or(1, |v| v.max(1.0) as usize);
    let hide = env("VT_HIDE").map(|s| (s, 0.5));
    let only = env("VT_ONLY").is_some_and(|v| v > 0.0);
    let base = SuiteConfig {
        seconds,
        masks: MaskSource::Silhouettes,
        every,
        prediction: Some(p),
        hide_hands_s: hide,
        ..SuiteConfig::default()
    };
    let runs: Vec<(&str, SuiteConfig)> = if only {
        vec![("predict", base)]
    } else {
        vec![("predict", base.clone()), ("no-predict", SuiteConfig { predict: false, ..base })]
    };
    let mut results: Vec<Vec<ClipResult>> = vec![Vec::new(); runs.len()];
    for path in args {
        let motion =
            if path == "demo" { voxtrack::synth::demo_choreography() } else { Motion::from_bvh_file(&path)? };
        for (r, (label, config)) in runs.iter().enumerate() {
            let result = run_motion(&motion, config)?;
            let recovery = recovery_frames(&result, motion.fps() / every as f64, 1.25);
            println!(
                "  {label:10} {:44} {:6.1} mm lost {:3} init {:2} {:5.1} fps{}",
                path.rsplit('/').next().unwrap_or(&path),
                result.mpjpe_mm.unwrap_or(f64::NAN),
                result.lost_frames,
                result.initializations,
                result.fps,
                match (result.hidden_frames, recovery) {
                    (Some(_), Some((k, usual))) => format!(
                        " recovered after {k} frames (usual {usual:.1} mm; {} hand features found while hidden)",
                        result.hidden_hands_found
                    ),
                    (Some(_), None) => " never recovered".to_string(),
                    _ => String::new(),
                }
            );
            results[r].push(result);
        }
    }
    for ((label, _), results) in runs.iter().zip(&results) {
        let all = overall(results);
        let mut features = FeatureErrors::default();
        for r in results {
            features.extend(&r.features);
        }
        let m = features.median_mm();
        println!(
            "{label:10} overall {:.1} mm, lost {} of {} ({:.2} %), {:.1} fps; features median head {:.1} left {:.1} right {:.1} mm, found {:?} of {}",
            all.mpjpe_mm.unwrap_or(f64::NAN),
            all.lost_frames,
            all.frames,
            100.0 * all.lost_frames as f64 / all.frames.max(1) as f64,
            all.fps,
            m[0].unwrap_or(f64::NAN),
            m[1].unwrap_or(f64::NAN),
            m[2].unwrap_or(f64::NAN),
            features.found,
            features.frames
        );
    }
    Ok(())
}
