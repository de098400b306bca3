//! Synthetic multi-camera scenes rendered from motion capture, with exact ground truth.
//!
//! A motion clip (BVH through `voxtrack-mocap`, or the embedded [`demo_choreography`]) drives
//! an avatar — by default the CC0 MakeHuman body, skinned with linear blend skinning
//! ([`avatar`] explains the retargeting) — that is drawn by an in-house z-buffered CPU
//! rasterizer ([`raster`]) into the views of a virtual camera rig ([`RigSpec`]) standing in
//! a textured room ([`room`]). Each frame set comes with exact person masks (the pixels
//! whose nearest surface is the person) and the 16 canonical joints.
//!
//! # Entry points
//! - [`SceneRenderer::new`] + [`SceneRenderer::render`] / [`SceneRenderer::render_into`]:
//!   frame sets in memory, no disk ([`SceneRenderer::frames`] iterates).
//! - [`write_dataset`]: a dataset directory (`calibration.toml`, `camNN/NNNNNN.png`,
//!   `background/camNN.png`, `masks/camNN/NNNNNN.png`, `truth.json`).
//! - [`contact_sheet`]: all views and masks of one frame set in one image.
//! - [`demo_choreography`]: a 25.5 s motion authored in code on a CMU-named skeleton.
//! - [`clip_track_from_motion`]: what the renderer needs from any `voxtrack_mocap::Motion`.
//!
//! # Scene placement
//! By default the clip is moved horizontally so that its pelvis path is centred on the
//! workspace, and vertically so that the avatar's soles touch the floor
//! ([`SynthConfig::recentre`], [`SynthConfig::place_on_floor`]); the truth moves with it, so
//! truth and images always agree.
//!
//! # Speed
//! Four 640 × 480 views of the MakeHuman mesh (13,380 vertices, 26,756 triangles) take about
//! 9 ms of CPU per frame set in a release build (see `benches/render.rs` and
//! `examples/throughput.rs`); setup (avatar load and ray-cast room plates) about 1 s.
//!
//! # Example
//! ```no_run
//! use voxtrack_synth::{SceneRenderer, SynthConfig, clip_track_from_motion, contact_sheet, demo_choreography};
//!
//! let track = clip_track_from_motion(&demo_choreography())?;
//! let config = SynthConfig { frames: Some(30), seed: 1, ..SynthConfig::default() };
//! let mut renderer = SceneRenderer::new(config, track)?;
//! for warning in renderer.warnings() {
//!     eprintln!("warning: {warning}"); // e.g. no MakeHuman mesh: capsules drawn
//! }
//! let mut frame = renderer.blank_frame();
//! for k in 0..renderer.frame_count() {
//!     renderer.render_into(k, &mut frame)?; // frame.frame_set, frame.masks, frame.truth
//! }
//! contact_sheet(&frame).save("sheet.png")?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! # Conventions
//! - World: right-handed, metres, z up, floor at z = 0, room centred on the origin.
//! - Cameras: OpenCV frame (x right, y down, z forward); pixel centres at integer
//!   coordinates, origin top-left. Vertices are projected with exactly the formula of
//!   [`voxtrack_camera::Camera::project`] (distortion included); triangle edges between
//!   projected vertices are straight, which is accurate because mesh triangles span a few
//!   pixels. Background rays are the exact inverse (Newton undistortion).
//! - Geometry in `f64` for cameras and joints, `f32` for mesh vertices; colours 0–255 sRGB
//!   values treated as linear (no gamma).
//! - Randomness (sensor noise) is a pure function of (seed, frame, camera, pixel): frames are
//!   identical whatever the order or thread count.
//! - Masks are the visible person: where the distractor box is in front of the person, those
//!   pixels are not in the mask.
//!
//! # Image model
//! pixel = clamp(gain(t) · surface + noise): `surface` is the person's shaded albedo
//! (ambient + Lambert), the distractor box's, or the room's plate colour darkened by the
//! person's cast shadow; `gain(t) = 1 + a sin(2π t / T)` (default ±20 %, T = 10 s); noise is
//! additive Gaussian, σ = 2 levels by default, independent per pixel and channel (read from a
//! seeded noise texture at a random offset per frame and camera: see `NoiseField`).

pub mod avatar;
mod contact;
mod dataset;
mod error;
mod motion;
mod noise;
pub mod raster;
mod rig;
pub mod room;
mod scene;

pub use avatar::{
    Avatar, AvatarFit, CapsuleAvatar, DriveFrame, MeshAvatar, PosedMesh, default_makehuman_dir,
};
pub use contact::{contact_sheet, contact_sheet_with_joints};
pub use dataset::{DatasetSummary, write_dataset, write_dataset_from_track};
pub use error::SynthError;
pub use motion::{clip_track_from_motion, demo_choreography};
pub use rig::{ALL_ROUND_4_AZIMUTHS_DEG, CameraPlacement, RigSpec, RingLayout, camera_from_world_looking_at};
pub use room::RoomSpec;
pub use scene::{
    AvatarChoice, ClipTrack, DistractorSpec, DriftSpec, LightSpec, NEAR_PLANE_M, RenderedFrame,
    SceneRenderer, ShadowSpec, SynthConfig,
};
