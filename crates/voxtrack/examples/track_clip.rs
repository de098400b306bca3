//! Renders one clip in memory, tracks it from the exact masks and prints the evaluation.
//!
//! `cargo run --release -p voxtrack --example track_clip -- CLIP.bvh [SECONDS] [OVERLAY_DIR]`

use voxtrack::mocap::Motion;
use voxtrack::suite::{MaskSource, SuiteConfig, run_motion};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = args.next().ok_or("usage: track_clip CLIP.bvh [SECONDS]")?;
    let seconds: f64 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(10.0);
    let motion = Motion::from_bvh_file(&path)?;
    let overlay = args.next().map(|dir| (std::path::PathBuf::from(dir), 30));
    let masks =
        if std::env::var("VT_TRUTH_MASKS").is_ok() { MaskSource::Truth } else { MaskSource::Silhouettes };
    let result = run_motion(&motion, &SuiteConfig { seconds, overlay, masks, ..SuiteConfig::default() })?;
    println!("{}", result.report);
    let (_, per_frame) = voxtrack::mocap::eval::evaluate_frames(&result.truth, &result.track)?;
    let line: Vec<String> =
        per_frame.iter().step_by(10).map(|f| f.mean_mm.map_or("-".into(), |m| format!("{m:.0}"))).collect();
    println!("mean error every 10th frame (mm): {}", line.join(" "));
    println!(
        "timings per frame: silhouettes {:.2} ms, hull {:.2} ms, fit {:.2} ms → {:.1} fps; {} initializations",
        result.mean_timings.silhouette_ms,
        result.mean_timings.hull_ms,
        result.mean_timings.fit_ms,
        result.fps,
        result.initializations
    );
    Ok(())
}
