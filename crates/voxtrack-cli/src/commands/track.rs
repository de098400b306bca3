//! `voxtrack track DATASET --out DIR [--resolution R] [--no-predict] [--every K] [--save-hull]
//! [--save-masks] [--formats …] [--model MODEL [--hmm-control]]`.
//!
//! DATASET is a dataset directory, a `dataset.toml` manifest or a directory holding one
//! (`voxtrack_capture::open`). Every output is written as the run goes, so a run stopped
//! anywhere (Ctrl-C, a crash, `kill -9`) leaves valid files up to the last completed frame:
//! - `DIR/track.json` (`voxtrack eval --track DIR` reads it), `DIR/joints.csv`,
//!   `DIR/track.trc` (OpenSim), `DIR/track.c3d`, `DIR/track.bvh` (Blender): see
//!   `voxtrack_export` for axes and units;
//! - with `--model MODEL` (from `voxtrack learn`), the movement recognizer's online label of
//!   every frame: a `"label"` field in track.json's frames and a last `label` column in
//!   joints.csv (`--hmm-control`: its predicted pose is also the filter's control input);
//! - with `--save-hull`, `DIR/hull/NNNNNN.ply` (the person's hull as a marching-tetrahedra
//!   mesh, world metres), and with `--save-masks`, `DIR/masks/<camera>/NNNNNN.png` (the
//!   silhouettes at the camera's image size); each written to a temporary name and renamed;
//! - with `--overlay FILE.png`, one frame set's views with the hull's reprojection, the
//!   silhouettes' outlines and the tracked skeleton (`voxtrack::overlay::hull_skeleton_overlay`).
//!
//! Ctrl-C stops after the current frame and prints the summary (a second Ctrl-C exits at
//! once; the files are still valid). A progress bar (indicatif) shows on a terminal; the run
//! ends with a per-stage timing table.

use anyhow::Context;
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;
use voxtrack::core::{FrameSet, Mask};
use voxtrack::hull::{Mesh, VoxelGrid};
use voxtrack::{TrackState, Tracker, TrackerConfig};
use voxtrack_capture::{Dataset, PlatesOrigin, WorkspaceOrigin};
use voxtrack_export::{ExportFrame, MotionOutputs, OutputConfig, TRACK_JSON};

/// Exit status after Ctrl-C (128 + SIGINT), as shells report an interrupted command.
const INTERRUPTED_EXIT_CODE: i32 = 130;
/// Without a terminal, one progress line per this fraction of the run.
const PLAIN_PROGRESS_STEP: f64 = 0.1;

/// A motion file format of `--formats`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// `track.json` (always written: `voxtrack eval` reads it).
    Json,
    /// `joints.csv`.
    Csv,
    /// `track.trc` (OpenSim).
    Trc,
    /// `track.c3d`.
    C3d,
    /// `track.bvh` (Blender).
    Bvh,
}

/// Arguments of `voxtrack track`.
#[derive(Debug, Args)]
pub struct TrackArgs {
    /// Dataset directory, `dataset.toml` manifest, or a directory holding one.
    dataset: PathBuf,
    /// Output directory (track.json, joints.csv, track.trc, track.c3d, track.bvh).
    #[arg(long)]
    out: PathBuf,
    /// Voxels per axis over the workspace.
    #[arg(long, default_value_t = 128)]
    resolution: usize,
    /// Switch motion prediction off.
    #[arg(long)]
    no_predict: bool,
    /// Track every K-th frame only.
    #[arg(long, default_value_t = 1)]
    every: usize,
    /// Track at most this many frame sets.
    #[arg(long)]
    frames: Option<usize>,
    /// Use the dataset's given silhouettes instead of background subtraction (the default for
    /// a manifest with `masks` and no `background`).
    #[arg(long)]
    given_masks: bool,
    /// Frame rate (default: the dataset's; synthetic: truth.json's, else 30).
    #[arg(long)]
    fps: Option<f64>,
    /// Motion files to write (track.json is always written).
    #[arg(long, value_enum, value_delimiter = ',', default_value = "json,csv,trc,c3d,bvh")]
    formats: Vec<Format>,
    /// Also write the hull of every tracked frame set: OUT/hull/NNNNNN.ply.
    #[arg(long)]
    save_hull: bool,
    /// Also write the silhouettes: OUT/masks/<camera name>/NNNNNN.png.
    #[arg(long)]
    save_masks: bool,
    /// No progress bar or progress lines.
    #[arg(long)]
    no_progress: bool,
    /// Record the live view (cameras, images, masks, voxels, fitted and predicted skeletons,
    /// hands and head, timings) to this .rrd file; open it with `rerun FILE.rrd`. Needs the
    /// cargo feature `rerun`.
    #[arg(long, value_name = "FILE.rrd")]
    rerun: Option<PathBuf>,
    /// Stream the live view to a rerun viewer (the one listening, else spawns `rerun`). Needs
    /// the cargo feature `rerun`.
    #[arg(long, conflicts_with = "rerun")]
    rerun_viewer: bool,
    /// Write a PNG of one frame set: every view cropped around the person, the hull's
    /// reprojection tinted green, the silhouette's outline in yellow and the tracked skeleton
    /// (red left side, magenta right side and trunk).
    #[arg(long, value_name = "FILE.png")]
    overlay: Option<PathBuf>,
    /// The frame drawn by `--overlay` (the first tracked one at or after it).
    #[arg(long, default_value_t = 0)]
    overlay_frame: usize,
    /// Movement model (`voxtrack learn`): recognize the movement online from the tracked
    /// poses; every frame of track.json gets a `"label"` and joints.csv a last `label` column.
    #[arg(long, value_name = "MODEL")]
    model: Option<PathBuf>,
    /// With --model: the model's predicted pose is the motion filter's control input.
    #[arg(long, requires = "model")]
    hmm_control: bool,
}

/// What one frame's outputs see (the place a rerun logger hooks in, too).
pub struct FrameView<'a> {
    /// Frame number in the sequence.
    pub index: usize,
    /// The images (empty with `--given-masks`).
    pub frames: &'a FrameSet,
    /// The silhouettes the tracker used.
    pub masks: &'a [Mask],
    /// The tracker after this frame (model, pose, hull).
    pub tracker: &'a Tracker,
    /// The tracker's output for this frame.
    pub state: &'a TrackState,
    /// The movement recognizer's online label after this frame (with `--model`).
    pub label: Option<&'a str>,
}

/// One kind of per-frame output.
trait FrameSink {
    /// Timing-table name.
    fn stage(&self) -> &'static str;
    /// Writes this frame's output.
    fn frame(&mut self, view: &FrameView) -> anyhow::Result<()>;
    /// Completes the output after the last frame (or an interruption).
    fn finish(&mut self) -> anyhow::Result<()> {
        Ok(())
    }
}

/// `--rerun FILE.rrd` / `--rerun-viewer`: the live view (voxtrack-viz).
#[cfg(feature = "rerun")]
struct RerunSink {
    recorder: voxtrack_viz::Recorder,
}

#[cfg(feature = "rerun")]
impl RerunSink {
    /// Opens the recording or the viewer and logs what does not change: cameras, workspace.
    fn open(
        args: &TrackArgs,
        rig: &voxtrack::camera::CameraRig,
        grid: &VoxelGrid,
    ) -> anyhow::Result<Option<Self>> {
        let mut recorder = match (&args.rerun, args.rerun_viewer) {
            (Some(path), _) => voxtrack_viz::Recorder::to_file(path)?,
            (None, true) => voxtrack_viz::Recorder::viewer()?,
            (None, false) => return Ok(None),
        };
        recorder.log_rig(rig)?;
        let (lo, hi) = (grid.min_m(), grid.max_m());
        recorder.log_workspace([lo.x, lo.y, lo.z], [hi.x, hi.y, hi.z])?;
        Ok(Some(Self { recorder }))
    }
}

#[cfg(feature = "rerun")]
impl FrameSink for RerunSink {
    fn stage(&self) -> &'static str {
        "live view (rerun)"
    }

    fn frame(&mut self, view: &FrameView) -> anyhow::Result<()> {
        let data = voxtrack_viz::StepData::from_tracker(
            view.tracker,
            view.frames,
            view.state,
            self.recorder.options(),
        );
        let predicted = view
            .state
            .predicted_pose
            .as_deref()
            .and_then(|q| voxtrack_viz::joints_from_pose(view.tracker, q));
        let log = voxtrack_viz::FrameLog {
            masks: view.masks,
            predicted_joints: predicted.as_ref(),
            ..data.frame_log()
        };
        self.recorder.log_frame(&log)?;
        Ok(())
    }

    fn finish(&mut self) -> anyhow::Result<()> {
        self.recorder.flush()?;
        Ok(())
    }
}

/// `--overlay FILE.png`: the hull and the skeleton over the views of one frame set.
struct OverlaySink {
    path: PathBuf,
    frame: usize,
    written: bool,
    rig: voxtrack::camera::CameraRig,
    grid: VoxelGrid,
}

impl OverlaySink {
    /// Whether frame `index` is the one to draw.
    fn wants(&self, index: usize) -> bool {
        !self.written && index >= self.frame
    }
}

impl FrameSink for OverlaySink {
    fn stage(&self) -> &'static str {
        "overlay (PNG)"
    }

    fn frame(&mut self, view: &FrameView) -> anyhow::Result<()> {
        if !self.wants(view.index) {
            return Ok(());
        }
        let sheet = voxtrack::overlay::hull_skeleton_overlay(
            &view.frames.images,
            view.masks,
            &self.rig,
            &self.grid,
            view.tracker.hull(),
            view.state.joints.as_ref(),
            &voxtrack::overlay::HullOverlayConfig::default(),
        );
        if let Some(dir) = self.path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
        voxtrack::overlay::write_png(&sheet, &self.path)
            .with_context(|| format!("writing {}", self.path.display()))?;
        eprintln!(
            "wrote {} (frame {}, {})",
            self.path.display(),
            view.index,
            if view.state.lost { "lost: hull only" } else { "tracked" }
        );
        self.written = true;
        Ok(())
    }
}

/// The motion files (voxtrack-export).
struct MotionSink {
    outputs: MotionOutputs,
    tracker_ms: f64,
    tracked: usize,
}

impl FrameSink for MotionSink {
    fn stage(&self) -> &'static str {
        "write motion files"
    }

    fn frame(&mut self, view: &FrameView) -> anyhow::Result<()> {
        let state = view.state;
        let frame = ExportFrame {
            index: view.index,
            time_s: view.frames.timestamp.secs,
            lost: state.lost,
            joints: state.joints,
        };
        let pose = match (view.tracker.skeleton(), &state.pose) {
            (Some(skeleton), Some(q)) if !state.lost => Some((skeleton, q.as_slice())),
            _ => None,
        };
        self.outputs.write_labelled_frame(&frame, pose, view.label)?;
        self.tracker_ms += state.timings.total_ms();
        self.tracked += 1;
        self.outputs.set_tracker_fps(Some(1000.0 * self.tracked as f64 / self.tracker_ms.max(1e-9)))?;
        Ok(())
    }
}

/// `--save-hull`: the person's component as a PLY mesh.
struct HullSink {
    dir: PathBuf,
    grid: VoxelGrid,
}

impl FrameSink for HullSink {
    fn stage(&self) -> &'static str {
        "save hull (PLY)"
    }

    fn frame(&mut self, view: &FrameView) -> anyhow::Result<()> {
        let mesh = Mesh::from_occupancy(&self.grid, view.tracker.hull());
        write_atomically(&self.dir.join(format!("{:06}.ply", view.index)), |tmp| {
            std::fs::write(tmp, mesh.to_ply_bytes()).map_err(anyhow::Error::from)
        })
    }
}

/// `--save-masks`: one PNG per camera.
struct MaskSink {
    dirs: Vec<PathBuf>,
}

impl FrameSink for MaskSink {
    fn stage(&self) -> &'static str {
        "save masks (PNG)"
    }

    fn frame(&mut self, view: &FrameView) -> anyhow::Result<()> {
        for (mask, dir) in view.masks.iter().zip(&self.dirs) {
            let mut bytes = vec![0u8; mask.width() * mask.height()];
            for y in 0..mask.height() {
                for x in 0..mask.width() {
                    if mask.get(x, y) {
                        bytes[y * mask.width() + x] = u8::MAX;
                    }
                }
            }
            write_atomically(&dir.join(format!("{:06}.png", view.index)), |tmp| {
                image::save_buffer_with_format(
                    tmp,
                    &bytes,
                    mask.width() as u32,
                    mask.height() as u32,
                    image::ColorType::L8,
                    image::ImageFormat::Png,
                )
                .map_err(anyhow::Error::from)
            })?;
        }
        Ok(())
    }
}

/// Writes through `write` to a hidden temporary name beside `path`, then renames, so a
/// killed run never leaves a half-written file under the final name.
fn write_atomically(path: &Path, write: impl FnOnce(&Path) -> anyhow::Result<()>) -> anyhow::Result<()> {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.part"));
    write(&tmp).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("renaming {} to {}", tmp.display(), path.display()))
}

/// Feeds the frame's tracked pose to the movement recognizer (`--model`); its online label.
fn observe(
    online: &mut Option<voxtrack::recognition::OnlineMotion>,
    state: &TrackState,
    clock: &mut StageClock,
) -> Option<String> {
    let online = online.as_mut()?;
    let t = Instant::now();
    let joints = if state.lost { None } else { state.joints.as_ref() };
    let label = online.observe(state.index, joints).map(String::from);
    clock.add("movement recognition", ms_since(t));
    label
}

/// Per-stage milliseconds, accumulated over the run.
#[derive(Debug, Default)]
struct StageClock {
    rows: Vec<(&'static str, Vec<f64>)>,
}

impl StageClock {
    fn add(&mut self, stage: &'static str, ms: f64) {
        match self.rows.iter_mut().find(|(s, _)| *s == stage) {
            Some((_, v)) => v.push(ms),
            None => self.rows.push((stage, vec![ms])),
        }
    }

    /// The table: stage, frames, total, mean, max, share of the sum.
    fn table(&self, wall_s: f64) -> String {
        let sum_ms: f64 = self.rows.iter().map(|(_, v)| v.iter().sum::<f64>()).sum();
        let mut out = format!(
            "{:<22} {:>7} {:>10} {:>10} {:>10} {:>7}\n",
            "stage", "frames", "total s", "mean ms", "max ms", "share"
        );
        for (stage, v) in &self.rows {
            let total: f64 = v.iter().sum();
            let max = v.iter().copied().fold(0.0, f64::max);
            out.push_str(&format!(
                "{:<22} {:>7} {:>10.2} {:>10.2} {:>10.2} {:>6.1}%\n",
                stage,
                v.len(),
                total / 1e3,
                total / v.len().max(1) as f64,
                max,
                100.0 * total / sum_ms.max(1e-9)
            ));
        }
        out.push_str(&format!("{:<22} {:>7} {:>10.2}  (wall clock)\n", "all", "", wall_s));
        out
    }
}

/// Sets up Ctrl-C: the first sets the flag (stop after this frame), a second exits at once.
fn interrupt_flag() -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    let seen = Arc::clone(&flag);
    let installed = ctrlc::set_handler(move || {
        if seen.swap(true, Ordering::SeqCst) {
            eprintln!("\nsecond Ctrl-C: exiting now (files are valid up to the last completed frame)");
            std::process::exit(INTERRUPTED_EXIT_CODE);
        }
    });
    if let Err(e) = installed {
        eprintln!("warning: Ctrl-C handler not installed ({e}); Ctrl-C ends the run at once");
    }
    flag
}

fn progress_bar(len: usize, enabled: bool) -> ProgressBar {
    if !enabled || !std::io::stderr().is_terminal() {
        return ProgressBar::with_draw_target(Some(len as u64), ProgressDrawTarget::hidden());
    }
    let bar = ProgressBar::new(len as u64);
    let style = ProgressStyle::with_template(
        "{elapsed_precise} [{bar:32.cyan/blue}] {pos}/{len} frames  {per_sec}  eta {eta}  {msg}",
    )
    .map(|s| s.progress_chars("=> "));
    if let Ok(style) = style {
        bar.set_style(style);
    }
    bar
}

/// The tracker configuration for the dataset: its workspace box when it has its own.
fn tracker_config(args: &TrackArgs, dataset: &dyn Dataset) -> anyhow::Result<TrackerConfig> {
    let mut config = TrackerConfig::with_resolution(args.resolution)?;
    let workspace = dataset.workspace();
    if workspace.origin != WorkspaceOrigin::Default {
        config.grid = VoxelGrid::new(workspace.min_m, workspace.max_m, [args.resolution; 3])
            .with_context(|| format!("workspace {:?} .. {:?}", workspace.min_m, workspace.max_m))?;
        let voxel = config.grid.voxel_size_m();
        config.fit.surface_offset_m = 0.5 * voxel.x.min(voxel.y).min(voxel.z);
    }
    config.predict = !args.no_predict;
    Ok(config)
}

/// Runs `voxtrack track`.
pub fn run(args: &TrackArgs) -> anyhow::Result<()> {
    anyhow::ensure!(args.every >= 1, "--every must be at least 1");
    anyhow::ensure!(
        (16..=512).contains(&args.resolution),
        "--resolution must be 16–512, got {}",
        args.resolution
    );
    #[cfg(not(feature = "rerun"))]
    anyhow::ensure!(
        args.rerun.is_none() && !args.rerun_viewer,
        "--rerun / --rerun-viewer: this voxtrack was built without the cargo feature `rerun` \
         (cargo build --release -p voxtrack-cli --features rerun)"
    );
    let mut dataset = voxtrack_capture::open(&args.dataset, args.fps)
        .with_context(|| format!("opening {}", args.dataset.display()))?;
    let rig = dataset.rig().clone();
    let config = tracker_config(args, dataset.as_ref())?;
    let grid = config.grid;
    let mut tracker = Tracker::new(&rig, config)?;
    let mut online = match &args.model {
        Some(path) => {
            let model = voxtrack_motion::MotionModelSet::load(path)
                .with_context(|| format!("reading {}", path.display()))?;
            let config =
                voxtrack::recognition::RecognitionConfig { control: args.hmm_control, ..Default::default() };
            Some(voxtrack::recognition::OnlineMotion::new(&model, dataset.fps(), args.every, config)?)
        }
        None => None,
    };
    // A manifest that gives silhouettes and no background (dancer-8view) is tracked from its
    // silhouettes; a synthetic directory's masks/ are ground truth and used only on request.
    let given_masks = args.given_masks
        || (dataset.has_masks() && dataset.plates_origin() == PlatesOrigin::None && dataset.path().is_file());
    if given_masks && !args.given_masks {
        eprintln!("the manifest gives silhouettes and no background: tracking from its silhouettes");
    }
    if given_masks {
        anyhow::ensure!(
            dataset.has_masks(),
            "{}: --given-masks, but no masks for every camera",
            args.dataset.display()
        );
    } else if let Some(plates) = dataset.plates()? {
        tracker.learn_background(&plates)?;
    } else {
        eprintln!("no background plates: the background model learns from the first frames");
    }

    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let has = |f: Format| args.formats.contains(&f);
    let output_config = OutputConfig {
        fps: dataset.fps(),
        frame_step: args.every,
        source: Some(args.dataset.display().to_string()),
        json: true,
        csv: has(Format::Csv),
        trc: has(Format::Trc),
        c3d: has(Format::C3d),
        bvh: has(Format::Bvh),
    };
    let mut motion = MotionSink {
        outputs: MotionOutputs::create_with_labels(&args.out, &output_config, args.model.is_some())?,
        tracker_ms: 0.0,
        tracked: 0,
    };
    let mut sinks: Vec<Box<dyn FrameSink>> = Vec::new();
    if args.save_hull {
        let dir = args.out.join("hull");
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        sinks.push(Box::new(HullSink { dir, grid }));
    }
    if args.save_masks {
        let mut dirs = Vec::new();
        for camera in &rig.cameras {
            let dir = args.out.join("masks").join(&camera.name);
            std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
            dirs.push(dir);
        }
        sinks.push(Box::new(MaskSink { dirs }));
    }
    // With given masks the images are read only for the overlay's frame.
    let mut overlay_frame = args.overlay.as_ref().map(|_| args.overlay_frame);
    if let Some(path) = &args.overlay {
        sinks.push(Box::new(OverlaySink {
            path: path.clone(),
            frame: args.overlay_frame,
            written: false,
            rig: rig.clone(),
            grid,
        }));
    }
    #[cfg(feature = "rerun")]
    if let Some(sink) = RerunSink::open(args, &rig, &grid)? {
        sinks.push(Box::new(sink));
    }

    let count = dataset.frame_count();
    let indices: Vec<usize> =
        (0..count).step_by(args.every).take(args.frames.unwrap_or(usize::MAX)).collect();
    let bar = progress_bar(indices.len(), !args.no_progress);
    let plain_progress = !args.no_progress && !std::io::stderr().is_terminal();
    let plain_step = ((indices.len() as f64 * PLAIN_PROGRESS_STEP).ceil() as usize).max(1);
    let interrupted = interrupt_flag();
    let mut clock = StageClock::default();
    let mut frames = FrameSet { index: 0, timestamp: Default::default(), images: Vec::new() };
    let mut lost = 0usize;
    let mut done = 0usize;
    let started = Instant::now();
    for &index in &indices {
        let t = Instant::now();
        let state = if given_masks {
            let masks =
                dataset.masks(index)?.with_context(|| format!("frame {index}: no masks for every camera"))?;
            if overlay_frame.is_some_and(|f| index >= f) {
                dataset.read_into(index, &mut frames).with_context(|| format!("reading frame {index}"))?;
                overlay_frame = None;
            } else {
                frames.images.clear();
            }
            frames.index = index;
            frames.timestamp = voxtrack::core::Timestamp { secs: index as f64 / dataset.fps() };
            clock.add("read masks", ms_since(t));
            let state = tracker.step_masks(index, frames.timestamp, &masks)?;
            add_tracker_stages(&mut clock, &state);
            let label = observe(&mut online, &state, &mut clock);
            let view = FrameView {
                index,
                frames: &frames,
                masks: &masks,
                tracker: &tracker,
                state: &state,
                label: label.as_deref(),
            };
            run_sinks(&mut motion, &mut sinks, &view, &mut clock)?;
            state
        } else {
            dataset.read_into(index, &mut frames).with_context(|| format!("reading frame {index}"))?;
            clock.add("read frames", ms_since(t));
            let state = tracker.step(&frames)?;
            add_tracker_stages(&mut clock, &state);
            let label = observe(&mut online, &state, &mut clock);
            let view = FrameView {
                index,
                frames: &frames,
                masks: tracker.masks(),
                tracker: &tracker,
                state: &state,
                label: label.as_deref(),
            };
            run_sinks(&mut motion, &mut sinks, &view, &mut clock)?;
            state
        };
        if let Some(online) = &online {
            let t = Instant::now();
            tracker.set_control(online.control(&tracker));
            clock.add("movement control", ms_since(t));
        }
        done += 1;
        lost += usize::from(state.lost);
        bar.inc(1);
        bar.set_message(format!("lost {lost}"));
        if plain_progress && (done.is_multiple_of(plain_step) || done == indices.len()) {
            eprintln!("tracked {done}/{} frames ({lost} lost)", indices.len());
        }
        if interrupted.load(Ordering::SeqCst) {
            break;
        }
    }
    bar.finish_and_clear();
    for sink in &mut sinks {
        sink.finish()?;
    }
    let wall_s = started.elapsed().as_secs_f64();

    let was_interrupted = interrupted.load(Ordering::SeqCst) && done < indices.len();
    if was_interrupted {
        println!(
            "interrupted by Ctrl-C after {done} of {} frames; every file is complete up to there",
            indices.len()
        );
    }
    let summary = motion.outputs.summary();
    let tracker_fps = 1000.0 * motion.tracked as f64 / motion.tracker_ms.max(1e-9);
    println!(
        "wrote {}: {done} frames, {lost} lost, tracker {tracker_fps:.1} fps",
        args.out.join(TRACK_JSON).display()
    );
    for (path, frames) in summary.files.iter().skip(1) {
        println!("wrote {}: {frames} frames", path.display());
    }
    if let Some(e) = summary.bvh_max_error_m {
        println!(
            "BVH: model pose {} (max canonical-joint error {:.3} mm, {} frames retargeted)",
            if summary.bvh_retargeted_frames == 0 {
                "written exactly"
            } else {
                "retargeted by IK where the model changed"
            },
            e * 1e3,
            summary.bvh_retargeted_frames
        );
    }
    if args.save_hull {
        println!("wrote {}/NNNNNN.ply: {done} hulls", args.out.join("hull").display());
    }
    if args.save_masks {
        println!(
            "wrote {}/<camera>/NNNNNN.png: {done} × {} masks",
            args.out.join("masks").display(),
            rig.len()
        );
    }
    for w in &summary.warnings {
        eprintln!("warning: {w}");
    }
    print!("{}", clock.table(wall_s));
    if was_interrupted {
        std::process::exit(INTERRUPTED_EXIT_CODE);
    }
    Ok(())
}

fn ms_since(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// The tracker's own stage timings of one frame.
fn add_tracker_stages(clock: &mut StageClock, state: &TrackState) {
    let t = &state.timings;
    clock.add("silhouettes", t.silhouette_ms);
    clock.add("hull", t.hull_ms);
    clock.add("fit", t.fit_ms);
    // Whatever else the tracker's total counts (filtering, features), 0 when nothing.
    clock.add("tracker (other)", (t.total_ms() - (t.silhouette_ms + t.hull_ms + t.fit_ms)).max(0.0));
}

/// The one per-frame call site of every output.
fn run_sinks(
    motion: &mut MotionSink,
    sinks: &mut [Box<dyn FrameSink>],
    view: &FrameView,
    clock: &mut StageClock,
) -> anyhow::Result<()> {
    let t = Instant::now();
    motion.frame(view)?;
    clock.add(motion.stage(), ms_since(t));
    for sink in sinks.iter_mut() {
        let t = Instant::now();
        sink.frame(view)?;
        clock.add(sink.stage(), ms_since(t));
    }
    Ok(())
}
