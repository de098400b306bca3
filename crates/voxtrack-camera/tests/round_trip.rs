//! Writers and readers agree: random rigs through the native `calibration.toml` and through
//! Pose2Sim's `Calib.toml`.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use proptest::prelude::*;
use voxtrack_camera::calibration::{pose2sim_toml_string, rig_from_pose2sim_str};
use voxtrack_camera::{Camera, CameraRig, Distortion, Intrinsics, rig_from_toml_str, rig_to_toml_string};

fn camera_strategy(index: usize) -> impl Strategy<Value = Camera> {
    (
        (1u32..5000, 1u32..5000),
        (1e-3f64..1e5, 1e-3f64..1e5, -1e4f64..1e4, -1e4f64..1e4, -10.0f64..10.0),
        prop::array::uniform5(-2.0f64..2.0),
        (prop::array::uniform3(-1.0f64..1.0), 0.0f64..std::f64::consts::PI),
        prop::array::uniform3(-1e3f64..1e3),
    )
        .prop_map(
            move |((width, height), (fx_px, fy_px, cx_px, cy_px, skew_px), d, (axis, angle), t)| {
                let axis = Vector3::from(axis).try_normalize(1e-9).unwrap_or_else(Vector3::z);
                Camera {
                    name: format!("cam \"{index}\" é"),
                    width,
                    height,
                    intrinsics: Intrinsics { fx_px, fy_px, cx_px, cy_px, skew_px },
                    distortion: Distortion::from_array(d),
                    camera_from_world: Isometry3::from_parts(
                        Translation3::from(Vector3::from(t)),
                        UnitQuaternion::from_scaled_axis(axis * angle),
                    ),
                }
            },
        )
}

fn rig_strategy() -> impl Strategy<Value = CameraRig> {
    (1usize..6).prop_flat_map(|n| (0..n).map(camera_strategy).collect::<Vec<_>>().prop_map(CameraRig::new))
}

/// Largest difference of any parameter (relative for intrinsics), rotation compared as matrices.
fn difference(a: &CameraRig, b: &CameraRig) -> f64 {
    assert_eq!(a.len(), b.len());
    let mut worst = 0.0_f64;
    for (x, y) in a.cameras.iter().zip(&b.cameras) {
        assert_eq!((&x.name, x.width, x.height), (&y.name, y.width, y.height));
        let (p, q) = (x.intrinsics, y.intrinsics);
        for (u, v) in [
            (p.fx_px, q.fx_px),
            (p.fy_px, q.fy_px),
            (p.cx_px, q.cx_px),
            (p.cy_px, q.cy_px),
            (p.skew_px, q.skew_px),
        ] {
            worst = worst.max((u - v).abs() / u.abs().max(1.0));
        }
        for (u, v) in x.distortion.as_array().iter().zip(y.distortion.as_array()) {
            worst = worst.max((u - v).abs());
        }
        let rx = x.camera_from_world.rotation.to_rotation_matrix().into_inner();
        let ry = y.camera_from_world.rotation.to_rotation_matrix().into_inner();
        worst = worst.max((rx - ry).abs().max());
        let (tx, ty) = (x.camera_from_world.translation.vector, y.camera_from_world.translation.vector);
        worst = worst.max((tx - ty).abs().max() / tx.norm().max(1.0));
    }
    worst
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn native_toml_round_trip(rig in rig_strategy()) {
        let back = rig_from_toml_str(&rig_to_toml_string(&rig)).unwrap();
        prop_assert!(difference(&rig, &back) < 1e-12);
        // Intrinsics, distortion and translation are written exactly.
        for (x, y) in rig.cameras.iter().zip(&back.cameras) {
            prop_assert_eq!(x.intrinsics, y.intrinsics);
            prop_assert_eq!(x.distortion, y.distortion);
        }
    }

    #[test]
    fn pose2sim_toml_round_trip(rig in rig_strategy()) {
        let back = rig_from_pose2sim_str(&pose2sim_toml_string(&rig), "Calib.toml").unwrap();
        prop_assert!(difference(&rig, &back) < 1e-12);
    }
}
