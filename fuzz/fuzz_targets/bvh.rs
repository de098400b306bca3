//! The BVH parser, then forward kinematics and the writer on whatever it accepts.
#![no_main]

use libfuzzer_sys::fuzz_target;
use voxtrack_mocap::Motion;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(motion) = Motion::from_bvh_str(text) {
        let written = motion.to_bvh_string();
        let _ = Motion::from_bvh_str(&written);
    }
});
