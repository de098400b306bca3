//! Where the motion prediction helps and where it does not: tracks clips with several trackers
//! in lockstep on the same rendered frames (so every figure is from the same run): without
//! prediction, with the default prediction and, when any `VT_*` option is set, with that
//! variant. Per tracker: MPJPE, lost frames (lost or over 150 mm, as `voxtrack eval` counts
//! them) and, for the predicting trackers, the per-joint error of the fit's start pose (the
//! prediction) against the error of the last fitted pose (what the fit would start from
//! without prediction), both against the truth of the new frame.
//!
//! `cargo run --release -p voxtrack --example predict_study -- SECONDS EVERY CLIP.bvh|demo...`
//!
//! Variants: `VT_SET="DAMP=5;INITRACE=0,ACC=5"` (`;` between variants, `,` between options of
//! one; unset options keep the defaults of `PredictionConfig`). Keys: ACC, ROOTACC, FITSIG,
//! FLOOR, GOALS, HEADGOAL, GOALW, GOALNIS, FEATURES, GATE, ADAPT, DAMP (velocity damping rate,
//! 1/s), MOTIONQ (s > 0: the per-DOF densities measured from motion capture, times s),
//! INITRACE (tracked frames after an initialization that race a fresh one), RATESIG;
//! NOPREDICT=1 makes the variant a tracker without prediction (with its other options).
//! VT_HIDE=S hides the hands' skin for VT_HIDE_S (default 0.5) seconds from second S (S < 0:
//! in the window where the hands are furthest from the body) and reports the frames until
//! each tracker's error is back to usual after they return. VT_PERJOINT=1 prints the
//! per-joint table, VT_HEAD=1 the head feature's errors per clip, VT_FRAMES=1 every lost
//! frame. CPU times are this thread's: run with `RAYON_NUM_THREADS=1` so that the tracker's
//! parallel stages run on it too.

use nalgebra::{Matrix3, Point3, Vector3};
use voxtrack::core::{CanonicalJoint, JointPositions};
use voxtrack::mocap::Motion;
use voxtrack::prediction::PredictionConfig;
use voxtrack::synth::{RigSpec, SceneRenderer, SynthConfig, clip_track_from_motion};
use voxtrack::{Tracker, TrackerConfig};

/// A frame counts as lost when its mean joint error exceeds this (as `voxtrack eval`).
const LOST_ERROR_MM: f64 = 150.0;

fn env(name: &str) -> Option<f64> {
    std::env::var(name).ok().and_then(|v| v.parse::<f64>().ok())
}

/// Applies one `KEY=VALUE` option to `p`; false when the key is unknown.
fn apply(p: &mut PredictionConfig, key: &str, v: f64) -> bool {
    match key {
        "ACC" => p.angle_accel_density = v,
        "ROOTACC" => p.root_accel_density = v,
        "FITSIG" => p.fit_sigma_rad = v,
        "FLOOR" => p.feature_floor_sigma_m = v,
        "GOALS" => p.feature_goals = v > 0.0,
        "HEADGOAL" => p.head_goal = v > 0.0,
        "GOALW" => p.feature_goal_weight = v,
        "GOALNIS" => p.feature_goal_max_nis = v,
        "FEATURES" => p.features = v > 0.0,
        "GATE" => p.feature_gate_probability = (v > 0.0).then_some(v),
        "ADAPT" => p.adaptive = v > 0.0,
        "DAMP" => p.velocity_damping_per_s = v,
        "INITRACE" => p.race_after_init_frames = v.max(0.0) as usize,
        "NOPREDICT" => {}
        "MOTIONQ" => {
            p.motion_accel_densities = v > 0.0;
            p.motion_accel_scale = v;
        }
        "RATESIG" => p.initial_rate_sigma_rad_s = v,
        _ => return false,
    }
    true
}

/// The variants of `VT_SET` (`;` between variants, `,` between `KEY=VALUE` options of one).
fn variants() -> Result<Vec<(String, PredictionConfig)>, String> {
    let Ok(set) = std::env::var("VT_SET") else { return Ok(Vec::new()) };
    let mut out = Vec::new();
    for variant in set.split(';').map(str::trim).filter(|v| !v.is_empty()) {
        let mut p = PredictionConfig::default();
        for option in variant.split(',') {
            let (key, value) = option.split_once('=').ok_or_else(|| format!("bad option {option}"))?;
            let v: f64 = value.trim().parse().map_err(|_| format!("bad value in {option}"))?;
            if !apply(&mut p, key.trim(), v) {
                return Err(format!("unknown option {key}"));
            }
        }
        out.push((variant.to_string(), p));
    }
    Ok(out)
}

fn joint_errors_mm(a: &JointPositions, b: &JointPositions) -> Vec<f64> {
    a.positions.iter().zip(&b.positions).map(|(x, y)| 1e3 * (x - y).norm()).collect()
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

#[derive(Default, Clone)]
struct Tally {
    frames: usize,
    lost: usize,
    tracker_lost: usize,
    error_sum_mm: f64,
    with_output: usize,
    /// Start-pose errors per joint: prediction, last fitted pose; and the frames counted.
    start_predicted_mm: Vec<f64>,
    start_last_mm: Vec<f64>,
    starts: usize,
    cpu_s: f64,
    /// Per tracked frame: index and mean joint error (mm, `None` when lost).
    frame_errors_mm: Vec<(usize, Option<f64>)>,
    /// Head feature in the truth's head frame (relative to the head joint) per frame.
    head_offsets_m: Vec<Vector3<f64>>,
    /// Hand feature errors against the truth's hand skin points (m).
    hand_errors_m: Vec<f64>,
    /// Output error per joint (mm), summed over the frames with output.
    output_joint_mm: Vec<f64>,
    /// Recovery after the hidden window: (clips recovered, sum of frames, clips tested).
    recovery: (usize, usize, usize),
}

impl Tally {
    fn add(&mut self, other: &Tally) {
        self.frames += other.frames;
        self.lost += other.lost;
        self.tracker_lost += other.tracker_lost;
        self.error_sum_mm += other.error_sum_mm;
        self.with_output += other.with_output;
        self.starts += other.starts;
        self.cpu_s += other.cpu_s;
        self.hand_errors_m.extend_from_slice(&other.hand_errors_m);
        if self.output_joint_mm.is_empty() {
            self.output_joint_mm.resize(other.output_joint_mm.len(), 0.0);
        }
        for (a, b) in self.output_joint_mm.iter_mut().zip(&other.output_joint_mm) {
            *a += b;
        }
        self.recovery.0 += other.recovery.0;
        self.recovery.1 += other.recovery.1;
        self.recovery.2 += other.recovery.2;
        for (v, o) in [
            (&mut self.start_predicted_mm, &other.start_predicted_mm),
            (&mut self.start_last_mm, &other.start_last_mm),
        ] {
            if v.is_empty() {
                v.resize(o.len(), 0.0);
            }
            for (a, b) in v.iter_mut().zip(o) {
                *a += b;
            }
        }
    }
    fn mpjpe(&self) -> f64 {
        self.error_sum_mm / self.with_output.max(1) as f64
    }
}

/// The truth's head frame (columns forward, left, up; up = neck → head, left = right → left
/// shoulder made orthogonal), as in voxtrack-features' accuracy example.
fn head_frame(truth: &JointPositions) -> Matrix3<f64> {
    let up = (truth.get(CanonicalJoint::Head) - truth.get(CanonicalJoint::Neck))
        .try_normalize(1e-9)
        .unwrap_or_else(Vector3::z);
    let across = truth.get(CanonicalJoint::LShoulder) - truth.get(CanonicalJoint::RShoulder);
    let left = (across - up * across.dot(&up)).try_normalize(1e-9).unwrap_or_else(Vector3::x);
    Matrix3::from_columns(&[left.cross(&up), left, up])
}

/// The truth's hand skin point: the wrist moved along elbow → wrist.
fn hand_skin(truth: &JointPositions, elbow: CanonicalJoint, wrist: CanonicalJoint) -> Point3<f64> {
    let (e, w) = (truth.get(elbow), truth.get(wrist));
    w + (w - e).try_normalize(1e-9).unwrap_or_else(Vector3::zeros)
        * voxtrack::prediction::HAND_SKIN_BEYOND_WRIST_M
}

fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    if values.is_empty() { f64::NAN } else { values[values.len() / 2] }
}

/// Frames after the hidden window `start..end` until the error is back to usual (the
/// definition of `voxtrack::suite::recovery_frames`): the first tracked frame at or after
/// `end` within `1.25 ×` (median error of the frames from 1 s to `start`) `+ 10 mm`.
fn recovery_frames(errors: &[(usize, Option<f64>)], start: usize, end: usize, fps: f64) -> Option<usize> {
    let warm = fps.round() as usize;
    let mut before: Vec<f64> =
        errors.iter().filter(|(i, _)| *i >= warm && *i < start).filter_map(|(_, e)| *e).collect();
    if before.is_empty() {
        return None;
    }
    let threshold = 1.25 * median(&mut before) + 10.0;
    errors.iter().filter(|(i, _)| *i >= end).position(|(_, e)| e.is_some_and(|e| e <= threshold))
}

/// How far the hands are from the body's vertical axis (m, both hands summed).
fn hands_away_m(truth: &JointPositions) -> f64 {
    let axis = truth.get(CanonicalJoint::Pelvis);
    [CanonicalJoint::LWrist, CanonicalJoint::RWrist]
        .iter()
        .map(|&j| {
            let d = truth.get(j) - axis;
            (d.x * d.x + d.y * d.y).sqrt()
        })
        .sum()
}

/// The window of `length` frames, starting after the first two seconds and ending half a second
/// before the clip's `frames` do, in which the hands are furthest from the body on average
/// (the arms away from the body: the voxels alone hold them least).
fn arms_away_window(
    motion: &Motion,
    frames: usize,
    length: usize,
) -> Result<(usize, usize), Box<dyn std::error::Error>> {
    let renderer = SceneRenderer::new(SynthConfig::default(), clip_track_from_motion(motion)?)?;
    let fps = renderer.fps();
    let away: Vec<f64> = (0..frames.min(renderer.frame_count()))
        .map(|k| renderer.truth(k).map(|t| hands_away_m(&t)))
        .collect::<Result<_, _>>()?;
    // One second of warm-up and one of usual error before the window (see recovery_frames).
    let first = (2.0 * fps).round() as usize;
    let last = away.len().saturating_sub(length + (0.5 * fps).round() as usize);
    let best = (first..last.max(first + 1))
        .max_by(|&a, &b| {
            let mean = |s: usize| away.get(s..s + length).map_or(0.0, |w| w.iter().sum::<f64>());
            mean(a).total_cmp(&mean(b))
        })
        .unwrap_or(first);
    Ok((best, best + length))
}

/// This thread's CPU time (s).
fn thread_cpu_s() -> f64 {
    std::fs::read_to_string("/proc/thread-self/stat")
        .ok()
        .and_then(|s| {
            let rest = s.rsplit(')').next()?.split_whitespace().collect::<Vec<_>>();
            // Fields after the name: state is index 0; utime 11, stime 12 (clock ticks).
            let ticks = rest.get(11)?.parse::<f64>().ok()? + rest.get(12)?.parse::<f64>().ok()?;
            Some(ticks / 100.0)
        })
        .unwrap_or(f64::NAN)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let usage = "usage: predict_study SECONDS EVERY CLIP.bvh|demo...";
    let seconds: f64 = args.next().ok_or(usage)?.parse()?;
    let every: usize = args.next().ok_or(usage)?.parse::<usize>()?.max(1);
    let per_joint = env("VT_PERJOINT").is_some_and(|v| v > 0.0);
    let mut configs: Vec<(String, Option<PredictionConfig>)> =
        vec![("no-predict".into(), None), ("predict".into(), Some(PredictionConfig::default()))];
    let mut without_prediction = Vec::new();
    for (label, p) in variants()? {
        without_prediction.push(label.contains("NOPREDICT=1"));
        configs.push((label, Some(p)));
    }
    let mut totals = vec![Tally::default(); configs.len()];
    for path in args {
        let motion =
            if path == "demo" { voxtrack::synth::demo_choreography() } else { Motion::from_bvh_file(&path)? };
        let fps = motion.fps();
        let frames = ((seconds * fps).round() as usize).clamp(1, motion.frame_count().max(1));
        let hide_frames = (env("VT_HIDE_S").unwrap_or(0.5) * fps).round().max(1.0) as usize;
        let hidden = match env("VT_HIDE") {
            Some(start_s) if start_s < 0.0 => Some(arms_away_window(&motion, frames, hide_frames)?),
            Some(start_s) => {
                let start = (start_s * fps).round().max(0.0) as usize;
                Some((start, start + hide_frames))
            }
            None => None,
        };
        let synth = SynthConfig {
            rig: RigSpec { camera_count: 4, width_px: 640, height_px: 480, ..RigSpec::default() },
            frames: Some(frames),
            seed: 1,
            hide_hand_skin_frames: hidden,
            ..SynthConfig::default()
        };
        let mut renderer = SceneRenderer::new(synth, clip_track_from_motion(&motion)?)?;
        let plates = renderer.background_plates();
        let mut trackers = Vec::new();
        for (label, prediction) in &configs {
            let mut config = TrackerConfig::with_resolution(128)?;
            config.predict = prediction.is_some();
            // A variant with NOPREDICT=1: its options, prediction off (for options that act
            // without the filter too).
            if configs
                .iter()
                .position(|(l, _)| l == label)
                .is_some_and(|i| i >= 2 && without_prediction.get(i - 2).copied().unwrap_or(false))
            {
                config.predict = false;
            }
            if let Some(p) = prediction {
                config.prediction = *p;
            }
            let mut tracker = Tracker::new(renderer.rig(), config)?;
            tracker.learn_background(&plates)?;
            trackers.push(tracker);
        }
        let mut tallies = vec![Tally::default(); configs.len()];
        let mut last_joints: Vec<Option<JointPositions>> = vec![None; configs.len()];
        let mut rendered = renderer.blank_frame();
        for index in (0..renderer.frame_count()).step_by(every) {
            renderer.render_into(index, &mut rendered)?;
            let truth = rendered.truth;
            for (k, tracker) in trackers.iter_mut().enumerate() {
                let cpu = thread_cpu_s();
                let state = tracker.step(&rendered.frame_set)?;
                let t = &mut tallies[k];
                t.cpu_s += thread_cpu_s() - cpu;
                t.frames += 1;
                t.tracker_lost += usize::from(state.lost);
                let per_joint = state.joints.as_ref().map(|j| joint_errors_mm(j, &truth));
                if let Some(e) = &per_joint {
                    if t.output_joint_mm.is_empty() {
                        t.output_joint_mm = vec![0.0; e.len()];
                    }
                    for (a, b) in t.output_joint_mm.iter_mut().zip(e) {
                        *a += b;
                    }
                }
                let error = per_joint.as_deref().map(mean);
                if env("VT_FRAMES").is_some_and(|v| v > 0.0) && error.is_none_or(|e| e > LOST_ERROR_MM) {
                    let worst = per_joint.as_ref().map_or_else(String::new, |e| {
                        let mut order: Vec<usize> = (0..e.len()).collect();
                        order.sort_by(|&a, &b| e[b].total_cmp(&e[a]));
                        order
                            .iter()
                            .take(4)
                            .map(|&j| format!("{} {:.0}", CanonicalJoint::ALL[j].name(), e[j]))
                            .collect::<Vec<_>>()
                            .join(", ")
                    });
                    let verdicts: Vec<String> = state
                        .features
                        .iter()
                        .map(|v| match (v.present, v.accepted) {
                            (false, _) => "-".to_string(),
                            (true, a) => {
                                format!("{}{:.0}", if a { "A" } else { "R" }, v.nis.unwrap_or(f64::NAN))
                            }
                        })
                        .collect();
                    let hand_errors: Vec<String> = tracker.features().map_or_else(Vec::new, |f| {
                        [
                            (f.left_hand, CanonicalJoint::LElbow, CanonicalJoint::LWrist),
                            (f.right_hand, CanonicalJoint::RElbow, CanonicalJoint::RWrist),
                        ]
                        .iter()
                        .map(|(h, e, w)| {
                            h.map_or("-".into(), |h| {
                                format!("{:.0}", 1e3 * (h.position - hand_skin(&truth, *e, *w)).norm())
                            })
                        })
                        .collect()
                    });
                    println!(
                        "  frame {index:4} {:10} {:6.0} mm init {} features {} hand feature errors {} worst: {worst}",
                        configs[k].0,
                        error.unwrap_or(f64::NAN),
                        state.initialized,
                        verdicts.join("/"),
                        hand_errors.join("/")
                    );
                }
                match error {
                    Some(e) => {
                        t.error_sum_mm += e;
                        t.with_output += 1;
                        t.lost += usize::from(e > LOST_ERROR_MM);
                    }
                    None => t.lost += 1,
                }
                t.frame_errors_mm.push((index, error));
                if let Some(found) = tracker.features() {
                    if let Some(head) = found.head {
                        let offset = head_frame(&truth).transpose()
                            * (head.position - truth.get(CanonicalJoint::Head));
                        t.head_offsets_m.push(offset);
                    }
                    let hands = [
                        (found.left_hand, CanonicalJoint::LElbow, CanonicalJoint::LWrist),
                        (found.right_hand, CanonicalJoint::RElbow, CanonicalJoint::RWrist),
                    ];
                    for (hand, elbow, wrist) in hands {
                        if let Some(hand) = hand {
                            t.hand_errors_m.push((hand.position - hand_skin(&truth, elbow, wrist)).norm());
                        }
                    }
                }
                if !state.initialized
                    && let (Some(predicted), Some(last), Some(skeleton)) =
                        (&state.predicted_pose, &last_joints[k], tracker.skeleton())
                {
                    let mut q = predicted.clone();
                    skeleton.clamp(&mut q);
                    let start = skeleton.canonical_positions(&skeleton.forward(&q));
                    let ep = joint_errors_mm(&start, &truth);
                    let el = joint_errors_mm(last, &truth);
                    if t.start_predicted_mm.is_empty() {
                        t.start_predicted_mm = vec![0.0; ep.len()];
                        t.start_last_mm = vec![0.0; el.len()];
                    }
                    for j in 0..ep.len() {
                        t.start_predicted_mm[j] += ep[j];
                        t.start_last_mm[j] += el[j];
                    }
                    t.starts += 1;
                }
                last_joints[k] = state.joints;
            }
        }
        let name = path.rsplit('/').next().unwrap_or(&path).to_string();
        if let Some((start, end)) = hidden {
            println!("{name}: hands hidden in frames {start}..{end}");
        }
        let mut head_lines = Vec::new();
        for t in &mut tallies {
            if let Some((start, end)) = hidden {
                t.recovery.2 += 1;
                if let Some(k) = recovery_frames(&t.frame_errors_mm, start, end, fps) {
                    t.recovery.0 += 1;
                    t.recovery.1 += k;
                }
            }
            // Head: against the head joint, and against the head joint moved by this clip's mean
            // offset of the feature in the head frame (a truth that means "the face's skin").
            if !t.head_offsets_m.is_empty() {
                let n = t.head_offsets_m.len() as f64;
                let mean_offset = t.head_offsets_m.iter().sum::<Vector3<f64>>() / n;
                let mut joint: Vec<f64> = t.head_offsets_m.iter().map(|o| o.norm()).collect();
                let mut skin: Vec<f64> = t.head_offsets_m.iter().map(|o| (o - mean_offset).norm()).collect();
                head_lines.push(format!(
                    "head median {:.0} mm vs joint, {:.0} mm vs clip-mean skin point (offset fwd/left/up {:.0}/{:.0}/{:.0} mm)",
                    1e3 * median(&mut joint),
                    1e3 * median(&mut skin),
                    1e3 * mean_offset.x,
                    1e3 * mean_offset.y,
                    1e3 * mean_offset.z
                ));
            }
        }
        let line: Vec<String> = configs
            .iter()
            .zip(&tallies)
            .map(|((label, _), t)| {
                let start = if t.starts > 0 {
                    format!(
                        " start {:.0}/{:.0}",
                        mean(&t.start_predicted_mm) / t.starts as f64,
                        mean(&t.start_last_mm) / t.starts as f64
                    )
                } else {
                    String::new()
                };
                let recovery = match (hidden, t.recovery) {
                    (Some(_), (1, k, _)) => format!(" recovered {k}"),
                    (Some(_), _) => " not recovered".to_string(),
                    _ => String::new(),
                };
                format!("{label} {:.1} mm lost {}{start}{recovery}", t.mpjpe(), t.lost)
            })
            .collect();
        println!("{name:48} {}", line.join(" | "));
        if env("VT_HEAD").is_some_and(|v| v > 0.0) {
            for l in &head_lines {
                println!("    {l}");
            }
        }
        for (total, t) in totals.iter_mut().zip(&tallies) {
            total.add(t);
        }
    }
    let base_lost = totals[0].lost.max(1) as f64;
    let base_cpu = totals[0].cpu_s;
    for ((label, _), t) in configs.iter().zip(&totals) {
        println!(
            "{label:10} overall {:.1} mm, lost {} of {} (tracker-lost {}), lost ratio vs no-predict {:.2}, CPU {:.1} s ({:.2}x no-predict)",
            t.mpjpe(),
            t.lost,
            t.frames,
            t.tracker_lost,
            t.lost as f64 / base_lost,
            t.cpu_s,
            t.cpu_s / base_cpu.max(1e-9)
        );
        if let Some(head) = CanonicalJoint::ALL.iter().position(|&j| j == CanonicalJoint::Head) {
            println!(
                "           head joint output error {:.1} mm (mean)",
                t.output_joint_mm.get(head).copied().unwrap_or(f64::NAN) / t.with_output.max(1) as f64
            );
        }
        if !t.hand_errors_m.is_empty() {
            let mut hands = t.hand_errors_m.clone();
            println!(
                "           hand features median {:.1} mm against the skin points",
                1e3 * median(&mut hands)
            );
        }
        if t.recovery.2 > 0 {
            println!(
                "           hidden hands: recovered in {} of {} clips, mean {:.1} frames after they return",
                t.recovery.0,
                t.recovery.2,
                t.recovery.1 as f64 / t.recovery.0.max(1) as f64
            );
        }
        if t.starts > 0 {
            println!(
                "           start pose error (mean over joints, {} frames): prediction {:.1} mm, last fitted pose {:.1} mm",
                t.starts,
                mean(&t.start_predicted_mm) / t.starts as f64,
                mean(&t.start_last_mm) / t.starts as f64
            );
            if per_joint {
                for (j, joint) in CanonicalJoint::ALL.iter().enumerate() {
                    println!(
                        "             {:12} prediction {:6.1}  last {:6.1}  output {:6.1}",
                        joint.name(),
                        t.start_predicted_mm.get(j).copied().unwrap_or(f64::NAN) / t.starts as f64,
                        t.start_last_mm.get(j).copied().unwrap_or(f64::NAN) / t.starts as f64,
                        t.output_joint_mm.get(j).copied().unwrap_or(f64::NAN) / t.with_output.max(1) as f64
                    );
                }
            }
        }
    }
    Ok(())
}
