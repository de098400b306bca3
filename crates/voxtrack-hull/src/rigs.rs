//! Camera layouts a user could build, for choosing where to put the cameras.
//!
//! A visual hull is carved by the *directions* the cameras look from. Two cameras facing each
//! other at the same height see the same silhouette, mirrored (up to perspective), so they
//! carve nearly the same volume: four cameras in the four corners of a room, all at one height,
//! give only two distinct directions. What matters is the spread of the viewing directions
//! modulo 180° (and in elevation). [`RigPreset`] lists the layouts measured for issue #5
//! (the crate README has the figures); [`RigPreset::RECOMMENDED_4`] is the four-camera one
//! that meets the IoU target.
//!
//! All layouts stand around the world z axis (workspace centre at x = y = 0), z up, metres;
//! azimuth is measured from +x towards +y.

use nalgebra::Point3;
use voxtrack_camera::{CameraRig, Distortion};

use crate::synth::look_at_camera;

/// Horizontal distance from the workspace centre to each camera, metres (the corners of a
/// 5 × 5 m room, or a 3.5 m ring).
pub const LAYOUT_RADIUS_M: f64 = 3.5;
/// Height of the point every camera aims at, metres.
pub const LAYOUT_TARGET_HEIGHT_M: f64 = 1.0;
/// Camera height of the single-height layouts, metres (a camera on a high shelf or a wall).
pub const LAYOUT_HEIGHT_M: f64 = 2.3;
/// Camera height of the "high" cameras of the mixed layouts, metres (near a 3 m ceiling).
pub const LAYOUT_HIGH_M: f64 = 2.8;
/// Camera height of the "low" cameras of the mixed layouts, metres (a tripod at chest height).
pub const LAYOUT_LOW_M: f64 = 1.2;

/// Height of [`RigPreset::ThreePlusHigh`]'s ceiling camera, metres.
pub const CEILING_CAMERA_HEIGHT_M: f64 = 3.0;
/// Horizontal distance of that camera from the workspace centre, metres.
pub const CEILING_CAMERA_RADIUS_M: f64 = 2.0;

/// Where one camera stands and what it looks at (world metres, z up).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placement {
    /// Optical centre.
    pub centre_m: Point3<f64>,
    /// A point on the optical axis.
    pub target_m: Point3<f64>,
}

/// One camera per `(azimuth_deg, height_m)`, at `radius_m` from the z axis, each aimed at
/// `(0, 0, target_height_m)`.
pub fn placements_at(radius_m: f64, target_height_m: f64, cameras: &[(f64, f64)]) -> Vec<Placement> {
    cameras
        .iter()
        .map(|&(azimuth_deg, height_m)| {
            let a = azimuth_deg.to_radians();
            Placement {
                centre_m: Point3::new(radius_m * a.cos(), radius_m * a.sin(), height_m),
                target_m: Point3::new(0.0, 0.0, target_height_m),
            }
        })
        .collect()
}

/// A rig of identical cameras (`width` × `height` pixels, focal length `focal_px`, principal
/// point at the image centre, the same `distortion`), one per placement, named `cam00`, …;
/// x right, y down in the image, world z up at the top of the image.
pub fn rig_from_placements(
    placements: &[Placement],
    width: u32,
    height: u32,
    focal_px: f64,
    distortion: Distortion,
) -> CameraRig {
    CameraRig::new(
        placements
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let mut camera =
                    look_at_camera(&format!("cam{i:02}"), p.centre_m, p.target_m, width, height, focal_px);
                camera.distortion = distortion;
                camera
            })
            .collect(),
    )
}

/// The layouts compared for issue #5 (see the crate README for the IoU of each).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RigPreset {
    /// Four cameras in the corners of a square room (azimuths 45°, 135°, 225°, 315°), all at
    /// 2.3 m: `voxtrack-synth`'s default rig. Opposite corners see mirror silhouettes.
    Corners,
    /// The corners, the two cameras of each diagonal at different heights (2.8 m at 45° and
    /// 135°, 1.2 m at 225° and 315°).
    CornersHighLow,
    /// The corners, heights alternating round the room (2.8, 1.2, 2.8, 1.2 m): each diagonal's
    /// two cameras at the same height.
    CornersAlternating,
    /// Half a ring: 0°, 45°, 90°, 135°, all at 2.3 m (one corner, two wall middles and the
    /// next corner, or cameras along two adjacent walls).
    HalfRing,
    /// The half ring with alternating heights (2.8, 1.2, 2.8, 1.2 m).
    HalfRingHighLow,
    /// A 180° arc with both ends: −90°, −30°, 30°, 90° at 2.3 m (the end cameras face each
    /// other).
    Arc180,
    /// A 270° arc, 67.5° apart: 0°, 67.5°, 135°, 202.5° at 2.3 m.
    Arc270,
    /// All round the subject with four directions 45° apart modulo 180°: 0°, 90°, 225°, 315°
    /// at 2.3 m — in a square room, the middles of two adjacent walls and the two corners
    /// opposite them.
    AllRound,
    /// [`RigPreset::AllRound`] with the corner cameras high (2.8 m) and the wall cameras low
    /// (1.2 m).
    AllRoundHighLow,
    /// Three cameras 120° apart at 2.3 m (0°, 120°, 240°) and a fourth high and close,
    /// looking down at about 45° (60°, 3.0 m high, 2.0 m out): a ceiling camera.
    ThreePlusHigh,
    /// Eight cameras, 45° apart, all at 2.3 m (the 8-camera reference).
    Ring8,
}

impl RigPreset {
    /// Every preset, in the order of the README's table.
    pub const ALL: [RigPreset; 11] = [
        RigPreset::Corners,
        RigPreset::CornersHighLow,
        RigPreset::CornersAlternating,
        RigPreset::HalfRing,
        RigPreset::HalfRingHighLow,
        RigPreset::Arc180,
        RigPreset::Arc270,
        RigPreset::AllRound,
        RigPreset::AllRoundHighLow,
        RigPreset::ThreePlusHigh,
        RigPreset::Ring8,
    ];

    /// The recommended four-camera layout (meets IoU ≥ 0.7 at 128³; see the README).
    pub const RECOMMENDED_4: RigPreset = RigPreset::AllRound;

    /// A short name (for tables and file names).
    pub fn name(self) -> &'static str {
        match self {
            RigPreset::Corners => "corners",
            RigPreset::CornersHighLow => "corners-high-low",
            RigPreset::CornersAlternating => "corners-alternating",
            RigPreset::HalfRing => "half-ring",
            RigPreset::HalfRingHighLow => "half-ring-high-low",
            RigPreset::Arc180 => "arc-180",
            RigPreset::Arc270 => "arc-270",
            RigPreset::AllRound => "all-round",
            RigPreset::AllRoundHighLow => "all-round-high-low",
            RigPreset::ThreePlusHigh => "three-plus-high",
            RigPreset::Ring8 => "ring-8",
        }
    }

    /// `(azimuth_deg, height_m, radius_m)` of each camera.
    pub fn cameras(self) -> Vec<(f64, f64, f64)> {
        let r = LAYOUT_RADIUS_M;
        match self {
            RigPreset::ThreePlusHigh => {
                vec![
                    (0.0, LAYOUT_HEIGHT_M, r),
                    (120.0, LAYOUT_HEIGHT_M, r),
                    (240.0, LAYOUT_HEIGHT_M, r),
                    (60.0, CEILING_CAMERA_HEIGHT_M, CEILING_CAMERA_RADIUS_M),
                ]
            }
            _ => self.ring_cameras().into_iter().map(|(a, h)| (a, h, r)).collect(),
        }
    }

    /// `(azimuth_deg, height_m)` of the cameras of the presets on the [`LAYOUT_RADIUS_M`] ring.
    fn ring_cameras(self) -> Vec<(f64, f64)> {
        let (h, hi, lo) = (LAYOUT_HEIGHT_M, LAYOUT_HIGH_M, LAYOUT_LOW_M);
        match self {
            RigPreset::Corners => vec![(45.0, h), (135.0, h), (225.0, h), (315.0, h)],
            RigPreset::CornersHighLow => vec![(45.0, hi), (135.0, hi), (225.0, lo), (315.0, lo)],
            RigPreset::CornersAlternating => vec![(45.0, hi), (135.0, lo), (225.0, hi), (315.0, lo)],
            RigPreset::HalfRing => vec![(0.0, h), (45.0, h), (90.0, h), (135.0, h)],
            RigPreset::HalfRingHighLow => vec![(0.0, hi), (45.0, lo), (90.0, hi), (135.0, lo)],
            RigPreset::Arc180 => vec![(-90.0, h), (-30.0, h), (30.0, h), (90.0, h)],
            RigPreset::Arc270 => vec![(0.0, h), (67.5, h), (135.0, h), (202.5, h)],
            RigPreset::AllRound => vec![(0.0, h), (90.0, h), (225.0, h), (315.0, h)],
            RigPreset::AllRoundHighLow => vec![(0.0, lo), (90.0, lo), (225.0, hi), (315.0, hi)],
            RigPreset::Ring8 => (0..8).map(|c| (45.0 * c as f64 + 22.5, h)).collect(),
            RigPreset::ThreePlusHigh => Vec::new(),
        }
    }

    /// The placements, aimed at the workspace centre (0, 0, [`LAYOUT_TARGET_HEIGHT_M`]).
    pub fn placements(self) -> Vec<Placement> {
        self.cameras()
            .into_iter()
            .flat_map(|(a, h, r)| placements_at(r, LAYOUT_TARGET_HEIGHT_M, &[(a, h)]))
            .collect()
    }

    /// The rig: VGA cameras, f = 500 px (about 65° horizontally), with `distortion`.
    pub fn rig(self, distortion: Distortion) -> CameraRig {
        rig_from_placements(
            &self.placements(),
            crate::synth::BENCH_WIDTH_PX,
            crate::synth::BENCH_HEIGHT_PX,
            crate::synth::BENCH_FOCAL_PX,
            distortion,
        )
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    /// Every preset's cameras see the workspace centre near their image centre, upright.
    #[test]
    fn presets_look_at_the_workspace_centre() {
        for preset in RigPreset::ALL {
            let rig = preset.rig(Distortion::default());
            assert_eq!(rig.len(), preset.cameras().len());
            for cam in &rig.cameras {
                let centre = cam.project(&Point3::new(0.0, 0.0, LAYOUT_TARGET_HEIGHT_M)).unwrap();
                assert!((centre.x - 319.5).abs() < 1e-6 && (centre.y - 239.5).abs() < 1e-6, "{preset:?}");
                let above = cam.project(&Point3::new(0.0, 0.0, LAYOUT_TARGET_HEIGHT_M + 0.5)).unwrap();
                assert!(above.y < centre.y, "{preset:?}: image not upright");
                // A 1.8 m person standing at the centre fits in the image.
                let head = cam.project(&Point3::new(0.0, 0.0, 1.8)).unwrap();
                let feet = cam.project(&Point3::new(0.0, 0.0, 0.0)).unwrap();
                assert!(cam.contains(&head) && cam.contains(&feet), "{preset:?} {head:?} {feet:?}");
            }
        }
    }
}
