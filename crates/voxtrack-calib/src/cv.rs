//! OpenCV's detector and calibration beside ours (feature `opencv`), for comparison and as a
//! fallback: `findChessboardCorners` + `cornerSubPix`, `calibrateCamera`, `VideoCapture`.

use std::path::Path;

use image::GrayImage;
use nalgebra::Point2;
use opencv::core::{
    self, Mat, MatTraitConst, MatTraitConstManual, MatTraitManual, Point2f, Point3f, Size, TermCriteria,
    Vector,
};
use opencv::prelude::VideoCaptureTrait;
use opencv::prelude::VideoCaptureTraitConst;
use opencv::{calib3d, imgproc, videoio};
use voxtrack_camera::{Distortion, Intrinsics};

use crate::board::Board;
use crate::detect::canonical_order;
use crate::error::CalibError;
use crate::intrinsics::BoardView;

fn cv_err(call: &'static str) -> impl Fn(opencv::Error) -> CalibError {
    move |e| CalibError::OpenCv { call, message: e.message }
}

/// cornerSubPix window half-size as a fraction of the shortest corner spacing, clamped.
const SUBPIX_WINDOW_FRACTION: f64 = 0.4;
/// See [`SUBPIX_WINDOW_FRACTION`].
const SUBPIX_WINDOW_MIN_PX: f64 = 2.0;
/// See [`SUBPIX_WINDOW_FRACTION`].
const SUBPIX_WINDOW_MAX_PX: f64 = 5.0;

fn mat_from_gray(image: &GrayImage) -> Result<Mat, CalibError> {
    let mut mat = Mat::new_rows_cols_with_default(
        image.height() as i32,
        image.width() as i32,
        core::CV_8UC1,
        core::Scalar::all(0.0),
    )
    .map_err(cv_err("Mat::new"))?;
    mat.data_bytes_mut().map_err(cv_err("Mat::data_bytes_mut"))?.copy_from_slice(image.as_raw());
    Ok(mat)
}

/// OpenCV's `findChessboardCorners` (adaptive threshold, normalized image) and
/// `cornerSubPix`, reordered into the board's corner order ([`canonical_order`]).
pub fn detect_board_opencv(image: &GrayImage, board: &Board) -> Result<Option<Vec<Point2<f64>>>, CalibError> {
    let mat = mat_from_gray(image)?;
    let mut corners = Vector::<Point2f>::new();
    let pattern = Size::new(board.cols as i32, board.rows as i32);
    let flags = calib3d::CALIB_CB_ADAPTIVE_THRESH | calib3d::CALIB_CB_NORMALIZE_IMAGE;
    let found = calib3d::find_chessboard_corners(&mat, pattern, &mut corners, flags)
        .map_err(cv_err("findChessboardCorners"))?;
    if !found || corners.len() != board.corner_count() {
        return Ok(None);
    }
    let pts: Vec<Point2<f64>> = corners.iter().map(|p| Point2::new(f64::from(p.x), f64::from(p.y))).collect();
    let mut shortest = f64::INFINITY;
    for r in 0..board.rows {
        for c in 0..board.cols {
            let i = r * board.cols + c;
            if c + 1 < board.cols {
                shortest = shortest.min((pts[i + 1] - pts[i]).norm());
            }
            if r + 1 < board.rows {
                shortest = shortest.min((pts[i + board.cols] - pts[i]).norm());
            }
        }
    }
    let half =
        (SUBPIX_WINDOW_FRACTION * shortest).clamp(SUBPIX_WINDOW_MIN_PX, SUBPIX_WINDOW_MAX_PX).round() as i32;
    let criteria = TermCriteria::new(core::TermCriteria_COUNT + core::TermCriteria_EPS, 40, 0.001)
        .map_err(cv_err("TermCriteria"))?;
    imgproc::corner_sub_pix(&mat, &mut corners, Size::new(half, half), Size::new(-1, -1), criteria)
        .map_err(cv_err("cornerSubPix"))?;
    let grid: Vec<Vec<Point2<f64>>> = (0..board.rows)
        .map(|r| {
            (0..board.cols)
                .map(|c| {
                    let p = corners.get(r * board.cols + c).unwrap_or_default();
                    Point2::new(f64::from(p.x), f64::from(p.y))
                })
                .collect()
        })
        .collect();
    Ok(canonical_order(&grid, board.cols, board.rows))
}

/// OpenCV's `calibrateCamera` (flags 0: all five distortion coefficients) on the same views;
/// returns the camera matrix, the distortion and OpenCV's RMS.
pub fn calibrate_opencv(
    board: &Board,
    views: &[BoardView],
    width_px: u32,
    height_px: u32,
) -> Result<(Intrinsics, Distortion, f64), CalibError> {
    let mut object_points = Vector::<Vector<Point3f>>::new();
    let mut image_points = Vector::<Vector<Point2f>>::new();
    for v in views {
        object_points
            .push(v.object_points(board).iter().map(|p| Point3f::new(p.x as f32, p.y as f32, 0.0)).collect());
        image_points.push(v.corners_px.iter().map(|p| Point2f::new(p.x as f32, p.y as f32)).collect());
    }
    let mut k = Mat::default();
    let mut d = Mat::default();
    let mut rvecs = Vector::<Mat>::new();
    let mut tvecs = Vector::<Mat>::new();
    let criteria = TermCriteria::new(core::TermCriteria_COUNT + core::TermCriteria_EPS, 100, f64::EPSILON)
        .map_err(cv_err("TermCriteria"))?;
    let rms = calib3d::calibrate_camera(
        &object_points,
        &image_points,
        Size::new(width_px as i32, height_px as i32),
        &mut k,
        &mut d,
        &mut rvecs,
        &mut tvecs,
        0,
        criteria,
    )
    .map_err(cv_err("calibrateCamera"))?;
    let at = |m: &Mat, r: i32, c: i32| m.at_2d::<f64>(r, c).copied().map_err(cv_err("Mat::at"));
    let intrinsics = Intrinsics {
        fx_px: at(&k, 0, 0)?,
        fy_px: at(&k, 1, 1)?,
        cx_px: at(&k, 0, 2)?,
        cy_px: at(&k, 1, 2)?,
        skew_px: 0.0,
    };
    let coeffs: Vec<f64> = d.data_typed::<f64>().map_err(cv_err("Mat::data_typed"))?.to_vec();
    let c = |i: usize| coeffs.get(i).copied().unwrap_or(0.0);
    Ok((intrinsics, Distortion::from_array([c(0), c(1), c(2), c(3), c(4)]), rms))
}

/// Every frame of a video as grey images, through OpenCV's `VideoCapture`.
pub fn read_video_opencv(path: &Path) -> Result<Vec<GrayImage>, CalibError> {
    let name = path.to_string_lossy().to_string();
    let mut capture =
        videoio::VideoCapture::from_file(&name, videoio::CAP_ANY).map_err(cv_err("VideoCapture"))?;
    if !capture.is_opened().map_err(cv_err("VideoCapture::isOpened"))? {
        return Err(CalibError::Read {
            file: path.to_path_buf(),
            message: "OpenCV cannot open this video".into(),
        });
    }
    let mut frames = Vec::new();
    let mut frame = Mat::default();
    let mut gray = Mat::default();
    while capture.read(&mut frame).map_err(cv_err("VideoCapture::read"))? {
        if frame.empty() {
            break;
        }
        imgproc::cvt_color_def(&frame, &mut gray, imgproc::COLOR_BGR2GRAY).map_err(cv_err("cvtColor"))?;
        let (w, h) = (gray.cols() as u32, gray.rows() as u32);
        let bytes = gray.data_bytes().map_err(cv_err("Mat::data_bytes"))?.to_vec();
        let image = GrayImage::from_raw(w, h, bytes).ok_or_else(|| CalibError::Read {
            file: path.to_path_buf(),
            message: "a frame's size does not match its data".into(),
        })?;
        frames.push(image);
    }
    Ok(frames)
}
