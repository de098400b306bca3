//! Segment lengths from the data: what they are worth and what the tracker gets.
//!
//! Per clip, three trackers run in lockstep on the same rendered frames (same build, same load):
//! `stature` keeps the body the initialization sized from the stature (`shape: None`), `shape`
//! measures lengths and radii from the hull ([`TrackerConfig::shape`]), `oracle` is `stature`
//! with the truth's lengths put on its body right after each initialization (what perfect
//! lengths would give this tracker).
//! Printed per tracker: MPJPE over frames with output, frames lost (by the tracker, or over
//! 150 mm as `voxtrack eval` counts them), per-joint errors, and CPU time of this thread.
//!
//! Then the *floors*: the error of the best pose (damped least squares of the model's markers
//! onto the truth joints, every 5th tracked frame) on each body — (a) the initialization's
//! height-proportion body, (b) the oracle, lengths measured on the truth joints
//! ([`voxtrack::body::dimensions_from_joints`]), (c) the body the shape estimate found — and
//! the lengths of each.
//!
//! `RAYON_NUM_THREADS=1 cargo run --release -p voxtrack --example shape_study -- SECONDS EVERY CLIP.bvh|demo...`
//!
//! `VT_NO_ORACLE=1` leaves the oracle tracker out (faster). Clips are moved as the suite moves them: the middle of the pelvis's floor range at the box
//! centre. `VT_SHAPE="KEY=V,..."` changes the estimating tracker's
//! [`ShapeConfig`]: FRAMES, SPACING, ROUNDS, ITER, PRIOR, LMIN, LMAX, RMIN, RMAX, POINTS, INLIER, FREEL and FREER
//! (one 0 or 1 per length or radius group, in the order of `LENGTH_GROUPS` / `RADIUS_GROUPS`).

use voxtrack::body::{
    BodyDimensions, LENGTH_GROUPS, ShapeConfig, dimensions_from_joints, human_skeleton, length_group_mut,
    pose_floor,
};
use voxtrack::core::{CanonicalJoint, JointPositions};
use voxtrack::mocap::Motion;
use voxtrack::synth::{RigSpec, SceneRenderer, SynthConfig, clip_track_from_motion};
use voxtrack::{Tracker, TrackerConfig};

/// A frame counts as lost when its mean joint error exceeds this (as `voxtrack eval`).
const LOST_ERROR_MM: f64 = 150.0;
/// Every this many tracked frames is posed for the floors ([`pose_floor`]).
const FLOOR_EVERY: usize = 5;

fn thread_cpu_s() -> f64 {
    std::fs::read_to_string("/proc/thread-self/stat")
        .ok()
        .and_then(|s| {
            let fields: Vec<&str> = s.rsplit(')').next()?.split_whitespace().collect();
            Some((fields.get(11)?.parse::<f64>().ok()? + fields.get(12)?.parse::<f64>().ok()?) / 100.0)
        })
        .unwrap_or(f64::NAN)
}

fn shape_config() -> Result<ShapeConfig, String> {
    let mut c = ShapeConfig::default();
    let Ok(set) = std::env::var("VT_SHAPE") else { return Ok(c) };
    for option in set.split(',').map(str::trim).filter(|o| !o.is_empty()) {
        let (key, value) = option.split_once('=').ok_or_else(|| format!("bad option {option}"))?;
        // FREEL / FREER: one 0 or 1 per length / radius group (e.g. FREEL=1111100011).
        let mask = |out: &mut [bool]| {
            for (slot, c) in out.iter_mut().zip(value.trim().chars()) {
                *slot = c == '1';
            }
        };
        match key.trim() {
            "FREEL" => {
                mask(&mut c.free_lengths);
                continue;
            }
            "FREER" => {
                mask(&mut c.free_radii);
                continue;
            }
            _ => {}
        }
        let v: f64 = value.trim().parse().map_err(|_| format!("bad value in {option}"))?;
        match key.trim() {
            "FRAMES" => c.frames = v as usize,
            "SPACING" => c.spacing = v as usize,
            "ROUNDS" => c.rounds = v as usize,
            "ITER" => c.iterations = v as usize,
            "PRIOR" => c.prior_weight = v,
            "LMIN" => c.length_range.0 = v,
            "LMAX" => c.length_range.1 = v,
            "RMIN" => c.radius_range.0 = v,
            "RMAX" => c.radius_range.1 = v,
            "POINTS" => c.max_points = v as usize,
            "INLIER" => c.min_inlier_fraction = v,
            other => return Err(format!("unknown option {other}")),
        }
    }
    Ok(c)
}

#[derive(Default, Clone)]
struct Tally {
    frames: usize,
    tracker_lost: usize,
    over_150: usize,
    with_output: usize,
    error_sum_mm: f64,
    joint_mm: [f64; 16],
    cpu_s: f64,
}

impl Tally {
    fn add(&mut self, o: &Tally) {
        self.frames += o.frames;
        self.tracker_lost += o.tracker_lost;
        self.over_150 += o.over_150;
        self.with_output += o.with_output;
        self.error_sum_mm += o.error_sum_mm;
        self.cpu_s += o.cpu_s;
        for (a, b) in self.joint_mm.iter_mut().zip(&o.joint_mm) {
            *a += b;
        }
    }

    fn mpjpe(&self) -> f64 {
        self.error_sum_mm / self.with_output.max(1) as f64
    }

    fn line(&self, label: &str) -> String {
        format!(
            "{label:>9}: MPJPE {:6.1} mm over {} frames with output; lost {} + over 150 mm {} of {}; cpu {:.1} s",
            self.mpjpe(),
            self.with_output,
            self.tracker_lost,
            self.over_150,
            self.frames,
            self.cpu_s
        )
    }
}

/// The oracle tracker's body: the truth's lengths ([`dimensions_from_joints`]) in the groups
/// that `VT_ORACLE` (one 0 or 1 per `LENGTH_GROUPS` group; default all) names, `d`'s elsewhere.
fn oracle_dimensions(d: &BodyDimensions, truth: &[JointPositions]) -> BodyDimensions {
    if let Ok(props) = std::env::var("VT_PROPS") {
        return proportions(d, &props);
    }
    let mask: Vec<bool> =
        std::env::var("VT_ORACLE").map_or_else(|_| vec![true; 10], |m| m.chars().map(|c| c == '1').collect());
    let mut oracle = dimensions_from_joints(d, truth);
    let mut out = *d;
    for (g, on) in mask.iter().chain(std::iter::repeat(&true)).take(LENGTH_GROUPS.len()).enumerate() {
        if *on {
            for (to, from) in length_group_mut(&mut out, g).into_iter().zip(length_group_mut(&mut oracle, g))
            {
                *to = *from;
            }
        }
    }
    out
}

/// `VT_PROPS="upper_arm=0.154,forearm=0.137"`: instead of the truth's, these lengths as
/// fractions of `d`'s stature (a candidate proportion table, tried on the same frames).
fn proportions(d: &BodyDimensions, props: &str) -> BodyDimensions {
    let h = d.height_m();
    let mut out = *d;
    for option in props.split(',') {
        let Some((key, value)) = option.split_once('=') else { continue };
        let Ok(f) = value.trim().parse::<f64>() else { continue };
        let slot = match key.trim() {
            "upper_arm" => &mut out.upper_arm_m,
            "forearm" => &mut out.forearm_m,
            "thigh" => &mut out.thigh_m,
            "shin" => &mut out.shin_m,
            "shoulder_half" => &mut out.shoulder_half_width_m,
            "clavicle_drop" => &mut out.clavicle_drop_m,
            "hip_half" => &mut out.hip_half_width_m,
            "thoracic" => &mut out.thoracic_m,
            _ => continue,
        };
        *slot = f * h;
    }
    out
}

/// The lengths compared in the table: name and value of a body.
fn lengths(d: &BodyDimensions) -> [(&'static str, f64); 10] {
    [
        ("upper arm", d.upper_arm_m),
        ("forearm", d.forearm_m),
        ("hand", d.hand_m),
        ("thigh", d.thigh_m),
        ("shin", d.shin_m),
        ("shoulder half", d.shoulder_half_width_m),
        ("clavicle drop", d.clavicle_drop_m),
        ("hip half", d.hip_half_width_m),
        ("hip→spine", d.pelvis_up_m + d.lumbar_m),
        ("spine→neck", d.thoracic_m),
    ]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let usage = "usage: shape_study SECONDS EVERY CLIP.bvh|demo...";
    let seconds: f64 = args.next().ok_or(usage)?.parse()?;
    let every: usize = args.next().ok_or(usage)?.parse::<usize>()?.max(1);
    let shape = shape_config()?;
    let labels = ["stature", "shape", "oracle"];
    let mut totals = [Tally::default(), Tally::default(), Tally::default()];
    let mut floor_totals = [(0.0, 0usize); 3];
    for path in args {
        let motion =
            if path == "demo" { voxtrack::synth::demo_choreography() } else { Motion::from_bvh_file(&path)? };
        let fps = motion.fps();
        let frames = ((seconds * fps).round() as usize).clamp(1, motion.frame_count().max(1));
        let mut clip = clip_track_from_motion(&motion)?;
        let base = TrackerConfig::with_resolution(128)?;
        let centre = nalgebra::center(&base.grid.min_m(), &base.grid.max_m());
        // The middle of the pelvis's floor range over the frames used, at the box centre.
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for f in clip.frames.iter().take(frames) {
            let p = f.joints.get(CanonicalJoint::Pelvis);
            (lo, hi) = ([lo[0].min(p.x), lo[1].min(p.y)], [hi[0].max(p.x), hi[1].max(p.y)]);
        }
        if lo[0].is_finite() && lo[1].is_finite() {
            let mid = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])];
            let shift = nalgebra::Vector3::new(centre.x - mid[0], centre.y - mid[1], 0.0);
            for f in &mut clip.frames {
                f.joints.positions.iter_mut().for_each(|p| *p += shift);
                f.left_toe.iter_mut().chain(f.right_toe.iter_mut()).for_each(|p| *p += shift);
            }
        }
        let synth = SynthConfig {
            rig: RigSpec { camera_count: 4, width_px: 640, height_px: 480, ..RigSpec::default() },
            frames: Some(frames),
            seed: 1,
            ..SynthConfig::default()
        };
        let mut renderer = SceneRenderer::new(synth, clip)?;
        let plates = renderer.background_plates();
        let mut trackers = Vec::new();
        // The oracle tracker: the stature's tracker whose body gets the truth's lengths (and
        // keeps its measured radii) right after each initialization.
        let all_truth: Vec<JointPositions> = (0..renderer.frame_count())
            .step_by(every)
            .map(|k| renderer.truth(k))
            .collect::<Result<_, _>>()?;
        let kinds: &[bool] =
            if std::env::var("VT_NO_ORACLE").is_ok() { &[false, true] } else { &[false, true, false] };
        for &with_shape in kinds {
            let config = TrackerConfig { shape: with_shape.then_some(shape), ..base.clone() };
            let mut tracker = Tracker::new(renderer.rig(), config)?;
            tracker.learn_background(&plates)?;
            trackers.push(tracker);
        }
        let mut tallies = [Tally::default(), Tally::default(), Tally::default()];
        let mut first_dims: [Option<BodyDimensions>; 3] = [None, None, None];
        let mut truths = Vec::new();
        let mut rendered = renderer.blank_frame();
        for (n, index) in (0..renderer.frame_count()).step_by(every).enumerate() {
            renderer.render_into(index, &mut rendered)?;
            let truth = rendered.truth;
            if n % FLOOR_EVERY == 0 {
                truths.push(truth);
            }
            for (k, tracker) in trackers.iter_mut().enumerate() {
                let cpu = thread_cpu_s();
                let mut state = tracker.step(&rendered.frame_set)?;
                if k == 2
                    && state.initialized
                    && let (Some(d), Some(model), Some(q)) =
                        (tracker.dimensions().copied(), tracker.skeleton().cloned(), state.pose.clone())
                {
                    let mut oracle = human_skeleton(&oracle_dimensions(&d, &all_truth))?;
                    for (bone, start) in oracle.bones_mut().iter_mut().zip(model.bones()) {
                        bone.radius_m = start.radius_m;
                    }
                    state.joints = Some(oracle.canonical_positions(&oracle.forward(&q)));
                    tracker.set_subject(oracle, q);
                }
                let t = &mut tallies[k];
                t.cpu_s += thread_cpu_s() - cpu;
                t.frames += 1;
                t.tracker_lost += usize::from(state.lost);
                if first_dims[k].is_none() {
                    first_dims[k] = tracker.dimensions().copied();
                }
                if let Some(j) = &state.joints {
                    let e: Vec<f64> =
                        j.positions.iter().zip(&truth.positions).map(|(a, b)| 1e3 * (a - b).norm()).collect();
                    let mean = e.iter().sum::<f64>() / 16.0;
                    t.over_150 += usize::from(mean > LOST_ERROR_MM);
                    t.with_output += 1;
                    t.error_sum_mm += mean;
                    t.joint_mm.iter_mut().zip(&e).for_each(|(s, v)| *s += v);
                }
            }
        }
        println!("== {path} ({} tracked frames)", tallies[0].frames);
        for (k, t) in tallies.iter().enumerate() {
            println!("{}", t.line(labels[k]));
            totals[k].add(t);
        }
        let per_joint: Vec<String> = CanonicalJoint::ALL
            .iter()
            .enumerate()
            .map(|(j, joint)| {
                let [a, b, c] =
                    [0, 1, 2].map(|k| tallies[k].joint_mm[j] / tallies[k].with_output.max(1) as f64);
                format!("{} {a:.0}/{b:.0}/{c:.0}", joint.name())
            })
            .collect();
        println!("  per joint (stature/shape/oracle, mm): {}", per_joint.join(", "));
        let Some(stature) = first_dims[0] else {
            println!("  (never initialized: no floors)");
            continue;
        };
        let oracle = dimensions_from_joints(&stature, &truths);
        let estimated = trackers[1].shape_estimated().then(|| trackers[1].dimensions().copied()).flatten();
        let bodies = [
            ("height proportions", Some(stature)),
            ("oracle lengths", Some(oracle)),
            ("estimated", estimated),
        ];
        for (i, (name, d)) in bodies.iter().enumerate() {
            let Some(d) = d else {
                println!("  floor {name:>18}: (no estimate)");
                continue;
            };
            let per_joint = pose_floor(d, &truths)?.map(|e| 1e3 * e);
            let mean = per_joint.iter().sum::<f64>() / 16.0;
            floor_totals[i].0 += mean;
            floor_totals[i].1 += 1;
            let worst: Vec<String> = {
                let mut v: Vec<(usize, f64)> = per_joint.iter().copied().enumerate().collect();
                v.sort_by(|a, b| b.1.total_cmp(&a.1));
                v.iter().take(4).map(|(j, e)| format!("{} {e:.0}", CanonicalJoint::ALL[*j].name())).collect()
            };
            println!("  floor {name:>18}: {mean:5.1} mm (worst: {})", worst.join(", "));
        }
        let row = |d: &BodyDimensions| -> String {
            lengths(d).iter().map(|(_, v)| format!("{:5.0}", v * 1e3)).collect::<Vec<_>>().join(" ")
        };
        let names: Vec<String> = lengths(&stature).iter().map(|(n, _)| format!("{n:>5.5}")).collect();
        println!("  lengths (mm)        {}", names.join(" "));
        for (name, d) in &bodies {
            if let Some(d) = d {
                println!("  {name:>18}: {}", row(d));
            }
        }
    }
    println!("== overall");
    for (k, t) in totals.iter().enumerate() {
        println!("{}", t.line(labels[k]));
    }
    for ((name, _), (sum, n)) in
        [("height proportions", ()), ("oracle lengths", ()), ("estimated", ())].iter().zip(floor_totals)
    {
        println!("  mean floor {name:>18}: {:5.1} mm over {n} clips", sum / n.max(1) as f64);
    }
    let per_joint: Vec<String> = CanonicalJoint::ALL
        .iter()
        .enumerate()
        .map(|(j, joint)| {
            let [a, b, c] = [0, 1, 2].map(|k| totals[k].joint_mm[j] / totals[k].with_output.max(1) as f64);
            format!("{} {a:.0}/{b:.0}/{c:.0}", joint.name())
        })
        .collect();
    println!("  per joint (stature/shape/oracle, mm): {}", per_joint.join(", "));
    Ok(())
}
