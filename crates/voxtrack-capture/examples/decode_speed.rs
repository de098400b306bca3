//! Decode speed of `VideoReader` (feature `video`): every frame of each video given, in order,
//! into one reused RGB image.
//!
//! ```text
//! cargo run --release -p voxtrack-capture --features video --example decode_speed -- FILE...
//! ```
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::time::Instant;

use voxtrack_capture::video::VideoReader;
use voxtrack_core::RgbImage;

fn main() {
    let files: Vec<String> = std::env::args().skip(1).collect();
    if files.is_empty() {
        eprintln!("usage: decode_speed FILE...");
        std::process::exit(2);
    }
    for file in files {
        let started = Instant::now();
        let mut reader = VideoReader::open(&file).unwrap_or_else(|e| panic!("{e}"));
        let count = reader.count_frames().unwrap_or_else(|e| panic!("{e}"));
        let count_s = started.elapsed().as_secs_f64();
        let mut image = RgbImage::new(0, 0);
        let mut checksum = 0u64;
        let started = Instant::now();
        for index in 0..count {
            reader.read_into(index, &mut image).unwrap_or_else(|e| panic!("{e}"));
            checksum = checksum.wrapping_add(u64::from(image.as_raw()[image.as_raw().len() / 2]));
        }
        let decode_s = started.elapsed().as_secs_f64();
        println!(
            "{file}: {}x{}, {count} frames, count pass {:.1} ms/frame, decode+RGB {:.2} ms/frame (checksum {checksum})",
            reader.width(),
            reader.height(),
            1000.0 * count_s / count as f64,
            1000.0 * decode_s / count as f64,
        );
    }
}
