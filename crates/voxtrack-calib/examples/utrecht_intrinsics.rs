//! Detects the board in every utrecht intrinsics frame and calibrates each camera, printing
//! the figures beside the student calibration (`camN/config.xml`).
//!
//! `cargo run --release -p voxtrack-calib --example utrecht_intrinsics [--min-corners F] [CAM...]`
//! (`F`: the fraction of corners a board partly washed out by glare needs; default 1, complete
//! boards only).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use voxtrack_calib::{
    Board, BoardView, DetectorConfig, IntrinsicsConfig, calibrate_intrinsics, detect_board_corners,
};

fn main() {
    let data = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/multiview/utrecht-4cam");
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let mut config = DetectorConfig::default();
    if let Some(i) = args.iter().position(|a| a == "--min-corners") {
        config.min_corner_fraction = args[i + 1].parse().unwrap();
        args.drain(i..i + 2);
    }
    let cams = args;
    let cams =
        if cams.is_empty() { vec!["cam1".into(), "cam2".into(), "cam3".into(), "cam4".into()] } else { cams };
    let board = Board::new(8, 6, 0.115).unwrap();
    for cam in cams {
        let dir = data.join(&cam).join("intrinsics_frames");
        let mut files: Vec<PathBuf> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).collect();
        files.sort();
        let mut views = Vec::new();
        let mut missed = Vec::new();
        let (mut w, mut h) = (0, 0);
        #[cfg(feature = "opencv")]
        let mut cv_views = Vec::new();
        for f in &files {
            let img = image::open(f).unwrap().to_luma8();
            (w, h) = (img.width(), img.height());
            #[cfg(feature = "opencv")]
            if let Some(corners_px) = voxtrack_calib::cv::detect_board_opencv(&img, &board).unwrap() {
                cv_views.push(BoardView::complete(f.display().to_string(), corners_px));
            }
            match detect_board_corners(&img, &board, &config) {
                Some(corners) => views.push(BoardView::partial(f.display().to_string(), corners)),
                None => missed.push(f.file_name().unwrap().to_string_lossy().to_string()),
            }
        }
        let student =
            voxtrack_camera::load_any(data.join(&cam).join("config.xml")).unwrap().cameras.remove(0);
        print!(
            "{cam}: found {}/{} ({:.1} %)",
            views.len(),
            files.len(),
            100.0 * views.len() as f64 / files.len() as f64
        );
        match calibrate_intrinsics(&board, &views, w, h, &IntrinsicsConfig::default()) {
            Ok(c) => {
                let partial = views.iter().filter(|v| !v.is_complete(&board)).count();
                let fewest = views.iter().map(|v| v.corners_px.len()).min().unwrap_or(0);
                let worst = c.views.iter().map(|v| v.rms_px).fold(0.0, f64::max);
                let worst_used = c.views.iter().filter(|v| !v.rejected).map(|v| v.rms_px).fold(0.0, f64::max);
                print!(
                    " ({partial} partial, fewest corners {fewest}) worst view rms {worst:.3} px (used {worst_used:.3})"
                );
                for (v, bv) in c.views.iter().zip(&views).filter(|(v, _)| v.rejected || v.rms_px > 0.5) {
                    print!(
                        " [{} {} {:.2} px, {} corners]",
                        if v.rejected { "rejected" } else { "above 0.5 px:" },
                        v.name.rsplit('/').next().unwrap_or(""),
                        v.rms_px,
                        bv.corners_px.len()
                    );
                }
                if std::env::var_os("PRINT_RESIDUALS").is_some() {
                    for (v, bv) in c.views.iter().zip(&views).filter(|(v, _)| v.rms_px > 0.5) {
                        let mut cam = c.camera("x");
                        cam.camera_from_world = v.camera_from_board;
                        let res: Vec<String> = bv
                            .object_points(&board)
                            .iter()
                            .zip(&bv.corners_px)
                            .zip(&bv.corner_ids)
                            .filter_map(|((o, p), id)| {
                                let e = (cam.project(o)? - p).norm();
                                (e > 0.6).then(|| format!("{id}:{e:.2}@({:.0},{:.0})", p.x, p.y))
                            })
                            .collect();
                        println!(
                            "\n   {} residuals > 0.6 px: {}",
                            v.name.rsplit('/').next().unwrap_or(""),
                            res.join(" ")
                        );
                    }
                }
                let k = c.intrinsics;
                let s = student.intrinsics;
                println!(
                    " used {} rejected {} rms {:.3} px fx {:.2} ({:+.2} %) fy {:.2} ({:+.2} %) cx {:.1} ({:+.1}) cy {:.1} ({:+.1}) k {:?}",
                    c.views_used(),
                    c.views_rejected(),
                    c.rms_px,
                    k.fx_px,
                    100.0 * (k.fx_px / s.fx_px - 1.0),
                    k.fy_px,
                    100.0 * (k.fy_px / s.fy_px - 1.0),
                    k.cx_px,
                    k.cx_px - s.cx_px,
                    k.cy_px,
                    k.cy_px - s.cy_px,
                    c.distortion.as_array()
                );
            }
            Err(e) => println!(" error {e}"),
        }
        println!("  missed: {missed:?}");
        #[cfg(feature = "opencv")]
        {
            print!("  opencv: found {}/{}", cv_views.len(), files.len());
            match voxtrack_calib::cv::calibrate_opencv(&board, &cv_views, w, h) {
                Ok((k, d, rms)) => println!(
                    " calibrateCamera rms {rms:.3} fx {:.2} fy {:.2} cx {:.1} cy {:.1} k {:?}",
                    k.fx_px,
                    k.fy_px,
                    k.cx_px,
                    k.cy_px,
                    d.as_array()
                ),
                Err(e) => println!(" error {e}"),
            }
            if let Ok(c) = calibrate_intrinsics(&board, &cv_views, w, h, &IntrinsicsConfig::default()) {
                println!(
                    "  ours on opencv's corners: rms {:.3} fx {:.2} fy {:.2} cx {:.1} cy {:.1}",
                    c.rms_px, c.intrinsics.fx_px, c.intrinsics.fy_px, c.intrinsics.cx_px, c.intrinsics.cy_px
                );
            }
        }
    }
}
