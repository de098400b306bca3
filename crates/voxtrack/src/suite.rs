//! Rendering clips in memory, tracking them and evaluating the result (`voxtrack suite`,
//! `voxtrack demo`).

use crate::recognition::{OnlineMotion, RecognitionConfig};
use crate::tracker::{StageTimings, Tracker, TrackerConfig, TrackerError};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use voxtrack_hull::VoxelGrid;
use voxtrack_mocap::{EvalReport, MocapError, Motion, Track, TrackFrame, evaluate};
use voxtrack_motion::MotionModelSet;
use voxtrack_synth::{RigSpec, SceneRenderer, SynthConfig, SynthError, clip_track_from_motion};

/// Errors of a suite run.
#[derive(Debug, thiserror::Error)]
pub enum SuiteError {
    /// Rendering failed.
    #[error("rendering {clip}: {source}")]
    Synth {
        /// The clip.
        clip: String,
        /// Why.
        source: SynthError,
    },
    /// Tracking failed.
    #[error("tracking {clip}: {source}")]
    Tracker {
        /// The clip.
        clip: String,
        /// Why.
        source: TrackerError,
    },
    /// Loading or evaluating failed.
    #[error("{0}")]
    Mocap(#[from] MocapError),
    /// Listing a directory failed.
    #[error("reading directory {path}: {source}")]
    Io {
        /// The directory.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// Nothing to run.
    #[error("no .bvh file under {0}")]
    NoClips(PathBuf),
    /// The movement recognizer could not start.
    #[error("movement recognition for {clip}: {source}")]
    Motion {
        /// The clip.
        clip: String,
        /// Why.
        source: voxtrack_motion::MotionError,
    },
}

/// Where the tracker's silhouettes come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MaskSource {
    /// The renderer's exact masks (isolates hull + fit from background subtraction).
    Truth,
    /// Background subtraction on the rendered images (plates learnt first): the real pipeline.
    Silhouettes,
}

/// Options of a suite run (defaults: first 10 s, 4 VGA cameras, 128³, every frame).
#[derive(Debug, Clone, PartialEq)]
pub struct SuiteConfig {
    /// Seconds of each clip (from its start).
    pub seconds: f64,
    /// Cameras in the ring.
    pub cameras: usize,
    /// Image width.
    pub width_px: u32,
    /// Image height.
    pub height_px: u32,
    /// Voxels per axis.
    pub resolution: usize,
    /// Track every K-th frame.
    pub every: usize,
    /// Motion prediction on.
    pub predict: bool,
    /// Silhouette source.
    pub masks: MaskSource,
    /// Sensor noise seed.
    pub seed: u64,
    /// Write a skeleton overlay PNG of every N-th tracked frame here (`None`: none).
    pub overlay: Option<(PathBuf, usize)>,
    /// Fitting options (`None`: the tracker's defaults).
    pub fit: Option<voxtrack_body::FitConfig>,
    /// Hands found by skin colour pull the model's hands (needs [`MaskSource::Silhouettes`]).
    pub hands: bool,
    /// Motion prediction options (`None`: the tracker's defaults).
    pub prediction: Option<crate::prediction::PredictionConfig>,
    /// Test of missing measurements: the hands' skin is not drawn from `start` for `duration`
    /// seconds (see [`SynthConfig::hide_hand_skin_frames`]).
    pub hide_hands_s: Option<(f64, f64)>,
    /// Movement recognition beside the tracker ([`crate::recognition`]): the online label of
    /// every tracked frame, and with [`RecognitionConfig::control`] the model's prediction
    /// as the filter's control input. `None`: no recognizer.
    pub recognition: Option<(Arc<MotionModelSet>, RecognitionConfig)>,
    /// The control input's ceiling: after each tracked frame, the truth wrists of the next
    /// tracked frame are the targets of [`crate::recognition::steer_wrists`] with these options
    /// (what a perfect movement model could give the filter). A diagnostic, not tracking:
    /// it reads the truth. `None`: off.
    pub oracle_control: Option<RecognitionConfig>,
}

impl Default for SuiteConfig {
    fn default() -> Self {
        Self {
            seconds: 10.0,
            cameras: 4,
            width_px: 640,
            height_px: 480,
            resolution: 128,
            every: 1,
            predict: true,
            masks: MaskSource::Silhouettes,
            seed: 1,
            overlay: None,
            fit: None,
            hands: false,
            prediction: None,
            hide_hands_s: None,
            recognition: None,
            oracle_control: None,
        }
    }
}

/// One clip's result.
#[derive(Debug, Clone, Serialize)]
pub struct ClipResult {
    /// Clip name.
    pub name: String,
    /// Frames tracked.
    pub frames: usize,
    /// Mean per-joint error (mm).
    pub mpjpe_mm: Option<f64>,
    /// Fraction of joints within 50 mm.
    pub pck50: Option<f64>,
    /// Frames lost or over 150 mm.
    pub lost_frames: usize,
    /// Tracker frames per second (silhouettes + hull + fit, not rendering).
    pub fps: f64,
    /// Frames where the model was (re-)initialized.
    pub initializations: usize,
    /// Tracked frames where some truth joint is outside the workspace box: the hull cannot
    /// hold the whole person there.
    pub out_of_volume_frames: usize,
    /// The evaluation over the tracked frames with the whole person inside the workspace box
    /// (`None` when there is none).
    #[serde(skip)]
    pub in_volume: Option<EvalReport>,
    /// Mean ms per stage.
    #[serde(skip)]
    pub mean_timings: StageTimings,
    /// The full evaluation.
    #[serde(skip)]
    pub report: EvalReport,
    /// The track written.
    #[serde(skip)]
    pub track: Track,
    /// The truth of the tracked frames.
    #[serde(skip)]
    pub truth: Track,
    /// Errors of the skin-colour features against the truth, when they were measured.
    pub features: FeatureErrors,
    /// Per tracked frame: frame index and mean joint error (mm; `None` when lost).
    #[serde(skip)]
    pub frame_errors_mm: Vec<(usize, Option<f64>)>,
    /// The frame sets whose hands' skin was hidden (`start..end`), when tested.
    pub hidden_frames: Option<(usize, usize)>,
    /// Hand features found (left + right) in the hidden frames: 0 when hiding worked.
    pub hidden_hands_found: usize,
    /// With a recognizer: the online label after each tracked frame (`None` before the
    /// first usable pose), in [`ClipResult::track`]'s frame order.
    #[serde(skip)]
    pub labels: Vec<Option<String>>,
    /// With a recognizer: the online label after the last frame (the clip's class).
    pub label: Option<String>,
    /// With a recognizer and control: tracked frames whose prediction had a control input.
    pub controlled_frames: usize,
    /// Per tracked frame with a prediction: distance (m) of the filter's predicted wrists
    /// (left, right; before any measurement of the frame) from the truth's.
    #[serde(skip)]
    pub predicted_wrist_errors_m: Vec<[f64; 2]>,
    /// The renderer's warnings (e.g. no MakeHuman mesh found: capsules drawn instead, which
    /// changes every figure).
    pub renderer_warnings: Vec<String>,
}

/// Errors of the 3-D head and hands found by skin colour, against the truth, per feature in
/// [`voxtrack_features::FeatureKind`] order (head, left hand, right hand).
#[derive(Debug, Clone, Default, Serialize)]
pub struct FeatureErrors {
    /// Frames in which the features were measured.
    pub frames: usize,
    /// Per feature: frames in which it was found.
    pub found: [usize; 3],
    /// Per feature: errors (m) against the truth's head joint / the truth's hand skin point
    /// (wrist + [`crate::prediction::HAND_SKIN_BEYOND_WRIST_M`] along elbow → wrist).
    #[serde(skip)]
    pub errors_m: [Vec<f64>; 3],
    /// Per feature: errors (m) against the truth's head and wrist joints.
    #[serde(skip)]
    pub joint_errors_m: [Vec<f64>; 3],
}

/// Median of `values` (`None` when empty).
pub fn median(values: &[f64]) -> Option<f64> {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    Some(if v.len().is_multiple_of(2) { 0.5 * (v[m - 1] + v[m]) } else { v[m] })
}

impl FeatureErrors {
    /// Median error per feature against the skin points (mm).
    pub fn median_mm(&self) -> [Option<f64>; 3] {
        [0, 1, 2].map(|f| median(&self.errors_m[f]).map(|m| m * 1e3))
    }

    /// Median error per feature against the joints (mm).
    pub fn median_joint_mm(&self) -> [Option<f64>; 3] {
        [0, 1, 2].map(|f| median(&self.joint_errors_m[f]).map(|m| m * 1e3))
    }

    /// Adds another clip's errors.
    pub fn extend(&mut self, other: &FeatureErrors) {
        self.frames += other.frames;
        for f in 0..3 {
            self.found[f] += other.found[f];
            self.errors_m[f].extend_from_slice(&other.errors_m[f]);
            self.joint_errors_m[f].extend_from_slice(&other.joint_errors_m[f]);
        }
    }

    fn add(&mut self, found: &voxtrack_features::Features3d, truth: &voxtrack_core::JointPositions) {
        use voxtrack_core::CanonicalJoint as CJ;
        self.frames += 1;
        let skin_point = |wrist: CJ, elbow: CJ| {
            let (w, e) = (truth.get(wrist), truth.get(elbow));
            let along = (w - e).try_normalize(1e-9).unwrap_or_else(nalgebra::Vector3::zeros);
            (w + along * crate::prediction::HAND_SKIN_BEYOND_WRIST_M, w)
        };
        let targets = [
            (truth.get(CJ::Head), truth.get(CJ::Head)),
            skin_point(CJ::LWrist, CJ::LElbow),
            skin_point(CJ::RWrist, CJ::RElbow),
        ];
        for (f, feature) in found.as_array().iter().enumerate() {
            if let Some(feature) = feature {
                self.found[f] += 1;
                self.errors_m[f].push((feature.position - targets[f].0).norm());
                self.joint_errors_m[f].push((feature.position - targets[f].1).norm());
            }
        }
    }
}

/// Frames after the hidden window until the error is back to usual: the first frame at or after
/// the window's end whose error is within `tolerance` × (median error of the frames before the
/// window, first second excluded) + 10 mm, counted in tracked frames (0 = at once). `None`
/// when the clip had no window, no usual error, or never recovers.
pub fn recovery_frames(result: &ClipResult, fps: f64, tolerance: f64) -> Option<(usize, f64)> {
    let (start, end) = result.hidden_frames?;
    let warm = fps.round() as usize;
    let before: Vec<f64> = result
        .frame_errors_mm
        .iter()
        .filter(|(i, _)| *i >= warm && *i < start)
        .filter_map(|(_, e)| *e)
        .collect();
    let usual = median(&before)?;
    let threshold = tolerance * usual + 10.0;
    result
        .frame_errors_mm
        .iter()
        .filter(|(i, _)| *i >= end)
        .position(|(_, e)| e.is_some_and(|e| e <= threshold))
        .map(|k| (k, usual))
}

/// Renders `motion` (in memory), tracks it and evaluates it.
pub fn run_motion(motion: &Motion, config: &SuiteConfig) -> Result<ClipResult, SuiteError> {
    let name = motion.source_name().to_string();
    let synth_err = |source| SuiteError::Synth { clip: name.clone(), source };
    let clip = clip_track_from_motion(motion).map_err(synth_err)?;
    let fps = motion.fps();
    let frames = ((config.seconds * fps).round() as usize).clamp(1, motion.frame_count().max(1));
    let tracker_err = |source| SuiteError::Tracker { clip: name.clone(), source };
    let mut tracker_config = TrackerConfig::with_resolution(config.resolution).map_err(tracker_err)?;
    let (box_min, box_max) = (tracker_config.grid.min_m(), tracker_config.grid.max_m());
    let hidden_frames = config.hide_hands_s.map(|(start_s, duration_s)| {
        let start = (start_s * fps).round().max(0.0) as usize;
        (start, start + (duration_s * fps).round().max(0.0) as usize)
    });
    let synth = SynthConfig {
        rig: RigSpec {
            camera_count: config.cameras,
            width_px: config.width_px,
            height_px: config.height_px,
            ..RigSpec::default()
        },
        frames: Some(frames),
        seed: config.seed,
        hide_hand_skin_frames: hidden_frames,
        ..SynthConfig::default()
    };
    let mut renderer = SceneRenderer::new(synth, clip).map_err(synth_err)?;
    tracker_config.predict = config.predict;
    tracker_config.hands = config.hands;
    if let Some(fit) = config.fit {
        tracker_config.fit = fit;
    }
    if let Some(prediction) = config.prediction {
        tracker_config.prediction = prediction;
    }
    let mut tracker = Tracker::new(renderer.rig(), tracker_config).map_err(tracker_err)?;
    let mut online = config
        .recognition
        .as_ref()
        .map(|(model, rc)| OnlineMotion::new(model, fps, config.every.max(1), *rc))
        .transpose()
        .map_err(|source| SuiteError::Motion { clip: name.clone(), source })?;
    let mut labels = Vec::new();
    let mut controlled_frames = 0;
    let mut predicted_wrist_errors_m = Vec::new();
    if config.masks == MaskSource::Silhouettes {
        let plates = renderer.background_plates();
        tracker.learn_background(&plates).map_err(tracker_err)?;
    }
    let mut rendered = renderer.blank_frame();
    let mut truth_frames = Vec::new();
    let mut track_frames = Vec::new();
    let mut total = StageTimings::default();
    let mut initializations = 0;
    let mut features = FeatureErrors::default();
    let mut frame_errors_mm = Vec::new();
    let mut hidden_hands_found = 0;
    let every = config.every.max(1);
    let count = renderer.frame_count();
    for index in (0..count).step_by(every) {
        renderer.render_into(index, &mut rendered).map_err(synth_err)?;
        let timestamp = rendered.frame_set.timestamp;
        let state = match config.masks {
            MaskSource::Truth => tracker.step_masks(index, timestamp, &rendered.masks),
            MaskSource::Silhouettes => tracker.step(&rendered.frame_set),
        }
        .map_err(tracker_err)?;
        if let (Some(q), Some(skeleton)) = (&state.predicted_pose, tracker.skeleton()) {
            use voxtrack_core::CanonicalJoint as CJ;
            let mut q = q.clone();
            skeleton.clamp(&mut q);
            let predicted = skeleton.canonical_positions(&skeleton.forward(&q));
            predicted_wrist_errors_m
                .push([CJ::LWrist, CJ::RWrist].map(|j| (predicted.get(j) - rendered.truth.get(j)).norm()));
        }
        if let Some(online) = online.as_mut() {
            let joints = if state.lost { None } else { state.joints.as_ref() };
            labels.push(online.observe(index, joints).map(String::from));
            let u = online.control(&tracker);
            controlled_frames += usize::from(u.is_some());
            tracker.set_control(u);
        }
        if let Some(oracle) = &config.oracle_control {
            let next = index + every;
            let u = if next < count {
                use voxtrack_core::CanonicalJoint as CJ;
                let truth = renderer.truth(next).map_err(synth_err)?;
                let targets = [truth.get(CJ::LWrist), truth.get(CJ::RWrist)];
                crate::recognition::steer_wrists(&tracker, &targets, every as f64 / fps, oracle)
            } else {
                None
            };
            controlled_frames += usize::from(u.is_some());
            tracker.set_control(u);
        }
        initializations += usize::from(state.initialized);
        total.silhouette_ms += state.timings.silhouette_ms;
        total.hull_ms += state.timings.hull_ms;
        total.fit_ms += state.timings.fit_ms;
        total.predict_ms += state.timings.predict_ms;
        if let Some(found) = tracker.features() {
            features.add(found, &rendered.truth);
            if hidden_frames.is_some_and(|(start, end)| (start..end).contains(&index)) {
                hidden_hands_found +=
                    usize::from(found.left_hand.is_some()) + usize::from(found.right_hand.is_some());
            }
        }
        let error_mm = state.joints.as_ref().map(|j| {
            let sum: f64 =
                j.positions.iter().zip(&rendered.truth.positions).map(|(a, b)| (a - b).norm()).sum();
            1e3 * sum / j.positions.len().max(1) as f64
        });
        frame_errors_mm.push((index, error_mm));
        if let Some((dir, every_n)) = &config.overlay
            && (index / every).is_multiple_of((*every_n).max(1))
        {
            let sheet = crate::overlay::skeleton_overlay(
                &rendered.frame_set.images,
                renderer.rig(),
                Some(&rendered.truth),
                state.joints.as_ref(),
            );
            let stem = Path::new(&name).file_stem().map_or_else(|| "clip".into(), |s| s.to_string_lossy());
            let path = dir.join(format!("{stem}_{index:06}.png"));
            std::fs::create_dir_all(dir).map_err(|source| SuiteError::Io { path: dir.clone(), source })?;
            crate::overlay::write_png(&sheet, &path)
                .map_err(|e| SuiteError::Io { path, source: std::io::Error::other(e.to_string()) })?;
        }
        truth_frames.push(TrackFrame {
            index,
            time_s: timestamp.secs,
            lost: false,
            positions: Some(rendered.truth),
        });
        track_frames.push(TrackFrame {
            index,
            time_s: timestamp.secs,
            lost: state.lost,
            positions: state.joints,
        });
    }
    let tracked = track_frames.len().max(1) as f64;
    let mean_timings = StageTimings {
        silhouette_ms: total.silhouette_ms / tracked,
        hull_ms: total.hull_ms / tracked,
        fit_ms: total.fit_ms / tracked,
        predict_ms: total.predict_ms / tracked,
    };
    let tracker_fps = 1000.0 / mean_timings.total_ms().max(1e-9);
    let truth =
        Track { fps: renderer.fps(), tracker_fps: None, source: Some(name.clone()), frames: truth_frames };
    let track = Track {
        fps: renderer.fps(),
        tracker_fps: Some(tracker_fps),
        source: Some(name.clone()),
        frames: track_frames,
    };
    let report = evaluate(&truth, &track)?;
    let inside = |p: &voxtrack_core::JointPositions| inside_box(p, &box_min, &box_max);
    let in_volume_truth = Track {
        frames: truth.frames.iter().filter(|f| f.positions.as_ref().is_some_and(inside)).cloned().collect(),
        ..truth.clone()
    };
    let out_of_volume_frames = truth.frames.len() - in_volume_truth.frames.len();
    let in_volume =
        if in_volume_truth.frames.is_empty() { None } else { Some(evaluate(&in_volume_truth, &track)?) };
    Ok(ClipResult {
        renderer_warnings: renderer.warnings().to_vec(),
        name,
        frames: report.frames,
        mpjpe_mm: report.mpjpe_mm,
        pck50: report.pck50,
        lost_frames: report.lost_frames,
        fps: tracker_fps,
        initializations,
        out_of_volume_frames,
        in_volume,
        mean_timings,
        report,
        track,
        truth,
        features,
        frame_errors_mm,
        hidden_frames,
        hidden_hands_found,
        label: labels.last().cloned().flatten(),
        labels,
        controlled_frames,
        predicted_wrist_errors_m,
    })
}

/// Every `.bvh` file under `dir`, recursively, sorted.
pub fn bvh_files(dir: &Path) -> Result<Vec<PathBuf>, SuiteError> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let entries = std::fs::read_dir(&d).map_err(|source| SuiteError::Io { path: d.clone(), source })?;
        for entry in entries {
            let path = entry.map_err(|source| SuiteError::Io { path: d.clone(), source })?.path();
            if path.is_dir() {
                stack.push(path);
            } else if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("bvh")) {
                out.push(path);
            }
        }
    }
    out.sort();
    if out.is_empty() {
        return Err(SuiteError::NoClips(dir.to_path_buf()));
    }
    Ok(out)
}

/// Overall figures of a suite, weighted by frames.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Overall {
    /// Frames over all clips.
    pub frames: usize,
    /// Frame-weighted mean MPJPE (mm) over frames with output.
    pub mpjpe_mm: Option<f64>,
    /// Frame-weighted PCK@50.
    pub pck50: Option<f64>,
    /// Lost frames over all clips.
    pub lost_frames: usize,
    /// Tracker fps over all frames.
    pub fps: f64,
    /// Frames with some truth joint outside the workspace box.
    pub out_of_volume_frames: usize,
    /// Frame-weighted mean MPJPE (mm) over the frames with the whole person in the box.
    pub in_volume_mpjpe_mm: Option<f64>,
    /// Lost frames among those with the whole person in the box.
    pub in_volume_lost_frames: usize,
}

/// One canonical joint's error over many frames, in the truth body's heading frame (x
/// forward, y to the body's left, z up; heading from the truth hips): see [`joint_errors`].
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct JointError {
    /// Frames counted.
    pub frames: usize,
    /// Mean distance from the truth (mm).
    pub mean_mm: f64,
    /// Mean of tracked minus truth (mm, forward / left / up): the joint's bias. The right
    /// joints' y is mirrored (+y is outwards for both sides).
    pub bias_mm: [f64; 3],
    /// Standard deviation of tracked minus truth about the bias (mm, per axis).
    pub spread_mm: [f64; 3],
}

/// Per canonical joint (canonical order), its error over the frames of `results` where the
/// tracker had a pose and the frame's mean joint error is under 150 mm (not lost), and, with
/// `in_volume_only`, the whole person is inside `grid`'s box. Tells a constant offset (a
/// joint placed off where the data puts it: the bias) from tracking noise (the spread).
pub fn joint_errors(results: &[ClipResult], grid: &VoxelGrid, in_volume_only: bool) -> Vec<JointError> {
    let pairs = results.iter().flat_map(|r| r.truth.frames.iter().zip(&r.track.frames));
    joint_errors_over(pairs, grid, in_volume_only)
}

/// [`joint_errors`] over (truth, track) frame pairs.
fn joint_errors_over<'a>(
    pairs: impl Iterator<Item = (&'a TrackFrame, &'a TrackFrame)>,
    grid: &VoxelGrid,
    in_volume_only: bool,
) -> Vec<JointError> {
    use voxtrack_core::CanonicalJoint as CJ;
    let (box_min, box_max) = (grid.min_m(), grid.max_m());
    let mut sums = vec![([0.0f64; 3], [0.0f64; 3], 0.0f64, 0usize); CJ::ALL.len()];
    for (truth, track) in pairs {
        let (Some(t), Some(m)) = (&truth.positions, &track.positions) else { continue };
        if track.lost || truth.index != track.index {
            continue;
        }
        if in_volume_only && !inside_box(t, &box_min, &box_max) {
            continue;
        }
        let mean_error: f64 = t.positions.iter().zip(&m.positions).map(|(a, b)| (a - b).norm()).sum::<f64>()
            / t.positions.len().max(1) as f64;
        if 1e3 * mean_error > voxtrack_mocap::eval::LOST_FRAME_MEAN_ERROR_MM {
            continue;
        }
        let mut left = t.get(CJ::LHip) - t.get(CJ::RHip);
        left.z = 0.0;
        if left.norm() < 1e-6 {
            continue;
        }
        let left = left.normalize();
        let forward = left.cross(&nalgebra::Vector3::z());
        for (j, joint) in CJ::ALL.iter().enumerate() {
            let d = m.get(*joint) - t.get(*joint);
            let side = if joint.name().starts_with("r_") { -1.0 } else { 1.0 };
            let local = [d.dot(&forward), side * d.dot(&left), d.z];
            let entry = &mut sums[j];
            for (a, v) in local.iter().enumerate() {
                entry.0[a] += v;
                entry.1[a] += v * v;
            }
            entry.2 += d.norm();
            entry.3 += 1;
        }
    }
    sums.iter()
        .map(|(sum, squares, distance, n)| {
            let k = (*n).max(1) as f64;
            let bias = sum.map(|v| v / k);
            let spread: [f64; 3] =
                std::array::from_fn(|a| (squares[a] / k - bias[a] * bias[a]).max(0.0).sqrt());
            JointError {
                frames: *n,
                mean_mm: 1e3 * distance / k,
                bias_mm: bias.map(|v| 1e3 * v),
                spread_mm: spread.map(|v| 1e3 * v),
            }
        })
        .collect()
}

/// Whether every joint of `p` lies inside the box `min`–`max` (the workspace box: the hull
/// holds the whole person).
fn inside_box(
    p: &voxtrack_core::JointPositions,
    min: &nalgebra::Point3<f64>,
    max: &nalgebra::Point3<f64>,
) -> bool {
    p.positions.iter().all(|q| (0..3).all(|a| q[a] >= min[a] && q[a] <= max[a]))
}

/// Combines clip results.
pub fn overall(results: &[ClipResult]) -> Overall {
    let frames: usize = results.iter().map(|r| r.frames).sum();
    let with_output: Vec<(f64, &ClipResult)> =
        results.iter().map(|r| (r.report.frames_with_output as f64, r)).filter(|(w, _)| *w > 0.0).collect();
    let weight: f64 = with_output.iter().map(|(w, _)| w).sum();
    let mean = |f: &dyn Fn(&ClipResult) -> Option<f64>| {
        (weight > 0.0).then(|| with_output.iter().map(|(w, r)| w * f(r).unwrap_or(0.0)).sum::<f64>() / weight)
    };
    let in_volume: Vec<&EvalReport> = results.iter().filter_map(|r| r.in_volume.as_ref()).collect();
    let in_volume_weight: usize = in_volume.iter().map(|r| r.frames_with_output).sum();
    let in_volume_mpjpe_mm = (in_volume_weight > 0).then(|| {
        in_volume.iter().map(|r| r.frames_with_output as f64 * r.mpjpe_mm.unwrap_or(0.0)).sum::<f64>()
            / in_volume_weight as f64
    });
    let total_ms: f64 = results.iter().map(|r| r.mean_timings.total_ms() * r.track.frames.len() as f64).sum();
    let tracked: usize = results.iter().map(|r| r.track.frames.len()).sum();
    Overall {
        frames,
        mpjpe_mm: mean(&|r| r.mpjpe_mm),
        pck50: mean(&|r| r.pck50),
        lost_frames: results.iter().map(|r| r.lost_frames).sum(),
        fps: if total_ms > 0.0 { 1000.0 * tracked as f64 / total_ms } else { 0.0 },
        out_of_volume_frames: results.iter().map(|r| r.out_of_volume_frames).sum(),
        in_volume_mpjpe_mm,
        in_volume_lost_frames: in_volume.iter().map(|r| r.lost_frames).sum(),
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use nalgebra::{Point3, Vector3};
    use voxtrack_core::{CanonicalJoint as CJ, JointPositions};

    fn frame(index: usize, positions: JointPositions) -> TrackFrame {
        TrackFrame { index, time_s: index as f64 / 30.0, lost: false, positions: Some(positions) }
    }

    #[test]
    fn joint_errors_split_bias_from_spread_in_the_heading_frame() {
        // A body facing +y (its left is −x), every joint at a distinct place.
        let mut truth = JointPositions::zeros();
        for (k, j) in CJ::ALL.iter().enumerate() {
            truth.set(*j, Point3::new(0.01 * k as f64, 0.0, 0.1 + 0.1 * k as f64));
        }
        truth.set(CJ::LHip, Point3::new(-0.1, 0.0, 0.9));
        truth.set(CJ::RHip, Point3::new(0.1, 0.0, 0.9));
        // Tracked: 20 mm forward, the left wrist also 10 mm outwards (−x), the right wrist 10 mm
        // outwards (+x); the head alternately 10 mm up and down.
        let shifted = |sign: f64| {
            let mut m = truth;
            for j in CJ::ALL {
                m.set(j, truth.get(j) + Vector3::new(0.0, 0.02, 0.0));
            }
            m.set(CJ::LWrist, m.get(CJ::LWrist) + Vector3::new(-0.01, 0.0, 0.0));
            m.set(CJ::RWrist, m.get(CJ::RWrist) + Vector3::new(0.01, 0.0, 0.0));
            m.set(CJ::Head, m.get(CJ::Head) + Vector3::new(0.0, 0.0, 0.01 * sign));
            m
        };
        let truth_frames = [frame(0, truth), frame(1, truth), frame(2, truth)];
        let mut lost = frame(2, shifted(1.0));
        lost.lost = true;
        let track_frames = [frame(0, shifted(1.0)), frame(1, shifted(-1.0)), lost];
        let grid = VoxelGrid::default_workspace(16).unwrap();
        let errors = joint_errors_over(truth_frames.iter().zip(&track_frames), &grid, false);
        let close = |a: f64, b: f64| (a - b).abs() < 1e-6;
        for e in &errors {
            assert_eq!(e.frames, 2, "the lost frame is not counted");
            assert!(close(e.bias_mm[0], 20.0), "{e:?}");
        }
        let wrists = [&errors[CJ::LWrist.index()], &errors[CJ::RWrist.index()]];
        for w in wrists {
            assert!(close(w.bias_mm[1], 10.0), "outwards on both sides: {w:?}");
        }
        let head = &errors[CJ::Head.index()];
        assert!(close(head.bias_mm[2], 0.0) && close(head.spread_mm[2], 10.0), "{head:?}");
        assert!(close(head.mean_mm, (20.0f64.powi(2) + 10.0f64.powi(2)).sqrt()));
        // Inside the box only: the truth's joints reach 1.6 m up, inside the 2.2 m box.
        let inside = joint_errors_over(truth_frames.iter().zip(&track_frames), &grid, true);
        assert_eq!(inside[0].frames, 2);
    }
}
