//! Draws the detector's candidates (red), its largest grid (green; missing corners are not
//! drawn) and the board found with `--min-corners 0.5` (blue) on an image.
//!
//! `cargo run --release -p voxtrack-calib --example debug_detect IMAGE OUT.png` (`SCALE=K`: on
//! the image upsampled K times, as the detector's later passes look at it).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use voxtrack_calib::{Board, DetectorConfig};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mut img = image::open(&args[1]).unwrap().to_luma8();
    // SCALE=k looks at the image upsampled k times (bilinear), as the detector's later passes do.
    if let Some(k) = std::env::var("SCALE").ok().and_then(|v| v.parse::<u32>().ok()) {
        img = image::imageops::resize(
            &img,
            img.width() * k,
            img.height() * k,
            image::imageops::FilterType::Triangle,
        );
    }
    let board = Board::new(8, 6, 0.115).unwrap();
    // BLUR / CONTRAST override the detector's blur sigma and edge contrast (experiments).
    let mut config = DetectorConfig::default();
    if let Some(v) = std::env::var("BLUR").ok().and_then(|v| v.parse().ok()) {
        config.blur_sigma_px = v;
    }
    if let Some(v) = std::env::var("CONTRAST").ok().and_then(|v| v.parse().ok()) {
        config.min_edge_contrast = v;
    }
    let (cands, grid) = voxtrack_calib::detect::debug_detect(&img, &board, &config);
    let partial = DetectorConfig { min_corner_fraction: 0.5, ..config };
    let found = voxtrack_calib::detect_board_corners(&img, &board, &partial);
    println!(
        "detect_board_corners: {:?}",
        found.as_ref().map(|c| (c.corners_px.len(), c.corner_ids[0], c.corners_px[0]))
    );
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
    for p in grid.iter().flatten().flatten() {
        dot(p.x, p.y, [0, 255, 0], 2);
    }
    if let Some(f) = &found {
        for (i, p) in f.corner_ids.iter().zip(&f.corners_px) {
            // The first row brighter, so the order shows.
            let shade = if *i < board.cols { 255 } else { 160 };
            dot(p.x, p.y, [0, 0, shade], 1);
        }
    }
    if std::env::var_os("PRINT_GRID").is_some() {
        for row in &grid {
            let cells: Vec<String> = row
                .iter()
                .map(|p| p.map_or("    -    ".to_string(), |p| format!("{:4.0},{:<4.0}", p.x, p.y)))
                .collect();
            println!("{}", cells.join(" "));
        }
    }
    let present = grid.iter().flatten().filter(|p| p.is_some()).count();
    println!(
        "{} candidates, grid {}x{} with {present} corners",
        cands.len(),
        grid.first().map_or(0, Vec::len),
        grid.len()
    );
    out.save(&args[2]).unwrap();
}
