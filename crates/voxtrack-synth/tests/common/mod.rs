//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;
use voxtrack_synth::{RenderedFrame, SceneRenderer};

/// `<repo>/../shared/data`, or `None` (with a message) when it is missing.
pub fn shared_data() -> Option<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data");
    if dir.is_dir() {
        Some(dir)
    } else {
        eprintln!("skipped: ../shared/data missing (expected at {})", dir.display());
        None
    }
}

/// Joint-in-mask counts over some frames.
#[derive(Debug, Default, Clone, Copy)]
pub struct Coverage {
    /// (joint, camera) pairs whose projection lies inside the image.
    pub visible: usize,
    /// Of those, how many fall on a mask pixel (within the tolerance radius).
    pub inside: usize,
}

impl Coverage {
    pub fn fraction(&self) -> f64 {
        if self.visible == 0 { 1.0 } else { self.inside as f64 / self.visible as f64 }
    }
}

/// Counts, for one rendered frame, the projected truth joints inside the image and those
/// that land on the person mask, looking `radius_px` pixels around the projection.
pub fn joint_coverage(
    renderer: &SceneRenderer,
    frame: &RenderedFrame,
    radius_px: i64,
    misses: &mut Vec<String>,
) -> Coverage {
    let mut c = Coverage::default();
    for (cam, (camera, mask)) in renderer.rig().cameras.iter().zip(&frame.masks).enumerate() {
        for (j, p) in voxtrack_core::CanonicalJoint::ALL.iter().zip(&frame.truth.positions) {
            let Some(px) = camera.project(p) else { continue };
            if !camera.contains(&px) {
                continue;
            }
            c.visible += 1;
            let (x0, y0) = (px.x.round() as i64, px.y.round() as i64);
            let mut hit = false;
            for dy in -radius_px..=radius_px {
                for dx in -radius_px..=radius_px {
                    if dx * dx + dy * dy <= radius_px * radius_px {
                        let (x, y) = (x0 + dx, y0 + dy);
                        hit |= x >= 0 && y >= 0 && mask.get(x as usize, y as usize);
                    }
                }
            }
            if hit {
                c.inside += 1;
            } else if misses.len() < 20 {
                misses.push(format!(
                    "frame {} cam {cam} {} at ({:.1}, {:.1})",
                    frame.frame_set.index,
                    j.name(),
                    px.x,
                    px.y
                ));
            }
        }
    }
    c
}
