//! Adapting `voxtrack-mocap` motions to the renderer, and the embedded demo choreography.

use crate::SynthError;
use crate::avatar::DriveFrame;
use crate::scene::ClipTrack;
use voxtrack_mocap::Motion;

/// Toe joint names tried, in order, per side (CMU files here, cgspeed CMU, Bandai Namco).
const LEFT_TOE_NAMES: [&str; 3] = ["LeftToe", "LeftToeBase", "Toes_L"];
/// See [`LEFT_TOE_NAMES`].
const RIGHT_TOE_NAMES: [&str; 3] = ["RightToe", "RightToeBase", "Toes_R"];
/// Head joint names tried (CMU and Bandai Namco both say `Head`).
const HEAD_NAMES: [&str; 1] = ["Head"];

fn motion_err(motion: &Motion, e: impl std::fmt::Display) -> SynthError {
    SynthError::Motion { source_name: motion.source_name().to_owned(), message: e.to_string() }
}

/// Evaluates a motion once per frame into what the renderer needs: the canonical joints
/// (through the mocap crate's table for the clip's skeleton) and the toes when present.
pub fn clip_track_from_motion(motion: &Motion) -> Result<ClipTrack, SynthError> {
    if motion.canonical_map().is_none() {
        return Err(motion_err(
            motion,
            "unknown skeleton: no canonical joint table (need CMU or Bandai Namco joint names)",
        ));
    }
    let find = |names: &[&str]| names.iter().find_map(|n| motion.joint_index(n));
    let (left_toe, right_toe) = (find(&LEFT_TOE_NAMES), find(&RIGHT_TOE_NAMES));
    let head = find(&HEAD_NAMES);
    let mut frames = Vec::with_capacity(motion.frame_count());
    for f in 0..motion.frame_count() {
        let transforms = motion.world_transforms(f).map_err(|e| motion_err(motion, e))?;
        let positions: Vec<_> = transforms.iter().map(|t| Point3::from(t.translation.vector)).collect();
        let joints = motion.canonical_positions(f).map_err(|e| motion_err(motion, e))?;
        if !joints.is_finite() {
            return Err(motion_err(motion, format!("frame {f}: non-finite joint position")));
        }
        frames.push(DriveFrame {
            joints,
            left_toe: left_toe.and_then(|i| positions.get(i).copied()),
            right_toe: right_toe.and_then(|i| positions.get(i).copied()),
            head_rotation: head.and_then(|i| transforms.get(i)).map(|t| t.rotation),
        });
    }
    Ok(ClipTrack { name: motion.source_name().to_owned(), frame_time_secs: motion.frame_time_secs(), frames })
}

// ---------------------------------------------------------------------------------------
// The embedded choreography.
// ---------------------------------------------------------------------------------------

/// Frame rate of the embedded choreography.
pub const DEMO_FPS: f64 = 30.0;
/// Duration of the embedded choreography, seconds.
pub const DEMO_DURATION_SECS: f64 = 25.5;
/// Metres per BVH unit of the choreography's skeleton (the CMU unit, so that the mocap crate
/// reads a written copy back at the same size).
const UNIT_M: f64 = voxtrack_mocap::skeletons::CMU_METRES_PER_UNIT;
/// Height of the toe joints above the floor when planted, metres.
const TOE_CLEARANCE_M: f64 = 0.028;
/// Height of the ankle joints above the floor when planted, metres.
const ANKLE_CLEARANCE_M: f64 = 0.075;
/// Radius of the walked circle, metres (it passes through the origin).
const CIRCLE_RADIUS_M: f64 = 0.6;
/// Gait cycle frequency (two steps), hertz.
const GAIT_CYCLE_HZ: f64 = 0.9;

use nalgebra::{Point3, UnitQuaternion, Vector3};
use voxtrack_mocap::{BvhJoint, Channel, MotionOptions};

/// The choreography's skeleton: CMU joint names (as the shared CMU files), rest pose
/// standing with arms down, facing BVH +z. Proportions are the MakeHuman rig's × 1.05
/// (a 1.75 m performer), so the mesh avatar needs no stretching.
/// Entries: (name, parent, offset in metres, BVH y up).
const DEMO_SKELETON: [(&str, Option<usize>, [f64; 3]); 31] = [
    ("Hips", None, [0.0, 0.0, 0.0]),
    ("LHipJoint", Some(0), [0.0, 0.0, 0.0]),
    ("LeftHip", Some(1), [0.106, -0.008, 0.0]),
    ("LeftKnee", Some(2), [0.0, -0.41, 0.0]),
    ("LeftAnkle", Some(3), [0.0, -0.426, 0.0]),
    ("LeftToe", Some(4), [0.0, -0.047, 0.13]),
    ("LeftToe_end", Some(5), [0.0, 0.0, 0.07]),
    ("RHipJoint", Some(0), [0.0, 0.0, 0.0]),
    ("RightHip", Some(7), [-0.106, -0.008, 0.0]),
    ("RightKnee", Some(8), [0.0, -0.41, 0.0]),
    ("RightAnkle", Some(9), [0.0, -0.426, 0.0]),
    ("RightToe", Some(10), [0.0, -0.047, 0.13]),
    ("RightToe_end", Some(11), [0.0, 0.0, 0.07]),
    ("lowerback", Some(0), [0.0, 0.0, 0.0]),
    ("Chest", Some(13), [0.0, 0.205, 0.0]),
    ("Chest2", Some(14), [0.0, 0.205, 0.0]),
    ("lowerneck", Some(15), [0.0, 0.0, 0.0]),
    ("Neck", Some(16), [0.0, 0.157, 0.0]),
    ("Head", Some(17), [0.0, 0.106, 0.0]),
    ("Head_end", Some(18), [0.0, 0.155, 0.0]),
    ("LeftCollar", Some(15), [0.0, 0.0, 0.0]),
    ("LeftShoulder", Some(20), [0.179, 0.058, 0.0]),
    ("LeftElbow", Some(21), [0.0, -0.254, 0.0]),
    ("LeftWrist", Some(22), [0.0, -0.251, 0.0]),
    ("LFingers", Some(23), [0.0, -0.09, 0.0]),
    ("LFingers_end", Some(24), [0.0, -0.06, 0.0]),
    ("RightCollar", Some(15), [0.0, 0.0, 0.0]),
    ("RightShoulder", Some(26), [-0.179, 0.058, 0.0]),
    ("RightElbow", Some(27), [0.0, -0.254, 0.0]),
    ("RightWrist", Some(28), [0.0, -0.251, 0.0]),
    ("RFingers", Some(29), [0.0, -0.09, 0.0]),
];

const HIPS: usize = 0;
const L_HIP: usize = 2;
const L_KNEE: usize = 3;
const L_ANKLE: usize = 4;
const L_TOE: usize = 5;
const R_HIP: usize = 8;
const R_KNEE: usize = 9;
const R_ANKLE: usize = 10;
const R_TOE: usize = 11;
const LOWERBACK: usize = 13;
const CHEST: usize = 14;
const CHEST2: usize = 15;
const NECK: usize = 17;
const HEAD: usize = 18;
const L_SHOULDER: usize = 21;
const L_ELBOW: usize = 22;
const L_WRIST: usize = 23;
const R_SHOULDER: usize = 27;
const R_ELBOW: usize = 28;
const R_WRIST: usize = 29;

fn smoothstep(t: f64) -> f64 {
    let t = t.clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// 0 before `t0`, rising smoothly over `rise` seconds to 1, holding, falling to 0 by `t1`.
fn envelope(t: f64, t0: f64, t1: f64, rise: f64) -> f64 {
    smoothstep((t - t0) / rise).min(smoothstep((t1 - t) / rise))
}

/// Progress 0 → 1 over [t0, t1] with a trapezoidal speed profile (ramps of `r` of the span).
/// Returns (progress, speed in progress per second).
fn trapezoid(t: f64, t0: f64, t1: f64, r: f64) -> (f64, f64) {
    let span = t1 - t0;
    let u = ((t - t0) / span).clamp(0.0, 1.0);
    let v_max = 1.0 / (1.0 - r); // so that the area under the profile is 1
    let (p, v) = if u < r {
        (0.5 * v_max * u * u / r, v_max * u / r)
    } else if u > 1.0 - r {
        let w = 1.0 - u;
        (1.0 - 0.5 * v_max * w * w / r, v_max * w / r)
    } else {
        (0.5 * v_max * r + v_max * (u - r), v_max)
    };
    (p, if (t0..=t1).contains(&t) { v / span } else { 0.0 })
}

fn rx(deg: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::x_axis(), deg.to_radians())
}
fn ry(deg: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::y_axis(), deg.to_radians())
}
fn rz(deg: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), deg.to_radians())
}

/// One leg's gait: (hip flexion, knee flexion) in degrees for phase `phase` (radians;
/// stance in [0, π)) and half-stride `half_stride_m` (foot travel relative to the pelvis).
fn gait_leg(phase: f64, half_stride_m: f64, lift: f64) -> (f64, f64) {
    const LEG_M: f64 = 0.84;
    let u = phase.rem_euclid(std::f64::consts::TAU) / std::f64::consts::PI;
    // Foot position ahead of the hip, metres: linear back during stance, smooth forward swing.
    let (ahead, knee) = if u < 1.0 {
        (half_stride_m * (0.5 - u), 4.0 * lift)
    } else {
        let w = u - 1.0;
        (half_stride_m * (smoothstep(w) - 0.5), lift * (4.0 + 50.0 * (std::f64::consts::PI * w).sin()))
    };
    // Hip angle that puts the (knee-shortened) leg's foot `ahead` in front.
    let hip = (ahead / LEG_M).clamp(-0.9, 0.9).asin().to_degrees() + 0.3 * knee;
    (hip, knee)
}

/// Local rotations (BVH frame) and root yaw / position for time `t`.
struct DemoPose {
    local: [UnitQuaternion<f64>; DEMO_SKELETON.len()],
    yaw_deg: f64,
    /// Root position on the floor plane (BVH x, z), metres; `None`: keep the feet planted.
    path_xz_m: Option<[f64; 2]>,
}

fn demo_pose(t: f64) -> DemoPose {
    let mut local = [UnitQuaternion::identity(); DEMO_SKELETON.len()];
    // Relaxed stance: arms slightly away from the body, elbows a little bent.
    let mut l_abduct = 8.0;
    let mut r_abduct = 8.0;
    let (mut l_flex, mut r_flex) = (0.0, 0.0);
    let (mut l_elbow, mut r_elbow) = (12.0, 12.0);
    let (mut l_twist, mut r_twist) = (0.0, 0.0);
    let (mut l_hip, mut r_hip, mut l_knee, mut r_knee) = (0.0, 0.0, 3.0, 3.0);
    let mut trunk_lean = 0.0;
    let mut yaw_deg = 0.0;
    let mut path_xz_m = None;

    // 1.5–9.5 s: walk one lap of a circle through the origin (centre at BVH x = −R).
    let (walk_t0, walk_t1) = (1.5, 9.5);
    let (progress, rate) = trapezoid(t, walk_t0, walk_t1, 0.15);
    if (walk_t0..=walk_t1).contains(&t) {
        let alpha = std::f64::consts::TAU * progress;
        let speed_m_s = std::f64::consts::TAU * CIRCLE_RADIUS_M * rate;
        path_xz_m = Some([-CIRCLE_RADIUS_M + CIRCLE_RADIUS_M * alpha.cos(), CIRCLE_RADIUS_M * alpha.sin()]);
        yaw_deg = -alpha.to_degrees();
        let half_stride = speed_m_s / (2.0 * GAIT_CYCLE_HZ);
        let lift = (speed_m_s / 0.5).min(1.0);
        let phase = std::f64::consts::TAU * GAIT_CYCLE_HZ * (t - walk_t0);
        (l_hip, l_knee) = gait_leg(phase, half_stride, lift);
        (r_hip, r_knee) = gait_leg(phase + std::f64::consts::PI, half_stride, lift);
        // Arms swing against the legs.
        l_flex = 0.9 * (r_hip - 0.3 * r_knee);
        r_flex = 0.9 * (l_hip - 0.3 * l_knee);
        l_elbow += 10.0 * lift;
        r_elbow += 10.0 * lift;
        trunk_lean = 4.0 * lift;
    } else if t > walk_t1 {
        yaw_deg = -360.0;
    }

    // Waves: raise the arm to the side, turn the forearm up, wave, lower.
    for (t0, left) in [(10.0, false), (13.0, true)] {
        let e = envelope(t, t0, t0 + 3.0, 0.7);
        if e > 0.0 {
            let wave =
                25.0 * (std::f64::consts::TAU * 2.0 * (t - t0)).sin() * envelope(t, t0 + 0.6, t0 + 2.4, 0.3);
            let (abduct, twist, elbow) = (8.0 + 92.0 * e, 90.0 * e, 12.0 + (78.0 + wave) * e);
            if left {
                (l_abduct, l_twist, l_elbow) = (abduct, twist, elbow);
            } else {
                (r_abduct, r_twist, r_elbow) = (abduct, twist, elbow);
            }
        }
    }
    // 16–19 s: both arms up overhead and down.
    let e = envelope(t, 16.0, 19.0, 1.2);
    if e > 0.0 {
        l_abduct = 8.0 + 157.0 * e;
        r_abduct = l_abduct;
        l_elbow = 12.0 - 7.0 * e;
        r_elbow = l_elbow;
    }
    // 19–22 s: squat, arms forward for balance.
    let e = envelope(t, 19.0, 22.0, 1.2);
    if e > 0.0 {
        l_hip = 80.0 * e;
        r_hip = l_hip;
        l_knee = 3.0 + 107.0 * e;
        r_knee = l_knee;
        trunk_lean = 25.0 * e;
        l_flex = 75.0 * e;
        r_flex = l_flex;
    }
    // 22–24.5 s: turn on the spot, stepping.
    let (turn, turn_rate) = trapezoid(t, 22.0, 24.5, 0.3);
    if t >= 22.0 {
        yaw_deg = -360.0 + 360.0 * turn;
        if t <= 24.5 {
            let step = (turn_rate * 2.5).min(1.0);
            let phase = std::f64::consts::TAU * 1.2 * (t - 22.0);
            l_knee = 3.0 + 35.0 * step * phase.sin().max(0.0);
            r_knee = 3.0 + 35.0 * step * (-phase.sin()).max(0.0);
            l_hip = 0.5 * l_knee;
            r_hip = 0.5 * r_knee;
        }
    }

    // Legs: hip flexion moves the thigh towards +z (−x rotation), knee flexion the shin back;
    // the ankle keeps the foot level.
    for (hip, knee, ankle, flex, k) in
        [(L_HIP, L_KNEE, L_ANKLE, l_hip, l_knee), (R_HIP, R_KNEE, R_ANKLE, r_hip, r_knee)]
    {
        local[hip] = rx(-flex);
        local[knee] = rx(k);
        local[ankle] = rx(flex - k);
    }
    // Trunk: lean shared by the lower back and chest; the head stays level.
    local[LOWERBACK] = rx(trunk_lean * 0.5);
    local[CHEST] = rx(trunk_lean * 0.3);
    local[CHEST2] = rx(trunk_lean * 0.2);
    local[NECK] = rx(-trunk_lean * 0.4);
    local[HEAD] = rx(-trunk_lean * 0.3);
    // Arms: abduction about z (left +, right −), humeral twist about the arm's axis, flexion.
    local[L_SHOULDER] = rx(-l_flex) * rz(l_abduct) * ry(l_twist);
    local[R_SHOULDER] = rx(-r_flex) * rz(-r_abduct) * ry(-r_twist);
    local[L_ELBOW] = rx(-l_elbow);
    local[R_ELBOW] = rx(-r_elbow);
    local[L_WRIST] = rx(-5.0);
    local[R_WRIST] = rx(-5.0);
    local[HIPS] = UnitQuaternion::identity();
    DemoPose { local, yaw_deg, path_xz_m }
}

/// Global positions (BVH frame, metres) of the skeleton for a root position and rotations.
fn demo_fk(
    root: &Point3<f64>,
    root_rotation: &UnitQuaternion<f64>,
    local: &[UnitQuaternion<f64>],
) -> Vec<Point3<f64>> {
    let mut rot = vec![UnitQuaternion::identity(); DEMO_SKELETON.len()];
    let mut pos = vec![Point3::origin(); DEMO_SKELETON.len()];
    for (i, (_, parent, offset)) in DEMO_SKELETON.iter().enumerate() {
        match parent {
            None => {
                pos[i] = *root;
                rot[i] = root_rotation * local[i];
            }
            Some(p) => {
                pos[i] = pos[*p] + rot[*p] * Vector3::from(*offset);
                rot[i] = rot[*p] * local[i];
            }
        }
    }
    pos
}

/// The embedded demo motion: a 25.5 s choreography authored in code, at 30 fps, on a
/// CMU-named 31-joint skeleton (so the mocap crate maps it onto the canonical joints and the
/// mesh avatar as any CMU clip): stand (0–1.5 s), walk one lap of a 0.6 m-radius circle
/// through the workspace centre (1.5–9.5 s), wave the right hand (10–13 s), the left hand
/// (13–16 s), raise both arms overhead (16–19 s), squat (19–22 s), turn on the spot with
/// small steps (22–24.5 s), stand.
///
/// Every frame's root height puts the lowest foot joint on its floor clearance (toes 2.8 cm,
/// ankles 7.5 cm, as joint centres in real clips sit); outside the walk the root also moves
/// horizontally so that the ankles' midpoint stays put (no foot sliding in the squat).
pub fn demo_choreography() -> Motion {
    let frame_count = (DEMO_DURATION_SECS * DEMO_FPS).round() as usize + 1;
    let joints: Vec<BvhJoint> = DEMO_SKELETON
        .iter()
        .map(|(name, parent, offset)| {
            let end_site = name.ends_with("_end");
            let channels = match (parent, end_site) {
                (_, true) => Vec::new(),
                (None, _) => vec![
                    Channel::Xposition,
                    Channel::Yposition,
                    Channel::Zposition,
                    Channel::Zrotation,
                    Channel::Yrotation,
                    Channel::Xrotation,
                ],
                _ => vec![Channel::Zrotation, Channel::Yrotation, Channel::Xrotation],
            };
            BvhJoint {
                name: (*name).to_owned(),
                parent: *parent,
                offset: Vector3::from(*offset) / UNIT_M,
                channels,
                end_site,
            }
        })
        .collect();
    let mut values = Vec::with_capacity(frame_count * 96);
    for f in 0..frame_count {
        let t = f as f64 / DEMO_FPS;
        let pose = demo_pose(t);
        let root_rotation = ry(pose.yaw_deg);
        // Solve the root: first with the root at the origin, then shift.
        let at_origin = demo_fk(&Point3::origin(), &root_rotation, &pose.local);
        let lowest = [
            at_origin[L_TOE].y - TOE_CLEARANCE_M,
            at_origin[R_TOE].y - TOE_CLEARANCE_M,
            at_origin[L_ANKLE].y - ANKLE_CLEARANCE_M,
            at_origin[R_ANKLE].y - ANKLE_CLEARANCE_M,
        ]
        .into_iter()
        .fold(f64::INFINITY, f64::min);
        let [x, z] = pose.path_xz_m.unwrap_or_else(|| {
            let mid_x = (at_origin[L_ANKLE].x + at_origin[R_ANKLE].x) / 2.0;
            let mid_z = (at_origin[L_ANKLE].z + at_origin[R_ANKLE].z) / 2.0;
            [-mid_x, -mid_z]
        });
        let root = Point3::new(x, -lowest, z);
        values.extend([root.x / UNIT_M, root.y / UNIT_M, root.z / UNIT_M]);
        for (i, (_, parent, _)) in DEMO_SKELETON.iter().enumerate() {
            if DEMO_SKELETON[i].0.ends_with("_end") {
                continue;
            }
            let q = if parent.is_none() { root_rotation } else { pose.local[i] };
            let (roll, pitch, yaw) = q.euler_angles();
            values.extend([yaw.to_degrees(), pitch.to_degrees(), roll.to_degrees()]);
        }
    }
    // The skeleton and values are valid by construction (checked by a test); should the mocap
    // crate ever refuse them, fall back to a one-frame rest pose rather than panic.
    Motion::new("demo-choreography", joints.clone(), 1.0 / DEMO_FPS, values, &MotionOptions::default())
        .or_else(|_| {
            let n: usize = joints.iter().map(|j| j.channels.len()).sum();
            Motion::new(
                "demo-choreography (rest)",
                joints,
                1.0 / DEMO_FPS,
                vec![0.0; n],
                &MotionOptions::default(),
            )
        })
        .unwrap_or_else(|_| unreachable_rest())
}

#[allow(clippy::panic)]
fn unreachable_rest() -> Motion {
    panic!("the demo skeleton's rest pose is a valid motion (invariant checked by tests)")
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use voxtrack_core::CanonicalJoint as CJ;

    #[test]
    fn demo_is_long_smooth_and_on_the_floor() {
        let m = demo_choreography();
        assert_eq!(m.source_name(), "demo-choreography");
        assert!(m.frame_count() as f64 / m.fps() >= 20.0);
        let track = clip_track_from_motion(&m).unwrap();
        let mut previous: Option<voxtrack_core::JointPositions> = None;
        let mut max_step_m: f64 = 0.0;
        let mut worst = (0, 0);
        for (f, d) in track.frames.iter().enumerate() {
            let j = &d.joints;
            let lowest =
                [d.left_toe.unwrap().z, d.right_toe.unwrap().z, j.get(CJ::LAnkle).z, j.get(CJ::RAnkle).z]
                    .into_iter()
                    .fold(f64::INFINITY, f64::min);
            assert!((0.0..0.08).contains(&lowest), "frame {f}: lowest foot joint at {lowest} m");
            let height = j.get(CJ::Head).z;
            assert!(height > 1.1 && height < 1.8, "frame {f}: head at {height}");
            // Inside the 2.5 m workspace.
            let p = j.get(CJ::Pelvis);
            assert!(p.x.abs() < 1.25 && p.y.abs() < 1.25, "frame {f}: pelvis at {p:?}");
            if let Some(prev) = previous {
                for k in 0..16 {
                    let step = (j.positions[k] - prev.positions[k]).norm();
                    if step > max_step_m {
                        (max_step_m, worst) = (step, (f, k));
                    }
                }
            }
            previous = Some(*j);
        }
        // Smooth: no joint moves more than 12 cm in one 1/30 s frame (3.6 m/s: a swinging
        // foot's peak speed in a walk is about 4 m/s).
        assert!(max_step_m < 0.12, "largest per-frame joint step {max_step_m} m (frame, joint) = {worst:?}");
        eprintln!("largest per-frame joint step {max_step_m:.3} m at (frame, joint) {worst:?}");
        // Foot sliding: horizontal speed of the planted (lower) toe while it is within 1 cm of
        // the floor clearance, averaged over the clip.
        let (mut slide_m, mut planted) = (0.0, 0usize);
        for w in track.frames.windows(2) {
            for (a, b) in [
                (w[0].left_toe.unwrap(), w[1].left_toe.unwrap()),
                (w[0].right_toe.unwrap(), w[1].right_toe.unwrap()),
            ] {
                if a.z < TOE_CLEARANCE_M + 0.01 && b.z < TOE_CLEARANCE_M + 0.01 {
                    slide_m += ((b.x - a.x).powi(2) + (b.y - a.y).powi(2)).sqrt();
                    planted += 1;
                }
            }
        }
        let slide_m_s = slide_m / planted.max(1) as f64 * DEMO_FPS;
        eprintln!("demo: mean planted-toe slide {slide_m_s:.3} m/s over {planted} foot-frames");
        assert!(slide_m_s < 0.3, "planted feet slide at {slide_m_s} m/s");
        // Standing height: the head centre of a 1.75 m performer.
        let head = track.frames[0].joints.get(CJ::Head).z;
        assert!((1.5..1.7).contains(&head), "{head}");
        // Left is the performer's left: facing world −y at the start, left is +x.
        let j = track.frames[0].joints;
        assert!(j.get(CJ::LShoulder).x > j.get(CJ::RShoulder).x);
    }

    #[test]
    fn demo_round_trips_through_bvh() {
        let m = demo_choreography();
        let text = m.to_bvh_string();
        let back = Motion::from_bvh_str(&text).unwrap();
        let (a, b) = (m.canonical_positions(300).unwrap(), back.canonical_positions(300).unwrap());
        for k in 0..16 {
            assert!((a.positions[k] - b.positions[k]).norm() < 1e-3);
        }
    }
}
