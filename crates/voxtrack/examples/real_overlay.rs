//! Tracks frames of a real recording from image and silhouette folders and draws the hull's
//! reprojection and the tracked skeleton over the views (`overlay::hull_skeleton_overlay`);
//! prints, per frame, whether the model was (re-)initialized or lost, the fit quality and the
//! main joints. A look at initialization and tracking without video decoding: the masks come
//! from `voxtrack track … --save-masks` (or a dataset's given silhouettes), the images from any
//! folder of PNG/JPEG frames (e.g. `ffmpeg -i cam1/video.avi DIR/cam1/%06d.png`).
//!
//! ```sh
//! voxtrack calibration examples/utrecht-4cam/dataset.toml --out /tmp/utr/calibration.toml
//! cargo run --release -p voxtrack --example real_overlay -- /tmp/utr/calibration.toml \
//!     '/tmp/utr/frames/{cam}/{frame}.png' '/tmp/utr/masks/{cam}/{frame}.png' 0,10,20 \
//!     -1.1,-1.9,0 1.3,1.0,2.2 /tmp/utr/overlay
//! ```
//! `{cam}` is replaced by the camera's name and `{frame}` by the frame index in six digits.
//! The two boxes are the workspace's corners (metres, our world); 128³ voxels. Writes
//! `OUT_NNNNNN.png` per frame.

use nalgebra::Point3;
use std::path::PathBuf;
use voxtrack::core::{Mask, RgbImage, Timestamp};
use voxtrack::hull::{Occupancy, VoxelGrid, surface_voxels};
use voxtrack::overlay::{HullOverlayConfig, hull_skeleton_overlay, write_png};
use voxtrack::{Tracker, TrackerConfig};

/// Voxels per axis.
const RESOLUTION: usize = 128;
/// Frame rate assumed for timestamps.
const FPS: f64 = 50.0;

fn point(text: &str) -> Result<Point3<f64>, Box<dyn std::error::Error>> {
    let v: Vec<f64> = text.split(',').map(str::parse).collect::<Result<_, _>>()?;
    match v.as_slice() {
        [x, y, z] => Ok(Point3::new(*x, *y, *z)),
        _ => Err(format!("expected x,y,z, got {text}").into()),
    }
}

fn fill(pattern: &str, cam: &str, frame: usize) -> PathBuf {
    PathBuf::from(pattern.replace("{cam}", cam).replace("{frame}", &format!("{frame:06}")))
}

/// For a lost frame: the initialization on the hull as the tracker runs it, and its quality.
fn diagnose(tracker: &Tracker, grid: &VoxelGrid) -> Result<(), Box<dyn std::error::Error>> {
    let config = tracker.config();
    let mut surface = Occupancy::new(grid);
    surface_voxels(tracker.hull(), &mut surface)?;
    let stride = surface.count_ones().div_ceil(2 * config.max_fit_points).max(1);
    let points: Vec<Point3<f64>> =
        surface.iter().step_by(stride).map(|[i, j, k]| grid.centre(i, j, k)).collect();
    let Some(first) = points.first() else { return Ok(()) };
    let (mut lo, mut hi) = (*first, *first);
    for p in &points {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    let margin = nalgebra::Vector3::repeat(0.3);
    let (lo, hi) = (lo - margin, hi + margin);
    let dims = [0, 1, 2].map(|a| ((hi[a] - lo[a]) / config.distance_cell_m).ceil() as usize);
    let mut field = voxtrack::body::DistanceField::new(lo, config.distance_cell_m, dims);
    field.rebuild(tracker.hull().iter().map(|[i, j, k]| grid.centre(i, j, k)));
    match voxtrack::body::initialize(&points, Some(&field), &config.fit, &config.init) {
        Some(init) => {
            let q =
                voxtrack::body::fit_quality(&init.skeleton, &init.q, &points, config.fit.outlier_distance_m);
            println!(
                "  initialization: {:?}, stature {:.2} m, score {:.5}, {:.1} % within {} m, mean {:.1} mm \
                 (lost below {:.0} % or above {:.0} mm)",
                init.posture,
                init.dimensions.height_m(),
                init.score,
                100.0 * q.inlier_fraction,
                config.fit.outlier_distance_m,
                1e3 * q.mean_distance_m,
                100.0 * config.min_inlier_fraction,
                1e3 * config.max_mean_distance_m
            );
        }
        None => println!("  initialization: nobody ({} points)", points.len()),
    }
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let usage = "usage: real_overlay CALIBRATION IMAGES MASKS FRAMES MIN MAX OUT";
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [calibration, images, masks, frames, min, max, out] = args.as_slice() else {
        return Err(usage.into());
    };
    let rig = voxtrack::camera::calibration::load_any(calibration)?;
    let frames: Vec<usize> = frames.split(',').map(str::parse).collect::<Result<_, _>>()?;
    let mut config = TrackerConfig::with_resolution(RESOLUTION)?;
    config.grid = VoxelGrid::new(point(min)?, point(max)?, [RESOLUTION; 3])?;
    let voxel = config.grid.voxel_size_m();
    config.fit.surface_offset_m = 0.5 * voxel.x.min(voxel.y).min(voxel.z);
    let grid = config.grid;
    let mut tracker = Tracker::new(&rig, config)?;
    for &index in &frames {
        let mut views = Vec::new();
        let mut silhouettes = Vec::new();
        for camera in &rig.cameras {
            let image = image::open(fill(images, &camera.name, index))?.to_rgb8();
            let (w, h) = (image.width() as usize, image.height() as usize);
            views.push(RgbImage::from_raw(w, h, image.into_raw())?);
            let mask = image::open(fill(masks, &camera.name, index))?.to_luma8();
            silhouettes.push(Mask::from_fn(mask.width() as usize, mask.height() as usize, |x, y| {
                mask.get_pixel(x as u32, y as u32)[0] >= 128
            }));
        }
        let started = std::time::Instant::now();
        let state = tracker.step_masks(index, Timestamp::from_secs(index as f64 / FPS), &silhouettes)?;
        let ms = started.elapsed().as_secs_f64() * 1e3;
        print!(
            "frame {index}: {} voxels, {}{} in {ms:.0} ms",
            state.voxels,
            if state.lost { "lost" } else { "tracked" },
            if state.initialized { " (initialized)" } else { "" }
        );
        if let (Some(skeleton), Some(q)) = (tracker.skeleton(), tracker.pose()) {
            let joints = skeleton.canonical_positions(&skeleton.forward(q));
            let mut surface = Occupancy::new(&grid);
            surface_voxels(tracker.hull(), &mut surface)?;
            let points: Vec<Point3<f64>> = surface.iter().map(|[i, j, k]| grid.centre(i, j, k)).collect();
            let outlier_m = tracker.config().fit.outlier_distance_m;
            let quality = voxtrack::body::fit_quality(skeleton, q, &points, outlier_m);
            print!(
                ", {:.1} % of surface voxels within {outlier_m} m, mean {:.1} mm",
                100.0 * quality.inlier_fraction,
                1e3 * quality.mean_distance_m
            );
            let dof = |name: &str| skeleton.dof_index(name).map_or(f64::NAN, |i| q[i].to_degrees());
            println!(
                ", root ({:.2}, {:.2}, {:.2}) yaw {:.0}°, hips {:.0}/{:.0}°, knees {:.0}/{:.0}°",
                q[0],
                q[1],
                q[2],
                q[3].to_degrees(),
                dof("l_hip_flex"),
                dof("r_hip_flex"),
                dof("l_knee_flex"),
                dof("r_knee_flex"),
            );
            for (j, p) in voxtrack::core::CanonicalJoint::ALL.iter().zip(&joints.positions) {
                println!("  {:12} {:6.3} {:6.3} {:6.3}", j.name(), p.x, p.y, p.z);
            }
        } else {
            println!();
            diagnose(&tracker, &grid)?;
        }
        let sheet = hull_skeleton_overlay(
            &views,
            &silhouettes,
            &rig,
            &grid,
            tracker.hull(),
            state.joints.as_ref(),
            &HullOverlayConfig::default(),
        );
        let path = PathBuf::from(format!("{out}_{index:06}.png"));
        write_png(&sheet, &path)?;
        println!("wrote {}", path.display());
    }
    Ok(())
}
