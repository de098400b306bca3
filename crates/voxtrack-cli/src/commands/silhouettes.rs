//! `voxtrack silhouettes DATASET --out DIR [--json]`: background subtraction for every
//! camera, masks as PNG, and a quality report against the dataset's masks when it has them.

use anyhow::Context;
use clap::Args;
use std::path::PathBuf;
use voxtrack::core::{FrameSet, RgbImage};
use voxtrack_capture::PlatesOrigin;
use voxtrack_silhouette::quality::QualityAccumulator;
use voxtrack_silhouette::{
    CleanupConfig, Mixture, MixtureConfig, RecordingPlateConfig, SilhouetteExtractor, plate_from_recording,
};

/// Arguments of `voxtrack silhouettes`.
#[derive(Debug, Args)]
pub struct SilhouettesArgs {
    /// Dataset directory, or a dataset.toml (or a folder holding one).
    dataset: PathBuf,
    /// Output directory (masks in DIR/masks/camNN/NNNNNN.png).
    #[arg(long)]
    out: PathBuf,
    /// Print the quality report as JSON.
    #[arg(long)]
    json: bool,
    /// Frame rate (default: the manifest's, the videos', truth.json's, else 30).
    #[arg(long)]
    fps: Option<f64>,
    /// Recordings without empty-scene plates: learn the plain temporal median of the
    /// sampled frames instead of the median over the samples in which each pixel is away
    /// from the moving person (`voxtrack_silhouette::plate_from_recording`).
    #[arg(long)]
    median_plate: bool,
}

/// Writes a mask as an 8-bit PNG (0 or 255).
pub fn write_mask_png(mask: &voxtrack::core::Mask, path: &std::path::Path) -> anyhow::Result<()> {
    let mut bytes = vec![0u8; mask.width() * mask.height()];
    for y in 0..mask.height() {
        for x in 0..mask.width() {
            if mask.get(x, y) {
                bytes[y * mask.width() + x] = 255;
            }
        }
    }
    image::save_buffer(path, &bytes, mask.width() as u32, mask.height() as u32, image::ColorType::L8)
        .with_context(|| format!("writing {}", path.display()))
}

/// Runs `voxtrack silhouettes`.
pub fn run(args: &SilhouettesArgs) -> anyhow::Result<()> {
    let mut source = voxtrack_capture::open(&args.dataset, args.fps)
        .with_context(|| format!("opening {}", args.dataset.display()))?;
    let rig = source.rig().clone();
    let models =
        (0..rig.len()).map(|_| Mixture::new(MixtureConfig::default())).collect::<Result<Vec<_>, _>>()?;
    let mut extractor = SilhouetteExtractor::new(models, CleanupConfig::default())?;
    let recording = match source.plates_origin() {
        PlatesOrigin::Recording { samples } if !args.median_plate => Some(samples),
        _ => None,
    };
    if let Some(samples) = recording {
        // Time-ordered samples of every camera, then one plate per camera.
        let mut per_camera: Vec<Vec<RgbImage>> = vec![Vec::new(); rig.len()];
        let mut set = FrameSet { index: 0, timestamp: Default::default(), images: Vec::new() };
        let indices = voxtrack_capture::plates::sample_indices(source.frame_count(), samples);
        for &index in &indices {
            source
                .read_into(index, &mut set)
                .with_context(|| format!("reading frame {index} for the plates"))?;
            for (frames, image) in per_camera.iter_mut().zip(&set.images) {
                frames.push(image.clone());
            }
        }
        let mut plates = Vec::with_capacity(rig.len());
        for (camera, frames) in rig.cameras.iter().zip(&per_camera) {
            let plate = plate_from_recording(frames, &RecordingPlateConfig::default())
                .with_context(|| format!("{}: background plate from the recording", camera.name))?;
            eprintln!(
                "{}: no empty-scene plates: plate from {} frames of the recording, each pixel's median over \
                 the frames it is away from the moving person ({:.1} % of the pixels; the rest plain median)",
                camera.name,
                frames.len(),
                100.0 * plate.resolved_fraction()
            );
            plates.push(plate.plate);
        }
        extractor.learn_plates(&plates)?;
    }
    match source.background_frames()? {
        _ if recording.is_some() => {}
        Some(frames) => {
            // Every sampled empty-scene frame trains the model (a video's plate is their median).
            let samples = frames.iter().map(Vec::len).min().unwrap_or(0);
            for s in 0..samples {
                let plates: Vec<_> = frames.iter().map(|f| f[s].clone()).collect();
                extractor.learn_plates(&plates)?;
            }
            if let PlatesOrigin::Recording { samples } = source.plates_origin() {
                eprintln!(
                    "no empty-scene plates: learnt the temporal median of {samples} frames of the recording"
                );
            }
        }
        None => eprintln!("no background plates: the model learns from the first frames"),
    }
    for camera in &rig.cameras {
        let dir = args.out.join("masks").join(&camera.name);
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let mut frames = FrameSet { index: 0, timestamp: Default::default(), images: Vec::new() };
    let mut masks: Vec<voxtrack::core::Mask> =
        rig.cameras.iter().map(|c| voxtrack::core::Mask::new(c.width as usize, c.height as usize)).collect();
    let mut quality = QualityAccumulator::new(rig.len());
    quality.names = rig.cameras.iter().map(|c| c.name.clone()).collect();
    let mut has_truth = false;
    let count = source.frame_count();
    for index in 0..count {
        source.read_into(index, &mut frames)?;
        extractor.process(&frames, &mut masks).with_context(|| format!("frame {index}"))?;
        let name = format!("{}.png", source.frame_name(index));
        for (camera, mask) in rig.cameras.iter().zip(&masks) {
            write_mask_png(mask, &args.out.join("masks").join(&camera.name).join(&name))?;
        }
        if let Some(truth) = source.masks(index)? {
            quality.add(&masks, &truth)?;
            has_truth = true;
        }
        if index % 30 == 0 {
            eprint!("\rsilhouettes {index}/{count}");
        }
    }
    eprintln!("\rsilhouettes {count}/{count}");
    if has_truth {
        let report = quality.report()?;
        if args.json {
            println!("{}", report.to_json());
        } else {
            for c in &report.cameras {
                println!("{:8} precision {:.4} recall {:.4} F {:.4}", c.name, c.precision, c.recall, c.f);
            }
            println!("overall F {:.4}", report.f);
        }
    } else if args.json {
        println!("{{\"cameras\":[],\"f\":null}}");
    } else {
        println!("wrote masks to {} (no truth masks to compare with)", args.out.join("masks").display());
    }
    Ok(())
}
