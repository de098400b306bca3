//! Renderer properties: exact masks, determinism, the dataset layout, the capsule fallback.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::shared_data;
use voxtrack_synth::raster::{Cull, ID_PERSON, RasterTarget, draw_triangles_reference};
use voxtrack_synth::{
    AvatarChoice, DistractorSpec, DriftSpec, RigSpec, SceneRenderer, SynthConfig, clip_track_from_motion,
    default_makehuman_dir, demo_choreography,
};

fn small_rig() -> RigSpec {
    RigSpec { width_px: 160, height_px: 120, focal_px: 125.0, ..RigSpec::default() }
}

fn avatar() -> AvatarChoice {
    if shared_data().is_some() { AvatarChoice::Mesh(default_makehuman_dir()) } else { AvatarChoice::Capsules }
}

fn demo_renderer(config: SynthConfig) -> SceneRenderer {
    SceneRenderer::new(config, clip_track_from_motion(&demo_choreography()).unwrap()).unwrap()
}

/// The mask is exactly the set of pixels whose depth-test winner is the person (with a
/// distractor in front of or behind it, and the cast shadow on), and nothing but the person
/// changes the image: with noise and drift off and no shadow, every pixel outside the mask
/// equals the empty plate.
#[test]
fn masks_are_exactly_the_person() {
    let config = SynthConfig {
        rig: small_rig(),
        avatar: avatar(),
        distractor: Some(DistractorSpec { appear_at_secs: 0.0, ..DistractorSpec::default() }),
        ..SynthConfig::default()
    };
    let mut r = demo_renderer(config);
    let mut person_pixels = 0;
    for k in [0, 120, 300, 600] {
        let f = r.render(k).unwrap();
        for (cam, mask) in f.masks.iter().enumerate() {
            let target = r.raster_target(cam).unwrap();
            for y in 0..mask.height() {
                for x in 0..mask.width() {
                    let i = y * mask.width() + x;
                    assert_eq!(
                        mask.get(x, y),
                        target.id[i] == ID_PERSON,
                        "frame {k} cam {cam} pixel ({x}, {y})"
                    );
                }
            }
            person_pixels += mask.count_ones();
        }
    }
    assert!(person_pixels > 1000);

    let quiet = SynthConfig {
        rig: small_rig(),
        avatar: avatar(),
        noise_sigma_levels: 0.0,
        drift: DriftSpec { amplitude: 0.0, ..DriftSpec::default() },
        shadow: None,
        ..SynthConfig::default()
    };
    let mut r = demo_renderer(quiet);
    let plates = r.background_plates();
    let f = r.render(300).unwrap();
    for ((image, plate), mask) in f.frame_set.images.iter().zip(&plates).zip(&f.masks) {
        let mut changed = 0;
        for y in 0..mask.height() {
            for x in 0..mask.width() {
                if image.get(x, y) != plate.get(x, y) {
                    assert!(mask.get(x, y), "pixel ({x}, {y}) changed outside the mask");
                    changed += 1;
                }
            }
        }
        assert!(changed > 100);
    }
}

/// The scene's fast rasterization of the posed avatar equals the plain per-pixel reference.
#[test]
fn scene_rasterization_matches_reference() {
    let config = SynthConfig {
        rig: RigSpec { width_px: 64, height_px: 48, focal_px: 50.0, ..RigSpec::default() },
        avatar: avatar(),
        ..SynthConfig::default()
    };
    let mut r = demo_renderer(config);
    r.render(340).unwrap();
    let mesh = r.posed_mesh().clone();
    for cam in 0..r.rig().len() {
        let camera = &r.rig().cameras[cam];
        let vertices: Vec<_> = mesh
            .positions
            .iter()
            .map(|p| {
                let p64 = p.cast::<f64>();
                let z = (camera.camera_from_world * p64).z;
                match camera.project(&p64) {
                    Some(px) => voxtrack_synth::raster::ScreenVertex {
                        x_px: px.x as f32,
                        y_px: px.y as f32,
                        inv_depth: (1.0 / z) as f32,
                        colour: [0.0; 3],
                        valid: z > voxtrack_synth::NEAR_PLANE_M,
                    },
                    None => voxtrack_synth::raster::ScreenVertex::default(),
                }
            })
            .collect();
        let mut reference = RasterTarget::new(64, 48);
        draw_triangles_reference(
            &mut reference,
            &vertices,
            &mesh.triangles,
            ID_PERSON,
            Cull::BackFacesOfCcwMesh,
        );
        let fast = r.raster_target(cam).unwrap();
        // Vertices are projected in f64 by two routes (the scene's matrix and Camera::project):
        // allow the rare pixel whose centre sits within rounding of an edge to differ.
        let differ = fast.id.iter().zip(&reference.id).filter(|(a, b)| a != b).count();
        let covered = reference.id.iter().filter(|id| **id == ID_PERSON).count();
        assert!(covered > 20, "camera {cam}: person too small ({covered} px)");
        assert!(differ * 100 <= covered, "camera {cam}: {differ} of {covered} pixels differ");
    }
}

#[test]
fn rendering_is_deterministic_for_a_seed() {
    let config = SynthConfig { rig: small_rig(), avatar: avatar(), seed: 7, ..SynthConfig::default() };
    let mut a = demo_renderer(config.clone());
    let mut b = demo_renderer(config.clone());
    // Different order, reused buffers: same frames.
    let a5 = a.render(5).unwrap();
    let a9 = a.render(9).unwrap();
    let mut frame = b.blank_frame();
    b.render_into(9, &mut frame).unwrap();
    assert_eq!(frame, a9);
    b.render_into(5, &mut frame).unwrap();
    assert_eq!(frame, a5);
    assert_eq!(a.background_plates(), b.background_plates());
    let mut c = demo_renderer(SynthConfig { seed: 8, ..config });
    let c5 = c.render(5).unwrap();
    assert_ne!(c5.frame_set.images, a5.frame_set.images);
    assert_eq!(c5.masks, a5.masks);
    assert_eq!(c5.truth, a5.truth);
}

#[test]
fn missing_mesh_falls_back_to_capsules_with_a_message() {
    let config = SynthConfig {
        rig: small_rig(),
        avatar: AvatarChoice::MeshOrCapsules("/nonexistent/makehuman".into()),
        frames: Some(3),
        ..SynthConfig::default()
    };
    let mut r = demo_renderer(config.clone());
    assert_eq!(r.avatar().name(), "capsules");
    assert!(r.warnings()[0].contains("capsule"), "{:?}", r.warnings());
    assert!(r.render(2).unwrap().masks[0].count_ones() > 0);
    assert!(r.render(3).is_err());
    let strict = SynthConfig { avatar: AvatarChoice::Mesh("/nonexistent/makehuman".into()), ..config };
    assert!(SceneRenderer::new(strict, clip_track_from_motion(&demo_choreography()).unwrap()).is_err());
}

#[test]
fn dataset_directory_has_the_design_layout() {
    let dir = tempfile::tempdir().unwrap();
    let config = SynthConfig {
        rig: RigSpec { camera_count: 2, ..small_rig() },
        avatar: AvatarChoice::Capsules,
        frames: Some(3),
        fps: Some(10.0),
        ..SynthConfig::default()
    };
    let mut calls = Vec::new();
    let summary = voxtrack_synth::write_dataset(&config, &demo_choreography(), dir.path(), &mut |d, t| {
        calls.push((d, t))
    })
    .unwrap();
    assert_eq!((summary.frames, summary.cameras, summary.fps), (3, 2, 10.0));
    assert_eq!(calls, vec![(1, 3), (2, 3), (3, 3)]);
    let rig = voxtrack_camera::read_rig(dir.path().join("calibration.toml")).unwrap();
    assert_eq!(rig.len(), 2);
    let truth = voxtrack_mocap::track::Track::read(dir.path().join("truth.json")).unwrap();
    assert_eq!(truth.frames.len(), 3);
    assert_eq!(truth.fps, 10.0);
    for cam in ["cam00", "cam01"] {
        for k in 0..3 {
            let img = image::open(dir.path().join(cam).join(format!("{k:06}.png"))).unwrap();
            assert_eq!((img.width(), img.height()), (160, 120));
            let mask = image::open(dir.path().join("masks").join(cam).join(format!("{k:06}.png")))
                .unwrap()
                .to_luma8();
            assert!(mask.pixels().any(|p| p.0[0] == 255));
            assert!(mask.pixels().all(|p| p.0[0] == 0 || p.0[0] == 255));
        }
        assert!(dir.path().join("background").join(format!("{cam}.png")).exists());
    }
    // The truth joints project where the rig written to calibration.toml says.
    let f0 = truth.frames[0].positions.unwrap();
    let mask = image::open(dir.path().join("masks/cam00/000000.png")).unwrap().to_luma8();
    let p = rig.cameras[0].project(&f0.get(voxtrack_core::CanonicalJoint::Spine)).unwrap();
    assert_eq!(mask.get_pixel(p.x.round() as u32, p.y.round() as u32).0[0], 255);
}

/// The hidden-hands test option changes only the colour of pixels inside the person's mask
/// (the silhouettes stay the same), and only in the frames asked for.
#[test]
fn hiding_the_hands_skin_keeps_the_silhouettes() {
    let base =
        SynthConfig { rig: small_rig(), avatar: avatar(), noise_sigma_levels: 0.0, ..SynthConfig::default() };
    let hidden = SynthConfig { hide_hand_skin_frames: Some((100, 110)), ..base.clone() };
    let (mut plain, mut gloved) = (demo_renderer(base), demo_renderer(hidden));
    for (k, inside_window) in [(99, false), (105, true)] {
        let (a, b) = (plain.render(k).unwrap(), gloved.render(k).unwrap());
        assert_eq!(a.masks, b.masks, "frame {k}: silhouettes changed");
        let mut changed = 0;
        for ((ia, ib), mask) in a.frame_set.images.iter().zip(&b.frame_set.images).zip(&a.masks) {
            let w = ia.width();
            for (p, (ca, cb)) in ia.as_raw().chunks(3).zip(ib.as_raw().chunks(3)).enumerate() {
                if ca != cb {
                    assert!(mask.get(p % w, p / w), "frame {k}: a pixel outside the person changed");
                    changed += 1;
                }
            }
        }
        if !inside_window {
            assert_eq!(changed, 0, "frame {k} is outside the window");
        } else if shared_data().is_some() {
            assert!(changed > 0, "frame {k}: the mesh's hands were not recoloured");
        }
    }
}
