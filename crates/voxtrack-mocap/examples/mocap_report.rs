//! Prints plausibility figures for every BVH clip under a folder (default `../shared/data/mocap`).
//!
//! `cargo run -p voxtrack-mocap --example mocap_report [DIR]`

use std::path::{Path, PathBuf};
use voxtrack_mocap::Motion;

fn bvh_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            bvh_files(&p, out);
        } else if p.extension().is_some_and(|x| x.eq_ignore_ascii_case("bvh")) {
            out.push(p);
        }
    }
}

fn main() {
    let dir = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/mocap"));
    let mut files = Vec::new();
    bvh_files(&dir, &mut files);
    files.sort();
    println!(
        "file frames fps height_m head_top_max_m foot_min_m foot_median_m foot_max_m bone_err_m translated_bone_change_m left_hip_margin_median_m"
    );
    for f in &files {
        match Motion::from_bvh_file(f).and_then(|m| Ok((m.clip_stats(usize::MAX)?, m))) {
            Ok((s, m)) => println!(
                "{} {} {:.3} {:.4} {:.4} {:+.4} {:+.4} {:+.4} {:.2e} {:.2e} {:+.4}",
                f.strip_prefix(&dir).unwrap_or(f).display(),
                s.frames,
                m.fps(),
                s.standing_height_m,
                s.head_top_max_m,
                s.lowest_foot_min_m,
                s.lowest_foot_median_m,
                s.lowest_foot_max_m,
                s.max_bone_error_m,
                s.max_translated_bone_change_m,
                s.left_hip_margin_median_m.unwrap_or(f64::NAN)
            ),
            Err(e) => println!("{}: ERROR {e}", f.display()),
        }
    }
}
