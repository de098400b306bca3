//! Rendering throughput of 4 VGA views of the demo choreography, with the stage breakdown.
//!
//! `cargo run --release -p voxtrack-synth --example throughput -- [FRAMES] [capsules]`
//! (set `RAYON_NUM_THREADS=2` for the 2-core figure). Prints wall-clock frame sets per second
//! and process CPU seconds per frame set (from /proc/self/stat, so that a busy machine's
//! figure can be read as "what two free cores would do": 2 / CPU-seconds-per-frame-set).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::time::Instant;
use voxtrack_synth::{
    AvatarChoice, SceneRenderer, SynthConfig, clip_track_from_motion, default_makehuman_dir,
    demo_choreography,
};

/// utime + stime of this process, seconds (Linux only; 0 elsewhere).
fn cpu_secs() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else { return 0.0 };
    let after = stat.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = after.split_whitespace().collect();
    let ticks: f64 = f.get(11).and_then(|s| s.parse().ok()).unwrap_or(0.0)
        + f.get(12).and_then(|s| s.parse().ok()).unwrap_or(0.0);
    ticks / 100.0
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let frames: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(300);
    let avatar = if args.get(2).map(String::as_str) == Some("capsules") {
        AvatarChoice::Capsules
    } else {
        AvatarChoice::Mesh(default_makehuman_dir())
    };
    let track = clip_track_from_motion(&demo_choreography()).unwrap();
    let t0 = Instant::now();
    let mut renderer = SceneRenderer::new(SynthConfig { avatar, ..SynthConfig::default() }, track).unwrap();
    println!("setup (avatar load + 4 room plates): {:.2} s", t0.elapsed().as_secs_f64());
    let mut frame = renderer.blank_frame();
    let n = renderer.frame_count();
    for k in 0..10 {
        renderer.render_into(k, &mut frame).unwrap();
    }
    let (w0, c0) = (Instant::now(), cpu_secs());
    for k in 0..frames {
        renderer.render_into((k * 7) % n, &mut frame).unwrap();
    }
    let wall = w0.elapsed().as_secs_f64();
    let cpu = cpu_secs() - c0;
    println!(
        "{} avatar, {frames} frame sets of 4 x 640x480, rayon threads {}: {:.1} frame sets/s wall, {:.2} ms CPU per frame set (=> {:.0} frame sets/s on 2 free cores)",
        renderer.avatar().name(),
        rayon::current_num_threads(),
        frames as f64 / wall,
        1000.0 * cpu / frames as f64,
        2.0 * frames as f64 / cpu.max(1e-9),
    );
}
