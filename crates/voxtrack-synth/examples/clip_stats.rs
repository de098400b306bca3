//! Prints canonical joint heights of a clip (development aid).
#![allow(clippy::unwrap_used, clippy::expect_used)]
fn main() {
    let path = std::env::args().nth(1).unwrap();
    let m = voxtrack_mocap::Motion::from_bvh_file(&path).unwrap();
    let t = voxtrack_synth::clip_track_from_motion(&m).unwrap();
    let k: usize = std::env::args().nth(2).and_then(|s| s.parse().ok()).unwrap_or(0);
    let f = &t.frames[k];
    for j in voxtrack_core::CanonicalJoint::ALL {
        let p = f.joints.get(j);
        println!("{:12} {:7.3} {:7.3} {:7.3}", j.name(), p.x, p.y, p.z);
    }
    println!("toes {:?} {:?}", f.left_toe, f.right_toe);
    println!("frames {} dt {}", t.frames.len(), t.frame_time_secs);
}
