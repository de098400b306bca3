//! Robustness harness (issue #11 items 3–5): camera failures, a subject who leaves the
//! workspace and comes back, and a long in-memory stream.
//!
//! Everything is rendered in memory by `voxtrack-synth` and tracked through the whole
//! pipeline ([`Tracker::step`]: background subtraction → camera health → hull → fit), then
//! compared with the renderer's truth. The examples `robustness` and `long_run` print the
//! figures; the functions here return them.
//!
//! - [`run_camera_failures`]: one camera goes black, freezes or drops its frames for a window;
//!   the same clip is tracked once with every camera healthy, and the error in the window is
//!   compared frame for frame.
//! - [`leave_and_reenter_clip`] + [`run_leave_reenter`]: an existing motion whose root is
//!   moved out of the workspace and back; lost frames, false output and the re-initialization
//!   latency.
//! - [`run_long`]: a long stream of a looping motion (ping-pong, so there is no seam), with
//!   the resident memory and the error reported per interval; nothing is accumulated.

use crate::tracker::{TrackState, Tracker, TrackerConfig, TrackerError};
use serde::Serialize;
use std::time::Instant;
use voxtrack_core::{CanonicalJoint, JointPositions};
use voxtrack_mocap::eval::LOST_FRAME_MEAN_ERROR_MM;
use voxtrack_synth::{ClipTrack, RigSpec, SceneRenderer, SynthConfig, SynthError};

/// Errors of the robustness harness.
#[derive(Debug, thiserror::Error)]
pub enum RobustnessError {
    /// Rendering failed.
    #[error("rendering {what}: {source}")]
    Synth {
        /// What was being rendered.
        what: String,
        /// Why.
        source: SynthError,
    },
    /// Tracking failed.
    #[error("tracking {what}: {source}")]
    Tracker {
        /// What was being tracked.
        what: String,
        /// Why.
        source: TrackerError,
    },
    /// A parameter is out of range.
    #[error("{field} = {value}: {reason}")]
    Config {
        /// The parameter.
        field: &'static str,
        /// Its value.
        value: String,
        /// Why it is refused.
        reason: &'static str,
    },
}

/// Scene and tracker options shared by the harness's runs.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneOptions {
    /// Cameras in the synthetic rig (its default layout).
    pub cameras: usize,
    /// Image width, pixels.
    pub width_px: u32,
    /// Image height, pixels.
    pub height_px: u32,
    /// Voxels per axis.
    pub resolution: usize,
    /// Sensor noise seed.
    pub seed: u64,
}

impl Default for SceneOptions {
    /// The demo's scene: 4 VGA cameras, 128³.
    fn default() -> Self {
        Self { cameras: 4, width_px: 640, height_px: 480, resolution: 128, seed: 1 }
    }
}

impl SceneOptions {
    /// The renderer's configuration for this scene (`frames`: `None` renders the whole clip).
    pub fn synth(&self, frames: Option<usize>) -> SynthConfig {
        SynthConfig {
            rig: RigSpec {
                camera_count: self.cameras,
                width_px: self.width_px,
                height_px: self.height_px,
                ..RigSpec::default()
            },
            frames,
            seed: self.seed,
            ..SynthConfig::default()
        }
    }
}

/// Mean distance (mm) between the 16 canonical joints of `a` and `b`.
pub fn mean_joint_error_mm(a: &JointPositions, b: &JointPositions) -> f64 {
    let sum: f64 = a.positions.iter().zip(&b.positions).map(|(p, q)| (p - q).norm()).sum();
    1e3 * sum / a.positions.len().max(1) as f64
}

/// A frame counts as lost, as in [`voxtrack_mocap::evaluate`]: no output, or a mean joint
/// error above [`LOST_FRAME_MEAN_ERROR_MM`].
fn counts_as_lost(error_mm: Option<f64>) -> bool {
    error_mm.is_none_or(|e| e > LOST_FRAME_MEAN_ERROR_MM)
}

// ---------------------------------------------------------------------------------------------
// Long run
// ---------------------------------------------------------------------------------------------

/// Options of [`run_long`].
#[derive(Debug, Clone, PartialEq)]
pub struct LongRunConfig {
    /// The scene.
    pub scene: SceneOptions,
    /// Frames in the stream.
    pub frames: usize,
    /// Frames per report (one per minute at 30 fps: 1800).
    pub report_every: usize,
}

/// One interval of a long run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct IntervalReport {
    /// Interval number (0-based).
    pub interval: usize,
    /// First frame of the interval.
    pub first_frame: usize,
    /// Frames in the interval.
    pub frames: usize,
    /// Mean per-joint error over the frames with output (mm).
    pub mpjpe_mm: Option<f64>,
    /// Frames lost (no output, or mean error above 150 mm).
    pub lost_frames: usize,
    /// Frames in which the model was (re-)initialized.
    pub initializations: usize,
    /// Resident set size at the end of the interval (`VmRSS` of `/proc/self/status`, kB).
    pub rss_kb: Option<u64>,
    /// Wall-clock seconds since the start of the stream (rendering included).
    pub wall_s: f64,
    /// CPU seconds of the process since it started (user + system, all threads).
    pub process_cpu_s: Option<f64>,
    /// Mean tracker milliseconds per frame in the interval (stages summed, rendering not).
    pub tracker_ms: f64,
}

/// The resident set size of this process (`VmRSS` in `/proc/self/status`, kB); `None` where
/// there is no such file.
pub fn resident_kb() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// Clock ticks per second of `/proc/self/stat` (`sysconf(_SC_CLK_TCK)`, 100 on every Linux
/// we run on; read without libc).
const CLOCK_TICKS_PER_S: f64 = 100.0;

/// User + system CPU seconds of this process, all threads (`/proc/self/stat`); `None` where
/// there is no such file.
pub fn process_cpu_s() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the command name (which is in parentheses and may contain spaces).
    let rest = &stat[stat.rfind(')')? + 1..];
    let fields: Vec<&str> = rest.split_whitespace().collect();
    // utime and stime are fields 14 and 15 of the line, 12 and 13 after the name.
    let utime: f64 = fields.get(11)?.parse().ok()?;
    let stime: f64 = fields.get(12)?.parse().ok()?;
    Some((utime + stime) / CLOCK_TICKS_PER_S)
}

/// Frame `k` of a ping-pong loop over `n` clip frames: 0, 1, …, n − 1, n − 2, …, 1, 0, 1, …
/// (no jump where the loop closes).
pub fn ping_pong_frame(k: usize, n: usize) -> usize {
    if n <= 1 {
        return 0;
    }
    let period = 2 * (n - 1);
    let p = k % period;
    if p < n { p } else { period - p }
}

/// One tracked frame of [`run_long`], for callers that look at every frame.
#[derive(Debug, Clone, Copy)]
pub struct LongRunFrame<'a> {
    /// Frame of the stream (the frame set's index; its timestamp is this over the frame rate).
    pub stream_frame: usize,
    /// The looped clip frame rendered ([`ping_pong_frame`]).
    pub clip_frame: usize,
    /// Whether the playback runs forwards here (the next clip frame is a later one).
    pub forward: bool,
    /// What the tracker made of it.
    pub state: &'a TrackState,
    /// The truth of the clip frame.
    pub truth: &'a JointPositions,
}

/// Tracks a stream of `config.frames` frame sets of `clip` looped back and forth (rendered on
/// the fly, each frame set dropped once tracked), calls `on_frame` after every frame and
/// `report` after every `config.report_every` frames (and after the last). Frame indices and
/// timestamps run on (frame `k` at `k / fps`); the images and the truth are those of the
/// looped clip frame.
pub fn run_long(
    clip: ClipTrack,
    config: &LongRunConfig,
    mut on_frame: impl FnMut(&LongRunFrame<'_>),
    mut report: impl FnMut(&IntervalReport),
) -> Result<(), RobustnessError> {
    if config.report_every == 0 {
        return Err(RobustnessError::Config {
            field: "report_every",
            value: "0".into(),
            reason: "must be at least one frame",
        });
    }
    let what = format!("long run of {}", clip.name);
    let synth_err = |source| RobustnessError::Synth { what: what.clone(), source };
    let tracker_err = |source| RobustnessError::Tracker { what: what.clone(), source };
    let mut renderer = SceneRenderer::new(config.scene.synth(None), clip).map_err(synth_err)?;
    let fps = renderer.fps();
    let clip_frames = renderer.frame_count();
    let tracker_config = TrackerConfig::with_resolution(config.scene.resolution).map_err(tracker_err)?;
    let mut tracker = Tracker::new(renderer.rig(), tracker_config).map_err(tracker_err)?;
    let plates = renderer.background_plates();
    tracker.learn_background(&plates).map_err(tracker_err)?;
    drop(plates);
    let mut frame = renderer.blank_frame();
    let started = Instant::now();
    let mut interval = IntervalAccumulator::default();
    for k in 0..config.frames {
        let clip_frame = ping_pong_frame(k, clip_frames);
        renderer.render_into(clip_frame, &mut frame).map_err(synth_err)?;
        frame.frame_set.index = k;
        frame.frame_set.timestamp = voxtrack_core::Timestamp::from_secs(k as f64 / fps);
        let state = tracker.step(&frame.frame_set).map_err(tracker_err)?;
        interval.add(&state, &frame.truth);
        on_frame(&LongRunFrame {
            stream_frame: k,
            clip_frame,
            forward: ping_pong_frame(k + 1, clip_frames) > clip_frame,
            state: &state,
            truth: &frame.truth,
        });
        if (k + 1) % config.report_every == 0 || k + 1 == config.frames {
            let first_frame = k + 1 - interval.frames;
            report(&interval.finish(k / config.report_every, first_frame, started.elapsed().as_secs_f64()));
            interval = IntervalAccumulator::default();
        }
    }
    Ok(())
}

/// Sums over one interval of a long run (constant size: nothing grows with the stream).
#[derive(Debug, Default)]
struct IntervalAccumulator {
    frames: usize,
    with_output: usize,
    error_sum_mm: f64,
    lost: usize,
    initializations: usize,
    tracker_ms: f64,
}

impl IntervalAccumulator {
    fn add(&mut self, state: &TrackState, truth: &JointPositions) {
        self.frames += 1;
        let error = state.joints.as_ref().map(|j| mean_joint_error_mm(j, truth));
        if let Some(e) = error {
            self.with_output += 1;
            self.error_sum_mm += e;
        }
        self.lost += usize::from(counts_as_lost(error));
        self.initializations += usize::from(state.initialized);
        self.tracker_ms += state.timings.total_ms();
    }

    fn finish(&self, interval: usize, first_frame: usize, wall_s: f64) -> IntervalReport {
        IntervalReport {
            interval,
            first_frame,
            frames: self.frames,
            mpjpe_mm: (self.with_output > 0).then(|| self.error_sum_mm / self.with_output as f64),
            lost_frames: self.lost,
            initializations: self.initializations,
            rss_kb: resident_kb(),
            wall_s,
            process_cpu_s: process_cpu_s(),
            tracker_ms: self.tracker_ms / self.frames.max(1) as f64,
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Camera failures
// ---------------------------------------------------------------------------------------------

/// How a simulated camera fails.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FailureKind {
    /// The image is all black.
    Black,
    /// The image of the frame before the failure is repeated.
    Frozen,
    /// No frame: an empty image in the frame set.
    Missing,
}

impl FailureKind {
    /// Every kind, in a fixed order.
    pub const ALL: [FailureKind; 3] = [FailureKind::Black, FailureKind::Frozen, FailureKind::Missing];

    /// The kind's name.
    pub fn name(self) -> &'static str {
        match self {
            FailureKind::Black => "black",
            FailureKind::Frozen => "frozen",
            FailureKind::Missing => "missing",
        }
    }
}

/// Options of [`run_camera_failures`].
#[derive(Debug, Clone, PartialEq)]
pub struct FailureConfig {
    /// The scene.
    pub scene: SceneOptions,
    /// Seconds of the clip tracked (from its start; at most the clip).
    pub seconds: f64,
    /// Frame rate rendered (`None`: the clip's own).
    pub fps: Option<f64>,
    /// The failing camera (rig order).
    pub camera: usize,
    /// When the failure starts (seconds from the clip's start).
    pub start_s: f64,
    /// How long it lasts (seconds).
    pub duration_s: f64,
    /// The failures tried (each in its own tracker, beside one healthy tracker).
    pub kinds: Vec<FailureKind>,
}

impl Default for FailureConfig {
    /// Camera 1 fails for 2 s from 10 s, each kind, at 30 fps.
    fn default() -> Self {
        Self {
            scene: SceneOptions::default(),
            seconds: 25.0,
            fps: Some(30.0),
            camera: 1,
            start_s: 10.0,
            duration_s: 2.0,
            kinds: FailureKind::ALL.to_vec(),
        }
    }
}

/// Error figures of one run over some frames.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct ErrorSummary {
    /// Frames.
    pub frames: usize,
    /// Frames with joints.
    pub with_output: usize,
    /// Mean per-joint error over the frames with joints (mm).
    pub mpjpe_mm: Option<f64>,
    /// Frames lost (no joints, or mean error above 150 mm).
    pub lost_frames: usize,
}

impl ErrorSummary {
    /// Summary of per-frame errors (`None`: no joints that frame).
    pub fn of(errors_mm: &[Option<f64>]) -> Self {
        let with: Vec<f64> = errors_mm.iter().flatten().copied().collect();
        Self {
            frames: errors_mm.len(),
            with_output: with.len(),
            mpjpe_mm: (!with.is_empty()).then(|| with.iter().sum::<f64>() / with.len() as f64),
            lost_frames: errors_mm.iter().filter(|e| counts_as_lost(**e)).count(),
        }
    }

    /// Lost frames as a fraction of the frames.
    pub fn lost_fraction(&self) -> f64 {
        self.lost_frames as f64 / self.frames.max(1) as f64
    }
}

/// One failure kind's result against the healthy run of the same frames.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FailureResult {
    /// The failure.
    pub kind: FailureKind,
    /// The failing frames `start..end`.
    pub window: (usize, usize),
    /// The failing run in the window.
    pub window_failing: ErrorSummary,
    /// The healthy run in the same frames.
    pub window_healthy: ErrorSummary,
    /// The failing run over the clip.
    pub clip_failing: ErrorSummary,
    /// The healthy run over the clip.
    pub clip_healthy: ErrorSummary,
    /// Window frames in which the failing camera was not carving (detected).
    pub detected_frames: usize,
    /// Frames after the window until the camera carved again (`None`: never).
    pub recovery_frames: Option<usize>,
    /// Frames outside the window and its recovery in which some camera was not carving.
    pub false_alarm_frames: usize,
    /// Mean tracker milliseconds per frame (stages summed).
    pub tracker_ms: f64,
    /// Per frame of the failing run: mean joint error (mm, `None`: no joints) and whether the
    /// failing camera carved.
    #[serde(skip)]
    pub per_frame: Vec<(Option<f64>, bool)>,
}

/// Results of [`run_camera_failures`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FailureReport {
    /// The clip.
    pub clip: String,
    /// Frames tracked.
    pub frames: usize,
    /// Frame rate.
    pub fps: f64,
    /// Frames in which the healthy run had some camera not carving (false alarms).
    pub healthy_false_alarm_frames: usize,
    /// Mean tracker milliseconds per frame of the healthy run.
    pub healthy_tracker_ms: f64,
    /// Per frame of the healthy run: mean joint error (mm, `None`: no joints).
    #[serde(skip)]
    pub healthy_per_frame: Vec<Option<f64>>,
    /// One per failure kind.
    pub results: Vec<FailureResult>,
}

/// Tracks `clip` once with every camera healthy and once per failure kind (the same rendered
/// frames, in one pass), and compares them.
pub fn run_camera_failures(
    clip: ClipTrack,
    config: &FailureConfig,
) -> Result<FailureReport, RobustnessError> {
    let name = clip.name.clone();
    let synth_err = |source| RobustnessError::Synth { what: name.clone(), source };
    let tracker_err = |source| RobustnessError::Tracker { what: name.clone(), source };
    let clip_s = clip.frame_time_secs * clip.frames.len().saturating_sub(1) as f64;
    let fps = config.fps.unwrap_or(1.0 / clip.frame_time_secs);
    let frames = ((config.seconds.min(clip_s) * fps).floor() as usize + 1).max(1);
    let mut synth = config.scene.synth(Some(frames));
    synth.fps = config.fps;
    let mut renderer = SceneRenderer::new(synth, clip).map_err(synth_err)?;
    let fps = renderer.fps();
    let frames = renderer.frame_count();
    if config.camera >= renderer.rig().len() {
        return Err(RobustnessError::Config {
            field: "camera",
            value: config.camera.to_string(),
            reason: "no such camera in the rig",
        });
    }
    let start = (config.start_s * fps).round() as usize;
    if !(config.start_s >= 0.0 && start < frames) {
        return Err(RobustnessError::Config {
            field: "start_s",
            value: format!("{} s (the frames tracked end at {:.2} s)", config.start_s, frames as f64 / fps),
            reason: "the failure must start within the frames tracked",
        });
    }
    if !(config.duration_s > 0.0 && config.duration_s.is_finite()) {
        return Err(RobustnessError::Config {
            field: "duration_s",
            value: config.duration_s.to_string(),
            reason: "the failure must last a positive, finite time",
        });
    }
    let end = (start + (config.duration_s * fps).round().max(1.0) as usize).min(frames);
    let plates = renderer.background_plates();
    let tracker_config = TrackerConfig::with_resolution(config.scene.resolution).map_err(tracker_err)?;
    let mut trackers = Vec::new();
    for _ in 0..=config.kinds.len() {
        let mut tracker = Tracker::new(renderer.rig(), tracker_config.clone()).map_err(tracker_err)?;
        tracker.learn_background(&plates).map_err(tracker_err)?;
        trackers.push(tracker);
    }
    let cam = config.camera;
    let camera = &renderer.rig().cameras[cam];
    let (w, h) = (camera.width as usize, camera.height as usize);
    let mut substitutes: Vec<voxtrack_core::RgbImage> = config
        .kinds
        .iter()
        .map(|k| match k {
            FailureKind::Black | FailureKind::Frozen => voxtrack_core::RgbImage::new(w, h),
            FailureKind::Missing => voxtrack_core::RgbImage::new(0, 0),
        })
        .collect();
    let runs = trackers.len();
    let mut errors: Vec<Vec<Option<f64>>> = vec![Vec::with_capacity(frames); runs];
    // Per run and frame: whether the failing camera carved, whether every camera did.
    let mut carved: Vec<Vec<(bool, bool)>> = vec![Vec::with_capacity(frames); runs];
    let mut ms = vec![0.0; runs];
    let mut frame = renderer.blank_frame();
    for k in 0..frames {
        renderer.render_into(k, &mut frame).map_err(synth_err)?;
        if k + 1 == start || (k == 0 && start == 0) {
            for (kind, image) in config.kinds.iter().zip(&mut substitutes) {
                if *kind == FailureKind::Frozen {
                    image.clone_from(&frame.frame_set.images[cam]);
                }
            }
        }
        let failing = (start..end).contains(&k);
        for (run, tracker) in trackers.iter_mut().enumerate() {
            let substitute = run.checked_sub(1).filter(|_| failing).map(|i| &mut substitutes[i]);
            if let Some(image) = substitute {
                std::mem::swap(image, &mut frame.frame_set.images[cam]);
                let state = tracker.step(&frame.frame_set);
                std::mem::swap(image, &mut frame.frame_set.images[cam]);
                record(
                    &state.map_err(tracker_err)?,
                    &frame.truth,
                    cam,
                    &mut errors[run],
                    &mut carved[run],
                    &mut ms[run],
                );
            } else {
                let state = tracker.step(&frame.frame_set).map_err(tracker_err)?;
                record(&state, &frame.truth, cam, &mut errors[run], &mut carved[run], &mut ms[run]);
            }
        }
    }
    let healthy = &errors[0];
    let results = config
        .kinds
        .iter()
        .enumerate()
        .map(|(i, &kind)| {
            let run = i + 1;
            let recovery_frames = carved[run][end..].iter().position(|c| c.0);
            let recovered_at = end + recovery_frames.unwrap_or(frames - end);
            let false_alarm_frames = carved[run]
                .iter()
                .enumerate()
                .filter(|(k, c)| !(start..recovered_at).contains(k) && !c.1)
                .count();
            FailureResult {
                kind,
                window: (start, end),
                window_failing: ErrorSummary::of(&errors[run][start..end]),
                window_healthy: ErrorSummary::of(&healthy[start..end]),
                clip_failing: ErrorSummary::of(&errors[run]),
                clip_healthy: ErrorSummary::of(healthy),
                detected_frames: carved[run][start..end].iter().filter(|c| !c.0).count(),
                recovery_frames,
                false_alarm_frames,
                tracker_ms: ms[run] / frames.max(1) as f64,
                per_frame: errors[run].iter().zip(&carved[run]).map(|(e, c)| (*e, c.0)).collect(),
            }
        })
        .collect();
    Ok(FailureReport {
        clip: name.clone(),
        frames,
        fps,
        healthy_false_alarm_frames: carved[0].iter().filter(|c| !c.1).count(),
        healthy_tracker_ms: ms[0] / frames.max(1) as f64,
        healthy_per_frame: errors[0].clone(),
        results,
    })
}

/// Appends one frame's error and camera health to a run's records.
fn record(
    state: &TrackState,
    truth: &JointPositions,
    camera: usize,
    errors: &mut Vec<Option<f64>>,
    carved: &mut Vec<(bool, bool)>,
    ms: &mut f64,
) {
    errors.push(state.joints.as_ref().map(|j| mean_joint_error_mm(j, truth)));
    let camera_carved = state.cameras.get(camera).is_none_or(|c| c.is_active());
    carved.push((camera_carved, state.cameras.iter().all(|c| c.is_active())));
    *ms += state.timings.total_ms();
}

// ---------------------------------------------------------------------------------------------
// Leave and re-enter
// ---------------------------------------------------------------------------------------------

/// How the subject of [`leave_and_reenter_clip`] leaves the workspace and comes back.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LeaveConfig {
    /// Seconds in the workspace before walking out.
    pub inside_before_s: f64,
    /// Walking speed out and back (m/s).
    pub speed_m_s: f64,
    /// How far the root is moved out (metres from its place in the workspace).
    pub distance_m: f64,
    /// Direction of the walk out, angle from world +x about z (radians).
    pub direction_rad: f64,
    /// Seconds spent at the far point.
    pub outside_s: f64,
    /// Seconds in the workspace after coming back.
    pub inside_after_s: f64,
}

impl Default for LeaveConfig {
    /// 3 s in, out along +x (between two cameras of the default ring) by 3 m at 1.2 m/s, 2 s
    /// out, back, 4 s in.
    fn default() -> Self {
        Self {
            inside_before_s: 3.0,
            speed_m_s: 1.2,
            distance_m: 3.0,
            direction_rad: 0.0,
            outside_s: 2.0,
            inside_after_s: 4.0,
        }
    }
}

/// The root offset at `t_s` seconds of a leave-and-re-enter clip (0 inside, up to
/// `distance_m` along the direction).
fn leave_offset_m(config: &LeaveConfig, t_s: f64) -> f64 {
    let walk_s = config.distance_m / config.speed_m_s.max(1e-6);
    let t = t_s - config.inside_before_s;
    if t <= 0.0 {
        0.0
    } else if t < walk_s {
        t * config.speed_m_s
    } else if t < walk_s + config.outside_s {
        config.distance_m
    } else if t < 2.0 * walk_s + config.outside_s {
        config.distance_m - (t - walk_s - config.outside_s) * config.speed_m_s
    } else {
        0.0
    }
}

/// A clip made from `source` (its frames looped back and forth when it is shorter) whose root
/// walks out of the workspace and back: the whole body (joints, toes) is moved horizontally
/// by an offset that ramps out, holds and ramps back ([`LeaveConfig`]). The source's pelvis
/// path is centred on the workspace first, so render it with [`SynthConfig::recentre`] off
/// (as [`run_leave_reenter`] does).
pub fn leave_and_reenter_clip(source: &ClipTrack, config: &LeaveConfig) -> ClipTrack {
    let dt = source.frame_time_secs;
    let walk_s = config.distance_m / config.speed_m_s.max(1e-6);
    let total_s = config.inside_before_s + 2.0 * walk_s + config.outside_s + config.inside_after_s;
    let count = (total_s / dt).round() as usize + 1;
    let n = source.frames.len();
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for k in 0..count {
        let p = source.frames[ping_pong_frame(k, n)].joints.get(CanonicalJoint::Pelvis);
        lo = [lo[0].min(p.x), lo[1].min(p.y)];
        hi = [hi[0].max(p.x), hi[1].max(p.y)];
    }
    let centre = nalgebra::Vector3::new((lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0, 0.0);
    let direction = nalgebra::Vector3::new(config.direction_rad.cos(), config.direction_rad.sin(), 0.0);
    let frames = (0..count)
        .map(|k| {
            let mut d = source.frames[ping_pong_frame(k, n)];
            let shift = direction * leave_offset_m(config, k as f64 * dt) - centre;
            for p in &mut d.joints.positions {
                *p += shift;
            }
            for toe in [&mut d.left_toe, &mut d.right_toe].into_iter().flatten() {
                *toe += shift;
            }
            d
        })
        .collect();
    ClipTrack { name: format!("{} (leaves and re-enters)", source.name), frame_time_secs: dt, frames }
}

/// Where the subject is relative to the workspace box (horizontally).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Presence {
    /// Every joint inside the box, [`PRESENCE_MARGIN_M`] from its sides.
    Inside,
    /// Neither inside nor outside.
    Partly,
    /// Every joint outside the box by more than [`PRESENCE_MARGIN_M`] (the body's surface
    /// lies within about this of its joints).
    Outside,
}

/// Margin between joints and the workspace's sides for [`Presence`] (metres).
pub const PRESENCE_MARGIN_M: f64 = 0.25;

/// Where `truth` is relative to the box `[min, max]` (x and y only).
pub fn presence(
    truth: &JointPositions,
    min: &nalgebra::Point3<f64>,
    max: &nalgebra::Point3<f64>,
) -> Presence {
    let m = PRESENCE_MARGIN_M;
    let inside = truth
        .positions
        .iter()
        .all(|p| p.x >= min.x + m && p.x <= max.x - m && p.y >= min.y + m && p.y <= max.y - m);
    let outside = truth
        .positions
        .iter()
        .all(|p| p.x < min.x - m || p.x > max.x + m || p.y < min.y - m || p.y > max.y + m);
    match (inside, outside) {
        (true, _) => Presence::Inside,
        (_, true) => Presence::Outside,
        _ => Presence::Partly,
    }
}

/// Results of [`run_leave_reenter`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LeaveReport {
    /// Frames tracked.
    pub frames: usize,
    /// Frame rate.
    pub fps: f64,
    /// Per frame: presence, whether the tracker reported lost, the mean joint error (mm) when
    /// it gave joints.
    #[serde(skip)]
    pub per_frame: Vec<(Presence, bool, Option<f64>)>,
    /// Frames with the subject outside.
    pub outside_frames: usize,
    /// Of those, frames reported lost.
    pub outside_lost: usize,
    /// Of those, frames with joints output (false output; the target is 0).
    pub outside_false_output: usize,
    /// Frames with the subject partly in.
    pub partly_frames: usize,
    /// Of those, frames with joints, and their mean error (mm).
    pub partly_output: ErrorSummary,
    /// Frames with the subject inside, and the error there.
    pub inside: ErrorSummary,
    /// The first frame after the last outside frame (the body starts to come back in).
    pub entering_frame: Option<usize>,
    /// The first frame inside after the last outside frame.
    pub reentry_frame: Option<usize>,
    /// Frames from re-entry to the first frame with joints.
    pub first_output_latency_frames: Option<usize>,
    /// Frames from re-entry to the first frame with joints within 150 mm (re-initialized
    /// correctly).
    pub reinit_latency_frames: Option<usize>,
    /// Frames from [`LeaveReport::entering_frame`] to the first frame with joints within
    /// 150 mm.
    pub reinit_latency_from_entering_frames: Option<usize>,
    /// Frames in which the model was (re-)initialized.
    pub initializations: usize,
}

/// Renders the clip of [`leave_and_reenter_clip`] (without re-centring) and tracks it.
pub fn run_leave_reenter(clip: ClipTrack, scene: &SceneOptions) -> Result<LeaveReport, RobustnessError> {
    let name = clip.name.clone();
    let synth_err = |source| RobustnessError::Synth { what: name.clone(), source };
    let tracker_err = |source| RobustnessError::Tracker { what: name.clone(), source };
    let synth = SynthConfig { recentre: false, ..scene.synth(None) };
    let mut renderer = SceneRenderer::new(synth, clip).map_err(synth_err)?;
    let tracker_config = TrackerConfig::with_resolution(scene.resolution).map_err(tracker_err)?;
    let (min, max) = (tracker_config.grid.min_m(), tracker_config.grid.max_m());
    let mut tracker = Tracker::new(renderer.rig(), tracker_config).map_err(tracker_err)?;
    let plates = renderer.background_plates();
    tracker.learn_background(&plates).map_err(tracker_err)?;
    let mut frame = renderer.blank_frame();
    let mut per_frame = Vec::with_capacity(renderer.frame_count());
    let mut initializations = 0;
    for k in 0..renderer.frame_count() {
        renderer.render_into(k, &mut frame).map_err(synth_err)?;
        let state = tracker.step(&frame.frame_set).map_err(tracker_err)?;
        initializations += usize::from(state.initialized);
        let error = state.joints.as_ref().map(|j| mean_joint_error_mm(j, &frame.truth));
        per_frame.push((presence(&frame.truth, &min, &max), state.lost, error));
    }
    Ok(leave_report(per_frame, renderer.fps(), initializations))
}

/// The figures of a leave-and-re-enter run from its per-frame records.
pub fn leave_report(
    per_frame: Vec<(Presence, bool, Option<f64>)>,
    fps: f64,
    initializations: usize,
) -> LeaveReport {
    let of = |p: Presence| per_frame.iter().filter(move |f| f.0 == p);
    let outside_frames = of(Presence::Outside).count();
    let outside_lost = of(Presence::Outside).filter(|f| f.1).count();
    let outside_false_output = of(Presence::Outside).filter(|f| f.2.is_some()).count();
    let partly: Vec<Option<f64>> = of(Presence::Partly).map(|f| f.2).collect();
    let inside: Vec<Option<f64>> = of(Presence::Inside).map(|f| f.2).collect();
    let reentry_frame = per_frame.iter().rposition(|f| f.0 == Presence::Outside).and_then(|last_out| {
        per_frame[last_out..].iter().position(|f| f.0 == Presence::Inside).map(|d| last_out + d)
    });
    let last_out = per_frame.iter().rposition(|f| f.0 == Presence::Outside);
    let entering_frame = last_out.map(|k| k + 1).filter(|&k| k < per_frame.len());
    let from = |start: Option<usize>, good: &dyn Fn(Option<f64>) -> bool| {
        start.and_then(|r| per_frame[r..].iter().position(|f| good(f.2)))
    };
    let latency = |good: &dyn Fn(Option<f64>) -> bool| from(reentry_frame, good);
    LeaveReport {
        frames: per_frame.len(),
        fps,
        outside_frames,
        outside_lost,
        outside_false_output,
        partly_frames: partly.len(),
        partly_output: ErrorSummary::of(&partly),
        inside: ErrorSummary::of(&inside),
        reentry_frame,
        first_output_latency_frames: latency(&|e| e.is_some()),
        reinit_latency_frames: latency(&|e| !counts_as_lost(e)),
        entering_frame,
        reinit_latency_from_entering_frames: from(entering_frame, &|e| !counts_as_lost(e)),
        initializations,
        per_frame,
    }
}
