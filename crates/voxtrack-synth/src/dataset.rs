//! Dataset directories on disk (the layout of `DESIGN.md`).
//!
//! ```text
//! DIR/calibration.toml          the rig (voxtrack-camera's native format)
//! DIR/camNN/NNNNNN.png          frames, RGB
//! DIR/background/camNN.png      empty-room plates (t = 0 lighting, own noise draw)
//! DIR/masks/camNN/NNNNNN.png    exact person masks, 8-bit grey, 0 or 255
//! DIR/truth.json                canonical joints per frame (voxtrack-mocap track format)
//! DIR/synth.json                how the scene was made (clip, clip frames used, avatar,
//!                               seed, options, `clip_shift_m`: truth = BVH joints + shift)
//! ```

use crate::SynthError;
use crate::motion::clip_track_from_motion;
use crate::scene::{ClipTrack, SceneRenderer, SynthConfig};
use image::ImageEncoder;
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use voxtrack_core::{Mask, RgbImage};
use voxtrack_mocap::Motion;
use voxtrack_mocap::track::{Track, TrackFrame};

/// What [`write_dataset`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct DatasetSummary {
    /// The dataset directory.
    pub out_dir: PathBuf,
    /// Frame sets written.
    pub frames: usize,
    /// Cameras.
    pub cameras: usize,
    /// Frame rate of the dataset.
    pub fps: f64,
    /// Avatar drawn (`makehuman` or `capsules`).
    pub avatar: &'static str,
    /// Messages for the user (e.g. the mesh avatar was not found and capsules were drawn).
    pub warnings: Vec<String>,
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> SynthError + '_ {
    move |source| SynthError::Io { path: path.to_owned(), source }
}

fn write_png(
    path: &Path,
    width: usize,
    height: usize,
    data: &[u8],
    colour: image::ExtendedColorType,
) -> Result<(), SynthError> {
    let file = std::fs::File::create(path).map_err(io_err(path))?;
    let encoder = image::codecs::png::PngEncoder::new_with_quality(
        std::io::BufWriter::new(file),
        image::codecs::png::CompressionType::Fast,
        image::codecs::png::FilterType::Adaptive,
    );
    encoder
        .write_image(data, width as u32, height as u32, colour)
        .map_err(|source| SynthError::Image { path: path.to_owned(), source })
}

/// Writes an RGB image as PNG.
pub(crate) fn write_rgb_png(path: &Path, image: &RgbImage) -> Result<(), SynthError> {
    write_png(path, image.width(), image.height(), image.as_raw(), image::ExtendedColorType::Rgb8)
}

/// Writes a mask as an 8-bit grey PNG (255 = person).
pub(crate) fn write_mask_png(path: &Path, mask: &Mask, scratch: &mut Vec<u8>) -> Result<(), SynthError> {
    scratch.clear();
    for y in 0..mask.height() {
        for x in 0..mask.width() {
            scratch.push(if mask.get(x, y) { 255 } else { 0 });
        }
    }
    write_png(path, mask.width(), mask.height(), scratch, image::ExtendedColorType::L8)
}

/// Renders `motion` with `config` into a dataset directory (created if needed; existing
/// files are overwritten). `progress(done, total)` is called after each frame set.
pub fn write_dataset(
    config: &SynthConfig,
    motion: &Motion,
    out_dir: &Path,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<DatasetSummary, SynthError> {
    write_dataset_from_track(config, clip_track_from_motion(motion)?, out_dir, progress)
}

/// As [`write_dataset`], from an already evaluated clip.
pub fn write_dataset_from_track(
    config: &SynthConfig,
    track: ClipTrack,
    out_dir: &Path,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<DatasetSummary, SynthError> {
    let source = track.name.clone();
    let mut renderer = SceneRenderer::new(config.clone(), track)?;
    let cameras = renderer.rig().len();
    let names: Vec<String> = renderer.rig().cameras.iter().map(|c| c.name.clone()).collect();
    for dir in names
        .iter()
        .map(|n| out_dir.join(n))
        .chain(names.iter().map(|n| out_dir.join("masks").join(n)))
        .chain([out_dir.join("background")])
    {
        std::fs::create_dir_all(&dir).map_err(io_err(&dir))?;
    }
    let calibration = out_dir.join("calibration.toml");
    voxtrack_camera::write_rig(&calibration, renderer.rig())
        .map_err(|e| SynthError::Write { path: calibration.clone(), message: e.to_string() })?;
    let plates = renderer.background_plates();
    plates.par_iter().zip(&names).try_for_each(|(plate, name)| {
        write_rgb_png(&out_dir.join("background").join(format!("{name}.png")), plate)
    })?;

    let total = renderer.frame_count();
    let mut frame = renderer.blank_frame();
    let mut truth = Vec::with_capacity(total);
    let mut scratch: Vec<Vec<u8>> = vec![Vec::new(); cameras];
    for index in 0..total {
        renderer.render_into(index, &mut frame)?;
        let file = format!("{index:06}.png");
        frame
            .frame_set
            .images
            .par_iter()
            .zip(frame.masks.par_iter())
            .zip(scratch.par_iter_mut())
            .zip(names.par_iter())
            .try_for_each(|(((image, mask), buf), name)| {
                write_rgb_png(&out_dir.join(name).join(&file), image)?;
                write_mask_png(&out_dir.join("masks").join(name).join(&file), mask, buf)
            })?;
        truth.push(TrackFrame {
            index,
            time_s: frame.frame_set.timestamp.secs,
            lost: false,
            positions: Some(frame.truth),
        });
        progress(index + 1, total);
    }
    let truth_path = out_dir.join("truth.json");
    Track { fps: renderer.fps(), tracker_fps: None, source: Some(source.clone()), frames: truth }
        .write(&truth_path)
        .map_err(|e| SynthError::Write { path: truth_path.clone(), message: e.to_string() })?;
    let meta = serde_json::json!({
        "format": "voxtrack-synth",
        "version": 1,
        "source": source,
        "frames": total,
        "fps": renderer.fps(),
        "clip_frames": (0..total).map(|k| renderer.clip_frame(k)).collect::<Vec<_>>(),
        "avatar": renderer.avatar().name(),
        "body_scale": renderer.avatar_fit().body_scale,
        "seed": config.seed,
        "noise_sigma_levels": config.noise_sigma_levels,
        "drift": { "amplitude": config.drift.amplitude, "period_s": config.drift.period_secs },
        "shadow_strength": config.shadow.map(|s| s.strength),
        "distractor_appears_s": config.distractor.map(|d| d.appear_at_secs),
        "recentred": config.recentre,
        "clip_shift_m": [renderer.clip_shift_m().x, renderer.clip_shift_m().y, renderer.clip_shift_m().z],
        "warnings": renderer.warnings(),
    });
    let meta_path = out_dir.join("synth.json");
    std::fs::write(&meta_path, format!("{meta:#}\n")).map_err(io_err(&meta_path))?;
    Ok(DatasetSummary {
        out_dir: out_dir.to_owned(),
        frames: total,
        cameras,
        fps: renderer.fps(),
        avatar: renderer.avatar().name(),
        warnings: renderer.warnings().to_vec(),
    })
}
