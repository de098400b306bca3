//! `voxtrack bench [--json] [--repeats N]`: per-stage timings on synthetic input, each beside
//! its baseline measured in the same run.

use clap::Args;
use serde_json::{Map, Value, json};

/// Arguments of `voxtrack bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
    /// Timed repetitions per figure (medians are reported).
    #[arg(long, default_value_t = 40)]
    repeats: usize,
    /// Seconds of the embedded choreography tracked for `tracker_fps`.
    #[arg(long, default_value_t = 10.0)]
    tracker_seconds: f64,
}

/// Runs `voxtrack bench`.
pub fn run(args: &BenchArgs) -> anyhow::Result<()> {
    let mut figures = Map::new();
    let silhouette_iterations = args.repeats.max(10) * 5;
    figures.insert(
        "silhouette_abs_diff_baseline_vga_ms".into(),
        json!(voxtrack_silhouette::bench::time_abs_diff_baseline_vga_ms(silhouette_iterations)),
    );
    figures.insert(
        "silhouette_running_average_vga_ms".into(),
        json!(voxtrack_silhouette::bench::time_running_average_vga_ms(silhouette_iterations)?),
    );
    figures.insert(
        "silhouette_mixture_vga_ms".into(),
        json!(voxtrack_silhouette::bench::time_mixture_vga_ms(silhouette_iterations)?),
    );
    let hull = voxtrack::hull::bench::hull_timings(args.repeats)?;
    figures.insert("hull_128_4_ms".into(), json!(hull.hull_128_4_ms));
    figures.insert("hull_256_8_ms".into(), json!(hull.hull_256_8_ms));
    figures.insert("hull_reference_128_4_ms".into(), json!(hull.hull_reference_128_4_ms));
    figures.insert("hull_lut_128_4_ms".into(), json!(hull.hull_lut_128_4_ms));
    // The whole tracker (silhouettes + hull + fit + features and filter, 2 cores) on the embedded choreography with
    // the suite's defaults: 4 VGA cameras, 128³.
    let motion = voxtrack::synth::demo_choreography();
    let suite = voxtrack::suite::SuiteConfig { seconds: args.tracker_seconds, ..Default::default() };
    let tracked = voxtrack::suite::run_motion(&motion, &suite)?;
    for warning in &tracked.renderer_warnings {
        eprintln!("warning: {warning}");
    }
    figures.insert("tracker_fps".into(), json!(tracked.fps));
    figures.insert("tracker_silhouette_ms".into(), json!(tracked.mean_timings.silhouette_ms));
    figures.insert("tracker_hull_ms".into(), json!(tracked.mean_timings.hull_ms));
    figures.insert("tracker_fit_ms".into(), json!(tracked.mean_timings.fit_ms));
    figures.insert("tracker_predict_ms".into(), json!(tracked.mean_timings.predict_ms));
    if args.json {
        println!("{}", Value::Object(figures));
    } else {
        for (key, value) in &figures {
            println!("{key:32} {:>10.3}", value.as_f64().unwrap_or(f64::NAN));
        }
        println!(
            "silhouettes: mixture {:.2}× the naive |I − B| threshold's time, running average {:.2}×",
            figures["silhouette_mixture_vga_ms"].as_f64().unwrap_or(f64::NAN)
                / figures["silhouette_abs_diff_baseline_vga_ms"].as_f64().unwrap_or(f64::NAN),
            figures["silhouette_running_average_vga_ms"].as_f64().unwrap_or(f64::NAN)
                / figures["silhouette_abs_diff_baseline_vga_ms"].as_f64().unwrap_or(f64::NAN),
        );
        println!(
            "hull: octree 128³×4 is {:.0}× faster than the reference carve of the same masks",
            hull.hull_reference_128_4_ms / hull.hull_128_4_ms
        );
    }
    Ok(())
}
