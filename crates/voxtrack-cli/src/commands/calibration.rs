//! `voxtrack calibration FILES... [--out calibration.toml] [--up AXIS] [--metres-per-unit M]`:
//! reads calibration files in any supported format, prints each camera, and writes the rig as
//! `calibration.toml`. Given one `dataset.toml` (or a folder holding one), prints the rig as the
//! manifest turns it into our world (its `units` and `up`; `--up` and `--metres-per-unit` are
//! then ignored).

use anyhow::Context;
use clap::Args;
use nalgebra::Point3;
use std::path::PathBuf;
use voxtrack_camera::{ImportOptions, UpAxis, convert_world_up, load_many, write_rig};

/// Arguments of `voxtrack calibration`.
#[derive(Debug, Args)]
pub struct CalibrationArgs {
    /// Calibration files (native TOML, Pose2Sim Calib.toml, OpenCV XML/YAML, 3×4 P-matrix XML,
    /// Qualisys QCA); several single-camera files make one rig, in the order given.
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// Write the rig as voxtrack's native calibration.toml here.
    #[arg(long)]
    out: Option<PathBuf>,
    /// The calibration world's up axis (+z, -z, +y, -y, +x, -x); converted to our z-up world.
    #[arg(long, default_value = "+z", allow_hyphen_values = true)]
    up: String,
    /// Metres per unit of OpenCV translation vectors (default: millimetres).
    #[arg(long)]
    metres_per_unit: Option<f64>,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

/// Whether a TOML file is a dataset manifest (it has `[[cameras]]` with `frames`), not a rig.
fn is_manifest(path: &std::path::Path) -> bool {
    std::fs::read_to_string(path).is_ok_and(|text| text.contains("frames") && text.contains("[[cameras]]"))
}

/// Runs `voxtrack calibration`.
pub fn run(args: &CalibrationArgs) -> anyhow::Result<()> {
    let mut options = ImportOptions::default();
    if let Some(m) = args.metres_per_unit {
        anyhow::ensure!(m.is_finite() && m > 0.0, "--metres-per-unit must be positive, got {m}");
        options.opencv_metres_per_unit = m;
    }
    let manifest = match args.files.as_slice() {
        [one] if one.join(voxtrack_capture::MANIFEST_FILE_NAME).is_file() => {
            Some(one.join(voxtrack_capture::MANIFEST_FILE_NAME))
        }
        [one] if one.extension().is_some_and(|e| e == "toml") && is_manifest(one) => Some(one.clone()),
        _ => None,
    };
    let rig = if let Some(manifest) = manifest {
        voxtrack_capture::open(&manifest, None)
            .with_context(|| format!("opening {}", manifest.display()))?
            .rig()
            .clone()
    } else {
        let rig = load_many(&args.files, &options).context("reading the calibration")?;
        let up: UpAxis = args.up.parse().map_err(|e: String| anyhow::anyhow!("--up: {e}"))?;
        convert_world_up(&rig, up)
    };
    let origin = Point3::origin();
    let mut rows = Vec::new();
    for camera in &rig.cameras {
        let centre = camera.centre();
        let origin_pixel = camera.project(&origin);
        let origin_inside = origin_pixel.is_some_and(|p| camera.contains(&p));
        rows.push(serde_json::json!({
            "name": camera.name,
            "width": camera.width,
            "height": camera.height,
            "fx_px": camera.intrinsics.fx_px,
            "fy_px": camera.intrinsics.fy_px,
            "cx_px": camera.intrinsics.cx_px,
            "cy_px": camera.intrinsics.cy_px,
            "distortion": camera.distortion.as_array(),
            "centre_m": [centre.x, centre.y, centre.z],
            "distance_to_origin_m": centre.coords.norm(),
            "origin_pixel": origin_pixel.map(|p| [p.x, p.y]),
            "origin_in_image": origin_inside,
        }));
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&serde_json::json!({ "cameras": rows }))?);
    } else {
        println!(
            "{:<10} {:>9} {:>8} {:>8} {:>26} {:>9} {:>8}",
            "camera", "size", "fx", "fy", "centre (m)", "|c| (m)", "origin"
        );
        for (camera, row) in rig.cameras.iter().zip(&rows) {
            let c = camera.centre();
            println!(
                "{:<10} {:>4}x{:<4} {:>8.1} {:>8.1} {:>8.3} {:>8.3} {:>8.3} {:>9.3} {:>8}",
                camera.name,
                camera.width,
                camera.height,
                camera.intrinsics.fx_px,
                camera.intrinsics.fy_px,
                c.x,
                c.y,
                c.z,
                row["distance_to_origin_m"].as_f64().unwrap_or(f64::NAN),
                if row["origin_in_image"].as_bool() == Some(true) { "inside" } else { "outside" },
            );
        }
    }
    if let Some(out) = &args.out {
        write_rig(out, &rig).with_context(|| format!("writing {}", out.display()))?;
        eprintln!("wrote {}", out.display());
    }
    Ok(())
}
