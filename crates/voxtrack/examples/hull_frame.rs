//! Carves one rendered frame (exact masks) and writes the hull preview, with the truth joints
//! and the counts of hull voxels, to look at the tracker's input.
//!
//! `cargo run --release -p voxtrack --example hull_frame -- CLIP.bvh FRAME OUT.png`

use voxtrack::hull::{Occupancy, OctreeCarver, ViewPolicy, VoxelGrid, largest_component, write_preview_png};
use voxtrack::mocap::Motion;
use voxtrack::synth::{SceneRenderer, SynthConfig, clip_track_from_motion};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = args.next().ok_or("usage: hull_frame CLIP.bvh FRAME OUT.png")?;
    let frame: usize = args.next().ok_or("FRAME")?.parse()?;
    let out = args.next().ok_or("OUT.png")?;
    let motion = Motion::from_bvh_file(&path)?;
    let mut renderer = SceneRenderer::new(
        SynthConfig { frames: Some(frame + 1), ..SynthConfig::default() },
        clip_track_from_motion(&motion)?,
    )?;
    let rendered = renderer.render(frame)?;
    let grid = VoxelGrid::default_workspace(128)?;
    let mut carver = OctreeCarver::new(&grid, renderer.rig(), ViewPolicy::default())?;
    let mut occ = Occupancy::new(&grid);
    carver.carve(&rendered.masks, &mut occ)?;
    let person = largest_component(&occ);
    println!("hull voxels {}, largest component {}", occ.count_ones(), person.count_ones());
    for (j, p) in voxtrack::core::CanonicalJoint::ALL.iter().zip(&rendered.truth.positions) {
        println!("  {:12} {:6.3} {:6.3} {:6.3}", j.name(), p.x, p.y, p.z);
    }
    write_preview_png(&person, 3, std::path::Path::new(&out))?;
    Ok(())
}
