//! BVH: forward kinematics against a plain matrix reference, axis conventions, write → read
//! round trips, programmatic construction.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use nalgebra::{Isometry3, Matrix3, Matrix4, Point3, Vector3};
use proptest::prelude::*;
use std::path::{Path, PathBuf};
use voxtrack_core::CanonicalJoint;
use voxtrack_mocap::{
    BvhJoint, Channel, FloorPolicy, Motion, MotionOptions, SkeletonKind, world_from_bvh_rotation,
};

const FK_TOLERANCE_M: f64 = 1e-9;

fn mocap_dir() -> Option<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/mocap");
    dir.is_dir().then_some(dir)
}

/// Plain reference FK: 4×4 homogeneous matrices, rotation matrices written out from
/// cos/sin, `global = parent_global · T(offset with position channels) · R1 · R2 · R3`,
/// then `world = [R_wb | -floor] · diag(s) · global` (rotation part left unscaled).
fn reference_world(motion: &Motion, values: &[f64]) -> Vec<(Point3<f64>, Matrix3<f64>)> {
    let mut globals: Vec<Matrix4<f64>> = Vec::new();
    let mut k = 0;
    for joint in motion.joints() {
        let mut t = joint.offset;
        let mut r = Matrix3::identity();
        for c in &joint.channels {
            let v = values[k];
            k += 1;
            let (s, co) = v.to_radians().sin_cos();
            let m = match c {
                Channel::Xrotation => Matrix3::new(1.0, 0.0, 0.0, 0.0, co, -s, 0.0, s, co),
                Channel::Yrotation => Matrix3::new(co, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, co),
                Channel::Zrotation => Matrix3::new(co, -s, 0.0, s, co, 0.0, 0.0, 0.0, 1.0),
                Channel::Xposition => {
                    t.x = v;
                    Matrix3::identity()
                }
                Channel::Yposition => {
                    t.y = v;
                    Matrix3::identity()
                }
                Channel::Zposition => {
                    t.z = v;
                    Matrix3::identity()
                }
            };
            r *= m;
        }
        let mut local = Matrix4::identity();
        local.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
        local.fixed_view_mut::<3, 1>(0, 3).copy_from(&t);
        let global = match joint.parent {
            Some(p) => globals[p] * local,
            None => local,
        };
        globals.push(global);
    }
    let rwb = Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0);
    let s = motion.metres_per_unit();
    globals
        .iter()
        .map(|g| {
            let p = rwb * (g.fixed_view::<3, 1>(0, 3).into_owned() * s)
                - Vector3::new(0.0, 0.0, motion.floor_height_m());
            (Point3::from(p), rwb * g.fixed_view::<3, 3>(0, 0).into_owned())
        })
        .collect()
}

fn assert_same_fk(a: &[Isometry3<f64>], b: &[Isometry3<f64>], what: &str) {
    assert_eq!(a.len(), b.len());
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        let dp = (x.translation.vector - y.translation.vector).norm();
        let dr = (x.rotation.to_rotation_matrix().matrix() - y.rotation.to_rotation_matrix().matrix()).norm();
        assert!(dp <= FK_TOLERANCE_M && dr <= 1e-12, "{what}: joint {i}: Δp {dp} m, ΔR {dr}");
    }
}

#[test]
fn world_from_bvh_is_a_proper_rotation() {
    let r = world_from_bvh_rotation();
    let m = r.matrix();
    assert!((m.determinant() - 1.0).abs() < 1e-15);
    assert!((m * m.transpose() - Matrix3::identity()).norm() < 1e-15);
    // BVH up (+y) is world up (+z); BVH forward (+z) is world -y; x stays.
    assert_eq!(r * Vector3::y(), Vector3::z());
    assert_eq!(r * Vector3::z(), -Vector3::y());
    assert_eq!(r * Vector3::x(), Vector3::x());
}

fn chain_motion(values: Vec<f64>, options: &MotionOptions) -> Motion {
    let joints = vec![
        BvhJoint {
            name: "root".into(),
            parent: None,
            offset: Vector3::zeros(),
            channels: vec![
                Channel::Xposition,
                Channel::Yposition,
                Channel::Zposition,
                Channel::Zrotation,
                Channel::Xrotation,
                Channel::Yrotation,
            ],
            end_site: false,
        },
        BvhJoint {
            name: "nose".into(),
            parent: Some(0),
            offset: Vector3::new(0.0, 0.0, 1.0),
            channels: vec![Channel::Xrotation],
            end_site: false,
        },
        BvhJoint {
            name: "nose_end".into(),
            parent: Some(1),
            offset: Vector3::new(0.0, 2.0, 0.0),
            channels: vec![],
            end_site: true,
        },
    ];
    Motion::new("chain", joints, 0.5, values, options).unwrap()
}

#[test]
fn programmatic_motion_has_the_documented_axes() {
    let options = MotionOptions::default();
    // Frame 0: root at BVH (1, 2, 3), no rotation. Frame 1: root yawed +90° about BVH y,
    // nose pitched +90° about its x.
    let m =
        chain_motion(vec![1.0, 2.0, 3.0, 0.0, 0.0, 0.0, 0.0, 1.0, 2.0, 3.0, 0.0, 0.0, 90.0, 90.0], &options);
    assert_eq!(m.skeleton_kind(), SkeletonKind::Unknown);
    assert_eq!(m.metres_per_unit(), 1.0);
    assert_eq!(m.frame_count(), 2);
    assert_eq!(m.fps(), 2.0);
    let p = m.world_positions(0).unwrap();
    assert!((p[0] - Point3::new(1.0, -3.0, 2.0)).norm() < 1e-12);
    // The nose is 1 unit forward (BVH +z → world −y).
    assert!((p[1] - Point3::new(1.0, -4.0, 2.0)).norm() < 1e-12);
    // Its End Site 2 units up.
    assert!((p[2] - Point3::new(1.0, -4.0, 4.0)).norm() < 1e-12);
    let t = m.world_transforms(0).unwrap();
    // Joint-local BVH up is world up.
    assert!((t[1].rotation * Vector3::y() - Vector3::z()).norm() < 1e-12);

    let p = m.world_positions(1).unwrap();
    // Yaw +90° about BVH y takes BVH +z to +x: the nose is at +x.
    assert!((p[1] - Point3::new(2.0, -3.0, 2.0)).norm() < 1e-12, "{:?}", p[1]);
    // Pitch +90° about the nose's x (now BVH −z... in world −y direction):
    // local +y → local +z, so the End Site points forward along the nose: +x.
    assert!((p[2] - Point3::new(4.0, -3.0, 2.0)).norm() < 1e-12, "{:?}", p[2]);

    // Scale and floor options.
    let m = chain_motion(
        vec![1.0, 2.0, 3.0, 0.0, 0.0, 0.0, 0.0],
        &MotionOptions { metres_per_unit: Some(0.5), floor: FloorPolicy::FloorHeightM(0.25) },
    );
    let p = m.world_positions(0).unwrap();
    assert!((p[0] - Point3::new(0.5, -1.5, 0.75)).norm() < 1e-12);
    assert!(m.frame(1).is_none());
    assert!(m.world_transforms(1).is_err());
    assert!(m.canonical_positions(0).is_err(), "no canonical table for an unknown skeleton");
}

#[test]
fn new_rejects_inconsistent_input() {
    let options = MotionOptions::default();
    let joint = |name: &str, parent| BvhJoint {
        name: name.into(),
        parent,
        offset: Vector3::zeros(),
        channels: vec![Channel::Xrotation],
        end_site: false,
    };
    // Parent after child.
    assert!(
        Motion::new("m", vec![joint("a", Some(1)), joint("b", None)], 0.1, vec![0.0; 2], &options).is_err()
    );
    // Duplicate name.
    assert!(
        Motion::new("m", vec![joint("a", None), joint("a", Some(0))], 0.1, vec![0.0; 2], &options).is_err()
    );
    // Values not a whole number of frames.
    assert!(
        Motion::new("m", vec![joint("a", None), joint("b", Some(0))], 0.1, vec![0.0; 3], &options).is_err()
    );
    // NaN value.
    assert!(Motion::new("m", vec![joint("a", None)], 0.1, vec![f64::NAN], &options).is_err());
    // Bad frame time.
    assert!(Motion::new("m", vec![joint("a", None)], 0.0, vec![0.0], &options).is_err());
    // End Site with channels.
    let mut e = joint("e", Some(0));
    e.end_site = true;
    assert!(Motion::new("m", vec![joint("a", None), e], 0.1, vec![0.0; 2], &options).is_err());
}

fn check_round_trip(m: &Motion, options: &MotionOptions, frames: impl Iterator<Item = usize>) {
    let text = m.to_bvh_string();
    let back = Motion::from_bvh_str_named(&text, "round trip", options).unwrap();
    assert_eq!(back.frame_count(), m.frame_count());
    assert_eq!(back.frame_time_secs(), m.frame_time_secs());
    assert_eq!(back.values(), m.values(), "values are bit-identical");
    assert_eq!(back.skeleton_kind(), m.skeleton_kind());
    for f in frames {
        assert_same_fk(&m.world_transforms(f).unwrap(), &back.world_transforms(f).unwrap(), "round trip");
    }
}

#[test]
fn real_clips_round_trip_through_bvh_files() {
    let Some(dir) = mocap_dir() else {
        eprintln!("skipped: ../shared/data missing");
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    for rel in [
        "cmu/131_03.bvh",
        "bandai-namco/dataset-1/dataset-1_walk_normal_001.bvh",
        "bandai-namco/dataset-1/dataset-1_bow_normal_001.bvh",
    ] {
        for floor in [FloorPolicy::KeepBvhFloor, FloorPolicy::LowestFootOverClip] {
            let options = MotionOptions { metres_per_unit: None, floor };
            let m = Motion::from_bvh_file_with(dir.join(rel), &options).unwrap();
            let out = tmp.path().join("clip.bvh");
            m.write_bvh(&out).unwrap();
            let back = Motion::from_bvh_file_with(&out, &options).unwrap();
            assert_eq!(back.values(), m.values());
            assert_eq!(back.floor_height_m(), m.floor_height_m());
            for f in 0..m.frame_count() {
                assert_same_fk(&m.world_transforms(f).unwrap(), &back.world_transforms(f).unwrap(), rel);
            }
            assert_eq!(back.canonical_track().unwrap(), m.canonical_track().unwrap());
            check_round_trip(&m, &options, 0..3);
            if floor == FloorPolicy::LowestFootOverClip {
                assert!(m.lowest_foot_z_m().unwrap().abs() < 1e-12);
            }
        }
    }
}

#[test]
fn fk_matches_reference_on_real_clips() {
    let Some(dir) = mocap_dir() else {
        eprintln!("skipped: ../shared/data missing");
        return;
    };
    for rel in ["cmu/131_01.bvh", "bandai-namco/dataset-2/dataset-2_run_normal_001.bvh"] {
        let m = Motion::from_bvh_file(dir.join(rel)).unwrap();
        for f in (0..m.frame_count()).step_by(17) {
            let fast = m.world_transforms(f).unwrap();
            let reference = reference_world(&m, m.frame(f).unwrap());
            for (i, (t, (p, r))) in fast.iter().zip(&reference).enumerate() {
                assert!(
                    (Point3::from(t.translation.vector) - p).norm() < FK_TOLERANCE_M,
                    "{rel} frame {f} joint {i}"
                );
                assert!((t.rotation.to_rotation_matrix().matrix() - r).norm() < 1e-12);
            }
        }
    }
}

#[test]
fn canonical_joints_are_where_the_table_says() {
    let Some(dir) = mocap_dir() else {
        eprintln!("skipped: ../shared/data missing");
        return;
    };
    let m = Motion::from_bvh_file(dir.join("cmu/131_01.bvh")).unwrap();
    let c = m.canonical_positions(0).unwrap();
    let p = m.world_positions(0).unwrap();
    let at = |n: &str| p[m.joint_index(n).unwrap()];
    assert!(
        (c.get(CanonicalJoint::Pelvis) - nalgebra::center(&at("LeftHip"), &at("RightHip"))).norm() < 1e-12
    );
    assert_eq!(c.get(CanonicalJoint::LShoulder), at("LeftShoulder"));
    assert_eq!(c.get(CanonicalJoint::RElbow), at("RightElbow"));
    assert_eq!(c.get(CanonicalJoint::LWrist), at("LeftWrist"));
    assert_eq!(c.get(CanonicalJoint::LHip), at("LeftHip"));
    assert_eq!(c.get(CanonicalJoint::RAnkle), at("RightAnkle"));
    assert_eq!(c.get(CanonicalJoint::Neck), at("Neck"));
    assert!((c.get(CanonicalJoint::Head) - nalgebra::center(&at("Head"), &at("Head_end"))).norm() < 1e-12);
    // Vertical order of the axial joints in a standing frame.
    let z = |j: CanonicalJoint| c.get(j).z;
    assert!(z(CanonicalJoint::LAnkle) < z(CanonicalJoint::LKnee));
    assert!(z(CanonicalJoint::LKnee) < z(CanonicalJoint::LHip));
    assert!(z(CanonicalJoint::Pelvis) < z(CanonicalJoint::Spine));
    assert!(z(CanonicalJoint::Spine) < z(CanonicalJoint::Neck));
    assert!(z(CanonicalJoint::Neck) < z(CanonicalJoint::Head));

    let m = Motion::from_bvh_file(dir.join("bandai-namco/dataset-2/dataset-2_walk_normal_001.bvh")).unwrap();
    assert_eq!(m.skeleton_kind(), SkeletonKind::BandaiNamco);
    let c = m.canonical_positions(0).unwrap();
    let t = m.world_transforms(0).unwrap();
    let head = &t[m.joint_index("Head").unwrap()];
    let expect = head * Point3::new(0.05, 0.0, 0.0);
    assert!((c.get(CanonicalJoint::Head) - expect).norm() < 1e-12);
    let z = |j: CanonicalJoint| c.get(j).z;
    assert!(z(CanonicalJoint::Pelvis) < z(CanonicalJoint::Spine));
    assert!(z(CanonicalJoint::Spine) < z(CanonicalJoint::Neck));
    assert!(z(CanonicalJoint::Neck) < z(CanonicalJoint::Head));
    assert!(z(CanonicalJoint::RAnkle) < z(CanonicalJoint::RKnee));
}

#[test]
fn cmu_rest_pose_stands_facing_minus_y() {
    let Some(dir) = mocap_dir() else {
        eprintln!("skipped: ../shared/data missing");
        return;
    };
    let m = Motion::from_bvh_file(dir.join("cmu/131_01.bvh")).unwrap();
    let rest = m.rest_world_transforms();
    let at = |n: &str| Point3::from(rest[m.joint_index(n).unwrap()].translation.vector);
    assert!(at("Head_end").z > at("Hips").z);
    assert!(at("Hips").z > at("LeftKnee").z);
    assert!(at("LeftKnee").z > at("LeftAnkle").z);
    // Performer's left is +x; toes point forward, world -y.
    assert!(at("LeftHip").x > at("RightHip").x);
    assert!(at("LeftToe_end").y < at("LeftAnkle").y);
    // Rest rotations are the identity mapped to the world: joint-local BVH up is world up.
    let r = rest[m.joint_index("LeftKnee").unwrap()].rotation;
    assert!((r * Vector3::y() - Vector3::z()).norm() < 1e-12);
}

fn channel_strategy() -> impl Strategy<Value = Vec<Channel>> {
    // 0, 3 rotations in a random order, or 3 positions + 3 rotations.
    let rot = Just(vec![Channel::Xrotation, Channel::Yrotation, Channel::Zrotation]).prop_shuffle();
    prop_oneof![
        Just(Vec::new()),
        rot.clone(),
        rot.prop_map(|r| {
            let mut c = vec![Channel::Xposition, Channel::Yposition, Channel::Zposition];
            c.extend(r);
            c
        }),
    ]
}

prop_compose! {
    fn skeleton()(n in 1usize..10)(
        parents in proptest::collection::vec(any::<prop::sample::Index>(), n),
        offsets in proptest::collection::vec(proptest::array::uniform3(-10.0f64..10.0), n),
        channels in proptest::collection::vec(channel_strategy(), n),
        end_sites in proptest::collection::vec(any::<bool>(), n),
    ) -> Vec<BvhJoint> {
        let mut joints: Vec<BvhJoint> = Vec::new();
        // Depth-first pre-order: the parent is on the path to the previous joint.
        let mut path: Vec<usize> = Vec::new();
        for i in 0..parents.len() {
            let candidates: Vec<usize> = path.iter().copied().filter(|&p| !joints[p].end_site).collect();
            let parent = (!candidates.is_empty()).then(|| candidates[parents[i].index(candidates.len())]);
            if let Some(p) = parent {
                while path.last() != Some(&p) {
                    path.pop();
                }
            }
            path.push(i);
            let end_site = parent.is_some() && end_sites[i];
            joints.push(BvhJoint {
                name: if end_site { format!("j{}_end", parent.unwrap_or(0)) } else { format!("j{i}") },
                parent,
                offset: Vector3::from(offsets[i]),
                channels: if end_site { Vec::new() } else if i == 0 {
                    let mut c = vec![Channel::Xposition, Channel::Yposition, Channel::Zposition];
                    c.extend(channels[i].iter().copied().filter(|c| c.is_rotation()));
                    c
                } else { channels[i].clone() },
                end_site,
            });
        }
        // End Site names must be unique: rename collisions with a suffix.
        for i in 0..joints.len() {
            if joints[..i].iter().any(|j| j.name == joints[i].name) {
                joints[i].name = format!("{}_{i}", joints[i].name);
            }
        }
        joints
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn fk_agrees_with_reference_and_survives_round_trip(
        joints in skeleton(),
        frames in 1usize..4,
        seed_values in proptest::collection::vec(-180.0f64..180.0, 200),
        scale in 0.01f64..2.0,
        floor_m in -1.0f64..1.0,
    ) {
        let channels: usize = joints.iter().map(|j| j.channels.len()).sum();
        let values: Vec<f64> = (0..frames * channels).map(|k| seed_values[k % seed_values.len()] * 0.37 + k as f64 * 1e-3).collect();
        let options = MotionOptions { metres_per_unit: Some(scale), floor: FloorPolicy::FloorHeightM(floor_m) };
        let m = Motion::new("prop", joints, 1.0 / 60.0, values, &options).unwrap();
        for f in 0..frames {
            let fast = m.world_transforms(f).unwrap();
            let reference = reference_world(&m, m.frame(f).unwrap());
            for (t, (p, r)) in fast.iter().zip(&reference) {
                prop_assert!((Point3::from(t.translation.vector) - p).norm() < FK_TOLERANCE_M);
                prop_assert!((t.rotation.to_rotation_matrix().matrix() - r).norm() < 1e-12);
            }
        }
        // End Sites come back named `<parent>_end`, so compare FK, not names.
        let back = Motion::from_bvh_str_named(&m.to_bvh_string(), "prop", &options).unwrap();
        prop_assert_eq!(back.values(), m.values());
        for f in 0..frames {
            let a = m.world_transforms(f).unwrap();
            let b = back.world_transforms(f).unwrap();
            for (x, y) in a.iter().zip(&b) {
                prop_assert!((x.translation.vector - y.translation.vector).norm() < FK_TOLERANCE_M);
            }
        }
    }
}
