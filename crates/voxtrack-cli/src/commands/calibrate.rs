//! `voxtrack calibrate intrinsics|extrinsics …`: camera calibration from checkerboards.
//!
//! - `intrinsics --board 8x6 --square 0.115 IMAGES_OR_FOLDERS_OR_VIDEOS... --out cam1.toml`:
//!   detect the board (inner corners), calibrate (Zhang + Levenberg–Marquardt, OpenCV's
//!   distortion), reject bad views, write a one-camera `calibration.toml` (camera at the
//!   origin). `--json` prints the figures.
//! - `extrinsics --board 8x6 --square 0.115 --intrinsics cam1.toml … --view cam1=VIDEO_OR_IMAGE
//!   … --out calibration.toml`: each camera's pose in the board's world (origin at a board
//!   corner, z up, metres), refined jointly; `--turn CAM` or `--reference FILE` settle which
//!   corner of a symmetric board each camera takes as the origin.

use std::path::PathBuf;

use anyhow::{Context, bail};
use clap::{Args, Subcommand};
use voxtrack_calib::{
    Board, CameraObservations, Detections, Detector, DetectorConfig, ExtrinsicsConfig, IntrinsicsConfig,
    calibrate_extrinsics, calibrate_intrinsics, detect_all, read_inputs,
};
use voxtrack_camera::{CameraRig, ImportOptions, UpAxis, convert_world_up, load_many, write_rig};

/// Arguments of `voxtrack calibrate`.
#[derive(Debug, Args)]
pub struct CalibrateArgs {
    #[command(subcommand)]
    command: CalibrateCommand,
}

#[derive(Debug, Subcommand)]
enum CalibrateCommand {
    /// One camera's intrinsics and distortion from views of a checkerboard.
    Intrinsics(IntrinsicsArgs),
    /// Every camera's pose from a checkerboard that defines the world.
    Extrinsics(ExtrinsicsArgs),
}

/// The board and detector options both subcommands share.
#[derive(Debug, Args)]
struct BoardArgs {
    /// Inner corners, COLSxROWS (8x6 for a board of 9×7 squares).
    #[arg(long)]
    board: String,
    /// Square side, metres.
    #[arg(long)]
    square: f64,
    /// Checkerboard detector: `ours` (pure Rust), or with feature `opencv` also `opencv` and
    /// `both` (ours, then OpenCV's where ours finds nothing).
    #[arg(long, default_value = "ours")]
    detector: String,
    /// Use every K-th frame of a video.
    #[arg(long, default_value_t = 1)]
    every: usize,
    /// Print the result as JSON on stdout.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
struct IntrinsicsArgs {
    #[command(flatten)]
    common: BoardArgs,
    /// Image files, folders of images, or videos.
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
    /// The calibration.toml to write (one camera at the world origin).
    #[arg(long)]
    out: PathBuf,
    /// The camera's name in the file.
    #[arg(long, default_value = "cam0")]
    name: String,
    /// Keep k3 at zero.
    #[arg(long)]
    fix_k3: bool,
    /// A view may miss corners (washed out by glare) if it keeps this fraction of them and
    /// its grid spans the whole board; 1 takes complete boards only.
    #[arg(long, default_value_t = DEFAULT_INTRINSICS_MIN_CORNERS)]
    min_corners: f64,
}

/// Default `--min-corners` of `calibrate intrinsics`: half the board.
const DEFAULT_INTRINSICS_MIN_CORNERS: f64 = 0.5;

#[derive(Debug, Args)]
struct ExtrinsicsArgs {
    #[command(flatten)]
    common: BoardArgs,
    /// Calibration files with the cameras' intrinsics (any format `voxtrack` reads; poses are
    /// ignored), cameras matched by name.
    #[arg(long = "intrinsics", required = true)]
    intrinsics: Vec<PathBuf>,
    /// `CAMERA=PATH`: an image, folder or video in which CAMERA sees the board (repeat for
    /// every camera, or several times for one).
    #[arg(long = "view", required = true)]
    views: Vec<String>,
    /// The calibration.toml to write.
    #[arg(long)]
    out: PathBuf,
    /// Cameras whose board origin is turned to the opposite corner (a board with both counts
    /// even or both odd looks the same turned by 180°).
    #[arg(long = "turn")]
    turn: Vec<String>,
    /// A rough earlier calibration (any format; several files allowed) used only to pick, per
    /// camera, which corner of the board is the origin.
    #[arg(long = "reference")]
    reference: Vec<PathBuf>,
    /// Which axis of the reference's world points up (`-z` for the utrecht config.xml files).
    #[arg(long, default_value = "z")]
    reference_up: String,
    /// The board moves and the cameras are synchronized: frame i of every camera sees the
    /// same board pose (default: one static board).
    #[arg(long)]
    moving: bool,
}

/// Runs `voxtrack calibrate`.
pub fn run(args: &CalibrateArgs) -> anyhow::Result<()> {
    match &args.command {
        CalibrateCommand::Intrinsics(a) => intrinsics(a),
        CalibrateCommand::Extrinsics(a) => extrinsics(a),
    }
}

fn board_of(args: &BoardArgs) -> anyhow::Result<Board> {
    Ok(Board::parse(&args.board, args.square)?)
}

fn detector_of(name: &str) -> anyhow::Result<Detector> {
    match name {
        "ours" => Ok(Detector::Ours),
        #[cfg(feature = "opencv")]
        "opencv" => Ok(Detector::OpenCv),
        #[cfg(feature = "opencv")]
        "both" => Ok(Detector::OursThenOpenCv),
        #[cfg(not(feature = "opencv"))]
        "opencv" | "both" => bail!("--detector {name} needs voxtrack built with --features opencv"),
        other => bail!("--detector must be ours, opencv or both; got {other:?}"),
    }
}

fn detect(
    common: &BoardArgs,
    board: &Board,
    inputs: &[PathBuf],
    min_corner_fraction: f64,
) -> anyhow::Result<Detections> {
    if !(min_corner_fraction > 0.0 && min_corner_fraction <= 1.0) {
        bail!("--min-corners must be a fraction in (0, 1]; got {min_corner_fraction}");
    }
    let frames = read_inputs(inputs, common.every)?;
    let config = DetectorConfig { min_corner_fraction, ..DetectorConfig::default() };
    let detections = detect_all(&frames, board, detector_of(&common.detector)?, &config)?;
    let partial = detections.views.iter().filter(|v| !v.is_complete(board)).count();
    eprintln!(
        "board {}x{} found in {} of {} frames ({partial} with corners hidden)",
        board.cols,
        board.rows,
        detections.views.len(),
        detections.total()
    );
    Ok(detections)
}

fn no_board_hint(board: &Board) -> String {
    format!(
        ": check --board (inner corners: {}x{} means a board of {}x{} squares) and that the images show the whole board",
        board.cols,
        board.rows,
        board.cols + 1,
        board.rows + 1
    )
}

fn intrinsics(args: &IntrinsicsArgs) -> anyhow::Result<()> {
    let board = board_of(&args.common)?;
    let detections = detect(&args.common, &board, &args.inputs, args.min_corners)?;
    if detections.views.is_empty() {
        return Err(voxtrack_calib::CalibError::TooFewViews {
            context: "intrinsics".into(),
            cols: board.cols,
            rows: board.rows,
            found: 0,
            total: detections.total(),
            needed: voxtrack_calib::DEFAULT_MIN_VIEWS,
            hint: no_board_hint(&board),
        }
        .into());
    }
    let config = IntrinsicsConfig { fix_k3: args.fix_k3, ..IntrinsicsConfig::default() };
    let calib =
        calibrate_intrinsics(&board, &detections.views, detections.width_px, detections.height_px, &config)?;
    let rig = CameraRig::new(vec![calib.camera(&args.name)]);
    write_rig(&args.out, &rig).with_context(|| format!("writing {}", args.out.display()))?;
    let k = calib.intrinsics;
    if args.common.json {
        let json = serde_json::json!({
            "rms_px": calib.rms_px,
            "fx": k.fx_px,
            "fy": k.fy_px,
            "cx": k.cx_px,
            "cy": k.cy_px,
            "distortion": calib.distortion.as_array(),
            "views_used": calib.views_used(),
            "views_rejected": calib.views_rejected(),
            "frames": detections.total(),
            "frames_with_board": detections.views.len(),
            "frames_with_partial_board": detections.views.iter().filter(|v| !v.is_complete(&board)).count(),
            "width_px": calib.width_px,
            "height_px": calib.height_px,
            "views": calib.views,
        });
        println!("{}", serde_json::to_string_pretty(&json)?);
    } else {
        println!(
            "{}: rms {:.3} px over {} views ({} rejected); fx {:.2} fy {:.2} cx {:.2} cy {:.2} px; distortion {:?}",
            args.name,
            calib.rms_px,
            calib.views_used(),
            calib.views_rejected(),
            k.fx_px,
            k.fy_px,
            k.cx_px,
            k.cy_px,
            calib.distortion.as_array()
        );
        for v in calib.views.iter().filter(|v| v.rejected) {
            println!("  rejected {} (rms {:.2} px)", v.name, v.rms_px);
        }
        println!("wrote {}", args.out.display());
    }
    Ok(())
}

fn extrinsics(args: &ExtrinsicsArgs) -> anyhow::Result<()> {
    let board = board_of(&args.common)?;
    let intrinsics = load_many(&args.intrinsics, &ImportOptions::default())?;
    // Views in the order given, grouped by camera in the order cameras first appear.
    let mut per_camera: Vec<(String, Vec<PathBuf>)> = Vec::new();
    for spec in &args.views {
        let Some((name, path)) = spec.split_once('=') else {
            bail!("--view must be CAMERA=PATH; got {spec:?}");
        };
        match per_camera.iter_mut().find(|(n, _)| n == name) {
            Some((_, paths)) => paths.push(PathBuf::from(path)),
            None => per_camera.push((name.to_string(), vec![PathBuf::from(path)])),
        }
    }
    for name in &args.turn {
        if !per_camera.iter().any(|(n, _)| n == name) {
            bail!("--turn {name}: no --view for a camera of that name");
        }
    }
    let mut inputs = Vec::new();
    for (name, paths) in &per_camera {
        let Some((_, camera)) = intrinsics.find(name) else {
            let known: Vec<&str> = intrinsics.cameras.iter().map(|c| c.name.as_str()).collect();
            bail!("camera {name}: not in the --intrinsics files (they hold {known:?})");
        };
        // Extrinsics take complete boards only.
        let detections =
            detect(&args.common, &board, paths, 1.0).with_context(|| format!("camera {name}"))?;
        if (detections.width_px, detections.height_px) != (camera.width, camera.height) {
            bail!(
                "camera {name}: frames are {}x{} but its intrinsics are for {}x{}",
                detections.width_px,
                detections.height_px,
                camera.width,
                camera.height
            );
        }
        if detections.views.is_empty() {
            return Err(voxtrack_calib::CalibError::TooFewViews {
                context: format!("extrinsics, camera {name}"),
                cols: board.cols,
                rows: board.rows,
                found: 0,
                total: detections.total(),
                needed: 1,
                hint: no_board_hint(&board),
            }
            .into());
        }
        let frame_of = |view_name: &str| -> usize {
            view_name.rsplit_once('#').and_then(|(_, i)| i.parse().ok()).unwrap_or(0)
        };
        let views = detections
            .views
            .into_iter()
            .map(|v| (if args.moving { frame_of(&v.name) } else { 0 }, v))
            .collect();
        inputs.push(CameraObservations {
            camera: camera.clone(),
            views,
            turn_board: args.turn.contains(name),
        });
    }
    let reference = if args.reference.is_empty() {
        None
    } else {
        let up: UpAxis =
            args.reference_up.parse().map_err(|e: String| anyhow::anyhow!("--reference-up: {e}"))?;
        Some(convert_world_up(&load_many(&args.reference, &ImportOptions::default())?, up))
    };
    let result = calibrate_extrinsics(&board, &inputs, &ExtrinsicsConfig { reference })?;
    write_rig(&args.out, &result.rig).with_context(|| format!("writing {}", args.out.display()))?;
    if args.common.json {
        let json = serde_json::json!({ "rms_px": result.rms_px, "cameras": result.cameras });
        println!("{}", serde_json::to_string_pretty(&json)?);
    } else {
        println!("rms {:.3} px", result.rms_px);
        for c in &result.cameras {
            println!(
                "{}: {} views, rms {:.3} px, centre ({:.3}, {:.3}, {:.3}) m{}",
                c.name,
                c.views,
                c.rms_px,
                c.centre_m[0],
                c.centre_m[1],
                c.centre_m[2],
                if c.turned { ", board turned" } else { "" }
            );
        }
        println!("wrote {}", args.out.display());
    }
    Ok(())
}
