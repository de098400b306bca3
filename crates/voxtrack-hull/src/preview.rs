//! A PNG preview of an occupancy: three orthographic depth-shaded views side by side.

use std::path::Path;

use image::RgbImage;

use crate::{HullError, Occupancy};

/// Background grey of the preview.
const BACKGROUND: [u8; 3] = [40, 40, 48];
/// Brightness of the nearest and farthest voxel (depth shading).
const NEAR_LEVEL: f64 = 255.0;
const FAR_LEVEL: f64 = 70.0;
/// Gap between the views, pixels.
const GAP_PX: u32 = 4;

/// A view: width, height, depth, and whether the voxel at (column, row, depth) is full.
type View<'a> = (usize, usize, usize, Box<dyn Fn(usize, usize, usize) -> bool + 'a>);

/// Front (looking along +y: x right, z up), side (looking along −x: y right, z up) and top
/// (looking down −z: x right, y up) views, one pixel per voxel scaled by `scale`, each pixel
/// shaded by the depth of the nearest full voxel (near = bright). Voxels are drawn square
/// whatever their metric size.
pub fn preview_image(occ: &Occupancy, scale: u32) -> RgbImage {
    let [nx, ny, nz] = occ.resolution();
    let scale = scale.max(1);
    // (width, height, depth, voxel at (u, v, d)) per view; v = 0 is the top row of the view.
    let views: [View<'_>; 3] = [
        (nx, nz, ny, Box::new(|u, v, d| occ.get(u, d, nz - 1 - v))),
        (ny, nz, nx, Box::new(|u, v, d| occ.get(nx - 1 - d, u, nz - 1 - v))),
        (nx, ny, nz, Box::new(|u, v, d| occ.get(u, ny - 1 - v, nz - 1 - d))),
    ];
    let width: u32 = views.iter().map(|v| v.0 as u32 * scale).sum::<u32>() + 2 * GAP_PX;
    let height: u32 = views.iter().map(|v| v.1 as u32 * scale).max().unwrap_or(1);
    let mut img = RgbImage::from_pixel(width.max(1), height.max(1), image::Rgb(BACKGROUND));
    let mut x_off = 0u32;
    for (w, h, depth, full) in &views {
        for v in 0..*h {
            for u in 0..*w {
                let Some(d) = (0..*depth).find(|&d| full(u, v, d)) else { continue };
                let t = d as f64 / (*depth).max(2).saturating_sub(1) as f64;
                let level = (NEAR_LEVEL + (FAR_LEVEL - NEAR_LEVEL) * t) as u8;
                let colour =
                    image::Rgb([level, (f64::from(level) * 0.85) as u8, (f64::from(level) * 0.6) as u8]);
                for sy in 0..scale {
                    for sx in 0..scale {
                        img.put_pixel(x_off + u as u32 * scale + sx, v as u32 * scale + sy, colour);
                    }
                }
            }
        }
        x_off += *w as u32 * scale + GAP_PX;
    }
    img
}

/// Writes [`preview_image`] as a PNG.
pub fn write_preview_png(occ: &Occupancy, scale: u32, path: &Path) -> Result<(), HullError> {
    preview_image(occ, scale)
        .save_with_format(path, image::ImageFormat::Png)
        .map_err(|e| HullError::Image { path: path.to_path_buf(), reason: e.to_string() })
}
