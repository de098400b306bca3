//! Runs a few clips with fitting options from the environment (VT_PRIOR, VT_ITERS, VT_HUBER,
//! VT_INSIDE, VT_OUTLIER) and prints the overall figures: for choosing defaults by measurement.
//!
//! `VT_PRIOR=0.5 cargo run --release -p voxtrack --example tune -- SECONDS CLIP.bvh...`

use voxtrack::body::FitConfig;
use voxtrack::mocap::Motion;
use voxtrack::suite::{MaskSource, SuiteConfig, overall, run_motion};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let seconds: f64 = args.next().ok_or("usage: tune SECONDS CLIP.bvh...")?.parse()?;
    let env = |name: &str| std::env::var(name).ok().and_then(|v| v.parse::<f64>().ok());
    let mut fit = FitConfig::default();
    let grid = voxtrack::hull::VoxelGrid::default_workspace(128)?;
    fit.surface_offset_m = 0.5 * grid.voxel_size_m().x;
    if let Some(v) = env("VT_PRIOR") {
        fit.prior_weight = v;
    }
    if let Some(v) = env("VT_ITERS") {
        fit.max_iterations = v as usize;
    }
    if let Some(v) = env("VT_HUBER") {
        fit.huber_m = v;
        fit.outside_huber_m = v;
    }
    if let Some(v) = env("VT_INSIDE") {
        fit.inside_weight = v;
    }
    if let Some(v) = env("VT_OUTLIER") {
        fit.outlier_distance_m = v;
    }
    let predict = env("VT_NOPREDICT").is_none();
    let masks = if env("VT_SIL").is_some() { MaskSource::Silhouettes } else { MaskSource::Truth };
    let hands = env("VT_NOHANDS").is_none();
    let config = SuiteConfig { seconds, masks, fit: Some(fit), predict, hands, ..SuiteConfig::default() };
    let mut results = Vec::new();
    for path in args {
        let r = run_motion(&Motion::from_bvh_file(&path)?, &config)?;
        println!(
            "  {:50} {:6.1} mm lost {:3} init {}",
            path.rsplit('/').next().unwrap_or(&path),
            r.mpjpe_mm.unwrap_or(f64::NAN),
            r.lost_frames,
            r.initializations
        );
        results.push(r);
    }
    let all = overall(&results);
    println!(
        "overall {:.1} mm, lost {}, {:.1} fps",
        all.mpjpe_mm.unwrap_or(f64::NAN),
        all.lost_frames,
        all.fps
    );
    Ok(())
}
