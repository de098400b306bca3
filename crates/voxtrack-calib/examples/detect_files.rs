//! Runs our detector (and OpenCV's, with feature `opencv`) on image files.
//!
//! `cargo run --release -p voxtrack-calib --example detect_files [--features opencv] IMAGE...`
#![allow(clippy::unwrap_used, clippy::expect_used)]

use voxtrack_calib::{Board, DetectorConfig, detect_board};

fn main() {
    let board = Board::new(8, 6, 0.115).unwrap();
    for f in std::env::args().skip(1) {
        let img = image::open(&f).unwrap().to_luma8();
        let ours = detect_board(&img, &board, &DetectorConfig::default());
        print!(
            "{f}: ours {}",
            ours.as_ref().map_or("-".to_string(), |c| format!("{:.1},{:.1}", c[0].x, c[0].y))
        );
        #[cfg(feature = "opencv")]
        {
            let cv = voxtrack_calib::cv::detect_board_opencv(&img, &board).unwrap();
            print!(
                " opencv {}",
                cv.as_ref().map_or("-".to_string(), |c| format!("{:.1},{:.1}", c[0].x, c[0].y))
            );
            if let (Some(a), Some(b)) = (&ours, &cv) {
                let d: Vec<f64> = a.iter().zip(b).map(|(p, q)| (p - q).norm()).collect();
                print!(
                    " mean |ours - opencv| {:.3} px max {:.3}",
                    d.iter().sum::<f64>() / d.len() as f64,
                    d.iter().copied().fold(0.0, f64::max)
                );
            }
        }
        println!();
    }
}
