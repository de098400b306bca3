//! Background plates from a recording with no empty-scene frames (pose2sim-demo): the plain
//! temporal median beside [`plate_from_recording`], and the mixture's masks from each.
//!
//! ```text
//! crates/voxtrack-silhouette/scripts/pose2sim_frames.sh /tmp/voxtrack-pose2sim
//! cargo run --release -p voxtrack-silhouette --example recording_plate -- \
//!     /tmp/voxtrack-pose2sim crates/voxtrack-silhouette/docs/pose2sim-recording-plate.png
//! ```
//! `DIR/camNN/*.png` are time-ordered samples of each video (the script takes every 4th
//! frame: 25 per camera, as `examples/pose2sim-demo/dataset.toml`). Per camera it prints the
//! resolved fraction of the plate and, per plate, the mean foreground area and the mean
//! fraction of it in the largest component after clean-up. The contact sheet has one row per
//! camera: a frame, the median plate, the recording plate (unresolved pixels magenta), and
//! the masks of the middle frame from the median plate and from the recording plate.
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::{Path, PathBuf};
use voxtrack_core::{Mask, RgbImage};
use voxtrack_silhouette::cleanup::{ComponentScratch, keep_components};
use voxtrack_silhouette::{
    BackgroundModel, Cleaner, CleanupConfig, Mixture, MixtureConfig, RecordingPlateConfig,
    plate_from_recording,
};

/// Tiles of the contact sheet are the frames scaled down by this factor.
const SCALE: usize = 10;

fn load(path: &Path) -> RgbImage {
    let image = image::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())).to_rgb8();
    RgbImage::from_raw(image.width() as usize, image.height() as usize, image.into_raw()).unwrap()
}

fn median(frames: &[RgbImage]) -> RgbImage {
    let mut out = frames[0].clone();
    let mut v = Vec::with_capacity(frames.len());
    for (i, value) in out.as_raw_mut().iter_mut().enumerate() {
        v.clear();
        v.extend(frames.iter().map(|f| f.as_raw()[i]));
        let mid = (v.len() - 1) / 2;
        *value = *v.select_nth_unstable(mid).1;
    }
    out
}

/// Mean foreground pixels per frame and mean share of the largest component, after
/// clean-up; and the mask of the middle frame.
fn masks(plate: &RgbImage, frames: &[RgbImage]) -> (f64, f64, Mask) {
    let mut model = Mixture::new(MixtureConfig::default()).unwrap();
    model.learn(plate).unwrap();
    let mut cleaner = Cleaner::new(CleanupConfig::default()).unwrap();
    let mut scratch = ComponentScratch::default();
    let mut copy = Mask::new(plate.width(), plate.height());
    let mut mask = Mask::new(plate.width(), plate.height());
    let (mut area, mut share) = (0.0, 0.0);
    let mut middle = mask.clone();
    for (k, frame) in frames.iter().enumerate() {
        model.apply(frame, &mut mask).unwrap();
        cleaner.clean(&mut mask);
        let fg = mask.count_ones();
        copy.clone_from(&mask);
        let stats = keep_components(&mut copy, 0, 0.0, &mut scratch);
        area += fg as f64;
        share += if fg > 0 { stats.largest_area_px as f64 / fg as f64 } else { 0.0 };
        if k == frames.len() / 2 {
            middle = mask.clone();
        }
    }
    let n = frames.len() as f64;
    (area / n, share / n, middle)
}

fn tile(image: &RgbImage, width: usize, f: impl Fn(usize, usize) -> Option<[u8; 3]>) -> Vec<[u8; 3]> {
    let (tw, th) = (width / SCALE, image.height() / SCALE);
    let mut out = Vec::with_capacity(tw * th);
    for ty in 0..th {
        for tx in 0..tw {
            let (x, y) = (tx * SCALE, ty * SCALE);
            out.push(f(x, y).unwrap_or_else(|| image.get(x.min(image.width() - 1), y).unwrap_or([0, 0, 0])));
        }
    }
    out
}

fn white(mask: &Mask, x: usize, y: usize) -> [u8; 3] {
    if mask.get(x, y) { [255, 255, 255] } else { [0, 0, 0] }
}

fn main() {
    let dir = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "/tmp/voxtrack-pose2sim".into()));
    let out =
        PathBuf::from(std::env::args().nth(2).unwrap_or_else(|| "/tmp/pose2sim-recording-plate.png".into()));
    let mut cams: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e} (run scripts/pose2sim_frames.sh first)", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_dir())
        .collect();
    cams.sort();
    let mut rows: Vec<Vec<[u8; 3]>> = Vec::new();
    let (mut sheet_w, mut sheet_h) = (0, 0);
    for cam in &cams {
        let mut paths: Vec<PathBuf> = std::fs::read_dir(cam)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "png"))
            .collect();
        paths.sort();
        let frames: Vec<RgbImage> = paths.iter().map(|p| load(p)).collect();
        let med = median(&frames);
        let rec = plate_from_recording(&frames, &RecordingPlateConfig::default()).unwrap();
        let (med_area, med_share, med_mask) = masks(&med, &frames);
        let (rec_area, rec_share, rec_mask) = masks(&rec.plate, &frames);
        let name = cam.file_name().unwrap().to_string_lossy();
        println!(
            "{name}: {} samples {}x{}, resolved {:.1} %; median plate: mean fg {:.0} px, largest {:.1} %; \
             recording plate: mean fg {:.0} px, largest {:.1} %",
            frames.len(),
            med.width(),
            med.height(),
            100.0 * rec.resolved_fraction(),
            med_area,
            100.0 * med_share,
            rec_area,
            100.0 * rec_share
        );
        // Contact-sheet row: all tiles share the narrowest camera's width.
        let w = med.width().min(1080);
        let middle = &frames[frames.len() / 2];
        let tiles = [
            tile(middle, w, |_, _| None),
            tile(&med, w, |_, _| None),
            tile(&rec.plate, w, |x, y| (!rec.resolved.get(x, y)).then_some([255, 0, 255])),
            tile(middle, w, |x, y| Some(white(&med_mask, x, y))),
            tile(middle, w, |x, y| Some(white(&rec_mask, x, y))),
        ];
        let (tw, th) = (w / SCALE, med.height() / SCALE);
        let mut row = vec![[0u8; 3]; tiles.len() * tw * th];
        for (k, t) in tiles.iter().enumerate() {
            for y in 0..th {
                for x in 0..tw {
                    row[y * tiles.len() * tw + k * tw + x] = t[y * tw + x];
                }
            }
        }
        sheet_w = tiles.len() * tw;
        sheet_h += th;
        rows.push(row);
    }
    let mut sheet = image::RgbImage::new(sheet_w as u32, sheet_h as u32);
    let mut y0 = 0;
    for row in &rows {
        let th = row.len() / sheet_w;
        for y in 0..th {
            for x in 0..sheet_w {
                sheet.put_pixel(x as u32, (y0 + y) as u32, image::Rgb(row[y * sheet_w + x]));
            }
        }
        y0 += th;
    }
    if let Some(parent) = out.parent() {
        std::fs::create_dir_all(parent).unwrap();
    }
    sheet.save(&out).unwrap();
    println!("wrote {}", out.display());
}
