//! Robustness harness (issue #11 items 3–5): camera failures, a subject who leaves the
//! workspace and comes back, and a long in-memory stream.
//!
//! Everything is rendered in memory by `voxtrack-synth` and tracked through the whole
//! pipeline ([`Tracker::step`]: background subtraction → camera health → hull → fit), then
//! compared with the renderer's truth. The examples `robustness` and `long_run` print the
//! figures; the functions here return them.
//!
//! - [`run_camera_failure`]: one camera goes black, freezes or drops its frames for a window;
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
use voxtrack_core::JointPositions;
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
    fn synth(&self, frames: Option<usize>) -> SynthConfig {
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

/// Tracks a stream of `config.frames` frame sets of `clip` looped back and forth (rendered on
/// the fly, each frame set dropped once tracked), and calls `report` after every
/// `config.report_every` frames (and after the last). Frame indices and timestamps run on
/// (frame `k` at `k / fps`); the images and the truth are those of the looped clip frame.
pub fn run_long(
    clip: ClipTrack,
    config: &LongRunConfig,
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
        renderer.render_into(ping_pong_frame(k, clip_frames), &mut frame).map_err(synth_err)?;
        frame.frame_set.index = k;
        frame.frame_set.timestamp = voxtrack_core::Timestamp::from_secs(k as f64 / fps);
        let state = tracker.step(&frame.frame_set).map_err(tracker_err)?;
        interval.add(&state, &frame.truth);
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
