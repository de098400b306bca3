//! `voxtrack hull DATASET --out DIR [--resolution R]`: silhouettes → hull, one PLY per frame.
//!
//! DATASET is a `dataset.toml` (or a folder holding one): given masks are carved as they are,
//! otherwise silhouettes come from the dataset's plates (Gaussian mixture per pixel), then the
//! hull is carved in the dataset's workspace; `--overlay FILE` draws the hull's reprojection
//! over the camera views of one frame. A dataset directory without a manifest (synthetic, or a
//! silhouette set such as dancer-8view) goes through `voxtrack_hull::dataset::hull_dataset` as
//! before, with a PNG preview per frame.

use anyhow::Context;
use clap::Args;
use std::path::{Path, PathBuf};
use voxtrack::core::{FrameSet, Mask, RgbImage};
use voxtrack::hull::dataset::{HullConfig, bounds, hull_dataset, reprojection_coverage};
use voxtrack::hull::{Mesh, Occupancy, OctreeCarver, ViewPolicy, VoxelGrid, largest_component};
use voxtrack_capture::{Dataset, MANIFEST_FILE_NAME};
use voxtrack_silhouette::{CleanupConfig, Mixture, MixtureConfig, SilhouetteExtractor};

/// Silhouette clean-up on real footage: keep components of at least half the largest one's
/// area (the person, not a stray patch), and open by one pixel (the utrecht settings of
/// voxtrack-silhouette's example).
const REAL_KEEP_FRACTION: f32 = 0.5;
const REAL_OPENING_RADIUS_PX: usize = 1;
/// Hull tint in overlays.
const HULL_RGB: [u8; 3] = [40, 230, 60];
/// Silhouette outline in overlays.
const MASK_EDGE_RGB: [u8; 3] = [255, 220, 0];
/// Overlay views per row.
const OVERLAY_COLUMNS: usize = 4;

/// Arguments of `voxtrack hull`.
#[derive(Debug, Args)]
pub struct HullArgs {
    /// A dataset.toml (or a folder with one), a dataset directory (calibration + masks), or a
    /// silhouette set such as dancer-8view.
    dataset: PathBuf,
    /// Output directory.
    #[arg(long)]
    out: PathBuf,
    /// Voxels along the longest side of the workspace.
    #[arg(long, default_value_t = 128)]
    resolution: usize,
    /// Frame rate (default: the manifest's or the videos').
    #[arg(long)]
    fps: Option<f64>,
    /// At most this many frame sets (manifests).
    #[arg(long)]
    frames: Option<usize>,
    /// Carve every K-th frame set (silhouettes still see every frame).
    #[arg(long, default_value_t = 1)]
    every: usize,
    /// Write a PNG of the camera views of frame `--overlay-frame` with the hull's reprojection
    /// (green) and the silhouette's outline (yellow) drawn over them.
    #[arg(long)]
    overlay: Option<PathBuf>,
    /// The frame set drawn by `--overlay`.
    #[arg(long, default_value_t = 0)]
    overlay_frame: usize,
    /// Overlay views are shrunk by this factor (1–16).
    #[arg(long, default_value_t = 3)]
    overlay_shrink: usize,
    /// Do not write a PLY per frame.
    #[arg(long)]
    no_ply: bool,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
}

fn is_manifest(path: &Path) -> bool {
    path.is_file() || path.join(MANIFEST_FILE_NAME).is_file()
}

/// Runs `voxtrack hull`.
pub fn run(args: &HullArgs) -> anyhow::Result<()> {
    anyhow::ensure!(
        (8..=1024).contains(&args.resolution),
        "--resolution must be 8–1024, got {}",
        args.resolution
    );
    anyhow::ensure!(args.every >= 1, "--every must be at least 1");
    anyhow::ensure!((1..=16).contains(&args.overlay_shrink), "--overlay-shrink must be 1–16");
    if is_manifest(&args.dataset) {
        return run_manifest(args);
    }
    let config = HullConfig { resolution: args.resolution, ..HullConfig::default() };
    let frames = hull_dataset(&args.dataset, &args.out, &config)
        .with_context(|| format!("carving {}", args.dataset.display()))?;
    let percent = |v: &[f64]| v.iter().map(|c| format!("{:.1}%", c * 100.0)).collect::<Vec<_>>().join(" ");
    for f in &frames {
        println!(
            "{}: {} voxels, {:.2} m tall, coverage of the given silhouettes {}, of the cleaned ones (carved) {} → {}",
            f.name,
            f.voxels,
            f.height_m,
            percent(&f.coverage),
            percent(&f.cleaned_coverage),
            f.ply.display()
        );
    }
    Ok(())
}

/// A grid over the workspace with cubic voxels, `resolution` along its longest side.
fn workspace_grid(dataset: &dyn Dataset, resolution: usize) -> anyhow::Result<VoxelGrid> {
    let w = dataset.workspace();
    let extent = w.max_m - w.min_m;
    let edge = extent.max() / resolution as f64;
    let n = extent.map(|e| ((e / edge).round() as usize).max(1));
    Ok(VoxelGrid::new(w.min_m, w.max_m, [n.x, n.y, n.z])?)
}

/// What one carved frame gave.
struct FrameStats {
    voxels: usize,
    all_voxels: usize,
    size_m: [f64; 3],
    centre_m: [f64; 3],
}

fn run_manifest(args: &HullArgs) -> anyhow::Result<()> {
    let mut dataset = voxtrack_capture::open(&args.dataset, args.fps)
        .with_context(|| format!("opening {}", args.dataset.display()))?;
    let rig = dataset.rig().clone();
    let count = args.frames.map_or(dataset.frame_count(), |f| f.min(dataset.frame_count()));
    let w = dataset.workspace();
    eprintln!(
        "{}: {} cameras, {} frame sets at {:.1} fps, workspace {:?} [{:.2} {:.2} {:.2}]..[{:.2} {:.2} {:.2}] m, plates {:?}",
        dataset.path().display(),
        rig.len(),
        count,
        dataset.fps(),
        w.origin,
        w.min_m.x,
        w.min_m.y,
        w.min_m.z,
        w.max_m.x,
        w.max_m.y,
        w.max_m.z,
        dataset.plates_origin(),
    );
    let grid = workspace_grid(dataset.as_ref(), args.resolution)?;
    let mut carver = OctreeCarver::new(&grid, &rig, ViewPolicy::default())?;
    let mut occupancy = Occupancy::new(&grid);
    let given = dataset.has_masks();
    let mut extractor = if given {
        None
    } else {
        // No absorption: the utrecht person sits nearly still and would be learnt into the background.
        let config = MixtureConfig { absorb_frames: 0, absorb_static_frames: 0, ..MixtureConfig::default() };
        let models = (0..rig.len()).map(|_| Mixture::new(config)).collect::<Result<Vec<_>, _>>()?;
        let cleanup = CleanupConfig {
            keep_fraction_of_largest: REAL_KEEP_FRACTION,
            opening_radius_px: REAL_OPENING_RADIUS_PX,
            ..CleanupConfig::default()
        };
        let mut extractor = SilhouetteExtractor::new(models, cleanup)?;
        let started = std::time::Instant::now();
        match dataset.background_frames()? {
            Some(frames) => {
                let samples = frames.iter().map(Vec::len).min().unwrap_or(0);
                for s in 0..samples {
                    let plates: Vec<RgbImage> = frames.iter().map(|f| f[s].clone()).collect();
                    extractor.learn_plates(&plates)?;
                }
                eprintln!(
                    "learnt {samples} background frames per camera in {:.1} s",
                    started.elapsed().as_secs_f64()
                );
            }
            None => eprintln!("no plates: the model learns from the first frames"),
        }
        Some(extractor)
    };
    if !args.no_ply {
        std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    }
    let mut frames = FrameSet { index: 0, timestamp: Default::default(), images: Vec::new() };
    let mut masks: Vec<Mask> =
        rig.cameras.iter().map(|c| Mask::new(c.width as usize, c.height as usize)).collect();
    let mut stats = Vec::new();
    let started = std::time::Instant::now();
    for index in 0..count {
        let carve_now = index.is_multiple_of(args.every);
        let draw_now = args.overlay.is_some() && index == args.overlay_frame;
        if let Some(extractor) = extractor.as_mut() {
            dataset.read_into(index, &mut frames)?;
            extractor.process(&frames, &mut masks).with_context(|| format!("frame {index}"))?;
        } else if carve_now || draw_now {
            masks = dataset.masks(index)?.with_context(|| format!("frame {index}: no masks"))?;
            if draw_now {
                dataset.read_into(index, &mut frames)?;
            }
        }
        if !(carve_now || draw_now) {
            continue;
        }
        carver.carve(&masks, &mut occupancy)?;
        let all_voxels = occupancy.count_ones();
        let body = largest_component(&occupancy);
        let voxels = body.count_ones();
        let (size_m, centre_m) = bounds(&grid, &body).map_or(([0.0; 3], [f64::NAN; 3]), |(lo, hi)| {
            let c = nalgebra::center(&lo, &hi);
            ([hi.x - lo.x, hi.y - lo.y, hi.z - lo.z], [c.x, c.y, c.z])
        });
        if carve_now {
            stats.push(FrameStats { voxels, all_voxels, size_m, centre_m });
            if !args.no_ply {
                let path = args.out.join(format!("{}.ply", dataset.frame_name(index)));
                Mesh::from_occupancy(&grid, &body).write_ply(&path)?;
            }
            if !args.json {
                println!(
                    "{}: {voxels} voxels ({:.1}% of {all_voxels} in the largest component), box {:.2} × {:.2} × {:.2} m at ({:.2}, {:.2}, {:.2})",
                    dataset.frame_name(index),
                    100.0 * voxels as f64 / all_voxels.max(1) as f64,
                    size_m[0],
                    size_m[1],
                    size_m[2],
                    centre_m[0],
                    centre_m[1],
                    centre_m[2],
                );
            }
        }
        if draw_now && let Some(path) = &args.overlay {
            let coverage: Vec<f64> = rig
                .cameras
                .iter()
                .zip(&masks)
                .map(|(c, m)| reprojection_coverage(&grid, &body, c, m))
                .collect();
            eprintln!(
                "overlay frame {index}: silhouette pixels covered by the hull: {}",
                coverage.iter().map(|c| format!("{:.1}%", c * 100.0)).collect::<Vec<_>>().join(" ")
            );
            write_overlay(&rig, &grid, &body, &frames, &masks, args.overlay_shrink, path)?;
        }
    }
    let seconds = started.elapsed().as_secs_f64();
    print_summary(&stats, &grid, seconds, count, args.json);
    Ok(())
}

fn mean_sd(values: impl Iterator<Item = f64> + Clone) -> (f64, f64) {
    let n = values.clone().count().max(1) as f64;
    let mean = values.clone().sum::<f64>() / n;
    let var = values.map(|v| (v - mean).powi(2)).sum::<f64>() / n;
    (mean, var.sqrt())
}

fn print_summary(stats: &[FrameStats], grid: &VoxelGrid, seconds: f64, frames: usize, json: bool) {
    let voxels = stats.iter().map(|s| s.voxels as f64);
    let (v_mean, v_sd) = mean_sd(voxels.clone());
    let v_min = stats.iter().map(|s| s.voxels).min().unwrap_or(0);
    let v_max = stats.iter().map(|s| s.voxels).max().unwrap_or(0);
    let (body_mean, _) = mean_sd(stats.iter().map(|s| s.voxels as f64 / s.all_voxels.max(1) as f64));
    let axis = |a: usize| mean_sd(stats.iter().map(move |s| s.size_m[a]));
    let centre =
        |a: usize| mean_sd(stats.iter().filter(|s| s.centre_m[a].is_finite()).map(move |s| s.centre_m[a]));
    let voxel_mm = grid.voxel_size_m().x * 1000.0;
    if json {
        let summary = serde_json::json!({
            "frames": frames,
            "carved": stats.len(),
            "voxel_mm": voxel_mm,
            "voxels": { "mean": v_mean, "sd": v_sd, "min": v_min, "max": v_max },
            "largest_component_fraction": body_mean,
            "size_m": (0..3).map(|a| { let (m, s) = axis(a); serde_json::json!({ "mean": m, "sd": s }) }).collect::<Vec<_>>(),
            "centre_m": (0..3).map(|a| { let (m, s) = centre(a); serde_json::json!({ "mean": m, "sd": s }) }).collect::<Vec<_>>(),
            "seconds": seconds,
        });
        println!("{summary}");
        return;
    }
    let (sx, sy, sz) = (axis(0), axis(1), axis(2));
    let (cx, cy, cz) = (centre(0), centre(1), centre(2));
    println!(
        "{} frames carved of {frames} ({voxel_mm:.1} mm voxels, {seconds:.1} s): voxels {v_mean:.0} ± {v_sd:.0} (min {v_min}, max {v_max}), \
         largest component {:.1}% of full voxels; box {:.2}±{:.2} × {:.2}±{:.2} × {:.2}±{:.2} m; centre ({:.2}±{:.3}, {:.2}±{:.3}, {:.2}±{:.3}) m",
        stats.len(),
        body_mean * 100.0,
        sx.0,
        sx.1,
        sy.0,
        sy.1,
        sz.0,
        sz.1,
        cx.0,
        cx.1,
        cy.0,
        cy.1,
        cz.0,
        cz.1,
    );
}

/// The camera views shrunk by `shrink`, tiled [`OVERLAY_COLUMNS`] per row, with the
/// hull's reprojection tinted green and the silhouette's outline in yellow.
fn write_overlay(
    rig: &voxtrack::camera::CameraRig,
    grid: &VoxelGrid,
    body: &Occupancy,
    frames: &FrameSet,
    masks: &[Mask],
    shrink: usize,
    path: &Path,
) -> anyhow::Result<()> {
    let s = shrink;
    let views: Vec<image::RgbImage> = rig
        .cameras
        .iter()
        .zip(&frames.images)
        .zip(masks)
        .map(|((camera, img), mask)| {
            let (w, h) = (img.width() / s, img.height() / s);
            // Hull footprint: every full voxel's corners' projected box, filled.
            let mut hull = vec![false; w * h];
            let half = grid.voxel_size_m() / 2.0;
            for [i, j, k] in body.iter() {
                let c = grid.centre(i, j, k);
                let mut lo = (f64::INFINITY, f64::INFINITY);
                let mut hi = (f64::NEG_INFINITY, f64::NEG_INFINITY);
                for corner in 0..8 {
                    let d = nalgebra::Vector3::new(
                        if corner & 1 == 0 { -half.x } else { half.x },
                        if corner & 2 == 0 { -half.y } else { half.y },
                        if corner & 4 == 0 { -half.z } else { half.z },
                    );
                    if let Some(p) = camera.project(&(c + d)) {
                        lo = (lo.0.min(p.x), lo.1.min(p.y));
                        hi = (hi.0.max(p.x), hi.1.max(p.y));
                    }
                }
                if !lo.0.is_finite() {
                    continue;
                }
                let x0 = ((lo.0 / s as f64).floor().max(0.0) as usize).min(w);
                let x1 = ((hi.0 / s as f64).ceil().max(0.0) as usize).min(w);
                let y0 = ((lo.1 / s as f64).floor().max(0.0) as usize).min(h);
                let y1 = ((hi.1 / s as f64).ceil().max(0.0) as usize).min(h);
                for y in y0..y1 {
                    hull[y * w..].iter_mut().take(x1).skip(x0).for_each(|v| *v = true);
                }
            }
            image::RgbImage::from_fn(w as u32, h as u32, |x, y| {
                let (x, y) = (x as usize, y as usize);
                let (sx, sy) = (x * s, y * s);
                let inside = mask.get(sx, sy);
                let edge = inside
                    && (!mask.get(sx.wrapping_sub(s), sy)
                        || !mask.get(sx + s, sy)
                        || !mask.get(sx, sy.wrapping_sub(s))
                        || !mask.get(sx, sy + s));
                let p = img.get(sx, sy).unwrap_or([0, 0, 0]);
                if edge {
                    image::Rgb(MASK_EDGE_RGB)
                } else if hull[y * w + x] {
                    image::Rgb([
                        ((u16::from(p[0]) + u16::from(HULL_RGB[0])) / 2) as u8,
                        ((u16::from(p[1]) + u16::from(HULL_RGB[1])) / 2) as u8,
                        ((u16::from(p[2]) + u16::from(HULL_RGB[2])) / 2) as u8,
                    ])
                } else {
                    image::Rgb(p)
                }
            })
        })
        .collect();
    let (vw, vh) = (
        views.iter().map(image::RgbImage::width).max().unwrap_or(1),
        views.iter().map(image::RgbImage::height).max().unwrap_or(1),
    );
    let cols = views.len().clamp(1, OVERLAY_COLUMNS) as u32;
    let rows = views.len().div_ceil(OVERLAY_COLUMNS).max(1) as u32;
    let mut sheet = image::RgbImage::new(vw * cols, vh * rows);
    for (n, view) in views.iter().enumerate() {
        let (ox, oy) = ((n as u32 % cols) * vw, (n as u32 / cols) * vh);
        image::imageops::replace(&mut sheet, view, i64::from(ox), i64::from(oy));
    }
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    sheet.save(path).with_context(|| format!("writing {}", path.display()))?;
    eprintln!("wrote {}", path.display());
    Ok(())
}
