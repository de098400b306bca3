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
}

/// Runs `voxtrack bench`.
pub fn run(args: &BenchArgs) -> anyhow::Result<()> {
    let mut figures = Map::new();
    let hull = voxtrack::hull::bench::hull_timings(args.repeats)?;
    figures.insert("hull_128_4_ms".into(), json!(hull.hull_128_4_ms));
    figures.insert("hull_256_8_ms".into(), json!(hull.hull_256_8_ms));
    figures.insert("hull_reference_128_4_ms".into(), json!(hull.hull_reference_128_4_ms));
    figures.insert("hull_lut_128_4_ms".into(), json!(hull.hull_lut_128_4_ms));
    if args.json {
        println!("{}", Value::Object(figures));
    } else {
        for (key, value) in &figures {
            println!("{key:32} {:>10.3}", value.as_f64().unwrap_or(f64::NAN));
        }
        println!(
            "hull: octree 128³×4 is {:.0}× faster than the reference carve of the same masks",
            hull.hull_reference_128_4_ms / hull.hull_128_4_ms
        );
    }
    Ok(())
}
