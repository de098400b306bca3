//! Skeleton overlays: truth and tracked canonical skeletons drawn over the camera views, to
//! look at what the tracker does.

use nalgebra::Point3;
use voxtrack_camera::CameraRig;
use voxtrack_core::{CanonicalJoint as J, JointPositions, RgbImage};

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
