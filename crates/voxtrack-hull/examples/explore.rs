//! Scratch: IoU per seed and layout.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]
use voxtrack_hull::synth::scene_on_arc;
use voxtrack_hull::{Occupancy, OctreeCarver, ViewPolicy};
fn main() {
    for (cams, arc) in [(4, 3.14159), (4, 6.28318), (8, 3.14159), (8, 6.28318)] {
        for seed in 0..6 {
            let s = scene_on_arc(cams, 128, seed, arc).unwrap();
            let mut hull = Occupancy::new(&s.grid);
            OctreeCarver::new(&s.grid, &s.rig, ViewPolicy::default()).unwrap().carve(&s.masks, &mut hull).unwrap();
            println!("cams {cams} arc {arc} seed {seed}: IoU {:.3} hull {} truth {} superset {}", hull.iou(&s.truth), hull.count_ones(), s.truth.count_ones(), s.truth.is_subset_of(&hull));
        }
    }
}
