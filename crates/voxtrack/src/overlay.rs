//! Skeleton overlays: truth and tracked canonical skeletons drawn over the camera views, to
//! look at what the tracker does.
//!
//! - [`skeleton_overlay`]: every view cropped around the person, truth and tracked skeletons.
//! - [`hull_skeleton_overlay`]: every view cropped around the hull's reprojection (tinted),
//!   the silhouette's outline and the tracked skeleton: what a real recording's run did.
//!
//! Pixel centres at integer coordinates (as the cameras); images are RGB, row-major.

use nalgebra::{Point3, Vector3};
use voxtrack_camera::CameraRig;
use voxtrack_core::{CanonicalJoint as J, JointPositions, Mask, RgbImage};
use voxtrack_hull::{Occupancy, VoxelGrid};

/// The canonical skeleton's bones (pairs of joints), for drawing.
pub const CANONICAL_BONES: [(J, J); 15] = [
    (J::Pelvis, J::Spine),
    (J::Spine, J::Neck),
    (J::Neck, J::Head),
    (J::Neck, J::LShoulder),
    (J::LShoulder, J::LElbow),
    (J::LElbow, J::LWrist),
    (J::Neck, J::RShoulder),
    (J::RShoulder, J::RElbow),
    (J::RElbow, J::RWrist),
    (J::Pelvis, J::LHip),
    (J::LHip, J::LKnee),
    (J::LKnee, J::LAnkle),
    (J::Pelvis, J::RHip),
    (J::RHip, J::RKnee),
    (J::RKnee, J::RAnkle),
];

/// Crop around the person in each view (pixels) and its magnification.
const CROP_W_PX: usize = 180;
const CROP_H_PX: usize = 260;
const CROP_ZOOM: usize = 2;

/// Truth colour (green).
pub const TRUTH_RGB: [u8; 3] = [40, 230, 60];
/// Tracked colour, left side (red) and right side (magenta).
pub const TRACKED_LEFT_RGB: [u8; 3] = [255, 40, 40];
/// Tracked colour, right side and trunk.
pub const TRACKED_RGB: [u8; 3] = [255, 60, 230];

fn draw_line(image: &mut RgbImage, a: (f64, f64), b: (f64, f64), rgb: [u8; 3]) {
    let steps = ((b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil() as usize).clamp(1, 4000);
    for s in 0..=steps {
        let t = s as f64 / steps as f64;
        let (x, y) = (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
        if x >= 0.0 && y >= 0.0 {
            image.put(x.round() as usize, y.round() as usize, rgb);
            image.put(x.round() as usize + 1, y.round() as usize, rgb);
        }
    }
}

fn draw_skeleton(image: &mut RgbImage, rig: &CameraRig, camera: usize, joints: &JointPositions, truth: bool) {
    let Some(cam) = rig.cameras.get(camera) else { return };
    let project = |p: &Point3<f64>| cam.project(p).map(|q| (q.x, q.y));
    for (a, b) in CANONICAL_BONES {
        let (Some(pa), Some(pb)) = (project(&joints.get(a)), project(&joints.get(b))) else { continue };
        let left = matches!(b, J::LShoulder | J::LElbow | J::LWrist | J::LHip | J::LKnee | J::LAnkle);
        let rgb = if truth {
            TRUTH_RGB
        } else if left {
            TRACKED_LEFT_RGB
        } else {
            TRACKED_RGB
        };
        draw_line(image, pa, pb, rgb);
    }
}

/// All views side by side with the truth skeleton (green) and the tracked one (red left side,
/// magenta right side and trunk) drawn over them.
pub fn skeleton_overlay(
    images: &[RgbImage],
    rig: &CameraRig,
    truth: Option<&JointPositions>,
    tracked: Option<&JointPositions>,
) -> RgbImage {
    // Each view is cropped around the person (the pelvis of the truth, else of the track) and
    // magnified, so the skeletons can be seen.
    let (w, h) = (CROP_W_PX * CROP_ZOOM, CROP_H_PX * CROP_ZOOM);
    let mut sheet = RgbImage::new(w * images.len(), h);
    for (k, image) in images.iter().enumerate() {
        let mut view = image.clone();
        if let Some(t) = truth {
            draw_skeleton(&mut view, rig, k, t, true);
        }
        if let Some(t) = tracked {
            draw_skeleton(&mut view, rig, k, t, false);
        }
        let centre = truth
            .or(tracked)
            .and_then(|j| rig.cameras.get(k)?.project(&j.get(J::Spine)))
            .map_or((view.width() as f64 / 2.0, view.height() as f64 / 2.0), |p| (p.x, p.y));
        let x0 = centre.0 as i64 - CROP_W_PX as i64 / 2;
        let y0 = centre.1 as i64 - CROP_H_PX as i64 / 2;
        for y in 0..h {
            for x in 0..w {
                let (sx, sy) = (x0 + (x / CROP_ZOOM) as i64, y0 + (y / CROP_ZOOM) as i64);
                if sx >= 0
                    && sy >= 0
                    && let Some(rgb) = view.get(sx as usize, sy as usize)
                {
                    sheet.put(k * w + x, y, rgb);
                }
            }
        }
    }
    sheet
}

/// Hull tint of [`hull_skeleton_overlay`] (green, a third of the blend with the image).
pub const HULL_RGB: [u8; 3] = [0, 255, 0];
/// Silhouette outline of [`hull_skeleton_overlay`] (yellow).
pub const MASK_EDGE_RGB: [u8; 3] = [255, 230, 0];
/// Joint dots of [`hull_skeleton_overlay`] (white).
pub const JOINT_RGB: [u8; 3] = [255, 255, 255];

/// Options of [`hull_skeleton_overlay`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HullOverlayConfig {
    /// Height of each view's tile in the sheet (pixels): the crop is scaled to it.
    pub tile_height_px: usize,
    /// Margin around the hull's reprojection in each crop, as a fraction of its larger side.
    pub margin: f64,
    /// Tiles per row.
    pub columns: usize,
    /// Line half-width of the skeleton in tile pixels.
    pub line_half_width_px: usize,
}

impl Default for HullOverlayConfig {
    fn default() -> Self {
        Self { tile_height_px: 300, margin: 0.25, columns: 4, line_half_width_px: 1 }
    }
}

/// Which pixels of a `width` × `height` view the hull covers: each voxel's projected box (of its
/// eight corners), filled. Voxels behind the camera are skipped.
pub fn hull_footprint(
    rig: &CameraRig,
    camera: usize,
    grid: &VoxelGrid,
    hull: &Occupancy,
    width: usize,
    height: usize,
) -> Vec<bool> {
    let mut covered = vec![false; width * height];
    let Some(cam) = rig.cameras.get(camera) else { return covered };
    let half = grid.voxel_size_m() / 2.0;
    for [i, j, k] in hull.iter() {
        let c = grid.centre(i, j, k);
        let mut lo = (f64::INFINITY, f64::INFINITY);
        let mut hi = (f64::NEG_INFINITY, f64::NEG_INFINITY);
        for corner in 0..8 {
            let d = Vector3::new(
                if corner & 1 == 0 { -half.x } else { half.x },
                if corner & 2 == 0 { -half.y } else { half.y },
                if corner & 4 == 0 { -half.z } else { half.z },
            );
            if let Some(p) = cam.project(&(c + d)) {
                lo = (lo.0.min(p.x), lo.1.min(p.y));
                hi = (hi.0.max(p.x), hi.1.max(p.y));
            }
        }
        if !(lo.0.is_finite() && hi.0.is_finite()) {
            continue;
        }
        let x0 = (lo.0.round().max(0.0) as usize).min(width);
        let x1 = ((hi.0.round() + 1.0).max(0.0) as usize).min(width);
        let y0 = (lo.1.round().max(0.0) as usize).min(height);
        let y1 = ((hi.1.round() + 1.0).max(0.0) as usize).min(height);
        for y in y0..y1 {
            covered[y * width + x0..y * width + x1].iter_mut().for_each(|v| *v = true);
        }
    }
    covered
}

/// A thick line in tile coordinates.
fn draw_thick_line(image: &mut RgbImage, a: (f64, f64), b: (f64, f64), half_width: usize, rgb: [u8; 3]) {
    let steps = ((b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil() as usize).clamp(1, 8000);
    let hw = half_width as i64;
    for s in 0..=steps {
        let t = s as f64 / steps as f64;
        let (x, y) = ((a.0 + (b.0 - a.0) * t).round() as i64, (a.1 + (b.1 - a.1) * t).round() as i64);
        for dy in -hw..=hw {
            for dx in -hw..=hw {
                if x + dx >= 0 && y + dy >= 0 {
                    image.put((x + dx) as usize, (y + dy) as usize, rgb);
                }
            }
        }
    }
}

/// Every view cropped around the hull's reprojection and scaled to one tile height, tiled
/// `config.columns` per row: the hull's footprint tinted green ([`HULL_RGB`]), the silhouette's
/// outline in yellow ([`MASK_EDGE_RGB`]) and, when given, the tracked skeleton (red left side,
/// magenta right side and trunk, white joints). `images`, `masks` and the rig's cameras are in
/// rig order; a view without an image is left out, one without a mask has no outline.
pub fn hull_skeleton_overlay(
    images: &[RgbImage],
    masks: &[Mask],
    rig: &CameraRig,
    grid: &VoxelGrid,
    hull: &Occupancy,
    tracked: Option<&JointPositions>,
    config: &HullOverlayConfig,
) -> RgbImage {
    let tile_h = config.tile_height_px.max(1);
    let mut tiles: Vec<RgbImage> = Vec::new();
    for (k, image) in images.iter().enumerate() {
        let (w, h) = (image.width(), image.height());
        if w == 0 || h == 0 {
            continue;
        }
        let covered = hull_footprint(rig, k, grid, hull, w, h);
        // The crop: the footprint's box (the whole view when empty) with a margin, clipped.
        let (mut x0, mut y0, mut x1, mut y1) = (w, h, 0usize, 0usize);
        for y in 0..h {
            for x in 0..w {
                if covered[y * w + x] {
                    (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x + 1), y1.max(y + 1));
                }
            }
        }
        if x1 <= x0 || y1 <= y0 {
            (x0, y0, x1, y1) = (0, 0, w, h);
        }
        let pad = (config.margin * (x1 - x0).max(y1 - y0) as f64).round() as usize;
        let (x0, y0, x1, y1) =
            (x0.saturating_sub(pad), y0.saturating_sub(pad), (x1 + pad).min(w), (y1 + pad).min(h));
        let scale = tile_h as f64 / (y1 - y0) as f64;
        let tile_w = (((x1 - x0) as f64 * scale).round() as usize).max(1);
        let mask = masks.get(k).filter(|m| m.width() == w && m.height() == h);
        let inside = |x: usize, y: usize| mask.is_some_and(|m| m.get(x, y));
        let mut tile = RgbImage::new(tile_w, tile_h);
        for ty in 0..tile_h {
            for tx in 0..tile_w {
                let sx = (x0 + (tx as f64 / scale) as usize).min(w - 1);
                let sy = (y0 + (ty as f64 / scale) as usize).min(h - 1);
                let p = image.get(sx, sy).unwrap_or([0, 0, 0]);
                let edge = inside(sx, sy)
                    && (sx == 0
                        || sy == 0
                        || !inside(sx - 1, sy)
                        || !inside(sx + 1, sy)
                        || !inside(sx, sy - 1)
                        || !inside(sx, sy + 1));
                let rgb = if edge {
                    MASK_EDGE_RGB
                } else if covered[sy * w + sx] {
                    [0, 1, 2].map(|c| ((2 * u16::from(p[c]) + u16::from(HULL_RGB[c])) / 3) as u8)
                } else {
                    p
                };
                tile.put(tx, ty, rgb);
            }
        }
        if let (Some(joints), Some(cam)) = (tracked, rig.cameras.get(k)) {
            let to_tile = |p: &Point3<f64>| {
                cam.project(p).map(|q| ((q.x - x0 as f64 + 0.5) * scale, (q.y - y0 as f64 + 0.5) * scale))
            };
            for (a, b) in CANONICAL_BONES {
                let (Some(pa), Some(pb)) = (to_tile(&joints.get(a)), to_tile(&joints.get(b))) else {
                    continue;
                };
                let left = matches!(b, J::LShoulder | J::LElbow | J::LWrist | J::LHip | J::LKnee | J::LAnkle);
                let rgb = if left { TRACKED_LEFT_RGB } else { TRACKED_RGB };
                draw_thick_line(&mut tile, pa, pb, config.line_half_width_px, rgb);
            }
            for p in &joints.positions {
                if let Some(c) = to_tile(p) {
                    draw_thick_line(&mut tile, c, c, config.line_half_width_px + 1, JOINT_RGB);
                }
            }
        }
        tiles.push(tile);
    }
    let columns = config.columns.clamp(1, tiles.len().max(1));
    let rows = tiles.len().div_ceil(columns).max(1);
    let tile_w = tiles.iter().map(RgbImage::width).max().unwrap_or(1);
    let mut sheet = RgbImage::new(tile_w * columns, tile_h * rows);
    for (n, tile) in tiles.iter().enumerate() {
        let (ox, oy) = ((n % columns) * tile_w + (tile_w - tile.width()) / 2, (n / columns) * tile_h);
        for y in 0..tile.height() {
            for x in 0..tile.width() {
                if let Some(rgb) = tile.get(x, y) {
                    sheet.put(ox + x, oy + y, rgb);
                }
            }
        }
    }
    sheet
}

/// Writes an [`RgbImage`] as PNG.
pub fn write_png(image: &RgbImage, path: &std::path::Path) -> Result<(), image::ImageError> {
    image::save_buffer(
        path,
        image.as_raw(),
        image.width() as u32,
        image.height() as u32,
        image::ColorType::Rgb8,
    )
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use voxtrack_camera::{Camera, Intrinsics};

    fn rig() -> CameraRig {
        let intrinsics = Intrinsics { fx_px: 200.0, fy_px: 200.0, cx_px: 80.0, cy_px: 60.0, skew_px: 0.0 };
        let cameras = [(3.0, 0.0), (0.0, 3.0)]
            .iter()
            .enumerate()
            .map(|(k, &(x, y))| {
                Camera::look_at(
                    format!("c{k}"),
                    160,
                    120,
                    intrinsics,
                    &Point3::new(x, y, 1.0),
                    &Point3::new(0.0, 0.0, 1.0),
                    &Vector3::z(),
                )
                .unwrap()
            })
            .collect();
        CameraRig::new(cameras)
    }

    #[test]
    fn the_hull_is_tinted_and_the_skeleton_drawn_in_every_tile() {
        let rig = rig();
        let grid =
            VoxelGrid::new(Point3::new(-0.5, -0.5, 0.0), Point3::new(0.5, 0.5, 2.0), [8, 8, 16]).unwrap();
        let mut hull = Occupancy::new(&grid);
        for k in 4..12 {
            hull.set(4, 4, k, true);
        }
        let images = vec![RgbImage::new(160, 120); 2];
        let masks: Vec<Mask> = (0..2).map(|_| Mask::new(160, 120)).collect();
        let mut joints = JointPositions::zeros();
        for (n, j) in J::ALL.iter().enumerate() {
            joints.set(*j, Point3::new(0.0, 0.0, 0.6 + 0.05 * n as f64));
        }
        let config = HullOverlayConfig { tile_height_px: 100, columns: 2, ..HullOverlayConfig::default() };
        let sheet = hull_skeleton_overlay(&images, &masks, &rig, &grid, &hull, Some(&joints), &config);
        assert_eq!(sheet.height(), 100);
        let tile_w = sheet.width() / 2;
        for tile in 0..2 {
            let pixels: Vec<[u8; 3]> = (0..100)
                .flat_map(|y| (0..tile_w).map(move |x| (x, y)))
                .filter_map(|(x, y)| sheet.get(tile * tile_w + x, y))
                .collect();
            let tinted = pixels.iter().filter(|p| **p == [0, 85, 0]).count();
            let skeleton = pixels.iter().filter(|p| **p == TRACKED_RGB || **p == JOINT_RGB).count();
            assert!(tinted > 50, "tile {tile}: {tinted} tinted pixels");
            assert!(skeleton > 20, "tile {tile}: {skeleton} skeleton pixels");
        }
    }

    #[test]
    fn an_empty_hull_shows_the_whole_view() {
        let rig = rig();
        let grid =
            VoxelGrid::new(Point3::new(-0.5, -0.5, 0.0), Point3::new(0.5, 0.5, 2.0), [8, 8, 16]).unwrap();
        let hull = Occupancy::new(&grid);
        let images = vec![RgbImage::new(160, 120); 2];
        let config = HullOverlayConfig { tile_height_px: 120, columns: 1, ..HullOverlayConfig::default() };
        let sheet = hull_skeleton_overlay(&images, &[], &rig, &grid, &hull, None, &config);
        assert_eq!((sheet.width(), sheet.height()), (160, 240));
    }
}
