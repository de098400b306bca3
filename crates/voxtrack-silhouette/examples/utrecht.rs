//! The mixture model on the real Utrecht 4-camera recording: learns every background
//! plate, runs the video, prints per-view mask statistics and writes a contact sheet.
//!
//! ```text
//! crates/voxtrack-silhouette/scripts/utrecht_frames.sh /tmp/voxtrack-utrecht
//! cargo run --release -p voxtrack-silhouette --example utrecht -- /tmp/voxtrack-utrecht docs/images/utrecht-masks.png
//! ```
//! The contact sheet has one row per camera and three columns (first, middle and last video
//! frame): the frame at a third of its size with the mask tinted red and its outline in yellow.
//! Per-pixel absorption is off (`absorb_frames = 0`: the person sits still for the whole
//! clip); component absorption (the default) leaves the seated person alone, since they
//! are the largest component and nothing of their size is seen moving.
//! Clean-up: an opening of radius 1 cuts the thin edge lines that moved between the plate
//! and video recordings; components under half the largest are dropped (one person).
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::{Path, PathBuf};
use voxtrack_core::{Mask, RgbImage};
use voxtrack_silhouette::{BackgroundModel, Cleaner, CleanupConfig, Mixture, MixtureConfig};

/// Components kept: at least this fraction of the largest.
const KEEP_FRACTION: f32 = 0.5;
/// Opening radius: cuts the one-to-three-pixel edge lines that moved between recordings.
const OPENING_RADIUS_PX: usize = 1;
/// Tiles of the contact sheet are the frames scaled down by this factor.
const SCALE: usize = 3;

fn load(path: &Path) -> RgbImage {
    let image = image::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())).to_rgb8();
    RgbImage::from_raw(image.width() as usize, image.height() as usize, image.into_raw()).unwrap()
}

fn frames(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e} (run scripts/utrecht_frames.sh first)", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "png"))
        .collect();
    v.sort();
    v
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let root = PathBuf::from(args.get(1).map(String::as_str).unwrap_or("/tmp/voxtrack-utrecht"));
    let out = PathBuf::from(args.get(2).map(String::as_str).unwrap_or("docs/images/utrecht-masks.png"));
    let config = MixtureConfig { absorb_frames: 0, ..MixtureConfig::default() };
    let mut rows: Vec<Vec<(RgbImage, Mask)>> = Vec::new();
    for cam in 1..=4 {
        let mut model = Mixture::new(config).unwrap();
        for plate in frames(&root.join(format!("cam{cam}/background"))) {
            model.learn(&load(&plate)).unwrap();
        }
        let video = frames(&root.join(format!("cam{cam}/video")));
        let picks = [0, video.len() / 2, video.len() - 1];
        // One person in the room: drop components under half the largest (edges that moved
        // between the plate and video recordings, the checkerboard left in cam3's view).
        let cleanup = CleanupConfig {
            keep_fraction_of_largest: KEEP_FRACTION,
            opening_radius_px: OPENING_RADIUS_PX,
            ..CleanupConfig::default()
        };
        let mut cleaner = Cleaner::new(cleanup).unwrap();
        let mut mask = Mask::new(0, 0);
        let mut row = Vec::new();
        let (mut one_blob, mut area_sum, mut shadow_sum) = (0usize, 0usize, 0usize);
        for (i, path) in video.iter().enumerate() {
            let image = load(path);
            if (mask.width(), mask.height()) != (image.width(), image.height()) {
                mask = Mask::new(image.width(), image.height());
            }
            model.apply(&image, &mut mask).unwrap();
            cleaner.clean(&mut mask);
            let stats = cleaner.last_stats();
            one_blob += usize::from(stats.kept == 1);
            area_sum += mask.count_ones();
            shadow_sum += model.shadow_pixels();
            if picks.contains(&i) {
                row.push((image, mask.clone()));
                println!(
                    "cam{cam} frame {i:3}: {} px foreground, components {} -> kept {}, largest {} px",
                    mask.count_ones(),
                    stats.components,
                    stats.kept,
                    stats.largest_area_px
                );
            }
        }
        println!(
            "cam{cam}: {} frames, one component kept in {} ({:.1} %), mean area {} px, mean shadow {} px",
            video.len(),
            one_blob,
            100.0 * one_blob as f64 / video.len() as f64,
            area_sum / video.len(),
            shadow_sum / video.len()
        );
        rows.push(row);
    }
    write_sheet(&rows, &out);
    println!("wrote {}", out.display());
}

/// Tiles scaled by 1/SCALE, mask tinted red, outline yellow.
fn write_sheet(rows: &[Vec<(RgbImage, Mask)>], out: &Path) {
    let (w, h) = (rows[0][0].0.width() / SCALE, rows[0][0].0.height() / SCALE);
    let cols = rows.iter().map(Vec::len).max().unwrap_or(0);
    let mut sheet = image::RgbImage::new((w * cols) as u32, (h * rows.len()) as u32);
    for (r, row) in rows.iter().enumerate() {
        for (c, (image, mask)) in row.iter().enumerate() {
            for y in 0..h {
                for x in 0..w {
                    let (sx, sy) = (SCALE * x, SCALE * y);
                    let p = image.get(sx, sy).unwrap_or([0, 0, 0]);
                    let inside = mask.get(sx, sy);
                    let edge = inside
                        && (!mask.get(sx.wrapping_sub(SCALE), sy)
                            || !mask.get(sx + SCALE, sy)
                            || !mask.get(sx, sy.wrapping_sub(SCALE))
                            || !mask.get(sx, sy + SCALE));
                    let q = if edge {
                        [255, 230, 0]
                    } else if inside {
                        [((p[0] as u16 + 255) / 2) as u8, p[1] / 2, p[2] / 2]
                    } else {
                        p
                    };
                    sheet.put_pixel((c * w + x) as u32, (r * h + y) as u32, image::Rgb(q));
                }
            }
        }
    }
    std::fs::create_dir_all(out.parent().unwrap_or(Path::new("."))).unwrap();
    sheet.save(out).unwrap();
}
