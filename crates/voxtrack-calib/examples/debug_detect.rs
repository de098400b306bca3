//! Draws the detector's candidates (red) and largest grid (green) on an image.
//!
//! `cargo run --release -p voxtrack-calib --example debug_detect IMAGE OUT.png`
#![allow(clippy::unwrap_used, clippy::expect_used)]

use voxtrack_calib::{Board, DetectorConfig};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let img = image::open(&args[1]).unwrap().to_luma8();
    let board = Board::new(8, 6, 0.115).unwrap();
    let (cands, grid) = voxtrack_calib::detect::debug_detect(&img, &board, &DetectorConfig::default());
    let found = voxtrack_calib::detect_board(&img, &board, &DetectorConfig::default());
    println!("detect_board: {:?}", found.as_ref().map(|c| (c.len(), c[0], c[1], c[8])));
    let mut out = image::DynamicImage::ImageLuma8(img).to_rgb8();
    let mut dot = |x: f64, y: f64, c: [u8; 3], r: i64| {
        for dy in -r..=r {
            for dx in -r..=r {
                let (px, py) = (x.round() as i64 + dx, y.round() as i64 + dy);
                if px >= 0 && py >= 0 && (px as u32) < out.width() && (py as u32) < out.height() {
                    out.put_pixel(px as u32, py as u32, image::Rgb(c));
                }
            }
        }
    };
    for p in &cands {
        dot(p.x, p.y, [255, 0, 0], 1);
    }
    for row in &grid {
        for p in row {
            dot(p.x, p.y, [0, 255, 0], 2);
        }
    }
    println!("{} candidates, grid {}x{}", cands.len(), grid.first().map_or(0, Vec::len), grid.len());
    out.save(&args[2]).unwrap();
}
