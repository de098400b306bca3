//! What `voxtrack synth` does, as a library call (development aid and reference for the CLI).
//!
//! `cargo run --release -p voxtrack-synth --example synth -- CLIP.bvh|demo OUT_DIR [FRAMES]`
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let motion = if args[1] == "demo" {
        voxtrack_synth::demo_choreography()
    } else {
        voxtrack_mocap::Motion::from_bvh_file(&args[1]).unwrap()
    };
    let config = voxtrack_synth::SynthConfig {
        frames: args.get(3).map(|s| s.parse().unwrap()),
        ..voxtrack_synth::SynthConfig::default()
    };
    let t0 = Instant::now();
    let summary = voxtrack_synth::write_dataset(
        &config,
        &motion,
        std::path::Path::new(&args[2]),
        &mut |done, total| {
            if done % 30 == 0 || done == total {
                eprint!("\rframe {done}/{total}");
            }
        },
    )
    .unwrap();
    eprintln!();
    for w in &summary.warnings {
        eprintln!("warning: {w}");
    }
    println!(
        "{} frame sets x {} cameras at {} fps ({} avatar) in {:.1} s -> {}",
        summary.frames,
        summary.cameras,
        summary.fps,
        summary.avatar,
        t0.elapsed().as_secs_f64(),
        summary.out_dir.display()
    );
}
