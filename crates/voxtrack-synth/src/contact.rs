//! Contact sheet: all views of one frame set, each above its mask, in one image.

use crate::scene::RenderedFrame;

/// Gap between tiles, pixels.
const GAP_PX: u32 = 4;
/// Colour of the gaps.
const GAP_RGB: [u8; 3] = [24, 24, 24];
/// Mask pixels (person).
const MASK_ON_RGB: [u8; 3] = [255, 255, 255];
/// Mask pixels (not person).
const MASK_OFF_RGB: [u8; 3] = [0, 0, 0];

/// One column per camera: the image on top, its person mask below, with the projected truth
/// joints marked on the image when `cameras` is given (one per image, in rig order).
pub fn contact_sheet(frame: &RenderedFrame) -> image::RgbImage {
    contact_sheet_with_joints(frame, None)
}

/// As [`contact_sheet`], also marking the projected truth joints (small red crosses).
pub fn contact_sheet_with_joints(
    frame: &RenderedFrame,
    cameras: Option<&voxtrack_camera::CameraRig>,
) -> image::RgbImage {
    let images = &frame.frame_set.images;
    let tile_w = images.iter().map(|i| i.width() as u32).max().unwrap_or(0);
    let tile_h = images.iter().map(|i| i.height() as u32).max().unwrap_or(0);
    let n = images.len() as u32;
    let width = n * tile_w + (n + 1) * GAP_PX;
    let height = 2 * tile_h + 3 * GAP_PX;
    let mut sheet = image::RgbImage::from_pixel(width.max(1), height.max(1), image::Rgb(GAP_RGB));
    for (k, img) in images.iter().enumerate() {
        let x0 = GAP_PX + k as u32 * (tile_w + GAP_PX);
        let raw = img.as_raw();
        for y in 0..img.height() {
            for x in 0..img.width() {
                let i = (y * img.width() + x) * 3;
                sheet.put_pixel(
                    x0 + x as u32,
                    GAP_PX + y as u32,
                    image::Rgb([raw[i], raw[i + 1], raw[i + 2]]),
                );
            }
        }
        if let Some(mask) = frame.masks.get(k) {
            let y0 = 2 * GAP_PX + tile_h;
            for y in 0..mask.height() {
                for x in 0..mask.width() {
                    let c = if mask.get(x, y) { MASK_ON_RGB } else { MASK_OFF_RGB };
                    sheet.put_pixel(x0 + x as u32, y0 + y as u32, image::Rgb(c));
                }
            }
        }
        if let Some(camera) = cameras.and_then(|r| r.cameras.get(k)) {
            for p in &frame.truth.positions {
                let Some(px) = camera.project(p) else { continue };
                if !camera.contains(&px) {
                    continue;
                }
                let (cx, cy) = (px.x.round() as i64, px.y.round() as i64);
                for d in -3i64..=3 {
                    for (x, y) in [(cx + d, cy), (cx, cy + d)] {
                        if x >= 0 && y >= 0 && (x as usize) < img.width() && (y as usize) < img.height() {
                            sheet.put_pixel(x0 + x as u32, GAP_PX + y as u32, image::Rgb([255, 30, 30]));
                        }
                    }
                }
            }
        }
    }
    sheet
}
