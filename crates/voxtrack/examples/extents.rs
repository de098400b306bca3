//! Horizontal extent of the pelvis path over the first S seconds of every clip.
//!
//! `cargo run --release -p voxtrack --example extents -- DIR [SECONDS]`

use voxtrack::core::CanonicalJoint;
use voxtrack::mocap::Motion;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args().nth(1).ok_or("usage: extents DIR [SECONDS]")?;
    let seconds: f64 = std::env::args().nth(2).map(|s| s.parse()).transpose()?.unwrap_or(10.0);
    for path in voxtrack::suite::bvh_files(std::path::Path::new(&dir))? {
        let motion = Motion::from_bvh_file(&path)?;
        let n = ((seconds * motion.fps()) as usize).min(motion.frame_count());
        let track = motion.canonical_track()?;
        let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
        for j in &track[..n] {
            let p = j.get(CanonicalJoint::Pelvis);
            lo = [lo[0].min(p.x), lo[1].min(p.y)];
            hi = [hi[0].max(p.x), hi[1].max(p.y)];
        }
        println!(
            "{:60} {:5.1} s  {:4.2} x {:4.2} m",
            path.file_name().unwrap_or_default().to_string_lossy(),
            n as f64 / motion.fps(),
            hi[0] - lo[0],
            hi[1] - lo[1]
        );
    }
    Ok(())
}
